//! The reference subset of one grid point, precomputed once for IC-GN.
//!
//! For a square subset of side `2h + 1` centred on pixel (cx, cy), with offsets `(dx, dy)` and
//! reference intensities `f`: the mean `f_m`, the norm of the zero-mean values `f̃ = f − f_m`,
//! `Δf = √Σ f̃²`, the steepest-descent rows `J = ∇f · ∂W/∂p = (f_x, f_x dx, f_x dy, f_y, f_y dx,
//! f_y dy)` for the first-order warp `p = (u, u_x, u_y, v, v_x, v_y)`, the Gauss–Newton Hessian
//! `H = Σ J Jᵀ` (factorised once by Cholesky), `Σ J` and `Σ J f̃`. `∇f` is the gradient of the
//! reference's B-spline interpolant at the pixel centres.
//!
//! Texture is judged here, before any solving: the subset is rejected when
//! `min(Σ f_x², Σ f_y²) / N` is below the texture threshold (plain or one-directional texture)
//! or when `H` is not safely positive definite.
//!
//! A subset is a set of weighted pixels: pixels excluded by the caller (saturated in either
//! frame, outside the mask, in a plain region) get weight 0, and every sum above, `N` included
//! (then the count of the remaining pixels), runs over the others only. The lane-packed copies
//! hold zeros there and the per-chunk lane masks leave them out of the vector pass.

use crate::field::Status;
use crate::simd::{reduce, vector_bits, Isa, Lanes, WithLanes, BLOCK};

/// What loading a subset tells: `Err` with the status that forbids solving it (no texture).
pub type Loaded = Result<(), Status>;

/// The texture rules of an unweighted subset of `n` pixels (second and higher orders):
/// `min(Σf_x², Σf_y²)/N` at least `min_texture` and a non-zero `Δf = √Σf̃²`, which it returns;
/// `no-texture` otherwise.
pub(crate) fn textured(
    energy: (f64, f64),
    n: f64,
    min_texture: f64,
    sff: f64,
) -> Result<f64, Status> {
    let df = sff.max(0.0).sqrt();
    if energy.0.min(energy.1) / n < min_texture || !(df > 1e-9) {
        return Err(Status::NoTexture);
    }
    Ok(df)
}

/// Gradient images and intensities of the reference frame.
#[derive(Clone, Copy)]
pub struct Reference<'a> {
    /// Frame width (px).
    pub width: usize,
    /// Frame height (px).
    pub height: usize,
    /// Intensities, row-major.
    pub f: &'a [f32],
    /// `∂f/∂x` of the frame's interpolant at the pixel centres, row-major.
    pub fx: &'a [f32],
    /// `∂f/∂y` at the pixel centres, row-major.
    pub fy: &'a [f32],
}

/// Raw sums over a subset: `Σ f`, `Σ f²`, the gradient moments `Σ q dxᵐ dyⁿ` for
/// `q ∈ {f_x², f_x f_y, f_y²}` and `(m, n)` in `(0,0), (1,0), (0,1), (2,0), (1,1), (0,2)`, `Σ J`
/// and `Σ J f`, with `J = (f_x, f_x dx, f_x dy, f_y, f_y dx, f_y dy)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    /// `Σ f`.
    pub sf: f64,
    /// `Σ f²`.
    pub sff: f64,
    /// `Σ q dxᵐ dyⁿ`: `m[q][k]` for `q` in `f_x², f_x f_y, f_y²` and `k` the `(m, n)` above.
    pub m: [[f64; 6]; 3],
    /// `Σ J`.
    pub sj: [f64; 6],
    /// `Σ J f`.
    pub sjf: [f64; 6],
}

