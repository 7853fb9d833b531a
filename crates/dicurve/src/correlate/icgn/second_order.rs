//! Second-order IC-GN (the shape-function option `--shape-order 2`): the warp adds the second
//! derivatives of the displacement,
//! `W(ξ; p) = ξ + d(ξ)`, `d = (u + u_x dx + u_y dy + ½u_xx dx² + u_xy dx dy + ½u_yy dy², v + …)`
//! with `p = (u, u_x, u_y, u_xx, u_xy, u_yy, v, v_x, v_y, v_xx, v_xy, v_yy)`.
//!
//! The criterion is ZNSSD as in [`crate::correlate::icgn::first_order`]; the steepest-descent rows are
//! `J = ∇f · ∂W/∂p = (f_x q, f_y q)` with `q = (1, dx, dy, ½dx², dx dy, ½dy²)`, the 12 x 12
//! Hessian `Σ J Jᵀ` comes from the reference and is factorised once per point. The update
//! `W(p) ← W(p) ∘ W(Δp)⁻¹` is taken to first order in `Δp`: with `δ` the displacement of
//! `Δp`, `d' = d − (I + ∇d) δ`, truncated to second order in ξ. At the fixed point (`Δp = 0`)
//! this is exact; the truncation only changes how fast the iteration gets there.
//!
//! With the reference Hessian fixed, the iteration converges linearly, and slowly (rate about
//! 0.6 at 0.5 % noise) along the weakly determined curvature terms, where the noise makes the
//! deformed image's Jacobian differ most from the reference's. From the second iteration on the
//! step is mixed by Anderson acceleration of depth 1 ([`crate::correlate::icgn::anderson`]): the last two steps give a
//! secant estimate of the rate along the slow direction and the step is extrapolated to the
//! fixed point (at most 4 times the plain step). The fixed point is the
//! same, `Σ J r = 0`; only the path there is shorter (5.2 to 3.8 iterations per point on the
//! 0.5 %-noise workload). It stops when the update moves the subset edge by less than the
//! tolerance, `√(Δu² + Δv² + h²|Δ∇u|² + h⁴(¼Δu_xx² + Δu_xy² + ¼Δu_yy²) + (the same for v))`:
//! the Gauss–Newton update, or after a mixed step the residual its secant model predicts.
//! Every warped pixel is checked against the interpolation range (a quadratic map need not keep its extremes
//! at the corners). The field keeps the first-order part at the centre (`u`, `v` and their
//! gradients), which is exact there.
//!
//! A subset is a set of weighted pixels, as the first order's
//! ([`crate::correlate::subset`]): pixels excluded by the caller (saturated in either frame,
//! outside the mask, in a plain region) get weight 0, and every sum (`N`, `f_m`, `Δf`, `H`,
//! `Σ J`, `Σ J f̃`, the pass's) runs over the others; the lane-packed copies hold zeros there
//! and the per-chunk lane masks leave them out of the vector passes. Every pixel of the square
//! is still checked against the interpolation range. With every weight 1 the sums are those of
//! the unweighted subset, bit for bit.
//!
//! One pass over the subset per iteration returns the [`Sums2`] (`Σ g'`, `Σ g'²`, `Σ f̃ g'`,
//! `Σ J g'` with `g' = g − f_m`). On the cubic spline it is the vector pass of
//! [`crate::correlate::simd::second_order`] (`f32` lanes, the same bits on every instruction
//! set); for the other kernels a scalar `f64` pass.

use crate::correlate::icgn::anderson::System;
use crate::correlate::icgn::first_order::{Pass, Stopping};
use crate::correlate::subset2::{q_terms, warp_range, P};
pub use crate::correlate::subset2::{Moments2, Subset2, Sums2};
use crate::field::{Point, Warp};
use crate::image::interp::{quintic_weights, BSpline, Kernel};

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

