//! Frame checks: intensity statistics, saturation, texture and a front/side view guess.
//!
//! Texture is the squared intensity gradient by central differences,
//! `f_x = (f(x+1, y) − f(x−1, y))/2` (full-scale units per px; one-sided on the image border),
//! averaged per square tile of the subset size and over all whole tiles of the frame. A tile
//! whose mean `min(f_x², f_y²)` is below the texture threshold the frame's own noise implies for
//! a subset of the tile's size ([`crate::correlate::texture_threshold`], the same noise assumed
//! in both frames) is called low-texture: DIC cannot measure there. A frame with at least 80 %
//! low-texture tiles (a strip on a plain background) is guessed to be a side view; one with at
//! most 50 %, a speckle front view; anything between, or a frame smaller than one tile, unknown.

use crate::image::Image;
use rayon::prelude::*;
use serde::Serialize;

/// What kind of frame this looks like.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum ViewGuess {
    /// Speckle over most of the frame.
    Front,
    /// A feature on a plain background over most of the frame.
    Side,
    /// Neither clearly.
    Unknown,
}

impl ViewGuess {
    /// The guess in words for a user (`info`).
    pub fn describe(self) -> &'static str {
        match self {
            ViewGuess::Front => "front (speckle)",
            ViewGuess::Side => "side (feature on plain background)",
            ViewGuess::Unknown => "unclear",
        }
    }
}

/// Statistics of a normalised frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameStats {
    /// Smallest pixel value (fraction of full scale).
    pub min: f64,
    /// Largest pixel value (fraction of full scale).
    pub max: f64,
    /// Mean pixel value (fraction of full scale).
    pub mean: f64,
    /// Fraction of pixels at the top code (value 1.0).
    pub saturated_fraction: f64,
    /// Mean of `f_x² + f_y²` over the pixels of the whole tiles (full scale² / px²); 0 when the
    /// frame is smaller than one tile.
    pub mean_sq_gradient: f64,
    /// Tile size used for the texture fraction (px; the requested size, at least 3).
    pub tile: usize,
    /// Fraction of tiles with mean `min(f_x², f_y²)` below `texture_threshold`.
    pub low_texture_fraction: f64,
    /// The texture threshold the correlation derives from this noise for subsets of `tile` px
    /// ([`crate::correlate::texture_threshold`], the same noise assumed in both frames).
    pub texture_threshold: f64,
    /// What kind of frame this looks like, from `low_texture_fraction`.
    pub view: ViewGuess,
    /// Pixel noise estimated from the frame ([`crate::image::noise`]; fraction of full scale).
    pub noise: crate::image::noise::NoiseEstimate,
}

/// Squared-gradient sums `(Σ f_x², Σ f_y²)` over the `size x size` square with top-left (x0, y0);
/// pixels on the image border use one-sided differences.
pub(crate) fn gradient_energy(img: &Image, x0: usize, y0: usize, size: usize) -> (f64, f64) {
    let (w, h) = (img.width(), img.height());
    let d = img.data();
    let (mut sx, mut sy) = (0.0, 0.0);
    for y in y0..(y0 + size).min(h) {
        let (ya, yb) = (y.saturating_sub(1), (y + 1).min(h - 1));
        // 1/1 or 1/2: multiplying by it is exact, as dividing would be
        let iy = 1.0 / (yb - ya).max(1) as f64;
        let (above, row, below) = (&d[ya * w..][..w], &d[y * w..][..w], &d[yb * w..][..w]);
        for x in x0..(x0 + size).min(w) {
            let (xa, xb) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let ix = 1.0 / (xb - xa).max(1) as f64;
            let gx = f64::from(row[xb] - row[xa]) * ix;
            let gy = f64::from(below[x] - above[x]) * iy;
            sx += gx * gx;
            sy += gy * gy;
        }
    }
    (sx, sy)
}

