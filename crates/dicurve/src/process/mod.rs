//! `process`: every result of a capture folder, resumable and reproducible.
//!
//! Order of work (the capture order, [`crate::process::capture`]): front frames by field, each
//! correlated against the reference with the displacement of the previous successful front
//! frame as the initial guess, scaled by `(Φ0/Φ0_prev)²` since strain grows with ε_el ∝ Φ0²
//! (read back from that frame's `guess.bin`, so the guess is the same whether that frame was
//! computed in this run or an earlier one), then strain, the
//! exports, E_yy profiles along the stiffener lines; then side frames (curvature). Side views
//! never enter DIC and front views never enter the curvature path.
//!
//! Every frame's outputs go to `OUT/<view>/<id>/`, each written atomically, then `timings.json`,
//! then the completion record `done.json` last, holding the frame's results and a 64-bit
//! FNV-1a hash of the settings (as JSON) and the input bytes (frame, reference, mask, and the
//! `guess.bin` it was seeded from, so a changed previous frame recomputes the next) and the size
//! and content hash of every output ([`checks`]). A frame whose record exists with the same
//! hash and whose outputs all match their size and hash is not recomputed (unless `force`); one
//! whose outputs do not (0-byte, truncated, changed, among them the `guess.bin` the next frame
//! is seeded from) is recomputed with a note. A killed run therefore leaves only complete
//! frames behind, and a rerun finishes the rest. A frame that fails leaves `failed.json` (never trusted for skipping).
//!
//! Finishing ([`finalise`]) works from the records alone: model fit (α by least squares,
//! [`crate::model`]), FE comparisons ([`crate::compare`]), `curvature.csv`, `summary.json` and
//! `report.html`. Wall-clock timings appear only in `timings.json` files and `summary.json`;
//! every other output is a function of the inputs and settings.
//!
//! Sharding: `shard = (k, n)` (1-based k) processes the frames whose index in the capture
//! order is `≡ k − 1 (mod n)`, writes `shard-k-of-n.json` instead of the summary and report,
//! and [`merge`] joins shard outputs. Within a shard the initial guess comes from the previous
//! front frame of the same shard. With `[dic] reference = "incremental"` or `"auto"` every front
//! frame may be correlated against an earlier one ([`crate::correlate::tracking`]; its field is
//! still given at the reference's grid points, and its `chain.bin` carries it to the next), so
//! such a capture is one chain and is refused with `--shard`.
//!
//! The parts: [`capture`] (the capture folder: discovery, manifest, fields from file names),
//! `record` (the frame record, the settings and input hash, up-to-date checks), `guess` (the
//! initial guess between front frames), `front` and `side` (one frame of each view), `finalise`
//! (model fit, FE comparison, `curvature.csv`, `summary.json`, `report.html`), `metrology`
//! (the specification table and the out-of-plane bounds), `report_data`
//! (the report's data from the records) and `merge` (joining shards). [`process`] here runs
//! the frames in order.

pub mod capture;
mod chain;
pub(crate) mod checks;
mod curvature_row;
pub(crate) mod fe_fields;
mod file_names;
mod finalise;
mod front;
mod guess;
mod manifest;
mod merge;
mod metrology;
pub(crate) mod parameters;
mod record;
mod report_data;
mod report_fields;
mod results;
mod sequence;
mod side;
mod view;

pub use curvature_row::CurvatureRow;
pub use finalise::finalise;
pub use guess::{guess_ratio, next_guess};
pub use merge::merge;
pub use record::{correlate_options, Fnv, FrameRecord, FrameRun};
pub use results::{FrontResult, LineProfile, SideResult};

use crate::correlate::Mask;
use crate::error::{Error, Result};
use crate::image::DepthOverride;
use crate::io::{create_dir, write_atomic};
use crate::output::guard::{claim, Claim};
use crate::output::lock::remove_stale_temps;
use capture::{Capture, View};
use front::{front_frame, Shared};
use record::{
    base_record, done_bytes, frame_dir, front_settings, js, read_bytes, read_json, side_settings,
    up_to_date, verify, Verdict,
};
use serde::Serialize;
use side::side_frame;
use std::path::PathBuf;
use std::time::Instant;

/// What `process` (and `merge`) write at the top of the output folder.
pub(crate) const OUTPUT_NAMES: [&str; 10] = [
    "capture.json",
    "summary.json",
    "report.html",
    "curvature.csv",
    "segments.csv",
    "probes.csv",
    "noise_map.png",
    "front.vtk.series",
    "front",
    "side",
];

