//! Accuracy benchmark of the subset-DIC engine on full camera-size synthetic frames
//! (1624 x 1224 px, blobs σ = 2 px, 4 x 4 supersampling, default options): sub-pixel bias and
//! scatter per shift, the noise figure of merit, rotation and strain RMS, large-displacement
//! valid fraction. `cargo bench --bench accuracy` (a table on stdout; no assertions).
//!
//! Interior points: the reference subset and its deformed position (true field, subset corners)
//! stay 2 px inside the image.

use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::image::interp::{BSpline, Kernel};
use dicurve::image::Image;
use dicurve::synth::{add_noise, render, Deformation, SpeckleParams, SpecklePattern};
use std::time::Instant;

const W: usize = 1624;
const H: usize = 1224;
const MARGIN: f64 = 2.0;

fn pattern(reach: f64, seed: u64) -> SpecklePattern {
    let params = SpeckleParams {
        sigma: 2.0,
        seed,
        ..Default::default()
    };
    let m = reach + 8.0 * params.sigma + 4.0;
    SpecklePattern::random(&params, [-m, -m, W as f64 + m, H as f64 + m]).unwrap()
}

fn draw(p: &SpecklePattern, d: &Deformation) -> Image {
    render(p, d, W, H, 4).unwrap()
}

fn identity() -> Deformation {
    Deformation::translation(0.0, 0.0)
}

fn inside(d: &Deformation, x: f64, y: f64, hs: f64) -> bool {
    let ok = |a: f64, b: f64| {
        a >= MARGIN && b >= MARGIN && a <= W as f64 - 1.0 - MARGIN && b <= H as f64 - 1.0 - MARGIN
    };
    [(-hs, -hs), (hs, -hs), (-hs, hs), (hs, hs)]
        .iter()
        .all(|&(sx, sy)| {
            let (a, b) = (x + sx, y + sy);
            let [u, v] = d.displacement(a, b);
            ok(a, b) && ok(a + u, b + v)
        })
}

struct Stats {
    interior: usize,
    valid: usize,
    max_err: f64,
    /// (grid index, du, dv) of valid interior points.
    errs: Vec<(usize, f64, f64)>,
}

impl Stats {
    fn new(c: &Correlation, d: &Deformation, hs: f64) -> Stats {
        let g = c.field.grid;
        let mut s = Stats {
            interior: 0,
            valid: 0,
            max_err: 0.0,
            errs: Vec::new(),
        };
        for (k, p) in c.field.points.iter().enumerate() {
            let (x, y) = g.position_of(k);
            let (x, y) = (x as f64, y as f64);
            let [u, v] = d.displacement(x, y);
            let interior = inside(d, x, y, hs);
            if p.is_ok() {
                let (du, dv) = (p.warp.u - u, p.warp.v - v);
                s.max_err = s.max_err.max(du.abs()).max(dv.abs());
                if interior {
                    s.errs.push((k, du, dv));
                }
            }
            if interior {
                s.interior += 1;
                s.valid += usize::from(p.is_ok());
            }
        }
        s
    }
    fn fraction(&self) -> f64 {
        self.valid as f64 / self.interior.max(1) as f64
    }
    fn mean_std(&self) -> [f64; 4] {
        let n = self.errs.len() as f64;
        let mu = self.errs.iter().map(|e| e.1).sum::<f64>() / n;
        let mv = self.errs.iter().map(|e| e.2).sum::<f64>() / n;
        let su = (self.errs.iter().map(|e| (e.1 - mu).powi(2)).sum::<f64>() / n).sqrt();
        let sv = (self.errs.iter().map(|e| (e.2 - mv).powi(2)).sum::<f64>() / n).sqrt();
        [mu, mv, su, sv]
    }
    fn rms(&self) -> f64 {
        let n = self.errs.len() as f64;
        (self.errs.iter().map(|e| e.1 * e.1 + e.2 * e.2).sum::<f64>() / n).sqrt()
    }
}

fn run(r: &Image, d: &Image, opts: &CorrelateOptions) -> (Correlation, f64) {
    let t = Instant::now();
    let c = correlate(r, d, opts, None, None).unwrap();
    (c, t.elapsed().as_secs_f64())
}

