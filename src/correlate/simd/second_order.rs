//! The per-iteration pass of second-order IC-GN ([`crate::correlate::icgn::second_order`]) on a cubic B-spline, written
//! with AVX-512 intrinsics: up to 16 pixels of one subset row per vector.
//!
//! For the 12-parameter warp `p` the pass evaluates `g` at every warped pixel and returns the
//! [`Sums2`] of the scalar pass: with `g' = g − f_m` (the reference mean, which keeps the `f32`
//! sums free of cancellation), `Σ g'`, `Σ g'²`, `Σ f̃ g'` and `Σ J g'` for the rows
//! `J = (f_x q, f_y q)`, `q = (1, dx, dy, ½dx², dx dy, ½dy²)`.
//!
//! Positions are offsets from the subset centre moved by the integer parts `⌊u⌋, ⌊v⌋`, in `f32`,
//! evaluated per row as a quadratic in `dx` by Horner's rule:
//! `x = dx + ((½u_xx dx + (u_x + u_xy dy)) dx + ({u} + u_y dy + ½u_yy dy²))` (the row terms in
//! `f64`, rounded once), and the same for `y` with `v`. The rounding is a few 1e-6 px for
//! subsets up to 61 px. Every lane's position is checked against the interpolation range
//! `[0.99, w − 1.99] x [0.99, h − 1.99]` before its taps are read (a quadratic map need not keep
//! its extremes at the corners); any pixel outside ends the pass with `None`.
//!
//! Taps are read by [`crate::correlate::simd::first_order`]'s sampler: along a row the integer parts of the lanes
//! are compared with those of a pure shift, and the chunk uses contiguous loads when they all
//! agree, per-lane blends of a 5 x 5 neighbourhood when they spread over two consecutive values
//! in x and in y, and gathers otherwise. The quadratic terms bend the lanes' positions along a
//! row, but for the curvatures a subset can follow (`|u_xx| h² ≲ 1` px) the spread stays within
//! two values, so the blends carry most chunks, as under first-order strain.
//!
//! Sums are `f32` lanes, each lane one pixel column of a 16-column chunk (at most one term per
//! row): the chunk's rows are accumulated with the per-row weights `1, dy, dy²` only, as
//! `S_k = Σ_rows (f_x g') dyᵏ` (and the same for `f_y`), and at the chunk's end the column
//! weights are applied once per lane: `Σ f_x g' q = (ΣS₀, Σ dx S₀, ΣS₁, ½Σ dx² S₀, Σ dx S₁,
//! ½ΣS₂)`. Lanes are added at the end.

#![cfg(target_arch = "x86_64")]

use crate::correlate::icgn::second_order::{warp_range, Moments2, Subset2, Sums2};
use crate::correlate::simd::first_order::sample;
use crate::image::interp::{BSpline, MARGIN};
use std::arch::x86_64::*;

/// Floating-point operations per subset pixel and iteration of [`pass`] (contiguous reads, as
/// [`crate::correlate::simd::first_order::FLOPS_PER_PIXEL`]), counted from the code with a fused multiply-add as 2:
/// positions 10 (`x`, `y`: two FMAs and an add each), range check 0 (compares), fractional parts
/// 2, cubic weights 48, interpolation 35 (5 four-term dot products; a blended chunk adds a sixth,
/// 7 more), `g − f_m` 1, sums 17 (`Σg'`, `Σg'²`, `Σf̃g'`, `f_x g'`, `f_y g'` and their sums
/// weighted by 1, dy, dy²). The per-chunk column weights and the 12 x 12 solve and update add
/// under 2 % for a 15 px subset.
pub const FLOPS_PER_PIXEL: usize = 113;

