//! The real open-hole CFRP pair of the DIC Challenge 1.0 (sample 12) in `../shared/real`, the
//! settings of OpenCorr's published FFT-CC + IC-GN result for it (subset 33 px, step 2, grid
//! x 30..228, y 30..628) and that result read back. See `../shared/real/README.md`.

#![allow(dead_code)]

use dicurve::correlate::{CorrelateOptions, Roi};
use std::path::Path;

/// The folder holding the pair and the reference result, beside this checkout.
pub const REAL_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/real");
/// File name of the reference frame.
pub const REFERENCE_FRAME: &str = "oht_cfrp_0.bmp";
/// File name of the deformed frame.
pub const DEFORMED_FRAME: &str = "oht_cfrp_4.bmp";
/// File name of OpenCorr's result for the pair.
pub const OPENCORR_CSV: &str = "oht_cfrp_4_fftcc_icgn1_r16.csv";

/// The settings of OpenCorr's result: subset 33 px, step 2 px, ROI x 30..229, y 30..629.
pub fn options() -> CorrelateOptions {
    CorrelateOptions {
        subset: 33,
        step: 2,
        roi: Some(Roi {
            x0: 30,
            y0: 30,
            x1: 229,
            y1: 629,
        }),
        ..Default::default()
    }
}

/// One row of the reference CSV: x, y (px), u, v (px), ZNCC.
pub struct RefPoint {
    /// Grid point x (px).
    pub x: usize,
    /// Grid point y (px).
    pub y: usize,
    /// Displacement along x (px).
    pub u: f64,
    /// Displacement along y (px).
    pub v: f64,
    /// OpenCorr's ZNCC at the point.
    pub zncc: f64,
}

/// The rows of the reference CSV at `path` (header and blank lines skipped).
pub fn read_reference(path: &Path) -> Vec<RefPoint> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let f = |i: usize| c[i].trim().parse::<f64>().unwrap();
            RefPoint {
                x: f(0) as usize,
                y: f(1) as usize,
                u: f(2),
                v: f(3),
                zncc: f(6),
            }
        })
        .collect()
}
