//! The per-iteration pass of higher-order IC-GN ([`crate::correlate::icgn::polynomial`], shape
//! orders 3 and 4) on a cubic B-spline, written once over [`Lanes`] ([`crate::simd`]): the
//! lanes of a vector are consecutive pixels of one subset row, in blocks of 16 columns.
//!
//! For the parameters `p` (u and v polynomials of degree N in `s = dx/h`, `t = dy/h`,
//! coefficients `c_ab` of `sᵃ tᵇ`) the pass evaluates `g` at every warped pixel and returns the
//! [`Sums`] of the scalar pass: with `g' = g − f_m` (the reference mean, which keeps the `f32`
//! sums free of cancellation), `Σ g'`, `Σ g'²`, `Σ f̃ g'` and `Σ J g'` for the rows
//! `J = (f_x sᵃ tᵇ, f_y sᵃ tᵇ)`, `a + b ≤ N`.
//!
//! Positions are offsets from the subset centre moved by the integer parts `⌊u⌋, ⌊v⌋`: the
//! displacement part `δx = ((R_N dx + R_{N−1}) dx + …) dx + R_0` is evaluated per row in `f32`
//! by Horner's rule, with the row's coefficients `R_a = Σ_b c_ab h^−(a+b) dyᵇ` (`R_0` less
//! `⌊u⌋`) formed in `f64` and rounded once, and the position is split exactly into
//! `⌊x⌋ = dx + ⌊δx⌋` (integers) and `x − ⌊x⌋ = δx − ⌊δx⌋`, so the offset `dx` adds no rounding
//! (a few 1e-7 px, of `δx`, against the ulp of `dx`, up to 2e-6 px, when `dx + δx` is rounded);
//! the same for `y` with v. Every lane's position (whatever its weight) is checked against the
//! interpolation range `[0.99, w − 1.99] x [0.99, h − 1.99]` before its taps are read; any
//! pixel outside ends the pass with `None`. Taps are read by
//! [`crate::correlate::simd::first_order`]'s sampler (contiguous loads, blends or gathers,
//! bit-identical); lanes of weight 0 are masked and add exact zeros.
//!
//! Sums are of `e = g' − φ`, `φ` the lane-packed `f̃` (`f32`): near a match `e` is the
//! residual, far smaller than `g'`, so the `f32` sums' rounding scales with the residual, not
//! with the signal (without it the fixed point moves by over 1e-6 px at orders 3 and 4). The
//! pass sums `Σ e`, `Σ e²`, `Σ φ e` and `Σ J e`, and adds the load's `f64` sums of `φ`:
//! `Σ g' = Σ e + Σ φ`, `Σ φ g' = Σ φ e + Σ φ²`, `Σ g'² = Σ e² + 2 Σ φ e + Σ φ²`,
//! `Σ J g' = Σ J e + Σ J φ`. Sums are `f32`, one running sum per pixel column of a 16-column
//! block: the rows are accumulated with the exact integer row weights `dyᵇ` only,
//! `S_b = Σ_rows (f_x e) dyᵇ` (`b = 0..=N`, and the same for `f_y`), and at the block's end the
//! column weights `dxᵃ` (exact integers too) once per column, `Σ_columns dxᵃ S_b`; the 16
//! columns are added by [`crate::simd::reduce`] in `f64`, where the scale `h^−(a+b)` is
//! applied. Every instruction set gives the same bits.

use crate::correlate::simd::first_order::sample_at;
use crate::correlate::subset2::warp_range;
use crate::correlate::subset_n::{SubsetN, MAX_ORDER, P, TERMS};
use crate::correlate::sums::Sums;
use crate::image::interp::{BSpline, MARGIN};
use crate::simd::vector_bits;
use crate::simd::{first_bits, reduce, Lanes, BLOCK};

/// Degree + 1 at most.
const D: usize = MAX_ORDER as usize + 1;

