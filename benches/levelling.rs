//! DIC against levelled FE on analytic boundary layers (`tests/common/layers.rs`): noise-free,
//! the measured and the levelled metrics of every case; at 0.5 % noise over noise seeds on one
//! pattern, the scatter of each metric against its bootstrap σ and the share of seeds where an
//! exact FE is found consistent; then the time of the levelling and of the bootstrap of one
//! profile. `cargo bench --bench levelling` (tables on stdout, no assertions;
//! `tests/fe_levelling.rs` asserts). Seeds: `--seeds N` (default 40).

#[path = "../tests/common/coverage.rs"]
mod coverage;
#[path = "../tests/common/layers.rs"]
mod layers;
#[path = "../tests/common/truth.rs"]
mod truth;

use dicurve::compare::verdict::{Difference, Verdict};
use dicurve::stats::median;
use layers::{dense, mean_std, sparse, Layer};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seeds: u64 = args
        .iter()
        .position(|a| a == "--seeds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    println!("## Levelled FE against noise-free DIC (120 px wide layers, default settings, 3 speckle seeds)\n");
    println!("| pattern | δ px | k | p2f DIC | p2f levelled | p2f raw FE | Δ p2f | δ DIC px | δ levelled px | Δ δ |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (name, sp) in [("dense", dense()), ("sparse dots", sparse())] {
        for (d, k) in [
            (20.0, 3.0),
            (55.0, 1.5),
            (55.0, 3.0),
            (55.0, 4.0),
            (100.0, 2.0),
            (200.0, 3.0),
        ] {
            let l = Layer {
                decay_px: d,
                peak_ratio: k,
                speckle: sp.clone(),
                noise: 0.0,
            };
            for seed in 1..=3 {
                let m = l.measure(seed);
                println!(
                    "| {name} | {d} | {k} | {:.4} | {:.4} | {:.4} | {:+.2} % | {:.2} | {:.2} | {:+.2} % |",
                    m.dic.peak_to_far,
                    m.levelled.peak_to_far,
                    m.raw.peak_to_far,
                    100.0 * (m.dic.peak_to_far / m.levelled.peak_to_far - 1.0),
                    m.dic.decay_length,
                    m.levelled.decay_length,
                    100.0 * (m.dic.decay_length / m.levelled.decay_length - 1.0)
                );
            }
        }
    }
    println!("\n## Bootstrap σ against the scatter over {seeds} noise seeds (0.5 % noise, δ 55 px, k 3, one pattern)\n");
    println!("| pattern | stations std/σ | peak std/σ | far std/σ | p2f std/σ | δ std/σ | p2f consistent | δ consistent |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, sp) in [("dense", dense()), ("sparse dots", sparse())] {
        let l = Layer {
            decay_px: 55.0,
            peak_ratio: 3.0,
            speckle: sp,
            noise: 0.005,
        };
        let runs: Vec<_> = (1..=seeds).map(|s| l.measure_with(7, 1000 + s)).collect();
        let ratio = |get: &dyn Fn(&layers::Measured) -> (f64, f64)| {
            let v: Vec<(f64, f64)> = runs.iter().map(get).collect();
            mean_std(&v.iter().map(|x| x.0).collect::<Vec<_>>()).1
                / median(v.iter().map(|x| x.1).collect())
        };
        let ns = runs[0].dic_points.len();
        let stations = median(
            (0..ns)
                .map(|i| ratio(&|m: &layers::Measured| (m.dic_points[i].1, m.sigma.stations[i])))
                .collect(),
        );
        let share = |get: &dyn Fn(&layers::Measured) -> (f64, f64, f64)| {
            runs.iter()
                .filter(|m| {
                    let (a, b, s) = get(m);
                    Difference::of(a, b, s).verdict == Verdict::Consistent
                })
                .count() as f64
                / runs.len() as f64
        };
        println!(
            "| {name} | {stations:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.0} % | {:.0} % |",
            ratio(&|m| (m.dic.peak, m.sigma.metrics.peak)),
            ratio(&|m| (m.dic.far, m.sigma.metrics.far)),
            ratio(&|m| (m.dic.peak_to_far, m.sigma.metrics.peak_to_far)),
            ratio(&|m| (m.dic.decay_length, m.sigma.metrics.decay_length)),
            100.0
                * share(&|m| (
                    m.dic.peak_to_far,
                    m.levelled.peak_to_far,
                    m.sigma.metrics.peak_to_far
                )),
            100.0
                * share(&|m| (
                    m.dic.decay_length,
                    m.levelled.decay_length,
                    m.sigma.metrics.decay_length
                )),
        );
    }
    // time of one profile's levelling and bootstrap (δ 55 px: a 440 px line, 56 px band)
    let l = Layer {
        decay_px: 55.0,
        peak_ratio: 3.0,
        speckle: dense(),
        noise: 0.005,
    };
    let mut t = Vec::new();
    for s in 0..5 {
        let t0 = Instant::now();
        let _ = l.measure(s);
        t.push(t0.elapsed().as_secs_f64());
    }
    println!(
        "\nrender + correlate + strain + bootstrap ({} samples) + levelling of one 120 x 570 px layer: median {:.3} s",
        dicurve::compare::profile_sigma::SAMPLES,
        median(t)
    );
}
