//! Coverage and honesty of the correlation on real-looking patterns: for dense blobs and sparse
//! flat dots (coverage 0.25–0.6, dot σ 1.5–3 px, contrast 15–40 %), noise 0 / 0.5 / 1 % and three
//! motions, the share of interior points that are ok, why the others are not, and how far the ok
//! ones are off (px and in units of their predicted σ); then the predicted σ of u against the
//! empirical error over noise 0.25–2 % for dense, sparse and low-contrast speckle.
//! `cargo bench --bench coverage` (tables on stdout, no assertions; `tests/coverage.rs`
//! asserts). 600 x 450 px frames, 14-bit, default settings.

#[path = "../tests/common/coverage.rs"]
mod coverage;
#[path = "../tests/common/truth.rs"]
mod truth;

use coverage::*;
use dicurve::correlate::CorrelateOptions;

const SIZE: (usize, usize) = (600, 450);

fn main() {
    let opts = CorrelateOptions::default();
    let only_sigma = std::env::args().any(|a| a == "sigma");
    if !only_sigma {
        coverage_table(&opts);
    }
    sigma_table(&opts);
}

fn coverage_table(opts: &CorrelateOptions) {
    println!(
        "## Coverage (600 x 450 px, 14-bit, default settings: subset 15 px, growing up to {} px)\n",
        opts.largest_subset()
    );
    println!("| pattern | noise | motion | ok / interior | not ok | border band ok | grown | RMS error px | worst px (its subset) | worst / σ | > 0.5 px | > 6σ |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut patterns = vec![dense()];
    patterns.extend(sparse_patterns());
    for p in &patterns {
        for noise in [0.0, 0.005, 0.01] {
            for m in Motion::ALL {
                let o = run(p, m, noise, 7, SIZE, opts);
                println!(
                    "| {} | {:.1} % | {} | {} | {} | {} | {} | {:.4} | {:.3} ({}) | {:.1} | {} | {} |",
                    p.name,
                    noise * 100.0,
                    m.name(),
                    o.ok_of_interior(),
                    o.failed_line(),
                    o.border_line(),
                    o.grown,
                    o.rms,
                    o.max_err,
                    o.worst_subset,
                    o.max_z,
                    o.over_half,
                    o.over_6sigma
                );
            }
        }
    }
}

fn sigma_table(opts: &CorrelateOptions) {
    println!(
        "\n## Predicted σ_u against the empirical RMS error (translation, 4 bins of equal count)\n"
    );
    println!("| pattern | noise | ok | bins: median predicted σ_u px → empirical RMS px (ratio) | median ratio |");
    println!("|---|---|---|---|---|");
    let low = dicurve::synth::SpeckleParams {
        low: 0.4,
        high: 0.6,
        ..Default::default()
    };
    let kinds = [
        dense(),
        dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5),
        Pattern {
            name: "dense low contrast c20",
            speckle: low,
        },
    ];
    for p in &kinds {
        for noise in [0.0025, 0.005, 0.01, 0.02] {
            let o = run(p, Motion::Translation, noise, 9, SIZE, opts);
            let bins = sigma_bins(&o.pairs, 4);
            let mut ratios: Vec<f64> = bins.iter().map(|b| b.1 / b.0).collect();
            let text: Vec<String> = bins
                .iter()
                .map(|b| format!("{:.4} → {:.4} ({:.2})", b.0, b.1, b.1 / b.0))
                .collect();
            ratios.sort_by(f64::total_cmp);
            let med = if ratios.is_empty() {
                f64::NAN
            } else {
                0.5 * (ratios[(ratios.len() - 1) / 2] + ratios[ratios.len() / 2])
            };
            println!(
                "| {} | {:.2} % | {:.1} % | {} | {:.2} |",
                p.name,
                noise * 100.0,
                100.0 * o.ok_share(),
                text.join("; "),
                med
            );
        }
    }
}
