//! Levelled FE against real correlations of analytic boundary layers (`tests/common/layers.rs`):
//! noise-free, the levelled metrics equal the measured ones; with noise, the bootstrap σ of the
//! metrics matches their scatter over speckle and noise seeds, and an exact FE is found
//! consistent.

mod common;

use common::layers::{dense, mean_std, sparse, Layer};
use dicurve::compare::verdict::{Difference, Verdict};
use dicurve::stats::median;

#[test]
fn levelled_metrics_equal_noise_free_measurements_on_dense_and_sparse_speckle() {
    for (name, sp) in [("dense", dense()), ("sparse", sparse())] {
        for (d, k) in [(20.0, 3.0), (55.0, 1.5), (55.0, 4.0), (100.0, 2.0), (200.0, 3.0)] {
            let l = Layer {
                decay_px: d,
                peak_ratio: k,
                speckle: sp.clone(),
                noise: 0.0,
            };
            for seed in 1..=3 {
                let m = l.measure(seed);
                let p2f = m.dic.peak_to_far / m.levelled.peak_to_far - 1.0;
                let dl = m.dic.decay_length / m.levelled.decay_length - 1.0;
                let what = format!(
                    "{name} δ {d} k {k} seed {seed}: p2f {:.4} levelled {:.4}, δ {:.2} levelled {:.2}",
                    m.dic.peak_to_far, m.levelled.peak_to_far, m.dic.decay_length, m.levelled.decay_length
                );
                assert!(p2f.abs() < 0.01, "{what}");
                assert!(dl.abs() < 0.03, "{what}");
                // the raw FE is what the field is, not what DIC can see of it
                assert!((m.raw.peak_to_far / k - 1.0).abs() < 0.02, "{what}: raw {:?}", m.raw);
                if d <= 55.0 {
                    assert!(m.raw.peak_to_far / m.dic.peak_to_far - 1.0 > 0.05, "{what}");
                }
            }
        }
    }
}

/// Over `seeds` seeds at 0.5 % noise: (empirical std / median σ) of the peak-to-far ratio and
/// of the decay length, and the share of seeds whose DIC − levelled differences are consistent.
fn scatter_against_sigma(layer: &Layer, seeds: u64) -> ([f64; 2], [f64; 2]) {
    let runs: Vec<_> = (1..=seeds).map(|s| layer.measure(1000 + s)).collect();
    let mut ratio = [0.0; 2];
    let mut consistent = [0.0; 2];
    for (c, get) in [
        |m: &common::layers::Measured| (m.dic.peak_to_far, m.levelled.peak_to_far, m.sigma.metrics.peak_to_far),
        |m: &common::layers::Measured| (m.dic.decay_length, m.levelled.decay_length, m.sigma.metrics.decay_length),
    ]
    .into_iter()
    .enumerate()
    {
        let v: Vec<(f64, f64, f64)> = runs.iter().map(get).collect();
        let (_, sd) = mean_std(&v.iter().map(|x| x.0).collect::<Vec<_>>());
        let sig = median(&v.iter().map(|x| x.2).collect::<Vec<_>>());
        ratio[c] = sd / sig;
        consistent[c] = v
            .iter()
            .filter(|x| Difference::of(x.0, x.1, x.2).verdict == Verdict::Consistent)
            .count() as f64
            / v.len() as f64;
    }
    (ratio, consistent)
}

#[test]
fn bootstrap_sigma_matches_the_scatter_over_seeds_and_exact_fe_is_consistent() {
    for (name, sp) in [("dense", dense()), ("sparse", sparse())] {
        let l = Layer {
            decay_px: 55.0,
            peak_ratio: 3.0,
            speckle: sp,
            noise: 0.005,
        };
        let (ratio, consistent) = scatter_against_sigma(&l, 40);
        eprintln!("{name}: std/σ p2f {:.3} δ {:.3}; consistent {:?}", ratio[0], ratio[1], consistent);
        for (q, r) in ["peak-to-far", "decay length"].iter().zip(ratio) {
            assert!((0.8..=1.2).contains(&r), "{name} {q}: std/σ {r:.3}");
        }
        for (q, s) in ["peak-to-far", "decay length"].iter().zip(consistent) {
            assert!(s >= 0.9, "{name} {q}: consistent in {:.0} % of seeds", 100.0 * s);
        }
    }
}