/// One second-order IC-GN pass for the warp `p`; `None` when a warped pixel leaves the
/// interpolation range. `reads` counts the read strategies used, if given.
///
/// # Safety
/// AVX-512F must be available ([`crate::correlate::simd::first_order::available`]) and the spline must be cubic.
/// (Positions are checked here, so no condition on the warp.)
#[target_feature(enable = "avx512f")]
pub unsafe fn pass(
    s: &Subset2,
    g: &BSpline,
    p: &[f64; 12],
    mut reads: Option<&mut [usize; 3]>,
) -> Option<Sums2> {
    const { assert!(MARGIN >= 3) };
    let h = s.half as i32;
    let side = 2 * s.half + 1;
    let coeffs = g.coefficients();
    let stride = g.stride();
    let ptr = coeffs.as_ptr();
    // offsets from the centre moved by ⌊u⌋, ⌊v⌋ (as in the first-order pass); base is the index
    // of tap (−1, −1) of the pixel at offset (ix, iy) from that point, less iy·stride + ix
    let (iu, iv) = (p[0].floor(), p[6].floor());
    // (a shift beyond 2^16 px cannot keep a subset inside a frame the i32 indices address;
    // bounding it keeps the f32 range limits below within 0.004 px)
    if !(iu.abs() <= 65536.0 && iv.abs() <= 65536.0) {
        return None;
    }
    let (fu, fv) = (p[0] - iu, p[6] - iv);
    let base = ((s.cy + MARGIN - 1) * stride + s.cx + MARGIN - 1) as i64
        + iv as i64 * stride as i64
        + iu as i64;
    let base = i32::try_from(base).ok()?;
    // the range in offsets from (x0, y0); a lane passes when its f32 offset does, so the taps
    // read are those of a position within 0.004 px of the range (MARGIN covers it)
    let (lo, wmax, hmax) = warp_range(g);
    let (x0, y0) = (s.cx as f64 + iu, s.cy as f64 + iv);
    let (lox, hix) = (
        _mm512_set1_ps((lo - x0) as f32),
        _mm512_set1_ps((wmax - x0) as f32),
    );
    let (loy, hiy) = (
        _mm512_set1_ps((lo - y0) as f32),
        _mm512_set1_ps((hmax - y0) as f32),
    );
    let iota = _mm512_setr_ps(
        0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
    );
    let (uxx, vxx) = (
        _mm512_set1_ps((0.5 * p[3]) as f32),
        _mm512_set1_ps((0.5 * p[9]) as f32),
    );
    let fm = _mm512_set1_ps(s.fm as f32);
    let zero = _mm512_setzero_ps();
    // Σg', Σg'², Σf̃g', then [f_x, f_y] x q over all chunks
    let mut tot = [zero; 15];
    let mut k0 = 0;
    while k0 < side {
        let m = (side - k0).min(16);
        let mask: __mmask16 = if m == 16 { 0xffff } else { (1u16 << m) - 1 };
        let dxv = _mm512_add_ps(iota, _mm512_set1_ps((k0 as i32 - h) as f32));
        // Σg', Σg'², Σf̃g', then f_x g' and f_y g' weighted by 1, dy, dy²
        let mut acc = [zero; 9];
        for j in 0..side {
            let dy = f64::from(j as i32 - h);
            let dyv = _mm512_set1_ps(dy as f32);
            let dy2v = _mm512_set1_ps((dy * dy) as f32);
            let row_u = _mm512_set1_ps((fu + p[2] * dy + 0.5 * p[5] * dy * dy) as f32);
            let row_ux = _mm512_set1_ps((p[1] + p[4] * dy) as f32);
            let row_v = _mm512_set1_ps((fv + p[8] * dy + 0.5 * p[11] * dy * dy) as f32);
            let row_vx = _mm512_set1_ps((p[7] + p[10] * dy) as f32);
            let ox = _mm512_add_ps(
                dxv,
                _mm512_fmadd_ps(_mm512_fmadd_ps(uxx, dxv, row_ux), dxv, row_u),
            );
            let oy = _mm512_add_ps(
                dyv,
                _mm512_fmadd_ps(_mm512_fmadd_ps(vxx, dxv, row_vx), dxv, row_v),
            );
            // ordered comparisons: a NaN position fails too
            let inside = _mm512_mask_cmp_ps_mask::<_CMP_GE_OQ>(mask, ox, lox);
            let inside = _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(inside, ox, hix);
            let inside = _mm512_mask_cmp_ps_mask::<_CMP_GE_OQ>(inside, oy, loy);
            let inside = _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(inside, oy, hiy);
            if inside != mask {
                return None;
            }
            // SAFETY: every lane under `mask` lies in the range checked above, so its taps and
            // the blend's neighbourhood are inside the margin-padded coefficients (MARGIN >= 3).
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
            acc[4] = _mm512_fmadd_ps(ax, dyv, acc[4]);
            acc[5] = _mm512_fmadd_ps(ax, dy2v, acc[5]);
            let ay = _mm512_mul_ps(fyv, gp);
            acc[6] = _mm512_add_ps(acc[6], ay);
            acc[7] = _mm512_fmadd_ps(ay, dyv, acc[7]);
            acc[8] = _mm512_fmadd_ps(ay, dy2v, acc[8]);
        }
        // column weights per lane: q = (1, dx, dy, ½dx², dx dy, ½dy²)
        let hdx2 = _mm512_mul_ps(_mm512_set1_ps(0.5), _mm512_mul_ps(dxv, dxv));
        let half = _mm512_set1_ps(0.5);
        for k in 0..3 {
            tot[k] = _mm512_add_ps(tot[k], acc[k]);
        }
        for c in 0..2 {
            let (s0, s1, s2) = (acc[3 + 3 * c], acc[4 + 3 * c], acc[5 + 3 * c]);
            let t = &mut tot[3 + 6 * c..9 + 6 * c];
            t[0] = _mm512_add_ps(t[0], s0);
            t[1] = _mm512_fmadd_ps(s0, dxv, t[1]);
            t[2] = _mm512_add_ps(t[2], s1);
            t[3] = _mm512_fmadd_ps(s0, hdx2, t[3]);
            t[4] = _mm512_fmadd_ps(s1, dxv, t[4]);
            t[5] = _mm512_fmadd_ps(s2, half, t[5]);
        }
        k0 += 16;
    }
    // (a loop, not `map`: a closure would not inherit the target feature)
    let mut r = [0.0f64; 15];
    for (r, v) in r.iter_mut().zip(tot) {
        *r = f64::from(_mm512_reduce_add_ps(v));
    }
    Some(Sums2 {
        sg: r[0],
        sgg: r[1],
        sfg: r[2],
        sjg: std::array::from_fn(|k| r[3 + k]),
    })
}

