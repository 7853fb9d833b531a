//! The reference subset of a point for higher-order IC-GN ([`SubsetN`], shape orders 3 and 4):
//! its pixels' weights, the lane-packed `f̃`, `f_x`, `f_y`, the monomials' moments and the
//! Cholesky factor of the Gauss–Newton matrix built from them, loaded once per point. The
//! solver is [`crate::correlate::icgn::polynomial`], its vector pass
//! [`crate::correlate::simd::polynomial`].

use crate::correlate::subset::{cholesky, cholesky_solve, textured, Loaded, Reference};
use crate::field::Status;
use crate::simd::{Isa, BLOCK};

/// The largest degree.
pub const MAX_ORDER: u8 = 4;

/// Monomials per component at [`MAX_ORDER`].
pub(crate) const TERMS: usize = 15;

/// Parameters held (both components at [`MAX_ORDER`]).
pub const P: usize = 2 * TERMS;

/// Monomials of total degree ≤ `order`, by degree and then falling power of s:
/// `1, s, t, s², st, t², s³, …` (the first six are the second order's `q` up to the ½).
pub(crate) fn exponents(order: u8) -> Vec<(u32, u32)> {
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
    pub(crate) mono: Vec<f64>,
    /// Per-pixel exclusion (row-major; true: weight 0), all false unless `weighted`.
    pub(crate) excluded: Vec<bool>,
    /// Whether any pixel has weight 0.
    pub(crate) weighted: bool,
    /// Pixels of weight 1, as `f64`.
    pub(crate) count: f64,
    pub(crate) f: Vec<f64>,
    pub(crate) fx: Vec<f64>,
    pub(crate) fy: Vec<f64>,
    pub(crate) fm: f64,
    pub(crate) df: f64,
    pub(crate) sum_j: [f64; P],
    pub(crate) sum_jf: [f64; P],
    pub(crate) chol: Box<[[f64; P]; P]>,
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
    pub(crate) spow: Vec<f64>,
    /// The instruction set of the vector pass ([`crate::simd`]).
    pub isa: Isa,
}

/// Powers `sᵐ`, `m = 0..=2·MAX_ORDER`, kept per column for the moments.
pub(crate) const MOMENTS: usize = 2 * MAX_ORDER as usize + 1;

/// The 16-lane masks of a subset of `side` px whose pixels of weight 0 are `excluded`
/// (row-major): bit `l` of chunk `c` of row `j` set when column `16c + l` is inside the row and
/// of weight 1.
pub(crate) fn lane_masks(side: usize, excluded: &[bool]) -> impl Iterator<Item = u16> + '_ {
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
pub(crate) struct Moments {
    pub(crate) q: [[[f64; MOMENTS]; MOMENTS]; 3],
    pub(crate) j: [[[f64; MAX_ORDER as usize + 1]; MAX_ORDER as usize + 1]; 6],
    pub(crate) sff: f64,
    pub(crate) sv: f64,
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

    pub(crate) fn terms(&self) -> usize {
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
    pub(crate) fn moments<const N: usize>(&mut self, fm: f64) -> Moments {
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
}
