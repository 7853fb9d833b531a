//! Inverse-compositional Gauss–Newton (IC-GN) with a first-order shape function and the ZNSSD
//! criterion (Pan et al., Exp. Mech. 2013).
//!
//! Warp of subset offset ξ = (dx, dy): `W(ξ; p) = (dx + u + u_x dx + u_y dy,
//! dy + v + v_x dx + v_y dy)`, as the 3 x 3 matrix `[[1+u_x, u_y, u], [v_x, 1+v_y, v], [0,0,1]]`.
//! Criterion: `C = Σ [ f̃/Δf − (g − g_m)/Δg ]²` with `g = g(x + W(ξ; p))` read from the deformed
//! frame's B-spline; `ZNCC = 1 − C/2`. Each iteration solves
//! `Δp = −H⁻¹ Σ Jᵀ [ f̃ − (Δf/Δg)(g − g_m) ]` with the precomputed reference Hessian and updates
//! `W(p) ← W(p) ∘ W(Δp)⁻¹`. It stops when the update moves the subset edge by less than the
//! tolerance, `√(Δu² + Δv² + h²(Δu_x² + Δu_y² + Δv_x² + Δv_y²)) < tol` (h = half-size), or at the
//! iteration cap. One pass over the subset per iteration accumulates `Σg, Σg², Σ f̃ g` and
//! `Σ J g`, so no per-pixel buffer is needed.

use crate::correlate::subset::Subset;
pub use crate::correlate::sums::Sums;
use crate::field::{Point, Status, Warp};
use crate::image::interp::{quintic_weights, BSpline, Kernel};

/// IC-GN stopping rules.
#[derive(Clone, Copy, Debug)]
pub struct Stopping {
    /// Converged when the last update moves the subset edge by less than this (px).
    pub tolerance: f64,
    /// Iterations at most; a solve that reaches them has diverged.
    pub max_iterations: u32,
    /// A converged solve with a lower ZNCC is `low-correlation`.
    pub min_zncc: f64,
}

fn compose_inverse(p: &Warp, d: &[f64; 6]) -> Option<Warp> {
    // M(p) · M(Δp)⁻¹
    let (a, b, c) = (1.0 + d[1], d[2], d[0]);
    let (e, f, g) = (d[4], 1.0 + d[5], d[3]);
    let det = a * f - b * e;
    if det.abs() < 1e-12 {
        return None;
    }
    let ia = f / det;
    let ib = -b / det;
    let ie = -e / det;
    let iff = a / det;
    let ic = -(ia * c + ib * g);
    let ig = -(ie * c + iff * g);
    let (pa, pb, pc) = (1.0 + p.ux, p.uy, p.u);
    let (pe, pf, pg) = (p.vx, 1.0 + p.vy, p.v);
    Some(Warp {
        ux: pa * ia + pb * ie - 1.0,
        uy: pa * ib + pb * iff,
        u: pa * ic + pb * ig + pc,
        vx: pe * ia + pf * ie,
        vy: pe * ib + pf * iff - 1.0,
        v: pe * ic + pf * ig + pg,
    })
}

/// Runs IC-GN for the loaded subset from the initial warp `p0`. On the cubic spline the pass
/// is the vector one ([`crate::correlate::simd::first_order::pass`]) on the subset's
/// instruction set ([`Subset::isa`]); on the other kernels a scalar `f64` pass.
pub fn solve(s: &Subset, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
    match g.kernel() {
        Kernel::CubicBSpline => s.isa.run(CubicSolve { s, g, p0, stop }),
        Kernel::QuinticBSpline => iterate(s, g, p0, stop, &QuinticPass { s, g }),
        Kernel::Bilinear => iterate(s, g, p0, stop, &BilinearPass { s, g }),
    }
}

/// A pass over the subset for a warp `W`: the sums `S` that the Gauss–Newton iterations need.
pub(crate) trait Pass<W, S> {
    /// The sums for the warp `p` (first order: called only with the warped corners inside the
    /// interpolation range).
    fn sums(&self, p: &W) -> S;
}

/// The IC-GN solve on the cubic spline with the vector pass, as a [`crate::simd::WithLanes`].
struct CubicSolve<'a> {
    s: &'a Subset,
    g: &'a BSpline,
    p0: Warp,
    stop: &'a Stopping,
}

