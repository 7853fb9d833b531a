//! The per-iteration pass of second-order IC-GN ([`crate::correlate::icgn::second_order`]) on a
//! cubic B-spline, written once over [`Lanes`] ([`crate::simd`]): the lanes of a vector are
//! consecutive pixels of one subset row, in blocks of 16 columns.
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
//! Lanes of weight 0 ([`Subset2::lane_masks`]) are masked as in the first-order pass: the load
//! stores zeros there and leaves them out of the moments, and the pass reads no taps for them
//! and adds exact zeros (a vector with none of weight 1 is skipped), after checking their
//! positions against the range with the rest of the row.
//!
//! Sums are `f32`, one running sum per pixel column of a 16-column block (at most one term per
//! row): the block's rows are accumulated with the per-row weights `1, dy, dy²` only, as
//! `S_k = Σ_rows (f_x g') dyᵏ` (and the same for `f_y`), and at the block's end the column
//! weights are applied once per column: `Σ f_x g' q = (ΣS₀, Σ dx S₀, ΣS₁, ½Σ dx² S₀, Σ dx S₁,
//! ½ΣS₂)`. The 16 columns are added at the end by [`crate::simd::reduce`], so every
//! instruction set gives the same bits.

use crate::correlate::simd::first_order::{residual, Taps};
use crate::correlate::subset2::{warp_range, Subset2, Sums2};
use crate::image::interp::{BSpline, MARGIN};
use crate::simd::vector_bits;
use crate::simd::{first_bits, reduce, Lanes, BLOCK};

/// Floating-point operations per subset pixel and iteration of [`pass`] (contiguous reads, as
/// [`crate::correlate::simd::first_order::FLOPS_PER_PIXEL`]), counted from the code with a fused multiply-add as 2:
/// positions 10 (`x`, `y`: two FMAs and an add each), range check 0 (compares), fractional parts
/// 2, cubic weights 48, interpolation 35 (5 four-term dot products; a blended chunk adds a sixth,
/// 7 more), `g − f_m` 1, sums 17 (`Σg'`, `Σg'²`, `Σf̃g'`, `f_x g'`, `f_y g'` and their sums
/// weighted by 1, dy, dy²). The per-chunk column weights and the 12 x 12 solve and update add
/// under 2 % for a 15 px subset.
#[allow(dead_code)] // the pass's arithmetic per pixel, for a floor bench of this order
pub const FLOPS_PER_PIXEL: usize = 113;

