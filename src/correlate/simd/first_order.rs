//! The per-iteration pass of IC-GN on a cubic B-spline, written with AVX-512 intrinsics: up to
//! 16 pixels of one subset row per vector.
//!
//! For the warp `p` the pass evaluates `g` at every warped pixel of the subset and returns, with
//! `g' = g − f_m` (the reference mean, which keeps the `f32` sums free of cancellation),
//! `Σ g'`, `Σ g'²`, `Σ f̃ g'` and `Σ J g'` for the six steepest-descent rows
//! `J = (f_x, f_x dx, f_x dy, f_y, f_y dx, f_y dy)` ([`crate::correlate::subset`]). Each lane sums one
//! pixel column of the subset (at most one term per row) in `f32`; lanes are added at the end.
//!
//! Positions are offsets from the subset centre moved by the integer parts `⌊u⌋, ⌊v⌋`,
//! `x = dx + (u_x dx + u_y dy + {u})` and `y = dy + (v_x dx + v_y dy + {v})`, in `f32`: the
//! rounding is under 4e-6 px for subsets up to 61 px and does not depend on the integer shift. The tap reads use the structure of a near-identity warp: along a row, lane `l` has
//! `floor(x) = e₀ + l + e_l` and `floor(y) = f₀ + f_l`. When every `e_l` and `f_l` is 0 each of the
//! 16 taps is one contiguous 16-wide load; when they are 0 or 1 the 5 x 5 contiguous loads around
//! the row are blended per lane; larger spreads (strong rotation or strain) use gathers. The
//! three give bit-identical values: every lane combines its own 16 coefficients in the same order,
//! `Σ_r w_y[r] (Σ_c w_x[c] c_rc)`, with fused multiply-adds. The reads are the macro `sample!`,
//! shared with the second-order pass ([`crate::correlate::simd::second_order`]).

#![cfg(target_arch = "x86_64")]

use crate::correlate::icgn::first_order::Sums;
use crate::correlate::subset::{Moments, Reference, Subset};
use crate::field::Warp;
use crate::image::interp::{BSpline, MARGIN};
use std::arch::x86_64::*;

/// Floating-point operations per subset pixel and iteration of [`pass`] (contiguous reads),
/// counted from the code with a fused multiply-add as 2: positions 6 (`x`, `y`: an FMA and an
/// add each), fractional parts 2, cubic weights 48 (8 weights, 3 FMAs each), interpolation 35
/// (5 four-term dot products: a multiply and 3 FMAs), `g − f_m` 1, sums 17 (`Σg'`, `Σg'²`,
/// `Σf̃g'` and the six `Σ J g'`). The 6 x 6 solve and the warp update add about 150 per
/// iteration and point, under 1 % for a 15 px subset.
pub const FLOPS_PER_PIXEL: usize = 109;

/// Which tap-read strategy a row chunk used (for tests and counters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reads {
    /// Every lane's taps sit at the same offset from the lane (e.g. a pure shift): four
    /// unaligned loads per tap row.
    Contiguous,
    /// The lanes' taps differ by at most one column and one row: five loads per row over five
    /// rows, blended per lane.
    Blended,
    /// Anything else (e.g. a rotation): the taps are gathered lane by lane.
    Gathered,
}

/// True when the CPU runs this pass and the environment variable `DICURVE_SCALAR` is not set
/// (it forces the scalar path, e.g. to test it on an AVX-512 machine); read once per process.
pub fn available() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::env::var_os("DICURVE_SCALAR").is_none()
    })
}

const A3: [f32; 4] = [-1.0 / 6.0, 0.5, -0.5, 1.0 / 6.0];
const A2: [f32; 4] = [0.5, -1.0, 0.5, 0.0];
const A1: [f32; 4] = [-0.5, 0.0, 0.5, 0.0];
const A0: [f32; 4] = [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0];

