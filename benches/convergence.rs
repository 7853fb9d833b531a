//! How far IC-GN's stopping rule leaves each point from its fixed point, and how many
//! iterations it takes, per shape-function order, pattern and noise.
//!
//! `cargo bench --bench convergence` correlates the fixed 600 x 400 workload
//! (`benches/common/workload.rs`: 0.4 % / 1.2 % strain plus a shift) rendered with five
//! patterns (dense Gaussian blobs, sparse dots of σ 1.5 and 3 px, low contrast, bright
//! saturated spots) at 0.5 and 1 % noise, once with the default tolerance (1e-3 px at the
//! subset edge) and once with 1e-5 px and 100 iterations, which stands for the fixed point. It
//! prints the iterations per point, the points ok in both runs, the RMS and largest distance
//! `|(u, v) − (u*, v*)|` between the two, and the error std of u against the exact field in
//! both runs.

#[path = "common/workload.rs"]
mod workload;

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::synth::SpeckleParams;

fn patterns() -> Vec<(&'static str, SpeckleParams)> {
    let dots = |coverage, sigma| SpeckleParams {
        dots: true,
        coverage,
        sigma,
        low: 0.3,
        high: 0.45,
        ..Default::default()
    };
    vec![
        ("dense blobs σ2", SpeckleParams::default()),
        ("dots 25 % σ1.5 c15", dots(0.25, 1.5)),
        ("dots 60 % σ3 c15", dots(0.6, 3.0)),
        (
            "dense low contrast c20",
            SpeckleParams {
                low: 0.4,
                high: 0.6,
                ..Default::default()
            },
        ),
        (
            "dense + 1 % saturated spots",
            SpeckleParams {
                spots: 0.01,
                ..Default::default()
            },
        ),
    ]
}

fn main() {
    println!(
        "{:<28} {:>6} {:>6} {:>9} {:>13} {:>11} {:>11} {:>10} {:>10}",
        "pattern",
        "noise",
        "order",
        "iters/pt",
        "ok in both",
        "rms to u*",
        "max to u*",
        "u err std",
        "at u*"
    );
    for (name, speckle) in patterns() {
        for noise in [0.005, 0.01] {
            let mut case = workload::workload();
            case.speckle = speckle.clone();
            case.noise = noise;
            let (r, d) = case.render().expect("render");
            for order in [1u8, 2] {
                let opts = CorrelateOptions {
                    shape_order: order,
                    ..Default::default()
                };
                let tight = CorrelateOptions {
                    tolerance: 1e-5,
                    max_iterations: 100,
                    ..opts.clone()
                };
                let a = correlate(&r, &d, &opts, None, None).expect("correlate");
                let b = correlate(&r, &d, &tight, None, None).expect("correlate");
                let n = a.field.points.len();
                let iterations: u32 = a.field.points.iter().map(|p| p.iterations).sum();
                let (mut worst, mut ss, mut both) = (0.0f64, 0.0, 0usize);
                let (mut errors, mut tight_errors) = (Vec::new(), Vec::new());
                for (k, (p, q)) in a.field.points.iter().zip(&b.field.points).enumerate() {
                    let (x, y) = a.field.grid.position_of(k);
                    let [tu, _] = case.deformation.displacement(x as f64, y as f64);
                    if p.is_ok() {
                        errors.push(p.warp.u - tu);
                    }
                    if q.is_ok() {
                        tight_errors.push(q.warp.u - tu);
                    }
                    if p.is_ok() && q.is_ok() {
                        let e = (p.warp.u - q.warp.u).hypot(p.warp.v - q.warp.v);
                        worst = worst.max(e);
                        ss += e * e;
                        both += 1;
                    }
                }
                let std = |e: &[f64]| {
                    let n = e.len().max(1) as f64;
                    let mean = e.iter().sum::<f64>() / n;
                    (e.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / n).sqrt()
                };
                println!(
                    "{:<28} {:>5.1}% {:>6} {:>9.2} {:>6}/{:<6} {:>11.2e} {:>11.2e} {:>10.5} {:>10.5}",
                    name,
                    100.0 * noise,
                    order,
                    iterations as f64 / n as f64,
                    both,
                    n,
                    (ss / both.max(1) as f64).sqrt(),
                    worst,
                    std(&errors),
                    std(&tight_errors)
                );
            }
        }
    }
}