/// One second-order IC-GN pass for the warp `p`; `None` when a warped pixel leaves the
/// interpolation range. `reads` counts the read strategies used, if given.
///
/// # Safety
/// The spline must be cubic. (Positions are checked here, so no condition on the warp.)
#[inline(always)]
pub unsafe fn pass<L: Lanes>(
    l: L,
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
    let (lox, hix) = (l.splat((lo - x0) as f32), l.splat((wmax - x0) as f32));
    let (loy, hiy) = (l.splat((lo - y0) as f32), l.splat((hmax - y0) as f32));
    let iota = l.iota();
    let (uxx, vxx) = (l.splat((0.5 * p[3]) as f32), l.splat((0.5 * p[9]) as f32));
    let fm = l.splat(s.fm as f32);
    let half = l.splat(0.5);
    // Σg', Σg'², Σf̃g', then [f_x, f_y] x q over all blocks
    let mut tot = [l.zero_block(); 15];
    let per_block = BLOCK / L::W;
    let blocks = side.div_ceil(BLOCK);
    let mut b0 = 0;
    while b0 < side {
        // Σg', Σg'², Σf̃g', then f_x g' and f_y g' weighted by 1, dy, dy²
        let mut acc = [l.zero_block(); 9];
        for j in 0..side {
            let dy = f64::from(j as i32 - h);
            let dyv = l.splat(dy as f32);
            let dy2v = l.splat((dy * dy) as f32);
            let row_u = l.splat((fu + p[2] * dy + 0.5 * p[5] * dy * dy) as f32);
            let row_ux = l.splat((p[1] + p[4] * dy) as f32);
            let row_v = l.splat((fv + p[8] * dy + 0.5 * p[11] * dy * dy) as f32);
            let row_vx = l.splat((p[7] + p[10] * dy) as f32);
            for v in 0..per_block {
                let k0 = b0 + v * L::W;
                if k0 >= side {
                    break;
                }
                let row_bits = first_bits((side - k0).min(L::W));
                let dxv = l.add(iota, l.splat((k0 as i32 - h) as f32));
                let ox = l.add(dxv, l.fma(l.fma(uxx, dxv, row_ux), dxv, row_u));
                let oy = l.add(dyv, l.fma(l.fma(vxx, dxv, row_vx), dxv, row_v));
                // ordered comparisons: a NaN position fails too; every pixel of the square is
                // checked, whatever its weight
                let inside = l.within_bits(ox, lox, hix) & l.within_bits(oy, loy, hiy) & row_bits;
                if inside != row_bits {
                    return None;
                }
                // the vector's pixels of weight 1 (all of the row's without exclusions)
                let bits = vector_bits::<L>(s.lane_masks[j * blocks + b0 / BLOCK], v);
                if bits == 0 {
                    continue;
                }
                let taps = Taps { ptr, base, stride };
                let packed = [&s.vf[..], &s.vfx[..], &s.vfy[..]];
                // SAFETY: every lane in `bits` (lane 0 included) lies in the range checked
                // above, so its taps and the blend's neighbourhood are inside the
                // margin-padded coefficients (MARGIN >= 3); rows are padded to `lanes`.
                let [gp, fv, fxv, fyv] = unsafe {
                    residual(
                        l,
                        taps,
                        k0,
                        bits,
                        (ox, oy),
                        fm,
                        packed,
                        j * s.lanes + k0,
                        &mut reads,
                    )
                };
                let t0 = l.add(acc[0].as_ref()[v], gp);
                let t1 = l.fma(gp, gp, acc[1].as_ref()[v]);
                let t2 = l.fma(fv, gp, acc[2].as_ref()[v]);
                let ax = l.mul(fxv, gp);
                let t3 = l.add(acc[3].as_ref()[v], ax);
                let t4 = l.fma(ax, dyv, acc[4].as_ref()[v]);
                let t5 = l.fma(ax, dy2v, acc[5].as_ref()[v]);
                let ay = l.mul(fyv, gp);
                let t6 = l.add(acc[6].as_ref()[v], ay);
                let t7 = l.fma(ay, dyv, acc[7].as_ref()[v]);
                let t8 = l.fma(ay, dy2v, acc[8].as_ref()[v]);
                for (k, t) in [t0, t1, t2, t3, t4, t5, t6, t7, t8].into_iter().enumerate() {
                    acc[k].as_mut()[v] = t;
                }
            }
        }
        // column weights per lane: q = (1, dx, dy, ½dx², dx dy, ½dy²)
        for v in 0..per_block {
            let k0 = b0 + v * L::W;
            if k0 >= side {
                break;
            }
            let dxv = l.add(iota, l.splat((k0 as i32 - h) as f32));
            let hdx2 = l.mul(half, l.mul(dxv, dxv));
            for k in 0..3 {
                let t = l.add(tot[k].as_ref()[v], acc[k].as_ref()[v]);
                tot[k].as_mut()[v] = t;
            }
            for c in 0..2 {
                let (s0, s1, s2) = (
                    acc[3 + 3 * c].as_ref()[v],
                    acc[4 + 3 * c].as_ref()[v],
                    acc[5 + 3 * c].as_ref()[v],
                );
                let k = 3 + 6 * c;
                let t = [
                    l.add(tot[k].as_ref()[v], s0),
                    l.fma(s0, dxv, tot[k + 1].as_ref()[v]),
                    l.add(tot[k + 2].as_ref()[v], s1),
                    l.fma(s0, hdx2, tot[k + 3].as_ref()[v]),
                    l.fma(s1, dxv, tot[k + 4].as_ref()[v]),
                    l.fma(s2, half, tot[k + 5].as_ref()[v]),
                ];
                for (d, t) in t.into_iter().enumerate() {
                    tot[k + d].as_mut()[v] = t;
                }
            }
        }
        b0 += BLOCK;
    }
    let mut r = [0.0f64; 15];
    for (r, b) in r.iter_mut().zip(&tot) {
        *r = reduce(l, b);
    }
    Some(Sums2 {
        sg: r[0],
        sgg: r[1],
        sfg: r[2],
        sjg: std::array::from_fn(|k| r[3 + k]),
    })
}