/// Cubic B-spline weights of the taps −1..=2 for fractional parts `t`.
#[inline]
#[target_feature(enable = "avx512f")]
pub(crate) fn weights(t: __m512) -> [__m512; 4] {
    let mut w = [_mm512_setzero_ps(); 4];
    for i in 0..4 {
        let a = _mm512_fmadd_ps(_mm512_set1_ps(A3[i]), t, _mm512_set1_ps(A2[i]));
        let a = _mm512_fmadd_ps(a, t, _mm512_set1_ps(A1[i]));
        w[i] = _mm512_fmadd_ps(a, t, _mm512_set1_ps(A0[i]));
    }
    w
}

/// The spread of the lanes' integer values `v` (under `mask`) about lane 0: `Some((min, sel))`
/// when they take at most two consecutive values, `min` and `min + 1`, with `sel` the lanes at
/// `min + 1`; `None` for a wider spread.
#[inline]
#[target_feature(enable = "avx512f")]
pub(crate) fn spread(mask: __mmask16, v: __m512i) -> Option<(i32, __mmask16)> {
    let v0 = _mm_cvtsi128_si32(_mm512_castsi512_si128(v));
    let d = _mm512_sub_epi32(v, _mm512_set1_epi32(v0));
    let at0 = _mm512_mask_cmpeq_epi32_mask(mask, d, _mm512_setzero_si512());
    if at0 == mask {
        return Some((v0, 0));
    }
    let up = _mm512_mask_cmpeq_epi32_mask(mask, d, _mm512_set1_epi32(1));
    if at0 | up == mask {
        return Some((v0, up));
    }
    let down = _mm512_mask_cmpeq_epi32_mask(mask, d, _mm512_set1_epi32(-1));
    if at0 | down == mask {
        return Some((v0 - 1, at0));
    }
    None
}

/// `Σ_c w[c] v[c]` in a fixed order.
#[inline]
#[target_feature(enable = "avx512f")]
pub(crate) fn dot4(w: &[__m512; 4], v: [__m512; 4]) -> __m512 {
    let s = _mm512_mul_ps(w[0], v[0]);
    let s = _mm512_fmadd_ps(w[1], v[1], s);
    let s = _mm512_fmadd_ps(w[2], v[2], s);
    _mm512_fmadd_ps(w[3], v[3], s)
}

