//! Higher-order IC-GN (the shape-function options `--shape-order 3` and `4`): u and v are
//! polynomials of total degree N in the subset offsets,
//! `u(ξ) = Σ_{a+b≤N} c^u_ab sᵃ tᵇ`, `s = dx/h`, `t = dy/h` (h the half side), and the same for v,
//! with `(N+1)(N+2)/2` coefficients each (10 for N = 3, 15 for N = 4). The offsets are scaled by
//! h so that every coefficient is the displacement (px) its monomial makes at the subset edge:
//! the Gauss–Newton matrix stays well conditioned up to degree 8 in its entries, and the
//! stopping norm is the plain `√(Σ Δc²)` over both components, the same "moves the subset edge
//! by less than the tolerance" as the first and second orders.
//!
//! The criterion is ZNSSD with the reference Hessian, as in
//! [`crate::correlate::icgn::second_order`], whose update rule this generalises: the update
//! `W(p) ← W(p) ∘ W(Δp)⁻¹` is taken to first order in `Δp`, `d' = d − δ − ∇d · δ` with δ the
//! displacement of `Δp`, truncated to degree N (exact at the fixed point), and the steps are
//! mixed by the same depth-1 Anderson acceleration. The field keeps u, v and their gradients at
//! the centre (`c_00`, `c_10/h`, `c_01/h`).
//!
//! The load is `f64`: `H`, `Σ J` and `Σ J f̃` are assembled from monomial moments
//! `Σ w sᵐ tⁿ` (`w ∈ {f_x², f_x f_y, f_y²}` up to degree 2N, `w ∈ {f_x, f_y, f_x f̃, f_y f̃}` up to
//! degree N), summed row by row (`Σ_rows tⁿ Σ_columns w sᵐ`), so a pixel costs about
//! `3(2N + 1) + 4(N + 1)` multiply-adds instead of the `(2·terms)²/2` of the products `J Jᵀ`;
//! it is scalar, so every instruction set loads the same bits. It also fills lane-packed `f32`
//! copies of `f̃`, `f_x`, `f_y` and the per-row lane masks for the vector pass. On the cubic
//! spline the pass is the vector one of [`crate::correlate::simd::polynomial`] (`f32` lanes,
//! the same bits on every instruction set); on the other kernels a scalar `f64` pass.
//! Every warped pixel is checked against the interpolation range. Pixels excluded by the caller
//! have weight 0 and every sum (`N`, `f_m` and the pass's included) runs over the others, as at
//! the lower orders. Parameters are stored in
//! arrays of [`P`] with the unused tail held at 0 (its Hessian block is the identity).

use crate::correlate::icgn::anderson::System;
use crate::correlate::icgn::first_order::{Pass, Stopping, Sums};
use crate::correlate::subset2::warp_range;
use crate::correlate::subset_n::TERMS;
pub use crate::correlate::subset_n::{SubsetN, MAX_ORDER, P};
use crate::field::{Point, Warp};
use crate::image::interp::{quintic_weights, BSpline, Kernel};

impl SubsetN {
    /// `W(p) ∘ W(Δp)⁻¹` to first order in `Δp`, truncated to degree N (module docs).
    fn compose(&self, p: &[f64; P], d: &[f64; P]) -> [f64; P] {
        let nt = self.terms();
        let inv_h = 1.0 / self.half as f64;
        let mut out = *p;
        // ∂/∂s and ∂/∂t of p's components, as coefficient lists
        let deriv = |c: &[f64], ds: bool| -> [f64; TERMS] {
            let mut o = [0.0; TERMS];
            for (k, &(a, b)) in self.exps.iter().enumerate() {
                let (pw, a2, b2) = if ds {
                    (a, a.wrapping_sub(1), b)
                } else {
                    (b, a, b.wrapping_sub(1))
                };
                if pw > 0 {
                    o[self.idx[a2 as usize][b2 as usize]] += f64::from(pw) * c[k];
                }
            }
            o
        };
        let order = u32::from(self.order);
        for r in 0..2 {
            let pr = &p[TERMS * r..TERMS * r + nt];
            let grads = [deriv(pr, true), deriv(pr, false)];
            for k in 0..nt {
                out[TERMS * r + k] -= d[TERMS * r + k];
            }
            // ∇d · δ = (1/h)(∂_s d_r δ_u + ∂_t d_r δ_v), truncated to degree N
            for (c, g) in grads.iter().enumerate() {
                let dc = &d[TERMS * c..TERMS * c + nt];
                for (k1, &(a1, b1)) in self.exps.iter().enumerate() {
                    if g[k1] == 0.0 {
                        continue;
                    }
                    for (k2, &(a2, b2)) in self.exps.iter().enumerate() {
                        if a1 + a2 + b1 + b2 <= order {
                            let k = self.idx[(a1 + a2) as usize][(b1 + b2) as usize];
                            out[TERMS * r + k] -= inv_h * g[k1] * dc[k2];
                        }
                    }
                }
            }
        }
        out
    }

