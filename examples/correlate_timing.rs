//! The library's time for one pair: `correlate` and `compute_strain` with the default settings
//! on two frame files, run N times on the decoded frames; prints each run and the median (s).
//! The Python binding's time for the same calls is `python/examples/bench_correlate.py`
//! (BENCHMARKS.md, "The Python binding").
//!
//! `cargo run --release --example correlate_timing -- REF DEF [RUNS]`

use dicurve::{
    compute_strain, correlate, read_frame, CorrelateOptions, DepthOverride, StrainOptions,
};
use std::time::Instant;

fn main() -> dicurve::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let (Some(r), Some(d)) = (a.first(), a.get(1)) else {
        eprintln!("usage: correlate_timing REF DEF [RUNS]");
        std::process::exit(2);
    };
    let runs: usize = a.get(2).and_then(|n| n.parse().ok()).unwrap_or(7);
    let (r, d) = (
        read_frame(r.as_ref(), DepthOverride::Auto)?,
        read_frame(d.as_ref(), DepthOverride::Auto)?,
    );
    let opts = CorrelateOptions::default();
    let mut times = Vec::new();
    for k in 0..runs {
        let t0 = Instant::now();
        let c = correlate(&r.image, &d.image, &opts, None, None)?;
        let s = compute_strain(&c.field, &StrainOptions::default(), opts.subset)?;
        let t = t0.elapsed().as_secs_f64();
        println!(
            "run {k}: {t:.4} s ({} of {} points ok, {} strains)",
            c.field.valid_count(),
            c.field.points.len(),
            s.values.len()
        );
        times.push(t);
    }
    times.sort_by(f64::total_cmp);
    println!("median of {runs}: {:.4} s", times[runs / 2]);
    Ok(())
}
