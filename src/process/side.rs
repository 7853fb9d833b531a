//! One side frame: the curvature of the bent strip ([`measure_side_view`] with the default
//! options) and its overlay (`overlay.png`).
//!
//! Curvatures are in 1/px here, positive when the strip bows toward the top of the image; the
//! capture's scale turns them into 1/mm when the capture is finished ([`super::finalise`]).

use super::capture::CaptureFrame;
use super::record::{base_record, FrameRecord};
use crate::compare::serde_nan;
use crate::curvature::{measure_side_view, overlay::overlay_png, CurvatureOptions};
use crate::error::Result;
use crate::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Results of a side frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideResult {
    /// Chord between the root and the free end (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub chord_px: f64,
    /// Dome height, positive toward the top of the image (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub dome_px: f64,
    /// Curvature from chord and dome (1/px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub curvature_per_px: f64,
    /// Curvature of the circle fitted to the centre line (1/px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub circle_curvature_per_px: f64,
    /// RMS residual of the circle fit (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub circle_rms_px: f64,
    /// The circle fit's residual exceeds the curvature options' limit.
    pub non_circular: bool,
    /// Median strip thickness (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub thickness_px: f64,
}

/// Processes one side frame from its bytes; returns the record (written) and timings.
pub(super) fn side_frame(
    f: &CaptureFrame,
    dir: &Path,
    bytes: &[u8],
    hash: &str,
) -> Result<(FrameRecord, serde_json::Value)> {
    let t0 = Instant::now();
    let img = crate::image::decode(&f.file, bytes, f.depth())?.image;
    let m = measure_side_view(&img, &CurvatureOptions::default())?;
    let measure_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    write_atomic(&dir.join("overlay.png"), &overlay_png(&img, &m)?)?;
    let mut rec = base_record(f, "ok", hash);
    rec.outputs = vec!["overlay.png".into()];
    rec.side = Some(SideResult {
        chord_px: m.chord_px,
        dome_px: m.dome_px,
        curvature_per_px: m.curvature_per_px,
        circle_curvature_per_px: m.circle.curvature_per_px,
        circle_rms_px: m.circle.rms_residual_px,
        non_circular: m.non_circular,
        thickness_px: m.thickness_px,
    });
    Ok((
        rec,
        serde_json::json!({ "measure_s": measure_s, "write_s": t1.elapsed().as_secs_f64(),
                            "total_s": t0.elapsed().as_secs_f64() }),
    ))
}
