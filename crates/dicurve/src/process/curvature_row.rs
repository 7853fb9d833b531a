//! A row of `curvature.csv`: one side frame's curvature (chord/dome and circle fit, 1/px and
//! 1/mm), the model at the fitted α, the residuals and their σ; made by `finalise.rs`, read by
//! the report's data.

use crate::compare::verdict::Difference;
use serde::Serialize;

/// A row of `curvature.csv`.
#[derive(Clone, Debug, Serialize)]
pub struct CurvatureRow {
    /// The side frame's file.
    pub file: String,
    /// Applied voltage (kV), when known.
    pub voltage_kv: Option<f64>,
    /// Nominal field Φ0 (MV/m), when known.
    pub field_mv_per_m: Option<f64>,
    /// Chord/dome curvature (1/px; NaN for a failed frame).
    pub kappa_per_px: f64,
    /// Circle-fit curvature (1/px; NaN for a failed frame).
    pub kappa_circle_per_px: f64,
    /// Chord/dome curvature (1/mm), with a scale.
    pub kappa_per_mm: Option<f64>,
    /// Circle-fit curvature (1/mm), with a scale.
    pub kappa_circle_per_mm: Option<f64>,
    /// The model at the fitted α (1/mm).
    pub kappa_model_per_mm: Option<f64>,
    /// Chord/dome curvature − model (1/mm).
    pub residual_per_mm: Option<f64>,
    /// Circle-fit curvature − model (1/mm).
    pub residual_circle_per_mm: Option<f64>,
    /// σ of the chord/dome curvature from the frame's pixel noise (1/mm).
    pub sigma_kappa_per_mm: Option<f64>,
    /// σ of the circle-fit curvature from the frame's pixel noise (1/mm).
    pub sigma_kappa_circle_per_mm: Option<f64>,
    /// σ of the chord/dome residual, the fit of α included ([`crate::compare::kappa`]; 1/mm).
    pub sigma_residual_per_mm: Option<f64>,
    /// Chord/dome curvature against the model at the fitted α, with the residual's σ.
    pub model: Option<Difference>,
    /// The FE curvature at the frame's field (1/mm), inside the FE table's range.
    pub kappa_fe_per_mm: Option<f64>,
    /// Chord/dome curvature against the FE, with the measurement's σ.
    pub fe: Option<Difference>,
    /// Why the σ is unknown or larger than a repeat capture's scatter, when it is.
    pub sigma_note: Option<String>,
    /// Why the frame failed.
    pub error: Option<String>,
}
