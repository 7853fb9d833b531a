//! The per-iteration pass of IC-GN on a cubic B-spline and the subset load, written once over
//! [`Lanes`] (AVX2 + FMA, AVX-512F, NEON or scalar, [`crate::simd`]): the lanes of a vector are
//! consecutive pixels of one subset row, in blocks of 16 columns.
//!
//! For the warp `p` the pass evaluates `g` at every warped pixel of the subset and returns, with
//! `g' = g − f_m` (the reference mean, which keeps the `f32` sums free of cancellation),
//! `Σ g'`, `Σ g'²`, `Σ f̃ g'` and `Σ J g'` for the six steepest-descent rows
//! `J = (f_x, f_x dx, f_x dy, f_y, f_y dx, f_y dy)` ([`crate::correlate::subset`]). One vector of
//! columns is summed over all rows at a time, with the row weights `1, dy` only
//! (`S_k = Σ_rows f_x g' dyᵏ`); the column weight `dx` is applied once per column at the end
//! (`Σ f_x g' dx = Σ_columns dx S₀`). Each of the 16 columns of a block has its own `f32` sums,
//! added over the blocks, then across the 16 columns by [`crate::simd::reduce`], so every
//! instruction set gives the same bits.
//!
//! Positions are offsets from the subset centre moved by the integer parts `⌊u⌋, ⌊v⌋`,
//! `x = dx + (u_x dx + u_y dy + {u})` and `y = dy + (v_x dx + v_y dy + {v})`, in `f32`: the
//! rounding is under 4e-6 px for subsets up to 61 px and does not depend on the integer shift.
//! The tap reads use the structure of a near-identity warp: along a row, lane `l` has
//! `floor(x) = e₀ + l + e_l` and `floor(y) = f₀ + f_l`. When every `e_l` and `f_l` is 0 each of the
//! 16 taps is one contiguous load; when they are 0 or 1 the 5 x 5 contiguous loads around the
//! vector are blended per lane; larger spreads (strong rotation or strain) use gathers. The three
//! give bit-identical values: every lane combines its own 16 coefficients in the same order,
//! `Σ_r w_y[r] (Σ_c w_x[c] c_rc)`, with fused multiply-adds. The reads are [`sample`], shared
//! with the second-order pass ([`crate::correlate::simd::second_order`]).
//!
//! Lanes outside the subset row or of weight 0 are masked: they read coefficients (the
//! contiguous loads may run up to [`crate::image::interp::TAIL`] values past the last tap, into
//! the spline's tail padding) but add exact zeros to every sum.

use crate::correlate::subset::Subset;
use crate::correlate::sums::Sums;
use crate::field::Warp;
use crate::image::interp::{BSpline, MARGIN};
use crate::simd::{reduce, vector_bits, Lanes, BLOCK};

/// Floating-point operations per subset pixel and iteration of [`pass`] (contiguous reads),
/// counted from the code with a fused multiply-add as 2: positions 6 (`x`, `y`: an FMA and an
/// add each), fractional parts 2, cubic weights 48 (8 weights, 3 FMAs each), interpolation 35
/// (5 four-term dot products: a multiply and 3 FMAs), `g − f_m` 1, sums 13 (`Σg'` 1, `Σg'²` 2,
/// `Σf̃g'` 2, `f_x g'` and `f_y g'` 1 each, their sums with the row weights `1, dy` 3 each).
/// The column weights, the 6 x 6 solve and the warp update add about 200 per iteration and
/// point, about 1 % for a 15 px subset.
pub const FLOPS_PER_PIXEL: usize = 105;

/// Which tap-read strategy a vector used (for tests and counters).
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

const A3: [f32; 4] = [-1.0 / 6.0, 0.5, -0.5, 1.0 / 6.0];
const A2: [f32; 4] = [0.5, -1.0, 0.5, 0.0];
const A1: [f32; 4] = [-0.5, 0.0, 0.5, 0.0];
const A0: [f32; 4] = [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0];

/// Cubic B-spline weights of the taps −1..=2 for fractional parts `t`.
#[inline(always)]
fn weights<L: Lanes>(l: L, t: L::F) -> [L::F; 4] {
    let mut w = [l.splat(0.0); 4];
    for i in 0..4 {
        let a = l.fma(l.splat(A3[i]), t, l.splat(A2[i]));
        let a = l.fma(a, t, l.splat(A1[i]));
        w[i] = l.fma(a, t, l.splat(A0[i]));
    }
    w
}