/// A reference subset with everything IC-GN needs (scratch reused between points).
#[derive(Clone, Debug)]
pub struct Subset {
    /// Half the subset side `h` (the side is `2h + 1` px).
    pub half: usize,
    /// Pixels of the square (`(2h + 1)²`).
    pub n: usize,
    /// Pixels with weight 1 (all `n` unless some are excluded), as `f64`.
    pub count: f64,
    /// Per-pixel weights (1 or 0, row-major).
    pub w: Vec<f64>,
    /// Whether any weight is 0.
    pub weighted: bool,
    /// Per subset row, one 16-lane mask per chunk of 16 columns: the pixels of the chunk with
    /// weight 1 ([`crate::correlate::simd::first_order`]).
    pub lane_masks: Vec<u16>,
    /// Centre pixel of the loaded subset, x.
    pub cx: usize,
    /// Centre pixel of the loaded subset, y.
    pub cy: usize,
    /// `f` (raw intensities) row-major over the subset.
    pub f0: Vec<f64>,
    /// The mean `f_m` of the pixels of weight 1.
    pub fm: f64,
    /// `f_x` row-major over the subset (0 where the weight is 0).
    pub fx: Vec<f64>,
    /// `f_y` row-major over the subset (0 where the weight is 0).
    pub fy: Vec<f64>,

    /// `Δf = √Σ f̃²`.
    pub df: f64,
    /// `Σ J`.
    pub sum_j: [f64; 6],
    /// `Σ J f̃`.
    pub sum_jf: [f64; 6],
    /// Lower Cholesky factor of `H` (reciprocal diagonal, as `cholesky` stores it).
    pub chol: [[f64; 6]; 6],
    /// `Σ f_x²` and `Σ f_y²`.
    pub energy: (f64, f64),
    /// Entries per subset row of the lane-packed `f32` copies for the vector pass
    /// ([`crate::correlate::simd::first_order`]): the row padded with zeros to a multiple of 16.
    pub lanes: usize,
    /// Lane-packed `f̃ = f − f_m` (0 where the weight is 0).
    pub vf: Vec<f32>,
    /// Lane-packed `f_x`.
    pub vfx: Vec<f32>,
    /// Lane-packed `f_y`.
    pub vfy: Vec<f32>,
    /// The instruction set of the load and the IC-GN pass ([`crate::simd`]).
    pub isa: Isa,
    /// Whether the load fills the `f64` copies `f0`, `fx`, `fy` (the scalar passes of the
    /// quintic and bilinear kernels read them; the cubic vector pass does not). Default true.
    pub f64_copies: bool,
}

impl Subset {
    /// Scratch for subsets of side `2·half + 1`, every pixel of weight 1, on the fastest
    /// instruction set of this CPU ([`Isa::best`]).
    pub fn new(half: usize) -> Self {
        Self::with_isa(half, Isa::best())
    }

    /// [`Subset::new`] on the instruction set `isa`.
    ///
    /// # Panics
    /// When this CPU does not run `isa` ([`Isa::is_available`]).
    pub fn with_isa(half: usize, isa: Isa) -> Self {
        assert!(isa.is_available(), "{isa} kernel on a CPU without it");
        let side = 2 * half + 1;
        let n = side * side;
        let lanes = side.div_ceil(16) * 16;
        Subset {
            half,
            n,
            count: n as f64,
            w: vec![1.0; n],
            weighted: false,
            lane_masks: full_lane_masks(side),
            cx: 0,
            cy: 0,
            f0: vec![0.0; n],
            fm: 0.0,
            fx: vec![0.0; n],
            fy: vec![0.0; n],

            df: 0.0,
            sum_j: [0.0; 6],
            sum_jf: [0.0; 6],
            chol: [[0.0; 6]; 6],
            energy: (0.0, 0.0),
            lanes,
            vf: vec![0.0; side * lanes],
            vfx: vec![0.0; side * lanes],
            vfy: vec![0.0; side * lanes],
            isa,
            f64_copies: true,
        }
    }

