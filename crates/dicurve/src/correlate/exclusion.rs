//! Which pixels a subset leaves out, as maps of codes over a frame (0: the pixel has weight 1).
//!
//! The reference's map ([`exclusion_map`]) marks saturated pixels (at full scale) and their
//! 8-neighbours, pixels outside the mask and the plain regions of the frame
//! ([`super::plain`]); the deformed frame's ([`deformed_map`]) marks its saturated and plain
//! pixels. A deformed-frame exclusion reaches a subset through the solved warp
//! ([`mark_deformed`]): a subset pixel whose warped position has such a pixel among its four
//! neighbours is left out too, and [`warped_box`] tells cheaply (from the map's summed-area
//! table, [`super::occupancy`]) whether the warped subset can meet one at all.

use super::context::Ctx;
use super::occupancy::Occupancy;
use super::plain::{plain_regions_with, PlainScratch, PLAIN_FIELD, PLAIN_PATCH};
use super::{CorrelateOptions, Mask};
use crate::image::Image;
use rayon::prelude::*;

/// Reasons for a reference pixel's weight 0: saturated (at full scale; in the deformed map also
/// what counts against the valid share), outside the mask, in a gap-sized plain region, next to
/// a saturated pixel, in a subset-sized plain region (a patch), in a plain region that holds a
/// largest-subset square (a patch too, where no subset grows). The pre-check counts them in
/// this order (`code − 1`).
pub(super) const EX_SATURATED: u8 = 1;
pub(super) const EX_MASK: u8 = 2;
pub(super) const EX_PLAIN: u8 = 3;
pub(super) const EX_NEAR_SATURATED: u8 = 4;
pub(super) const EX_PATCH: u8 = 5;
pub(super) const EX_FIELD: u8 = 6;

/// Whether an exclusion code is a plain region's (gap, patch or field).
pub(super) fn is_plain(code: u8) -> bool {
    matches!(code, EX_PLAIN | EX_PATCH | EX_FIELD)
}

/// The side (px, odd) of the square a plain region must hold for no subset to grow in it
/// ([`super::plain::PLAIN_FIELD`]): half the largest subset, at least the subset itself. Gaps
/// of a sparse pattern are smaller; a hole or a static patch is larger.
fn field_side(opts: &CorrelateOptions) -> usize {
    (opts.largest_subset() / 2).max(opts.subset) | 1
}

/// The plain regions of a frame for the correlation's subsets: gaps of half a subset, patches
/// of a subset ([`CorrelateOptions::plain_subset`]), fields of [`field_side`].
fn plain_map<'s>(
    img: &Image,
    noise: f64,
    opts: &CorrelateOptions,
    scratch: &'s mut PlainScratch,
) -> Option<&'s [u8]> {
    let subset = opts.plain_subset();
    plain_regions_with(
        img,
        noise,
        (subset / 2) | 1,
        subset,
        field_side(opts),
        scratch,
    )
}

/// The exclusion code of a plain-region map's value ([`super::plain`]): gap or patch.
fn plain_code(q: u8) -> u8 {
    match q {
        0 => 0,
        PLAIN_PATCH => EX_PATCH,
        PLAIN_FIELD => EX_FIELD,
        _ => EX_PLAIN,
    }
}

/// The reference's exclusion map ([`Ctx::excluded`]): saturated pixels and those next to one
/// ([`EX_SATURATED`]; only the saturated pixels themselves count against the valid share, as
/// [`EX_NEAR_SATURATED`] marks the ring), pixels outside the mask, and the plain regions of the
/// frame; `None` when nothing is excluded.
pub(super) fn exclusion_map(
    reference: &Image,
    mask: Option<&Mask>,
    noise: f64,
    opts: &CorrelateOptions,
) -> Option<Vec<u8>> {
    let mut scratch = PlainScratch::default();
    let plain = plain_map(reference, noise, opts, &mut scratch);
    let saturated = has_saturated(reference).then(|| saturated_map(reference));
    if plain.is_none() && saturated.is_none() && mask.is_none() {
        return None;
    }
    let (w, h) = (reference.width(), reference.height());
    let d = reference.data();
    let mut ex = vec![0u8; w * h];
    ex.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let k0 = y * w;
        // lowest priority first: plain, mask, near-saturated, saturated
        if let Some(p) = plain.as_ref() {
            for (e, &q) in row.iter_mut().zip(&p[k0..k0 + w]) {
                *e = plain_code(q);
            }
        }
        if let Some(m) = mask {
            for (e, &inside) in row.iter_mut().zip(&m.inside[k0..k0 + w]) {
                if !inside {
                    *e = EX_MASK;
                }
            }
        }
        if let Some(sat) = saturated.as_ref() {
            for ((e, &c), &v) in row.iter_mut().zip(&sat[k0..k0 + w]).zip(&d[k0..k0 + w]) {
                if v >= 1.0 {
                    *e = EX_SATURATED;
                } else if c != 0 {
                    *e = EX_NEAR_SATURATED;
                }
            }
        }
    });
    Some(ex)
}