/// Statistics, texture and view guess; `tile` is the subset size (15 by default in the CLI).
pub fn frame_stats(img: &Image, tile: usize) -> FrameStats {
    frame_stats_with_noise(img, tile, crate::image::noise::estimate(img))
}

/// [`frame_stats`] with the frame's noise already estimated ([`crate::image::noise::estimate`]
/// of the same frame, e.g. by the correlation).
pub(crate) fn frame_stats_with_noise(
    img: &Image,
    tile: usize,
    noise: crate::image::noise::NoiseEstimate,
) -> FrameStats {
    let d = img.data();
    let n = d.len() as f64;
    // per-row (min, max, sum, saturated) in parallel, combined in row order
    let per_row: Vec<(f32, f32, f64, usize)> = d
        .par_chunks(img.width().max(1))
        .map(|r| {
            let (mut lo, mut hi, mut s, mut k) = (f32::MAX, f32::MIN, 0.0f64, 0usize);
            for &p in r {
                lo = lo.min(p);
                hi = hi.max(p);
                s += f64::from(p);
                k += usize::from(p >= 1.0);
            }
            (lo, hi, s, k)
        })
        .collect();
    let (mut min, mut max, mut sum, mut sat) = (f64::MAX, f64::MIN, 0.0, 0usize);
    for &(lo, hi, s, k) in &per_row {
        min = min.min(f64::from(lo));
        max = max.max(f64::from(hi));
        sum += s;
        sat += k;
    }
    let tile = tile.max(3);
    let threshold = crate::correlate::texture_threshold(
        noise.sigma,
        noise.sigma,
        tile,
        crate::correlate::CorrelateOptions::default().max_sigma,
    );
    let (w, h) = (img.width(), img.height());
    let (tx, ty) = (w / tile, h / tile);
    // tile rows in parallel; per-row sums combined in row order (thread-count independent)
    let rows: Vec<(f64, usize)> = (0..ty)
        .into_par_iter()
        .map(|j| {
            let (mut total, mut low) = (0.0, 0usize);
            for i in 0..tx {
                let (sx, sy) = gradient_energy(img, i * tile, j * tile, tile);
                total += sx + sy;
                if sx.min(sy) / ((tile * tile) as f64) < threshold {
                    low += 1;
                }
            }
            (total, low)
        })
        .collect();
    let total: f64 = rows.iter().map(|r| r.0).sum();
    let low: usize = rows.iter().map(|r| r.1).sum();
    let tiles = tx * ty;
    let covered = (tiles * tile * tile) as f64;
    let low_fraction = if tiles > 0 {
        low as f64 / tiles as f64
    } else {
        1.0
    };
    let view = if tiles == 0 {
        ViewGuess::Unknown
    } else if low_fraction >= 0.8 {
        ViewGuess::Side
    } else if low_fraction <= 0.5 {
        ViewGuess::Front
    } else {
        ViewGuess::Unknown
    };
    FrameStats {
        min,
        max,
        mean: sum / n,
        saturated_fraction: sat as f64 / n,
        mean_sq_gradient: if covered > 0.0 { total / covered } else { 0.0 },
        tile,
        low_texture_fraction: low_fraction,
        view,
        texture_threshold: threshold,
        noise,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_image_is_all_low_texture() {
        let img = Image::filled(60, 45, 0.3).unwrap();
        let s = frame_stats(&img, 15);
        assert_eq!(s.low_texture_fraction, 1.0);
        assert_eq!(s.mean_sq_gradient, 0.0);
        assert_eq!(s.view, ViewGuess::Side);
        assert_eq!(s.saturated_fraction, 0.0);
    }

    #[test]
    fn gradient_energy_of_a_ramp() {
        let data = (0..20 * 20).map(|i| (i % 20) as f32 * 0.01).collect();
        let img = Image::new(20, 20, data).unwrap();
        let (sx, sy) = gradient_energy(&img, 2, 2, 15);
        assert!((sx - 225.0 * 1e-4).abs() < 1e-9 && sy == 0.0);
    }
}