    /// The moments of the subset at (`cx`, `cy`) in `f64`, filling `f0`, `fx`, `fy`; with
    /// `WEIGHTED`, pixels of weight 0 add nothing and get `f_x = f_y = 0` (the reference of the
    /// vector load in tests).
    #[cfg(test)]
    pub(super) fn moments<const WEIGHTED: bool>(&mut self, r: &Reference) -> Moments {
        let (h, cx, cy) = (self.half, self.cx, self.cy);
        let side = 2 * h + 1;
        let (mut sf, mut sff) = (0.0, 0.0);
        // moments [aa, ab, bb] x [(0,0), (1,0), (0,1), (2,0), (1,1), (0,2)]
        let mut m = [[0.0f64; 6]; 3];
        // Σ J and Σ J f as [a, a dx, a dy, b, b dx, b dy]
        let mut sj = [0.0f64; 6];
        let mut sjf = [0.0f64; 6];
        for j in 0..side {
            let dy = j as f64 - h as f64;
            let row = (cy + j - h) * r.width + cx - h;
            let (fr, gxr, gyr) = (
                &r.f[row..row + side],
                &r.fx[row..row + side],
                &r.fy[row..row + side],
            );
            let o = j * side;
            let (dst_f, dst_x, dst_y) = (
                &mut self.f0[o..o + side],
                &mut self.fx[o..o + side],
                &mut self.fy[o..o + side],
            );
            let mut q = [[0.0f64; 3]; 3]; // [aa, ab, bb] x [1, dx, dx²]
            let mut t = [0.0f64; 8]; // Σ a, a dx, b, b dx, a f, a f dx, b f, b f dx
            let wr = &self.w[o..o + side];
            for i in 0..side {
                let dx = i as f64 - h as f64;
                let f = f64::from(fr[i]);
                let (mut a, mut b) = (f64::from(gxr[i]), f64::from(gyr[i]));
                let wt = if WEIGHTED { wr[i] } else { 1.0 };
                if WEIGHTED {
                    a *= wt;
                    b *= wt;
                }
                dst_f[i] = f;
                dst_x[i] = a;
                dst_y[i] = b;

                sf += wt * f;
                sff += wt * f * f;
                let (aa, ab, bb) = (a * a, a * b, b * b);
                let dx2 = dx * dx;
                q[0][0] += aa;
                q[0][1] += aa * dx;
                q[0][2] += aa * dx2;
                q[1][0] += ab;
                q[1][1] += ab * dx;
                q[1][2] += ab * dx2;
                q[2][0] += bb;
                q[2][1] += bb * dx;
                q[2][2] += bb * dx2;
                let (af, bf) = (a * f, b * f);
                t[0] += a;
                t[1] += a * dx;
                t[2] += b;
                t[3] += b * dx;
                t[4] += af;
                t[5] += af * dx;
                t[6] += bf;
                t[7] += bf * dx;
            }
            for (mq, qq) in m.iter_mut().zip(q.iter()) {
                mq[0] += qq[0];
                mq[1] += qq[1];
                mq[2] += dy * qq[0];
                mq[3] += qq[2];
                mq[4] += dy * qq[1];
                mq[5] += dy * dy * qq[0];
            }
            sj[0] += t[0];
            sj[1] += t[1];
            sj[2] += dy * t[0];
            sj[3] += t[2];
            sj[4] += t[3];
            sj[5] += dy * t[2];
            sjf[0] += t[4];
            sjf[1] += t[5];
            sjf[2] += dy * t[4];
            sjf[3] += t[6];
            sjf[4] += t[7];
            sjf[5] += dy * t[6];
        }
        Moments {
            sf,
            sff,
            m,
            sj,
            sjf,
        }
    }

    /// Loads the subset at (cx, cy), which must lie `half` px inside the image, with every pixel
    /// of weight 1. Returns the status that forbids solving (no texture), if any.
    ///
    /// One pass accumulates, per subset row (offset dy), the sums of `q ∈ {f_x², f_x f_y, f_y²}`
    /// times `1, dx, dx²` and of `J`-terms times `f`; the Hessian entries are the moments
    /// `Σ q dxᵐ dyⁿ` (m + n <= 2) assembled from them.
    pub fn load(&mut self, r: &Reference, cx: usize, cy: usize, min_texture: f64) -> Loaded {
        self.load_weighted(r, cx, cy, min_texture, None)
    }

