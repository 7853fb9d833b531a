//! The ground truth of a synthetic image set as written beside it (`truth.json`): what was
//! rendered (every parameter, so the frames can be re-rendered exactly), how it was stored
//! (bit depth, MSB alignment), and the exact answer: for a speckle pair the displacement and
//! Green–Lagrange strain at the image centre (the deformation itself is in `render`), for a
//! side view its chord, dome height and curvature ([`crate::synth::SideViewTruth`]).
//! Units: px, strains dimensionless, noise a fraction of full scale.

use crate::error::Result;
use crate::synth::{SideViewParams, SpeckleCase};
use serde_json::{json, Value};

/// How the frames were stored.
#[derive(Clone, Copy, Debug)]
pub struct Storage {
    /// Bits per pixel (8, 14 or 16).
    pub bits: u8,
    /// 14-bit values shifted into the top of 16-bit words.
    pub msb_aligned: bool,
}

/// The truth of a speckle pair of the case named `case` (translation, strain, ...).
pub fn speckle_truth(case_name: &str, case: &SpeckleCase, storage: Storage) -> Value {
    let (cx, cy) = (
        0.5 * (case.width as f64 - 1.0),
        0.5 * (case.height as f64 - 1.0),
    );
    let centre = case.deformation.strain(cx, cy);
    let [u, v] = case.deformation.displacement(cx, cy);
    json!({ "case": case_name, "bits": storage.bits, "msb_aligned": storage.msb_aligned,
        "units": "px; strains dimensionless Green-Lagrange; noise fraction of full scale",
        "render": case, "at_centre": { "x": cx, "y": cy, "u": u, "v": v, "strain": centre } })
}

/// The truth of a side view rendered with `p` and `noise` (fraction of full scale).
pub fn side_truth(p: &SideViewParams, noise: f64, storage: Storage) -> Result<Value> {
    Ok(
        json!({ "case": "side", "bits": storage.bits, "msb_aligned": storage.msb_aligned, "noise": noise,
            "params": p, "truth": p.truth()? }),
    )
}
