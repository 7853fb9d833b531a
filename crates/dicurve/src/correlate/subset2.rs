//! The reference subset of a point for second-order IC-GN ([`Subset2`]): its pixels' weights,
//! the lane-packed `f̃`, `f_x`, `f_y` and the moments the Gauss–Newton matrix is built from,
//! filled by the vector load of this file (`f32` lanes, the same bits on every instruction
//! set); the pass's sums ([`Sums2`]) and the range the warped pixels must stay in
//! ([`warp_range`]). The solver is [`crate::correlate::icgn::second_order`], its vector pass
//! [`crate::correlate::simd::second_order`].

use crate::correlate::subset::{
    cholesky, cholesky_solve, full_lane_masks, reference_row, set_weights, textured, Loaded,
    Reference, Weights,
};
use crate::correlate::sums::Sums;
use crate::field::Status;
use crate::image::interp::BSpline;
use crate::simd::{reduce, vector_bits, Isa, Lanes, BLOCK};

/// Warp parameters of the second-order shape function.
pub(crate) const P: usize = 12;

/// The reference subset of one point for second-order IC-GN (scratch reused between points).
#[derive(Clone, Debug)]
pub struct Subset2 {
    /// Half the subset side `h` (the side is `2h + 1` px).
    pub half: usize,
    pub(crate) cx: usize,
    pub(crate) cy: usize,
    /// Pixels with weight 1 (all `(2h + 1)²` unless some are excluded), as `f64`.
    pub count: f64,
    /// Per-pixel weights (1 or 0, row-major).
    pub(crate) w: Vec<f64>,
    /// Whether any weight is 0.
    pub weighted: bool,
    /// Per subset row, one 16-lane mask per chunk of 16 columns: the pixels of weight 1
    /// ([`crate::correlate::subset::Weights`]).
    pub(crate) lane_masks: Vec<u16>,
    /// `f̃ = f − f_m`, `f_x`, `f_y` row-major over the subset (0 where the weight is 0), and the
    /// mean `f_m` of the pixels of weight 1.
    pub(crate) f: Vec<f64>,
    pub(crate) fx: Vec<f64>,
    pub(crate) fy: Vec<f64>,
    pub(crate) fm: f64,
    pub(crate) df: f64,
    pub(crate) sum_j: [f64; P],
    pub(crate) sum_jf: [f64; P],
    pub(crate) chol: [[f64; P]; P],
    /// `Σ f_x²` and `Σ f_y²`.
    pub(crate) energy: (f64, f64),
    /// Lane-packed `f32` copies of `f̃`, `f_x`, `f_y` for the vector pass
    /// ([`crate::correlate::simd::second_order`]), each subset row padded with zeros to `lanes` (a multiple of 16).
    pub(crate) lanes: usize,
    pub(crate) vf: Vec<f32>,
    pub(crate) vfx: Vec<f32>,
    pub(crate) vfy: Vec<f32>,
    /// Keep the `f64` copies `f̃`, `f_x`, `f_y` (for the scalar passes of the other kernels;
    /// the cubic vector pass reads only the lanes). Default true.
    pub f64_copies: bool,
    /// The instruction set of the IC-GN pass ([`crate::simd`]).
    pub isa: Isa,
}

/// The sums of one pass over the subset for a warp, with `g' = g − f_m` (as in
/// [`crate::correlate::icgn::first_order::Sums`]): `Σ g'`, `Σ g'²`, `Σ f̃ g'` and `Σ J g'` for
/// the 12 rows `J = (f_x q, f_y q)`.
pub type Sums2 = Sums<P>;

#[inline(always)]
pub(crate) fn q_terms(dx: f64, dy: f64) -> [f64; 6] {
    [1.0, dx, dy, 0.5 * dx * dx, dx * dy, 0.5 * dy * dy]
}

impl Subset2 {
    /// Scratch for subsets of side `2·half + 1`, on the fastest instruction set of this CPU
    /// ([`Isa::best`]).
    pub fn new(half: usize) -> Self {
        Self::with_isa(half, Isa::best())
    }

