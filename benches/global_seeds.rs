//! What the global seeds cost (issue 34): full 1624 x 1224 frames of dense speckle (blob σ
//! 2 px, 2 x 2 supersampled, 0.5 % noise), correlated with the default settings. An ordinary
//! small-motion pair (shift (0.3, −0.2) px), whose local seeds succeed and which pays nothing
//! extra, against pairs that need the pair's global motion (a 45° rotation with scale 1.1 and
//! a (100, −60) px shift; a 180° rotation; a (300, 250) px shift). Prints per case the median
//! of 5 correlations (total and the global estimate's share), the ok share of the points whose
//! largest subset stays in view and the largest error of an ok point against the truth.
//!
//! `cargo bench --bench global_seeds`

#[path = "../tests/common/frames.rs"]
mod frames;
#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::synth::{add_noise, Deformation};
use frames::{blobs, identity, pattern};
use std::time::Instant;
use timing::median;

const W: usize = 1624;
const H: usize = 1224;

fn similarity(deg: f64, s: f64, t: [f64; 2]) -> Deformation {
    let (sn, c) = deg.to_radians().sin_cos();
    let centre = [0.5 * (W as f64 - 1.0), 0.5 * (H as f64 - 1.0)];
    Deformation::affine(t, [[s * c - 1.0, -s * sn], [s * sn, s * c - 1.0]], centre)
}

fn main() {
    let opts = CorrelateOptions::default();
    let params = blobs(2.0, 7);
    println!(
        "| case | correlation (median of 5) | of it global estimate | ok of points in view | \
         largest error |"
    );
    println!("|---|---|---|---|---|");
    for (name, d) in [
        ("shift (0.3, −0.2) px", Deformation::translation(0.3, -0.2)),
        (
            "45°, scale 1.1, shift (100, −60) px",
            similarity(45.0, 1.1, [100.0, -60.0]),
        ),
        ("180°", similarity(180.0, 1.0, [0.0, 0.0])),
        (
            "shift (300, 250) px",
            Deformation::translation(300.0, 250.0),
        ),
    ] {
        let reach = d.max_displacement(W as f64, H as f64) * 1.2 + 20.0;
        let p = pattern(W, H, &params, reach);
        let mut r = dicurve::synth::render(&p, &identity(), W, H, 2).expect("render");
        let mut def = dicurve::synth::render(&p, &d, W, H, 2).expect("render");
        add_noise(&mut r, 0.005, 1).expect("noise");
        add_noise(&mut def, 0.005, 2).expect("noise");
        let mut totals = Vec::new();
        let mut globals = Vec::new();
        let mut last = None;
        for _ in 0..5 {
            let t = Instant::now();
            let c = correlate(&r, &def, &opts, None, None).expect("correlate");
            totals.push(t.elapsed().as_secs_f64());
            globals.push(c.timings.global_s);
            last = Some(c);
        }
        let c = last.expect("ran");
        totals.sort_by(f64::total_cmp);
        globals.sort_by(f64::total_cmp);
        let hs = (opts.largest_subset() / 2) as f64;
        let (mut inview, mut ok, mut worst) = (0usize, 0usize, 0.0f64);
        for (k, pt) in c.field.points.iter().enumerate() {
            let (x, y) = c.field.grid.position_of(k);
            let (x, y) = (x as f64, y as f64);
            let inside = [(-hs, -hs), (hs, -hs), (-hs, hs), (hs, hs)]
                .iter()
                .all(|&(a, b)| {
                    let [u, v] = d.displacement(x + a, y + b);
                    let (px, py) = (x + a + u, y + b + v);
                    let f = |q: f64, n: usize| q >= 2.0 && q <= n as f64 - 3.0;
                    f(x + a, W) && f(y + b, H) && f(px, W) && f(py, H)
                });
            if pt.is_ok() {
                let [u, v] = d.displacement(x, y);
                worst = worst.max((pt.warp.u - u).abs().max((pt.warp.v - v).abs()));
            }
            if inside {
                inview += 1;
                ok += usize::from(pt.is_ok());
            }
        }
        println!(
            "| {name} | {:.3} s | {:.3} s | {:.2} % of {inview} | {worst:.3} px |",
            median(&totals),
            median(&globals),
            100.0 * ok as f64 / inview.max(1) as f64
        );
    }
}