/// The weights of the stopping norm on the 12 parameters: the displacement each moves the
/// subset edge (`1`, `h²`, `h⁴/4`, `h⁴` for the constant, gradient, pure and mixed second terms).
fn norm_weights(h: f64) -> [f64; P] {
    let (h2, h4) = (h * h, h * h * h * h);
    let one = [1.0, h2, h2, 0.25 * h4, h4, 0.25 * h4];
    std::array::from_fn(|k| one[k % 6])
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
/// derivatives start at zero). On the cubic spline the pass is the vector one
/// ([`crate::correlate::simd::second_order::pass`]) on the subset's instruction set
/// ([`Subset2::isa`]); on the other kernels a scalar `f64` pass.
pub fn solve(s: &Subset2, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
    solve_with_params(s, g, p0, stop).0
}

/// [`solve`], with the 12 parameters it ended at (those of the point's warp when it converged).
pub(crate) fn solve_with_params(
    s: &Subset2,
    g: &BSpline,
    p0: Warp,
    stop: &Stopping,
) -> (Point, [f64; P]) {
    match g.kernel() {
        Kernel::CubicBSpline => s.isa.run(CubicSolve2 { s, g, p0, stop }),
        Kernel::QuinticBSpline => iterate(
            s,
            p0,
            stop,
            &ScalarPass2(s, g, |x: f64, y: f64| {
                g.eval_taps::<6>(x, y, 2, quintic_weights)
            }),
        ),
        // SAFETY: `scalar_pass` checks every warped pixel against the valid range before
        // evaluating, on a bilinear spline.
        Kernel::Bilinear => iterate(
            s,
            p0,
            stop,
            &ScalarPass2(s, g, |x: f64, y: f64| unsafe { g.linear_unchecked(x, y) }),
        ),
    }
}

/// The position of subset offset `(dx, dy)` of a subset centred at `(cx, cy)` under the 12
/// parameters `p`: `(cx + dx + u(ξ), cy + dy + v(ξ))`, as the scalar pass evaluates it.
pub(crate) fn position(p: &[f64; P], (cx, cy): (f64, f64), dx: f64, dy: f64) -> (f64, f64) {
    let q = q_terms(dx, dy);
    let du: f64 = (0..6).map(|t| p[t] * q[t]).sum();
    let dv: f64 = (0..6).map(|t| p[6 + t] * q[t]).sum();
    (cx + dx + du, cy + dy + dv)
}

/// The second-order solve on the cubic spline with the vector pass, as a [`crate::simd::WithLanes`].
struct CubicSolve2<'a> {
    s: &'a Subset2,
    g: &'a BSpline,
    p0: Warp,
    stop: &'a Stopping,
}

impl crate::simd::WithLanes for CubicSolve2<'_> {
    type Output = (Point, [f64; P]);
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> (Point, [f64; P]) {
        iterate(
            self.s,
            self.p0,
            self.stop,
            &VectorPass2 {
                l,
                s: self.s,
                g: self.g,
            },
        )
    }
}

/// [`crate::correlate::simd::second_order::pass`] with the lanes `l`.
struct VectorPass2<'a, L> {
    l: L,
    s: &'a Subset2,
    g: &'a BSpline,
}

impl<L: crate::simd::Lanes> Pass<[f64; P], Option<Sums2>> for VectorPass2<'_, L> {
    #[inline(always)]
    fn sums(&self, p: &[f64; P]) -> Option<Sums2> {
        // SAFETY: the spline is cubic (`solve`); the pass checks every warped pixel.
        unsafe { crate::correlate::simd::second_order::pass(self.l, self.s, self.g, p, None) }
    }
}

/// The scalar `f64` pass with the interpolant `F`.
struct ScalarPass2<'a, F>(&'a Subset2, &'a BSpline, F);

impl<F: Fn(f64, f64) -> f64> Pass<[f64; P], Option<Sums2>> for ScalarPass2<'_, F> {
    fn sums(&self, p: &[f64; P]) -> Option<Sums2> {
        scalar_pass(self.0, self.1, p, &self.2)
    }
}

/// The scalar `f64` cubic path (the reference of the vector one in tests).
#[cfg(test)]
pub(crate) fn solve_cubic_f64(s: &Subset2, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
    // SAFETY: `scalar_pass` checks every warped pixel against the valid range before
    // evaluating, on a cubic spline.
    iterate(
        s,
        p0,
        stop,
        &ScalarPass2(s, g, |x: f64, y: f64| unsafe { g.cubic_unchecked(x, y) }),
    )
    .0
}

