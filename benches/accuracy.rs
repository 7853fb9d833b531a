//! Accuracy benchmark of the subset-DIC engine on full camera-size synthetic frames
//! (1624 x 1224 px, blobs σ = 2 px, 4 x 4 supersampling, default options): sub-pixel bias and
//! scatter per shift, the noise figure of merit, rotation and strain RMS, large-displacement
//! valid fraction. `cargo bench --bench accuracy` (a table on stdout; no assertions).
//!
//! Interior points: the reference subset and its deformed position (true field, subset corners)
//! stay 2 px inside the image.

#[path = "../tests/common/frames.rs"]
mod frames;
#[path = "../tests/common/truth.rs"]
mod truth;

use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::image::Image;
use dicurve::synth::{add_noise, Deformation, SpecklePattern};
use frames::{blobs, identity};
use std::time::Instant;
use truth::{evaluate, noise_ratio_std, Eval};

const W: usize = 1624;
const H: usize = 1224;

/// A speckle pattern of blobs σ 2 px covering the frame moved by up to `reach` px.
fn pattern(reach: f64, seed: u64) -> SpecklePattern {
    frames::pattern(W, H, &blobs(2.0, seed), reach)
}

fn draw(p: &SpecklePattern, d: &Deformation) -> Image {
    frames::draw(p, d, W, H)
}

/// The errors of `c` against `d` over the whole frame.
fn stats(c: &Correlation, d: &Deformation, hs: f64) -> Eval {
    evaluate(c, d, W, H, hs, |_, _| false)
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
        opts.prefilter_sigma
            .map_or("auto".to_string(), |s| s.to_string()),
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
        let st = stats(&c, &d, hs);
        let ((mu, mv), (su, sv)) = (st.mean(), st.std());
        worst_bias = worst_bias.max(mu.abs()).max(mv.abs());
        worst_std = worst_std.max(su).max(sv);
        println!(
            "| {s:.1}, {s:.1} | {mu:+.5} | {mv:+.5} | {su:.5} | {sv:.5} | {:.2} % of {} | {:.4} | {t:.2} |",
            100.0 * st.valid_fraction(),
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
    let st = stats(&c, &d, hs);
    let (ru, rv) = noise_ratio_std(&c, &st, &clean, opts.subset / 2, 0.01);
    let (su, sv) = st.std();
    println!();
    println!("| case | figure | target | valid interior | max abs err | corr (s) |");
    println!("|---|---|---|---|---|---|");
    println!(
        "| noise 1 %, shift (0.3, 0.6) | std u {su:.4} v {sv:.4} px; error/bound std u {:.3} v {:.3} | <= 1.2 | {:.2} % | {:.3} | {t:.2} |",
        ru,
        rv,
        100.0 * st.valid_fraction(),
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
        let st = stats(&c, &d, hs);
        let figure = if rms {
            format!("rms {:.5} px", st.rms())
        } else {
            format!("valid {:.3} %", 100.0 * st.valid_fraction())
        };
        let target = if rms {
            "rms <= 0.01"
        } else {
            ">= 99 %, none > 0.5 px"
        };
        println!(
            "| {name} | {figure} | {target} | {:.2} % of {} | {:.4} | {t:.2} |",
            100.0 * st.valid_fraction(),
            st.interior,
            st.max_err
        );
    }
    println!();
    println!("total {:.1} s", t_all.elapsed().as_secs_f64());
}
