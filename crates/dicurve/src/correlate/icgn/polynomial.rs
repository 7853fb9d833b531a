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
use crate::correlate::subset::{cholesky, cholesky_solve, textured, Loaded, Reference};
use crate::correlate::subset2::warp_range;
use crate::field::{Point, Status, Warp};
use crate::image::interp::{quintic_weights, BSpline, Kernel};
use crate::simd::{Isa, BLOCK};

/// The largest degree.
pub const MAX_ORDER: u8 = 4;

/// Monomials per component at [`MAX_ORDER`].
pub(crate) const TERMS: usize = 15;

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
    pub(crate) cx: usize,
    pub(crate) cy: usize,
    /// The monomials' exponents `(a, b)` of `sᵃ tᵇ` ([`exponents`]).
    pub(crate) exps: Vec<(u32, u32)>,
    /// `idx[a][b]`: the index of `sᵃ tᵇ` in [`SubsetN::exps`].
    pub(crate) idx: [[usize; TERMS]; TERMS],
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
    pub(crate) fm: f64,
    df: f64,
    pub(crate) sum_j: [f64; P],
    sum_jf: [f64; P],
    chol: Box<[[f64; P]; P]>,
    /// `Σ f_x²` and `Σ f_y²`.
    pub energy: (f64, f64),
    /// Per subset row, one 16-lane mask per chunk of 16 columns: the pixels of weight 1 (as
    /// [`crate::correlate::icgn::second_order::Subset2`]'s).
    pub(crate) lane_masks: Vec<u16>,
    /// Lane-packed `f32` copies of `f̃`, `f_x`, `f_y` for the vector pass, each subset row
    /// padded with zeros to `lanes` (a multiple of 16); 0 at pixels of weight 0.
    pub(crate) lanes: usize,
    pub(crate) vf: Vec<f32>,
    pub(crate) vfx: Vec<f32>,
    pub(crate) vfy: Vec<f32>,
    /// `Σ φ`, `Σ φ²` and `Σ J φ` in `f64` for `φ` the lane-packed `f̃` (the `f32` values), which
    /// the vector pass adds to its sums of `e = g' − φ` ([`crate::correlate::simd::polynomial`]).
    pub(crate) sum_vf: (f64, f64),
    pub(crate) sum_jvf: [f64; P],
    /// `sᵐ` at each column (`m ≤ 2N`, [`MOMENTS`] per column) and `tⁿ` at each row, for the load.
    spow: Vec<f64>,
    /// The instruction set of the vector pass ([`crate::simd`]).
    pub isa: Isa,
}

/// Powers `sᵐ`, `m = 0..=2·MAX_ORDER`, kept per column for the moments.
const MOMENTS: usize = 2 * MAX_ORDER as usize + 1;

/// The 16-lane masks of a subset of `side` px whose pixels of weight 0 are `excluded`
/// (row-major): bit `l` of chunk `c` of row `j` set when column `16c + l` is inside the row and
/// of weight 1.
fn lane_masks(side: usize, excluded: &[bool]) -> impl Iterator<Item = u16> + '_ {
    let chunks = side.div_ceil(BLOCK);
    (0..side * chunks).map(move |k| {
        let (j, c) = (k / chunks, k % chunks);
        (0..(side - BLOCK * c).min(BLOCK))
            .filter(|&l| !excluded[j * side + BLOCK * c + l])
            .fold(0u16, |m, l| m | 1 << l)
    })
}

/// The monomial moments `Σ w sᵐ tⁿ` of a loaded subset: `q[w][m][n]` for
/// `w ∈ {f_x², f_x f_y, f_y²}` and `m + n ≤ 2N`, `j[w][a][b]` for
/// `w ∈ {f_x, f_y, f_x f̃, f_y f̃, f_x φ, f_y φ}` (φ the lane-packed `f̃`) and `a + b ≤ N`; `Σ f̃²`,
/// `Σ φ`, `Σ φ²`.
struct Moments {
    q: [[[f64; MOMENTS]; MOMENTS]; 3],
    j: [[[f64; MAX_ORDER as usize + 1]; MAX_ORDER as usize + 1]; 6],
    sff: f64,
    sv: f64,
    sv2: f64,
}

impl SubsetN {
    /// Scratch for subsets of side `2·half + 1` and degree `order`, on the fastest instruction
    /// set of this CPU ([`Isa::best`]).
    ///
    /// # Panics
    /// When `order` is not 3 or 4 or `half` is 0.
    pub fn new(half: usize, order: u8) -> Self {
        Self::with_isa(half, order, Isa::best())
    }

