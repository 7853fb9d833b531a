//! Known displacement fields (ground truth) and the inverse map used to render them.
//!
//! A field gives the displacement `u(X) = (u, v)` at reference position `X` and its exact
//! gradient; Green–Lagrange strain follows from the gradient ([`crate::strain::kinematics`]). Rendering a
//! deformed image needs, for every pixel `x`, the reference point `X` with `X + u(X) = x`; it is
//! found by Newton's method `X ← X − (I + ∇u(X))⁻¹ (X + u(X) − x)` from `X₀ = x − u(x)`.
//!
//! Fields:
//! - translation and affine maps `u = t + A·(X − c)` (uniform strain, shear, rotation about c);
//! - the stiffener boundary layer: a band `|Y − y_b| ≤ w/2` along x with `E_yy = e_band`, and
//!   outside it `E_yy(d) = e_far·(1 + (k − 1)·exp(−d/δ))` at distance `d` from the band edge,
//!   `v` depending on `Y` only (`v_y = √(1 + 2E_yy) − 1`, integrated in closed form) and a uniform
//!   `E_xx` from `u = (√(1 + 2 e_xx) − 1)(X − c_x)`; `E_xy = 0`;
//! - a quadratic field about c: `u = t + A·ξ + ½ ξᵀ B_u ξ` (and v with `B_v`), ξ = X − c, whose
//!   gradient is `A + B ξ` (exactly the second-order shape function's model);
//! - a sinusoid: one displacement component `A·sin(2π s / P + φ)` along x or y;
//! - the star of the DIC Challenge 2.0: `v = A·cos θ`, `θ = 2π(Y − y_c)/p(X)`, with the period
//!   growing linearly across the width, `p(X) = p₀ + (p₁ − p₀)·X/W`, so that the centre line
//!   `Y = y_c` carries `v = A` at every period; `v_x = A·θ·sin θ·p'/p`, `v_y = −A·(2π/p)·sin θ`.
//!   Its strain variant `v = (ε·p/2π)·sin θ` has `v_y = ε·cos θ` (ε on the centre line at every
//!   period) and `v_x = (ε·p'/2π)(sin θ − θ·cos θ)`. u = 0 in both.

use crate::error::{Error, Result};
use crate::strain::kinematics::{Gradient, GreenLagrange};
use serde::{Deserialize, Serialize};

/// Which displacement component a sinusoid moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Component {
    /// The x displacement u.
    U,
    /// The y displacement v.
    V,
}

/// The coordinate a sinusoid varies along.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Along x (a function of X).
    X,
    /// Along y (a function of Y).
    Y,
}