/// The cubic B-spline interpolant at the lanes' positions `(ox, oy)` under `mask` (offsets from
/// the point whose tap (−1, −1) has coefficient index `base`, lane `l` of the chunk starting at
/// subset column `k0`), and the read strategy used ([module docs](self)); masked-off lanes are
/// 0. A macro, so that it is expanded inside each pass (a shared `#[target_feature]` function is
/// not reliably inlined, and a call per chunk costs the first-order pass several per cent).
///
/// Safety: to be expanded only inside an AVX-512F function; `ptr` (`*const f32`) must point to
/// cubic coefficients of row length `stride` (`usize`), and for every lane under `mask` the taps
/// of its position, and the 5 x 5 neighbourhood a blend reads (the union of the lanes' taps
/// extended by one column and row), must lie inside the coefficients: true for positions in
/// `[0.99, w − 1.99] x [0.99, h − 1.99]` with the margin of 3.
macro_rules! sample {
    ($ptr:expr, $base:expr, $stride:expr, $k0:expr, $mask:expr, $ox:expr, $oy:expr) => {{
        use ::std::arch::x86_64::*;
        let (ptr, base, stride, k0, mask, ox, oy): (*const f32, i32, usize, usize, __mmask16, __m512, __m512) =
            ($ptr, $base, $stride, $k0, $mask, $ox, $oy);
            let zero = _mm512_setzero_ps();
            let stride_i = stride as i32;
            let iota_i = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
            let ixv = _mm512_cvt_roundps_epi32::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(ox);
            let iyv = _mm512_cvt_roundps_epi32::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(oy);
            let wx = $crate::correlate::simd::first_order::weights(_mm512_sub_ps(ox, _mm512_cvtepi32_ps(ixv)));
            let wy = $crate::correlate::simd::first_order::weights(_mm512_sub_ps(oy, _mm512_cvtepi32_ps(iyv)));
            // column of lane l's first tap, minus l: constant along a row of a pure shift
            let ex = _mm512_sub_epi32(ixv, _mm512_add_epi32(iota_i, _mm512_set1_epi32(k0 as i32)));
            let ex_sel = $crate::correlate::simd::first_order::spread(mask, ex);
            let ey_sel = $crate::correlate::simd::first_order::spread(mask, iyv);
            if let (Some((emin, esel)), Some((fmin, fsel))) = (ex_sel, ey_sel) {
                // lane l reads row0 + r·stride + c + l (+1 column where esel, +1 row where fsel)
                let off = base + fmin * stride_i + emin + k0 as i32;
                // SAFETY: off + l is lane l's tap (−1, −1) or one column/row before it, inside the
                // coefficients by the precondition.
                let row0 = unsafe { ptr.offset(off as isize) };
                if esel == 0 && fsel == 0 {
                    let mut rows = [zero; 4];
                    for (r, row) in rows.iter_mut().enumerate() {
                        // SAFETY: masked lanes read nothing; the others are taps (see above).
                        let q = unsafe { row0.add(r * stride) };
                        let l = unsafe {
                            [
                                _mm512_maskz_loadu_ps(mask, q),
                                _mm512_maskz_loadu_ps(mask, q.add(1)),
                                _mm512_maskz_loadu_ps(mask, q.add(2)),
                                _mm512_maskz_loadu_ps(mask, q.add(3)),
                            ]
                        };
                        *row = $crate::correlate::simd::first_order::dot4(&wx, l);
                    }
                    ($crate::correlate::simd::first_order::dot4(&wy, rows), $crate::correlate::simd::first_order::Reads::Contiguous)
                } else {
                    let mut rows = [zero; 5];
                    for (r, row) in rows.iter_mut().enumerate() {
                        // SAFETY: as above; the extra column and row stay within the 5 x 5
                        // neighbourhood of each lane's taps, inside the margin.
                        let q = unsafe { row0.add(r * stride) };
                        let l = unsafe {
                            [
                                _mm512_maskz_loadu_ps(mask, q),
                                _mm512_maskz_loadu_ps(mask, q.add(1)),
                                _mm512_maskz_loadu_ps(mask, q.add(2)),
                                _mm512_maskz_loadu_ps(mask, q.add(3)),
                                _mm512_maskz_loadu_ps(mask, q.add(4)),
                            ]
                        };
                        let x = [
                            _mm512_mask_blend_ps(esel, l[0], l[1]),
                            _mm512_mask_blend_ps(esel, l[1], l[2]),
                            _mm512_mask_blend_ps(esel, l[2], l[3]),
                            _mm512_mask_blend_ps(esel, l[3], l[4]),
                        ];
                        *row = $crate::correlate::simd::first_order::dot4(&wx, x);
                    }
                    let y = [
                        _mm512_mask_blend_ps(fsel, rows[0], rows[1]),
                        _mm512_mask_blend_ps(fsel, rows[1], rows[2]),
                        _mm512_mask_blend_ps(fsel, rows[2], rows[3]),
                        _mm512_mask_blend_ps(fsel, rows[3], rows[4]),
                    ];
                    ($crate::correlate::simd::first_order::dot4(&wy, y), $crate::correlate::simd::first_order::Reads::Blended)
                }
            } else {
                let idx = _mm512_add_epi32(
                    _mm512_set1_epi32(base),
                    _mm512_add_epi32(_mm512_mullo_epi32(iyv, _mm512_set1_epi32(stride_i)), ixv),
                );
                let mut rows = [zero; 4];
                for (r, row) in rows.iter_mut().enumerate() {
                    let mut l = [zero; 4];
                    for (c, lc) in l.iter_mut().enumerate() {
                        let o = _mm512_add_epi32(idx, _mm512_set1_epi32(r as i32 * stride_i + c as i32));
                        // SAFETY: unmasked lanes index their own taps, inside the coefficients (precondition).
                        *lc = unsafe { _mm512_mask_i32gather_ps::<4>(zero, mask, o, ptr) };
                    }
                    *row = $crate::correlate::simd::first_order::dot4(&wx, l);
                }
                ($crate::correlate::simd::first_order::dot4(&wy, rows), $crate::correlate::simd::first_order::Reads::Gathered)
            }
    }};
}
pub(crate) use sample;

