//! Strain measures of a displacement gradient and the quantities derived from them.
//!
//! With `F = I + ∇u` (`F₁₁ = 1 + u_x`, `F₁₂ = u_y`, `F₂₁ = v_x`, `F₂₂ = 1 + v_y`; image
//! coordinates, y down), `C = FᵀF` with eigenvalues `λ₁² ≥ λ₂²` (λ the principal stretches) and
//! unit eigenvectors `n₁, n₂` (reference configuration), and `b = FFᵀ` (same eigenvalues,
//! eigenvectors `m_i = R n_i` in the deformed configuration), the measures are
//!
//! ```text
//! green        E = ½(C − I)          = Σ ½(λ_i² − 1) n_i n_iᵀ     (Green–Lagrange, the default)
//! engineering  U − I                 = Σ (λ_i − 1) n_i n_iᵀ       (Biot: change of length / length)
//! log          ln U                  = Σ ln λ_i n_i n_iᵀ          (Hencky, true strain)
//! almansi      e = ½(I − b⁻¹)        = Σ ½(1 − λ_i⁻²) m_i m_iᵀ     (Euler–Almansi, deformed axes)
//! ```
//!
//! all zero for a rigid rotation; the first three are tensors on the reference axes, Euler–Almansi
//! on the deformed ones. Components are tensor components (shear `e_xy` is half the engineering
//! shear angle). For small gradients all four are `½(∇u + ∇uᵀ)` to first order.
//!
//! Derived from the chosen measure's tensor `T` (symmetric 2 x 2, eigenvalues `e₁ ≥ e₂`):
//! principal strains `e1`, `e2`; the principal angle of `e1` (degrees from +x toward +y, i.e.
//! clockwise on screen, in (−90°, 90°]); the maximum shear `(e₁ − e₂)/2` (tensor; the
//! engineering value is twice it); the equivalent (von Mises) strain
//! `(2/√3)·√(e₁² + e₁e₂ + e₂²)`, which is `√(⅔ T′:T′)` of the 3-D strain with out-of-plane
//! component `−(e₁ + e₂)` (an incompressible material, exact for the log measure); and the
//! rotation of the polar decomposition `F = RU`, `θ = atan2(F₂₁ − F₁₂, F₁₁ + F₂₂)` (degrees, from
//! +x toward +y).
//!
//! The standard deviation of a non-Green measure is the first-order propagation of the gradient's
//! (co)variances through it, `σ² = J Σ Jᵀ` with the Jacobian J of the measure's three components
//! with respect to `(u_x, u_y, v_x, v_y)` by central differences (step 1e-6); for Green–Lagrange
//! the closed form of [`Gradient::green_lagrange_sigma`].