    /// One pass: the [`Sums`] for warp `p` with interpolant `interp`, or `None` when a warped
    /// pixel leaves the interpolation range.
    fn pass(
        &self,
        g: &BSpline,
        p: &[f64; P],
        interp: &impl Fn(f64, f64) -> f64,
    ) -> Option<Sums<P>> {
        let h = self.half;
        let side = 2 * h + 1;
        let n = self.count;
        let nt = self.terms();
        let (lo, wmax, hmax) = warp_range(g);
        let (mut sg, mut sgg, mut sfg) = (0.0, 0.0, 0.0);
        let mut sjg = [0.0f64; P];
        for j in 0..side {
            for i in 0..side {
                let k = j * side + i;
                let m = &self.mono[k * nt..(k + 1) * nt];
                let du: f64 = m.iter().zip(&p[..nt]).map(|(m, c)| m * c).sum();
                let dv: f64 = m
                    .iter()
                    .zip(&p[TERMS..TERMS + nt])
                    .map(|(m, c)| m * c)
                    .sum();
                let x = (self.cx + i) as f64 - h as f64 + du;
                let y = (self.cy + j) as f64 - h as f64 + dv;
                // (every pixel of the square is checked, whatever its weight)
                if !(x >= lo && y >= lo && x <= wmax && y <= hmax) {
                    return None;
                }
                if self.excluded[k] {
                    continue;
                }
                let gv = interp(x, y);
                sg += gv;
                sgg += gv * gv;
                sfg += self.f[k] * gv;
                let (a, b) = (self.fx[k] * gv, self.fy[k] * gv);
                for t in 0..nt {
                    sjg[t] += a * m[t];
                    sjg[TERMS + t] += b * m[t];
                }
            }
        }
        let fm = self.fm;
        Some(Sums {
            sg: sg - n * fm,
            sgg: sgg - 2.0 * fm * sg + n * fm * fm,
            sfg,
            sjg: std::array::from_fn(|k| sjg[k] - fm * self.sum_j[k]),
        })
    }

    /// Runs IC-GN for the loaded subset from the first-order warp `p0` (higher terms start at 0).
    pub fn solve(&self, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
        self.solve_with_params(g, p0, stop).0
    }

    /// [`SubsetN::solve`], with the parameters it ended at (those of the point's warp when it
    /// converged).
    pub(crate) fn solve_with_params(
        &self,
        g: &BSpline,
        p0: Warp,
        stop: &Stopping,
    ) -> (Point, [f64; P]) {
        match g.kernel() {
            Kernel::CubicBSpline => self.isa.run(CubicSolveN {
                s: self,
                g,
                p0,
                stop,
            }),
            Kernel::QuinticBSpline => self.iterate(
                p0,
                stop,
                &ScalarPassN(self, g, |x: f64, y: f64| {
                    g.eval_taps::<6>(x, y, 2, quintic_weights)
                }),
            ),
            // SAFETY: `pass` checks every warped pixel against the valid range before
            // evaluating, on a bilinear spline.
            Kernel::Bilinear => self.iterate(
                p0,
                stop,
                &ScalarPassN(self, g, |x: f64, y: f64| unsafe {
                    g.linear_unchecked(x, y)
                }),
            ),
        }
    }

    /// The scalar `f64` cubic path (the reference of the vector one in tests).
    #[cfg(test)]
    pub(crate) fn solve_cubic_f64(&self, g: &BSpline, p0: Warp, stop: &Stopping) -> Point {
        // SAFETY: `pass` checks every warped pixel against the valid range before evaluating,
        // on a cubic spline.
        self.iterate(
            p0,
            stop,
            &ScalarPassN(self, g, |x: f64, y: f64| unsafe { g.cubic_unchecked(x, y) }),
        )
        .0
    }

    /// The scalar `f64` pass with the interpolant `interp` (the reference of the vector pass in
    /// tests).
    #[cfg(test)]
    pub(crate) fn scalar_pass(
        &self,
        g: &BSpline,
        p: &[f64; P],
        interp: impl Fn(f64, f64) -> f64,
    ) -> Option<Sums<P>> {
        self.pass(g, p, &interp)
    }

    /// The position of subset offset `(dx, dy)` under the parameters `p`:
    /// `(cx + dx + u(ξ), cy + dy + v(ξ))` with the point's centre `(cx, cy)`.
    pub(crate) fn position(&self, p: &[f64; P], (dx, dy): (f64, f64)) -> (f64, f64) {
        let h = self.half as f64;
        let (s, t) = (dx / h, dy / h);
        let (mut du, mut dv) = (0.0, 0.0);
        for (k, &(a, b)) in self.exps.iter().enumerate() {
            let m = s.powi(a as i32) * t.powi(b as i32);
            du += p[k] * m;
            dv += p[TERMS + k] * m;
        }
        (self.cx as f64 + dx + du, self.cy as f64 + dy + dv)
    }

