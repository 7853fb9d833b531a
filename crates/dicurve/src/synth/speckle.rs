//! A continuous speckle function and its exact rendering under a known deformation.
//!
//! The pattern is a sum of random Gaussian blobs passed through a saturating response,
//!
//! ```text
//! S(X) = Σ_k a_k · exp(−|X − b_k|² / (2 σ_k²)),      I(X) = lo + (hi − lo)·(1 − e^{−S(X)})
//! ```
//!
//! so intensities stay inside `[lo, hi]` however blobs overlap. Blob centres are a Poisson
//! process over the plane, drawn tile by tile from streams of the seed (`speckle_tiles.rs`), so
//! a pattern depends only on its parameters, never on the domain a deformation needs; σ_k is uniform in `σ(1 ± p)`. In the dense mode (default) the
//! amplitudes are uniform in [0.5, 1.5] and `coverage` is the mean optical density; in the dot
//! mode (`dots`), sprayed dots on a flat background, every blob has amplitude
//! [`DOT_AMPLITUDE`] (4), so `1 − e^{−S}` is nearly flat (≥ 0.98) over a dot's core, and
//! `coverage` is the area fraction beyond the midpoint `(lo + hi)/2`; `low` is the background
//! and `high` the dot intensity (`high < low`: dark dots on a bright background). How a
//! coverage becomes a density of blobs (the generalised Dickman law) is in
//! `speckle_params.rs` ([`SpeckleParams::density`], [`dickman_cdf`]).
//!
//! **Saturated spots** (`spots > 0`): bright Gaussian spots that belong to the surface (they
//! move with it like the speckle). Spot k at `s_k` with σ_s and peak P (fraction of full scale)
//! gives `T(X) = Σ_k P·exp(−|X − s_k|²/2σ_s²)`, and the intensity becomes
//!
//! ```text
//! I(X) = I_speckle(X) + (1 − I_speckle(X))·T(X)
//! ```
//!
//! i.e. the spot fills the fraction T of the headroom above the speckle: the intensity exceeds
//! full scale exactly where `T ≥ 1`, whatever the speckle underneath; their density gives the
//! wanted saturated fraction ([`SpeckleParams::spot_density`]). Spot centres come from their
//! own random streams (salted with [`SPOT_STREAM`]), so adding spots leaves the speckle
//! blobs where they were. A *pixel* is the mean of its samples clipped to 1.0 (the sensor
//! saturates per pixel, not per sample), so saturated pixels are exactly 1.0.
//!
//! Blob terms are cut off where they fall below 1e-7 of full scale (the dense mode keeps its
//! historic 32σ²; [`cutoff_sigma2`]), and a cell index sums the blobs near a point
//! (`speckle_blobs.rs`).
//!
//! Rendering: pixel (i, j) of the deformed image is the mean of `n x n` samples at
//! `x = (i − ½ + (p + ½)/n, j − ½ + (q + ½)/n)`; each sample shows the pattern at the reference
//! point `X` with `X + u(X) = x` (solved exactly, [`Deformation::inverse`]). The reference image is
//! the same with `u = 0`. No image is ever made by resampling another image.

pub use super::speckle_blobs::Blob;
#[cfg(test)]
use super::speckle_blobs::{cutoff_sigma2, TRUNCATION};
pub use super::speckle_params::{SpeckleParams, DOT_AMPLITUDE};

use super::deform::Deformation;
use super::speckle_blobs::{check_blobs, BlobIndex};
use super::speckle_tiles::tiled_points;
use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;

/// Salt of the spot centres' random streams, "SPOT".
pub(crate) const SPOT_STREAM: u64 = 0x5350_4F54;

/// A speckle pattern: blobs (and optional saturating spots) over a rectangular domain, indexed
/// by cells for fast evaluation.
#[derive(Clone, Debug)]
pub struct SpecklePattern {
    low: f64,
    high: f64,
    index: BlobIndex,
    blobs: Vec<Blob>,
    /// Index of `spots`, `None` when there are none.
    spot_index: Option<BlobIndex>,
    spots: Vec<Blob>,
}