/// The [`Moments2`] of the loaded subset (`f̃`, `f_x`, `f_y` filled) in `f64` lanes: 8 pixel
/// columns per vector, the chunk's rows accumulated with the row weights `dyⁿ`, the column
/// weights `dxᵐ` applied per lane at the chunk's end (the order of the scalar
/// `Subset2::moments` transposed; the same sums to `f64` rounding).
///
/// # Safety
/// AVX-512F must be available.
#[target_feature(enable = "avx512f")]
pub unsafe fn moments(s: &Subset2) -> Moments2 {
    let h = s.half as i32;
    let side = 2 * s.half + 1;
    assert!(s.f.len() >= side * side && s.fx.len() == s.f.len() && s.fy.len() == s.f.len());
    let zero = _mm512_setzero_pd();
    let iota = _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let mut tq = [[[zero; 5]; 5]; 3];
    let mut tj = [[[zero; 3]; 3]; 4];
    let mut tff = zero;
    let mut k0 = 0;
    while k0 < side {
        let m = (side - k0).min(8);
        let mask: __mmask8 = if m == 8 { 0xff } else { (1u8 << m) - 1 };
        let mut aq = [[zero; 5]; 3];
        let mut aj = [[zero; 3]; 4];
        for j in 0..side {
            let dy = f64::from(j as i32 - h);
            let y = [
                _mm512_set1_pd(1.0),
                _mm512_set1_pd(dy),
                _mm512_set1_pd(dy * dy),
                _mm512_set1_pd(dy * dy * dy),
                _mm512_set1_pd(dy * dy * dy * dy),
            ];
            let o = j * side + k0;
            // SAFETY: the lanes under `mask` read o..o + m, inside row j (k0 + m <= side) of
            // the side x side arrays (asserted above).
            let (f, a, b) = unsafe {
                (
                    _mm512_maskz_loadu_pd(mask, s.f.as_ptr().add(o)),
                    _mm512_maskz_loadu_pd(mask, s.fx.as_ptr().add(o)),
                    _mm512_maskz_loadu_pd(mask, s.fy.as_ptr().add(o)),
                )
            };
            tff = _mm512_fmadd_pd(f, f, tff);
            let wq = [
                _mm512_mul_pd(a, a),
                _mm512_mul_pd(a, b),
                _mm512_mul_pd(b, b),
            ];
            for (acc, w) in aq.iter_mut().zip(wq) {
                for (an, yn) in acc.iter_mut().zip(y) {
                    *an = _mm512_fmadd_pd(w, yn, *an);
                }
            }
            let wj = [a, b, _mm512_mul_pd(a, f), _mm512_mul_pd(b, f)];
            for (acc, w) in aj.iter_mut().zip(wj) {
                for (an, yn) in acc.iter_mut().zip(y) {
                    *an = _mm512_fmadd_pd(w, yn, *an);
                }
            }
        }
        let dx = _mm512_add_pd(iota, _mm512_set1_pd(f64::from(k0 as i32 - h)));
        let dx2 = _mm512_mul_pd(dx, dx);
        let x = [
            _mm512_set1_pd(1.0),
            dx,
            dx2,
            _mm512_mul_pd(dx2, dx),
            _mm512_mul_pd(dx2, dx2),
        ];
        for (t, a) in tq.iter_mut().zip(&aq) {
            for (mi, tm) in t.iter_mut().enumerate() {
                for (tmn, an) in tm.iter_mut().zip(a).take(5 - mi) {
                    *tmn = _mm512_fmadd_pd(*an, x[mi], *tmn);
                }
            }
        }
        for (t, a) in tj.iter_mut().zip(&aj) {
            for (mi, tm) in t.iter_mut().enumerate() {
                for (tmn, an) in tm.iter_mut().zip(a).take(3 - mi) {
                    *tmn = _mm512_fmadd_pd(*an, x[mi], *tmn);
                }
            }
        }
        k0 += 8;
    }
    // (loops, not `map`: a closure would not inherit the target feature)
    let mut out = Moments2 {
        sff: _mm512_reduce_add_pd(tff),
        ..Moments2::default()
    };
    for (o, t) in out.q.iter_mut().zip(&tq) {
        for (om, tm) in o.iter_mut().zip(t) {
            for (omn, tmn) in om.iter_mut().zip(tm) {
                *omn = _mm512_reduce_add_pd(*tmn);
            }
        }
    }
    for (o, t) in out.j.iter_mut().zip(&tj) {
        for (om, tm) in o.iter_mut().zip(t) {
            for (omn, tmn) in om.iter_mut().zip(tm) {
                *omn = _mm512_reduce_add_pd(*tmn);
            }
        }
    }
    out
}
