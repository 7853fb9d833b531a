//! A capture laid out as a lab names it: `front/act1_0kV.tif` (a reference whose name the
//! file-name reader refuses: `0` joined to `act1` by `_`), six loaded front frames
//! `front/act1_<V>kV.tif` and three side views `side/side_<V>kV.tif`, no `capture.toml`;
//! written by `synth --frames 7 --side-views` (one speckle pattern, uniform strain ramped with
//! the voltage squared) and renamed.

#![allow(dead_code)]

use dicurve::image::OutputFormat;
use dicurve::synth::{Deformation, SideViewParams, SpeckleParams};
use dicurve::synth_capture::{sequence, FrameFormat, FrontSequence, SequenceSpec};
use std::path::Path;

/// Image size of the lab capture (px).
pub const SIZE: (usize, usize) = (300, 240);

/// The loaded front frames' voltages (kV), as their names give them.
pub const LOADED_KV: [f64; 6] = [0.37, 0.75, 1.12, 1.49, 1.87, 2.24];

/// The side views' voltages (kV).
pub const SIDE_KV: [f64; 3] = [0.75, 1.49, 2.24];

/// Writes the lab capture into the empty folder `dir`.
pub fn lab_capture(dir: &Path) {
    let (w, h) = SIZE;
    let spec = SequenceSpec {
        front: FrontSequence {
            width: w,
            height: h,
            supersample: 2,
            speckle: SpeckleParams {
                seed: 3,
                ..Default::default()
            },
            noise: 0.005,
        },
        frames: 7,
        max_kv: 2.24,
        case: "strain".into(),
        side: Some((
            SideViewParams {
                width: w,
                height: h,
                thickness: 8.0,
                arc_length: 200.0,
                curvature: 1.0 / 1500.0,
                clamp_length: 40.0,
                clamp_height: 32.0,
                supersample: 2,
                ..Default::default()
            },
            0.005,
        )),
        format: FrameFormat {
            bits: 14,
            msb: false,
            format: OutputFormat::Tiff,
        },
    };
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let files = sequence(dir, &spec, &|f| {
        Deformation::uniform_strain(0.004 * f, 0.012 * f, [0.0, 0.0], c)
    })
    .expect("lab capture");
    assert_eq!(files.len(), 7);
    // a user's folder: no manifest, no truth, no dicurve marker
    for f in [
        "capture.toml",
        "truth.json",
        ".dicurve-output",
        ".dicurve-lock",
    ] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    std::fs::rename(
        dir.join("front/front_0.00kV.tif"),
        dir.join("front/act1_0kV.tif"),
    )
    .unwrap();
    for kv in LOADED_KV {
        std::fs::rename(
            dir.join(format!("front/front_{kv:.2}kV.tif")),
            dir.join(format!("front/act1_{kv:.2}kV.tif")),
        )
        .unwrap();
    }
    for e in std::fs::read_dir(dir.join("side")).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if !SIDE_KV.iter().any(|kv| n == format!("side_{kv:.2}kV.tif")) {
            std::fs::remove_file(e.path()).unwrap();
        }
    }
}
