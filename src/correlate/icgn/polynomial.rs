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
//! the centre (`c_00`, `c_10/h`, `c_01/h`). The pass and the load are scalar `f64` (one subset
//! at a time, every interpolant): these orders are for strongly curved fields and for the
//! spatial-resolution measurements, where the larger subsets they need cost more than speed.
//! Every warped pixel is checked against the interpolation range. Pixels excluded by the caller
//! have weight 0 and every sum (`N`, `f_m` and the pass's included) runs over the others, as at
//! the lower orders. Parameters are stored in
//! arrays of [`P`] with the unused tail held at 0 (its Hessian block is the identity).

use crate::correlate::icgn::anderson::System;
use crate::correlate::icgn::first_order::{Pass, Stopping, Sums};
use crate::correlate::icgn::second_order::warp_range;
use crate::correlate::subset::{cholesky, cholesky_solve, textured, Loaded, Reference};
use crate::field::{Point, Status, Warp};
use crate::image::interp::{quintic_weights, BSpline, Kernel};

/// The largest degree.
pub const MAX_ORDER: u8 = 4;

/// Monomials per component at [`MAX_ORDER`].
const TERMS: usize = 15;

/// Parameters held (both components at [`MAX_ORDER`]).
pub const P: usize = 2 * TERMS;

/// Monomials of total degree ≤ `order`, by degree and then falling power of s:
/// `1, s, t, s², st, t², s³, …` (the first six are the second order's `q` up to the ½).
fn exponents(order: u8) -> Vec<(u32, u32)> {
    let mut e = Vec::new();
    for d in 0..=u32::from(order) {
        for a in (0..=d).rev() {
            e.push((a, d - a));
        }
    }
    e
}

/// The reference subset of one point for higher-order IC-GN (scratch reused between points).
#[derive(Clone, Debug)]
pub struct SubsetN {
    /// Half the subset side `h` (the side is `2h + 1` px).
    pub half: usize,
    /// The polynomial degree N (3 or 4).
    pub order: u8,
    cx: usize,
    cy: usize,
    exps: Vec<(u32, u32)>,
    /// `idx[a][b]`: the index of `sᵃ tᵇ` in [`SubsetN::exps`].
    idx: [[usize; TERMS]; TERMS],
    /// Monomial values at every subset pixel, row-major, `terms` per pixel.
    mono: Vec<f64>,
    /// Per-pixel exclusion (row-major; true: weight 0), all false unless `weighted`.
    excluded: Vec<bool>,
    /// Whether any pixel has weight 0.
    weighted: bool,
    /// Pixels of weight 1, as `f64`.
    pub(crate) count: f64,
    f: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
    fm: f64,
    df: f64,
    sum_j: [f64; P],
    sum_jf: [f64; P],
    chol: Box<[[f64; P]; P]>,
    /// `Σ f_x²` and `Σ f_y²`.
    pub energy: (f64, f64),
}

impl SubsetN {
    /// Scratch for subsets of side `2·half + 1` and degree `order`.
    ///
    /// # Panics
    /// When `order` is not 3 or 4 or `half` is 0.
    pub fn new(half: usize, order: u8) -> Self {
        assert!(
            (3..=MAX_ORDER).contains(&order) && half > 0,
            "order {order}, half {half}"
        );
        let exps = exponents(order);
        let mut idx = [[usize::MAX; TERMS]; TERMS];
        for (k, &(a, b)) in exps.iter().enumerate() {
            idx[a as usize][b as usize] = k;
        }
        let side = 2 * half + 1;
        let h = half as f64;
        let mut mono = Vec::with_capacity(side * side * exps.len());
        for j in 0..side {
            let t = (j as f64 - h) / h;
            for i in 0..side {
                let s = (i as f64 - h) / h;
                mono.extend(
                    exps.iter()
                        .map(|&(a, b)| s.powi(a as i32) * t.powi(b as i32)),
                );
            }
        }
        SubsetN {
            half,
            order,
            cx: 0,
            cy: 0,
            exps,
            idx,
            mono,
            excluded: vec![false; side * side],
            weighted: false,
            count: (side * side) as f64,
            f: vec![0.0; side * side],
            fx: vec![0.0; side * side],
            fy: vec![0.0; side * side],
            fm: 0.0,
            df: 0.0,
            sum_j: [0.0; P],
            sum_jf: [0.0; P],
            chol: Box::new([[0.0; P]; P]),
            energy: (0.0, 0.0),
        }
    }

    fn terms(&self) -> usize {
        self.exps.len()
    }

    /// Loads the subset at (cx, cy), which must lie `half` px inside the image, with every pixel
    /// of weight 1 and the texture rules of
    /// [`crate::correlate::icgn::second_order::Subset2::load`]; `H`, `Σ J`, `Σ J f̃` are summed
    /// pixel by pixel in `f64` (`J = (f_x m, f_y m)` over the monomials m).
    pub fn load(&mut self, r: &Reference, cx: usize, cy: usize, min_texture: f64) -> Loaded {
        self.load_weighted(r, cx, cy, min_texture, None)
    }