/// The spread of the lanes' integer values `v` (in `bits`) about lane 0: `Some((min, sel))`
/// when they take at most two consecutive values, `min` and `min + 1`, with `sel` the lanes at
/// `min + 1`; `None` for a wider spread.
#[inline(always)]
fn spread<L: Lanes>(l: L, bits: u32, v: L::I) -> Option<(i32, u32)> {
    let v0 = l.first_i(v);
    let d = l.sub_i(v, l.splat_i(v0));
    let at0 = l.eq_bits(d, l.splat_i(0)) & bits;
    if at0 == bits {
        return Some((v0, 0));
    }
    let up = l.eq_bits(d, l.splat_i(1)) & bits;
    if at0 | up == bits {
        return Some((v0, up));
    }
    let down = l.eq_bits(d, l.splat_i(-1)) & bits;
    if at0 | down == bits {
        return Some((v0 - 1, at0));
    }
    None
}

/// `Σ_c w[c] v[c]` in a fixed order.
#[inline(always)]
fn dot4<L: Lanes>(l: L, w: &[L::F; 4], v: [L::F; 4]) -> L::F {
    let s = l.mul(w[0], v[0]);
    let s = l.fma(w[1], v[1], s);
    let s = l.fma(w[2], v[2], s);
    l.fma(w[3], v[3], s)
}

/// The cubic B-spline interpolant at the lanes' positions `(ox, oy)` (offsets from the point
/// whose tap (−1, −1) has coefficient index `base`; lane `l` is subset column `k0 + l`), for the
/// lanes in `bits` (the others are 0), and the read strategy used ([module docs](self)).
///
/// # Safety
/// `bits` must not be empty; `ptr` must point to cubic coefficients of row length `stride`
/// followed by [`crate::image::interp::TAIL`] readable values; for every lane in `bits` the
/// taps of its position, and the 5 x 5 neighbourhood a blend reads (the union of the lanes' taps
/// extended by one column and row), must lie inside the coefficients: true for positions in
/// `[0.99, w − 1.99] x [0.99, h − 1.99]` with the margin of 3; and lane 0's position must be
/// such a position too, or lie on the same subset row between in-range lanes.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn sample<L: Lanes>(
    l: L,
    ptr: *const f32,
    base: i32,
    stride: usize,
    k0: usize,
    bits: u32,
    ox: L::F,
    oy: L::F,
) -> (L::F, Reads) {
    let ixv = l.floor(ox);
    let iyv = l.floor(oy);
    let (tx, ty) = (l.sub(ox, l.to_f32(ixv)), l.sub(oy, l.to_f32(iyv)));
    // SAFETY: the caller's precondition, for the positions (ixv + tx, iyv + ty) = (ox, oy).
    unsafe { sample_at(l, ptr, base, stride, k0, bits, (ixv, tx), (iyv, ty)) }
}

