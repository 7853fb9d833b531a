//! Anderson acceleration (depth 1) of the IC-GN fixed-point iteration, shared by the second-
//! and higher-order shape functions ([`crate::correlate::icgn::second_order`],
//! [`crate::correlate::icgn::polynomial`]).
//!
//! With the reference Hessian fixed, IC-GN is a fixed-point iteration `x ↦ x + f(x)` (f the
//! composed Gauss–Newton step) that converges linearly; along weakly determined parameters
//! (the curvature terms) the rate is slow, about 0.6 at 0.5 % image noise. From the second
//! iteration on, the last two steps give a secant estimate of the rate, and the step is
//! extrapolated to the fixed point ([`anderson`], at most [`MAX_EXTRAPOLATION`] times the
//! plain step). The iteration stops when the Gauss–Newton update, or after a mixed step the
//! residual the secant model predicts, is under the tolerance in the weighted norm
//! `√(Σ w_k Δp_k²)` (w: the squared displacement each parameter makes at the subset edge).
//! The fixed point, `Σ J r = 0`, does not depend on the mixing.

use crate::correlate::icgn::first_order::{capped, converged, fail, Pass, Stopping, Sums};
use crate::correlate::subset::cholesky_solve;
use crate::field::{Point, Status, Warp};

/// `Σ w_k a_k b_k`.
#[inline(always)]
pub(crate) fn weighted<const N: usize>(w: &[f64; N], a: &[f64; N], b: &[f64; N]) -> f64 {
    (0..N).map(|k| w[k] * a[k] * b[k]).sum()
}

/// The largest Anderson step, in multiples of the plain Gauss–Newton step (a linear iteration
/// of rate ρ is extrapolated by `1/(1 − ρ)`; 4 stands for ρ up to 0.75).
const MAX_EXTRAPOLATION: f64 = 4.0;

/// One Anderson (depth 1) mixing of the fixed-point iteration `x ↦ x + f(x)`: from the step
/// `f` at `x` and the step `f₀` at the previous iterate `x₀`, the step
/// `f − γ (Δx + Δf)` with `γ = ⟨Δf, f⟩ / ⟨Δf, Δf⟩` in the stopping norm's inner product. On
/// a linear iteration of rate ρ along one direction this lands on the fixed point, which turns
/// slow linear convergence along weakly determined terms into a few steps. Also returns the
/// squared norm of the residual the secant model predicts at the mixed point, `f − γΔf`.
/// `None` (take the plain step) when the two steps hardly differ or the mixed step would be more
/// than [`MAX_EXTRAPOLATION`] times the plain one.
pub(crate) fn anderson<const N: usize>(
    w: &[f64; N],
    x: &[f64; N],
    f: &[f64; N],
    x0: &[f64; N],
    f0: &[f64; N],
) -> Option<([f64; N], f64)> {
    let df: [f64; N] = std::array::from_fn(|k| f[k] - f0[k]);
    let dd = weighted(w, &df, &df);
    let ff = weighted(w, f, f);
    if !(dd > 1e-12 * ff) {
        return None;
    }
    let g = weighted(w, &df, f) / dd;
    let m: [f64; N] = std::array::from_fn(|k| f[k] - g * (x[k] - x0[k] + df[k]));
    let mm = weighted(w, &m, &m);
    let r: [f64; N] = std::array::from_fn(|k| f[k] - g * df[k]);
    (mm.is_finite() && mm <= MAX_EXTRAPOLATION * MAX_EXTRAPOLATION * ff)
        .then_some((m, weighted(w, &r, &r)))
}

/// The fixed parts of one subset's Gauss–Newton system: `N` pixels, `Δf`, `Σ J`, `Σ J f̃`, the
/// Cholesky factor of `H` and the stopping norm's weights.
pub(crate) struct System<'a, const P: usize> {
    pub n: f64,
    pub df: f64,
    pub sum_j: &'a [f64; P],
    pub sum_jf: &'a [f64; P],
    pub chol: &'a [[f64; P]; P],
    pub weights: [f64; P],
}