/// Running sums per column: `Σe`, `Σe²`, `Σφe`, then `S_b` for `f_x` and for `f_y`.
const ACC: usize = 3 + 2 * D;

/// Floating-point operations per subset pixel and iteration of [`pass`] at degree 4
/// (contiguous reads, as [`crate::correlate::simd::first_order::FLOPS_PER_PIXEL`]), counted
/// from the code with a fused multiply-add as 2: positions 16 (`δx`, `δy`: four FMAs each),
/// fractional parts 2, cubic weights 48, interpolation 35, `e = g − f_m − φ` 2, sums 25 (`Σe`
/// 1, `Σe²` 2, `Σφe` 2, `f_x e` and `f_y e` 1 each, their sums weighted by `dy⁰..⁴` 9 each);
/// the range check adds two adds (`dx + δx`, `dy + δy`). The per-block column weights and the 30 x 30 solve and update add a few % for a 31 px
/// subset.
#[allow(dead_code)] // the pass's arithmetic per pixel, for a floor bench of this order
pub const FLOPS_PER_PIXEL: usize = 128;

/// One higher-order IC-GN pass for the parameters `p` (layout of
/// [`crate::correlate::icgn::polynomial::P`]: u's coefficients, then v's from `TERMS`); `None`
/// when a warped pixel leaves the interpolation range. `reads` counts the read strategies
/// used, if given.
///
/// # Safety
/// The spline must be cubic. (Positions are checked here, so no condition on the warp.)
#[inline(always)]
pub unsafe fn pass<L: Lanes>(
    l: L,
    s: &SubsetN,
    g: &BSpline,
    p: &[f64; P],
    reads: Option<&mut [usize; 3]>,
) -> Option<Sums<P>> {
    // (the degree a compile-time constant: the loops over it unroll)
    if s.order == 3 {
        // SAFETY: the caller's precondition.
        unsafe { pass_n::<L, 3>(l, s, g, p, reads) }
    } else {
        assert_eq!(s.order, 4);
        // SAFETY: the caller's precondition.
        unsafe { pass_n::<L, 4>(l, s, g, p, reads) }
    }
}

