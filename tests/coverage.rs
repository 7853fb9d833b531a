//! Every point a real pattern allows (the matrix of `tests/common/coverage.rs`): dense blobs and
//! sparse flat dots (coverage 0.25–0.6, dot σ 1.5–3 px, contrast 15–40 %, bright and dark dots),
//! 14-bit, noise 0 / 0.5 / 1 %, shift, 2° rotation and 1 % stretch; bright saturated spots; and
//! the predicted σ against the empirical error. Frames 400 x 300 px (the bench runs 600 x 450),
//! default settings (15 px subsets, growing where the texture is thin).
//!
//! Asserted for every case, over every ok point: none off by more than 0.5 px; noise-free, none
//! off by more than 0.05 px; with noise, none off by more than 6 predicted σ. Coverage: at least
//! 99 % of the interior points ok (those where the largest subset fits, see
//! `tests/common/coverage.rs`; the border band, where subsets cannot grow fully, is reported
//! apart in BENCHMARKS.md, "Coverage").

mod common;

use common::coverage::*;
use dicurve::correlate::CorrelateOptions;
use dicurve::field::Status;

const SIZE: (usize, usize) = (400, 300);

/// Least share of interior points ok (the target).
const MIN_OK: f64 = 0.99;

/// Largest error (px) of an ok point without noise (the target).
const NOISE_FREE_MAX: f64 = 0.05;

/// The patterns of the matrix: dense speckle and the sparse dots.
fn matrix() -> Vec<Pattern> {
    std::iter::once(dense()).chain(sparse_patterns()).collect()
}

#[test]
fn sparse_and_dense_patterns_are_measured_honestly() {
    let mut failures = Vec::new();
    let opts = CorrelateOptions::default();
    for pattern in matrix() {
        for noise in [0.0, 0.005, 0.01] {
            for m in Motion::ALL {
                let o = run(&pattern, m, noise, 3, SIZE, &opts);
                println!(
                    "{}, noise {:.1} %, {}: {}",
                    pattern.name,
                    100.0 * noise,
                    m.name(),
                    o.summary(3)
                );
                let name = format!("{} noise {noise} {}", pattern.name, m.name());
                if o.over_half > 0 {
                    failures.push(format!("{name}: {} points off by > 0.5 px", o.over_half));
                }
                if noise == 0.0 && o.max_err > NOISE_FREE_MAX {
                    failures.push(format!("{name}: noise-free error {:.3} px", o.max_err));
                }
                if noise > 0.0 && o.over_6sigma > 0 {
                    failures.push(format!("{name}: {} points beyond 6 σ", o.over_6sigma));
                }
                if o.ok_share() < MIN_OK {
                    failures.push(format!(
                        "{name}: {:.2} % ok, expected {:.0} %",
                        100.0 * o.ok_share(),
                        100.0 * MIN_OK
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Bright saturated spots (about 5 % and 12 % of the area at full scale, moving with the
/// pattern): saturated pixels are left out of each subset, so every point whose reference subset
/// is at most 20 % saturated is measured (bias at most 0.003 px noise-free, within 6 σ with
/// noise), and a point is `saturated` only where more than a quarter of its subset is.
#[test]
fn saturated_spots_leave_their_subsets_measured() {
    for spots in [0.05, 0.12] {
        for noise in [0.0, 0.005] {
            let mut p = dense();
            p.speckle.spots = spots;
            let opts = CorrelateOptions::default();
            let o = run(&p, Motion::Translation, noise, 5, SIZE, &opts);
            let r = o.reference.as_ref().expect("reference");
            let g = o.correlation.field.grid;
            let h = opts.subset / 2;
            // points (interior or not) by the saturated share of their reference subset
            let (mut light, mut light_ok, mut heavy_ok) = (0, 0, 0);
            for (k, pt) in o.correlation.field.points.iter().enumerate() {
                let (x, y) = g.position_of(k);
                let sat = (y - h..=y + h)
                    .flat_map(|yy| (x - h..=x + h).map(move |xx| (xx, yy)))
                    .filter(|&(xx, yy)| r.data()[yy * r.width() + xx] >= 1.0)
                    .count() as f64
                    / (opts.subset * opts.subset) as f64;
                if sat <= 0.2 && sat > 0.0 {
                    light += 1;
                    light_ok += usize::from(pt.is_ok());
                }
                if sat > 0.25 {
                    heavy_ok += usize::from(pt.is_ok());
                }
            }
            println!(
                "spots {:.0} %, noise {:.1} %: {}; subsets 0–20 % saturated: {light_ok}/{light} ok",
                100.0 * spots,
                100.0 * noise,
                o.summary(4)
            );
            assert!(light > 50, "only {light} partly saturated subsets");
            assert!(
                light_ok as f64 >= 0.99 * light as f64,
                "{light_ok} of {light} partly saturated subsets ok"
            );
            assert_eq!(heavy_ok, 0, "a subset more than 25 % saturated is ok");
            if noise == 0.0 {
                // bias: the mean error over the ok points
                let mean = o.pairs.iter().map(|p| p.1).sum::<f64>() / o.pairs.len() as f64;
                assert!(mean.abs() <= 0.003, "bias {mean:.4} px");
                assert!(o.max_err <= 0.05, "worst {:.3} px", o.max_err);
            } else {
                assert_eq!(o.over_6sigma, 0, "points beyond 6 σ");
            }
        }
    }
}

/// A fully saturated frame region stays `saturated`: the spots cover most of the frame.
#[test]
fn mostly_saturated_frames_are_reported_saturated() {
    let mut p = dense();
    p.speckle.spots = 0.9;
    let o = run(
        &p,
        Motion::Translation,
        0.0,
        5,
        SIZE,
        &CorrelateOptions::default(),
    );
    let sat = o
        .failed
        .iter()
        .find(|f| f.0 == Status::Saturated)
        .map_or(0, |f| f.1);
    println!("spots 90 %: [{}], ok {}", o.failed_line(), o.ok);
    assert!(sat as f64 > 0.8 * o.interior as f64);
}

/// The predicted σ_u against the empirical RMS error of u over noise 0.25–2 % and three kinds
/// of speckle: the median over 4 bins of equal count (by predicted σ) of empirical / predicted
/// is within 15 % of 1.
#[test]
fn predicted_sigma_matches_the_empirical_error() {
    let low = Pattern {
        name: "dense low contrast c20",
        speckle: dicurve::synth::SpeckleParams {
            low: 0.4,
            high: 0.6,
            ..Default::default()
        },
    };
    let kinds = [dense(), dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5), low];
    let opts = CorrelateOptions::default();
    let mut checked = 0;
    for p in &kinds {
        for noise in [0.0025, 0.005, 0.01, 0.02] {
            let o = run(p, Motion::Translation, noise, 9, (600, 450), &opts);
            let bins = sigma_bins(&o.pairs, 4);
            let mut r: Vec<f64> = bins.iter().map(|b| b.1 / b.0).collect();
            r.sort_by(f64::total_cmp);
            println!(
                "{} noise {:.2} %: {} ok, ratios {:?}",
                p.name,
                100.0 * noise,
                o.ok,
                r.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>()
            );
            // a case with few ok points (faint speckle at 2 %) has no statistic to judge
            if o.ok < 800 {
                continue;
            }
            let med = 0.5 * (r[1] + r[2]);
            assert!(
                (med - 1.0).abs() <= 0.15,
                "{} at {noise}: ratio {med:.3}",
                p.name
            );
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} cases had enough ok points");
}
