//! Second-order IC-GN (the shape-function option `--shape-order 2`): the warp adds the second
//! derivatives of the displacement,
//! `W(ξ; p) = ξ + d(ξ)`, `d = (u + u_x dx + u_y dy + ½u_xx dx² + u_xy dx dy + ½u_yy dy², v + …)`
//! with `p = (u, u_x, u_y, u_xx, u_xy, u_yy, v, v_x, v_y, v_xx, v_xy, v_yy)`.
//!
//! The criterion is ZNSSD as in [`super::icgn`]; the steepest-descent rows are
//! `J = ∇f · ∂W/∂p = (f_x q, f_y q)` with `q = (1, dx, dy, ½dx², dx dy, ½dy²)`, the 12 x 12
//! Hessian `Σ J Jᵀ` comes from the reference and is factorised once per point. The update
//! `W(p) ← W(p) ∘ W(Δp)⁻¹` is taken to first order in `Δp`: with `δ` the displacement of
//! `Δp`, `d' = d − (I + ∇d) δ`, truncated to second order in ξ. At the fixed point (`Δp = 0`)
//! this is exact; the truncation only changes how fast the iteration gets there. It stops when
//! the update moves the subset edge by less than the tolerance,
//! `√(Δu² + Δv² + h²|Δ∇u|² + h⁴(¼Δu_xx² + Δu_xy² + ¼Δu_yy²) + (the same for v))`. Every warped
//! pixel is checked against the interpolation range (a quadratic map need not keep its extremes
//! at the corners). The field keeps the first-order part at the centre (`u`, `v` and their
//! gradients), which is exact there. Scalar `f64` code: a full frame correlates in about 4x the
//! time of the first-order vector path (1.1 s against 0.25 s, 2 threads).

use super::icgn::Stopping;
use super::subset::{cholesky, cholesky_solve, Reference};
use crate::field::{Point, Status, Warp};
use crate::interp::{quintic_weights, BSpline, Kernel};

const P: usize = 12;

/// The reference subset of one point for second-order IC-GN (scratch reused between points).
#[derive(Clone, Debug)]
pub struct Subset2 {
    pub half: usize,
    cx: usize,
    cy: usize,
    /// `f̃ = f − f_m`, `f_x`, `f_y` row-major over the subset.
    f: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    df: f64,
    sum_j: [f64; P],
    sum_jf: [f64; P],
    chol: [[f64; P]; P],
}

#[inline(always)]
fn q_terms(dx: f64, dy: f64) -> [f64; 6] {
    [1.0, dx, dy, 0.5 * dx * dx, dx * dy, 0.5 * dy * dy]
}