    #[inline(always)]
    fn iterate(
        &self,
        p0: Warp,
        stop: &Stopping,
        pass: &impl Pass<[f64; P], Option<Sums<P>>>,
    ) -> (Point, [f64; P]) {
        let h = self.half as f64;
        let n = self.count;
        let mut p = [0.0f64; P];
        let (sx, sy) = (self.idx[1][0], self.idx[0][1]);
        (p[0], p[sx], p[sy]) = (p0.u, p0.ux * h, p0.uy * h);
        (p[TERMS], p[TERMS + sx], p[TERMS + sy]) = (p0.v, p0.vx * h, p0.vy * h);
        let warp = |p: &[f64; P]| Warp {
            u: p[0],
            ux: p[sx] / h,
            uy: p[sy] / h,
            v: p[TERMS],
            vx: p[TERMS + sx] / h,
            vy: p[TERMS + sy] / h,
        };
        let system = System {
            n,
            df: self.df,
            sum_j: &self.sum_j,
            sum_jf: &self.sum_jf,
            chol: &self.chol,
            weights: [1.0; P],
        };
        system.iterate(p, stop, pass, |p, d| self.compose(p, d), warp)
    }
}

/// [`SubsetN::pass`] with the interpolant `F`, as a [`Pass`].
struct ScalarPassN<'a, F>(&'a SubsetN, &'a BSpline, F);

impl<F: Fn(f64, f64) -> f64> Pass<[f64; P], Option<Sums<P>>> for ScalarPassN<'_, F> {
    fn sums(&self, p: &[f64; P]) -> Option<Sums<P>> {
        self.0.pass(self.1, p, &self.2)
    }
}

/// The higher-order solve on the cubic spline with the vector pass, as a
/// [`crate::simd::WithLanes`].
struct CubicSolveN<'a> {
    s: &'a SubsetN,
    g: &'a BSpline,
    p0: Warp,
    stop: &'a Stopping,
}

impl crate::simd::WithLanes for CubicSolveN<'_> {
    type Output = (Point, [f64; P]);
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> (Point, [f64; P]) {
        self.s.iterate(
            self.p0,
            self.stop,
            &VectorPassN {
                l,
                s: self.s,
                g: self.g,
            },
        )
    }
}

/// [`crate::correlate::simd::polynomial::pass`] with the lanes `l`.
struct VectorPassN<'a, L> {
    l: L,
    s: &'a SubsetN,
    g: &'a BSpline,
}

