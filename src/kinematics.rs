//! Displacement gradients and the Green–Lagrange strain tensor.
//!
//! With u, v the displacements in x and y (reference coordinates) and subscripts partial
//! derivatives, the Green–Lagrange strain `E = ½(FᵀF − I)`, `F = I + ∇u`, has components
//!
//! ```text
//! E_xx = u_x + ½(u_x² + v_x²)
//! E_yy = v_y + ½(u_y² + v_y²)
//! E_xy = ½(u_y + v_x + u_x·u_y + v_x·v_y)      (tensor shear; engineering shear is 2·E_xy)
//! ```
//!
//! It is zero for any rigid rotation, unlike the small-strain tensor.

use serde::Serialize;

/// The displacement gradient `∇u` at a point (dimensionless).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Gradient {
    pub ux: f64,
    pub uy: f64,
    pub vx: f64,
    pub vy: f64,
}

/// Green–Lagrange strain components (dimensionless, tensor shear).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GreenLagrange {
    pub exx: f64,
    pub eyy: f64,
    pub exy: f64,
}

impl Gradient {
    /// The Green–Lagrange strain of this gradient.
    pub fn green_lagrange(&self) -> GreenLagrange {
        let Gradient { ux, uy, vx, vy } = *self;
        GreenLagrange {
            exx: ux + 0.5 * (ux * ux + vx * vx),
            eyy: vy + 0.5 * (uy * uy + vy * vy),
            exy: 0.5 * (uy + vx + ux * uy + vx * vy),
        }
    }
    /// Determinant of the deformation gradient `F = I + ∇u`.
    pub fn jacobian(&self) -> f64 {
        (1.0 + self.ux) * (1.0 + self.vy) - self.uy * self.vx
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_has_zero_green_lagrange_strain() {
        let t = 2f64.to_radians();
        let g = Gradient {
            ux: t.cos() - 1.0,
            uy: -t.sin(),
            vx: t.sin(),
            vy: t.cos() - 1.0,
        };
        let e = g.green_lagrange();
        assert!(e.exx.abs() < 1e-15 && e.eyy.abs() < 1e-15 && e.exy.abs() < 1e-15);
        // the small-strain value would be cos(t) - 1 = -6.1e-4
        assert!((g.ux + 6.09e-4).abs() < 1e-6);
    }

    #[test]
    fn uniaxial_stretch() {
        let g = Gradient {
            ux: 0.004,
            ..Default::default()
        };
        assert!((g.green_lagrange().exx - 0.004008).abs() < 1e-15);
    }
}