use super::kinematics::{Gradient, GradientVariance, GreenLagrange};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which strain tensor the strain columns hold (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum StrainMeasure {
    /// Green–Lagrange `½(FᵀF − I)`.
    #[default]
    Green,
    /// Biot (engineering) `U − I`.
    Engineering,
    /// Hencky (logarithmic, true) `ln U`.
    Log,
    /// Euler–Almansi `½(I − (FFᵀ)⁻¹)`, on the deformed axes.
    Almansi,
}

impl StrainMeasure {
    /// Every measure, in the order the docs list them.
    pub const ALL: [StrainMeasure; 4] = [
        StrainMeasure::Green,
        StrainMeasure::Engineering,
        StrainMeasure::Log,
        StrainMeasure::Almansi,
    ];

    /// `green`, `engineering`, `log` or `almansi`.
    pub fn name(self) -> &'static str {
        match self {
            StrainMeasure::Green => "green",
            StrainMeasure::Engineering => "engineering",
            StrainMeasure::Log => "log",
            StrainMeasure::Almansi => "almansi",
        }
    }

    /// A description for people: `Green–Lagrange`, ...
    pub fn description(self) -> &'static str {
        match self {
            StrainMeasure::Green => "Green–Lagrange",
            StrainMeasure::Engineering => "engineering (Biot, U − I)",
            StrainMeasure::Log => "logarithmic (Hencky, ln U)",
            StrainMeasure::Almansi => "Euler–Almansi (deformed axes)",
        }
    }

    /// The tensor of this measure for gradient `g` (NaN when `F` is not invertible with
    /// positive determinant: the material would be turned inside out).
    pub fn of(self, g: &Gradient) -> GreenLagrange {
        if self == StrainMeasure::Green {
            return g.green_lagrange();
        }
        if !(g.jacobian() > 0.0) {
            return NAN_T;
        }
        let f = [[1.0 + g.ux, g.uy], [g.vx, 1.0 + g.vy]];
        let (s, fun): (Sym, fn(f64) -> f64) = match self {
            // functions of the eigenvalue λ² of C (or of b)
            StrainMeasure::Engineering => (right_cauchy_green(&f), |l2| l2.sqrt() - 1.0),
            StrainMeasure::Log => (right_cauchy_green(&f), |l2| 0.5 * l2.ln()),
            StrainMeasure::Almansi => (left_cauchy_green(&f), |l2| 0.5 * (1.0 - 1.0 / l2)),
            StrainMeasure::Green => return g.green_lagrange(),
        };
        let t = s.map_eigen(fun);
        GreenLagrange {
            exx: t.xx,
            eyy: t.yy,
            exy: t.xy,
        }
    }

    /// Standard deviation of each component of this measure at `g` (module docs). NaN in, NaN
    /// out.
    pub fn sigma(self, g: &Gradient, var: &GradientVariance) -> GreenLagrange {
        if self == StrainMeasure::Green {
            return g.green_lagrange_sigma(var);
        }
        let g0 = [g.ux, g.uy, g.vx, g.vy];
        let eval = |p: [f64; 4]| {
            let e = self.of(&Gradient {
                ux: p[0],
                uy: p[1],
                vx: p[2],
                vy: p[3],
            });
            [e.exx, e.eyy, e.exy]
        };
        const H: f64 = 1e-6;
        let mut jac = [[0.0; 4]; 3];
        for c in 0..4 {
            let (mut a, mut b) = (g0, g0);
            a[c] += H;
            b[c] -= H;
            let (ea, eb) = (eval(a), eval(b));
            for r in 0..3 {
                jac[r][c] = (ea[r] - eb[r]) / (2.0 * H);
            }
        }
        // Σ over (u_x, u_y, v_x, v_y): u and v independent
        let cov = [
            [var.ux, var.ux_uy, 0.0, 0.0],
            [var.ux_uy, var.uy, 0.0, 0.0],
            [0.0, 0.0, var.vx, var.vx_vy],
            [0.0, 0.0, var.vx_vy, var.vy],
        ];
        let sd = |r: usize| {
            let mut v = 0.0;
            for a in 0..4 {
                for b in 0..4 {
                    v += jac[r][a] * cov[a][b] * jac[r][b];
                }
            }
            if v.is_nan() {
                f64::NAN
            } else {
                v.max(0.0).sqrt()
            }
        };
        GreenLagrange {
            exx: sd(0),
            eyy: sd(1),
            exy: sd(2),
        }
    }
}

impl std::str::FromStr for StrainMeasure {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        StrainMeasure::ALL
            .into_iter()
            .find(|m| m.name() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| {
                Error::setting(
                    "strain_measure",
                    format!("strain measure '{s}': expected green, engineering, log or almansi"),
                )
            })
    }
}

const NAN_T: GreenLagrange = GreenLagrange {
    exx: f64::NAN,
    eyy: f64::NAN,
    exy: f64::NAN,
};

/// A symmetric 2 x 2 tensor.
#[derive(Clone, Copy, Debug)]
struct Sym {
    xx: f64,
    yy: f64,
    xy: f64,
}

fn right_cauchy_green(f: &[[f64; 2]; 2]) -> Sym {
    Sym {
        xx: f[0][0] * f[0][0] + f[1][0] * f[1][0],
        yy: f[0][1] * f[0][1] + f[1][1] * f[1][1],
        xy: f[0][0] * f[0][1] + f[1][0] * f[1][1],
    }
}

fn left_cauchy_green(f: &[[f64; 2]; 2]) -> Sym {
    Sym {
        xx: f[0][0] * f[0][0] + f[0][1] * f[0][1],
        yy: f[1][0] * f[1][0] + f[1][1] * f[1][1],
        xy: f[0][0] * f[1][0] + f[0][1] * f[1][1],
    }
}