impl<const P: usize> System<'_, P> {
    /// The mixed Gauss–Newton iterations from `p0`: `pass` gives the [`Sums`] for a warp (`None`
    /// when it leaves the interpolation range), `compose` applies an update, `warp` reads the
    /// first-order warp at the centre. Returns the point and the parameters it ended at (those
    /// of its warp when it converged). (The pass is a [`Pass`], not a closure: its
    /// `#[inline(always)]` keeps a vector pass inside the instruction set's compiled code.)
    #[inline(always)]
    pub(crate) fn iterate(
        &self,
        p0: [f64; P],
        stop: &Stopping,
        pass: &impl Pass<[f64; P], Option<Sums<P>>>,
        compose: impl Fn(&[f64; P], &[f64; P]) -> [f64; P],
        warp: impl Fn(&[f64; P]) -> Warp,
    ) -> (Point, [f64; P]) {
        let w = &self.weights;
        let mut p = p0;
        let mut zncc = f64::NAN;
        // the previous iterate and its step
        let mut last: Option<([f64; P], [f64; P])> = None;
        for it in 1..=stop.max_iterations {
            if p.iter().any(|v| !v.is_finite()) {
                return (fail(Status::Diverged, it), p);
            }
            let Some(sums) = pass.sums(&p) else {
                return (fail(Status::LeavesImage, it), p);
            };
            let Some((z, rhs)) = sums.gauss_newton(self.n, self.df, self.sum_j, self.sum_jf) else {
                return (fail(Status::Diverged, it), p);
            };
            zncc = z;
            let dp = cholesky_solve(self.chol, &rhs);
            let next = compose(&p, &dp);
            if weighted(w, &dp, &dp).sqrt() < stop.tolerance {
                let finite = next.iter().all(|v| v.is_finite());
                return (converged(finite.then(|| warp(&next)), zncc, it, stop), next);
            }
            let step: [f64; P] = std::array::from_fn(|k| next[k] - p[k]);
            let mixed = last.and_then(|(px, pf)| anderson(w, &p, &step, &px, &pf));
            last = Some((p, step));
            p = match mixed {
                Some((m, r)) => {
                    let q: [f64; P] = std::array::from_fn(|k| p[k] + m[k]);
                    if r.sqrt() < stop.tolerance {
                        let finite = q.iter().all(|v| v.is_finite());
                        return (converged(finite.then(|| warp(&q)), zncc, it, stop), q);
                    }
                    q
                }
                None => next,
            };
        }
        (capped(zncc, stop), p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a linear iteration `x ↦ x + f(x)`, `f(x) = (ρ − 1)(x − x*)`, one Anderson step from two
    /// iterates lands on `x*` with a predicted residual of 0; a rate whose extrapolation
    /// `1/(1 − ρ)` exceeds [`MAX_EXTRAPOLATION`] is refused.
    #[test]
    fn anderson_lands_on_the_fixed_point_of_a_linear_iteration() {
        let w: [f64; 12] =
            std::array::from_fn(|k| [1.0, 49.0, 49.0, 600.25, 2401.0, 600.25][k % 6]);
        let star: [f64; 12] = std::array::from_fn(|k| 0.1 * k as f64 - 0.4);
        let step = |x: &[f64; 12], rho: f64| -> [f64; 12] {
            std::array::from_fn(|k| (rho - 1.0) * (x[k] - star[k]))
        };
        for rho in [0.3, 0.6, 0.7] {
            let x0: [f64; 12] = std::array::from_fn(|k| star[k] + 0.01 * (k as f64 + 1.0));
            let f0 = step(&x0, rho);
            let x1: [f64; 12] = std::array::from_fn(|k| x0[k] + f0[k]);
            let f1 = step(&x1, rho);
            let (m, r) = anderson(&w, &x1, &f1, &x0, &f0).expect("a mixed step");
            for k in 0..12 {
                assert!((x1[k] + m[k] - star[k]).abs() < 1e-12, "ρ {rho}, {k}");
            }
            assert!(r < 1e-20, "ρ {rho}: {r:e}");
        }
        let x0 = [0.5; 12];
        let f0 = step(&x0, 0.9);
        let x1: [f64; 12] = std::array::from_fn(|k| x0[k] + f0[k]);
        assert!(anderson(&w, &x1, &step(&x1, 0.9), &x0, &f0).is_none());
    }
}
