//! `--subset auto` against fixed subsets (issue 39): for each pattern, noise and target σ
//! `t`, the automatic subset's share of interior u and v components within 2.576 t of the
//! truth, its RMS error over t, its largest reported σ over t and its median subset; beside it
//! the smallest fixed subset (no growth, the same precision rule) that reaches the same share,
//! and the time of both. Cases: [`tests/common/auto_subset.rs`](../tests/common/auto_subset.rs).
//!
//! `cargo bench --bench auto_subset` (`AUTO_QUICK=1`: one pattern, one noise)

#[path = "../tests/common/auto_subset.rs"]
mod auto_subset;
#[path = "../tests/common/coverage.rs"]
mod coverage;
#[path = "../tests/common/truth.rs"]
mod truth;

use auto_subset::{judge, pair, smallest_fixed, Judged};
use coverage::{dense, dots, Pattern};
use dicurve::correlate::CorrelateOptions;
use std::time::Instant;

fn main() {
    let quick = std::env::var_os("AUTO_QUICK").is_some();
    let mut patterns: Vec<Pattern> = vec![
        dense(),
        dots("dots 25 % σ1.5 c15", 0.25, 1.5, 0.3, 0.45),
        dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5),
    ];
    let mut noises = vec![0.005, 0.01, 0.02];
    if quick {
        patterns.truncate(1);
        noises.truncate(1);
    }
    println!(
        "| pattern | noise | target σ | auto: within 2.576 t | RMS / t | worst σ / t | median subset | auto s | smallest fixed with that share | its within | fixed s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for p in &patterns {
        for &noise in &noises {
            let (r, d, truth) = pair(p, noise, 11);
            for t in [0.01, 0.02, 0.05] {
                let t0 = Instant::now();
                let a: Judged = judge(&r, &d, &truth, &CorrelateOptions::auto(t), t);
                let ta = t0.elapsed().as_secs_f64();
                let t1 = Instant::now();
                let f = smallest_fixed(&r, &d, &truth, t, a.within);
                let tf = t1.elapsed().as_secs_f64();
                let (fs, fw) = match f {
                    Some((s, j)) => (format!("{s} px"), format!("{:.2} %", 100.0 * j.within)),
                    None => ("none up to 41 px".into(), "–".into()),
                };
                println!(
                    "| {} | {:.1} % | {t} px | {:.2} % ({}/{} ok) | {:.2} | {:.2} | {} px | {ta:.2} | {fs} | {fw} | {tf:.2} (all tried) |",
                    p.name,
                    100.0 * noise,
                    100.0 * a.within,
                    a.ok,
                    a.interior,
                    a.rms_over_t,
                    a.worst_sigma_over_t,
                    a.median_subset,
                );
            }
        }
    }
}