impl Subset2 {
    pub fn new(half: usize) -> Self {
        let n = (2 * half + 1) * (2 * half + 1);
        Subset2 {
            half,
            cx: 0,
            cy: 0,
            f: vec![0.0; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            df: 0.0,
            sum_j: [0.0; P],
            sum_jf: [0.0; P],
            chol: [[0.0; P]; P],
        }
    }

    /// Loads the subset at (cx, cy), which must lie `half` px inside the image; the texture
    /// rules are those of [`super::subset::Subset::load`] (`min(Σf_x², Σf_y²)/N` against
    /// `min_texture`, a non-zero `Δf`, a positive definite Hessian).
    pub fn load(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
    ) -> Result<(), Status> {
        let h = self.half;
        debug_assert!(cx >= h && cy >= h && cx + h < r.width && cy + h < r.height);
        self.cx = cx;
        self.cy = cy;
        let side = 2 * h + 1;
        let n = (side * side) as f64;
        let mut sf = 0.0;
        for j in 0..side {
            let row = (cy + j - h) * r.width + cx - h;
            for i in 0..side {
                let k = j * side + i;
                self.f[k] = f64::from(r.f[row + i]);
                self.fx[k] = f64::from(r.fx[row + i]);
                self.fy[k] = f64::from(r.fy[row + i]);
                sf += self.f[k];
            }
        }
        let fm = sf / n;
        let mut hm = [[0.0f64; P]; P];
        let (mut ex, mut ey, mut sff) = (0.0, 0.0, 0.0);
        let mut sj = [0.0; P];
        let mut sjf = [0.0; P];
        for j in 0..side {
            let dy = j as f64 - h as f64;
            for i in 0..side {
                let dx = i as f64 - h as f64;
                let k = j * side + i;
                self.f[k] -= fm;
                let (f, a, b) = (self.f[k], self.fx[k], self.fy[k]);
                sff += f * f;
                ex += a * a;
                ey += b * b;
                let q = q_terms(dx, dy);
                let mut jr = [0.0; P];
                for t in 0..6 {
                    jr[t] = a * q[t];
                    jr[t + 6] = b * q[t];
                }
                for r1 in 0..P {
                    sj[r1] += jr[r1];
                    sjf[r1] += jr[r1] * f;
                    for c1 in 0..=r1 {
                        hm[r1][c1] += jr[r1] * jr[c1];
                    }
                }
            }
        }
        if ex.min(ey) / n < min_texture {
            return Err(Status::NoTexture);
        }
        self.df = sff.max(0.0).sqrt();
        if !(self.df > 1e-9) {
            return Err(Status::NoTexture);
        }
        self.sum_j = sj;
        self.sum_jf = sjf;
        self.chol = cholesky(&hm).ok_or(Status::NoTexture)?;
        Ok(())
    }
}

/// `W(p) ∘ W(Δp)⁻¹` to first order in `Δp` (see the module docs), on the 12 parameters.
fn compose(p: &[f64; P], d: &[f64; P]) -> [f64; P] {
    // F(ξ) = I + ∇d(ξ) = F0 + F1x dx + F1y dy
    let f0 = [[1.0 + p[1], p[2]], [p[7], 1.0 + p[8]]];
    let f1x = [[p[3], p[4]], [p[9], p[10]]];
    let f1y = [[p[4], p[5]], [p[10], p[11]]];
    // δ(ξ) = δ0 + Dδ ξ + δ2(ξ), per component c: (const, x, y, xx/2, xy, yy/2)
    let dc = |c: usize| &d[6 * c..6 * c + 6];
    let mut out = *p;
    for r in 0..2 {
        // (F δ)_r = Σ_c F_rc δ_c, coefficient by coefficient up to second order
        let mut t = [0.0f64; 6];
        for c in 0..2 {
            let dl = dc(c);
            // F0 δ
            for k in 0..6 {
                t[k] += f0[r][c] * dl[k];
            }
            // (F1x dx + F1y dy) (δ0 + δx dx + δy dy): linear and quadratic terms
            t[1] += f1x[r][c] * dl[0];
            t[2] += f1y[r][c] * dl[0];
            // dx² coefficient of ½·(xx) form: stored as the second derivative, so ×2
            t[3] += 2.0 * f1x[r][c] * dl[1];
            t[4] += f1x[r][c] * dl[2] + f1y[r][c] * dl[1];
            t[5] += 2.0 * f1y[r][c] * dl[2];
        }
        for k in 0..6 {
            out[6 * r + k] -= t[k];
        }
    }
    out
}

fn first_order(p: &[f64; P]) -> Warp {
    Warp {
        u: p[0],
        ux: p[1],
        uy: p[2],
        v: p[6],
        vx: p[7],
        vy: p[8],
    }
}

/// Runs second-order IC-GN for the loaded subset from the first-order warp `p0` (second
/// derivatives start at zero).
pub fn solve(s: &Subset2, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
    match g.kernel() {
        // SAFETY: `run` checks every warped pixel against the valid range before evaluating.
        Kernel::CubicBSpline => run(s, g, p0, stop, |x, y| unsafe { g.cubic_unchecked(x, y) }),
        Kernel::QuinticBSpline => run(s, g, p0, stop, |x, y| {
            g.eval_taps::<6>(x, y, 2, quintic_weights)
        }),
        // SAFETY: as above.
        Kernel::Bilinear => run(s, g, p0, stop, |x, y| unsafe { g.linear_unchecked(x, y) }),
    }
}

#[inline(always)]
fn run(
    s: &Subset2,
    g: &BSpline,
    p0: Warp,
    stop: &Stopping,
    interp: impl Fn(f64, f64) -> f64,
) -> Point {
    let h = s.half as f64;
    let side = 2 * s.half + 1;
    let n = (side * side) as f64;
    let (wmax, hmax) = (g.width() as f64 - 1.99, g.height() as f64 - 1.99);
    let (cx, cy) = (s.cx as f64, s.cy as f64);
    let mut p = [0.0f64; P];
    (p[0], p[1], p[2], p[6], p[7], p[8]) = (p0.u, p0.ux, p0.uy, p0.v, p0.vx, p0.vy);
    let fail = |status, it| Point {
        iterations: it,
        ..Point::invalid(status)
    };
    let mut zncc = f64::NAN;
    for it in 1..=stop.max_iterations {
        if p.iter().any(|v| !v.is_finite()) {
            return fail(Status::Diverged, it);
        }
        let (mut sg, mut sgg, mut sfg) = (0.0, 0.0, 0.0);
        let mut sjg = [0.0f64; P];
        for j in 0..side {
            let dy = j as f64 - h;
            for i in 0..side {
                let dx = i as f64 - h;
                let q = q_terms(dx, dy);
                let du: f64 = (0..6).map(|t| p[t] * q[t]).sum();
                let dv: f64 = (0..6).map(|t| p[6 + t] * q[t]).sum();
                let (x, y) = (cx + dx + du, cy + dy + dv);
                if !(x >= 0.99 && y >= 0.99 && x <= wmax && y <= hmax) {
                    return fail(Status::LeavesImage, it);
                }
                let gv = interp(x, y);
                let k = j * side + i;
                sg += gv;
                sgg += gv * gv;
                sfg += s.f[k] * gv;
                let (a, b) = (s.fx[k] * gv, s.fy[k] * gv);
                for t in 0..6 {
                    sjg[t] += a * q[t];
                    sjg[6 + t] += b * q[t];
                }
            }
        }
        let gm = sg / n;
        let dg2 = sgg - n * gm * gm;
        if !(dg2 > 1e-18) {
            return fail(Status::Diverged, it);
        }
        let dg = dg2.sqrt();
        zncc = (sfg / (s.df * dg)).min(1.0);
        let ratio = s.df / dg;
        let rhs: [f64; P] =
            std::array::from_fn(|k| -(s.sum_jf[k] - ratio * (sjg[k] - gm * s.sum_j[k])));
        let dp = cholesky_solve(&s.chol, &rhs);
        p = compose(&p, &dp);
        let h2 = h * h;
        let lin = dp[1] * dp[1] + dp[2] * dp[2] + dp[7] * dp[7] + dp[8] * dp[8];
        let quad = 0.25 * (dp[3] * dp[3] + dp[5] * dp[5] + dp[9] * dp[9] + dp[11] * dp[11])
            + dp[4] * dp[4]
            + dp[10] * dp[10];
        let norm = (dp[0] * dp[0] + dp[6] * dp[6] + h2 * lin + h2 * h2 * quad).sqrt();
        if norm < stop.tolerance {
            if p.iter().any(|v| !v.is_finite()) || !zncc.is_finite() {
                return fail(Status::Diverged, it);
            }
            let status = if zncc < stop.min_zncc {
                Status::LowCorrelation
            } else {
                Status::Ok
            };
            return Point {
                warp: if status == Status::Ok {
                    first_order(&p)
                } else {
                    Warp::NAN
                },
                zncc,
                iterations: it,
                status,
            };
        }
    }
    Point {
        warp: Warp::NAN,
        zncc,
        iterations: stop.max_iterations,
        status: Status::Diverged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The composed warp applied to ξ against W(p)(W(Δp)⁻¹(ξ)) with a numerical inverse: its
    /// error is under a tenth of that of the naive update `p − Δp` (both are first order in Δp;
    /// the composed one drops only terms of order |Δp|² and |Δp|·|∇²d|·|ξ|³).
    #[test]
    fn composition_matches_the_warps_to_first_order() {
        let p = [
            0.4, 0.01, -0.02, 1e-4, -5e-5, 8e-5, -0.3, 0.015, 0.005, -7e-5, 4e-5, 1.2e-4,
        ];
        let disp = |p: &[f64; P], x: f64, y: f64| {
            let q = q_terms(x, y);
            let du: f64 = (0..6).map(|t| p[t] * q[t]).sum();
            let dv: f64 = (0..6).map(|t| p[6 + t] * q[t]).sum();
            (du, dv)
        };
        for scale in [1e-5, 1e-6] {
            let d: [f64; P] = std::array::from_fn(|k| scale * (k as f64 * 0.37 + 0.2).sin());
            let c = compose(&p, &d);
            let naive: [f64; P] = std::array::from_fn(|k| p[k] - d[k]);
            for (x, y) in [(1.0, 0.0), (3.0, -2.0), (-3.0, 3.0)] {
                // W(Δp)⁻¹(ξ) by fixed-point iteration: η + δ(η) = ξ
                let (mut ex, mut ey) = (x, y);
                for _ in 0..50 {
                    let (a, b) = disp(&d, ex, ey);
                    (ex, ey) = (x - a, y - b);
                }
                let (a, b) = disp(&p, ex, ey);
                let (want_x, want_y) = (ex + a, ey + b);
                let err = |w: &[f64; P]| {
                    let (a, b) = disp(w, x, y);
                    (x + a - want_x).abs().max((y + b - want_y).abs())
                };
                let (e_c, e_n) = (err(&c), err(&naive));
                assert!(
                    e_n > 0.0 && e_c < 0.1 * e_n,
                    "{e_c:e} vs naive {e_n:e} at ({x}, {y})"
                );
            }
        }
    }
}