/// One IC-GN pass for the warp `p`; `reads` counts the strategies used, if given.
///
/// # Safety
/// AVX-512F must be available ([`available`]), the spline must be cubic, and the corners of the
/// warped subset must lie in `[0.99, w − 1.99] x [0.99, h − 1.99]` (then every pixel of it does,
/// and all taps, including the blend's extra row and column, fall inside the coefficient margin).
#[target_feature(enable = "avx512f")]
pub unsafe fn pass(s: &Subset, g: &BSpline, p: &Warp, mut reads: Option<&mut [usize; 3]>) -> Sums {
    const { assert!(MARGIN >= 3) };
    let h = s.half as i32;
    let side = 2 * s.half + 1;
    let coeffs = g.coefficients();
    let stride = g.stride();
    let stride_i = stride as i32;
    let ptr = coeffs.as_ptr();
    // offsets are taken from the centre moved by the integer part of (u, v), so that the f32
    // positions (and the result) do not depend on it: base is the index of tap (−1, −1) of the
    // pixel at offset (ix, iy) from that point, less iy·stride + ix
    let (iu, iv) = (p.u.floor(), p.v.floor());
    let (fu, fv) = (p.u - iu, p.v - iv);
    let base = ((s.cy + MARGIN - 1) * stride + s.cx + MARGIN - 1) as i32
        + iv as i32 * stride_i
        + iu as i32;
    let iota = _mm512_setr_ps(
        0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
    );
    let (ux, vx) = (_mm512_set1_ps(p.ux as f32), _mm512_set1_ps(p.vx as f32));
    let fm = _mm512_set1_ps(s.fm as f32);
    let zero = _mm512_setzero_ps();
    let mut acc = [zero; 9];
    let chunks = side.div_ceil(16);
    for j in 0..side {
        let dy = j as i32 - h;
        let dyv = _mm512_set1_ps(dy as f32);
        let row_u = _mm512_set1_ps((fu + p.uy * f64::from(dy)) as f32);
        let row_v = _mm512_set1_ps((fv + p.vy * f64::from(dy)) as f32);
        let mut k0 = 0;
        let masks = &s.lane_masks[j * chunks..(j + 1) * chunks];
        while k0 < side {
            // the chunk's pixels of weight 1 (all inside the row unless some are excluded)
            let mask: __mmask16 = masks[k0 / 16];
            let dxv = _mm512_add_ps(iota, _mm512_set1_ps((k0 as i32 - h) as f32));
            let ox = _mm512_add_ps(dxv, _mm512_fmadd_ps(ux, dxv, row_u));
            let oy = _mm512_add_ps(dyv, _mm512_fmadd_ps(vx, dxv, row_v));
            // SAFETY: the corner precondition keeps every lane's taps inside the margin.
            let (val, kind) = sample!(ptr, base, stride, k0, mask, ox, oy);
            if let Some(r) = reads.as_deref_mut() {
                r[kind as usize] += 1;
            }
            let gp = _mm512_maskz_sub_ps(mask, val, fm);
            let o = j * s.lanes + k0;
            debug_assert!(o + 16 <= s.vf.len());
            // SAFETY: rows are padded to `lanes`, a multiple of 16, so o..o + 16 is in bounds.
            let (fv, fxv, fyv) = unsafe {
                (
                    _mm512_loadu_ps(s.vf.as_ptr().add(o)),
                    _mm512_loadu_ps(s.vfx.as_ptr().add(o)),
                    _mm512_loadu_ps(s.vfy.as_ptr().add(o)),
                )
            };
            acc[0] = _mm512_add_ps(acc[0], gp);
            acc[1] = _mm512_fmadd_ps(gp, gp, acc[1]);
            acc[2] = _mm512_fmadd_ps(fv, gp, acc[2]);
            let ax = _mm512_mul_ps(fxv, gp);
            acc[3] = _mm512_add_ps(acc[3], ax);
            acc[4] = _mm512_fmadd_ps(ax, dxv, acc[4]);
            acc[5] = _mm512_fmadd_ps(ax, dyv, acc[5]);
            let ay = _mm512_mul_ps(fyv, gp);
            acc[6] = _mm512_add_ps(acc[6], ay);
            acc[7] = _mm512_fmadd_ps(ay, dxv, acc[7]);
            acc[8] = _mm512_fmadd_ps(ay, dyv, acc[8]);
            k0 += 16;
        }
    }
    // lane sums in a plain loop: a closure would not inherit this function's target feature
    let mut r = [0.0f64; 9];
    for (r, &v) in r.iter_mut().zip(&acc) {
        *r = f64::from(_mm512_reduce_add_ps(v));
    }
    Sums {
        sg: r[0],
        sgg: r[1],
        sfg: r[2],
        sjg: [r[3], r[4], r[5], r[6], r[7], r[8]],
    }
}