/// A displacement field with a closed form, in px, over reference coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Deformation {
    /// `u = t + A·(X − c)` with `A = [[ux, uy], [vx, vy]]`.
    Affine {
        /// Translation in x (px): u at the centre.
        u0: f64,
        /// Translation in y (px): v at the centre.
        v0: f64,
        /// `∂u/∂x`.
        ux: f64,
        /// `∂u/∂y`.
        uy: f64,
        /// `∂v/∂x`.
        vx: f64,
        /// `∂v/∂y`.
        vy: f64,
        /// Centre of the map, x (px).
        cx: f64,
        /// Centre of the map, y (px).
        cy: f64,
    },
    /// `u = t + A·ξ + ½ ξᵀ B_u ξ`, `v = … + ½ ξᵀ B_v ξ` with `ξ = X − c` (see module docs).
    Quadratic {
        /// u at the centre (px).
        u0: f64,
        /// v at the centre (px).
        v0: f64,
        /// `∂u/∂x` at the centre.
        ux: f64,
        /// `∂u/∂y` at the centre.
        uy: f64,
        /// `∂v/∂x` at the centre.
        vx: f64,
        /// `∂v/∂y` at the centre.
        vy: f64,
        /// `∂²u/∂x²` (1/px).
        uxx: f64,
        /// `∂²u/∂x∂y` (1/px).
        uxy: f64,
        /// `∂²u/∂y²` (1/px).
        uyy: f64,
        /// `∂²v/∂x²` (1/px).
        vxx: f64,
        /// `∂²v/∂x∂y` (1/px).
        vxy: f64,
        /// `∂²v/∂y²` (1/px).
        vyy: f64,
        /// Centre of the map, x (px).
        cx: f64,
        /// Centre of the map, y (px).
        cy: f64,
    },
    /// The stiffener boundary layer (see module docs).
    BoundaryLayer {
        /// The band's centre line `y_b` (px).
        band_centre_y: f64,
        /// The band's width `w` (px).
        band_width: f64,
        /// Green–Lagrange `E_yy` inside the band.
        e_band: f64,
        /// `E_yy` far from the band.
        e_far: f64,
        /// `k`: `E_yy` at the band edge over `e_far`.
        peak_ratio: f64,
        /// `δ`: decay length (px) of the excess strain away from the band.
        decay_length: f64,
        /// The uniform Green–Lagrange `E_xx`.
        e_xx: f64,
        /// Where u = 0 (px).
        cx: f64,
    },
    /// One component `A·sin(2π·s/P + φ)` with `s` the X or Y coordinate.
    Sinusoid {
        /// The displacement component that varies.
        component: Component,
        /// The coordinate it varies along.
        along: Axis,
        /// `A` (px).
        amplitude: f64,
        /// `P` (px).
        period: f64,
        /// `φ` (radians).
        phase: f64,
    },
    /// The DIC Challenge 2.0 star (see module docs).
    Star {
        /// `A` (px), or the strain amplitude ε when `strain` is set.
        amplitude: f64,
        /// `p₀`: the period (px) at X = 0.
        period_min: f64,
        /// `p₁`: the period (px) at X = W.
        period_max: f64,
        /// `W` (px): the width over which the period grows from `p₀` to `p₁`.
        span: f64,
        /// `y_c` (px): the centre line.
        centre_y: f64,
        /// The strain variant: ε on the centre line instead of A.
        strain: bool,
    },
}

/// The parameters of a [`Deformation`] by position, so that a method binds those it uses in one
/// pattern: `Affine(t, A, c)` for `u = t + A·(X − c)`; `Quad(t, A, [B_u, B_v], c)` with
/// `B = [∂²/∂x², ∂²/∂x∂y, ∂²/∂y²]`; `Layer([y_b, w, e_band, e_far, k, δ],
/// [e_xx, c_x])` for the boundary layer (band centre and width, band and far strain, peak ratio,
/// decay length; the uniform E_xx and its centre); `Sine(component, along, [A, P, φ])`;
/// `Star([A or ε, p₀, p₁, W, y_c], strain)`.
#[derive(Clone, Copy)]
enum Parts {
    Affine([f64; 2], [[f64; 2]; 2], [f64; 2]),
    Quad([f64; 2], [[f64; 2]; 2], [[f64; 3]; 2], [f64; 2]),
    Layer([f64; 6], [f64; 2]),
    Sine(Component, Axis, [f64; 3]),
    Star([f64; 5], bool),
}

impl Deformation {
    /// The field's parameters as [`Parts`].
    #[inline]
    fn parts(&self) -> Parts {
        match *self {
            Deformation::Affine {
                u0,
                v0,
                ux,
                uy,
                vx,
                vy,
                cx,
                cy,
            } => Parts::Affine([u0, v0], [[ux, uy], [vx, vy]], [cx, cy]),
            Deformation::Quadratic {
                u0,
                v0,
                ux,
                uy,
                vx,
                vy,
                uxx,
                uxy,
                uyy,
                vxx,
                vxy,
                vyy,
                cx,
                cy,
            } => Parts::Quad(
                [u0, v0],
                [[ux, uy], [vx, vy]],
                [[uxx, uxy, uyy], [vxx, vxy, vyy]],
                [cx, cy],
            ),
            Deformation::BoundaryLayer {
                band_centre_y: y_b,
                band_width: w,
                e_band,
                e_far,
                peak_ratio: k,
                decay_length: delta,
                e_xx,
                cx,
            } => Parts::Layer([y_b, w, e_band, e_far, k, delta], [e_xx, cx]),
            Deformation::Sinusoid {
                component,
                along,
                amplitude,
                period,
                phase,
            } => Parts::Sine(component, along, [amplitude, period, phase]),
            Deformation::Star {
                amplitude,
                period_min,
                period_max,
                span,
                centre_y,
                strain,
            } => Parts::Star([amplitude, period_min, period_max, span, centre_y], strain),
        }
    }

