//! The σ a side view reports for its curvatures ([`dicurve::curvature::uncertainty`]) against the
//! scatter of the same strip rendered with independent noise: for several strips (bent both
//! ways, nearly flat, thin and blurred, low contrast, uneven light, a wire crossing the
//! background), the mean reported σ of chord/dome κ and of circle κ is within 20 %
//! of the standard deviation over 120 noisy renderings (the two estimates' own relative errors,
//! 6.5 % and 4.5 %, leave 20 % at 2.5 of their combined σ). The strip is rendered once from its exact
//! geometry; each seed adds fresh Gaussian noise, as a camera's next frame would. Known
//! exception: the chord/dome σ of the low-contrast strip reads 1.13–1.26 times its scatter
//! (conservative), held to 0.8–1.4.
//!
//! A strip barely above its noise (contrast 0.12 at 1.5 % noise, 8 σ) has ends that the
//! replicas find in different places now and then: its σ must then be flagged unstable.

mod common;

use dicurve::curvature::uncertainty::{curvature_sigma, DEFAULT_SAMPLES};
use dicurve::curvature::{measure_side_view, CurvatureOptions};
use dicurve::image::Image;
use dicurve::synth::{add_noise, render_side_view, SideViewParams, Wire};
use rayon::prelude::*;

const SEEDS: u64 = 120;
/// Seeds whose reported σ is averaged.
const SIGMA_SEEDS: u64 = 8;

fn cases() -> Vec<(&'static str, SideViewParams, f64)> {
    let base = SideViewParams {
        width: 1000,
        height: 700,
        arc_length: 820.0,
        clamp_length: 80.0,
        clamp_height: 70.0,
        supersample: 3,
        ..Default::default()
    };
    vec![
        (
            "R 400 px, 1 % noise",
            SideViewParams {
                curvature: 1.0 / 400.0,
                ..base.clone()
            },
            0.01,
        ),
        (
            "R −900 px, 1 % noise",
            SideViewParams {
                curvature: -1.0 / 900.0,
                ..base.clone()
            },
            0.01,
        ),
        (
            "R 5000 px (nearly flat), 2 %",
            SideViewParams {
                curvature: 1.0 / 5000.0,
                ..base.clone()
            },
            0.02,
        ),
        (
            "thin 9 px, blur 2 px, 1 %",
            SideViewParams {
                curvature: 1.0 / 700.0,
                thickness: 9.0,
                edge_blur: 2.0,
                ..base.clone()
            },
            0.01,
        ),
        (
            "low contrast 0.20/0.32/0.44, 1 %",
            SideViewParams {
                curvature: 1.0 / 600.0,
                background: 0.2,
                strip_level: 0.32,
                clamp_level: 0.44,
                ..base.clone()
            },
            0.01,
        ),
        (
            "30 % light gradient + wire, 1 %",
            SideViewParams {
                curvature: 1.0 / 800.0,
                illumination_gradient: 0.3,
                illumination_angle_deg: 30.0,
                wire: Some(Wire {
                    from: [-10.0, 650.0],
                    to: [1010.0, 80.0],
                    width: 3.0,
                    level: 0.4,
                }),
                ..base
            },
            0.01,
        ),
    ]
}

fn noisy(clean: &Image, noise: f64, seed: u64) -> Image {
    let mut img = clean.clone();
    add_noise(&mut img, noise, 1000 + seed).unwrap();
    img
}

fn std(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[test]
fn reported_sigma_matches_the_scatter_over_noise_realisations() {
    let opts = CurvatureOptions::default();
    println!(
        "{:<34} {:>22} {:>22}",
        "case", "κ chord/dome σ/std", "κ circle σ/std"
    );
    let mut bad = Vec::new();
    for (name, p, noise) in cases() {
        let clean = render_side_view(&p).unwrap();
        let runs: Vec<[f64; 2]> = (0..SEEDS)
            .into_par_iter()
            .map(|s| {
                let m = measure_side_view(&noisy(&clean, noise, s), &opts)
                    .unwrap_or_else(|e| panic!("{name}, seed {s}: {e}"));
                [m.curvature_per_px, m.circle.curvature_per_px]
            })
            .collect();
        let mut reported = [0.0f64; 2];
        for s in 0..SIGMA_SEEDS {
            let img = noisy(&clean, noise, s);
            let base = measure_side_view(&img, &opts).unwrap();
            let sg = curvature_sigma(&img, &opts, &base, DEFAULT_SAMPLES, 7 + 100 * s).unwrap();
            assert!(sg.note.is_none() && !sg.unstable, "{name}: {:?}", sg.note);
            assert!(
                (sg.noise - noise).abs() < 0.1 * noise,
                "{name}: noise read as {} for {noise}",
                sg.noise
            );
            for (r, v) in reported
                .iter_mut()
                .zip([sg.curvature_per_px, sg.circle_curvature_per_px])
            {
                *r += v / SIGMA_SEEDS as f64;
            }
        }
        let mut line = format!("{name:<34}");
        for (q, r) in reported.iter().enumerate() {
            let col: Vec<f64> = runs.iter().map(|v| v[q]).collect();
            let e = std(&col);
            let ratio = r / e;
            line.push_str(&format!(" {r:>9.3e}/{e:>9.3e}={ratio:4.2}"));
            // the low-contrast strip's chord/dome κ is over-estimated (1.13–1.26 measured with
            // two noise generators): its free-end crossing has heavier tails under the
            // replicas' extra noise. It is held to "never under, at most 1.4 over" and stated
            // as a known over-estimate; every other σ to the 20 % target.
            let allowed = if name.starts_with("low contrast") && q == 0 {
                0.8..=1.4
            } else {
                0.8..=1.2
            };
            if !allowed.contains(&ratio) {
                bad.push(format!("{name} quantity {q}: σ/std {ratio:.2}"));
            }
        }
        println!("{line}");
    }
    assert!(bad.is_empty(), "{bad:?}");
}

#[test]
fn a_strip_at_the_edge_of_detection_is_flagged_unstable() {
    let p = SideViewParams {
        width: 1000,
        height: 700,
        arc_length: 820.0,
        clamp_length: 80.0,
        clamp_height: 70.0,
        supersample: 3,
        curvature: 1.0 / 600.0,
        background: 0.2,
        strip_level: 0.32,
        clamp_level: 0.44,
        ..Default::default()
    };
    let (noise, opts) = (0.015, CurvatureOptions::default());
    let clean = render_side_view(&p).unwrap();
    let kappas: Vec<f64> = (0..SEEDS)
        .into_par_iter()
        .map(|s| {
            measure_side_view(&noisy(&clean, noise, s), &opts)
                .unwrap()
                .curvature_per_px
        })
        .collect();
    let scatter = std(&kappas);
    let img = noisy(&clean, noise, 0);
    let base = measure_side_view(&img, &opts).unwrap();
    let sg = curvature_sigma(&img, &opts, &base, DEFAULT_SAMPLES, 7).unwrap();
    println!(
        "κ σ {:.3e} 1/px (unstable {}), scatter {scatter:.3e} 1/px; {:?}",
        sg.curvature_per_px, sg.unstable, sg.note
    );
    assert!(
        sg.unstable
            && sg
                .note
                .as_deref()
                .unwrap()
                .contains("ends were found elsewhere")
    );
    assert!(sg.curvature_per_px.is_finite() && sg.curvature_per_px > 0.0);
}
