//! Plain regions of a frame: connected areas at noise level, large compared with the gaps of a
//! speckle pattern, whose pixels carry no motion information and whose edges (a static patch,
//! the background beside the specimen) would pull a match to a compromise.
//!
//! With central differences `f_x = (f(x+1) − f(x−1))/2` (full-scale units), independent noise
//! of σ gives `E[f_x² + f_y²] = σ²`. A pixel is *quiet* when the mean of `f_x² + f_y²` over the
//! 5 x 5 box around it is at most `max(`[`NOISE_FACTOR`]`·σ², `[`QUIET_SHARE`]` · mean)`, with
//! `mean` the frame's mean `f_x² + f_y²` (the floor matters for noise-free frames and scales
//! with the frame's contrast). A *plain region* is what survives a morphological opening of
//! the quiet pixels by a square: only quiet areas that hold a whole square count, so the
//! ordinary small gaps between the dots of a pattern do not. Two sizes are used:
//! - gap-sized (side `core`, about half a subset): the opening is dilated by 2 px (the box's
//!   own blur), so the region ends where texture begins; its pixels carry no motion
//!   information and leaving them out costs nothing (a sparse pattern's large gaps);
//! - subset-sized (side `large`, a whole subset: a static patch, the background beside the
//!   specimen): dilated by [`EDGE_MARGIN`] px, 3 px past where texture begins, so that the
//!   region's edge, which need not move with the speckle, pulls no match to a compromise.
//!
//! Pixels of the result get weight 0 in the subsets that reach them (in the reference at their
//! own position, in the deformed frame at their warped position).

use crate::image::Image;
use rayon::prelude::*;

/// Quiet threshold in units of the noise's expected gradient energy σ².
pub(crate) const NOISE_FACTOR: f64 = 2.5;

/// Quiet threshold floor as a share of the frame's mean gradient energy.
pub(crate) const QUIET_SHARE: f64 = 1e-3;

/// Dilation (px) of a subset-sized opened region.
pub(crate) const EDGE_MARGIN: usize = 5;

/// A pixel of a gap-sized plain region ([`plain_regions`]).
pub(crate) const PLAIN_GAP: u8 = 1;

/// A pixel of a subset-sized plain region (a patch; it wins over [`PLAIN_GAP`]).
pub(crate) const PLAIN_PATCH: u8 = 2;

/// A pixel of a plain region that holds a square of side `largest` (half the largest grown
/// subset, in the correlation), dilated like a patch: a hole, a static patch or background that
/// no grown subset may measure from its surroundings (it wins over [`PLAIN_PATCH`]).
pub(crate) const PLAIN_FIELD: u8 = 3;

/// The plain-region map of `img` (0: not plain, else [`PLAIN_GAP`], [`PLAIN_PATCH`] or
/// [`PLAIN_FIELD`]), or `None` when the frame has none. `sigma` is the frame's noise (fraction
/// of full scale), `core`, `large` and `largest` the sides of the gap-sized, subset-sized and
/// field-sized squares (px, odd).
pub fn plain_regions(
    img: &Image,
    sigma: f64,
    core: usize,
    large: usize,
    largest: usize,
) -> Option<Vec<u8>> {
    let mut scratch = PlainScratch::default();
    plain_regions_with(img, sigma, core, large, largest, &mut scratch)?;
    Some(scratch.map)
}

/// The frame-sized buffers of the plain-region map, kept between the frames of a sequence so
/// that the next frame allocates nothing: the quiet test's row sums and verdicts, the
/// erosion's and dilation's results and their shared row pass, and the map itself.
#[derive(Debug, Default)]
pub(crate) struct PlainScratch {
    rows: Vec<f32>,
    quiet: Vec<bool>,
    cores: Vec<bool>,
    grown: Vec<bool>,
    pass: Vec<bool>,
    map: Vec<u8>,
}