impl crate::simd::WithLanes for CubicSolve<'_> {
    type Output = Point;
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> Point {
        iterate(
            self.s,
            self.g,
            self.p0,
            self.stop,
            &VectorPass {
                l,
                s: self.s,
                g: self.g,
            },
        )
    }
}

/// [`crate::correlate::simd::first_order::pass`] with the lanes `l`.
struct VectorPass<'a, L> {
    l: L,
    s: &'a Subset,
    g: &'a BSpline,
}

impl<L: crate::simd::Lanes> Pass<Warp, Sums> for VectorPass<'_, L> {
    #[inline(always)]
    fn sums(&self, p: &Warp) -> Sums {
        // SAFETY: the spline is cubic (`solve`) and `iterate` calls this only with the warped
        // corners inside the checked range.
        unsafe { crate::correlate::simd::first_order::pass(self.l, self.s, self.g, p, None) }
    }
}

/// The scalar `f64` pass on the quintic spline.
struct QuinticPass<'a> {
    s: &'a Subset,
    g: &'a BSpline,
}

impl Pass<Warp, Sums> for QuinticPass<'_> {
    fn sums(&self, p: &Warp) -> Sums {
        scalar_pass(self.s, p, |x, y| {
            self.g.eval_taps::<6>(x, y, 2, quintic_weights)
        })
    }
}

/// The scalar `f64` pass on the bilinear interpolant.
struct BilinearPass<'a> {
    s: &'a Subset,
    g: &'a BSpline,
}

impl Pass<Warp, Sums> for BilinearPass<'_> {
    fn sums(&self, p: &Warp) -> Sums {
        // SAFETY: `iterate` keeps the warped corners inside the valid range.
        scalar_pass(self.s, p, |x, y| unsafe { self.g.linear_unchecked(x, y) })
    }
}

/// The scalar `f64` pass on the cubic spline (the reference of the vector pass in tests).
#[cfg(test)]
pub(crate) fn solve_cubic_f64(s: &Subset, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
    struct CubicF64<'a>(&'a Subset, &'a BSpline);
    impl Pass<Warp, Sums> for CubicF64<'_> {
        fn sums(&self, p: &Warp) -> Sums {
            // SAFETY: `iterate` keeps the warped corners inside the valid range.
            scalar_pass(self.0, p, |x, y| unsafe { self.1.cubic_unchecked(x, y) })
        }
    }
    iterate(s, g, p0, stop, &CubicF64(s, g))
}

/// One pass over the subset in `f64` with a scalar interpolant: the [`Sums`] of
/// [`crate::correlate::simd::first_order`]'s convention (`g' = g − f_m`), accumulated from raw sums.
#[inline(always)]
pub(crate) fn scalar_pass(s: &Subset, p: &Warp, interp: impl Fn(f64, f64) -> f64) -> Sums {
    if s.weighted {
        scalar_pass_w::<true>(s, p, interp)
    } else {
        scalar_pass_w::<false>(s, p, interp)
    }
}

/// [`scalar_pass`] with or without the pixel weights (a pixel of weight 0 reads as `g = 0`, and
/// its `f_x`, `f_y` are 0 in the subset).
#[inline(always)]
fn scalar_pass_w<const WEIGHTED: bool>(
    s: &Subset,
    p: &Warp,
    interp: impl Fn(f64, f64) -> f64,
) -> Sums {
    let h = s.half as f64;
    let side = 2 * s.half + 1;
    let n = s.count;
    let (a, b) = (1.0 + p.ux, p.uy);
    let (c, d) = (p.vx, 1.0 + p.vy);
    let (cx, cy) = (s.cx as f64, s.cy as f64);
    // Σg, Σg², Σ f g and Σ J g (J rows built from f_x, f_y and the offsets)
    let (mut sg, mut sgg, mut sfg) = (0.0, 0.0, 0.0);
    let mut sjg = [0.0f64; 6];
    for j in 0..side {
        let dy = j as f64 - h;
        let mut x = cx + p.u - a * h + b * dy;
        let mut y = cy + p.v - c * h + d * dy;
        let o = j * side;
        let f0 = &s.f0[o..o + side];
        let fxr = &s.fx[o..o + side];
        let fyr = &s.fy[o..o + side];
        let (mut rx, mut rxx, mut ry, mut ryx) = (0.0, 0.0, 0.0, 0.0);
        let wr = &s.w[o..o + side];
        let mut dx = -h;
        for i in 0..side {
            let gv = if WEIGHTED {
                interp(x, y) * wr[i]
            } else {
                interp(x, y)
            };
            sg += gv;
            sgg += gv * gv;
            sfg += f0[i] * gv;
            let ax = fxr[i] * gv;
            let ay = fyr[i] * gv;
            rx += ax;
            rxx += ax * dx;
            ry += ay;
            ryx += ay * dx;
            x += a;
            y += c;
            dx += 1.0;
        }
        sjg[0] += rx;
        sjg[1] += rxx;
        sjg[2] += rx * dy;
        sjg[3] += ry;
        sjg[4] += ryx;
        sjg[5] += ry * dy;
    }
    let fm = s.fm;
    Sums {
        sg: sg - n * fm,
        sgg: sgg - 2.0 * fm * sg + n * fm * fm,
        sfg: sfg - fm * sg,
        sjg: std::array::from_fn(|k| sjg[k] - fm * s.sum_j[k]),
    }
}

