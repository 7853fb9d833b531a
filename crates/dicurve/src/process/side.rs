//! One side frame: the curvature of the bent strip ([`measure_side_view`] with the default
//! options and the capture's κ(s) window) with its σ from the frame's pixel noise
//! ([`curvature_sigma`], [`DEFAULT_SAMPLES`] replicas), the mean curvature of the stated stiffener segments,
//! and its outputs: `overlay.png` (with the curvature comb and the segment joints),
//! `overlay_thumb.png` (at most [`THUMB_WIDTH`] px wide, for the report) and
//! `kappa_profile.csv` ([`crate::output::kappa_profile_csv`]).
//!
//! Curvatures are in 1/px here, positive when the strip bows toward the top of the image; the
//! capture's scale turns them into 1/mm when the capture is finished ([`super::finalise`]). The
//! record keeps κ(s) every [`PROFILE_STEP_PX`] px of arc for the report's chart.

use super::capture::{Capture, CaptureFrame};
use super::record::{base_record, FrameRecord};
use super::results::SideResult;
use crate::curvature::overlay::overlay_rgb;
use crate::curvature::uncertainty::{curvature_sigma, DEFAULT_SAMPLES};
use crate::curvature::{measure_side_view, segment_means, CurvatureOptions};
use crate::error::Result;
use crate::io::write_atomic;
use std::path::Path;
use std::time::Instant;

/// Seed of the σ bootstrap's noise (the same for every frame: the σ is reproducible).
pub(crate) const SIGMA_SEED: u64 = 0x51de_5eed;

/// Width limit of the overlay thumbnail (px).
pub(crate) const THUMB_WIDTH: usize = 480;
/// Arc length between the κ(s) samples the record keeps (px).
pub(crate) const PROFILE_STEP_PX: f64 = 5.0;

/// Processes one side frame from its bytes; returns the record (written) and timings.
pub(super) fn side_frame(
    c: &Capture,
    f: &CaptureFrame,
    dir: &Path,
    bytes: &[u8],
    hash: &str,
) -> Result<(FrameRecord, serde_json::Value)> {
    let t0 = Instant::now();
    let img = crate::image::decode(&f.file, bytes, f.depth())?.image;
    let opts = CurvatureOptions {
        kappa_window_px: c.side.kappa_window_px,
        ..Default::default()
    };
    let m = measure_side_view(&img, &opts)?;
    let segments = if c.side.stiffeners_px.is_empty() {
        Vec::new()
    } else {
        segment_means(&m, &c.side.stiffeners_px)?
    };
    let sigma = curvature_sigma(&img, &opts, &m, DEFAULT_SAMPLES, SIGMA_SEED)?;
    let measure_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let joints: Vec<f64> = c.side.stiffeners_px.iter().flatten().copied().collect();
    let (w, h, rgb) = (img.width(), img.height(), overlay_rgb(&img, &m, &joints));
    let png = crate::image::encode::encode_rgb_png(w, h, &rgb, "overlay PNG")?;
    write_atomic(&dir.join("overlay.png"), &png)?;
    // the thumbnail's grey levels in steps of 8 (the noise left after the box filter would
    // otherwise keep it from compressing)
    let (tw, th, mut small) = crate::render::thumbnail::shrink_rgb(w, h, &rgb, THUMB_WIDTH);
    for v in &mut small {
        *v &= !7;
    }
    let thumb = crate::image::encode::encode_rgb_png(tw, th, &small, "overlay thumbnail")?;
    write_atomic(&dir.join("overlay_thumb.png"), &thumb)?;
    let profile_csv = crate::output::kappa_profile_csv::kappa_profile_csv(&m, c.scale_px_per_mm);
    write_atomic(&dir.join("kappa_profile.csv"), profile_csv.as_bytes())?;
    let mut kappa_profile = Vec::new();
    let mut next = f64::NEG_INFINITY;
    for (&s, &k) in m.arc_px.iter().zip(&m.kappa_profile_per_px) {
        if s >= next && k.is_finite() {
            kappa_profile.push([s, k]);
            next = s + PROFILE_STEP_PX;
        }
    }
    let mut rec = base_record(f, "ok", hash);
    rec.outputs = vec![
        "overlay.png".into(),
        "overlay_thumb.png".into(),
        "kappa_profile.csv".into(),
    ];
    rec.side = Some(SideResult {
        chord_px: m.chord_px,
        dome_px: m.dome_px,
        curvature_per_px: m.curvature_per_px,
        circle_curvature_per_px: m.circle.curvature_per_px,
        circle_rms_px: m.circle.rms_residual_px,
        non_circular: m.non_circular,
        thickness_px: m.thickness_px,
        length_px: m.length_px,
        kappa_window_px: m.kappa_window_px,
        kappa_profile,
        segments,
        sigma: Some(sigma),
    });
    Ok((
        rec,
        serde_json::json!({ "measure_s": measure_s, "write_s": t1.elapsed().as_secs_f64(),
                            "total_s": t0.elapsed().as_secs_f64() }),
    ))
}