/// [`plain_regions`] in the buffers of `scratch`: the map, when there is one, is borrowed
/// from it.
pub(crate) fn plain_regions_with<'s>(
    img: &Image,
    sigma: f64,
    core: usize,
    large: usize,
    largest: usize,
    scratch: &'s mut PlainScratch,
) -> Option<&'s [u8]> {
    let (w, h) = (img.width(), img.height());
    if w < 3 || h < 3 {
        return None;
    }
    quiet_map(img, sigma, scratch);
    let PlainScratch {
        quiet,
        cores,
        grown,
        pass,
        map,
        ..
    } = scratch;
    if !quiet.par_iter().any(|&q| q) {
        return None;
    }
    let (r, big) = (core / 2, large / 2);
    erode(quiet, w, h, r, pass, cores);
    if !cores.par_iter().any(|&p| p) {
        return None;
    }
    dilate(cores, w, h, r + 2, pass, grown);
    map.clear();
    map.par_extend(grown.par_iter().map(|&g| u8::from(g) * PLAIN_GAP));
    erode(quiet, w, h, big, pass, cores);
    if cores.par_iter().any(|&p| p) {
        dilate(cores, w, h, big + EDGE_MARGIN, pass, grown);
        map.par_iter_mut().zip(&*grown).for_each(|(g, &p)| {
            if p {
                *g = PLAIN_PATCH;
            }
        });
        erode(quiet, w, h, largest / 2, pass, cores);
        if largest > large && cores.par_iter().any(|&p| p) {
            dilate(cores, w, h, largest / 2 + EDGE_MARGIN, pass, grown);
            map.par_iter_mut().zip(&*grown).for_each(|(g, &p)| {
                if p {
                    *g = PLAIN_FIELD;
                }
            });
        }
    }
    Some(map)
}

/// The quiet pixels of `img` ([module docs](self)): `f_x² + f_y²` (0 on the outermost pixels)
/// is summed over the 5 x 5 box around each pixel (clipped at the frame's edge) and compared
/// with 25 times the threshold. One frame-sized buffer (the row sums of the box); the energy is
/// computed on the fly and the column sums row by row.
fn quiet_map(img: &Image, sigma: f64, scratch: &mut PlainScratch) {
    const R: usize = 2;
    let (w, h) = (img.width(), img.height());
    let d = img.data();
    // row sums of the energy over x − R ..= x + R, and each row's total energy
    let rows = &mut scratch.rows;
    rows.clear();
    rows.resize(w * h, 0.0);
    let totals: Vec<f64> = rows
        .par_chunks_mut(w)
        .enumerate()
        .map_init(
            || vec![0.0f32; w],
            |e, (y, out)| {
                if y == 0 || y + 1 == h {
                    return 0.0;
                }
                let (up, mid, down) = (
                    &d[(y - 1) * w..y * w],
                    &d[y * w..(y + 1) * w],
                    &d[(y + 1) * w..(y + 2) * w],
                );
                for x in 1..w - 1 {
                    let gx = 0.5 * (mid[x + 1] - mid[x - 1]);
                    let gy = 0.5 * (down[x] - up[x]);
                    e[x] = gx * gx + gy * gy;
                }
                out.copy_from_slice(e);
                for k in 1..=R.min(w - 1) {
                    for (o, &v) in out[k..].iter_mut().zip(e.iter()) {
                        *o += v;
                    }
                    for (o, &v) in out.iter_mut().zip(&e[k..]) {
                        *o += v;
                    }
                }
                e.iter().map(|&v| f64::from(v)).sum::<f64>()
            },
        )
        .collect();
    let mean = totals.iter().sum::<f64>() / (w * h) as f64;
    let threshold = ((NOISE_FACTOR * sigma * sigma).max(QUIET_SHARE * mean) * 25.0) as f32;
    let quiet = &mut scratch.quiet;
    quiet.clear();
    quiet.resize(w * h, false);
    quiet.par_chunks_mut(w).enumerate().for_each_init(
        || vec![0.0f32; w],
        |col, (y, q)| {
            col.fill(0.0);
            for yy in y.saturating_sub(R)..(y + R + 1).min(h) {
                for (a, &b) in col.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                    *a += b;
                }
            }
            for (q, &s) in q.iter_mut().zip(col.iter()) {
                // `<=`: on a constant frame (threshold 0) every pixel is quiet
                *q = s <= threshold;
            }
        },
    );
}

/// Pixels whose whole `(2r + 1)²` square lies inside the frame and in `m`: the AND of the
/// `2r + 1` shifted rows, then of the `2r + 1` rows around each row (byte loops the compiler
/// vectorises).
/// `rows` is the row pass's buffer, `out` the result's (both resized to the frame).
fn erode(m: &[bool], w: usize, h: usize, r: usize, rows: &mut Vec<bool>, out: &mut Vec<bool>) {
    let side = 2 * r + 1;
    out.clear();
    out.resize(w * h, false);
    if w < side || h < side {
        return;
    }
    rows.clear();
    rows.resize(w * h, false);
    rows.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let src = &m[y * w..(y + 1) * w];
        let acc = &mut out[r..w - r];
        acc.copy_from_slice(&src[r..w - r]);
        for k in 1..=r {
            let (left, right) = (&src[r - k..w - r - k], &src[r + k..w - r + k]);
            for ((a, &p), &q) in acc.iter_mut().zip(left).zip(right) {
                *a &= p & q;
            }
        }
    });
    out.par_chunks_mut(w)
        .enumerate()
        .skip(r)
        .take(h - 2 * r)
        .for_each(|(y, o)| {
            o.copy_from_slice(&rows[(y - r) * w..(y - r + 1) * w]);
            for yy in y - r + 1..=y + r {
                for (a, &b) in o.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                    *a &= b;
                }
            }
        });
}

