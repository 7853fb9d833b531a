//! The per-frame record and what decides whether a frame is up to date.
//!
//! Every frame's outputs go to `OUT/<view>/<id>/`; the record `done.json` ([`FrameRecord`]) is
//! written last and holds the frame's results and a 64-bit FNV-1a hash ([`Fnv`]) of the settings
//! that enter the frame (as JSON: [`front_settings`], [`side_settings`]) and its input bytes. A
//! frame is up to date ([`verify`]) when its record has the same hash and every output it lists
//! is present with the size and content hash recorded beside the record ([`Done`],
//! [`super::checks`]). A frame that fails leaves `failed.json` instead (never trusted for
//! skipping). Files are written atomically through `.name.tmp-PID` temporaries, which
//! [`crate::output::lock::remove_stale_temps`] removes after an interrupted run.

use super::capture::{Capture, CaptureFrame, View};
use super::checks::{mismatch, record_checks, OutputCheck};
use super::results::{FrontResult, SideResult};
use crate::correlate::CorrelateOptions;
use crate::error::{Error, Result};
use crate::strain::StrainOptions;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// 64-bit FNV-1a, the hash of a frame's settings and inputs.
#[derive(Clone, Copy, Debug)]
pub struct Fnv(
    /// The state (the hash so far); starts at the FNV offset basis.
    pub u64,
);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    /// Hashes `bytes` in (xor, then multiply by the FNV prime, per byte).
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    /// Writes the length first, so that concatenations are unambiguous.
    pub fn part(&mut self, bytes: &[u8]) {
        self.write(&(bytes.len() as u64).to_le_bytes());
        self.write(bytes);
    }
    /// The hash as 16 lower-case hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// The per-frame record (`done.json` / `failed.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    /// The frame's path relative to the capture folder.
    pub file: String,
    /// Its output folder name (`OUT/<view>/<id>/`).
    pub id: String,
    /// Front or side view.
    pub view: View,
    /// Applied voltage (kV), when known.
    pub voltage_kv: Option<f64>,
    /// Nominal field Φ0 (MV/m), when known.
    pub field_mv_per_m: Option<f64>,
    /// ok, reference or failed.
    pub status: String,
    /// Why the frame failed.
    pub error: Option<String>,
    /// [`Fnv`] hash (hex) of the settings and inputs the outputs were made from (empty when
    /// failed).
    pub hash: String,
    /// The files written into the frame's folder.
    pub outputs: Vec<String>,
    /// Results of a front frame.
    pub front: Option<FrontResult>,
    /// Results of a side frame.
    pub side: Option<SideResult>,
}

/// What happened to a frame in this run.
#[derive(Clone, Debug, Serialize)]
pub struct FrameRun {
    /// The frame's record.
    pub record: FrameRecord,
    /// Computed in this run (false: up to date from an earlier run, or another shard).
    pub recomputed: bool,
    /// The frame's `timings.json` (none for the reference and failed frames).
    pub timings: Option<serde_json::Value>,
}

/// A record of `f` with `status` and `hash` and no results yet.
pub(super) fn base_record(f: &CaptureFrame, status: &str, hash: &str) -> FrameRecord {
    FrameRecord {
        file: f.file.clone(),
        id: f.id.clone(),
        view: f.view,
        voltage_kv: f.voltage_kv,
        field_mv_per_m: f.field_mv_per_m,
        status: status.into(),
        error: None,
        hash: hash.into(),
        outputs: Vec::new(),
        front: None,
        side: None,
    }
}

/// The output folder of a frame: `OUT/<view>/<id>/`.
pub(super) fn frame_dir(out: &Path, f: &CaptureFrame) -> PathBuf {
    out.join(f.view.name()).join(&f.id)
}

/// The folder of a recorded frame, relative to the output folder (as [`frame_dir`]).
pub(super) fn record_dir(r: &FrameRecord) -> PathBuf {
    Path::new(r.view.name()).join(&r.id)
}

/// Pretty JSON bytes.
pub(super) fn js<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    serde_json::to_vec_pretty(v).map_err(|e| Error::Encode {
        what: "JSON".into(),
        reason: e.to_string(),
    })
}