/// The Gauss–Newton iterations around a pass that returns the [`Sums`] for a warp.
#[inline(always)]
fn iterate(
    s: &Subset,
    g: &BSpline,
    p0: Warp,
    stop: &Stopping,
    pass: &impl Pass<Warp, Sums>,
) -> Point {
    let h = s.half as f64;
    let n = s.count;
    // pixel centres 1..=w−2 (the outermost pixel's interpolant depends on the mirror boundary),
    // with a slack of 0.01 px for updates at the noise level
    let (wmax, hmax) = (g.width() as f64 - 1.99, g.height() as f64 - 1.99);
    let (cx, cy) = (s.cx as f64, s.cy as f64);
    let mut p = p0;
    let mut zncc = f64::NAN;
    for it in 1..=stop.max_iterations {
        if !p.is_finite() {
            return fail(Status::Diverged, it);
        }
        let (a, b) = (1.0 + p.ux, p.uy);
        let (c, d) = (p.vx, 1.0 + p.vy);
        // corners of the warped subset must stay inside the interpolation range
        for (sx, sy) in [(-h, -h), (h, -h), (-h, h), (h, h)] {
            let x = cx + p.u + a * sx + b * sy;
            let y = cy + p.v + c * sx + d * sy;
            if !(x >= 0.99 && y >= 0.99 && x <= wmax && y <= hmax) {
                return fail(Status::LeavesImage, it);
            }
        }
        let sums = pass.sums(&p);
        let Some((z, rhs)) = sums.gauss_newton(n, s.df, &s.sum_j, &s.sum_jf) else {
            return fail(Status::Diverged, it);
        };
        zncc = z;
        let dp = s.solve(&rhs);
        let Some(next) = compose_inverse(&p, &dp) else {
            return fail(Status::Diverged, it);
        };
        p = next;
        let norm = (dp[0] * dp[0]
            + dp[3] * dp[3]
            + h * h * (dp[1] * dp[1] + dp[2] * dp[2] + dp[4] * dp[4] + dp[5] * dp[5]))
            .sqrt();
        if norm < stop.tolerance {
            return converged(p.is_finite().then_some(p), zncc, it, stop);
        }
    }
    capped(zncc, stop)
}

/// A solve that ended early with `status` after `it` iterations.
pub(crate) fn fail(status: Status, it: u32) -> Point {
    Point {
        iterations: it,
        ..Point::invalid(status)
    }
}

/// The verdict on a solve whose update fell below the tolerance at iteration `it`: diverged
/// when the warp (`None`: not finite) or the ZNCC is not finite, low correlation below the
/// threshold, else ok with `warp`.
pub(crate) fn converged(warp: Option<Warp>, zncc: f64, it: u32, stop: &Stopping) -> Point {
    let Some(warp) = warp.filter(|_| zncc.is_finite()) else {
        return fail(Status::Diverged, it);
    };
    if zncc < stop.min_zncc {
        return Point {
            zncc,
            ..fail(Status::LowCorrelation, it)
        };
    }
    Point {
        warp,
        zncc,
        iterations: it,
        status: Status::Ok,
        sigma_u: f64::NAN,
        sigma_v: f64::NAN,
        subset_px: 0,
    }
}

/// A solve that reached the iteration cap without converging.
pub(crate) fn capped(zncc: f64, stop: &Stopping) -> Point {
    Point {
        zncc,
        ..fail(Status::Diverged, stop.max_iterations)
    }
}