fn main() {
    // `cargo bench` passes `--bench`; ignore arguments
    let t_all = Instant::now();
    let opts = CorrelateOptions::default();
    let hs = (opts.subset / 2) as f64;
    println!(
        "accuracy bench: {W} x {H} px, blobs sigma 2 px, 4x4 supersampling, subset {} step {} \
         prefilter {} px, {} threads",
        opts.subset,
        opts.step,
        opts.prefilter_sigma,
        rayon::current_num_threads()
    );

    // 1. sub-pixel translation along the diagonal (u = v = s), noise-free
    let p = pattern(1.0, 1);
    let r = draw(&p, &identity());
    println!();
    println!("| shift (px) | bias u (px) | bias v (px) | std u (px) | std v (px) | valid interior | max abs err | corr (s) |");
    println!("|---|---|---|---|---|---|---|---|");
    let (mut worst_bias, mut worst_std) = (0.0f64, 0.0f64);
    for i in 0..=10 {
        let s = i as f64 / 10.0;
        let d = Deformation::translation(s, s);
        let (c, t) = run(&r, &draw(&p, &d), &opts);
        let st = Stats::new(&c, &d, hs);
        let [mu, mv, su, sv] = st.mean_std();
        worst_bias = worst_bias.max(mu.abs()).max(mv.abs());
        worst_std = worst_std.max(su).max(sv);
        println!(
            "| {s:.1}, {s:.1} | {mu:+.5} | {mv:+.5} | {su:.5} | {sv:.5} | {:.2} % of {} | {:.4} | {t:.2} |",
            100.0 * st.fraction(),
            st.interior,
            st.max_err
        );
    }
    println!("largest |bias| {worst_bias:.5} px (target 0.005), largest std {worst_std:.5} px (target 0.002)");

    // 2. noise: 1 % in both images, shift (0.3, 0.6)
    let d = Deformation::translation(0.3, 0.6);
    let clean = r.clone();
    let mut rn = r.clone();
    let mut dn = draw(&p, &d);
    add_noise(&mut rn, 0.01, 101).unwrap();
    add_noise(&mut dn, 0.01, 202).unwrap();
    let (c, t) = run(&rn, &dn, &opts);
    let st = Stats::new(&c, &d, hs);
    let (gx, gy) = BSpline::new(&clean, Kernel::CubicBSpline).gradients_at_pixels();
    let g = c.field.grid;
    let h = opts.subset / 2;
    let ratios: Vec<(f64, f64)> = st
        .errs
        .iter()
        .map(|&(k, du, dv)| {
            let (x, y) = g.position_of(k);
            let (mut ex, mut ey) = (0.0f64, 0.0f64);
            for yy in y - h..=y + h {
                for xx in x - h..=x + h {
                    ex += f64::from(gx[yy * W + xx]).powi(2);
                    ey += f64::from(gy[yy * W + xx]).powi(2);
                }
            }
            (
                du / (2f64.sqrt() * 0.01 / ex.sqrt()),
                dv / (2f64.sqrt() * 0.01 / ey.sqrt()),
            )
        })
        .collect();
    let n = ratios.len() as f64;
    let sd = |f: &dyn Fn(&(f64, f64)) -> f64| {
        let m = ratios.iter().map(f).sum::<f64>() / n;
        (ratios.iter().map(|r| (f(r) - m).powi(2)).sum::<f64>() / n).sqrt()
    };
    let [_, _, su, sv] = st.mean_std();
    println!();
    println!("| case | figure | target | valid interior | max abs err | corr (s) |");
    println!("|---|---|---|---|---|---|");
    println!(
        "| noise 1 %, shift (0.3, 0.6) | std u {su:.4} v {sv:.4} px; error/bound std u {:.3} v {:.3} | <= 1.2 | {:.2} % | {:.3} | {t:.2} |",
        sd(&|r| r.0),
        sd(&|r| r.1),
        100.0 * st.fraction(),
        st.max_err
    );

    // 3. rotation, strain, large displacement
    let c0 = [W as f64 / 2.0, H as f64 / 2.0];
    let cases = [
        (
            "rotation 2 deg about the centre",
            Deformation::rotation(2.0, [0.0, 0.0], c0),
            true,
        ),
        (
            "strain u_x 0.004, v_y 0.012, shift (1.3, -0.6)",
            Deformation::uniform_strain(0.004, 0.012, [1.3, -0.6], c0),
            true,
        ),
        (
            "large: (8, -5.5) px + 2 % / 3 % strain",
            Deformation::affine([8.0, -5.5], [[0.02, 0.0], [0.0, 0.03]], c0),
            false,
        ),
    ];
    for (seed, (name, d, rms)) in cases.into_iter().enumerate() {
        let reach = d.max_displacement(W as f64, H as f64);
        let p = pattern(reach, 10 + seed as u64);
        let (c, t) = run(&draw(&p, &identity()), &draw(&p, &d), &opts);
        let st = Stats::new(&c, &d, hs);
        let figure = if rms {
            format!("rms {:.5} px", st.rms())
        } else {
            format!("valid {:.3} %", 100.0 * st.fraction())
        };
        let target = if rms {
            "rms <= 0.01"
        } else {
            ">= 99 %, none > 0.5 px"
        };
        println!(
            "| {name} | {figure} | {target} | {:.2} % of {} | {:.4} | {t:.2} |",
            100.0 * st.fraction(),
            st.interior,
            st.max_err
        );
    }
    println!();
    println!("total {:.1} s", t_all.elapsed().as_secs_f64());
}