    /// [`Subset::load`] with the pixels where `excluded` (row-major over the subset, `n`
    /// entries) is true given weight 0; `None` keeps them all.
    pub fn load_weighted(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
        excluded: Option<&[bool]>,
    ) -> Loaded {
        let h = self.half;
        let side = 2 * h + 1;
        debug_assert!(cx >= h && cy >= h && cx + h < r.width && cy + h < r.height);
        self.cx = cx;
        self.cy = cy;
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
        let Moments {
            sf,
            sff,
            m,
            sj,
            mut sjf,
        } = self.isa.run(LoadKernel { s: self, r });
        let n = self.count;
        if !(n >= 7.0) {
            return Err(Status::NoTexture);
        }
        self.energy = (m[0][0], m[2][0]);
        // texture per pixel of the whole square: the information, not its density, decides
        if m[0][0].min(m[2][0]) / (self.n as f64) < min_texture {
            return Err(Status::NoTexture);
        }
        let fm = sf / n;
        self.fm = fm;
        self.df = (sff - n * fm * fm).max(0.0).sqrt();
        for k in 0..6 {
            sjf[k] -= fm * sj[k];
        }
        self.sum_j = sj;
        self.sum_jf = sjf;
        if !(self.df > 1e-9) {
            return Err(Status::NoTexture);
        }
        let [aa, ab, bb] = m;
        // moment indices: 0 (0,0), 1 (1,0), 2 (0,1), 3 (2,0), 4 (1,1), 5 (0,2)
        let mut hm = [[0.0f64; 6]; 6];
        hm[0][0] = aa[0];
        hm[1][0] = aa[1];
        hm[1][1] = aa[3];
        hm[2][0] = aa[2];
        hm[2][1] = aa[4];
        hm[2][2] = aa[5];
        hm[3][0] = ab[0];
        hm[3][1] = ab[1];
        hm[3][2] = ab[2];
        hm[3][3] = bb[0];
        hm[4][0] = ab[1];
        hm[4][1] = ab[3];
        hm[4][2] = ab[4];
        hm[4][3] = bb[1];
        hm[4][4] = bb[3];
        hm[5][0] = ab[2];
        hm[5][1] = ab[4];
        hm[5][2] = ab[5];
        hm[5][3] = bb[2];
        hm[5][4] = bb[4];
        hm[5][5] = bb[5];
        match cholesky(&hm) {
            Some(l) => {
                self.chol = l;
                // the vector load stored raw f: make it f̃ (padding and pixels of weight 0 stay
                // zero)
                let side = 2 * self.half + 1;
                for j in 0..side {
                    let w = &self.w[j * side..(j + 1) * side];
                    for (v, &w) in self.vf[j * self.lanes..j * self.lanes + side]
                        .iter_mut()
                        .zip(w)
                    {
                        if w != 0.0 {
                            *v -= fm as f32;
                        }
                    }
                }
                Ok(())
            }
            None => Err(Status::NoTexture),
        }
    }

    /// Solves `H x = b` with the stored factor.
    #[inline]
    pub fn solve(&self, b: &[f64; 6]) -> [f64; 6] {
        cholesky_solve(&self.chol, b)
    }
}

/// The `n ≤ W` pixels from index `row` of the reference's `f`, `f_x`, `f_y` as vectors (lanes
/// past `n` are 0): the subset loads' reads, first and second order.
///
/// # Safety
/// `row + n` must not pass the end of the reference arrays.
#[inline(always)]
pub(crate) unsafe fn reference_row<L: Lanes>(
    l: L,
    r: &Reference,
    row: usize,
    n: usize,
) -> (L::F, L::F, L::F) {
    debug_assert!(n <= L::W && row + n <= r.f.len() && r.f.len() == r.fx.len());
    if n == L::W {
        (
            l.load(r.f.as_ptr().add(row)),
            l.load(r.fx.as_ptr().add(row)),
            l.load(r.fy.as_ptr().add(row)),
        )
    } else {
        (
            l.load_first(r.f.as_ptr().add(row), n),
            l.load_first(r.fx.as_ptr().add(row), n),
            l.load_first(r.fy.as_ptr().add(row), n),
        )
    }
}