impl Sym {
    /// Eigenvalues (larger first) and the angle (rad) of the larger one's eigenvector.
    fn eigen(&self) -> (f64, f64, f64) {
        let m = 0.5 * (self.xx + self.yy);
        let d = 0.5 * (self.xx - self.yy);
        let r = d.hypot(self.xy);
        (m + r, m - r, 0.5 * self.xy.atan2(d))
    }

    /// `Σ f(μ_i) v_i v_iᵀ` over the eigenpairs.
    fn map_eigen(&self, f: impl Fn(f64) -> f64) -> Sym {
        let (a, b, th) = self.eigen();
        let (fa, fb) = (f(a), f(b));
        let (s, c) = th.sin_cos();
        Sym {
            xx: fa * c * c + fb * s * s,
            yy: fa * s * s + fb * c * c,
            xy: (fa - fb) * s * c,
        }
    }
}

/// Everything derived at one point: the gradient, the chosen measure's components, its
/// principal values and angle, maximum shear, equivalent strain and the rotation (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Derived {
    /// The displacement gradient (dimensionless).
    pub gradient: Gradient,
    /// The chosen measure's tensor components.
    pub strain: GreenLagrange,
    /// Larger principal strain.
    pub e1: f64,
    /// Smaller principal strain.
    pub e2: f64,
    /// Direction of `e1`: degrees from +x toward +y (clockwise on screen), in (−90, 90].
    pub angle_deg: f64,
    /// `(e1 − e2)/2` (tensor shear).
    pub max_shear: f64,
    /// `(2/√3)·√(e1² + e1·e2 + e2²)`.
    pub equivalent: f64,
    /// Rotation of the polar decomposition (degrees from +x toward +y).
    pub rotation_deg: f64,
}

