//! The pre-filter chosen from the frame (issue 39, item 2): on five analytic pattern families
//! the automatic σ is within 5 % of the best fixed σ (0, 0.5, 0.7, 1.0 px) in RMS displacement
//! error and never more than 2 % worse than the old default 0.7 px.
//!
//! Each family: a 256 x 256 reference and 8 deformed frames translated by
//! `(k/8, (3k mod 8)/8)` px, k = 0..7 (every eighth of a pixel in both axes), rendered from the
//! continuous pattern (4 x 4 supersampled), with independent Gaussian noise per frame and
//! 14-bit quantisation. The RMS error is over every ok point of the 8 pairs and both
//! components, against the exact translation. `cargo test --release --test prefilter_choice
//! -- --nocapture` prints the table of BENCHMARKS.md.

mod common;

use common::coverage::quantise14;
use common::frames::{draw, identity, pattern};
use dicurve::correlate::prefilter_choice::{choose, PrefilterChoice};
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::field::Status;
use dicurve::image::Image;
use dicurve::synth::{add_noise, Deformation, SpeckleParams};

const SIDE: usize = 256;
const SHIFTS: usize = 8;
const FIXED: [f64; 4] = [0.0, 0.5, 0.7, 1.0];

struct Family {
    name: &'static str,
    speckle: SpeckleParams,
    noise: f64,
}

fn families() -> Vec<Family> {
    let dense = |sigma: f64, low: f64, high: f64| SpeckleParams {
        sigma,
        low,
        high,
        seed: 39,
        ..Default::default()
    };
    vec![
        Family {
            name: "dense fine (σ 0.8 px), 0.2 % noise",
            speckle: dense(0.8, 0.1, 0.9),
            noise: 0.002,
        },
        Family {
            name: "dense coarse blurred (σ 4 px), 0.5 % noise",
            speckle: dense(4.0, 0.1, 0.9),
            noise: 0.005,
        },
        Family {
            name: "sparse dots 25 % (σ 1.5 px), 0.3 % noise",
            speckle: SpeckleParams {
                dots: true,
                coverage: 0.25,
                sigma: 1.5,
                low: 0.3,
                high: 0.7,
                seed: 39,
                ..Default::default()
            },
            noise: 0.003,
        },
        Family {
            name: "low contrast (σ 2 px, 0.40–0.55), 0.3 % noise",
            speckle: dense(2.0, 0.4, 0.55),
            noise: 0.003,
        },
        Family {
            name: "dense fine (σ 0.8 px), 1 % noise",
            speckle: dense(0.8, 0.1, 0.9),
            noise: 0.01,
        },
    ]
}

/// The frames of a family: the reference and the 8 translated frames with their shifts.
fn frames(f: &Family) -> (Image, Vec<(Image, [f64; 2])>) {
    let p = pattern(SIDE, SIDE, &f.speckle, 1.0);
    let noisy = |img: Image, seed: u64| {
        let mut img = img;
        add_noise(&mut img, f.noise, seed).unwrap();
        quantise14(&mut img);
        img
    };
    let reference = noisy(draw(&p, &identity(), SIDE, SIDE), 1000);
    let deformed = (0..SHIFTS)
        .map(|k| {
            let t = [k as f64 / 8.0, ((3 * k) % 8) as f64 / 8.0];
            let d = Deformation::translation(t[0], t[1]);
            (noisy(draw(&p, &d, SIDE, SIDE), 1001 + k as u64), t)
        })
        .collect();
    (reference, deformed)
}

/// RMS error (px, one component) over the ok points of every pair with the pre-filter
/// `prefilter` (`None`: chosen from the reference), the number of ok points, and the σ the
/// correlations used (the same for every pair: the reference is the same).
fn rms(
    reference: &Image,
    deformed: &[(Image, [f64; 2])],
    prefilter: Option<f64>,
) -> (f64, usize, f64) {
    let opts = CorrelateOptions {
        prefilter_sigma: prefilter,
        ..CorrelateOptions::DEFAULT
    };
    let (mut sum, mut n, mut used) = (0.0, 0usize, Vec::new());
    for (d, t) in deformed {
        let c = correlate(reference, d, &opts, None, None).unwrap();
        used.push(c.frames.prefilter.sigma_px);
        for p in c.field.points.iter().filter(|p| p.status == Status::Ok) {
            sum += (p.warp.u - t[0]).powi(2) + (p.warp.v - t[1]).powi(2);
            n += 2;
        }
    }
    assert!(used.iter().all(|&s| s == used[0]), "{used:?}");
    ((sum / n as f64).sqrt(), n / 2, used[0])
}

#[test]
fn auto_is_within_5_percent_of_the_best_fixed_sigma_and_2_percent_of_the_default() {
    let mut failures = Vec::new();
    println!(
        "| family | σ 0 | σ 0.5 | σ 0.7 | σ 1.0 | auto (σ) | auto / best | auto / 0.7 |\n|---|---|---|---|---|---|---|---|"
    );
    for f in families() {
        let (reference, deformed) = frames(&f);
        let noise = dicurve::image::noise::estimate(&reference).sigma;
        let choice: PrefilterChoice =
            choose(&reference, noise, &CorrelateOptions::DEFAULT).unwrap();
        let fixed: Vec<(f64, usize, f64)> = FIXED
            .iter()
            .map(|&s| rms(&reference, &deformed, Some(s)))
            .collect();
        // a given σ is used as given
        assert!(fixed.iter().zip(FIXED).all(|(r, s)| r.2 == s));
        // the default settings choose from the frame, and the correlation records the choice
        assert_eq!(CorrelateOptions::DEFAULT.prefilter_sigma, Some(0.7));
        let auto = rms(&reference, &deformed, None);
        assert_eq!(auto.2, choice.sigma_px, "{}", f.name);
        let least = choice
            .fixed
            .iter()
            .map(|p| p.total_px)
            .fold(f64::INFINITY, f64::min);
        assert!(choice.predicted.total_px <= least, "{}", f.name);
        let best = fixed.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        let default = fixed[2].0;
        println!(
            "| {} | {} | {:.5} ({:.3}) | {:.3} | {:.3} |",
            f.name,
            fixed
                .iter()
                .map(|r| format!("{:.5}", r.0))
                .collect::<Vec<_>>()
                .join(" | "),
            auto.0,
            choice.sigma_px,
            auto.0 / best,
            auto.0 / default
        );
        println!(
            "| predicted (noise {:.4} estimated, {:.4} used) | {} | {:.5} | | |",
            noise,
            choice.noise_sigma,
            choice
                .fixed
                .iter()
                .map(|p| format!(
                    "{:.5} (b {:.5}, r {:.5})",
                    p.total_px, p.bias_px, p.random_px
                ))
                .collect::<Vec<_>>()
                .join(" | "),
            choice.predicted.total_px
        );
        // every case measures most of its points
        assert!(auto.1 > 800 * SHIFTS, "{}: {} ok points", f.name, auto.1);
        if auto.0 > 1.05 * best || auto.0 > 1.02 * default {
            failures.push(format!(
                "{}: auto {:.5} px (σ {}), best fixed {best:.5}, σ 0.7 {default:.5}",
                f.name, auto.0, choice.sigma_px
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