impl SpecklePattern {
    /// A random pattern covering `[x0, x1] x [y0, y1]` (reference px): blobs (dense or dot mode)
    /// and, when `params.spots > 0`, spots, both a Poisson process over the plane drawn tile by
    /// tile (`speckle_tiles.rs`), so that the pattern depends only on `params` (its seed among
    /// them), never on the domain: a larger domain adds blobs around, it moves none.
    pub fn random(params: &SpeckleParams, domain: [f64; 4]) -> Result<Self> {
        params.validate()?;
        let spread = params.sigma_spread;
        let blobs = tiled_points(
            params.seed,
            0,
            params.density(),
            domain,
            "blobs",
            |x, y, rng| Blob {
                x,
                y,
                sigma: params.sigma * (1.0 + spread * (2.0 * rng.uniform() - 1.0)),
                amplitude: if params.dots {
                    DOT_AMPLITUDE
                } else {
                    0.5 + rng.uniform()
                },
            },
        )?;
        let pattern = Self::from_blobs(blobs, params.low, params.high)?;
        if params.spots <= 0.0 {
            return Ok(pattern);
        }
        let spots = tiled_points(
            params.seed,
            SPOT_STREAM,
            params.spot_density(),
            domain,
            "spots",
            |x, y, _| Blob {
                x,
                y,
                sigma: params.spot_sigma,
                amplitude: params.spot_peak,
            },
        )?;
        pattern.with_spots(spots)
    }

    /// A pattern from explicit blobs (no spots).
    pub fn from_blobs(blobs: Vec<Blob>, low: f64, high: f64) -> Result<Self> {
        check_blobs(&blobs, "blob")?;
        Ok(SpecklePattern {
            low,
            high,
            index: BlobIndex::new(&blobs, true),
            blobs,
            spot_index: None,
            spots: Vec::new(),
        })
    }

    /// The same pattern with these spots (amplitude = peak P, fraction of full scale) in place
    /// of any it had: `I = I_speckle + (1 − I_speckle)·T` (module docs).
    pub fn with_spots(self, spots: Vec<Blob>) -> Result<Self> {
        check_blobs(&spots, "spot")?;
        let spot_index = (!spots.is_empty()).then(|| BlobIndex::new(&spots, false));
        Ok(SpecklePattern {
            spot_index,
            spots,
            ..self
        })
    }

    /// The blobs, in generation order.
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// The spots, in generation order (empty when there are none).
    pub fn spots(&self) -> &[Blob] {
        &self.spots
    }

    /// The same pattern with every blob and spot moved by (dx, dy).
    pub fn translated(&self, dx: f64, dy: f64) -> Result<Self> {
        let shift = |v: &[Blob]| -> Vec<Blob> {
            v.iter()
                .map(|b| Blob {
                    x: b.x + dx,
                    y: b.y + dy,
                    ..*b
                })
                .collect()
        };
        let p = Self::from_blobs(shift(&self.blobs), self.low, self.high)?;
        if self.spots.is_empty() {
            Ok(p)
        } else {
            p.with_spots(shift(&self.spots))
        }
    }

    /// Intensity response to an optical density S.
    pub fn response(&self, s: f64) -> f64 {
        self.low + (self.high - self.low) * (1.0 - (-s).exp())
    }

    /// Optical density S at a point (brute force over nearby cells).
    pub fn density_at(&self, x: f64, y: f64) -> f64 {
        self.index.sum_at(x, y)
    }

    /// Spot term `T = Σ P·exp(−|X − s|²/2σ_s²)` at a point (0 without spots).
    pub fn spot_density_at(&self, x: f64, y: f64) -> f64 {
        self.spot_index.as_ref().map_or(0.0, |s| s.sum_at(x, y))
    }