    /// [`Subset2::new`] on the instruction set `isa`.
    ///
    /// # Panics
    /// When this CPU does not run `isa` ([`Isa::is_available`]).
    pub fn with_isa(half: usize, isa: Isa) -> Self {
        assert!(isa.is_available(), "{isa} kernel on a CPU without it");
        let side = 2 * half + 1;
        let n = side * side;
        let lanes = side.div_ceil(16) * 16;
        Subset2 {
            half,
            cx: 0,
            cy: 0,
            count: n as f64,
            w: vec![1.0; n],
            weighted: false,
            lane_masks: full_lane_masks(side),
            f: vec![0.0; n],
            fx: vec![0.0; n],
            fy: vec![0.0; n],
            fm: 0.0,
            df: 0.0,
            sum_j: [0.0; P],
            sum_jf: [0.0; P],
            chol: [[0.0; P]; P],
            energy: (0.0, 0.0),
            lanes,
            vf: vec![0.0; side * lanes],
            vfx: vec![0.0; side * lanes],
            vfy: vec![0.0; side * lanes],
            f64_copies: true,
            isa,
        }
    }

    /// Loads the subset at (cx, cy), which must lie `half` px inside the image, with every pixel
    /// of weight 1; the texture rules are those of
    /// [`crate::correlate::subset::Subset::load`] (`min(Σf_x², Σf_y²)/N` against
    /// `min_texture`, a non-zero `Δf`, a positive definite Hessian). `H`, `Σ J` and `Σ J f̃` are
    /// assembled from the subset's [`Moments2`] (the vector load
    /// [`load`], the same bits on every CPU).
    pub fn load(&mut self, r: &Reference, cx: usize, cy: usize, min_texture: f64) -> Loaded {
        self.load_weighted(r, cx, cy, min_texture, None)
    }

    /// [`Subset2::load`] with the pixels where `excluded` (row-major over the subset, `(2h + 1)²`
    /// entries) is true given weight 0, as the first order's
    /// [`crate::correlate::subset::Subset::load_weighted`]: every sum runs over the pixels of
    /// weight 1 (`N` in `f_m` and the pass is their count), the texture is judged per pixel of
    /// the whole square, and fewer than 13 pixels of weight 1 (the 12 parameters and one) are
    /// `no-texture`. `None` keeps them all.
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
        self.cx = cx;
        self.cy = cy;
        let side = 2 * h + 1;
        let n = (side * side) as f64;
        set_weights(
            side,
            excluded,
            Weights {
                weighted: &mut self.weighted,
                count: &mut self.count,
                w: &mut self.w,
                lane_masks: &mut self.lane_masks,
            },
        );
        if !(self.count > P as f64) {
            return Err(Status::NoTexture);
        }
        let (m, fm) = self.isa.run(LoadKernel(self, r));
        // raw f to f̃ = f − f_m, in the lanes and (if kept) the f64 copy; pixels of weight 0
        // stay 0
        for j in 0..side {
            let lanes = &mut self.vf[j * self.lanes..j * self.lanes + side];
            let w = &self.w[j * side..(j + 1) * side];
            if self.f64_copies {
                let row = self.f[j * side..(j + 1) * side].iter_mut().zip(lanes);
                for ((v, d), &w) in row.zip(w) {
                    if w == 0.0 {
                        (*v, *d) = (0.0, 0.0);
                        continue;
                    }
                    *v -= fm;
                    *d = *v as f32;
                }
            } else {
                for (d, &w) in lanes.iter_mut().zip(w) {
                    if w != 0.0 {
                        *d = (f64::from(*d) - fm) as f32;
                    }
                }
            }
        }
        let Moments2 { q: mq, j: mj, sff } = m;
        // q_t = c_t dx^m_t dy^n_t
        const C: [f64; 6] = [1.0, 1.0, 1.0, 0.5, 1.0, 0.5];
        const E: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];
        let mut hm = [[0.0f64; P]; P];
        for (r1, row) in hm.iter_mut().enumerate() {
            for (c1, e) in row.iter_mut().enumerate().take(r1 + 1) {
                // blocks: (x, x) f_x², (y, x) f_x f_y, (y, y) f_y²
                let w = (r1 >= 6) as usize + (c1 >= 6) as usize;
                let (t, u) = (r1 % 6, c1 % 6);
                *e = C[t] * C[u] * mq[w][E[t].0 + E[u].0][E[t].1 + E[u].1];
            }
        }
        let sj: [f64; P] = std::array::from_fn(|k| C[k % 6] * mj[k / 6][E[k % 6].0][E[k % 6].1]);
        let sjf: [f64; P] =
            std::array::from_fn(|k| C[k % 6] * mj[2 + k / 6][E[k % 6].0][E[k % 6].1]);
        let (ex, ey) = (mq[0][0][0], mq[2][0][0]);
        self.energy = (ex, ey);
        self.df = textured(self.energy, n, min_texture, sff)?;
        self.fm = fm;
        self.sum_j = sj;
        self.sum_jf = sjf;
        self.chol = cholesky(&hm).ok_or(Status::NoTexture)?;
        Ok(())
    }
}