/// The vector counterpart of `Subset::moments` for the subset at `(s.cx, s.cy)`: fills the
/// lane-packed arrays with raw `f`, `f_x`, `f_y` (0 at pixels of weight 0; the caller turns `f`
/// into `f̃` once `f_m` is known) and, if [`Subset::f64_copies`], the `f64` copies, and returns the moments over the pixels
/// of weight 1. Columns sum in `f32` (one vector of columns over all rows at a time, with the
/// row weights `1, dy, dy²`; the column weights `dx, dx²` once per column, as the pass); `f`
/// enters the sums as `f − f_c` (`f_c` the centre pixel) so that `Σ f²` and `Σ J f` keep their
/// precision.
///
/// # Panics
/// When the subset does not lie inside the frame.
#[inline(always)]
pub fn load<L: Lanes>(l: L, s: &mut Subset, r: &Reference) -> Moments {
    let h = s.half;
    let side = 2 * h + 1;
    assert!(s.cx >= h && s.cy >= h && s.cx + h < r.width && s.cy + h < r.height);
    assert!(r.f.len() >= r.width * r.height && r.fx.len() == r.f.len() && r.fy.len() == r.f.len());
    assert!(s.f0.len() == side * side && s.vf.len() == side * s.lanes);
    let iota = l.iota();
    let fc = r.f[s.cy * r.width + s.cx];
    let fcv = l.splat(fc);
    // totals per column of a block: [Σf', Σf'²], [q][moment] (18), Σ J (6), Σ J f' (6)
    let mut tot = [l.zero_block(); 32];
    let blocks = side.div_ceil(BLOCK);
    let per_block = BLOCK / L::W;
    // one column vector at a time (its sums stay in registers), all rows, with the row
    // weights 1, dy, dy² only; the column weights dx, dx² once per column at the end
    for b in 0..blocks {
        for v in 0..per_block {
            let k0 = b * BLOCK + v * L::W;
            if k0 >= side {
                break;
            }
            let n = (side - k0).min(L::W);
            // Σf', Σf'², Q[q][dyᵏ] (9), A, B, AF, BF x [1, dy] (8)
            let mut acc = [l.splat(0.0); 19];
            for j in 0..side {
                let dy = j as f32 - h as f32;
                let (dyv, dy2v) = (l.splat(dy), l.splat(dy * dy));
                let row = (s.cy + j - h) * r.width + s.cx - h + k0;
                // SAFETY: pixels row .. row + n lie on this subset row (asserted inside the frame).
                let (f, fx, fy) = unsafe { reference_row(l, r, row, n) };
                let mask = l.mask(vector_bits::<L>(s.lane_masks[j * blocks + b], v));
                let (f, a, bb) = (l.keep(mask, f), l.keep(mask, fx), l.keep(mask, fy));
                let o = j * s.lanes + k0;
                // SAFETY: rows are padded to `lanes` (a multiple of 16), so o .. o + W is inside.
                unsafe {
                    l.store(s.vf.as_mut_ptr().add(o), f);
                    l.store(s.vfx.as_mut_ptr().add(o), a);
                    l.store(s.vfy.as_mut_ptr().add(o), bb);
                }
                if s.f64_copies {
                    // raw f, and the gradients (0 at pixels of weight 0)
                    let o64 = j * side + k0;
                    for i in 0..n {
                        s.f0[o64 + i] = f64::from(r.f[row + i]);
                        s.fx[o64 + i] = f64::from(s.vfx[o + i]);
                        s.fy[o64 + i] = f64::from(s.vfy[o + i]);
                    }
                }
                let fp = l.keep(mask, l.sub(f, fcv));
                acc[0] = l.add(acc[0], fp);
                acc[1] = l.fma(fp, fp, acc[1]);
                let qs = [l.mul(a, a), l.mul(a, bb), l.mul(bb, bb)];
                for (qi, q) in qs.into_iter().enumerate() {
                    let k = 2 + 3 * qi;
                    acc[k] = l.add(acc[k], q);
                    acc[k + 1] = l.fma(q, dyv, acc[k + 1]);
                    acc[k + 2] = l.fma(q, dy2v, acc[k + 2]);
                }
                let ts = [a, bb, l.mul(a, fp), l.mul(bb, fp)];
                for (ti, t) in ts.into_iter().enumerate() {
                    let k = 11 + 2 * ti;
                    acc[k] = l.add(acc[k], t);
                    acc[k + 1] = l.fma(t, dyv, acc[k + 1]);
                }
            }
            let dx = l.add(iota, l.splat(k0 as f32 - h as f32));
            let dx2 = l.mul(dx, dx);
            let mut t = [l.splat(0.0); 32];
            t[0] = acc[0];
            t[1] = acc[1];
            for qi in 0..3 {
                let (q0, q1, q2) = (acc[2 + 3 * qi], acc[3 + 3 * qi], acc[4 + 3 * qi]);
                // moments (0,0), (1,0), (0,1), (2,0), (1,1), (0,2)
                let m = [q0, l.mul(dx, q0), q1, l.mul(dx2, q0), l.mul(dx, q1), q2];
                t[2 + 6 * qi..8 + 6 * qi].copy_from_slice(&m);
            }
            for c in 0..2 {
                // Σ J: (a, a dx, a dy), (b, b dx, b dy); Σ J f' likewise
                let (a0, a1) = (acc[11 + 2 * c], acc[12 + 2 * c]);
                let (f0, f1) = (acc[15 + 2 * c], acc[16 + 2 * c]);
                t[20 + 3 * c..23 + 3 * c].copy_from_slice(&[a0, l.mul(dx, a0), a1]);
                t[26 + 3 * c..29 + 3 * c].copy_from_slice(&[f0, l.mul(dx, f0), f1]);
            }
            for (tk, t) in tot.iter_mut().zip(t) {
                tk.as_mut()[v] = l.add(tk.as_ref()[v], t);
            }
        }
    }
    let mut sums = [0.0f64; 32];
    for (r, b) in sums.iter_mut().zip(&tot) {
        *r = reduce(l, b);
    }
    let n = s.count;
    let fc = f64::from(fc);
    let (s1, s2) = (sums[0], sums[1]);
    let m: [[f64; 6]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| sums[2 + 6 * i + j]));
    let sj: [f64; 6] = std::array::from_fn(|k| sums[20 + k]);
    Moments {
        sf: s1 + n * fc,
        sff: s2 + 2.0 * fc * s1 + n * fc * fc,
        m,
        sj,
        sjf: std::array::from_fn(|k| sums[26 + k] + fc * sj[k]),
    }
}