    /// The DIC Challenge 2.0 star as `dicurve synth --case star` renders it by default: 2000 x 501
    /// px, period 10 → 150 px across the width, centre line y = 250, amplitude 0.5 px (or, for
    /// the strain variant, ε = 5 %).
    pub fn challenge_star(strain: bool) -> Self {
        Deformation::Star {
            amplitude: if strain { 0.05 } else { 0.5 },
            period_min: 10.0,
            period_max: 150.0,
            span: 2000.0,
            centre_y: 250.0,
            strain,
        }
    }

    /// The star's period `p(X)` (px) at column `x`; `None` for other fields.
    pub fn star_period(&self, x: f64) -> Option<f64> {
        let Parts::Star([_, p0, p1, w, _], _) = self.parts() else {
            return None;
        };
        Some(p0 + (p1 - p0) * x / w)
    }

    /// The star's v and its gradient (v_x, v_y) at (x, y).
    fn star_v(a: f64, [p0, p1, w, yc]: [f64; 4], strain: bool, x: f64, y: f64) -> [f64; 3] {
        let p = p0 + (p1 - p0) * x / w;
        let dp = (p1 - p0) / w;
        let theta = std::f64::consts::TAU * (y - yc) / p;
        let (s, c) = theta.sin_cos();
        if strain {
            let k = a / std::f64::consts::TAU;
            [k * p * s, k * dp * (s - theta * c), a * c]
        } else {
            [
                a * c,
                a * theta * s * dp / p,
                -a * std::f64::consts::TAU / p * s,
            ]
        }
    }

    /// A rigid translation.
    pub fn translation(u: f64, v: f64) -> Self {
        Self::affine([u, v], [[0.0; 2]; 2], [0.0, 0.0])
    }
    /// `u = t + A·(X − c)`.
    pub fn affine(t: [f64; 2], a: [[f64; 2]; 2], c: [f64; 2]) -> Self {
        Deformation::Affine {
            u0: t[0],
            v0: t[1],
            ux: a[0][0],
            uy: a[0][1],
            vx: a[1][0],
            vy: a[1][1],
            cx: c[0],
            cy: c[1],
        }
    }
    /// The quadratic field about `c` with displacement `t`, gradient `a` (`[[u_x, u_y], [v_x,
    /// v_y]]`) at `c` and second derivatives `b` (`[[u_xx, u_xy, u_yy], [v_xx, v_xy, v_yy]]`).
    pub fn quadratic(t: [f64; 2], a: [[f64; 2]; 2], b: [[f64; 3]; 2], c: [f64; 2]) -> Self {
        Deformation::Quadratic {
            u0: t[0],
            v0: t[1],
            ux: a[0][0],
            uy: a[0][1],
            vx: a[1][0],
            vy: a[1][1],
            uxx: b[0][0],
            uxy: b[0][1],
            uyy: b[0][2],
            vxx: b[1][0],
            vxy: b[1][1],
            vyy: b[1][2],
            cx: c[0],
            cy: c[1],
        }
    }
    /// Uniform stretch with displacement gradients `u_x = sx`, `v_y = sy`, plus a shift, about `c`.
    pub fn uniform_strain(sx: f64, sy: f64, shift: [f64; 2], c: [f64; 2]) -> Self {
        Self::affine(shift, [[sx, 0.0], [0.0, sy]], c)
    }
    /// Rigid rotation by `degrees` (counter-clockwise on screen is negative, y points down) about `c`.
    pub fn rotation(degrees: f64, shift: [f64; 2], c: [f64; 2]) -> Self {
        let (s, co) = degrees.to_radians().sin_cos();
        Self::affine(shift, [[co - 1.0, -s], [s, co - 1.0]], c)
    }