/// One pass over the subset in `f64` with a scalar interpolant: the [`Sums2`] for the warp `p`,
/// accumulated from raw sums; `None` when a warped pixel leaves [`warp_range`].
#[inline(always)]
pub(crate) fn scalar_pass(
    s: &Subset2,
    g: &BSpline,
    p: &[f64; P],
    interp: impl Fn(f64, f64) -> f64,
) -> Option<Sums2> {
    let h = s.half as f64;
    let side = 2 * s.half + 1;
    let n = s.count;
    let (lo, wmax, hmax) = warp_range(g);
    let (cx, cy) = (s.cx as f64, s.cy as f64);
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
            if !(x >= lo && y >= lo && x <= wmax && y <= hmax) {
                return None;
            }
            let k = j * side + i;
            // (a pixel of weight 0 reads as g = 0; its f̃, f_x, f_y are 0 in the subset)
            let gv = if s.weighted {
                interp(x, y) * s.w[k]
            } else {
                interp(x, y)
            };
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
    // g' = g − f_m; Σ f̃ g' = Σ f̃ g since Σ f̃ = 0
    let fm = s.fm;
    Some(Sums2 {
        sg: sg - n * fm,
        sgg: sgg - 2.0 * fm * sg + n * fm * fm,
        sfg,
        sjg: std::array::from_fn(|k| sjg[k] - fm * s.sum_j[k]),
    })
}