    /// [`SubsetN::load`] with the pixels where `excluded` (row-major over the subset) is true
    /// given weight 0, as [`crate::correlate::icgn::second_order::Subset2::load_weighted`]: the
    /// sums and `N` run over the others, the texture is judged per pixel of the square, and
    /// fewer pixels of weight 1 than parameters and one are `no-texture`. `None` keeps them all.
    pub fn load_weighted(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
        excluded: Option<&[bool]>,
    ) -> Loaded {
        let h = self.half;
        debug_assert!(cx >= h && cy >= h && cx + h < r.width && cy + h < r.height);
        (self.cx, self.cy) = (cx, cy);
        let side = 2 * h + 1;
        let n = (side * side) as f64;
        let nt = self.terms();
        match excluded.filter(|e| e.iter().any(|&x| x)) {
            Some(e) => {
                self.excluded.copy_from_slice(e);
                self.weighted = true;
                self.count = e.iter().filter(|&&x| !x).count() as f64;
            }
            None if self.weighted => {
                self.excluded.fill(false);
                self.weighted = false;
                self.count = n;
            }
            None => {}
        }
        if !(self.count > (2 * nt) as f64) {
            return Err(Status::NoTexture);
        }
        let mut sf = 0.0;
        for j in 0..side {
            let row = (cy + j - h) * r.width + cx - h;
            for i in 0..side {
                let k = j * side + i;
                if self.excluded[k] {
                    (self.f[k], self.fx[k], self.fy[k]) = (0.0, 0.0, 0.0);
                    continue;
                }
                self.f[k] = f64::from(r.f[row + i]);
                self.fx[k] = f64::from(r.fx[row + i]);
                self.fy[k] = f64::from(r.fy[row + i]);
                sf += self.f[k];
            }
        }
        let fm = sf / self.count;
        let mut hm = [[0.0f64; P]; P];
        let (mut sj, mut sjf) = ([0.0f64; P], [0.0f64; P]);
        let (mut sff, mut ex, mut ey) = (0.0, 0.0, 0.0);
        let mut jr = [0.0f64; P];
        for k in 0..side * side {
            if self.excluded[k] {
                continue;
            }
            self.f[k] -= fm;
            let (f, a, b) = (self.f[k], self.fx[k], self.fy[k]);
            sff += f * f;
            ex += a * a;
            ey += b * b;
            let m = &self.mono[k * nt..(k + 1) * nt];
            for t in 0..nt {
                jr[t] = a * m[t];
                jr[TERMS + t] = b * m[t];
            }
            for r1 in (0..nt).chain(TERMS..TERMS + nt) {
                sj[r1] += jr[r1];
                sjf[r1] += jr[r1] * f;
                for c1 in (0..nt).chain(TERMS..TERMS + nt).take_while(|&c| c <= r1) {
                    hm[r1][c1] += jr[r1] * jr[c1];
                }
            }
        }
        self.energy = (ex, ey);
        self.df = textured(self.energy, n, min_texture, sff)?;
        self.fm = fm;
        // the unused parameters: an identity block, so that they solve to 0
        for t in (nt..TERMS).chain(TERMS + nt..P) {
            hm[t][t] = 1.0;
        }
        self.sum_j = sj;
        self.sum_jf = sjf;
        *self.chol = cholesky(&hm).ok_or(Status::NoTexture)?;
        Ok(())
    }

    /// `((H⁻¹)_uu, (H⁻¹)_vv)` of the loaded subset: the constant coefficients are u and v (px).
    pub fn inverse_diagonal(&self) -> (f64, f64) {
        let unit = |k: usize| {
            let mut e = [0.0f64; P];
            e[k] = 1.0;
            cholesky_solve(&self.chol, &e)[k]
        };
        (unit(0), unit(TERMS))
    }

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
            // SAFETY (all three): `pass` checks every warped pixel against the valid range
            // before evaluating.
            Kernel::CubicBSpline => {
                self.iterate(g, p0, stop, &|x, y| unsafe { g.cubic_unchecked(x, y) })
            }
            Kernel::QuinticBSpline => self.iterate(g, p0, stop, &|x, y| {
                g.eval_taps::<6>(x, y, 2, quintic_weights)
            }),
            Kernel::Bilinear => {
                self.iterate(g, p0, stop, &|x, y| unsafe { g.linear_unchecked(x, y) })
            }
        }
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

    fn iterate(
        &self,
        g: &BSpline,
        p0: Warp,
        stop: &Stopping,
        interp: &impl Fn(f64, f64) -> f64,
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
        let pass = ScalarPassN(self, g, interp);
        system.iterate(p, stop, &pass, |p, d| self.compose(p, d), warp)
    }
}

/// [`SubsetN::pass`] with the interpolant `F`, as a [`Pass`].
struct ScalarPassN<'a, F>(&'a SubsetN, &'a BSpline, &'a F);

impl<F: Fn(f64, f64) -> f64> Pass<[f64; P], Option<Sums<P>>> for ScalarPassN<'_, F> {
    fn sums(&self, p: &[f64; P]) -> Option<Sums<P>> {
        self.0.pass(self.1, p, self.2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::icgn::second_order::Subset2;
    use crate::correlate::testing::Frames;

    fn stop() -> Stopping {
        Stopping {
            tolerance: 1e-5,
            max_iterations: 100,
            min_zncc: 0.9,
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