    /// Checks parameters for sense (finite, positive lengths, no folding).
    pub fn validate(&self) -> Result<()> {
        let finite = |vals: &[f64]| vals.iter().all(|v| v.is_finite());
        match self.parts() {
            Parts::Affine([u0, v0], [[ux, uy], [vx, vy]], [cx, cy]) => {
                if !finite(&[u0, v0, ux, uy, vx, vy, cx, cy]) {
                    return Err(Error::param("affine field: non-finite parameter"));
                }
                let g = Gradient { ux, uy, vx, vy };
                if g.jacobian() <= 0.05 {
                    return Err(Error::param("affine field folds or collapses the image"));
                }
            }
            Parts::Quad(t, a, b, c) => {
                let mut values = [t[0], t[1], c[0], c[1]]
                    .into_iter()
                    .chain(a.concat())
                    .chain(b.concat());
                if !values.all(f64::is_finite) {
                    return Err(Error::param("quadratic field: non-finite parameter"));
                }
                // (where it folds away from the centre depends on the frame: rendering fails
                // there)
                let g = Gradient {
                    ux: a[0][0],
                    uy: a[0][1],
                    vx: a[1][0],
                    vy: a[1][1],
                };
                if g.jacobian() <= 0.05 {
                    return Err(Error::param(
                        "quadratic field folds or collapses the image at its centre",
                    ));
                }
            }
            Parts::Layer([y_b, w, e_band, e_far, k, delta], [e_xx, cx]) => {
                if !finite(&[y_b, w, e_band, e_far, k, delta, e_xx, cx])
                    || w < 0.0
                    || delta <= 0.0
                    || k <= 0.0
                {
                    return Err(Error::param(
                        "boundary layer: width >= 0, decay length > 0 and peak ratio > 0 needed",
                    ));
                }
                let lo = e_band.min(e_far).min(e_far * k).min(e_xx);
                if lo <= -0.45 {
                    return Err(Error::param(
                        "boundary layer: strain below -0.45 folds the image",
                    ));
                }
            }
            Parts::Sine(_, _, [amplitude, period, phase]) => {
                if !finite(&[amplitude, period, phase]) || period <= 0.0 {
                    return Err(Error::param("sinusoid: period must be > 0"));
                }
                if amplitude.abs() * std::f64::consts::TAU / period >= 0.9 {
                    return Err(Error::param(
                        "sinusoid: amplitude·2π/period >= 0.9 would fold the image",
                    ));
                }
            }
            Parts::Star([a, p0, p1, w, yc], strain) => {
                if !finite(&[a, p0, p1, w, yc]) || p0 <= 0.0 || p1 <= 0.0 || w <= 0.0 {
                    return Err(Error::param(
                        "star: periods and width must be finite and > 0",
                    ));
                }
                let peak = if strain {
                    a.abs()
                } else {
                    a.abs() * std::f64::consts::TAU / p0.min(p1)
                };
                if peak >= 0.9 {
                    return Err(Error::param(
                        "star: a strain amplitude (or A·2π/period) of 0.9 or more folds the image",
                    ));
                }
            }
        }
        Ok(())
    }

    /// True when the inverse map splits: `X` depends on `x` only and `Y` on `y` only, so a renderer
    /// may solve it once per sample column and row.
    pub fn separable(&self) -> bool {
        match *self {
            Deformation::Affine { uy, vx, .. } => uy == 0.0 && vx == 0.0,
            Deformation::Quadratic {
                uy,
                vx,
                uxy,
                uyy,
                vxx,
                vxy,
                ..
            } => [uy, vx, uxy, uyy, vxx, vxy].iter().all(|&g| g == 0.0),
            Deformation::BoundaryLayer { .. } => true,
            Deformation::Sinusoid {
                component, along, ..
            } => matches!(
                (component, along),
                (Component::U, Axis::X) | (Component::V, Axis::Y)
            ),
            Deformation::Star { .. } => false,
        }
    }

    /// Displacement (u, v) in px at reference point (x, y).
    pub fn displacement(&self, x: f64, y: f64) -> [f64; 2] {
        match self.parts() {
            Parts::Affine([u0, v0], [[ux, uy], [vx, vy]], [cx, cy]) => {
                let (dx, dy) = (x - cx, y - cy);
                [u0 + ux * dx + uy * dy, v0 + vx * dx + vy * dy]
            }
            Parts::Quad(t, a, b, [cx, cy]) => {
                let (dx, dy) = (x - cx, y - cy);
                let q = [0.5 * dx * dx, dx * dy, 0.5 * dy * dy];
                std::array::from_fn(|c| {
                    t[c] + a[c][0] * dx
                        + a[c][1] * dy
                        + b[c][0] * q[0]
                        + b[c][1] * q[1]
                        + b[c][2] * q[2]
                })
            }
            Parts::Layer(_, [e_xx, cx]) => {
                let gx = (1.0 + 2.0 * e_xx).sqrt() - 1.0;
                [gx * (x - cx), self.layer_v(y).0]
            }
            Parts::Sine(component, along, [amplitude, period, phase]) => {
                let s = if along == Axis::X { x } else { y };
                let d = amplitude * (std::f64::consts::TAU * s / period + phase).sin();
                match component {
                    Component::U => [d, 0.0],
                    Component::V => [0.0, d],
                }
            }
            Parts::Star([a, p0, p1, w, yc], strain) => {
                [0.0, Self::star_v(a, [p0, p1, w, yc], strain, x, y)[0]]
            }
        }
    }

