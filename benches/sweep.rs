//! The settings sweep on its default grid (800 x 600 px analytic frames): run time versus error
//! of subset, step, interpolation, pre-filter, tolerance and strain window/order, the Pareto
//! front of each error and where the defaults sit on it (see `dicurve::sweep` for the math).
//!
//! `cargo bench --bench sweep` writes `sweep.csv`, the charts and `summary.md` to
//! `target/sweep/` (or `$DICURVE_SWEEP_OUT`) and prints the summary; no assertions. The same as
//! `dicurve sweep -o DIR`.

use dicurve::io::{create_dir, write_atomic};
use dicurve::sweep::{charts, run_sweep, summary_markdown, sweep_csv, SweepGrid};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // `cargo bench` passes `--bench`; ignore arguments
    let dir = std::env::var_os("DICURVE_SWEEP_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/sweep"));
    create_dir(&dir)?;
    let report = run_sweep(&SweepGrid::full(), |line| eprintln!("{line}"))?;
    write_atomic(&dir.join("sweep.csv"), sweep_csv(&report.rows).as_bytes())?;
    for (name, png) in charts(&report.rows)? {
        write_atomic(&dir.join(name), &png)?;
    }
    let summary = summary_markdown(&report);
    write_atomic(&dir.join("summary.md"), summary.as_bytes())?;
    println!("{summary}");
    println!("wrote {}", dir.display());
    Ok(())
}