/// [`load`] as a [`WithLanes`].
struct LoadKernel<'s, 'r, 'a> {
    s: &'s mut Subset,
    r: &'r Reference<'a>,
}

impl WithLanes for LoadKernel<'_, '_, '_> {
    type Output = Moments;
    #[inline(always)]
    fn run<L: Lanes>(self, l: L) -> Moments {
        load(l, self.s, self.r)
    }
}

/// The vector load of `s` as a kernel (for the tests of the load).
#[cfg(test)]
pub(crate) fn tests_load_kernel<'s, 'r, 'a>(
    s: &'s mut Subset,
    r: &'r Reference<'a>,
) -> impl WithLanes<Output = Moments> + use<'s, 'r, 'a> {
    LoadKernel { s, r }
}

/// The per-pixel weights of a subset (first or higher order) as its load keeps them: whether
/// any is 0, the count of pixels of weight 1, the weights (row-major) and the 16-lane masks of
/// the pixels of weight 1 per subset row and chunk of 16 columns (`row · chunks + chunk`).
pub(crate) struct Weights<'a> {
    pub(crate) weighted: &'a mut bool,
    pub(crate) count: &'a mut f64,
    pub(crate) w: &'a mut [f64],
    pub(crate) lane_masks: &'a mut [u16],
}