/// The deformed frame's exclusions: [`EX_SATURATED`], [`EX_PLAIN`] and [`EX_PATCH`] pixels
/// ([`super::plain`]); `None` when there are none. `ex` is the buffer to reuse (the previous
/// frame's map of a sequence), `scratch` the plain-region map's.
pub(super) fn deformed_map(
    deformed: &Image,
    noise: f64,
    opts: &CorrelateOptions,
    ex: Option<Vec<u8>>,
    scratch: &mut PlainScratch,
) -> Option<Vec<u8>> {
    let plain = plain_map(deformed, noise, opts, scratch);
    if plain.is_none() && !has_saturated(deformed) {
        return None;
    }
    let (w, d) = (deformed.width(), deformed.data());
    let mut ex = ex.unwrap_or_default();
    ex.clear();
    ex.resize(d.len(), 0);
    ex.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            let k0 = y * w;
            if let Some(p) = plain.as_ref() {
                for (e, &q) in row.iter_mut().zip(&p[k0..k0 + w]) {
                    *e = plain_code(q);
                }
            }
            for (e, &v) in row.iter_mut().zip(&d[k0..k0 + w]) {
                if v >= 1.0 {
                    *e = EX_SATURATED;
                }
            }
        });
    Some(ex)
}

/// Saturated pixels of `img` (1) and the pixels of their 8-neighbourhood (2); 0 elsewhere.
fn saturated_map(img: &Image) -> Vec<u8> {
    let (w, h) = (img.width(), img.height());
    let d = img.data();
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            if d[y * w + x] >= 1.0 {
                *o = 1;
                continue;
            }
            let near = (y.saturating_sub(1)..(y + 2).min(h)).any(|yy| {
                d[yy * w + x.saturating_sub(1)..yy * w + (x + 2).min(w)]
                    .iter()
                    .any(|&v| v >= 1.0)
            });
            *o = if near { 2 } else { 0 };
        }
    });
    out
}

/// True when some pixel of the frame is at full scale (saturated), checked in parallel rows.
fn has_saturated(img: &Image) -> bool {
    img.data()
        .par_chunks(img.width().max(1))
        .any(|r| r.iter().any(|&v| v >= 1.0))
}

/// True when the bounding box of the subset of half side `h` warped by `pos` (the position of a
/// subset offset `(dx, dy)`), grown by 2 px, meets a set pixel of `o`. The box is that of the
/// corners for an `affine` warp, else of every pixel on the subset's edge (a smooth near-identity
/// map keeps its extremes there).
pub(super) fn warped_box(
    h: usize,
    affine: bool,
    pos: impl Fn(f64, f64) -> (f64, f64),
    o: &Occupancy,
) -> bool {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut extend = |(x, y): (f64, f64)| {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    };
    let hf = h as f64;
    for (sx, sy) in [(-hf, -hf), (hf, -hf), (-hf, hf), (hf, hf)] {
        extend(pos(sx, sy));
    }
    if !affine {
        for k in -(h as i64) + 1..h as i64 {
            let t = k as f64;
            for (sx, sy) in [(t, -hf), (t, hf), (-hf, t), (hf, t)] {
                extend(pos(sx, sy));
            }
        }
    }
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return true;
    }
    o.any(
        x0.floor() as i64 - 2,
        y0.floor() as i64 - 2,
        x1.ceil() as i64 + 2,
        y1.ceil() as i64 + 2,
    )
}

/// Excludes the pixels (not yet excluded) of the subset of half side `h` whose position under
/// the solved warp (`pos` of the subset offset `(dx, dy)`) has a saturated or plain pixel of the
/// deformed frame ([`deformed_map`]) among its four neighbours; returns how many of them are
/// nearest to a saturated pixel (those count against the valid share).
pub(super) fn mark_deformed(
    excluded: &mut [bool],
    map: &[u8],
    ctx: &Ctx,
    h: usize,
    pos: impl Fn(f64, f64) -> (f64, f64),
) -> usize {
    let h = h as i64;
    let side = 2 * h + 1;
    let (w, hh) = (ctx.refs.width as i64, ctx.refs.height as i64);
    let mut added = 0;
    for dy in -h..=h {
        for dx in -h..=h {
            let q = ((dy + h) * side + dx + h) as usize;
            if excluded[q] {
                continue;
            }
            let (x, y) = pos(dx as f64, dy as f64);
            let code = |xx: i64, yy: i64| {
                if xx >= 0 && yy >= 0 && xx < w && yy < hh {
                    map[(yy * w + xx) as usize]
                } else {
                    0
                }
            };
            let (x0, y0) = (x.floor() as i64, y.floor() as i64);
            let hit = (y0..=y0 + 1).any(|yy| {
                (x0..=x0 + 1)
                    .any(|xx| matches!(code(xx, yy), EX_SATURATED | EX_PLAIN | EX_PATCH | EX_FIELD))
            });
            if hit {
                excluded[q] = true;
                added += usize::from(code(x.round() as i64, y.round() as i64) == EX_SATURATED);
            }
        }
    }
    added
}