/// [`OUTPUT_NAMES`], the `comparison_<line>.csv` of each FE profile of `c` and a shard's
/// `shard-K-of-N.json`.
pub(crate) fn output_names(c: &Capture, shard: Option<(usize, usize)>) -> Vec<String> {
    let mut v: Vec<String> = OUTPUT_NAMES.iter().map(|s| s.to_string()).collect();
    v.extend(
        c.fe_profiles
            .iter()
            .map(|p| format!("comparison_{}.csv", front::sanitize(&p.line))),
    );
    if let Some((k, n)) = shard {
        v.push(format!("shard-{k}-of-{n}.json"));
    }
    v
}

/// How `process` runs.
#[derive(Clone, Debug, Default)]
pub struct ProcessOptions {
    /// The output folder.
    pub out: PathBuf,
    /// Recompute every frame, also those that are up to date, and write into a non-empty
    /// folder that is not a dicurve output folder ([`crate::output::guard`]).
    pub force: bool,
    /// (k, n), 1-based k: process only shard k of n.
    pub shard: Option<(usize, usize)>,
    /// Set (from another thread) to stop the run before its next frame: `process` then
    /// returns [`Error::Cancelled`], releases the output folder, and keeps the frames finished
    /// so far, which a rerun skips as after a killed run. `None`: runs to the end.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// One progress event.
#[derive(Clone, Debug, Serialize)]
pub struct Progress {
    /// 1-based position among the frames this run handles.
    pub index: usize,
    /// The number of frames this run handles.
    pub total: usize,
    /// The frame's file (empty for `finalise`).
    pub file: String,
    /// The frame's view.
    pub view: View,
    /// correlate, curvature, frame, warning or finalise.
    pub stage: String,
    /// start, done, skipped (up to date), failed; for the stage `warning` (a frame's result is
    /// written but poor, as in `summary.json`'s warnings) empty.
    pub state: String,
    /// How long the stage took (s), when done.
    pub seconds: Option<f64>,
    /// A note: the error of a failed frame, `reference frame`.
    pub message: Option<String>,
}

/// The outcome of `process` (or `merge`).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Frames handled.
    pub frames: usize,
    /// Frames computed (ok) in this run.
    pub recomputed: usize,
    /// Frames that failed.
    pub failed: usize,
    /// Wall-clock time of the run (s).
    pub total_s: f64,
    /// `report.html` (none for a shard).
    pub report: Option<PathBuf>,
    /// `summary.json`, or a shard's `shard-k-of-n.json`.
    pub summary: PathBuf,
    /// The warnings of `summary.json` (a shard: those of its frames), in its order.
    pub warnings: Vec<String>,
    /// `FILE: problem` of each failed frame.
    pub failures: Vec<String>,
}

/// `FILE: problem` of each failed frame of `runs`.
pub(crate) fn failures(runs: &[FrameRun]) -> Vec<String> {
    runs.iter()
        .filter(|r| r.record.status == "failed")
        .map(|r| {
            let e = r.record.error.as_deref().unwrap_or("failed");
            if e.contains(&r.record.file) {
                e.to_string()
            } else {
                format!("{}: {e}", r.record.file)
            }
        })
        .collect()
}

/// The `warnings` of a written `summary.json`.
pub(crate) fn summary_warnings(summary: &std::path::Path) -> Vec<String> {
    read_json::<serde_json::Value>(summary)
        .and_then(|j| serde_json::from_value(j["warnings"].clone()).ok())
        .unwrap_or_default()
}