impl<L: crate::simd::Lanes> Pass<[f64; P], Option<Sums<P>>> for VectorPassN<'_, L> {
    #[inline(always)]
    fn sums(&self, p: &[f64; P]) -> Option<Sums<P>> {
        // SAFETY: the spline is cubic (`solve_with_params`); the pass checks every warped pixel.
        unsafe { crate::correlate::simd::polynomial::pass(self.l, self.s, self.g, p, None) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::icgn::second_order::Subset2;
    use crate::correlate::subset::{cholesky, cholesky_solve};
    use crate::correlate::testing::Frames;
    use crate::simd::{Isa, BLOCK};

    fn stop() -> Stopping {
        Stopping {
            tolerance: 1e-5,
            max_iterations: 100,
            min_zncc: 0.9,
        }
    }

    /// A diagonal band of excluded pixels (one diagonal in 7, as the lower orders' tests).
    fn band(half: usize) -> Vec<bool> {
        let side = 2 * half + 1;
        (0..side * side)
            .map(|k| (k / side + k % side) % 7 == 3)
            .collect()
    }

    /// Random parameters of degree `order` for a subset of half side `half`: shifts up to
    /// ±4 px; gradients up to ±0.03, or (one trial in six) a rotation up to 20°; in two trials
    /// of three, every higher coefficient up to ±1 px at the subset edge.
    fn random_params(rng: &mut crate::rng::Rng, s: &SubsetN, trial: usize) -> [f64; P] {
        let h = s.half as f64;
        let mut uni = |a: f64| a * (2.0 * rng.uniform() - 1.0);
        let (sx, sy) = (s.idx[1][0], s.idx[0][1]);
        let mut p = [0.0; P];
        p[0] = uni(4.0);
        p[TERMS] = uni(4.0);
        if trial % 6 == 5 {
            let (sn, cs) = uni(20.0).to_radians().sin_cos();
            (p[sx], p[sy], p[TERMS + sx], p[TERMS + sy]) =
                ((cs - 1.0) * h, -sn * h, sn * h, (cs - 1.0) * h);
        } else {
            for k in [sx, sy, TERMS + sx, TERMS + sy] {
                p[k] = uni(0.03) * h;
            }
        }
        if !trial.is_multiple_of(3) {
            for (k, &(a, b)) in s.exps.iter().enumerate() {
                if a + b >= 2 {
                    p[k] = uni(1.0);
                    p[TERMS + k] = uni(1.0);
                }
            }
        }
        p
    }

    /// `Σ J_k²` of the loaded subset (the Cauchy–Schwarz scale of `Σ J_k g'`).
    fn sum_j2(s: &SubsetN) -> [f64; P] {
        let nt = s.terms();
        let side = 2 * s.half + 1;
        let mut out = [0.0; P];
        for k in 0..side * side {
            let m = &s.mono[k * nt..(k + 1) * nt];
            for t in 0..nt {
                out[t] += (s.fx[k] * m[t]).powi(2);
                out[TERMS + t] += (s.fy[k] * m[t]).powi(2);
            }
        }
        out
    }

    /// The vector pass of every instruction set against the scalar variant's (the same bits)
    /// and against the scalar `f64` pass, orders 3 and 4, random parameters
    /// ([`random_params`]), subsets 7..61 px, every pixel of weight 1 and with a band of
    /// pixels of weight 0. Each sum's difference from the `f64` pass is taken relative to its
    /// Cauchy–Schwarz bound (as the second order's test): bound 5e-6, the same budget of ~80
    /// sequential `f32` roundings per column and block; measured worst printed.
    #[test]
    fn every_variant_passes_as_the_scalar_variant_and_the_f64_pass() {
        use crate::correlate::testing::{isas, PassN};
        let fr = Frames::sinusoid(200, 180);
        let (refs, ds) = (fr.refs(), &fr.ds);
        for isa in isas() {
            let mut rng = crate::rng::Rng::new(11);
            let mut reads = [0usize; 3];
            let (mut worst, mut compared, mut refused) = (0.0f64, 0, 0);
            for order in [3u8, 4] {
                for half in [3, 7, 10, 16, 30] {
                    let mut s = SubsetN::with_isa(half, order, isa);
                    let mut s0 = SubsetN::with_isa(half, order, Isa::Scalar);
                    let band = band(half);
                    let cases = [(45, 45), (100, 90), (150, 130)]
                        .into_iter()
                        .flat_map(|c| [(c, None), (c, Some(&band[..]))]);
                    for ((cx, cy), ex) in cases {
                        s.load_weighted(&refs, cx, cy, 1e-5, ex).unwrap();
                        s0.load_weighted(&refs, cx, cy, 1e-5, ex).unwrap();
                        assert_eq!(s.weighted, ex.is_some());
                        let j2 = sum_j2(&s);
                        for trial in 0..12 {
                            let p = random_params(&mut rng, &s, trial);
                            let a = isa.run(PassN {
                                s: &s,
                                g: ds,
                                p,
                                reads: &mut reads,
                            });
                            let z = Isa::Scalar.run(PassN {
                                s: &s0,
                                g: ds,
                                p,
                                reads: &mut [0; 3],
                            });
                            assert_eq!(format!("{a:?}"), format!("{z:?}"), "{isa}: {p:?}");
                            // SAFETY: the pass checks the range, cubic spline.
                            let b =
                                s.scalar_pass(ds, &p, |x, y| unsafe { ds.cubic_unchecked(x, y) });
                            let (Some(a), Some(b)) = (a, b) else {
                                assert_eq!(a.is_some(), b.is_some(), "{isa} order {order}: {p:?}");
                                refused += 1;
                                continue;
                            };
                            let n = s.count;
                            let g2 = b.sgg.max(1e-12);
                            let mut rel = ((a.sg - b.sg).abs() / (n * g2).sqrt())
                                .max((a.sgg - b.sgg).abs() / g2)
                                .max((a.sfg - b.sfg).abs() / (s.df * g2.sqrt()));
                            for k in (0..s.terms()).chain(TERMS..TERMS + s.terms()) {
                                rel = rel.max((a.sjg[k] - b.sjg[k]).abs() / (j2[k] * g2).sqrt());
                            }
                            worst = worst.max(rel);
                            compared += 1;
                        }
                    }
                }
            }
            eprintln!(
                "{isa}: {compared} passes ({refused} refused by both); read strategies {reads:?} \
                 (contiguous, blended, gathered); worst relative sum difference {worst:.2e}"
            );
            assert!(compared > 500, "{compared}");
            if isa.lanes() > 1 {
                assert!(reads.iter().all(|&r| r > 0), "{isa}: {reads:?}");
            } else {
                assert!(reads[0] > 0 && reads[1] + reads[2] == 0, "{isa}: {reads:?}");
            }
            assert!(worst < 5e-6, "{isa}: {worst:e}");
        }
    }

    /// A quartic warp that bends the middle of the subset's bottom edge out of the frame while
    /// the corners stay inside: the vector pass (every variant) and the scalar one refuse it;
    /// moved 2 px up, both accept.
    #[test]
    fn every_pixel_is_checked_against_the_range() {
        use crate::correlate::testing::{isas, PassN};
        let fr = Frames::sinusoid(120, 100);
        let (refs, ds) = (fr.refs(), &fr.ds);
        for isa in isas() {
            for order in [3u8, 4] {
                let mut s = SubsetN::with_isa(10, order, isa);
                s.load(&refs, 60, 88, 1e-5).unwrap();
                // bottom row at y = 98 + v(s), v(s) = v0 + 2 − 2 s² (s⁴ at order 4): the corners at
                // 98 + v0, the middle at 100 + v0, against the limit 98.01
                let k2 = if order == 3 { s.idx[2][0] } else { s.idx[4][0] };
                for (v0, ok) in [(-1.0, false), (-3.0, true)] {
                    let mut p = [0.0; P];
                    p[TERMS] = v0 + 2.0;
                    p[TERMS + k2] = -2.0;
                    let a = isa.run(PassN {
                        s: &s,
                        g: ds,
                        p,
                        reads: &mut [0; 3],
                    });
                    // SAFETY: the pass checks the range, cubic spline.
                    let b = s.scalar_pass(ds, &p, |x, y| unsafe { ds.cubic_unchecked(x, y) });
                    assert_eq!(a.is_some(), ok, "{isa} order {order}, v0 {v0}");
                    assert_eq!(b.is_some(), ok, "scalar order {order}, v0 {v0}");
                }
            }
        }
    }

    /// Full solves with the vector pass (every variant: the same bits as the scalar variant)
    /// against the `f64` scalar path on the curved field, all points of a grid (every other one
    /// with a band of pixels of weight 0), orders 3 and 4, subsets 21..41 px. The fixed points:
    /// at the `f64` path's solution (a 1e-8 px tolerance), the Gauss–Newton steps of the vector
    /// and the `f64` pass (the same `H`) differ by under 1e-6 px in u and v and 1e-7 in the
    /// gradients `c_10/h`, `c_01/h`: the shift of the vector path's fixed point, to first
    /// order. The solves at the 1e-5 px tolerance, whose stopping points differ by the
    /// tolerance's share, are compared and printed, and both find the true field.
    #[test]
    fn vector_and_f64_solves_agree() {
        let fr = Frames::sinusoid(200, 160);
        let (refs, ds, case) = (fr.refs(), &fr.ds, &fr.case);
        let tight = Stopping {
            tolerance: 1e-8,
            max_iterations: 200,
            min_zncc: 0.9,
        };
        for isa in crate::correlate::testing::isas() {
            let (mut fixed, mut fixed_g, mut own) = (0.0f64, 0.0f64, 0.0f64);
            let (mut worst, mut worst_g, mut worst_truth, mut n) = (0.0f64, 0.0f64, 0.0f64, 0);
            for order in [3u8, 4] {
                for half in [10, 15, 20] {
                    let mut s = SubsetN::with_isa(half, order, isa);
                    let mut s0 = SubsetN::with_isa(half, order, Isa::Scalar);
                    let band = band(half);
                    let h = half as f64;
                    let (sx, sy) = (s.idx[1][0], s.idx[0][1]);
                    let points = (30..130)
                        .step_by(17)
                        .flat_map(|cy| (30..170).step_by(13).map(move |cx| (cx, cy)))
                        .filter(|&(cx, cy)| {
                            cx >= half + 4
                                && cy >= half + 4
                                && cx + half + 4 < 200
                                && cy + half + 4 < 160
                        });
                    for (i, (cx, cy)) in points.enumerate() {
                        let ex = (i % 2 == 1).then_some(&band[..]);
                        s.load_weighted(&refs, cx, cy, 1e-4, ex).unwrap();
                        s0.load_weighted(&refs, cx, cy, 1e-4, ex).unwrap();
                        let p0 = fr.rounded_start(cx, cy);
                        let a = s.solve(ds, p0, &stop());
                        let z = s0.solve(ds, p0, &stop());
                        assert_eq!(format!("{a:?}"), format!("{z:?}"), "{isa}");
                        let b = s.solve_cubic_f64(ds, p0, &stop());
                        assert!(a.is_ok() && b.is_ok(), "{a:?} {b:?}");
                        let grads = |a: &Point, b: &Point| {
                            [
                                a.warp.ux - b.warp.ux,
                                a.warp.uy - b.warp.uy,
                                a.warp.vx - b.warp.vx,
                                a.warp.vy - b.warp.vy,
                            ]
                            .iter()
                            .fold(0.0f64, |m, x| m.max(x.abs()))
                        };
                        worst =
                            worst.max((a.warp.u - b.warp.u).abs().max((a.warp.v - b.warp.v).abs()));
                        worst_g = worst_g.max(grads(&a, &b));
                        let [u, v] = case.deformation.displacement(cx as f64, cy as f64);
                        worst_truth =
                            worst_truth.max((b.warp.u - u).abs().max((b.warp.v - v).abs()));
                        // the fixed points: one step of each pass from the f64 solution
                        let (pt, pstar) = s.iterate(
                            p0,
                            &tight,
                            // SAFETY: the pass checks the range, cubic spline.
                            &ScalarPassN(&s, ds, |x: f64, y: f64| unsafe {
                                ds.cubic_unchecked(x, y)
                            }),
                        );
                        assert!(pt.zncc > 0.99, "{pt:?}");
                        let step = |sums: Sums<P>| {
                            let (_, rhs) = sums
                                .gauss_newton(s.count, s.df, &s.sum_j, &s.sum_jf)
                                .unwrap();
                            cholesky_solve(&s.chol, &rhs)
                        };
                        // SAFETY: the pass checks the range, cubic spline.
                        let d0 = step(
                            s.pass(ds, &pstar, &|x, y| unsafe { ds.cubic_unchecked(x, y) })
                                .unwrap(),
                        );
                        let d = step(
                            isa.run(crate::correlate::testing::PassN {
                                s: &s,
                                g: ds,
                                p: pstar,
                                reads: &mut [0; 3],
                            })
                            .unwrap(),
                        );
                        own = own.max(d0[0].abs().max(d0[TERMS].abs()));
                        let dd: [f64; P] = std::array::from_fn(|k| d[k] - d0[k]);
                        fixed = fixed.max(dd[0].abs().max(dd[TERMS].abs()));
                        for k in [sx, sy, TERMS + sx, TERMS + sy] {
                            fixed_g = fixed_g.max(dd[k].abs() / h);
                        }
                        n += 1;
                    }
                }
            }
            eprintln!(
                "{isa}: {n} points: fixed point of the vector pass against the f64 one {fixed:.2e} px, \
                 gradients {fixed_g:.2e} (the f64 pass's own step there {own:.1e} px); solves at \
                 the 1e-5 px tolerance differ by {worst:.2e} px, gradients {worst_g:.2e}; f64 \
                 against the truth {worst_truth:.2e} px"
            );
            assert!(n > 200, "{n}");
            assert!(own < 1e-6, "{own:e}");
            assert!(fixed < 1e-6, "{isa}: {fixed:e}");
            assert!(fixed_g < 1e-7, "{isa}: {fixed_g:e}");
            assert!(worst < 1e-5, "{isa}: {worst:e}");
            assert!(worst_truth < 0.05, "{worst_truth}");
        }
    }

    /// The moment form of the load against the per-pixel products `Σ J Jᵀ`, `Σ J`, `Σ J f̃`
    /// summed in `f64`, orders 3 and 4, with and without pixels of weight 0: every entry of
    /// `Σ J`, `Σ J f̃` within 1e-12 of its scale `Σ |J|` (`Σ |J f̃|`), `H` (as `L Lᵀ` from the
    /// factor) within 1e-12 of `Σ |J_r J_c|`, and a Gauss–Newton step `H⁻¹ b` within 1e-8
    /// relative (measured 1.6e-9 on the 7 x 7 subset at order 4, 30 unknowns on 49 pixels); the lane-packed copies are the `f64` ones rounded, 0 at pixels of
    /// weight 0 and past the row.
    #[test]
    fn load_moments_match_the_direct_sums() {
        let fr = Frames::sinusoid(200, 160);
        let refs = fr.refs();
        for order in [3u8, 4] {
            for half in [3, 10, 20, 30] {
                let mut s = SubsetN::new(half, order);
                let band = band(half);
                for ex in [None, Some(&band[..])] {
                    s.load_weighted(&refs, 100, 80, 1e-5, ex).unwrap();
                    let (side, nt) = (2 * half + 1, s.terms());
                    let rows: Vec<usize> = (0..nt).chain(TERMS..TERMS + nt).collect();
                    let mut hm = [[0.0f64; P]; P];
                    let mut habs = [[0.0f64; P]; P];
                    let (mut sj, mut sjf, mut aj, mut ajf) =
                        ([0.0f64; P], [0.0f64; P], [0.0f64; P], [0.0f64; P]);
                    for k in 0..side * side {
                        let m = &s.mono[k * nt..(k + 1) * nt];
                        let mut jr = [0.0f64; P];
                        for t in 0..nt {
                            jr[t] = s.fx[k] * m[t];
                            jr[TERMS + t] = s.fy[k] * m[t];
                        }
                        for &r1 in &rows {
                            sj[r1] += jr[r1];
                            sjf[r1] += jr[r1] * s.f[k];
                            aj[r1] += jr[r1].abs();
                            ajf[r1] += (jr[r1] * s.f[k]).abs();
                            for &c1 in rows.iter().filter(|&&c| c <= r1) {
                                hm[r1][c1] += jr[r1] * jr[c1];
                                habs[r1][c1] += (jr[r1] * jr[c1]).abs();
                            }
                        }
                    }
                    for t in (nt..TERMS).chain(TERMS + nt..P) {
                        hm[t][t] = 1.0;
                    }
                    let mut worst = 0.0f64;
                    for &r1 in &rows {
                        worst = worst.max((s.sum_j[r1] - sj[r1]).abs() / aj[r1]);
                        worst = worst.max((s.sum_jf[r1] - sjf[r1]).abs() / ajf[r1]);
                    }
                    let chol = cholesky(&hm).unwrap();
                    let (sa, sb) = (cholesky_solve(&s.chol, &sjf), cholesky_solve(&chol, &sjf));
                    let num: f64 = (0..P).map(|k| (sa[k] - sb[k]).powi(2)).sum();
                    let den: f64 = sb.iter().map(|x| x * x).sum();
                    let step = (num / den).sqrt();
                    // H's entries, through the factor: L Lᵀ (L's diagonal is stored inverted)
                    let lf = |i: usize, k: usize| {
                        if i == k {
                            1.0 / s.chol[i][i]
                        } else {
                            s.chol[i][k]
                        }
                    };
                    let mut wh = 0.0f64;
                    for &r1 in &rows {
                        for &c1 in rows.iter().filter(|&&c| c <= r1) {
                            let llt: f64 = (0..=c1).map(|k| lf(r1, k) * lf(c1, k)).sum();
                            wh = wh.max(
                                (llt - hm[r1][c1]).abs()
                                    / habs[r1][c1].max(habs[r1][r1].min(habs[c1][c1])),
                            );
                        }
                    }
                    eprintln!(
                        "order {order} half {half} weighted {}: Σ J, Σ J f̃ {worst:.1e} of their \
                         scale; a step {step:.1e}; H {wh:.1e}",
                        ex.is_some()
                    );
                    assert!(worst < 1e-12, "{worst:e}");
                    // (the 7 x 7 subset with 30 unknowns is the ill-conditioned worst case)
                    assert!(step < 1e-8, "{step:e}");
                    assert!(wh < 1e-12, "{wh:e}");
                    for j in 0..side {
                        for i in 0..s.lanes {
                            let o = j * s.lanes + i;
                            let want = if i < side {
                                let k = j * side + i;
                                [s.f[k] as f32, s.fx[k] as f32, s.fy[k] as f32]
                            } else {
                                [0.0; 3]
                            };
                            assert_eq!([s.vf[o], s.vfx[o], s.vfy[o]], want);
                            if let (Some(e), true) = (ex, i < side) {
                                let bit = s.lane_masks[j * side.div_ceil(BLOCK) + i / BLOCK]
                                    >> (i % BLOCK)
                                    & 1;
                                assert_eq!(bit == 0, e[j * side + i]);
                                if e[j * side + i] {
                                    assert_eq!(want, [0.0; 3]);
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// `W(p) ∘ W(Δp)⁻¹` against the composed maps evaluated point by point: with
    /// `W(Δp)⁻¹(ξ) ≈ ξ − δ(ξ)`, the composition is `ξ − δ + d(ξ − δ)`. For an affine `p` and a
    /// full-degree `Δp` that is linear in δ and of degree N, so the update must match it to
    /// rounding at every point, for both orders and two sizes of `Δp`.
    #[test]
    fn composition_matches_the_warps_to_first_order() {
        for order in [3u8, 4] {
            let s = SubsetN::new(10, order);
            let nt = s.terms();
            let h = 10.0;
            // an affine p (so that ∇d·δ has degree ≤ N), a full-degree Δp
            let mut p = [0.0f64; P];
            (p[0], p[1], p[2]) = (0.4, 0.1, -0.2);
            (p[TERMS], p[TERMS + 1], p[TERMS + 2]) = (-0.3, 0.15, 0.05);
            let eval = |c: &[f64], x: f64, y: f64| -> f64 {
                s.exps
                    .iter()
                    .zip(c)
                    .map(|(&(a, b), c)| c * (x / h).powi(a as i32) * (y / h).powi(b as i32))
                    .sum()
            };
            for scale in [1e-3, 5e-4] {
                let d: [f64; P] = std::array::from_fn(|k| {
                    if k % TERMS < nt {
                        scale * (1.0 + (k as f64 * 0.7).sin())
                    } else {
                        0.0
                    }
                });
                let c = s.compose(&p, &d);
                let mut worst = 0.0f64;
                for (x, y) in [(3.0, -4.0), (-7.0, 2.0), (10.0, 10.0), (0.0, 0.0)] {
                    let (du, dv) = (eval(&d[..nt], x, y), eval(&d[TERMS..TERMS + nt], x, y));
                    let (x1, y1) = (x - du, y - dv);
                    let want = [
                        x1 + eval(&p[..nt], x1, y1) - x,
                        y1 + eval(&p[TERMS..TERMS + nt], x1, y1) - y,
                    ];
                    let got = [eval(&c[..nt], x, y), eval(&c[TERMS..TERMS + nt], x, y)];
                    worst = worst.max((want[0] - got[0]).abs().max((want[1] - got[1]).abs()));
                }
                // exact for an affine p: the composition is linear in δ
                assert!(worst < 1e-12, "order {order}, scale {scale}: {worst:e}");
            }
        }
    }

    /// A pure shift and a uniform strain: orders 3 and 4 find them (to the interpolation bias
    /// of a noise-free render) with their higher terms near 0; the second order of the same
    /// subset reads the same displacement within 2e-3 px.
    #[test]
    fn affine_fields_are_found() {
        let fr = Frames::affine(160, 140);
        let (refs, ds, case) = (fr.refs(), &fr.ds, &fr.case);
        for order in [3u8, 4] {
            for half in [10, 15] {
                let mut s = SubsetN::new(half, order);
                let mut s2 = Subset2::new(half);
                for (cx, cy) in [(50, 50), (80, 70), (100, 90)] {
                    s.load(&refs, cx, cy, 1e-4).unwrap();
                    s2.load(&refs, cx, cy, 1e-4).unwrap();
                    let [u, v] = case.deformation.displacement(cx as f64, cy as f64);
                    let p0 = fr.rounded_start(cx, cy);
                    let a = s.solve(ds, p0, &stop());
                    let b = crate::correlate::icgn::second_order::solve(&s2, ds, p0, &stop());
                    assert!(a.is_ok() && b.is_ok(), "{a:?} {b:?}");
                    let e = (a.warp.u - u).abs().max((a.warp.v - v).abs());
                    assert!(e < 0.01, "order {order} half {half}: {e}");
                    let d = (a.warp.u - b.warp.u).abs().max((a.warp.v - b.warp.v).abs());
                    assert!(d < 2e-3, "order {order} half {half}: {d}");
                    let g = case.deformation.gradient(cx as f64, cy as f64);
                    assert!((a.warp.ux - g.ux).abs() < 1e-3, "{a:?} {g:?}");
                    assert!((a.warp.vy - g.vy).abs() < 1e-3, "{a:?} {g:?}");
                }
            }
        }
    }

    /// A subset with pixels of weight 0 (a band of one diagonal in 7, as the lower orders'
    /// tests): orders 3 and 4 find the affine field as the full subset does (within 0.01 px of
    /// the truth, the gradients within 1e-3), with `N` the count of the others, and the
    /// predicted `(H⁻¹)_uu` grows (fewer pixels, less information); the second order with the
    /// same weights reads the same displacement within 2e-3 px.
    #[test]
    fn weighted_subsets_find_affine_fields() {
        let fr = Frames::affine(160, 140);
        let (refs, ds, case) = (fr.refs(), &fr.ds, &fr.case);
        let half = 10;
        let side = 2 * half + 1;
        let band: Vec<bool> = (0..side * side)
            .map(|k| (k / side + k % side) % 7 == 3)
            .collect();
        let kept = band.iter().filter(|&&x| !x).count() as f64;
        for order in [3u8, 4] {
            let mut s = SubsetN::new(half, order);
            let mut s2 = Subset2::new(half);
            for (cx, cy) in [(50, 50), (80, 70), (100, 90)] {
                s.load(&refs, cx, cy, 1e-4).unwrap();
                let full = s.inverse_diagonal();
                s.load_weighted(&refs, cx, cy, 1e-4, Some(&band)).unwrap();
                assert_eq!(s.count, kept);
                let part = s.inverse_diagonal();
                assert!(part.0 > full.0 && part.1 > full.1, "{part:?} vs {full:?}");
                s2.load_weighted(&refs, cx, cy, 1e-4, Some(&band)).unwrap();
                let [u, v] = case.deformation.displacement(cx as f64, cy as f64);
                let p0 = fr.rounded_start(cx, cy);
                let a = s.solve(ds, p0, &stop());
                let b = crate::correlate::icgn::second_order::solve(&s2, ds, p0, &stop());
                assert!(a.is_ok() && b.is_ok(), "{a:?} {b:?}");
                let e = (a.warp.u - u).abs().max((a.warp.v - v).abs());
                assert!(e < 0.01, "order {order}: {e}");
                let d = (a.warp.u - b.warp.u).abs().max((a.warp.v - b.warp.v).abs());
                assert!(d < 2e-3, "order {order}: {d}");
                let g = case.deformation.gradient(cx as f64, cy as f64);
                assert!((a.warp.ux - g.ux).abs() < 1e-3, "{a:?} {g:?}");
                assert!((a.warp.vy - g.vy).abs() < 1e-3, "{a:?} {g:?}");
            }
        }
    }

    /// On a sinusoid (v = 0.5 px · sin(2πx/60 + 0.3)) over 31 px subsets, the quadratic model's
    /// error, dominated by the third and fourth derivatives, shrinks with the order: the fourth
    /// order's worst error is under a quarter of the second order's.
    #[test]
    fn higher_orders_follow_a_sinusoid_more_closely() {
        let fr = Frames::sinusoid(220, 120);
        let (refs, ds, case) = (fr.refs(), &fr.ds, &fr.case);
        let half = 15;
        let (mut e2, mut e4) = (0.0f64, 0.0f64);
        let mut s2 = Subset2::new(half);
        let mut s4 = SubsetN::new(half, 4);
        for cx in (40..180).step_by(5) {
            let cy = 60;
            s2.load(&refs, cx, cy, 1e-4).unwrap();
            s4.load(&refs, cx, cy, 1e-4).unwrap();
            let [_, v] = case.deformation.displacement(cx as f64, cy as f64);
            let p0 = fr.rounded_start(cx, cy);
            let a = crate::correlate::icgn::second_order::solve(&s2, ds, p0, &stop());
            let b = s4.solve(ds, p0, &stop());
            assert!(a.is_ok() && b.is_ok(), "{a:?} {b:?}");
            e2 = e2.max((a.warp.v - v).abs());
            e4 = e4.max((b.warp.v - v).abs());
        }
        eprintln!("sinusoid, 31 px: worst |v error| second order {e2:.2e}, fourth {e4:.2e} px");
        assert!(e4 < 0.25 * e2, "{e4} against {e2}");
    }
}