/// The derived quantities of gradient `g` under `measure`.
pub fn derive(g: &Gradient, measure: StrainMeasure) -> Derived {
    let e = measure.of(g);
    let t = Sym {
        xx: e.exx,
        yy: e.eyy,
        xy: e.exy,
    };
    let (e1, e2, th) = t.eigen();
    let mut angle = th.to_degrees();
    if angle <= -90.0 {
        angle += 180.0;
    }
    Derived {
        gradient: *g,
        strain: e,
        e1,
        e2,
        angle_deg: angle,
        max_shear: 0.5 * (e1 - e2),
        equivalent: 2.0 / 3f64.sqrt() * (e1 * e1 + e1 * e2 + e2 * e2).sqrt(),
        rotation_deg: (g.vx - g.uy).atan2(2.0 + g.ux + g.vy).to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gradient of `F = R(θ)·[[a, s], [0, b]]` (θ from +x toward +y).
    fn grad(theta_deg: f64, a: f64, b: f64, s: f64) -> Gradient {
        let (sn, c) = theta_deg.to_radians().sin_cos();
        let f = [[c * a, c * s - sn * b], [sn * a, sn * s + c * b]];
        Gradient {
            ux: f[0][0] - 1.0,
            uy: f[0][1],
            vx: f[1][0],
            vy: f[1][1] - 1.0,
        }
    }

    fn close(a: f64, b: f64, what: &str) {
        assert!((a - b).abs() < 1e-12, "{what}: {a} vs {b}");
    }

    #[test]
    fn stretch_with_rotation_has_the_closed_forms() {
        // principal stretches 1.3 along x and 0.8 along y, rotated by 25°
        let (l1, l2, th) = (1.3f64, 0.8f64, 25.0f64);
        let g = grad(th, l1, l2, 0.0);
        let want = |f: fn(f64) -> f64| (f(l1), f(l2));
        for (m, (a, b)) in [
            (StrainMeasure::Green, want(|l| 0.5 * (l * l - 1.0))),
            (StrainMeasure::Engineering, want(|l| l - 1.0)),
            (StrainMeasure::Log, want(f64::ln)),
            (
                StrainMeasure::Almansi,
                want(|l| 0.5 * (1.0 - 1.0 / (l * l))),
            ),
        ] {
            let d = derive(&g, m);
            close(d.e1, a, m.name());
            close(d.e2, b, m.name());
            close(d.rotation_deg, th, "rotation");
            close(d.max_shear, 0.5 * (a - b), "max shear");
            close(
                d.equivalent,
                2.0 / 3f64.sqrt() * (a * a + a * b + b * b).sqrt(),
                "equivalent",
            );
            // reference-axis measures are diagonal; Euler–Almansi is on the rotated axes
            let angle = if m == StrainMeasure::Almansi { th } else { 0.0 };
            close(d.angle_deg, angle, "principal angle");
            if m != StrainMeasure::Almansi {
                close(d.strain.exx, a, "exx");
                close(d.strain.eyy, b, "eyy");
                close(d.strain.exy, 0.0, "exy");
            }
        }
    }

    #[test]
    fn simple_shear_has_the_closed_forms() {
        // F = [[1, γ], [0, 1]]
        let gamma = 0.4f64;
        let g = Gradient {
            uy: gamma,
            ..Default::default()
        };
        let e = StrainMeasure::Green.of(&g);
        close(e.exx, 0.0, "E_xx");
        close(e.eyy, 0.5 * gamma * gamma, "E_yy");
        close(e.exy, 0.5 * gamma, "E_xy");
        // principal stretches √(1 + γ²/4) ± γ/2, rotation −atan(γ/2)
        let q = (1.0 + gamma * gamma / 4.0).sqrt();
        let (l1, l2) = (q + gamma / 2.0, q - gamma / 2.0);
        let d = derive(&g, StrainMeasure::Log);
        close(d.e1, l1.ln(), "log e1");
        close(d.e2, l2.ln(), "log e2");
        close(d.e1 + d.e2, 0.0, "isochoric");
        close(
            d.rotation_deg,
            -(gamma / 2.0).atan().to_degrees(),
            "rotation",
        );
        // C's larger eigenvector: tan 2θ = 2γ / (1 − (1 + γ²)) = −2/γ, on the +x+y diagonal side
        let th = 0.5 * (2.0f64).atan2(-gamma);
        close(
            derive(&g, StrainMeasure::Green).angle_deg,
            th.to_degrees(),
            "angle",
        );
        let b = derive(&g, StrainMeasure::Engineering);
        close(b.e1, l1 - 1.0, "Biot e1");
        close(b.e2, l2 - 1.0, "Biot e2");
        // Euler–Almansi: e = ½(I − b⁻¹), b⁻¹ = [[1, −γ], [−γ, 1 + γ²]]
        let a = StrainMeasure::Almansi.of(&g);
        close(a.exx, 0.0, "e_xx");
        close(a.eyy, -0.5 * gamma * gamma, "e_yy");
        close(a.exy, 0.5 * gamma, "e_xy");
    }

    #[test]
    fn rigid_rotation_is_strain_free_in_every_measure() {
        let g = grad(-70.0, 1.0, 1.0, 0.0);
        for m in StrainMeasure::ALL {
            let d = derive(&g, m);
            assert!(d.e1.abs() < 1e-12 && d.e2.abs() < 1e-12, "{}", m.name());
            close(d.rotation_deg, -70.0, "rotation");
        }
    }

    #[test]
    fn small_gradients_agree_to_first_order_and_sigmas_match_green() {
        let g = grad(0.0, 1.0004, 0.9997, 0.0002);
        let var = GradientVariance {
            ux: 4e-8,
            uy: 1e-8,
            ux_uy: 5e-9,
            vx: 9e-8,
            vy: 2.5e-7,
            vx_vy: -3e-8,
        };
        let green = StrainMeasure::Green.sigma(&g, &var);
        for m in StrainMeasure::ALL {
            let e = m.of(&g);
            let e0 = StrainMeasure::Green.of(&g);
            assert!((e.exx - e0.exx).abs() < 1e-6 && (e.eyy - e0.eyy).abs() < 1e-6);
            let s = m.sigma(&g, &var);
            for (a, b) in [(s.exx, green.exx), (s.eyy, green.eyy), (s.exy, green.exy)] {
                assert!((a - b).abs() < 2e-3 * b, "{}: σ {a} vs {b}", m.name());
            }
        }
        // an inverted element has no log or Almansi strain
        let bad = Gradient {
            ux: -2.0,
            ..Default::default()
        };
        assert!(StrainMeasure::Log.of(&bad).exx.is_nan());
        assert!("Hencky".parse::<StrainMeasure>().is_err());
        assert_eq!(" LOG".parse::<StrainMeasure>().unwrap(), StrainMeasure::Log);
    }
}