/// [`pass`] at degree `N`.
///
/// # Safety
/// As [`pass`].
#[inline(always)]
unsafe fn pass_n<L: Lanes, const N: usize>(
    l: L,
    s: &SubsetN,
    g: &BSpline,
    p: &[f64; P],
    mut reads: Option<&mut [usize; 3]>,
) -> Option<Sums<P>> {
    const { assert!(MARGIN >= 3 && N < D) };
    let h = s.half as i32;
    let hf = f64::from(h);
    let side = 2 * s.half + 1;
    let nt = s.exps.len();
    debug_assert_eq!(nt, (N + 1) * (N + 2) / 2);
    let coeffs = g.coefficients();
    let stride = g.stride();
    let ptr = coeffs.as_ptr();
    // offsets from the centre moved by ⌊u⌋, ⌊v⌋ (as in the first- and second-order passes)
    let (iu, iv) = (p[0].floor(), p[TERMS].floor());
    // (a shift beyond 2^16 px cannot keep a subset inside a frame the i32 indices address)
    if !(iu.abs() <= 65536.0 && iv.abs() <= 65536.0) {
        return None;
    }
    let base = ((s.cy + MARGIN - 1) * stride + s.cx + MARGIN - 1) as i64
        + iv as i64 * stride as i64
        + iu as i64;
    let base = i32::try_from(base).ok()?;
    let (lo, wmax, hmax) = warp_range(g);
    let (x0, y0) = (s.cx as f64 + iu, s.cy as f64 + iv);
    let (lox, hix) = (l.splat((lo - x0) as f32), l.splat((wmax - x0) as f32));
    let (loy, hiy) = (l.splat((lo - y0) as f32), l.splat((hmax - y0) as f32));
    // c_ab h^−(a+b), per component
    let mut inv_h = [1.0f64; 2 * D];
    for k in 1..2 * D {
        inv_h[k] = inv_h[k - 1] / hf;
    }
    let mut cs = [[[0.0f64; D]; D]; 2];
    for (k, &(a, b)) in s.exps.iter().enumerate() {
        let (a, b) = (a as usize, b as usize);
        cs[0][a][b] = p[k] * inv_h[a + b];
        cs[1][a][b] = p[TERMS + k] * inv_h[a + b];
    }
    let iota = l.iota();
    let iota_i = l.iota_i();
    let fm = l.splat(s.fm as f32);
    let mask_of = |bits: u32| l.mask(bits);
    // Σe, Σe², Σφe, then [f_x, f_y] x monomials, over all blocks
    let mut tot = [l.zero_block(); 3 + 2 * TERMS];
    let per_block = BLOCK / L::W;
    let blocks = side.div_ceil(BLOCK);
    let mut b0 = 0;
    while b0 < side {
        let mut acc = [l.zero_block(); ACC];
        for j in 0..side {
            let dyi = j as i32 - h;
            let dy = f64::from(dyi);
            // dyᵇ, exact integers in f32 below 2^24
            let mut dyp = [l.splat(1.0); D];
            let mut dyb = 1.0f64;
            for e in dyp.iter_mut().skip(1).take(N) {
                dyb *= dy;
                *e = l.splat(dyb as f32);
            }
            // the row's coefficients R_a of u and v in dx
            let mut rows = [[l.splat(0.0); D]; 2];
            for (c, row) in rows.iter_mut().enumerate() {
                for (a, r) in row.iter_mut().enumerate().take(N + 1) {
                    let mut v = 0.0f64;
                    let mut dyb = 1.0f64;
                    for &cab in cs[c][a].iter().take(N - a + 1) {
                        v += cab * dyb;
                        dyb *= dy;
                    }
                    if a == 0 {
                        v -= if c == 0 { iu } else { iv };
                    }
                    *r = l.splat(v as f32);
                }
            }
            for v in 0..per_block {
                let k0 = b0 + v * L::W;
                if k0 >= side {
                    break;
                }
                let row_bits = first_bits((side - k0).min(L::W));
                let dxi = k0 as i32 - h;
                let dxv = l.add(iota, l.splat(dxi as f32));
                let (mut hx, mut hy) = (rows[0][N], rows[1][N]);
                for a in (0..N).rev() {
                    hx = l.fma(hx, dxv, rows[0][a]);
                    hy = l.fma(hy, dxv, rows[1][a]);
                }
                let ox = l.add(dxv, hx);
                let oy = l.add(dyp[1], hy);
                // ordered comparisons: a NaN position fails too; every pixel of the square is
                // checked, whatever its weight
                let inside = l.within_bits(ox, lox, hix) & l.within_bits(oy, loy, hiy) & row_bits;
                if inside != row_bits {
                    return None;
                }
                // the vector's pixels of weight 1
                let bits = vector_bits::<L>(s.lane_masks[j * blocks + b0 / BLOCK], v);
                if bits == 0 {
                    continue;
                }
                // the exact split of the positions: ⌊x⌋ = dx + ⌊δx⌋, x − ⌊x⌋ = δx − ⌊δx⌋
                let (fhx, fhy) = (l.floor(hx), l.floor(hy));
                let ixv = l.add_i(l.add_i(iota_i, l.splat_i(dxi)), fhx);
                let iyv = l.add_i(l.splat_i(dyi), fhy);
                let (tx, ty) = (l.sub(hx, l.to_f32(fhx)), l.sub(hy, l.to_f32(fhy)));
                // SAFETY: every lane in `bits` (lane 0 included) lies in the range checked
                // above (the split position is within 2e-6 px of the checked one), so its taps
                // and the blend's neighbourhood are inside the margin-padded coefficients
                // (MARGIN >= 3).
                let (val, kind) =
                    unsafe { sample_at(l, ptr, base, stride, k0, bits, (ixv, tx), (iyv, ty)) };
                if let Some(r) = reads.as_deref_mut() {
                    r[kind as usize] += 1;
                }
                let o = j * s.lanes + k0;
                assert!(
                    o + L::W <= s.vf.len()
                        && s.vfx.len() == s.vf.len()
                        && s.vfy.len() == s.vf.len()
                );
                // SAFETY: o..o + W is inside each packed array (asserted; rows are padded to
                // `lanes`, a multiple of 16).
                let (fv, fxv, fyv) = unsafe {
                    (
                        l.load(s.vf.as_ptr().add(o)),
                        l.load(s.vfx.as_ptr().add(o)),
                        l.load(s.vfy.as_ptr().add(o)),
                    )
                };
                // e = g − f_m − φ, 0 at the lanes of weight 0 (φ is 0 there)
                let e = l.sub(l.keep(mask_of(bits), l.sub(val, fm)), fv);
                let mut t = [l.splat(0.0); ACC];
                t[0] = l.add(acc[0].as_ref()[v], e);
                t[1] = l.fma(e, e, acc[1].as_ref()[v]);
                t[2] = l.fma(fv, e, acc[2].as_ref()[v]);
                let (ax, ay) = (l.mul(fxv, e), l.mul(fyv, e));
                t[3] = l.add(acc[3].as_ref()[v], ax);
                t[3 + D] = l.add(acc[3 + D].as_ref()[v], ay);
                for b in 1..N + 1 {
                    t[3 + b] = l.fma(ax, dyp[b], acc[3 + b].as_ref()[v]);
                    t[3 + D + b] = l.fma(ay, dyp[b], acc[3 + D + b].as_ref()[v]);
                }
                for k in (0..4 + N).chain(3 + D..4 + D + N) {
                    acc[k].as_mut()[v] = t[k];
                }
            }
        }
        // column weights per lane: Σ_columns dxᵃ S_b
        for v in 0..per_block {
            let k0 = b0 + v * L::W;
            if k0 >= side {
                break;
            }
            let dxv = l.add(iota, l.splat((k0 as i32 - h) as f32));
            let mut dxp = [l.splat(1.0); D];
            for a in 1..N + 1 {
                dxp[a] = l.mul(dxp[a - 1], dxv);
            }
            for k in 0..3 {
                let t = l.add(tot[k].as_ref()[v], acc[k].as_ref()[v]);
                tot[k].as_mut()[v] = t;
            }
            for c in 0..2 {
                for (k, &(a, b)) in s.exps.iter().enumerate().take(nt) {
                    let (a, b) = (a as usize, b as usize);
                    let sb = acc[3 + c * D + b].as_ref()[v];
                    let o = 3 + c * TERMS + k;
                    let t = if a == 0 {
                        l.add(tot[o].as_ref()[v], sb)
                    } else {
                        l.fma(sb, dxp[a], tot[o].as_ref()[v])
                    };
                    tot[o].as_mut()[v] = t;
                }
            }
        }
        b0 += BLOCK;
    }
    // back from e to g' = e + φ with the load's f64 sums of φ
    let mut sjg = [0.0f64; P];
    for c in 0..2 {
        for (k, &(a, b)) in s.exps.iter().enumerate() {
            let o = c * TERMS + k;
            sjg[o] = reduce(l, &tot[3 + o]) * inv_h[(a + b) as usize] + s.sum_jvf[o];
        }
    }
    let (se, see, sfe) = (reduce(l, &tot[0]), reduce(l, &tot[1]), reduce(l, &tot[2]));
    let (sv, sv2) = s.sum_vf;
    Some(Sums {
        sg: se + sv,
        sgg: see + 2.0 * sfe + sv2,
        sfg: sfe + sv2,
        sjg,
    })
}