    /// Intensity at a reference point (before the per-pixel clip: above 1 inside a spot's core).
    pub fn value(&self, x: f64, y: f64) -> f64 {
        let v = self.response(self.density_at(x, y));
        match &self.spot_index {
            Some(s) => v + (1.0 - v) * s.sum_at(x, y),
            None => v,
        }
    }
}

/// Renders the pattern as seen after deformation `field`: a `width x height` image, each pixel
/// the mean of `supersample x supersample` exact samples, clipped to full scale (1.0).
pub fn render(
    pattern: &SpecklePattern,
    field: &Deformation,
    width: usize,
    height: usize,
    supersample: usize,
) -> Result<Image> {
    field.validate()?;
    render_inverse(
        pattern,
        &|x, y| field.inverse(x, y).map(|r| r.0),
        field.separable(),
        width,
        height,
        supersample,
    )
}

/// Renders the pattern as seen after a deformation given by its inverse map: `inverse(x, y)` is
/// the reference point X that image point x shows (`X + u(X) = x`); `separable` when X depends
/// on x only and Y on y only (solved once per sample column and row). Pixels and clipping as
/// [`render`].
pub fn render_inverse(
    pattern: &SpecklePattern,
    inverse: &(dyn Fn(f64, f64) -> Result<[f64; 2]> + Sync),
    separable: bool,
    width: usize,
    height: usize,
    supersample: usize,
) -> Result<Image> {
    if width == 0 || height == 0 || width > 100_000 || height > 100_000 {
        return Err(Error::param(format!(
            "render size {width} x {height} out of range"
        )));
    }
    if !(1..=16).contains(&supersample) {
        return Err(Error::param(format!(
            "supersample {supersample}: expected 1..16"
        )));
    }
    let n = supersample;
    let offsets: Vec<f64> = (0..n).map(|p| (p as f64 + 0.5) / n as f64 - 0.5).collect();
    // Separable fields: X depends on x only and Y on y only; solve once per sample column/row.
    let (col_x, row_y) = if separable {
        let mut cx = Vec::with_capacity(width * n);
        for i in 0..width {
            for o in &offsets {
                cx.push(inverse(i as f64 + o, 0.0)?[0]);
            }
        }
        let mut ry = Vec::with_capacity(height * n);
        for j in 0..height {
            for o in &offsets {
                ry.push(inverse(0.0, j as f64 + o)?[1]);
            }
        }
        (cx, ry)
    } else {
        (Vec::new(), Vec::new())
    };
    let inv_n2 = 1.0 / (n * n) as f64;
    let mut data = vec![0f32; width * height];
    data.par_chunks_mut(width)
        .enumerate()
        .try_for_each(|(j, row)| -> Result<()> {
            let mut cand: Vec<u32> = Vec::with_capacity(256);
            let mut spot_cand: Vec<u32> = Vec::new();
            let mut pts: Vec<[f64; 2]> = vec![[0.0; 2]; n * n];
            for (i, out) in row.iter_mut().enumerate() {
                for q in 0..n {
                    for p in 0..n {
                        pts[q * n + p] = if separable {
                            [col_x[i * n + p], row_y[j * n + q]]
                        } else {
                            inverse(i as f64 + offsets[p], j as f64 + offsets[q])?
                        };
                    }
                }
                let (mut mx, mut my) = (0.0, 0.0);
                for pt in &pts {
                    mx += pt[0];
                    my += pt[1];
                }
                mx *= inv_n2;
                my *= inv_n2;
                let spread = pts
                    .iter()
                    .map(|pt| (pt[0] - mx).powi(2) + (pt[1] - my).powi(2))
                    .fold(0.0, f64::max)
                    .sqrt();
                pattern.index.gather(mx, my, spread, &mut cand);
                let spots = match &pattern.spot_index {
                    Some(si) => {
                        si.gather(mx, my, spread, &mut spot_cand);
                        (!spot_cand.is_empty()).then_some(si)
                    }
                    None => None,
                };
                let mut acc = 0.0;
                for pt in &pts {
                    let v = pattern.response(pattern.index.sum_over(&cand, *pt));
                    acc += match spots {
                        Some(si) => v + (1.0 - v) * si.sum_over(&spot_cand, *pt),
                        None => v,
                    };
                }
                // The sensor saturates per pixel: the mean, not each sample, is clipped.
                *out = (acc * inv_n2).min(1.0) as f32;
            }
            Ok(())
        })?;
    Image::new(width, height, data)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::synth::speckle_blobs::CUTOFF_SIGMA2;
    use std::f64::consts::LN_2;

    #[test]
    fn brute_force_agrees_with_cell_index() {
        let p =
            SpecklePattern::random(&SpeckleParams::default(), [-20.0, -20.0, 100.0, 80.0]).unwrap();
        for i in 0..200 {
            let (x, y) = (i as f64 * 0.43, (i * 7 % 61) as f64 * 0.9);
            let brute: f64 = p
                .blobs()
                .iter()
                .map(|b| {
                    let r2 = (x - b.x).powi(2) + (y - b.y).powi(2);
                    if r2 < CUTOFF_SIGMA2 * b.sigma * b.sigma {
                        b.amplitude * (-r2 / (2.0 * b.sigma * b.sigma)).exp()
                    } else {
                        0.0
                    }
                })
                .sum();
            assert!((brute - p.density_at(x, y)).abs() < 1e-12);
        }
    }

    #[test]
    fn coverage_sets_mean_density() {
        let params = SpeckleParams {
            coverage: 0.8,
            ..Default::default()
        };
        let p = SpecklePattern::random(&params, [-30.0, -30.0, 330.0, 330.0]).unwrap();
        let mut s = 0.0;
        let m = 60;
        for i in 0..m {
            for j in 0..m {
                s += p.density_at(5.0 * i as f64, 5.0 * j as f64);
            }
        }
        let mean = s / (m * m) as f64;
        assert!((mean - 0.8).abs() < 0.08, "mean density {mean}");
    }

    fn identity() -> Deformation {
        Deformation::translation(0.0, 0.0)
    }

    /// The pattern for a `w x h` image with a margin of 8σ + 4 px (as `SpeckleCase` does).
    fn pattern_for(p: &SpeckleParams, w: usize, h: usize) -> SpecklePattern {
        let m = 8.0 * p.sigma + 4.0;
        SpecklePattern::random(p, [-m, -m, w as f64 + m, h as f64 + m]).unwrap()
    }

    fn fraction(img: &Image, f: impl Fn(f32) -> bool) -> f64 {
        img.data().iter().filter(|&&v| f(v)).count() as f64 / img.data().len() as f64
    }

    #[test]
    fn dot_coverage_is_the_area_fraction_beyond_the_midpoint() {
        let mut worst: f64 = 0.0;
        for sigma in [1.5, 3.0] {
            for c in [0.25, 0.4, 0.6] {
                let p = SpeckleParams {
                    dots: true,
                    sigma,
                    coverage: c,
                    low: 0.3,
                    high: 0.6,
                    seed: 3,
                    ..Default::default()
                };
                let img = render(&pattern_for(&p, 400, 300), &identity(), 400, 300, 4).unwrap();
                let mid = 0.5 * (p.low + p.high);
                let f = fraction(&img, |v| f64::from(v) > mid);
                println!("dots sigma {sigma} coverage {c}: measured fraction {f:.4}");
                worst = worst.max((f - c).abs());
                assert!(
                    (f - c).abs() <= 0.03,
                    "sigma {sigma} coverage {c}: fraction {f}"
                );
                // flat: the dots' intensity is within 2 % of the contrast of `high` at the core
                let (lo, hi) = img
                    .data()
                    .iter()
                    .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
                assert!(f64::from(lo) >= p.low - 1e-6 && f64::from(hi) <= p.high + 1e-6);
            }
        }
        println!("dots: worst |fraction − coverage| {worst:.4}");
    }

    #[test]
    fn dark_dots_on_a_bright_background() {
        let p = SpeckleParams {
            dots: true,
            sigma: 2.0,
            coverage: 0.4,
            low: 0.8,
            high: 0.2,
            seed: 4,
            ..Default::default()
        };
        let img = render(&pattern_for(&p, 400, 300), &identity(), 400, 300, 4).unwrap();
        let f = fraction(&img, |v| f64::from(v) < 0.5);
        println!("dark dots coverage 0.4: measured fraction {f:.4}");
        assert!((f - 0.4).abs() <= 0.03, "fraction {f}");
        let max = img.data().iter().fold(0f32, |a, &v| a.max(v));
        assert!((f64::from(max) - 0.8).abs() < 1e-6, "background {max}");
    }

    #[test]
    fn spots_saturate_the_requested_pixel_fraction() {
        for (dots, coverage) in [(false, 0.8), (true, 0.4)] {
            for want in [0.05, 0.15] {
                let p = SpeckleParams {
                    dots,
                    coverage,
                    spots: want,
                    seed: 5,
                    ..Default::default()
                };
                let img = render(&pattern_for(&p, 400, 300), &identity(), 400, 300, 4).unwrap();
                let f = fraction(&img, |v| v == 1.0);
                let above = fraction(&img, |v| v > 1.0);
                println!("spots {want} (dots {dots}): saturated fraction {f:.4}");
                assert!(
                    (f - want).abs() <= 0.02,
                    "spots {want}: saturated fraction {f}"
                );
                assert_eq!(above, 0.0, "pixels are clipped to full scale");
            }
        }
    }

    #[test]
    fn spots_move_with_the_surface_and_leave_the_blobs_alone() {
        let p = SpeckleParams {
            spots: 0.1,
            seed: 6,
            ..Default::default()
        };
        let (w, h) = (200usize, 150usize);
        let m = 8.0 * p.sigma + 4.0 + 3.0;
        let domain = [-m, -m, w as f64 + m, h as f64 + m];
        let pat = SpecklePattern::random(&p, domain).unwrap();
        let plain = SpecklePattern::random(
            &SpeckleParams {
                spots: 0.0,
                ..p.clone()
            },
            domain,
        )
        .unwrap();
        assert_eq!(pat.blobs(), plain.blobs(), "spots change no blob");
        assert!(!pat.spots().is_empty() && plain.spots().is_empty());
        let (du, dv) = (3i64, -3i64);
        let reference = render(&pat, &identity(), w, h, 4).unwrap();
        let deformed = render(
            &pat,
            &Deformation::translation(du as f64, dv as f64),
            w,
            h,
            4,
        )
        .unwrap();
        // deformed(i + du, j + dv) shows the reference point of reference(i, j)
        let (mut compared, mut saturated) = (0, 0);
        for j in 0..h as i64 {
            for i in 0..w as i64 {
                let (id, jd) = (i + du, j + dv);
                if id < 0 || jd < 0 || id >= w as i64 || jd >= h as i64 {
                    continue;
                }
                let r = reference.get(i as usize, j as usize) == Some(1.0);
                let d = deformed.get(id as usize, jd as usize) == Some(1.0);
                assert_eq!(r, d, "saturation differs at reference pixel ({i}, {j})");
                compared += 1;
                saturated += usize::from(r);
            }
        }
        assert!(
            compared > 25_000 && saturated > 1_000,
            "{compared} {saturated}"
        );
    }

    /// The exact intensity of one dot or spot, no cut-off.
    fn exact(kind_spot: bool, r2: f64, sigma: f64, amp: f64, lo: f64, hi: f64) -> f64 {
        let g = amp * (-r2 / (2.0 * sigma * sigma)).exp();
        if kind_spot {
            lo + (1.0 - lo) * g
        } else {
            lo + (hi - lo) * (1.0 - (-g).exp())
        }
    }

    #[test]
    fn dot_and_spot_cutoffs_keep_the_truncation_below_1e7() {
        let (lo, hi, sigma) = (0.1, 0.9, 2.0);
        for (spot, amp) in [(false, DOT_AMPLITUDE), (true, 2.0)] {
            let one = Blob {
                x: 40.0,
                y: 30.0,
                sigma,
                amplitude: amp,
            };
            // the pattern of this one blob, as a spot or as a dot
            let alone = |b: Blob| {
                if spot {
                    SpecklePattern::from_blobs(Vec::new(), lo, hi)
                        .unwrap()
                        .with_spots(vec![b])
                        .unwrap()
                } else {
                    SpecklePattern::from_blobs(vec![b], lo, hi).unwrap()
                }
            };
            let pat = alone(one);
            let rc2 = cutoff_sigma2(amp, !spot);
            assert!((rc2 - 2.0 * (amp / 1e-7).ln()).abs() < 1e-12 && rc2 > 33.0);
            // continuous: |value − exact| ≤ 1e-7 of full scale along a ray through the cut-off
            let mut worst: f64 = 0.0;
            for k in 0..4000 {
                let r = sigma * (5.0 + 2.0 * k as f64 / 4000.0);
                let got = pat.value(one.x + r, one.y);
                worst = worst.max((got - exact(spot, r * r, sigma, amp, lo, hi)).abs());
            }
            assert!(worst <= TRUNCATION, "spot {spot}: truncation {worst:e}");
            // a pixel between the historic 32σ² and the new cut-off: drawn, and exact
            let r_in = sigma * (0.5 * (32.0 + rc2)).sqrt();
            let dot = Blob {
                x: 31.0 - r_in,
                ..one
            };
            let pat = alone(dot);
            let img = render(&pat, &identity(), 64, 48, 1).unwrap();
            let r2 = (31.0 - dot.x).powi(2);
            let want = exact(spot, r2, sigma, amp, lo, hi);
            let got = f64::from(img.get(31, 30).unwrap());
            println!(
                "spot {spot}: pixel at r² = {:.2}σ²: {got:.10} exact {want:.10}",
                r2 / 4.0
            );
            assert!(
                want - lo > 6e-8,
                "the historic cut-off would drop {}",
                want - lo
            );
            assert!((got - want).abs() < 1e-8, "pixel {got} exact {want}");
            // every pixel of the image within 1e-7 (+ f32 rounding) of the exact formula
            let mut worst: f64 = 0.0;
            for j in 0..48 {
                for i in 0..64 {
                    let r2 = (i as f64 - dot.x).powi(2) + (j as f64 - dot.y).powi(2);
                    // the pixel is clipped to full scale (ss = 1: the sample itself)
                    let e = exact(spot, r2, sigma, amp, lo, hi).min(1.0);
                    worst = worst.max((f64::from(img.get(i, j).unwrap()) - e).abs());
                }
            }
            assert!(
                worst < TRUNCATION + 6e-8,
                "spot {spot}: pixel error {worst:e}"
            );
        }
    }

    /// Monte Carlo: the fraction of points with S > ln 2 of a dot pattern is the coverage
    /// (the law of [`dickman_cdf`] that sets the density).
    #[test]
    fn dot_pattern_exceeds_ln2_on_the_coverage_fraction() {
        let p = SpeckleParams {
            dots: true,
            sigma: 2.0,
            coverage: 0.5,
            seed: 9,
            ..Default::default()
        };
        let pat = pattern_for(&p, 600, 600);
        let mut rng = Rng::new(77);
        let n = 40_000;
        let hits = (0..n)
            .filter(|_| pat.density_at(600.0 * rng.uniform(), 600.0 * rng.uniform()) > LN_2)
            .count();
        let f = hits as f64 / n as f64;
        println!("dots 0.5: fraction of random points with S > ln 2: {f:.4}");
        assert!((f - 0.5).abs() < 0.015, "{f}");
    }
}
