//! The actuator model: Timoshenko bi-material curvature of a stiffened dielectric-elastomer
//! actuator (DESIGN.md §5), and the least-squares fit of its knock-down factor α.
//!
//! Units: lengths in mm, moduli in MPa, fields Φ0 in MV/m, curvature in 1/mm.
//!
//! - Electrical in-plane strain of the elastomer (incompressible, ν = ½):
//!   `ε_el = ε_r ε0 Φ0² / (2 E_DE)` (Φ0 in V/m, E in Pa inside the formula).
//! - Layer 1 = stiffener (thickness a1, modulus E1, width w1 = total stiffener width), layer 2 =
//!   elastomer (a2 = n·t_cell + 2·t_cover, E2 = E_DE, width w2), `I = w a³/12`, `h = a1 + a2`:
//!
//!   `κ = α β ε_el / [ (2/h)(E1 I1 + E2 I2)(1/(E1 a1 w1) + 1/(E2 a2 w2)) + h/2 ]`
//!
//!   with `β = n/(n+1)` for n active cells (the covers stay passive).
//! - [`WidthModel::Actuator`]: w2 = the actuator width. [`WidthModel::Effective`]: w2 =
//!   `w_eff = w_stiffener + w_sealing + 2·s·w_loc` for s stiffener segments (the localisation
//!   zones of width w_loc beside each segment edge plus the sealing rim).
//! - α is fitted through the origin: `α = Σ κ_m κ_1 / Σ κ_1²` with `κ_1` the model at α = 1,
//!   and its standard error `σ_α = sqrt(Σ r² / (m − 1) / Σ κ_1²)` (r the residuals, m points).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Vacuum permittivity (F/m).
pub(crate) const EPSILON_0: f64 = 8.854_187_812_8e-12;

/// Which elastomer width enters the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum WidthModel {
    /// w2 = the actuator width.
    #[default]
    Actuator,
    /// w2 = w_stiffener + w_sealing + 2·segments·w_loc.
    Effective,
}

/// The actuator's layers and materials (mm, MPa).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuator {
    /// Number of active cells n.
    pub cells: usize,
    /// Thickness of one cell t_cell (mm).
    pub cell_thickness_mm: f64,
    /// Thickness of each passive cover layer t_cover (mm).
    pub cover_thickness_mm: f64,
    /// Actuator (elastomer) width (mm).
    pub width_mm: f64,
    /// Young's modulus of the elastomer E_DE (MPa).
    pub elastomer_modulus_mpa: f64,
    /// Relative permittivity ε_r of the elastomer.
    pub permittivity: f64,
    /// Stiffener thickness a1 (mm).
    pub stiffener_thickness_mm: f64,
    /// Total stiffener width (mm; the sum over the segments).
    pub stiffener_width_mm: f64,
    /// Young's modulus of the stiffener E1 (MPa).
    pub stiffener_modulus_mpa: f64,
    /// Number of stiffener segments s.
    pub stiffener_segments: usize,
    /// Width of the sealing rim w_sealing (mm).
    pub sealing_width_mm: f64,
    /// Width of the localisation zone beside each segment edge w_loc (mm).
    pub localisation_width_mm: f64,
    /// The width model whose fit is reported first.
    pub width_model: WidthModel,
}

impl Default for Actuator {
    fn default() -> Self {
        Actuator {
            cells: 3,
            cell_thickness_mm: 0.1,
            cover_thickness_mm: 0.05,
            width_mm: 25.0,
            elastomer_modulus_mpa: 0.1,
            permittivity: 3.21,
            stiffener_thickness_mm: 0.046,
            stiffener_width_mm: 3.0,
            stiffener_modulus_mpa: 1800.0,
            stiffener_segments: 1,
            sealing_width_mm: 3.0,
            localisation_width_mm: 2.5,
            width_model: WidthModel::Actuator,
        }
    }
}

