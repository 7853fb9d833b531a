//! The image scale `S` in px per mm: lengths in mm are `px / S`, curvatures per mm `κ_px · S`.
//! A scale must be a positive finite number; without one, outputs stay in px.

use crate::error::{Error, Result};

/// Checks an optional scale (px per mm); the error's key is `px_per_mm`.
pub fn check(px_per_mm: Option<f64>) -> Result<()> {
    match px_per_mm {
        Some(s) if !(s > 0.0 && s.is_finite()) => Err(Error::setting(
            "px_per_mm",
            format!("{s}: expected a positive number of px per mm"),
        )),
        _ => Ok(()),
    }
}