/// Pixels within Chebyshev distance `r` of a set pixel of `m`: the OR of the shifted rows
/// (clipped at the edges), then of the rows around each row.
/// Buffers as [`erode`]'s.
fn dilate(m: &[bool], w: usize, h: usize, r: usize, rows: &mut Vec<bool>, out: &mut Vec<bool>) {
    rows.clear();
    rows.resize(w * h, false);
    rows.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let src = &m[y * w..(y + 1) * w];
        out.copy_from_slice(src);
        for k in 1..=r.min(w.saturating_sub(1)) {
            for (o, &s) in out[k..].iter_mut().zip(src) {
                *o |= s;
            }
            for (o, &s) in out.iter_mut().zip(&src[k..]) {
                *o |= s;
            }
        }
    });
    out.clear();
    out.resize(w * h, false);
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
            for (a, &b) in o.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                *a |= b;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The erosion and dilation against their definitions, on random maps.
    #[test]
    fn erosion_and_dilation_follow_their_definitions() {
        let mut rng = crate::rng::Rng::new(3);
        for (w, h, share) in [
            (37, 23, 0.9),
            (50, 41, 0.5),
            (8, 5, 0.97),
            (600, 9, 0.99),
            (1, 7, 0.8),
        ] {
            let m: Vec<bool> = (0..w * h).map(|_| rng.uniform() < share).collect();
            for r in [0usize, 1, 2, 4, 7] {
                // into buffers holding a previous result, as in a sequence
                let (mut pass, mut e, mut d) = (vec![true; 3], vec![true; w * h], Vec::new());
                erode(&m, w, h, r, &mut pass, &mut e);
                dilate(&m, w, h, r, &mut pass, &mut d);
                for y in 0..h {
                    for x in 0..w {
                        let inside = x >= r && y >= r && x + r < w && y + r < h;
                        let all = inside
                            && (y - r..=y + r).all(|yy| (x - r..=x + r).all(|xx| m[yy * w + xx]));
                        assert_eq!(e[y * w + x], all, "erode {w}x{h} r {r} at ({x}, {y})");
                        let any = (y.saturating_sub(r)..(y + r + 1).min(h)).any(|yy| {
                            (x.saturating_sub(r)..(x + r + 1).min(w)).any(|xx| m[yy * w + xx])
                        });
                        assert_eq!(d[y * w + x], any, "dilate {w}x{h} r {r} at ({x}, {y})");
                    }
                }
            }
        }
    }

    fn disk_count(m: &[bool]) -> usize {
        m.iter().filter(|&&p| p).count()
    }

    /// A `w x h` checker of 2 x 2 px squares, 0.3 and 0.7.
    fn checker(w: usize, h: usize) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                if ((i % w) / 2 + (i / w) / 2).is_multiple_of(2) {
                    0.3
                } else {
                    0.7
                }
            })
            .collect()
    }

    #[test]
    fn opening_keeps_large_plain_areas_only() {
        // textured checker everywhere except a 40 x 40 plain square and a 4 x 4 plain gap
        let (w, h) = (120, 100);
        let mut data = checker(w, h);
        for y in 30..70 {
            for x in 20..60 {
                data[y * w + x] = 0.5;
            }
        }
        for y in 40..44 {
            for x in 90..94 {
                data[y * w + x] = 0.5;
            }
        }
        let img = Image::new(w, h, data).unwrap();
        let m = plain_regions(&img, 0.0, 7, 15, 15).unwrap();
        // the square's centre is a plain patch, the small gap is not plain, nor is texture far
        // from both
        assert_eq!(m[50 * w + 40], PLAIN_PATCH);
        assert_eq!(m[42 * w + 92], 0);
        assert_eq!(m[10 * w + 100], 0);
        // the square holds a subset-sized square: its region reaches EDGE_MARGIN − 2 = 3 px
        // past the first textured pixel (x = 60 sees texture in its 5 x 5 box from x = 58 on)
        assert_eq!(m[50 * w + 57 + EDGE_MARGIN - 2], PLAIN_PATCH);
        assert_eq!(m[50 * w + 57 + EDGE_MARGIN], 0);
        let plain: Vec<bool> = m.iter().map(|&c| c != 0).collect();
        assert!(disk_count(&plain) < 60 * 60);
        // a fully textured frame has no plain region
        assert!(plain_regions(&Image::new(w, h, checker(w, h)).unwrap(), 0.0, 7, 15, 31).is_none());
    }
}