    /// [`SubsetN::new`] on the instruction set `isa`.
    ///
    /// # Panics
    /// When `order` is not 3 or 4, `half` is 0 or this CPU does not run `isa`.
    pub fn with_isa(half: usize, order: u8, isa: Isa) -> Self {
        assert!(
            (3..=MAX_ORDER).contains(&order) && half > 0,
            "order {order}, half {half}"
        );
        assert!(isa.is_available(), "{isa} kernel on a CPU without it");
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
        let lanes = side.div_ceil(BLOCK) * BLOCK;
        let spow = (0..side)
            .flat_map(|i| {
                let s = (i as f64 - h) / h;
                (0..MOMENTS).map(move |m| s.powi(m as i32))
            })
            .collect();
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
            lane_masks: lane_masks(side, &vec![false; side * side]).collect(),
            lanes,
            vf: vec![0.0; side * lanes],
            vfx: vec![0.0; side * lanes],
            vfy: vec![0.0; side * lanes],
            sum_vf: (0.0, 0.0),
            sum_jvf: [0.0; P],
            spow,
            isa,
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
                for (m, v) in self.lane_masks.iter_mut().zip(lane_masks(side, e)) {
                    *m = v;
                }
            }
            None if self.weighted => {
                self.excluded.fill(false);
                self.weighted = false;
                self.count = n;
                for (m, v) in self
                    .lane_masks
                    .iter_mut()
                    .zip(lane_masks(side, &self.excluded))
                {
                    *m = v;
                }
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
        // the moments, and the lane-packed copies
        let m = if self.order == 3 {
            self.moments::<3>(fm)
        } else {
            self.moments::<4>(fm)
        };
        let (q, jm, sff) = (&m.q, &m.j, m.sff);
        let mut hm = [[0.0f64; P]; P];
        let (mut sj, mut sjf) = ([0.0f64; P], [0.0f64; P]);
        for (k1, &(a1, b1)) in self.exps.iter().enumerate() {
            let (a1, b1) = (a1 as usize, b1 as usize);
            for c in 0..2 {
                sj[TERMS * c + k1] = jm[c][a1][b1];
                sjf[TERMS * c + k1] = jm[2 + c][a1][b1];
            }
            for (k2, &(a2, b2)) in self.exps.iter().enumerate() {
                let (m, n) = (a1 + a2 as usize, b1 + b2 as usize);
                // blocks (u, u) f_x², (v, u) f_x f_y, (v, v) f_y²; the lower triangle
                if k2 <= k1 {
                    hm[k1][k2] = q[0][m][n];
                    hm[TERMS + k1][TERMS + k2] = q[2][m][n];
                }
                hm[TERMS + k1][k2] = q[1][m][n];
            }
        }
        let (ex, ey) = (q[0][0][0], q[2][0][0]);
        let sjv: [f64; P] = std::array::from_fn(|k| {
            let (a, b) = self.exps.get(k % TERMS).map_or((0, 0), |&(a, b)| (a, b));
            if k % TERMS < nt {
                jm[4 + k / TERMS][a as usize][b as usize]
            } else {
                0.0
            }
        });
        let (sv, sv2) = (m.sv, m.sv2);
        (self.sum_vf, self.sum_jvf) = ((sv, sv2), sjv);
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

    /// The moments of the loaded subset at degree `N` (module docs), summed row by row: turns
    /// `f` into `f̃ = f − f_m` at the pixels of weight 1 and fills the lane-packed copies (0 at
    /// pixels of weight 0). (Exclusive ranges: the inclusive ones' loops are not unrolled.)
    #[inline(always)]
    fn moments<const N: usize>(&mut self, fm: f64) -> Moments {
        const { assert!(N <= MAX_ORDER as usize) };
        let (h, side) = (self.half as f64, 2 * self.half + 1);
        let mut out = Moments {
            q: [[[0.0; MOMENTS]; MOMENTS]; 3],
            j: [[[0.0; MAX_ORDER as usize + 1]; MAX_ORDER as usize + 1]; 6],
            sff: 0.0,
            sv: 0.0,
            sv2: 0.0,
        };
        assert!(
            self.spow.len() == side * MOMENTS
                && self.f.len() == side * side
                && self.fx.len() == self.f.len()
                && self.fy.len() == self.f.len()
                && self.excluded.len() == self.f.len()
                && self.vf.len() == side * self.lanes
                && self.vfx.len() == self.vf.len()
                && self.vfy.len() == self.vf.len()
        );
        for j in 0..side {
            let mut rq = [[0.0f64; MOMENTS]; 3];
            let mut rj = [[0.0f64; MAX_ORDER as usize + 1]; 6];
            let (row, lanes) = (j * side, j * self.lanes);
            for i in 0..side {
                let k = row + i;
                if self.excluded[k] {
                    (self.vf[lanes + i], self.vfx[lanes + i], self.vfy[lanes + i]) =
                        (0.0, 0.0, 0.0);
                    continue;
                }
                self.f[k] -= fm;
                let (f, a, b) = (self.f[k], self.fx[k], self.fy[k]);
                let phi = f as f32;
                self.vf[lanes + i] = phi;
                self.vfx[lanes + i] = a as f32;
                self.vfy[lanes + i] = b as f32;
                let phi = f64::from(phi);
                out.sff += f * f;
                out.sv += phi;
                out.sv2 += phi * phi;
                let sp = &self.spow[i * MOMENTS..(i + 1) * MOMENTS];
                for (r, w) in rq.iter_mut().zip([a * a, a * b, b * b]) {
                    for m in 0..2 * N + 1 {
                        r[m] += w * sp[m];
                    }
                }
                for (r, w) in rj.iter_mut().zip([a, b, a * f, b * f, a * phi, b * phi]) {
                    for m in 0..N + 1 {
                        r[m] += w * sp[m];
                    }
                }
            }
            let t = (j as f64 - h) / h;
            let mut tp = [1.0f64; MOMENTS];
            for n in 1..MOMENTS {
                tp[n] = tp[n - 1] * t;
            }
            for (acc, r) in out.q.iter_mut().zip(&rq) {
                for m in 0..2 * N + 1 {
                    for n in 0..2 * N + 1 - m {
                        acc[m][n] += r[m] * tp[n];
                    }
                }
            }
            for (acc, r) in out.j.iter_mut().zip(&rj) {
                for m in 0..N + 1 {
                    for n in 0..N + 1 - m {
                        acc[m][n] += r[m] * tp[n];
                    }
                }
            }
        }
        out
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
    use crate::correlate::testing::Frames;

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