    /// Displacement gradient at reference point (x, y).
    pub fn gradient(&self, x: f64, y: f64) -> Gradient {
        match self.parts() {
            Parts::Affine(_, [[ux, uy], [vx, vy]], _) => Gradient { ux, uy, vx, vy },
            Parts::Quad(_, a, b, [cx, cy]) => {
                let (dx, dy) = (x - cx, y - cy);
                let d = |c: usize| {
                    (
                        a[c][0] + b[c][0] * dx + b[c][1] * dy,
                        a[c][1] + b[c][1] * dx + b[c][2] * dy,
                    )
                };
                let ((ux, uy), (vx, vy)) = (d(0), d(1));
                Gradient { ux, uy, vx, vy }
            }
            Parts::Layer(_, [e_xx, _]) => Gradient {
                ux: (1.0 + 2.0 * e_xx).sqrt() - 1.0,
                uy: 0.0,
                vx: 0.0,
                vy: self.layer_v(y).1,
            },
            Parts::Sine(component, along, [amplitude, period, phase]) => {
                let w = std::f64::consts::TAU / period;
                let s = if along == Axis::X { x } else { y };
                let d = amplitude * w * (w * s + phase).cos();
                let mut g = Gradient::default();
                match (component, along) {
                    (Component::U, Axis::X) => g.ux = d,
                    (Component::U, Axis::Y) => g.uy = d,
                    (Component::V, Axis::X) => g.vx = d,
                    (Component::V, Axis::Y) => g.vy = d,
                }
                g
            }
            Parts::Star([a, p0, p1, w, yc], strain) => {
                let [_, vx, vy] = Self::star_v(a, [p0, p1, w, yc], strain, x, y);
                Gradient {
                    ux: 0.0,
                    uy: 0.0,
                    vx,
                    vy,
                }
            }
        }
    }

    /// Exact Green–Lagrange strain at reference point (x, y).
    pub fn strain(&self, x: f64, y: f64) -> GreenLagrange {
        self.gradient(x, y).green_lagrange()
    }

    /// Boundary layer: v(Y) and v_y(Y).
    fn layer_v(&self, y: f64) -> (f64, f64) {
        let Parts::Layer([y_b, w, e_band, e_far, k, delta], _) = self.parts() else {
            return (0.0, 0.0);
        };
        let gb = (1.0 + 2.0 * e_band).sqrt() - 1.0;
        let half = 0.5 * w;
        let dy = y - y_b;
        if dy.abs() <= half {
            return (gb * dy, gb);
        }
        let d = dy.abs() - half;
        let (vd, g) = layer_integral(d, e_far, k, delta);
        let v = gb * half + vd;
        if dy > 0.0 {
            (v, g)
        } else {
            (-v, g)
        }
    }

    /// The Green–Lagrange E_yy of the boundary layer in closed form (the defining profile).
    pub fn layer_eyy(&self, y: f64) -> Option<f64> {
        let Parts::Layer([y_b, w, e_band, e_far, k, delta], _) = self.parts() else {
            return None;
        };
        let d = (y - y_b).abs() - 0.5 * w;
        Some(if d <= 0.0 {
            e_band
        } else {
            e_far * (1.0 + (k - 1.0) * (-d / delta).exp())
        })
    }

    /// Largest |u| or |v| over the rectangle [0, width] x [0, height], sampled on a 17 x 17 lattice
    /// (used to size the pattern margin).
    pub fn max_displacement(&self, width: f64, height: f64) -> f64 {
        let mut m: f64 = 0.0;
        for i in 0..=16 {
            for j in 0..=16 {
                let [u, v] = self.displacement(width * i as f64 / 16.0, height * j as f64 / 16.0);
                m = m.max(u.abs()).max(v.abs());
            }
        }
        m
    }