/// A JSON file read back, or `None` when it is missing or unreadable.
pub(super) fn read_json<T: for<'de> Deserialize<'de>>(p: &Path) -> Option<T> {
    let b = std::fs::read(p).ok()?;
    serde_json::from_slice(&b).ok()
}

/// The correlation settings of a capture ([`DicSettings::correlate_options`]).
///
/// [`DicSettings::correlate_options`]: super::manifest::DicSettings::correlate_options
pub fn correlate_options(c: &Capture) -> CorrelateOptions {
    c.dic.correlate_options()
}

/// The strain settings of a capture.
pub(super) fn strain_options(c: &Capture) -> StrainOptions {
    c.dic.strain_options()
}

/// The strain settings of a capture with the window a frame used (chosen for a target with
/// `strain_window = "auto"`).
pub(super) fn strain_options_at(c: &Capture, window: usize) -> StrainOptions {
    StrainOptions {
        window,
        ..strain_options(c)
    }
}

/// Settings that enter the hash of front frames.
pub(super) fn front_settings(c: &Capture) -> Result<Vec<u8>> {
    js(&serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "correlate": correlate_options(c),
        "strain": strain_options(c),
        "strain_target": c.dic.strain_target(),
        "formats": c.dic.formats,
        "fields": c.dic.fields,
        "reference_mode": c.dic.reference,
        "maps_on": c.dic.maps_on,
        "shapes": c.dic.shapes,
        "scale": c.scale_px_per_mm,
        "lines": c.stiffener_lines,
        "probes": c.probes,
        "fe_fields": c.fe_fields,
        "fe_origin_px": c.fe_origin_px,
    }))
}

/// Settings that enter the hash of side frames.
pub(super) fn side_settings(c: &Capture) -> Result<Vec<u8>> {
    js(&serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "curvature": "default options",
        "side": c.side,
        "scale": c.scale_px_per_mm,
    }))
}

/// A file's bytes.
pub(super) fn read_bytes(p: &Path) -> Result<Vec<u8>> {
    std::fs::read(p).map_err(|e| Error::io(p, e))
}

/// `done.json`: the frame's record and the size and hash of each output it lists
/// ([`super::checks`]).
#[derive(Serialize, Deserialize)]
pub(super) struct Done {
    /// The record (its fields at the top level of the file).
    #[serde(flatten)]
    pub record: FrameRecord,
    /// Every listed output but `timings.json`, as written.
    #[serde(default)]
    pub checks: Vec<OutputCheck>,
}

/// `done.json` of `rec`, whose outputs are in `dir`: the record with the checks of its outputs
/// read back from the disk.
pub(super) fn done_bytes(dir: &Path, rec: &FrameRecord) -> Result<Vec<u8>> {
    let checks = record_checks(dir, &rec.outputs).ok_or_else(|| {
        Error::Capture(format!(
            "{}: an output of the frame cannot be read back",
            dir.display()
        ))
    })?;
    js(&Done {
        record: rec.clone(),
        checks,
    })
}

/// Whether a frame's earlier outputs can be kept.
pub(super) enum Verdict {
    /// `done.json` has this hash and every output matches its check.
    Fresh(Box<FrameRecord>),
    /// `done.json` has this hash but an output does not match: why.
    Changed(String),
    /// No record, or one of other settings or inputs.
    Stale,
}

/// The verdict on the frame in `dir` for the settings and inputs `hash`.
pub(super) fn verify(dir: &Path, hash: &str) -> Verdict {
    let Some(d) = read_json::<Done>(&dir.join("done.json")) else {
        return Verdict::Stale;
    };
    if d.record.hash != hash {
        return Verdict::Stale;
    }
    match mismatch(dir, &d.record.outputs, &d.checks) {
        None => Verdict::Fresh(Box::new(d.record)),
        Some(why) => Verdict::Changed(why),
    }
}

/// The frame's record when it is up to date ([`verify`]).
pub(super) fn up_to_date(dir: &Path, hash: &str) -> Option<FrameRecord> {
    match verify(dir, hash) {
        Verdict::Fresh(r) => Some(*r),
        _ => None,
    }
}