impl Subset2 {
    /// `((H⁻¹)_uu, (H⁻¹)_vv)` of the loaded subset (as [`crate::correlate::uncertainty::inverse_diagonal`]).
    pub(crate) fn inverse_diagonal(&self) -> (f64, f64) {
        let mut e = [0.0f64; P];
        e[0] = 1.0;
        let u = cholesky_solve(&self.chol, &e)[0];
        e = [0.0; P];
        e[6] = 1.0;
        (u, cholesky_solve(&self.chol, &e)[6])
    }
}

/// [`crate::correlate::simd::second_order::load`] as a [`crate::simd::WithLanes`] kernel.
pub(crate) struct LoadKernel<'a, 'r>(pub(crate) &'a mut Subset2, pub(crate) &'a Reference<'r>);

impl crate::simd::WithLanes for LoadKernel<'_, '_> {
    type Output = (Moments2, f64);
    #[inline(always)]
    fn run<L: crate::simd::Lanes>(self, l: L) -> (Moments2, f64) {
        let copies = self.0.f64_copies;
        load(l, self.0, self.1, copies)
    }
}

impl Subset2 {
    /// The moments in `f64` in the order of the definition (rows, then columns) from the `f64`
    /// copies, the reference of the vector load in the tests.
    #[cfg(test)]
    pub(crate) fn moments_by_rows(&self) -> Moments2 {
        let h = self.half as f64;
        let side = 2 * self.half + 1;
        let mut mq = [[[0.0f64; 5]; 5]; 3];
        let mut mj = [[[0.0f64; 3]; 3]; 4];
        let mut sff = 0.0;
        for j in 0..side {
            let dy = j as f64 - h;
            let mut rq = [[0.0f64; 5]; 3];
            let mut rj = [[0.0f64; 3]; 4];
            for i in 0..side {
                let dx = i as f64 - h;
                let k = j * side + i;
                let (f, a, b) = (self.f[k], self.fx[k], self.fy[k]);
                sff += f * f;
                let x = [1.0, dx, dx * dx, dx * dx * dx, dx * dx * dx * dx];
                for (r, w) in rq.iter_mut().zip([a * a, a * b, b * b]) {
                    for m in 0..5 {
                        r[m] += w * x[m];
                    }
                }
                for (r, w) in rj.iter_mut().zip([a, b, a * f, b * f]) {
                    for m in 0..3 {
                        r[m] += w * x[m];
                    }
                }
            }
            let y = [1.0, dy, dy * dy, dy * dy * dy, dy * dy * dy * dy];
            for (acc, r) in mq.iter_mut().zip(&rq) {
                for m in 0..5 {
                    for n in 0..5 - m {
                        acc[m][n] += r[m] * y[n];
                    }
                }
            }
            for (acc, r) in mj.iter_mut().zip(&rj) {
                for m in 0..3 {
                    for n in 0..3 - m {
                        acc[m][n] += r[m] * y[n];
                    }
                }
            }
        }
        Moments2 { q: mq, j: mj, sff }
    }
}

/// Monomial moments of a subset, `Σ w dxᵐ dyⁿ`: every entry of `H`, `Σ J` and `Σ J f̃` is one
/// (times the constants of `q`). `q[w][m][n]` for `w ∈ {f_x², f_x f_y, f_y²}` and `m + n <= 4`,
/// `j[w][m][n]` for `w ∈ {f_x, f_y, f_x f̃, f_y f̃}` and `m + n <= 2` (other entries 0), and
/// `Σ f̃²`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments2 {
    /// `Σ w dxᵐ dyⁿ` for `w ∈ {f_x², f_x f_y, f_y²}`, `m + n <= 4`.
    pub q: [[[f64; 5]; 5]; 3],
    /// `Σ w dxᵐ dyⁿ` for `w ∈ {f_x, f_y, f_x f̃, f_y f̃}`, `m + n <= 2`.
    pub j: [[[f64; 3]; 3]; 4],
    /// `Σ f̃²`.
    pub sff: f64,
}

