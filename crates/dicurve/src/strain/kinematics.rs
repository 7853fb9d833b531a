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
//!
//! **Uncertainty** ([`Gradient::green_lagrange_sigma`]): the strain's standard deviation follows
//! from the (co)variances of the gradient components ([`GradientVariance`]) by linearising the
//! formulas above about the measured gradient (first-order error propagation), with the noise of
//! u independent of the noise of v:
//!
//! ```text
//! σ²(E_xx) = (1 + u_x)² V(u_x) + v_x² V(v_x)
//! σ²(E_yy) = u_y² V(u_y) + (1 + v_y)² V(v_y)
//! σ²(E_xy) = ¼ [ u_y² V(u_x) + (1 + u_x)² V(u_y) + 2 u_y (1 + u_x) C(u_x, u_y)
//!              + (1 + v_y)² V(v_x) + v_x² V(v_y) + 2 v_x (1 + v_y) C(v_x, v_y) ]
//! ```
//!
//! For small gradients this is `σ(E_xx) = σ(u_x)`, `σ(E_yy) = σ(v_y)`,
//! `σ(E_xy) = ½ √(V(u_y) + V(v_x))`.

use serde::Serialize;

/// The displacement gradient `∇u` at a point (dimensionless).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Gradient {
    /// ∂u/∂x.
    pub ux: f64,
    /// ∂u/∂y.
    pub uy: f64,
    /// ∂v/∂x.
    pub vx: f64,
    /// ∂v/∂y.
    pub vy: f64,
}

/// Green–Lagrange strain components (dimensionless, tensor shear).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GreenLagrange {
    /// The xx component: normal strain along x.
    pub exx: f64,
    /// The yy component: normal strain along y.
    pub eyy: f64,
    /// The xy component: tensor shear (half the engineering shear).
    pub exy: f64,
}

/// Variances and covariances of the gradient components (dimensionless²): `V(u_x)`, `V(u_y)`,
/// `C(u_x, u_y)` from the noise of u and `V(v_x)`, `V(v_y)`, `C(v_x, v_y)` from the noise of v
/// (u and v noise taken as independent, so no u–v covariance).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct GradientVariance {
    /// `V(u_x)`.
    pub ux: f64,
    /// `V(u_y)`.
    pub uy: f64,
    /// `C(u_x, u_y)`.
    pub ux_uy: f64,
    /// `V(v_x)`.
    pub vx: f64,
    /// `V(v_y)`.
    pub vy: f64,
    /// `C(v_x, v_y)`.
    pub vx_vy: f64,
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
    /// Standard deviation of each Green–Lagrange component given the (co)variances of this
    /// gradient, by first-order propagation about this gradient (module docs). NaN in, NaN out.
    pub fn green_lagrange_sigma(&self, var: &GradientVariance) -> GreenLagrange {
        let Gradient { ux, uy, vx, vy } = *self;
        let (ax, ay) = (1.0 + ux, 1.0 + vy);
        let exx = ax * ax * var.ux + vx * vx * var.vx;
        let eyy = uy * uy * var.uy + ay * ay * var.vy;
        let exy = 0.25
            * (uy * uy * var.ux
                + ax * ax * var.uy
                + 2.0 * uy * ax * var.ux_uy
                + ay * ay * var.vx
                + vx * vx * var.vy
                + 2.0 * vx * ay * var.vx_vy);
        // a negative sum can only come from rounding (the quadratic forms are non-negative)
        let sd = |v: f64| {
            if v.is_nan() {
                f64::NAN
            } else {
                v.max(0.0).sqrt()
            }
        };
        GreenLagrange {
            exx: sd(exx),
            eyy: sd(eyy),
            exy: sd(exy),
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
    fn strain_sigma_is_the_linearised_propagation() {
        let var = GradientVariance {
            ux: 4e-6,
            uy: 1e-6,
            ux_uy: 5e-7,
            vx: 9e-6,
            vy: 2.5e-5,
            vx_vy: -3e-6,
        };
        // zero gradient: σ(E_xx) = σ(u_x), σ(E_yy) = σ(v_y), σ(E_xy) = ½√(V(u_y) + V(v_x))
        let s = Gradient::default().green_lagrange_sigma(&var);
        assert!((s.exx - 2e-3).abs() < 1e-15);
        assert!((s.eyy - 5e-3).abs() < 1e-15);
        assert!((s.exy - 0.5 * 1e-5f64.sqrt()).abs() < 1e-15);
        // at a large gradient: against a numerical Jacobian J of E(g), σ² = diag(J Σ Jᵀ)
        let g = Gradient {
            ux: 0.2,
            uy: -0.1,
            vx: 0.15,
            vy: 0.3,
        };
        let cov = [
            [var.ux, var.ux_uy, 0.0, 0.0],
            [var.ux_uy, var.uy, 0.0, 0.0],
            [0.0, 0.0, var.vx, var.vx_vy],
            [0.0, 0.0, var.vx_vy, var.vy],
        ];
        let e = |g: [f64; 4]| {
            let e = Gradient {
                ux: g[0],
                uy: g[1],
                vx: g[2],
                vy: g[3],
            }
            .green_lagrange();
            [e.exx, e.eyy, e.exy]
        };
        let g0 = [g.ux, g.uy, g.vx, g.vy];
        let mut jac = [[0.0; 4]; 3];
        for c in 0..4 {
            let (mut a, mut b) = (g0, g0);
            a[c] += 1e-6;
            b[c] -= 1e-6;
            let (ea, eb) = (e(a), e(b));
            for r in 0..3 {
                jac[r][c] = (ea[r] - eb[r]) / 2e-6;
            }
        }
        let got = g.green_lagrange_sigma(&var);
        for (r, got) in [got.exx, got.eyy, got.exy].into_iter().enumerate() {
            let mut v = 0.0;
            for a in 0..4 {
                for b in 0..4 {
                    v += jac[r][a] * cov[a][b] * jac[r][b];
                }
            }
            assert!(
                (got - v.sqrt()).abs() < 1e-9 * v.sqrt(),
                "{r}: {got} vs {}",
                v.sqrt()
            );
        }
        let nan = GradientVariance {
            vy: f64::NAN,
            ..var
        };
        assert!(g.green_lagrange_sigma(&nan).eyy.is_nan());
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