/// The Gauss–Newton iterations around a pass that returns the [`Sums2`] for a warp, or `None`
/// when the warped subset leaves the interpolation range.
#[inline(always)]
fn iterate(
    s: &Subset2,
    p0: Warp,
    stop: &Stopping,
    pass: &impl Pass<[f64; P], Option<Sums2>>,
) -> (Point, [f64; P]) {
    let h = s.half as f64;
    let n = s.count;
    let mut p = [0.0f64; P];
    (p[0], p[1], p[2], p[6], p[7], p[8]) = (p0.u, p0.ux, p0.uy, p0.v, p0.vx, p0.vy);
    let system = System {
        n,
        df: s.df,
        sum_j: &s.sum_j,
        sum_jf: &s.sum_jf,
        chol: &s.chol,
        weights: norm_weights(h),
    };
    system.iterate(p, stop, pass, compose, first_order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::subset::{cholesky, cholesky_solve};
    use crate::correlate::subset2::LoadKernel;
    use crate::correlate::testing::Frames;
    use crate::simd::Isa;
    use crate::synth::Deformation;

    mod vector {
        use super::super::*;
        use crate::correlate::simd::first_order::Reads;
        use crate::correlate::testing::{isas, Frames, Pass2};
        use crate::rng::Rng;
        use crate::simd::Isa;

        /// The curved field of [`Frames::sinusoid`].
        fn frames(w: usize, h: usize) -> Frames {
            Frames::sinusoid(w, h)
        }

        /// A diagonal band of excluded pixels over a subset of half side `half` (one in 7
        /// diagonals, as the first order's tests).
        pub(super) fn band(half: usize) -> Vec<bool> {
            let side = 2 * half + 1;
            (0..side * side)
                .map(|k| (k / side + k % side) % 7 == 3)
                .collect()
        }

        /// `Σ J_k²` of the loaded subset (the Cauchy–Schwarz scale of `Σ J_k g'`).
        fn sum_j2(s: &Subset2) -> [f64; P] {
            let (h, side) = (s.half as f64, 2 * s.half + 1);
            let mut out = [0.0; P];
            for j in 0..side {
                for i in 0..side {
                    let q = q_terms(i as f64 - h, j as f64 - h);
                    let k = j * side + i;
                    for t in 0..6 {
                        out[t] += (s.fx[k] * q[t]).powi(2);
                        out[6 + t] += (s.fy[k] * q[t]).powi(2);
                    }
                }
            }
            out
        }

        /// The vector pass against the scalar `f64` pass on random 12-parameter warps (shifts up
        /// to ±4 px, gradients up to ±0.03 or a rotation up to 20°, curvatures with
        /// `|u_xx| h² ≤ 1.5` px), subsets 7..61 px. Each sum's difference is taken relative
        /// to its Cauchy–Schwarz bound (`√(N Σg'²)` for `Σg'`, `Σg'²`, `Δf √Σg'²` for `Σ f̃ g'`,
        /// `√(Σ J_k² Σ g'²)` for `Σ J_k g'`). Bound 5e-6: a lane adds up to 61 row terms and
        /// then 16 lanes and 4 chunks are added, ~80 sequential `f32` roundings of 6e-8 (half an
        /// ulp) each on partial sums bounded by that scale, 4.8e-6 in the worst case; the `f32`
        /// positions (a few 1e-6 px times the gradient) and the interpolant's own `f32` rounding
        /// (both paths combine `f32` taps, in different orders) add errors of order 1e-7 of
        /// the same scale. Measured worst, printed: about 4e-7 (the roundings are not aligned).
        /// Every subset is passed with every pixel of weight 1 and with a diagonal band of
        /// pixels of weight 0 ([`band`]), where the sums run over the others.
        #[test]
        fn vector_pass_matches_the_scalar_pass() {
            for isa in isas() {
                vector_pass_on(isa);
            }
        }

        fn vector_pass_on(isa: Isa) {
            let fr = frames(200, 180);
            let (refs, ds) = (fr.refs(), &fr.ds);
            let mut rng = Rng::new(7);
            let mut uni = |a: f64| a * (2.0 * rng.uniform() - 1.0);
            let mut reads = [0usize; 3];
            let (mut worst, mut compared) = (0.0f64, 0);
            for half in [3, 7, 10, 16, 30] {
                let mut s = Subset2::with_isa(half, isa);
                let hh = (half * half) as f64;
                let band = band(half);
                let cases = [(45, 45), (100, 90), (150, 130)]
                    .into_iter()
                    .flat_map(|c| [(c, None), (c, Some(&band[..]))]);
                for ((cx, cy), ex) in cases {
                    s.load_weighted(&refs, cx, cy, 1e-5, ex).unwrap();
                    assert_eq!(s.weighted, ex.is_some());
                    let j2 = sum_j2(&s);
                    for trial in 0..24 {
                        let mut p = [0.0; P];
                        p[0] = uni(4.0);
                        p[6] = uni(4.0);
                        if trial % 6 == 5 {
                            // rotation: wide lane spreads, gathered reads
                            let (sn, cs) = uni(20.0).to_radians().sin_cos();
                            (p[1], p[2], p[7], p[8]) = (cs - 1.0, -sn, sn, cs - 1.0);
                        } else {
                            for k in [1, 2, 7, 8] {
                                p[k] = uni(0.03);
                            }
                        }
                        if trial % 3 != 0 {
                            for k in [3, 4, 5, 9, 10, 11] {
                                p[k] = uni(1.5) / hh;
                            }
                        }
                        let a = isa.run(Pass2 {
                            s: &s,
                            g: ds,
                            p,
                            reads: &mut reads,
                        });
                        let z = Isa::Scalar.run(Pass2 {
                            s: &s,
                            g: ds,
                            p,
                            reads: &mut [0; 3],
                        });
                        assert_eq!(format!("{a:?}"), format!("{z:?}"), "{isa}: {p:?}");
                        // SAFETY: scalar_pass checks the range, cubic spline.
                        let b = scalar_pass(&s, ds, &p, |x, y| unsafe { ds.cubic_unchecked(x, y) });
                        let (Some(a), Some(b)) = (a, b) else {
                            assert_eq!(a.is_some(), b.is_some(), "{p:?}");
                            continue;
                        };
                        let n = s.count;
                        let g2 = b.sgg.max(1e-12);
                        let mut rel = ((a.sg - b.sg).abs() / (n * g2).sqrt())
                            .max((a.sgg - b.sgg).abs() / g2)
                            .max((a.sfg - b.sfg).abs() / (s.df * g2.sqrt()));
                        for (k, j2k) in j2.iter().enumerate() {
                            rel = rel.max((a.sjg[k] - b.sjg[k]).abs() / (j2k * g2).sqrt());
                        }
                        worst = worst.max(rel);
                        compared += 1;
                    }
                }
            }
            eprintln!(
                "{isa}: {compared} passes; read strategies {reads:?} (contiguous, blended, \
                 gathered); worst relative sum difference {worst:.2e}"
            );
            assert!(compared > 600, "{compared}");
            // (one lane is always a contiguous read)
            if isa.lanes() > 1 {
                assert!(reads[Reads::Blended as usize] > 0 && reads[Reads::Gathered as usize] > 0);
            }
            assert!(reads[Reads::Contiguous as usize] > 0, "{reads:?}");
            assert!(worst < 5e-6, "{worst:e}");
        }

        /// A quadratic warp that bends the middle of the subset's bottom edge out of the frame
        /// while the corners stay inside: both passes refuse it; moved 2 px up, both accept.
        #[test]
        fn every_pixel_is_checked_against_the_range() {
            for isa in isas() {
                range_check_on(isa);
            }
        }

        fn range_check_on(isa: Isa) {
            let fr = frames(120, 100);
            let (refs, ds) = (fr.refs(), &fr.ds);
            let mut s = Subset2::with_isa(10, isa);
            // bottom row at y = 98 + v(dx), v(dx) = v0 + 2 − 0.02 dx²: the corners at 98 + v0,
            // the middle at 100 + v0, against the limit 98.01
            s.load(&refs, 60, 88, 1e-5).unwrap();
            for (v0, ok) in [(-1.0, false), (-3.0, true)] {
                let mut p = [0.0; P];
                p[6] = v0 + 2.0;
                p[9] = -0.04;
                let a = isa.run(Pass2 {
                    s: &s,
                    g: ds,
                    p,
                    reads: &mut [0; 3],
                });
                let b = scalar_pass(&s, ds, &p, |x, y| unsafe { ds.cubic_unchecked(x, y) });
                assert_eq!(a.is_some(), ok, "vector, v0 {v0}");
                assert_eq!(b.is_some(), ok, "scalar, v0 {v0}");
            }
        }

        /// Full solves through `solve` (vector) against the scalar path on the curved field, all
        /// points of a grid (every other one with a band of pixels of weight 0), subsets
        /// 15..31 px: displacements agree to 1e-5 px (measured 2e-6;
        /// at the 1e-5 px tolerance both stop within the same iteration or next to it), and both
        /// find the true field.
        #[test]
        fn vector_and_scalar_solves_agree() {
            for isa in isas() {
                solves_on(isa);
            }
        }

        fn solves_on(isa: Isa) {
            let fr = frames(200, 160);
            let (refs, ds, case) = (fr.refs(), &fr.ds, &fr.case);
            let stop = Stopping {
                tolerance: 1e-5,
                max_iterations: 60,
                min_zncc: 0.9,
            };
            let (mut worst, mut worst_truth, mut n) = (0.0f64, 0.0f64, 0);
            for half in [7, 10, 15] {
                let mut s = Subset2::with_isa(half, isa);
                let mut s0 = Subset2::with_isa(half, Isa::Scalar);
                let band = band(half);
                let points = (30..130)
                    .step_by(17)
                    .flat_map(|cy| (30..170).step_by(13).map(move |cx| (cx, cy)));
                // every other point with the band of pixels of weight 0
                for (i, (cx, cy)) in points.enumerate() {
                    {
                        let ex = (i % 2 == 1).then_some(&band[..]);
                        s.load_weighted(&refs, cx, cy, 1e-4, ex).unwrap();
                        s0.load_weighted(&refs, cx, cy, 1e-4, ex).unwrap();
                        let [u, v] = case.deformation.displacement(cx as f64, cy as f64);
                        let p0 = fr.rounded_start(cx, cy);
                        let a = solve(&s, ds, p0, &stop);
                        let z = solve(&s0, ds, p0, &stop);
                        assert_eq!(format!("{a:?}"), format!("{z:?}"), "{isa}");
                        let b = solve_cubic_f64(&s, ds, p0, &stop);
                        assert!(a.is_ok() && b.is_ok(), "{a:?} {b:?}");
                        let d = (a.warp.u - b.warp.u).abs().max((a.warp.v - b.warp.v).abs());
                        worst = worst.max(d);
                        let e = (b.warp.u - u).abs().max((b.warp.v - v).abs());
                        worst_truth = worst_truth.max(e);
                        assert!((a.zncc - b.zncc).abs() < 1e-6, "{a:?} {b:?}");
                        n += 1;
                    }
                }
            }
            eprintln!(
                "{isa}: {n} solves: worst vector-scalar difference {worst:.2e} px, \
                 scalar against the truth {worst_truth:.2e} px"
            );
            assert!(worst < 1e-5, "{worst:e}");
            // (the quadratic model's error on a sinusoid, third derivative times h³/6, plus
            // interpolation bias)
            assert!(worst_truth < 0.05, "{worst_truth}");
        }
    }

    /// The vector load's `f32` moments against the `f64` row-ordered definition, and the same
    /// bits on every instruction set. Bound: each column sums at most 61 rows, then 16 columns
    /// per block and the blocks are added, all in `f32` (unit roundoff 6e-8), so every moment is
    /// within about `(61 + 16 + 4) · 6e-8 ≈ 5e-6` of its scale `Σ|w| |dx|ᵐ |dy|ⁿ`; asserted
    /// at 1e-5.
    #[test]
    fn vector_load_moments_match_the_f64_moments_on_every_variant() {
        let fr = Frames::new(100, 90, Deformation::translation(0.0, 0.0));
        let refs = fr.refs();
        for half in [3, 4, 7, 15, 30] {
            let mut s = Subset2::with_isa(half, Isa::Scalar);
            s.load(&refs, 50, 45, 1e-5).unwrap();
            let b = s.moments_by_rows();
            let (side, h) = (2 * half + 1, half as f64);
            // scales Σ|w| |dx|ᵐ |dy|ⁿ of the q and j weights
            let scale = |w: &dyn Fn(usize) -> f64, m: i32, n: i32| -> f64 {
                (0..side * side)
                    .map(|k| {
                        let (dx, dy) = ((k % side) as f64 - h, (k / side) as f64 - h);
                        w(k).abs() * dx.abs().powi(m) * dy.abs().powi(n)
                    })
                    .sum()
            };
            let (fx, fy, f) = (s.fx.clone(), s.fy.clone(), s.f.clone());
            let qw: [&dyn Fn(usize) -> f64; 3] =
                [&|k| fx[k] * fx[k], &|k| fx[k] * fy[k], &|k| fy[k] * fy[k]];
            let jw: [&dyn Fn(usize) -> f64; 4] =
                [&|k| fx[k], &|k| fy[k], &|k| fx[k] * f[k], &|k| fy[k] * f[k]];
            let mut first: Option<Moments2> = None;
            for isa in crate::correlate::testing::isas() {
                let mut t = Subset2::with_isa(half, isa);
                (t.cx, t.cy) = (50, 45);
                let (a, fm) = isa.run(LoadKernel(&mut t, &refs));
                assert!(
                    (fm - s.fm).abs() <= 1e-5 * s.fm.abs().max(1e-3),
                    "{isa} {fm} {}",
                    s.fm
                );
                let mut worst = 0.0f64;
                // (moment, its f64 value, its weight, m, n) for q (degree 4) and j (degree 2)
                let mut check = |name: &str, x: f64, y: f64, w: &dyn Fn(usize) -> f64, m, n| {
                    let e = (x - y).abs() / scale(w, m as i32, n as i32);
                    worst = worst.max(e);
                    assert!(e <= 1e-5, "{isa} half {half} {name}[{m}][{n}]: {e:e}");
                };
                for (w, qw) in qw.iter().enumerate() {
                    for m in 0..5 {
                        for n in 0..5 - m {
                            check("q", a.q[w][m][n], b.q[w][m][n], qw, m, n);
                        }
                    }
                }
                for (w, jw) in jw.iter().enumerate() {
                    for m in 0..3 {
                        for n in 0..3 - m {
                            check("j", a.j[w][m][n], b.j[w][m][n], jw, m, n);
                        }
                    }
                }
                let e = (a.sff - b.sff).abs() / b.sff;
                assert!(e <= 1e-5, "{isa} half {half} sff: {e:e}");
                eprintln!("{isa} half {half}: worst moment error {worst:.1e} of its scale");
                match first {
                    None => first = Some(a),
                    Some(f) => assert_eq!(format!("{f:?}"), format!("{a:?}"), "{isa}"),
                }
            }
        }
    }

    /// The moment form of [`Subset2::load`] against the per-pixel products `Σ J Jᵀ`, `Σ J`,
    /// `Σ J f̃` summed in `f64`, with every pixel of weight 1 and with a band of pixels of
    /// weight 0 (which hold `f̃ = f_x = f_y = 0`, and `f̃` sums to 0 over the others): the sums agree to the `f32` moments' 1e-5 of `Σ|J|` and
    /// `Σ|J f̃|`, `(H⁻¹)_uu` and `(H⁻¹)_vv` (the predicted σ) to 1e-4, and a Gauss–Newton step
    /// `H⁻¹ b` to 1e-5 in the stopping norm (1e-4 on the ill-conditioned 7 x 7 subset). (The factors' entries are printed, not compared:
    /// measured against `√(L_ii L_jj)` their curvature rows differ by up to 1.6 % at 61 px, while
    /// the steps they give agree to 1e-7.)
    #[test]
    fn load_moments_match_the_direct_sums() {
        let fr = Frames::new(100, 90, Deformation::translation(0.0, 0.0));
        let refs = fr.refs();
        let cases = [3, 7, 15, 30]
            .into_iter()
            .flat_map(|half| [(half, None), (half, Some(vector::band(half)))]);
        for (half, ex) in cases {
            let mut s = Subset2::new(half);
            s.load_weighted(&refs, 50, 45, 1e-5, ex.as_deref()).unwrap();
            let (side, h) = (2 * half + 1, half as f64);
            if let Some(e) = &ex {
                // pixels of weight 0 hold f̃ = f_x = f_y = 0, so the sums below run over the
                // others
                assert!((0..side * side)
                    .filter(|&k| e[k])
                    .all(|k| s.f[k] == 0.0 && s.fx[k] == 0.0 && s.fy[k] == 0.0));
                assert_eq!(s.count, e.iter().filter(|&&x| !x).count() as f64);
                let mean: f64 = (0..side * side).map(|k| s.f[k]).sum::<f64>() / s.count;
                assert!(mean.abs() < 1e-6 * s.df, "Σ f̃ / N = {mean:e}");
            }
            let mut hm = [[0.0f64; P]; P];
            let (mut sj, mut sjf) = ([0.0f64; P], [0.0f64; P]);
            for j in 0..side {
                for i in 0..side {
                    let k = j * side + i;
                    let q = q_terms(i as f64 - h, j as f64 - h);
                    let jr: [f64; P] =
                        std::array::from_fn(|t| [s.fx[k], s.fy[k]][t / 6] * q[t % 6]);
                    for r1 in 0..P {
                        sj[r1] += jr[r1];
                        sjf[r1] += jr[r1] * s.f[k];
                        for c1 in 0..=r1 {
                            hm[r1][c1] += jr[r1] * jr[c1];
                        }
                    }
                }
            }
            let chol = cholesky(&hm).unwrap();
            let (mut wj, mut wc) = (0.0f64, 0.0f64);
            for r1 in 0..P {
                // Σ|J| and Σ|J f̃| bound the sums' scale
                let (aj, ajf) = (0..side * side).fold((0.0, 0.0), |(a, b), k| {
                    let q = q_terms((k % side) as f64 - h, (k / side) as f64 - h);
                    let j = ([s.fx[k], s.fy[k]][r1 / 6] * q[r1 % 6]).abs();
                    (a + j, b + j * s.f[k].abs())
                });
                wj = wj.max((s.sum_j[r1] - sj[r1]).abs() / aj);
                wj = wj.max((s.sum_jf[r1] - sjf[r1]).abs() / ajf);
                for (c1, &b) in chol[r1].iter().enumerate().take(r1 + 1) {
                    let a = s.chol[r1][c1];
                    wc = wc.max((a - b).abs() / (chol[r1][r1] * chol[c1][c1]).sqrt());
                }
            }
            // the predicted σ's (H⁻¹)_uu and (H⁻¹)_vv
            let inv = |k: usize| {
                let mut e = [0.0f64; P];
                e[k] = 1.0;
                cholesky_solve(&chol, &e)[k]
            };
            let (du, dv) = s.inverse_diagonal();
            let wi = ((du - inv(0)) / inv(0))
                .abs()
                .max(((dv - inv(6)) / inv(6)).abs());
            // a Gauss–Newton step H⁻¹ b (b = Σ J f̃), in the stopping norm
            let w = norm_weights(h);
            let (sa, sb) = (cholesky_solve(&s.chol, &sjf), cholesky_solve(&chol, &sjf));
            let diff: [f64; P] = std::array::from_fn(|k| sa[k] - sb[k]);
            let ws = (crate::correlate::icgn::anderson::weighted(&w, &diff, &diff)
                / crate::correlate::icgn::anderson::weighted(&w, &sb, &sb))
            .sqrt();
            eprintln!(
                "half {half}: sums {wj:.1e} of Σ|J|, Cholesky {wc:.1e} of its diagonal, \
                 (H⁻¹)_uu and (H⁻¹)_vv {wi:.1e}, a step {ws:.1e}"
            );
            assert!(wj <= 1e-5, "half {half}: {wj:e}");
            assert!(wi <= 1e-4, "half {half}: {wi:e}");
            // the step carries the f32 factor's error times H's conditioning: 12 unknowns on a
            // 7 x 7 subset is the worst case (measured 2.2e-5 on the seed-only speckle of
            // session 14, under 1e-5 before on another pattern; 1e-7-level at 15 px and up)
            let step_tol = if half == 3 { 1e-4 } else { 1e-5 };
            assert!(ws <= step_tol, "half {half}: {ws:e}");
        }
    }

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