/// Pixel centres `[0.99, w − 1.99] x [0.99, h − 1.99]`: the valid interpolation range less the
/// outermost pixel (its interpolant depends on the mirror boundary), with 0.01 px of slack.
pub(crate) fn warp_range(g: &BSpline) -> (f64, f64, f64) {
    (0.99, g.width() as f64 - 1.99, g.height() as f64 - 1.99)
}

/// The vector load of a second-order subset (the counterpart of the first-order
/// [`crate::correlate::subset::load`]): fills the lane-packed `f32` arrays with raw
/// `f`, `f_x`, `f_y` (the caller turns `f` into `f̃` once `f_m` is known) and, if
/// `f64_copies`, the `f64` copies (raw `f`), and returns the [`Moments2`] of the subset and
/// its mean `f_m`. Columns
/// sum in `f32`, one vector of columns over all rows at a time with the row weights `dy⁰..⁴`
/// (29 running sums), then the column weights `dx⁰..⁴` once per column; the 16 columns of a
/// block are added by [`crate::simd::reduce`], so every instruction set gives the same bits. `f`
/// enters the sums as `f − f_c` (`f_c` the centre pixel), which keeps `Σ f̃²` and `Σ J f̃` free
/// of cancellation.
///
/// # Panics
/// When the subset does not lie inside the frame.
#[inline(always)]
pub fn load<L: Lanes>(
    l: L,
    s: &mut Subset2,
    r: &Reference<'_>,
    f64_copies: bool,
) -> (Moments2, f64) {
    let h = s.half;
    let side = 2 * h + 1;
    assert!(s.cx >= h && s.cy >= h && s.cx + h < r.width && s.cy + h < r.height);
    assert!(r.f.len() >= r.width * r.height && r.fx.len() == r.f.len() && r.fy.len() == r.f.len());
    assert!(s.f.len() == side * side && s.fx.len() == s.f.len() && s.fy.len() == s.f.len());
    assert!(s.vf.len() == side * s.lanes && s.vfx.len() == s.vf.len() && s.vfy.len() == s.vf.len());
    let iota = l.iota();
    let fc = r.f[s.cy * r.width + s.cx];
    let fcv = l.splat(fc);
    // totals per column of a block: Σf', Σf'², q[w][m][n] (m + n <= 4: 15 per w), j[t][m][n]
    // (m + n <= 2: 6 per t)
    const T: usize = 2 + 3 * 15 + 4 * 6;
    let mut tot = [l.zero_block(); T];
    let per_block = BLOCK / L::W;
    let blocks = side.div_ceil(BLOCK);
    for b in 0..blocks {
        for v in 0..per_block {
            let k0 = b * BLOCK + v * L::W;
            if k0 >= side {
                break;
            }
            let n = (side - k0).min(L::W);
            // Σf', Σf'², Q[w][dy⁰..⁴] (15), [a, b, a f', b f'] x dy⁰..² (12)
            let mut acc = [l.splat(0.0); 29];
            for j in 0..side {
                let dy = j as f32 - h as f32;
                let y = [dy, dy * dy, dy * dy * dy, dy * dy * dy * dy].map(|p| l.splat(p));
                let row = (s.cy + j - h) * r.width + s.cx - h + k0;
                // SAFETY: pixels row .. row + n lie on this subset row (asserted inside the frame).
                let (f, a, bb) = unsafe { reference_row(l, r, row, n) };
                // the pixels of weight 1 (lanes past the row's end loaded 0 and are not in it)
                let mask = l.mask(vector_bits::<L>(s.lane_masks[j * blocks + b], v));
                let (f, a, bb) = (l.keep(mask, f), l.keep(mask, a), l.keep(mask, bb));
                let o = j * s.lanes + k0;
                // SAFETY: rows are padded to `lanes` (a multiple of 16), so o .. o + W is inside.
                unsafe {
                    l.store(s.vf.as_mut_ptr().add(o), f);
                    l.store(s.vfx.as_mut_ptr().add(o), a);
                    l.store(s.vfy.as_mut_ptr().add(o), bb);
                }
                if f64_copies {
                    let o64 = j * side + k0;
                    // raw f, and the gradients (0 at pixels of weight 0)
                    for i in 0..n {
                        s.f[o64 + i] = f64::from(r.f[row + i]);
                        s.fx[o64 + i] = f64::from(s.vfx[o + i]);
                        s.fy[o64 + i] = f64::from(s.vfy[o + i]);
                    }
                }
                let fp = l.keep(mask, l.sub(f, fcv));
                acc[0] = l.add(acc[0], fp);
                acc[1] = l.fma(fp, fp, acc[1]);
                let qs = [l.mul(a, a), l.mul(a, bb), l.mul(bb, bb)];
                for (qi, q) in qs.into_iter().enumerate() {
                    let k = 2 + 5 * qi;
                    acc[k] = l.add(acc[k], q);
                    for (p, &yp) in y.iter().enumerate() {
                        acc[k + 1 + p] = l.fma(q, yp, acc[k + 1 + p]);
                    }
                }
                let ts = [a, bb, l.mul(a, fp), l.mul(bb, fp)];
                for (ti, t) in ts.into_iter().enumerate() {
                    let k = 17 + 3 * ti;
                    acc[k] = l.add(acc[k], t);
                    acc[k + 1] = l.fma(t, y[0], acc[k + 1]);
                    acc[k + 2] = l.fma(t, y[1], acc[k + 2]);
                }
            }
            let dx1 = l.add(iota, l.splat(k0 as f32 - h as f32));
            let dx2 = l.mul(dx1, dx1);
            let x = [dx1, dx2, l.mul(dx2, dx1), l.mul(dx2, dx2)];
            let mut t = [l.splat(0.0); T];
            t[0] = acc[0];
            t[1] = acc[1];
            let mut k = 2;
            for qi in 0..3 {
                for m in 0..5 {
                    for nn in 0..5 - m {
                        let c = acc[2 + 5 * qi + nn];
                        t[k] = if m == 0 { c } else { l.mul(x[m - 1], c) };
                        k += 1;
                    }
                }
            }
            for ti in 0..4 {
                for m in 0..3 {
                    for nn in 0..3 - m {
                        let c = acc[17 + 3 * ti + nn];
                        t[k] = if m == 0 { c } else { l.mul(x[m - 1], c) };
                        k += 1;
                    }
                }
            }
            for (tk, t) in tot.iter_mut().zip(t) {
                tk.as_mut()[v] = l.add(tk.as_ref()[v], t);
            }
        }
    }
    let mut sums = [0.0f64; T];
    for (r, b) in sums.iter_mut().zip(&tot) {
        *r = reduce(l, b);
    }
    // back from f' = f − f_c to f̃ = f − f_m: with d = Σf'/N, Σf̃² = Σf'² − N d² and
    // Σ J f̃ = Σ J f' − d Σ J
    let count = s.count;
    let d = sums[0] / count;
    let mut out = Moments2 {
        sff: sums[1] - count * d * d,
        ..Moments2::default()
    };
    let mut next = sums[2..].iter().copied();
    for q in out.q.iter_mut() {
        for (m, row) in q.iter_mut().enumerate() {
            for e in row.iter_mut().take(5 - m) {
                *e = next.next().expect("T sums");
            }
        }
    }
    for jt in out.j.iter_mut() {
        for (m, row) in jt.iter_mut().enumerate() {
            for e in row.iter_mut().take(3 - m) {
                *e = next.next().expect("T sums");
            }
        }
    }
    // (entries with m + n > 2 are 0 in both)
    let (g, gf) = out.j.split_at_mut(2);
    for (jf, j) in gf.iter_mut().zip(g.iter()) {
        for (rf, r) in jf.iter_mut().zip(j) {
            for (e, g) in rf.iter_mut().zip(r) {
                *e -= d * g;
            }
        }
    }
    (out, f64::from(fc) + d)
}
