//! The settings sweep on its default grid (800 x 600 px analytic frames): run time versus error
//! of subset, step, interpolation, pre-filter, tolerance and strain window/order, the Pareto
//! front of each error and where the defaults sit on it (see `dicurve::sweep` for the math).
//!
//! `cargo bench --bench sweep` writes `sweep.csv`, the charts, `summary.md` and `sweep.json` to
//! `target/sweep/` (or `$DICURVE_SWEEP_OUT`) and prints the summary; no assertions. The same as
//! `dicurve sweep -o DIR`.

use dicurve::sweep::{run_sweep, write_outputs, SweepGrid};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // `cargo bench` passes `--bench`; ignore arguments
    let dir = std::env::var_os("DICURVE_SWEEP_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/sweep"));
    let report = run_sweep(&SweepGrid::full(), |line| eprintln!("{line}"))?;
    let summary = write_outputs(&dir, &report)?;
    println!("{summary}");
    println!("wrote {}", dir.display());
    Ok(())
}