/// Runs `process` on a resolved capture. `progress` receives one event per stage.
pub fn process(
    c: &Capture,
    o: &ProcessOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunSummary> {
    let t0 = Instant::now();
    if let Some((k, n)) = o.shard {
        if n == 0 || k == 0 || k > n {
            return Err(Error::param(format!(
                "shard {k}/{n}: expected K/N with 1 <= K <= N"
            )));
        }
        // a shard holds every n-th frame: it would cut the chain of an updated reference
        if n > 1 && c.dic.reference != crate::correlate::tracking::ReferenceMode::Fixed {
            return Err(Error::param(format!(
                "--shard with [dic] reference = \"{}\": an incremental or auto sequence is one \
                 chain of frames, each correlated against an earlier one, and a shard would \
                 split it; process it without --shard",
                serde_json::to_value(c.dic.reference)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default()
            )));
        }
    }
    let _lock = claim(&Claim {
        command: "process",
        out: &o.out,
        inputs: c.inputs.clone(),
        scanned: c.scanned_folders(),
        names: output_names(c, o.shard),
        force: o.force,
        shard: o.shard,
    })?;
    write_atomic(&o.out.join("capture.json"), &js(c)?)?;
    let mine: Vec<usize> = (0..c.frames.len())
        .filter(|&i| o.shard.is_none_or(|(k, n)| i % n == k - 1))
        .collect();
    let total = mine.len();
    let fs = front_settings(c)?;
    let ss = side_settings(c)?;
    let mut shared = Shared {
        reference: None,
        reference_stats: None,
        mask: None,
        prepared: None,
    };
    let needs_front = mine.iter().any(|&i| c.frames[i].view == View::Front);
    if needs_front {
        if let Some(r) = c.reference {
            shared.reference = Some((read_bytes(&c.dir.join(&c.frames[r].file))?, None));
        }
        if let Some(mp) = &c.dic.mask {
            let p = c.dir.join(mp);
            let b = read_bytes(&p)?;
            let img = crate::image::decode(&p.display().to_string(), &b, DepthOverride::Auto)?;
            shared.mask = Some((b, Mask::from_image(&img.image)));
        }
    }
    let mut runs: Vec<FrameRun> = Vec::new();
    let mut frame_warnings: Vec<String> = Vec::new();
    let mut last_ok_front: Option<(String, PathBuf, Option<f64>)> = None;
    // the previous successful front frame, for an incremental or auto sequence
    let mut prior: Option<front::PriorFront> = None;
    for (pos, &i) in mine.iter().enumerate() {
        let f = &c.frames[i];
        if o.cancel
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
        {
            return Err(Error::Cancelled(format!(
                "process cancelled before {} ({} of {total} frames done); a rerun finishes the rest",
                f.file, pos
            )));
        }
        let dir = frame_dir(&o.out, f);
        let mut emit = |stage: &str, state: &str, seconds: Option<f64>, message: Option<String>| {
            progress(&Progress {
                index: pos + 1,
                total,
                file: f.file.clone(),
                view: f.view,
                stage: stage.into(),
                state: state.into(),
                seconds,
                message,
            })
        };
        let tf = Instant::now();
        let result: Result<(FrameRecord, Option<serde_json::Value>, bool)> = (|| {
            // temporary files of a killed run, also in folders whose frame is not recomputed
            // (the reference's done.json cut short is rewritten, not recomputed)
            remove_stale_temps(&dir);
            if let Some(e) = &f.error {
                return Err(Error::Capture(e.clone()));
            }
            if Some(i) == c.reference {
                let mut h = Fnv::default();
                h.part(&fs);
                if let Some((b, _)) = &shared.reference {
                    h.part(b);
                }
                let rec = base_record(f, "reference", &h.hex());
                if o.force || up_to_date(&dir, &rec.hash).is_none() {
                    create_dir(&dir)?;
                    write_atomic(&dir.join("done.json"), &done_bytes(&dir, &rec)?)?;
                }
                return Ok((rec, None, false));
            }
            let bytes = read_bytes(&c.dir.join(&f.file))?;
            let guess: Option<(String, Vec<u8>, f64)> = match (&last_ok_front, f.view) {
                (Some((id, p, prev)), View::Front) => std::fs::read(p)
                    .ok()
                    .map(|b| (id.clone(), b, guess_ratio(*prev, f.field_mv_per_m))),
                _ => None,
            };
            let mut h = Fnv::default();
            match f.view {
                View::Front => {
                    h.part(&fs);
                    if let Some((b, _)) = &shared.reference {
                        h.part(b);
                    }
                    if let Some((b, _)) = &shared.mask {
                        h.part(b);
                    }
                    // in a sequence, the frame it is correlated against and its field are
                    // inputs too
                    if c.dic.reference != crate::correlate::tracking::ReferenceMode::Fixed {
                        match &prior {
                            Some(p) => {
                                h.part(p.file.as_bytes());
                                h.part(p.against.as_deref().unwrap_or("").as_bytes());
                                h.part(&std::fs::read(p.dir.join("chain.bin")).unwrap_or_default());
                            }
                            None => h.part(b"first of the sequence"),
                        }
                    }
                    // the initial guess is an input too: a changed previous frame recomputes
                    // this one
                    match &guess {
                        Some((id, g, r)) => {
                            h.part(id.as_bytes());
                            h.part(g);
                            h.part(&r.to_le_bytes());
                        }
                        None => h.part(b"no guess"),
                    }
                }
                View::Side => h.part(&ss),
            }
            h.part(&bytes);
            drop(bytes);
            // a bit depth the manifest states is an input too (the reference's for a front frame)
            if let Some(d) = &f.bit_depth {
                h.part(d.as_bytes());
            }
            if f.view == View::Front {
                if let Some(d) = c.reference.and_then(|r| c.frames[r].bit_depth.as_ref()) {
                    h.part(b"reference depth");
                    h.part(d.as_bytes());
                }
            }
            let hash = h.hex();
            if !o.force {
                match verify(&dir, &hash) {
                    Verdict::Fresh(r) => {
                        let t = read_json(&dir.join("timings.json"));
                        return Ok((*r, t, false));
                    }
                    // never trusted: recomputed, and the user told why
                    Verdict::Changed(why) => emit(
                        "frame",
                        "recompute",
                        None,
                        Some(format!("{why}; recomputing the frame")),
                    ),
                    Verdict::Stale => {}
                }
            }
            create_dir(&dir)?;
            remove_stale_temps(&dir);
            let _ = std::fs::remove_file(dir.join("done.json"));
            let _ = std::fs::remove_file(dir.join("failed.json"));
            let (mut rec, timings) = match f.view {
                View::Front => {
                    let g = guess
                        .as_ref()
                        .map(|(id, b, r)| (id.as_str(), b.as_slice(), *r));
                    front_frame(c, f, &dir, &mut shared, g, prior.as_ref(), &hash, &mut emit)?
                }
                View::Side => {
                    emit("curvature", "start", None, None);
                    let bytes = read_bytes(&c.dir.join(&f.file))?;
                    side_frame(c, f, &dir, &bytes, &hash)?
                }
            };
            write_atomic(&dir.join("timings.json"), &js(&timings)?)?;
            rec.outputs.push("timings.json".into());
            write_atomic(&dir.join("done.json"), &done_bytes(&dir, &rec)?)?;
            Ok((rec, Some(timings), true))
        })();
        match result {
            Ok((rec, timings, recomputed)) => {
                if rec.view == View::Front && rec.status == "ok" {
                    last_ok_front =
                        Some((rec.id.clone(), dir.join("guess.bin"), rec.field_mv_per_m));
                    prior = Some(front::PriorFront {
                        file: rec.file.clone(),
                        dir: dir.clone(),
                        against: rec
                            .front
                            .as_ref()
                            .and_then(|fr| fr.correlated_against.clone()),
                    });
                }
                let state = if recomputed || rec.status == "reference" {
                    "done"
                } else {
                    "skipped"
                };
                let msg = (rec.status == "reference").then(|| "reference frame".to_string());
                emit("frame", state, Some(tf.elapsed().as_secs_f64()), msg);
                for w in rec.front.iter().flat_map(|fr| &fr.warnings) {
                    let w = format!("{}: {w}", rec.file);
                    emit("warning", "", None, Some(w.clone()));
                    frame_warnings.push(w);
                }
                runs.push(FrameRun {
                    record: rec,
                    recomputed,
                    timings,
                });
            }
            Err(e) => {
                let mut rec = base_record(f, "failed", "");
                rec.error = Some(e.to_string());
                if create_dir(&dir).is_ok() {
                    let _ = write_atomic(&dir.join("failed.json"), &js(&rec)?);
                }
                emit("frame", "failed", None, Some(e.to_string()));
                runs.push(FrameRun {
                    record: rec,
                    recomputed: true,
                    timings: None,
                });
            }
        }
    }
    let failed = runs.iter().filter(|r| r.record.status == "failed").count();
    let recomputed = runs
        .iter()
        .filter(|r| r.recomputed && r.record.status == "ok")
        .count();
    let process_s = t0.elapsed().as_secs_f64();
    if let Some((k, n)) = o.shard {
        let p = o.out.join(format!("shard-{k}-of-{n}.json"));
        write_atomic(
            &p,
            &js(&serde_json::json!({ "shard": [k, n], "frames": runs, "process_s": process_s }))?,
        )?;
        return Ok(RunSummary {
            frames: runs.len(),
            recomputed,
            failed,
            total_s: t0.elapsed().as_secs_f64(),
            report: None,
            summary: p,
            warnings: frame_warnings,
            failures: failures(&runs),
        });
    }
    progress(&Progress {
        index: total,
        total,
        file: String::new(),
        view: View::Front,
        stage: "finalise".into(),
        state: "start".into(),
        seconds: None,
        message: None,
    });
    let (summary, report) = finalise(c, &o.out, &runs, process_s)?;
    Ok(RunSummary {
        frames: runs.len(),
        recomputed,
        failed,
        total_s: t0.elapsed().as_secs_f64(),
        report: Some(report),
        warnings: summary_warnings(&summary),
        failures: failures(&runs),
        summary,
    })
}
