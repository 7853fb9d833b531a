//! `merge`: joins the outputs of `--shard K/N` runs into one.
//!
//! The frame folders of the other outputs are copied into the destination where it has no
//! complete frame (`done.json`) of that name yet, `done.json` last, so a copy cut short is not
//! taken for a complete frame. Then the records of every frame of the capture (`capture.json`)
//! are read back, a frame that no shard processed counting as failed, and the capture is
//! finished from them ([`finalise`]).

use super::capture::Capture;
use super::finalise::finalise;
use super::record::{base_record, frame_dir, read_bytes, read_json, FrameRecord, FrameRun};
use super::RunSummary;
use crate::error::{Error, Result};
use crate::io::{create_dir, write_atomic};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Joins shard outputs: frame folders of `others` are copied into `dest` (when missing there),
/// then the summary, curvature table and report are made from the records in `dest`.
pub fn merge(dest: &Path, others: &[PathBuf]) -> Result<RunSummary> {
    let t0 = Instant::now();
    // the destination is a process output (its capture.json is checked below): no marker rule
    let _lock = crate::output::guard::claim(&crate::output::guard::Claim {
        command: "merge",
        out: dest,
        inputs: Vec::new(),
        scanned: Vec::new(),
        names: super::OUTPUT_NAMES.iter().map(|s| s.to_string()).collect(),
        force: true,
        shard: None,
    })?;
    for o in others {
        if o == dest {
            continue;
        }
        for view in ["front", "side"] {
            let Ok(rd) = std::fs::read_dir(o.join(view)) else {
                continue;
            };
            for e in rd.flatten() {
                let target = dest.join(view).join(e.file_name());
                if target.join("done.json").is_file() {
                    continue;
                }
                create_dir(&target)?;
                for fe in std::fs::read_dir(e.path())
                    .map_err(|er| Error::io(e.path(), er))?
                    .flatten()
                {
                    let n = fe.file_name().to_string_lossy().to_string();
                    if n.starts_with('.') || n == "done.json" {
                        continue;
                    }
                    write_atomic(&target.join(&n), &read_bytes(&fe.path())?)?;
                }
                let done = e.path().join("done.json");
                if done.is_file() {
                    write_atomic(&target.join("done.json"), &read_bytes(&done)?)?;
                }
            }
        }
    }
    let cj = dest.join("capture.json");
    let c: Capture = read_json(&cj).ok_or_else(|| {
        Error::Capture(format!(
            "{}: missing or unreadable (is this a dicurve process output?)",
            cj.display()
        ))
    })?;
    let mut runs = Vec::new();
    for f in &c.frames {
        let dir = frame_dir(dest, f);
        let rec: Option<FrameRecord> =
            read_json(&dir.join("done.json")).or_else(|| read_json(&dir.join("failed.json")));
        let rec = rec.unwrap_or_else(|| {
            let mut r = base_record(f, "failed", "");
            r.error = Some("not processed by any shard".into());
            r
        });
        runs.push(FrameRun {
            timings: read_json(&dir.join("timings.json")),
            record: rec,
            recomputed: false,
        });
    }
    let failed = runs.iter().filter(|r| r.record.status == "failed").count();
    let (summary, report) = finalise(&c, dest, &runs, f64::NAN)?;
    Ok(RunSummary {
        failures: super::failures(&runs),
        warnings: super::summary_warnings(&summary),
        frames: runs.len(),
        recomputed: 0,
        failed,
        total_s: t0.elapsed().as_secs_f64(),
        report: Some(report),
        summary,
    })
}