    /// Solves `X + u(X) = x` for the reference point `X` of image point `x`.
    /// Returns `X` and the final residual |X + u(X) − x| in px.
    pub fn inverse(&self, x: f64, y: f64) -> Result<([f64; 2], f64)> {
        if let Parts::Affine([u0, v0], [[ux, uy], [vx, vy]], [cx, cy]) = self.parts() {
            // (I + A)(X − c) = x − c − t
            let (a, b, c, d) = (1.0 + ux, uy, vx, 1.0 + vy);
            let det = a * d - b * c;
            let (rx, ry) = (x - cx - u0, y - cy - v0);
            let xs = [cx + (d * rx - b * ry) / det, cy + (a * ry - c * rx) / det];
            let [u, v] = self.displacement(xs[0], xs[1]);
            let res = ((xs[0] + u - x).powi(2) + (xs[1] + v - y).powi(2)).sqrt();
            return Ok((xs, res));
        }
        let [u, v] = self.displacement(x, y);
        self.inverse_from(x, y, [x - u, y - v])
    }

    /// Newton iteration for the inverse map from a starting guess.
    pub fn inverse_from(&self, x: f64, y: f64, start: [f64; 2]) -> Result<([f64; 2], f64)> {
        let mut p = start;
        let mut res = f64::INFINITY;
        for _ in 0..50 {
            let [u, v] = self.displacement(p[0], p[1]);
            let (fx, fy) = (p[0] + u - x, p[1] + v - y);
            res = (fx * fx + fy * fy).sqrt();
            if res < 1e-11 {
                return Ok((p, res));
            }
            let g = self.gradient(p[0], p[1]);
            let (a, b, c, d) = (1.0 + g.ux, g.uy, g.vx, 1.0 + g.vy);
            let det = a * d - b * c;
            if det.abs() < 1e-12 || !det.is_finite() {
                break;
            }
            p[0] -= (d * fx - b * fy) / det;
            p[1] -= (a * fy - c * fx) / det;
        }
        if res < 1e-9 {
            Ok((p, res))
        } else {
            Err(Error::Measurement(format!(
                "inverse map did not converge at ({x:.3}, {y:.3}): residual {res:.3e} px"
            )))
        }
    }
}