/// The vector counterpart of `Subset::moments` for the subset at `(s.cx, s.cy)`: fills the
/// lane-packed arrays with raw `f`, `f_x`, `f_y` (the caller turns `f` into `f̃` once `f_m` is
/// known) and the `f64` copies, and returns the moments. Lanes sum in `f32`; `f` enters the
/// sums as `f − f_c` (`f_c` the centre pixel) so that `Σ f²` and `Σ J f` keep their precision.
///
/// # Safety
/// AVX-512F must be available and the subset must lie inside the frame.
#[target_feature(enable = "avx512f")]
pub unsafe fn load(s: &mut Subset, r: &Reference) -> Moments {
    let h = s.half;
    let side = 2 * h + 1;
    assert!(s.cx >= h && s.cy >= h && s.cx + h < r.width && s.cy + h < r.height);
    assert!(r.f.len() >= r.width * r.height && r.fx.len() == r.f.len() && r.fy.len() == r.f.len());
    let iota = _mm512_setr_ps(
        0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
    );
    let fc = r.f[s.cy * r.width + s.cx];
    let fcv = _mm512_set1_ps(fc);
    let zero = _mm512_setzero_ps();
    // [Σf', Σf'²], [q][moment], Σ J, Σ J f'
    let mut sf = [zero; 2];
    let mut mq = [[zero; 6]; 3];
    let mut sj = [zero; 6];
    let mut sjf = [zero; 6];
    for j in 0..side {
        let dy = j as f32 - h as f32;
        let (dyv, dy2v) = (_mm512_set1_ps(dy), _mm512_set1_ps(dy * dy));
        let row = (s.cy + j - h) * r.width + s.cx - h;
        let mut k0 = 0;
        while k0 < side {
            let m = (side - k0).min(16);
            let mask: __mmask16 = if m == 16 { 0xffff } else { (1u16 << m) - 1 };
            // SAFETY: lanes below m read pixels row + k0 .. row + side of this subset row.
            let (f, a, b) = unsafe {
                (
                    _mm512_maskz_loadu_ps(mask, r.f.as_ptr().add(row + k0)),
                    _mm512_maskz_loadu_ps(mask, r.fx.as_ptr().add(row + k0)),
                    _mm512_maskz_loadu_ps(mask, r.fy.as_ptr().add(row + k0)),
                )
            };
            let o = j * s.lanes + k0;
            let o64 = j * side + k0;
            debug_assert!(o + 16 <= s.vf.len() && o64 + m <= s.f0.len());
            // SAFETY: rows are padded to `lanes` (a multiple of 16); the f64 copies take the m
            // lanes of this chunk, inside the row of `side` entries.
            unsafe {
                _mm512_storeu_ps(s.vf.as_mut_ptr().add(o), f);
                _mm512_storeu_ps(s.vfx.as_mut_ptr().add(o), a);
                _mm512_storeu_ps(s.vfy.as_mut_ptr().add(o), b);
                let (lo, hi) = ((mask & 0xff) as u8, (mask >> 8) as u8);
                for (dst, v) in [(&mut s.f0, f), (&mut s.fx, a), (&mut s.fy, b)] {
                    let p = dst.as_mut_ptr().add(o64);
                    _mm512_mask_storeu_pd(p, lo, _mm512_cvtps_pd(_mm512_castps512_ps256(v)));
                    let upper = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(v)));
                    _mm512_mask_storeu_pd(p.add(8), hi, _mm512_cvtps_pd(upper));
                }
            }
            let dx = _mm512_add_ps(iota, _mm512_set1_ps(k0 as f32 - h as f32));
            let dx2 = _mm512_mul_ps(dx, dx);
            let dxdy = _mm512_mul_ps(dx, dyv);
            let fp = _mm512_maskz_sub_ps(mask, f, fcv);
            sf[0] = _mm512_add_ps(sf[0], fp);
            sf[1] = _mm512_fmadd_ps(fp, fp, sf[1]);
            for (q, acc) in [
                _mm512_mul_ps(a, a),
                _mm512_mul_ps(a, b),
                _mm512_mul_ps(b, b),
            ]
            .into_iter()
            .zip(mq.iter_mut())
            {
                acc[0] = _mm512_add_ps(acc[0], q);
                acc[1] = _mm512_fmadd_ps(q, dx, acc[1]);
                acc[2] = _mm512_fmadd_ps(q, dyv, acc[2]);
                acc[3] = _mm512_fmadd_ps(q, dx2, acc[3]);
                acc[4] = _mm512_fmadd_ps(q, dxdy, acc[4]);
                acc[5] = _mm512_fmadd_ps(q, dy2v, acc[5]);
            }
            let (af, bf) = (_mm512_mul_ps(a, fp), _mm512_mul_ps(b, fp));
            for (t, (acc, accf)) in [(a, af), (b, bf)]
                .into_iter()
                .zip(sj.chunks_exact_mut(3).zip(sjf.chunks_exact_mut(3)))
            {
                acc[0] = _mm512_add_ps(acc[0], t.0);
                acc[1] = _mm512_fmadd_ps(t.0, dx, acc[1]);
                acc[2] = _mm512_fmadd_ps(t.0, dyv, acc[2]);
                accf[0] = _mm512_add_ps(accf[0], t.1);
                accf[1] = _mm512_fmadd_ps(t.1, dx, accf[1]);
                accf[2] = _mm512_fmadd_ps(t.1, dyv, accf[2]);
            }
            k0 += 16;
        }
    }
    // lane sums in plain loops: a closure would not inherit this function's target feature
    let mut sums = [0.0f64; 32];
    let lanes = sf.iter().chain(mq.iter().flatten()).chain(&sj).chain(&sjf);
    for (r, &v) in sums.iter_mut().zip(lanes) {
        *r = f64::from(_mm512_reduce_add_ps(v));
    }
    let n = s.n as f64;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::icgn::first_order::{scalar_pass, solve, Stopping};
    use crate::correlate::testing::Frames;

    /// The vector pass against the scalar `f64` pass, for warps that use each read strategy:
    /// sums agree to `f32` precision and the solved displacements to 2e-5 px.
    #[test]
    fn vector_pass_matches_the_scalar_pass() {
        if !available() {
            eprintln!("AVX-512F not available: vector pass not tested on this CPU");
            return;
        }
        let fr = Frames::affine(140, 120);
        let (refs, ds) = (fr.refs(), &fr.ds);
        let shift = |u, v| Warp { u, v, ..Warp::ZERO };
        let rot = |deg: f64| {
            let (s, c) = deg.to_radians().sin_cos();
            Warp {
                u: 0.2,
                v: -0.3,
                ux: c - 1.0,
                uy: -s,
                vx: s,
                vy: c - 1.0,
            }
        };
        let warps = [
            shift(0.0, 0.0),
            shift(0.37, -0.61),
            shift(-3.49, 2.02),
            Warp {
                u: 0.4,
                v: -0.6,
                ux: 0.012,
                uy: -0.004,
                vx: 0.006,
                vy: 0.009,
            },
            rot(2.0),
            rot(15.0),
        ];
        let mut reads = [0usize; 3];
        let mut worst: f64 = 0.0;
        for half in [3, 7, 10, 16] {
            let mut s = Subset::new(half);
            for (cx, cy) in [(40, 40), (70, 60), (95, 75)] {
                s.load(&refs, cx, cy, 1e-5).unwrap();
                for w in &warps {
                    // SAFETY: AVX-512F checked; every warp keeps the subset well inside.
                    let a = unsafe { pass(&s, ds, w, Some(&mut reads)) };
                    let b = scalar_pass(&s, w, |x, y| unsafe { ds.cubic_unchecked(x, y) });
                    let scale = b.sgg.max(1e-3);
                    let mut diff = (a.sg - b.sg).abs().max((a.sgg - b.sgg).abs());
                    diff = diff.max((a.sfg - b.sfg).abs());
                    for k in 0..6 {
                        diff = diff.max((a.sjg[k] - b.sjg[k]).abs() / (1.0 + half as f64));
                    }
                    worst = worst.max(diff / scale);
                }
            }
        }
        eprintln!("read strategies used {reads:?}; worst relative sum difference {worst:.2e}");
        assert!(reads.iter().all(|&n| n > 0), "{reads:?}");
        assert!(worst < 2e-5, "{worst}");
        // solved displacements: vector path (through `solve`) against the scalar path
        let stop = Stopping {
            tolerance: 1e-5,
            max_iterations: 60,
            min_zncc: 0.9,
        };
        // the vector load against the scalar moments, all subset sizes in use
        let mut worst: f64 = 0.0;
        for half in [3, 7, 10, 15, 30] {
            let mut s = Subset::new(half);
            for (cx, cy) in [(31, 31), (70, 60), (100, 88)] {
                s.cx = cx;
                s.cy = cy;
                let b = s.moments::<false>(&refs);
                let (f0, fx) = (s.f0.clone(), s.fx.clone());
                // SAFETY: AVX-512F checked; the subset lies inside the frame.
                let a = unsafe { load(&mut s, &refs) };
                assert_eq!(f0, s.f0);
                assert_eq!(fx, s.fx);
                let rel = |x: f64, y: f64, scale: f64| (x - y).abs() / scale;
                let scale_m = b.m[0][0].max(b.m[2][0]) * (half * half) as f64;
                worst = worst.max(rel(a.sf, b.sf, b.sf.abs()));
                worst = worst.max(rel(
                    a.sff - a.sf * a.sf / s.n as f64,
                    b.sff - b.sf * b.sf / s.n as f64,
                    b.sff - b.sf * b.sf / s.n as f64,
                ));
                for q in 0..3 {
                    for k in 0..6 {
                        worst = worst.max(rel(a.m[q][k], b.m[q][k], scale_m));
                    }
                }
                let fm = b.sf / s.n as f64;
                for k in 0..6 {
                    let scale = b.sj[0].abs().max(b.m[0][0]) * half as f64;
                    worst = worst.max(rel(a.sj[k], b.sj[k], scale));
                    worst = worst.max(rel(a.sjf[k] - fm * a.sj[k], b.sjf[k] - fm * b.sj[k], scale));
                }
            }
        }
        eprintln!("worst relative moment difference {worst:.2e}");
        assert!(worst < 1e-5, "{worst}");
        let mut s = Subset::new(7);
        for cy in (20..100).step_by(13) {
            for cx in (20..120).step_by(11) {
                s.load(&refs, cx, cy, 1e-4).unwrap();
                let a = solve(&s, ds, Warp::ZERO, &stop);
                let b = crate::correlate::icgn::first_order::solve_cubic(&s, ds, Warp::ZERO, &stop);
                assert!(a.is_ok() && b.is_ok());
                assert!(
                    (a.warp.u - b.warp.u).abs() < 2e-5 && (a.warp.v - b.warp.v).abs() < 2e-5,
                    "{a:?} vs {b:?}"
                );
            }
        }
    }
}
