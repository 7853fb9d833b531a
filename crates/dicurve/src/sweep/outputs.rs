//! Writing a sweep's results into its output folder: `sweep.csv`, one `time_vs_<metric>.png`
//! per chartable metric, `summary.md` and `sweep.json` (the whole [`SweepReport`]).
//!
//! Every file is written atomically ([`crate::io::write_atomic`]). The chart of a metric this
//! run does not chart (its case was not run, or it has no point to draw) is removed, so that a
//! chart left by an earlier run into the same folder cannot be taken for this run's.

use crate::error::{Error, Result};
use crate::io::{create_dir, write_atomic};
use std::path::Path;

use super::{charts, summary_markdown, sweep_csv, SweepReport, METRICS};

/// The names [`write_outputs`] writes (the charts of every metric, measured or not).
pub fn file_names() -> Vec<String> {
    let mut v: Vec<String> = ["sweep.csv", "summary.md", "sweep.json"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    v.extend(METRICS.iter().map(|m| m.chart_file()));
    v
}

/// Writes the sweep's outputs into `dir` (created if missing; module docs) and returns the
/// text of `summary.md`.
pub fn write_outputs(dir: &Path, report: &SweepReport) -> Result<String> {
    create_dir(dir)?;
    write_atomic(&dir.join("sweep.csv"), sweep_csv(&report.rows).as_bytes())?;
    let charts = charts(&report.rows)?;
    for m in &METRICS {
        // a chart of an earlier run that this one does not measure would be stale
        let name = m.chart_file();
        if !charts.iter().any(|(n, _)| *n == name) {
            let path = dir.join(&name);
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(Error::Remove { path, source: e });
                }
                _ => {}
            }
        }
    }
    for (name, png) in charts {
        write_atomic(&dir.join(name), &png)?;
    }
    let summary = summary_markdown(report);
    write_atomic(&dir.join("summary.md"), summary.as_bytes())?;
    let json = serde_json::to_string_pretty(report).map_err(|e| Error::Encode {
        what: "sweep.json".into(),
        reason: e.to_string(),
    })?;
    write_atomic(&dir.join("sweep.json"), json.as_bytes())?;
    Ok(summary)
}