/// ∫₀ᵈ (√(1 + 2E(s)) − 1) ds and its integrand at d, for `E(s) = e·(1 + (k−1)e^{−s/δ})`.
///
/// With `a = 1 + 2e`, `b = 2e(k − 1)`, `t = s/δ` and `q = √(a + b e^{−t})`:
/// `∫ q dt = −2q − √a·ln(|q − √a| / (q + √a))`, where `|q − √a| = |b| e^{−t} / (q + √a)`
/// is used to avoid cancellation.
fn layer_integral(d: f64, e: f64, k: f64, delta: f64) -> (f64, f64) {
    let a = 1.0 + 2.0 * e;
    let b = 2.0 * e * (k - 1.0);
    let q_at = |t: f64| (a + b * (-t).exp()).sqrt();
    let t = d / delta;
    let g = q_at(t) - 1.0;
    if b.abs() < 1e-300 {
        return ((a.sqrt() - 1.0) * d, g);
    }
    let ra = a.sqrt();
    // antiderivative without its constant ln|b| (it cancels between the limits)
    let f = |t: f64| {
        let q = q_at(t);
        let lnq = -t - 2.0 * (q + ra).ln();
        -2.0 * q - ra * lnq
    };
    (delta * (f(t) - f(0.0)) - d, g)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer() -> Deformation {
        Deformation::BoundaryLayer {
            band_centre_y: 600.0,
            band_width: 165.0,
            e_band: 0.0005,
            e_far: 0.01,
            peak_ratio: 3.0,
            decay_length: 55.0,
            e_xx: 0.002,
            cx: 812.0,
        }
    }

    #[test]
    fn boundary_layer_strain_matches_its_closed_form_by_finite_differences() {
        let f = layer();
        let h = 1e-3;
        let mut worst: f64 = 0.0;
        for i in 0..400 {
            let y = 3.0 * i as f64 + 0.37;
            let x = 100.0 + i as f64;
            // central differences of u, v (not the analytic gradient)
            let du_dx = (f.displacement(x + h, y)[0] - f.displacement(x - h, y)[0]) / (2.0 * h);
            let du_dy = (f.displacement(x, y + h)[0] - f.displacement(x, y - h)[0]) / (2.0 * h);
            let dv_dx = (f.displacement(x + h, y)[1] - f.displacement(x - h, y)[1]) / (2.0 * h);
            let dv_dy = (f.displacement(x, y + h)[1] - f.displacement(x, y - h)[1]) / (2.0 * h);
            let g = Gradient {
                ux: du_dx,
                uy: du_dy,
                vx: dv_dx,
                vy: dv_dy,
            };
            let e = g.green_lagrange();
            let band_edge = ((y - 600.0).abs() - 82.5).abs();
            if band_edge < 2.0 * h {
                continue; // the strain jumps at the band edge
            }
            worst = worst.max((e.eyy - f.layer_eyy(y).unwrap()).abs());
            worst = worst.max((e.exx - 0.002).abs()).max(e.exy.abs());
        }
        assert!(worst < 1e-6, "worst finite-difference mismatch {worst:e}");
    }

    #[test]
    fn boundary_layer_is_continuous_and_antisymmetric() {
        let f = layer();
        for y in [600.0 - 82.5, 600.0 + 82.5] {
            let a = f.displacement(0.0, y - 1e-9)[1];
            let b = f.displacement(0.0, y + 1e-9)[1];
            assert!((a - b).abs() < 1e-8);
        }
        let vp = f.displacement(0.0, 900.0)[1];
        let vm = f.displacement(0.0, 300.0)[1];
        assert!((vp + vm).abs() < 1e-9);
        // far from the band the gradient tends to sqrt(1 + 2 e_far) - 1
        let g = f.gradient(0.0, 600.0 + 82.5 + 2000.0).vy;
        assert!((g - ((1.02f64).sqrt() - 1.0)).abs() < 1e-12);
    }

    fn stars() -> [Deformation; 2] {
        [false, true].map(Deformation::challenge_star)
    }

    #[test]
    fn star_gradient_matches_finite_differences_and_centre_line_carries_the_amplitude() {
        let h = 1e-4;
        for f in stars() {
            f.validate().unwrap();
            for i in 0..300 {
                let (x, y) = (6.7 * i as f64 + 0.3, 1.7 * i as f64);
                let d = |dx: f64, dy: f64| f.displacement(x + dx, y + dy)[1];
                let g = f.gradient(x, y);
                let vx = (d(h, 0.0) - d(-h, 0.0)) / (2.0 * h);
                let vy = (d(0.0, h) - d(0.0, -h)) / (2.0 * h);
                assert!(
                    (g.vx - vx).abs() < 1e-6 && (g.vy - vy).abs() < 1e-6,
                    "{f:?} at {x},{y}"
                );
                assert_eq!(f.displacement(x, y)[0], 0.0);
                // on the centre line: v = A (displacement star) or v_y = ε (strain star)
                let c = f.gradient(x, 250.0);
                let Deformation::Star { strain, .. } = f else {
                    unreachable!()
                };
                if strain {
                    assert!((c.vy - 0.05).abs() < 1e-15 && c.vx.abs() < 1e-15);
                } else {
                    assert!((f.displacement(x, 250.0)[1] - 0.5).abs() < 1e-15);
                }
            }
            assert_eq!(f.star_period(1000.0), Some(80.0));
        }
        let mut bad = stars()[0].clone();
        if let Deformation::Star { period_min, .. } = &mut bad {
            *period_min = 3.0; // A·2π/p = 1.05 folds
        }
        assert!(bad.validate().is_err());
    }

    #[test]
    fn inverse_map_converges_for_gradients_up_to_0_3() {
        let fields = [
            Deformation::affine([3.0, -2.0], [[0.3, -0.3], [0.3, 0.3]], [50.0, 50.0]),
            Deformation::rotation(17.0, [1.0, 2.0], [40.0, 60.0]),
            Deformation::Sinusoid {
                component: Component::U,
                along: Axis::X,
                amplitude: 0.3 * 40.0 / std::f64::consts::TAU,
                period: 40.0,
                phase: 0.3,
            },
            Deformation::Sinusoid {
                component: Component::V,
                along: Axis::X,
                amplitude: 0.3 * 40.0 / std::f64::consts::TAU,
                period: 40.0,
                phase: 0.0,
            },
            Deformation::BoundaryLayer {
                band_centre_y: 50.0,
                band_width: 20.0,
                e_band: 0.0,
                e_far: 0.1,
                peak_ratio: 3.0,
                decay_length: 10.0,
                e_xx: 0.3,
                cx: 0.0,
            },
            stars()[0].clone(),
            stars()[1].clone(),
            Deformation::quadratic(
                [1.0, -0.5],
                [[0.1, -0.05], [0.08, 0.12]],
                [[0.002, -0.001, 0.0015], [-0.0015, 0.002, 0.001]],
                [50.0, 55.0],
            ),
        ];
        for f in &fields {
            f.validate().unwrap();
            for i in 0..50 {
                for j in 0..50 {
                    let (x, y) = (i as f64 * 2.1, j as f64 * 2.3);
                    let (p, res) = f.inverse(x, y).unwrap();
                    assert!(res < 1e-9, "{f:?} residual {res}");
                    let [u, v] = f.displacement(p[0], p[1]);
                    assert!((p[0] + u - x).abs() < 1e-9 && (p[1] + v - y).abs() < 1e-9);
                }
            }
        }
    }

    /// The quadratic field: its gradient against central differences of its displacement
    /// (exact for a quadratic up to rounding), its second differences against the parameters,
    /// and its separability.
    #[test]
    fn quadratic_gradient_matches_finite_differences() {
        let b = [[0.002, -0.001, 0.0015], [-0.0015, 0.002, 0.001]];
        let f = Deformation::quadratic([1.0, -0.5], [[0.1, -0.05], [0.08, 0.12]], b, [50.0, 55.0]);
        f.validate().unwrap();
        let h = 0.5;
        for (x, y) in [(50.0, 55.0), (10.0, 90.0), (80.0, 20.0)] {
            let d = |dx: f64, dy: f64| f.displacement(x + dx, y + dy);
            let g = f.gradient(x, y);
            let fd = |c: usize, ex: f64, ey: f64| {
                (d(ex * h, ey * h)[c] - d(-ex * h, -ey * h)[c]) / (2.0 * h)
            };
            for (got, want) in [
                (g.ux, fd(0, 1.0, 0.0)),
                (g.uy, fd(0, 0.0, 1.0)),
                (g.vx, fd(1, 1.0, 0.0)),
                (g.vy, fd(1, 0.0, 1.0)),
            ] {
                assert!((got - want).abs() < 1e-12, "{got} vs {want} at ({x}, {y})");
            }
            for (c, bc) in b.iter().enumerate() {
                let xx = (d(h, 0.0)[c] - 2.0 * d(0.0, 0.0)[c] + d(-h, 0.0)[c]) / (h * h);
                let yy = (d(0.0, h)[c] - 2.0 * d(0.0, 0.0)[c] + d(0.0, -h)[c]) / (h * h);
                let xy = (d(h, h)[c] - d(h, -h)[c] - d(-h, h)[c] + d(-h, -h)[c]) / (4.0 * h * h);
                for (got, want) in [(xx, bc[0]), (xy, bc[1]), (yy, bc[2])] {
                    assert!((got - want).abs() < 1e-10, "{got} vs {want}");
                }
            }
        }
        assert!(!f.separable());
        let s = Deformation::quadratic(
            [0.0; 2],
            [[0.0; 2]; 2],
            [[1e-3, 0.0, 0.0], [0.0, 0.0, 1e-3]],
            [0.0; 2],
        );
        assert!(s.separable());
    }

    #[test]
    fn validate_rejects_nonsense() {
        assert!(
            Deformation::affine([0.0; 2], [[-1.0, 0.0], [0.0, 0.0]], [0.0; 2])
                .validate()
                .is_err()
        );
        assert!(Deformation::Sinusoid {
            component: Component::U,
            along: Axis::X,
            amplitude: 10.0,
            period: 0.0,
            phase: 0.0
        }
        .validate()
        .is_err());
    }
}