/// Sets the weights of a subset of `side` px: 0 where `excluded` (row-major, `side²` entries)
/// is true, 1 elsewhere; `None` (or no pixel excluded) gives every pixel weight 1 (and leaves
/// weights that are all 1 untouched).
pub(crate) fn set_weights(side: usize, excluded: Option<&[bool]>, s: Weights) {
    let chunks = side.div_ceil(16);
    match excluded.filter(|e| e.iter().any(|&x| x)) {
        Some(e) => {
            *s.weighted = true;
            for (w, &x) in s.w.iter_mut().zip(e) {
                *w = if x { 0.0 } else { 1.0 };
            }
            *s.count = s.w.iter().sum();
            for j in 0..side {
                for c in 0..chunks {
                    let mut m = 0u16;
                    for l in 0..(side - 16 * c).min(16) {
                        if !e[j * side + 16 * c + l] {
                            m |= 1 << l;
                        }
                    }
                    s.lane_masks[j * chunks + c] = m;
                }
            }
        }
        None if *s.weighted => {
            *s.weighted = false;
            s.w.fill(1.0);
            *s.count = (side * side) as f64;
            for (i, m) in s.lane_masks.iter_mut().enumerate() {
                *m = chunk_mask(side, i % chunks);
            }
        }
        None => {}
    }
}

/// The lane masks of a subset of `side` px with every pixel of weight 1 (as [`Weights`]).
pub(crate) fn full_lane_masks(side: usize) -> Vec<u16> {
    let chunks = side.div_ceil(16);
    (0..side * chunks)
        .map(|c| chunk_mask(side, c % chunks))
        .collect()
}

/// The lanes of chunk `c` (columns `16c..`) that lie inside a subset row of `side` pixels.
fn chunk_mask(side: usize, c: usize) -> u16 {
    let m = (side - 16 * c).min(16);
    if m == 16 {
        0xffff
    } else {
        (1u16 << m) - 1
    }
}

/// Solves `L Lᵀ x = b` for a lower Cholesky factor `L` as [`cholesky`] stores it (reciprocal
/// diagonal): forward, then back substitution.
#[inline]
pub(crate) fn cholesky_solve<const N: usize>(l: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s * l[i][i];
    }
    let mut x = [0.0; N];
    for i in (0..N).rev() {
        let mut s = y[i];
        for k in i + 1..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s * l[i][i];
    }
    x
}

/// Cholesky factor `L` of a symmetric matrix given by its lower triangle, stored with `1/L_ii`
/// on the diagonal (for [`cholesky_solve`]); `None` when a pivot falls below 1e-10 of the
/// largest diagonal entry (numerically singular).
pub(crate) fn cholesky<const N: usize>(a: &[[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let dmax = (0..N).map(|i| a[i][i]).fold(0.0, f64::max);
    if !(dmax > 0.0) || !dmax.is_finite() {
        return None;
    }
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = a[i][j];
            for (lik, ljk) in l[i][..j].iter().zip(&l[j][..j]) {
                s -= lik * ljk;
            }
            if i == j {
                if s <= 1e-10 * dmax {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // the solves multiply by the reciprocal diagonal: no division per iteration
    for (i, row) in l.iter_mut().enumerate() {
        row[i] = 1.0 / row[i];
    }
    Some(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_known_system() {
        let mut a = [[0.0; 6]; 6];
        let m = [
            [4.0, 1.0, 0.5, 0.0, 0.2, 0.1],
            [1.0, 3.0, 0.3, 0.1, 0.0, 0.2],
            [0.5, 0.3, 5.0, 0.4, 0.1, 0.0],
            [0.0, 0.1, 0.4, 2.0, 0.3, 0.1],
            [0.2, 0.0, 0.1, 0.3, 6.0, 0.5],
            [0.1, 0.2, 0.0, 0.1, 0.5, 3.5],
        ];
        for i in 0..6 {
            for j in 0..=i {
                a[i][j] = m[i][j];
            }
        }
        let mut s = Subset::new(1);
        s.chol = cholesky(&a).unwrap();
        let x_true = [1.0, -2.0, 0.5, 3.0, -1.0, 0.25];
        let mut b = [0.0; 6];
        for i in 0..6 {
            for j in 0..6 {
                b[i] += m[i][j] * x_true[j];
            }
        }
        let x = s.solve(&b);
        for i in 0..6 {
            assert!((x[i] - x_true[i]).abs() < 1e-12);
        }
        let mut sing = a;
        sing[5][5] = 0.0;
        sing[5] = [0.0; 6];
        assert!(cholesky(&sing).is_none());
    }
}