impl Actuator {
    /// Checks that every dimension and modulus is positive and finite.
    pub fn validate(&self) -> Result<()> {
        let pos = [
            ("cell_thickness_mm", self.cell_thickness_mm),
            ("width_mm", self.width_mm),
            ("elastomer_modulus_mpa", self.elastomer_modulus_mpa),
            ("permittivity", self.permittivity),
            ("stiffener_thickness_mm", self.stiffener_thickness_mm),
            ("stiffener_width_mm", self.stiffener_width_mm),
            ("stiffener_modulus_mpa", self.stiffener_modulus_mpa),
        ];
        for (k, v) in pos {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::param(format!(
                    "actuator.{k} = {v}: expected a positive number"
                )));
            }
        }
        for (k, v) in [
            ("cover_thickness_mm", self.cover_thickness_mm),
            ("sealing_width_mm", self.sealing_width_mm),
            ("localisation_width_mm", self.localisation_width_mm),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::param(format!(
                    "actuator.{k} = {v}: expected a number >= 0"
                )));
            }
        }
        if self.cells == 0 || self.stiffener_segments == 0 {
            return Err(Error::param(
                "actuator.cells and actuator.stiffener_segments must be >= 1",
            ));
        }
        Ok(())
    }

    /// β = n/(n+1).
    pub fn beta(&self) -> f64 {
        self.cells as f64 / (self.cells as f64 + 1.0)
    }

    /// Elastomer thickness a2 = n·t_cell + 2·t_cover (mm).
    pub fn elastomer_thickness_mm(&self) -> f64 {
        self.cells as f64 * self.cell_thickness_mm + 2.0 * self.cover_thickness_mm
    }

    /// The elastomer width w2 (mm) of a width model.
    pub fn elastomer_width_mm(&self, m: WidthModel) -> f64 {
        match m {
            WidthModel::Actuator => self.width_mm,
            WidthModel::Effective => {
                self.stiffener_width_mm
                    + self.sealing_width_mm
                    + 2.0 * self.stiffener_segments as f64 * self.localisation_width_mm
            }
        }
    }

    /// Nominal field Φ0 (MV/m) of a voltage (kV) over one cell: `V / t_cell`.
    pub fn field_of_voltage(&self, kv: f64) -> f64 {
        kv / self.cell_thickness_mm
    }

    /// Voltage (kV) of a nominal field (MV/m).
    pub fn voltage_of_field(&self, mv_per_m: f64) -> f64 {
        mv_per_m * self.cell_thickness_mm
    }

    /// Electrical strain ε_el at a nominal field Φ0 (MV/m).
    pub fn electrical_strain(&self, field_mv_per_m: f64) -> f64 {
        let phi = field_mv_per_m * 1e6;
        self.permittivity * EPSILON_0 * phi * phi / (2.0 * self.elastomer_modulus_mpa * 1e6)
    }

    /// The denominator of the Timoshenko formula (mm) for a width model.
    pub fn bending_length_mm(&self, m: WidthModel) -> f64 {
        let (a1, e1, w1) = (
            self.stiffener_thickness_mm,
            self.stiffener_modulus_mpa,
            self.stiffener_width_mm,
        );
        let (a2, e2, w2) = (
            self.elastomer_thickness_mm(),
            self.elastomer_modulus_mpa,
            self.elastomer_width_mm(m),
        );
        let h = a1 + a2;
        let (i1, i2) = (w1 * a1.powi(3) / 12.0, w2 * a2.powi(3) / 12.0);
        (2.0 / h) * (e1 * i1 + e2 * i2) * (1.0 / (e1 * a1 * w1) + 1.0 / (e2 * a2 * w2)) + h / 2.0
    }

    /// Model curvature κ (1/mm) at field Φ0 (MV/m) with knock-down α.
    pub fn curvature(&self, field_mv_per_m: f64, alpha: f64, m: WidthModel) -> f64 {
        alpha * self.beta() * self.electrical_strain(field_mv_per_m) / self.bending_length_mm(m)
    }
}

/// A fitted knock-down factor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlphaFit {
    /// The width model fitted.
    pub width_model: WidthModel,
    /// The knock-down factor α.
    pub alpha: f64,
    /// Standard error of α (NaN with fewer than two points).
    pub alpha_sigma: f64,
    /// Points used.
    pub points: usize,
    /// RMS residual of κ (1/mm).
    pub rms_residual_per_mm: f64,
}

/// Least-squares α through the origin from (Φ0 MV/m, κ 1/mm) pairs; non-finite pairs are
/// skipped. Errors when no point with a non-zero model curvature remains.
pub(crate) fn fit_alpha(act: &Actuator, points: &[(f64, f64)], m: WidthModel) -> Result<AlphaFit> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(f, k)| f.is_finite() && k.is_finite())
        .map(|&(f, k)| (act.curvature(f, 1.0, m), k))
        .collect();
    let sxx: f64 = pts.iter().map(|(u, _)| u * u).sum();
    let sxy: f64 = pts.iter().map(|(u, k)| u * k).sum();
    if !(sxx > 0.0) {
        return Err(Error::Measurement(
            "no side frame with a non-zero field to fit α".into(),
        ));
    }
    let alpha = sxy / sxx;
    let ss: f64 = pts.iter().map(|(u, k)| (k - alpha * u).powi(2)).sum();
    let n = pts.len();
    Ok(AlphaFit {
        width_model: m,
        alpha,
        alpha_sigma: if n >= 2 {
            (ss / (n - 1) as f64 / sxx).sqrt()
        } else {
            f64::NAN
        },
        points: n,
        rms_residual_per_mm: (ss / n as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_strain_and_fit_round_trip() {
        let a = Actuator::default();
        assert!((a.field_of_voltage(2.24) - 22.4).abs() < 1e-12);
        let e = a.electrical_strain(22.4);
        assert!((e - 0.0713).abs() < 1e-3, "{e}");
        let pts: Vec<(f64, f64)> = [8.0, 16.0, 22.4]
            .iter()
            .map(|&f| (f, a.curvature(f, 0.55, WidthModel::Actuator)))
            .collect();
        let fit = fit_alpha(&a, &pts, WidthModel::Actuator).unwrap();
        assert!((fit.alpha - 0.55).abs() < 1e-12 && fit.alpha_sigma < 1e-12);
        // segmenting the stiffener widens w_eff and so raises the curvature
        let mut s = a.clone();
        s.stiffener_segments = 3;
        assert!(
            s.curvature(20.0, 1.0, WidthModel::Effective)
                > a.curvature(20.0, 1.0, WidthModel::Effective)
        );
    }
}
