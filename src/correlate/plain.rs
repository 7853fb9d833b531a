//! Plain regions of a frame: connected areas at noise level, large compared with the gaps of a
//! speckle pattern, whose pixels carry no motion information and whose edges (a static patch,
//! the background beside the specimen) would pull a match to a compromise.
//!
//! With central differences `f_x = (f(x+1) − f(x−1))/2` (full-scale units), independent noise
//! of σ gives `E[f_x² + f_y²] = σ²`. A pixel is *quiet* when the mean of `f_x² + f_y²` over the
//! 5 x 5 box around it is below `max(`[`NOISE_FACTOR`]`·σ², `[`QUIET_SHARE`]` · mean)`, with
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
pub const NOISE_FACTOR: f64 = 2.5;

/// Quiet threshold floor as a share of the frame's mean gradient energy.
pub const QUIET_SHARE: f64 = 1e-3;

/// Dilation (px) of a subset-sized opened region.
pub const EDGE_MARGIN: usize = 5;

/// The plain-region map of `img` (`true` = plain), or `None` when the frame has none.
/// `sigma` is the frame's noise (fraction of full scale), `core` and `large` the sides of the
/// gap-sized and subset-sized squares (px, odd).
pub fn plain_regions(img: &Image, sigma: f64, core: usize, large: usize) -> Option<Vec<bool>> {
    let (w, h) = (img.width(), img.height());
    if w < 3 || h < 3 {
        return None;
    }
    let d = img.data();
    // f_x² + f_y² (0 on the outermost pixels), rows in parallel
    let mut e = vec![0.0f32; w * h];
    e.par_chunks_mut(w)
        .enumerate()
        .skip(1)
        .take(h - 2)
        .for_each(|(y, row)| {
            let (up, mid, down) = (
                &d[(y - 1) * w..y * w],
                &d[y * w..(y + 1) * w],
                &d[(y + 1) * w..(y + 2) * w],
            );
            for x in 1..w - 1 {
                let gx = 0.5 * (mid[x + 1] - mid[x - 1]);
                let gy = 0.5 * (down[x] - up[x]);
                row[x] = gx * gx + gy * gy;
            }
        });
    let mean = e
        .par_chunks(w)
        .map(|r| r.iter().map(|&v| f64::from(v)).sum::<f64>())
        .sum::<f64>()
        / (w * h) as f64;
    let threshold = ((NOISE_FACTOR * sigma * sigma).max(QUIET_SHARE * mean) * 25.0) as f32;
    let sums = box_sum(&e, w, h, 2);
    let quiet: Vec<bool> = sums.par_iter().map(|&s| s < threshold).collect();
    if !quiet.par_iter().any(|&q| q) {
        return None;
    }
    let (r, big) = (core / 2, large / 2);
    let cores = erode(&quiet, w, h, r);
    if !cores.par_iter().any(|&p| p) {
        return None;
    }
    let mut gaps = dilate(&cores, w, h, r + 2);
    let large_cores = erode(&quiet, w, h, big);
    if large_cores.par_iter().any(|&p| p) {
        let patches = dilate(&large_cores, w, h, big + EDGE_MARGIN);
        gaps.par_iter_mut()
            .zip(&patches)
            .for_each(|(g, p)| *g |= *p);
    }
    Some(gaps)
}

/// Sums over the `(2r + 1)²` box around each pixel (the box clipped at the frame's edge), by
/// running sums along rows, then along columns.
fn box_sum(v: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let mut rows = vec![0.0f32; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let src = &v[y * w..(y + 1) * w];
        let mut acc: f32 = src[..r.min(w)].iter().sum();
        for x in 0..w {
            if x + r < w {
                acc += src[x + r];
            }
            if x > r {
                acc -= src[x - r - 1];
            }
            out[x] = acc;
        }
    });
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
            for (a, &b) in o.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                *a += b;
            }
        }
    });
    out
}

/// Pixels whose whole `(2r + 1)²` square lies inside the frame and in `m`.
fn erode(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    // run lengths: a row pass keeps pixels with r set pixels on each side, then a column pass
    let side = 2 * r + 1;
    let mut rows = vec![false; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let src = &m[y * w..(y + 1) * w];
        let mut run = 0usize;
        for x in 0..w {
            run = if src[x] { run + 1 } else { 0 };
            if run >= side {
                out[x - r] = true;
            }
        }
    });
    // columns: a running count of set pixels over `side` rows, per column (in column strips,
    // in parallel)
    let mut out = vec![false; w * h];
    if h < side {
        return out;
    }
    let strip = 64;
    let cols: Vec<(usize, Vec<bool>)> = (0..w.div_ceil(strip))
        .into_par_iter()
        .map(|s| {
            let (x0, x1) = (s * strip, ((s + 1) * strip).min(w));
            let n = x1 - x0;
            let mut count = vec![0usize; n];
            let mut col = vec![false; n * h];
            for y in 0..h {
                let row = &rows[y * w + x0..y * w + x1];
                for (c, &p) in count.iter_mut().zip(row) {
                    *c += usize::from(p);
                }
                if y >= side {
                    let old = &rows[(y - side) * w + x0..(y - side) * w + x1];
                    for (c, &p) in count.iter_mut().zip(old) {
                        *c -= usize::from(p);
                    }
                }
                if y + 1 >= side {
                    let dst = &mut col[(y - r) * n..(y - r + 1) * n];
                    for (o, &c) in dst.iter_mut().zip(&count) {
                        *o = c == side;
                    }
                }
            }
            (x0, col)
        })
        .collect();
    for (x0, col) in cols {
        let n = col.len() / h;
        for y in 0..h {
            out[y * w + x0..y * w + x0 + n].copy_from_slice(&col[y * n..(y + 1) * n]);
        }
    }
    out
}

/// Pixels within Chebyshev distance `r` of a set pixel of `m`.
fn dilate(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let mut rows = vec![false; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let src = &m[y * w..(y + 1) * w];
        // distance to the last set pixel on the left and the next on the right
        let mut last: Option<usize> = None;
        for x in 0..w {
            if src[x] {
                last = Some(x);
            }
            if last.is_some_and(|l| x - l <= r) {
                out[x] = true;
            }
        }
        let mut next: Option<usize> = None;
        for x in (0..w).rev() {
            if src[x] {
                next = Some(x);
            }
            if next.is_some_and(|n| n - x <= r) {
                out[x] = true;
            }
        }
    });
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, o)| {
        for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
            for (a, &b) in o.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                *a |= b;
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let m = plain_regions(&img, 0.0, 7, 15).unwrap();
        // the square's centre is plain, the small gap is not, nor is texture far from both
        assert!(m[50 * w + 40]);
        assert!(!m[42 * w + 92]);
        assert!(!m[10 * w + 100]);
        // the square holds a subset-sized square: its region reaches EDGE_MARGIN − 2 = 3 px
        // past the first textured pixel (x = 60 sees texture in its 5 x 5 box from x = 58 on)
        assert!(m[50 * w + 57 + EDGE_MARGIN - 2]);
        assert!(!m[50 * w + 57 + EDGE_MARGIN]);
        assert!(disk_count(&m) < 60 * 60);
        // a fully textured frame has no plain region
        assert!(plain_regions(&Image::new(w, h, checker(w, h)).unwrap(), 0.0, 7, 15).is_none());
    }
}