/// [`sample`] at the positions given as integer and fractional parts, `(ix + tx, iy + ty)`
/// (`0 ≤ t < 1`), for a caller that forms them apart (the higher-order pass, whose integer
/// offsets are exact): the same reads and the same arithmetic from there on.
///
/// # Safety
/// As [`sample`], for the positions `(ix + tx, iy + ty)`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn sample_at<L: Lanes>(
    l: L,
    ptr: *const f32,
    base: i32,
    stride: usize,
    k0: usize,
    bits: u32,
    (ixv, tx): (L::I, L::F),
    (iyv, ty): (L::I, L::F),
) -> (L::F, Reads) {
    let stride_i = stride as i32;
    let wx = weights(l, tx);
    let wy = weights(l, ty);
    let mask = l.mask(bits);
    // column of lane l's first tap, minus l: constant along a row of a pure shift
    let ex = l.sub_i(ixv, l.add_i(l.iota_i(), l.splat_i(k0 as i32)));
    let (ex_sel, ey_sel) = (spread(l, bits, ex), spread(l, bits, iyv));
    if let (Some((emin, esel)), Some((fmin, fsel))) = (ex_sel, ey_sel) {
        // lane l reads row0 + r·stride + c + l (+1 column where esel, +1 row where fsel)
        let off = base + fmin * stride_i + emin + k0 as i32;
        // SAFETY: off + l is lane l's tap (−1, −1) or one column/row before it, inside the
        // coefficients by the precondition; lanes past the last in `bits` read into the tail.
        let row0 = unsafe { ptr.offset(off as isize) };
        if esel == 0 && fsel == 0 {
            let mut rows = [l.splat(0.0); 4];
            for (r, row) in rows.iter_mut().enumerate() {
                // SAFETY: as above.
                let v = unsafe {
                    let q = row0.add(r * stride);
                    [
                        l.load(q),
                        l.load(q.add(1)),
                        l.load(q.add(2)),
                        l.load(q.add(3)),
                    ]
                };
                *row = dot4(l, &wx, v);
            }
            (l.keep(mask, dot4(l, &wy, rows)), Reads::Contiguous)
        } else {
            let (es, fs) = (l.mask(esel), l.mask(fsel));
            let mut rows = [l.splat(0.0); 5];
            for (r, row) in rows.iter_mut().enumerate() {
                // SAFETY: as above; the extra column and row stay within the 5 x 5
                // neighbourhood of each lane's taps, inside the margin.
                let v = unsafe {
                    let q = row0.add(r * stride);
                    [
                        l.load(q),
                        l.load(q.add(1)),
                        l.load(q.add(2)),
                        l.load(q.add(3)),
                        l.load(q.add(4)),
                    ]
                };
                let x = [
                    l.select(es, v[0], v[1]),
                    l.select(es, v[1], v[2]),
                    l.select(es, v[2], v[3]),
                    l.select(es, v[3], v[4]),
                ];
                *row = dot4(l, &wx, x);
            }
            let y = [
                l.select(fs, rows[0], rows[1]),
                l.select(fs, rows[1], rows[2]),
                l.select(fs, rows[2], rows[3]),
                l.select(fs, rows[3], rows[4]),
            ];
            (l.keep(mask, dot4(l, &wy, y)), Reads::Blended)
        }
    } else {
        let idx = l.add_i(
            l.splat_i(base),
            l.add_i(l.mul_i(iyv, l.splat_i(stride_i)), ixv),
        );
        let mut rows = [l.splat(0.0); 4];
        for (r, row) in rows.iter_mut().enumerate() {
            let mut v = [l.splat(0.0); 4];
            for (c, vc) in v.iter_mut().enumerate() {
                let o = l.add_i(idx, l.splat_i(r as i32 * stride_i + c as i32));
                // SAFETY: lanes in `bits` index their own taps, inside the coefficients.
                *vc = unsafe { l.gather(ptr, o, mask) };
            }
            *row = dot4(l, &wx, v);
        }
        (dot4(l, &wy, rows), Reads::Gathered)
    }
}

/// Where a cubic spline's coefficients are: the first one, the index of tap (−1, −1) of the
/// pixel the offsets start from, and the row length.
#[derive(Clone, Copy)]
pub(crate) struct Taps {
    pub(crate) ptr: *const f32,
    pub(crate) base: i32,
    pub(crate) stride: usize,
}

/// One vector of a pass: `g' = g − f_m` at the lanes' positions `(ox, oy)` ([`sample`]; 0
/// outside `bits`), and the reference's lane-packed `f̃`, `f_x`, `f_y` (`packed`) at offset `o`;
/// the read strategy is counted in `reads`, if given.
///
/// # Safety
/// As [`sample`]; and `o + W` must not exceed the packed arrays' length.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn residual<L: Lanes>(
    l: L,
    taps: Taps,
    k0: usize,
    bits: u32,
    (ox, oy): (L::F, L::F),
    fm: L::F,
    packed: [&[f32]; 3],
    o: usize,
    reads: &mut Option<&mut [usize; 3]>,
) -> [L::F; 4] {
    // SAFETY: the caller's precondition.
    let (val, kind) = unsafe { sample(l, taps.ptr, taps.base, taps.stride, k0, bits, ox, oy) };
    if let Some(r) = reads.as_deref_mut() {
        r[kind as usize] += 1;
    }
    let gp = l.keep(l.mask(bits), l.sub(val, fm));
    assert!(packed.iter().all(|p| o + L::W <= p.len()));
    // SAFETY: o..o + W is inside each packed array (asserted).
    unsafe {
        [
            gp,
            l.load(packed[0].as_ptr().add(o)),
            l.load(packed[1].as_ptr().add(o)),
            l.load(packed[2].as_ptr().add(o)),
        ]
    }
}

