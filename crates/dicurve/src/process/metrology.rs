//! A capture's metrology: the measurement specification table (hardware from `[setup]` and the
//! reference frame, analysis from the settings, the noise floor of the stills) and the
//! out-of-plane bound of every front frame from the side frame at the same voltage
//! ([`crate::metrology::out_of_plane`]).
//!
//! A side frame matches a front frame when their voltages agree within 1e-6 relative (or, with
//! no voltage, their nominal fields do).

use super::capture::{Capture, View};
use super::record::{correlate_options, strain_options, strain_options_at, FrameRun};
use crate::image::Frame;
use crate::metrology::out_of_plane::OutOfPlane;
use crate::metrology::specification::{specification, Entry, FloorFacts, SpecInputs};
use crate::metrology::NoiseFloor;
use crate::strain::window_choice::WindowChoice;

/// Whether two optional values are the same (within 1e-6 relative).
fn same(a: Option<f64>, b: Option<f64>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1.0),
        _ => false,
    }
}

/// The out-of-plane bound of each measured front frame that has a side frame at its voltage,
/// when the capture gives a scale and `setup.front_standoff_mm`; a bound that is not small
/// against the frame's strain is a warning.
pub(super) fn out_of_plane_bounds(
    c: &Capture,
    runs: &[FrameRun],
    warnings: &mut Vec<String>,
) -> Vec<(String, OutOfPlane)> {
    let (Some(scale), Some(z)) = (c.scale_px_per_mm, c.setup.front_standoff_mm) else {
        return Vec::new();
    };
    let records: Vec<_> = runs.iter().map(|r| &r.record).collect();
    let mut out = Vec::new();
    for f in records.iter().filter(|r| r.view == View::Front) {
        let Some(front) = &f.front else { continue };
        let side = records.iter().find(|s| {
            s.view == View::Side
                && s.side.is_some()
                && if f.voltage_kv.is_some() {
                    same(s.voltage_kv, f.voltage_kv)
                } else {
                    same(s.field_mv_per_m, f.field_mv_per_m)
                }
        });
        let Some(s) = side else { continue };
        let dome = s.side.as_ref().map_or(f64::NAN, |r| r.dome_px);
        if let Some(b) = OutOfPlane::new(&s.file, dome, scale, z, front.median_eyy) {
            warnings.extend(b.warning(&f.file));
            out.push((f.file.clone(), b));
        }
    }
    out
}

/// The reference frame read again (for its noise, speckle size and as the noise map's
/// background); `None`, with a warning, when it cannot be.
pub(super) fn reference_frame(c: &Capture, warnings: &mut Vec<String>) -> Option<Frame> {
    let f = &c.frames[c.reference?];
    match crate::io::read_frame(&c.dir.join(&f.file), f.depth()) {
        Ok(fr) => Some(fr),
        Err(e) => {
            warnings.push(format!(
                "specification: reference frame not read again: {e}"
            ));
            None
        }
    }
}

/// The capture's specification table; without the reference `frame`, its noise and speckle
/// size are "not given".
pub(super) fn capture_specification(
    c: &Capture,
    runs: &[FrameRun],
    floor: Option<&NoiseFloor>,
    frame: Option<&Frame>,
) -> Vec<Entry> {
    let opts = correlate_options(c);
    let strain = strain_options(c);
    let noise = frame.map(|f| crate::image::noise::estimate(&f.image).sigma);
    let speckle = frame.and_then(|f| {
        crate::image::speckle_size::speckle_size(&f.image, noise.unwrap_or(0.0)).map(|s| s.mean_px)
    });
    let predicted = runs
        .iter()
        .filter_map(|r| r.record.front.as_ref())
        .map(|f| &f.uncertainty)
        .find(|u| u.median_sigma_u_px.is_finite());
    // an automatic subset or window as the first front frame measured it
    let front = runs.iter().find_map(|r| r.record.front.as_ref());
    let auto_window = c.dic.strain_target().zip(front).and_then(|(target, f)| {
        f.strain_window.map(|window| WindowChoice {
            target,
            window,
            met: f.uncertainty.worst_strain_sigma() <= target,
            tried: Vec::new(),
        })
    });
    let strain = match &auto_window {
        Some(w) => strain_options_at(c, w.window),
        None => strain,
    };
    let auto = opts.auto_subset || auto_window.is_some();
    let setup = c.setup.to_setup();
    let inputs = SpecInputs {
        setup: &setup,
        setup_source: if c.manifest {
            "capture.toml [setup]"
        } else {
            "no capture.toml: [setup]"
        },
        scale: c
            .scale_px_per_mm
            .map(|s| (s, "capture.toml scale_px_per_mm")),
        frame_size: frame.map_or((0, 0), |f| (f.image.width(), f.image.height())),
        bit_depth: frame
            .map(|f| {
                (
                    f.info.bit_depth,
                    format!("{:?}", f.info.depth_source).to_lowercase(),
                )
            })
            .map(|(b, how)| (b, format!("reference frame ({how})"))),
        image_noise: noise,
        speckle_px: speckle,
        correlate: &opts,
        strain: &strain,
        reference_mode: (
            c.dic.reference,
            if c.manifest {
                "capture.toml [dic] reference"
            } else {
                "default (no capture.toml)"
            },
        ),
        vsg_px: match front {
            Some(f) if auto => f.vsg_px,
            _ => strain.vsg_px(opts.step, opts.subset),
        },
        floor: floor.map(|f| FloorFacts {
            pooled: &f.pooled,
            pairs: f.pairs.len(),
        }),
        predicted,
        resolution: None,
        // the choice the correlations made on this reference (the same frame and settings)
        prefilter: frame
            .zip(noise)
            .map(|(f, n)| crate::correlate::prefilter_choice::resolve(&f.image, n, &opts).1),
        measured_subset: front
            .filter(|_| opts.auto_subset)
            .and_then(|f| f.median_subset_px),
        window_choice: auto_window.as_ref(),
    };
    specification(&inputs)
}