/// One IC-GN pass for the warp `p`; `reads` counts the strategies used, if given.
///
/// # Safety
/// The spline must be cubic, and the corners of the warped subset must lie in
/// `[0.99, w − 1.99] x [0.99, h − 1.99]` (then every pixel of it does, and all taps, including
/// the blend's extra row and column, fall inside the coefficient margin).
#[inline(always)]
pub unsafe fn pass<L: Lanes>(
    l: L,
    s: &Subset,
    g: &BSpline,
    p: &Warp,
    mut reads: Option<&mut [usize; 3]>,
) -> Sums {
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
    let iota = l.iota();
    let (ux, vx) = (l.splat(p.ux as f32), l.splat(p.vx as f32));
    let fm = l.splat(s.fm as f32);
    // totals per column of a block: Σg', Σg'², Σf̃g', then Σ f_x g' (1, dx, dy), Σ f_y g' (…)
    let mut tot = [l.zero_block(); 9];
    let blocks = side.div_ceil(BLOCK);
    let per_block = BLOCK / L::W;
    // one column vector at a time (its sums stay in registers), all rows
    for b in 0..blocks {
        for v in 0..per_block {
            let k0 = b * BLOCK + v * L::W;
            if k0 >= side {
                break;
            }
            let dxv = l.add(iota, l.splat((k0 as i32 - h) as f32));
            let mut acc = [l.splat(0.0); 7];
            for j in 0..side {
                // the vector's pixels of weight 1 (none past the row)
                let bits = vector_bits::<L>(s.lane_masks[j * blocks + b], v);
                if bits == 0 {
                    continue;
                }
                let dy = j as i32 - h;
                let dyv = l.splat(dy as f32);
                let row_u = l.splat((fu + p.uy * f64::from(dy)) as f32);
                let row_v = l.splat((fv + p.vy * f64::from(dy)) as f32);
                let ox = l.add(dxv, l.fma(ux, dxv, row_u));
                let oy = l.add(dyv, l.fma(vx, dxv, row_v));
                let taps = Taps { ptr, base, stride };
                let packed = [&s.vf[..], &s.vfx[..], &s.vfy[..]];
                // SAFETY: the corner precondition keeps every lane's taps inside the margin.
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
                acc[0] = l.add(acc[0], gp);
                acc[1] = l.fma(gp, gp, acc[1]);
                acc[2] = l.fma(fv, gp, acc[2]);
                let ax = l.mul(fxv, gp);
                acc[3] = l.add(acc[3], ax);
                acc[4] = l.fma(ax, dyv, acc[4]);
                let ay = l.mul(fyv, gp);
                acc[5] = l.add(acc[5], ay);
                acc[6] = l.fma(ay, dyv, acc[6]);
            }
            // the column weights, once per column: Σ f_x g' dx = Σ_columns dx Σ_rows f_x g'
            let t = [
                acc[0],
                acc[1],
                acc[2],
                acc[3],
                l.mul(acc[3], dxv),
                acc[4],
                acc[5],
                l.mul(acc[5], dxv),
                acc[6],
            ];
            for (tk, t) in tot.iter_mut().zip(t) {
                tk.as_mut()[v] = l.add(tk.as_ref()[v], t);
            }
        }
    }
    let mut r = [0.0f64; 9];
    for (r, b) in r.iter_mut().zip(&tot) {
        *r = reduce(l, b);
    }
    Sums {
        sg: r[0],
        sgg: r[1],
        sfg: r[2],
        sjg: [r[3], r[4], r[5], r[6], r[7], r[8]],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::icgn::first_order::{solve, solve_cubic_f64, Stopping};
    use crate::correlate::testing::{isas, Frames, Pass1};
    use crate::simd::Isa;

    fn warps() -> Vec<Warp> {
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
        vec![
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
            // (4 lanes spread over 3 rows only past about 30°)
            rot(40.0),
        ]
    }

    /// Every instruction set's pass against the scalar `f64` pass, for warps that use each read
    /// strategy, subsets 7..33 px, with and without excluded pixels: sums agree to `f32`
    /// precision; and every variant gives the bits of the scalar variant.
    #[test]
    fn every_variant_matches_the_scalar_pass() {
        let fr = Frames::affine(140, 120);
        let (refs, ds) = (fr.refs(), &fr.ds);
        for isa in isas() {
            let mut reads = [0usize; 3];
            let mut worst: f64 = 0.0;
            for half in [3, 7, 10, 16] {
                let side = 2 * half + 1;
                let mut s = Subset::with_isa(half, isa);
                let mut s0 = Subset::with_isa(half, Isa::Scalar);
                // a diagonal band of excluded pixels, or none
                let band: Vec<bool> = (0..side * side)
                    .map(|k| (k / side + k % side) % 7 == 3)
                    .collect();
                for (cx, cy) in [(40, 40), (70, 60), (95, 75)] {
                    for ex in [None, Some(&band[..])] {
                        s.load_weighted(&refs, cx, cy, 1e-5, ex).unwrap();
                        s0.load_weighted(&refs, cx, cy, 1e-5, ex).unwrap();
                        assert_eq!(s.vf, s0.vf, "{isa}: load");
                        assert_eq!(s.chol, s0.chol, "{isa}: load");
                        for w in &warps() {
                            let a = isa.run(Pass1 {
                                s: &s,
                                g: ds,
                                p: *w,
                                reads: &mut reads,
                            });
                            let z = Isa::Scalar.run(Pass1 {
                                s: &s0,
                                g: ds,
                                p: *w,
                                reads: &mut [0; 3],
                            });
                            assert_eq!(a, z, "{isa}: half {half} warp {w:?}");
                            let b = crate::correlate::icgn::first_order::scalar_pass(
                                &s,
                                w,
                                |x, y| unsafe {
                                    // SAFETY: every warp keeps the subset well inside.
                                    ds.cubic_unchecked(x, y)
                                },
                            );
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
            }
            eprintln!(
                "{isa}: read strategies used {reads:?}; worst relative sum difference {worst:.2e}"
            );
            // (one lane is always a contiguous read)
            if isa.lanes() > 1 {
                assert!(reads.iter().all(|&n| n > 0), "{isa}: {reads:?}");
            } else {
                assert!(reads[0] > 0 && reads[1] + reads[2] == 0, "{isa}: {reads:?}");
            }
            assert!(worst < 2e-5, "{isa}: {worst}");
        }
    }

    /// The vector load against the `f64` moments, all subset sizes in use, on every variant.
    #[test]
    fn every_variant_loads_the_f64_moments() {
        let fr = Frames::affine(140, 120);
        let refs = fr.refs();
        for isa in isas() {
            let mut worst: f64 = 0.0;
            for half in [3, 7, 10, 15, 30] {
                let mut s = Subset::with_isa(half, isa);
                for (cx, cy) in [(31, 31), (70, 60), (100, 88)] {
                    s.cx = cx;
                    s.cy = cy;
                    let b = s.moments::<false>(&refs);
                    let (f0, fx) = (s.f0.clone(), s.fx.clone());
                    let a = isa.run(super::super::super::subset::tests_load_kernel(
                        &mut s, &refs,
                    ));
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
                        worst =
                            worst.max(rel(a.sjf[k] - fm * a.sj[k], b.sjf[k] - fm * b.sj[k], scale));
                    }
                }
            }
            eprintln!("{isa}: worst relative moment difference {worst:.2e}");
            assert!(worst < 1e-5, "{isa}: {worst}");
        }
    }

    /// Solved displacements on every variant: the same bits as the scalar variant, and within
    /// 2e-5 px of the `f64` scalar path.
    #[test]
    fn every_variant_solves_as_the_f64_path() {
        let fr = Frames::affine(140, 120);
        let (refs, ds) = (fr.refs(), &fr.ds);
        let stop = Stopping {
            tolerance: 1e-5,
            max_iterations: 60,
            min_zncc: 0.9,
        };
        let mut s0 = Subset::with_isa(7, Isa::Scalar);
        for isa in isas() {
            let mut s = Subset::with_isa(7, isa);
            let mut n = 0;
            for cy in (20..100).step_by(13) {
                for cx in (20..120).step_by(11) {
                    s.load(&refs, cx, cy, 1e-4).unwrap();
                    s0.load(&refs, cx, cy, 1e-4).unwrap();
                    let a = solve(&s, ds, Warp::ZERO, &stop);
                    let z = solve(&s0, ds, Warp::ZERO, &stop);
                    let b = solve_cubic_f64(&s, ds, Warp::ZERO, &stop);
                    assert!(a.is_ok() && b.is_ok());
                    assert_eq!(format!("{a:?}"), format!("{z:?}"), "{isa}");
                    assert!(
                        (a.warp.u - b.warp.u).abs() < 2e-5 && (a.warp.v - b.warp.v).abs() < 2e-5,
                        "{isa}: {a:?} vs {b:?}"
                    );
                    n += 1;
                }
            }
            eprintln!("{isa}: {n} solves compared");
            assert!(n > 50);
        }
    }
}
