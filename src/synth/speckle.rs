//! A continuous speckle function and its exact rendering under a known deformation.
//!
//! The pattern is a sum of random Gaussian blobs passed through a saturating response,
//!
//! ```text
//! S(X) = Σ_k a_k · exp(−|X − b_k|² / (2 σ_k²)),      I(X) = lo + (hi − lo)·(1 − e^{−S(X)})
//! ```
//!
//! so intensities stay inside `[lo, hi]` however blobs overlap. Blob k is cut off where its term
//! falls below `a_k·e^{−16}` (`|X − b_k|² > 32 σ_k²`), i.e. below 1e-7 of full scale.
//!
//! Rendering: pixel (i, j) of the deformed image is the mean of `n x n` samples at
//! `x = (i − ½ + (p + ½)/n, j − ½ + (q + ½)/n)`; each sample shows the pattern at the reference
//! point `X` with `X + u(X) = x` (solved exactly, [`Deformation::inverse`]). The reference image is
//! the same with `u = 0`. No image is ever made by resampling another image.

use super::deform::Deformation;
use crate::error::{Error, Result};
use crate::image::Image;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Cut-off of a blob, in units of its σ²: |X − b|² < CUTOFF_SIGMA2 · σ².
const CUTOFF_SIGMA2: f64 = 32.0;

/// Parameters of a random speckle pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeckleParams {
    /// Mean blob standard deviation (px).
    pub sigma: f64,
    /// Relative spread of σ: each blob's σ is uniform in `sigma·(1 ± spread)`.
    pub sigma_spread: f64,
    /// Mean optical density `⟨S⟩` (sets the number of blobs: `⟨S⟩ = ρ · 2πσ² · ⟨a⟩`).
    pub coverage: f64,
    /// Intensity where there is no blob (fraction of full scale).
    pub low: f64,
    /// Intensity approached under dense blobs.
    pub high: f64,
    /// Seed of the blob positions, sizes and amplitudes.
    pub seed: u64,
}

impl Default for SpeckleParams {
    fn default() -> Self {
        SpeckleParams {
            sigma: 2.0,
            sigma_spread: 0.25,
            coverage: 0.8,
            low: 0.1,
            high: 0.9,
            seed: 1,
        }
    }
}

impl SpeckleParams {
    pub fn validate(&self) -> Result<()> {
        let ok = self.sigma.is_finite()
            && self.sigma >= 0.3
            && self.sigma <= 50.0
            && (0.0..0.9).contains(&self.sigma_spread)
            && self.coverage.is_finite()
            && self.coverage > 0.0
            && self.coverage <= 20.0
            && (0.0..=1.0).contains(&self.low)
            && (0.0..=1.0).contains(&self.high);
        if ok {
            Ok(())
        } else {
            Err(Error::param(format!(
                "speckle: need 0.3 <= sigma <= 50, 0 <= spread < 0.9, 0 < coverage <= 20, \
                 low and high in [0, 1] (got {self:?})"
            )))
        }
    }
    /// Blobs per px² implied by the coverage.
    pub fn density(&self) -> f64 {
        // ⟨σ²⟩ for σ uniform in s(1 ± p): s²(1 + p²/3); ⟨a⟩ = 1.
        let mean_s2 = self.sigma * self.sigma * (1.0 + self.sigma_spread.powi(2) / 3.0);
        self.coverage / (std::f64::consts::TAU * mean_s2)
    }
}

/// One Gaussian blob.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blob {
    pub x: f64,
    pub y: f64,
    pub sigma: f64,
    pub amplitude: f64,
}

/// Blob data laid out for evaluation: sorted into square cells.
#[derive(Clone, Debug)]
struct Packed {
    x: f64,
    y: f64,
    /// 1 / (2σ²)
    k: f64,
    amp: f64,
    /// cut-off radius²
    r2: f64,
}

/// A speckle pattern: blobs over a rectangular domain, indexed by cells for fast evaluation.
#[derive(Clone, Debug)]
pub struct SpecklePattern {
    low: f64,
    high: f64,
    origin: [f64; 2],
    cell: f64,
    ncx: usize,
    ncy: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `packed` for cell c.
    cell_start: Vec<u32>,
    packed: Vec<Packed>,
    blobs: Vec<Blob>,
}

impl SpecklePattern {
    /// A random pattern covering `[x0, x1] x [y0, y1]` (reference px).
    pub fn random(params: &SpeckleParams, domain: [f64; 4]) -> Result<Self> {
        params.validate()?;
        let [x0, y0, x1, y1] = domain;
        if !(x1 > x0 && y1 > y0 && domain.iter().all(|v| v.is_finite())) {
            return Err(Error::param("speckle domain is empty"));
        }
        let area = (x1 - x0) * (y1 - y0);
        let n = (params.density() * area).round();
        if n > 5e7 {
            return Err(Error::param(format!(
                "speckle: {n} blobs is too many (domain or density too large)"
            )));
        }
        let mut rng = Rng::new(params.seed);
        let blobs = (0..n as usize)
            .map(|_| Blob {
                x: x0 + (x1 - x0) * rng.uniform(),
                y: y0 + (y1 - y0) * rng.uniform(),
                sigma: params.sigma * (1.0 + params.sigma_spread * (2.0 * rng.uniform() - 1.0)),
                amplitude: 0.5 + rng.uniform(),
            })
            .collect();
        Self::from_blobs(blobs, params.low, params.high)
    }

    /// A pattern from explicit blobs.
    pub fn from_blobs(blobs: Vec<Blob>, low: f64, high: f64) -> Result<Self> {
        if blobs.iter().any(|b| {
            !(b.x.is_finite() && b.y.is_finite() && b.sigma > 0.0 && b.amplitude.is_finite())
        }) {
            return Err(Error::param(
                "speckle: blob with non-finite position or sigma <= 0",
            ));
        }
        let max_sigma = blobs.iter().map(|b| b.sigma).fold(0.5, f64::max);
        let cell = (CUTOFF_SIGMA2.sqrt() * max_sigma).max(1.0);
        let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, 1.0f64, 1.0f64);
        if let Some(b) = blobs.first() {
            (x0, y0, x1, y1) = (b.x, b.y, b.x, b.y);
        }
        for b in &blobs {
            x0 = x0.min(b.x);
            y0 = y0.min(b.y);
            x1 = x1.max(b.x);
            y1 = y1.max(b.y);
        }
        let ncx = ((x1 - x0) / cell).floor() as usize + 1;
        let ncy = ((y1 - y0) / cell).floor() as usize + 1;
        let cell_of = |b: &Blob| {
            let cx = (((b.x - x0) / cell) as usize).min(ncx - 1);
            let cy = (((b.y - y0) / cell) as usize).min(ncy - 1);
            cy * ncx + cx
        };
        let mut counts = vec![0u32; ncx * ncy + 1];
        for b in &blobs {
            counts[cell_of(b) + 1] += 1;
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let cell_start = counts.clone();
        let mut fill = counts;
        let mut packed = vec![
            Packed {
                x: 0.0,
                y: 0.0,
                k: 0.0,
                amp: 0.0,
                r2: 0.0
            };
            blobs.len()
        ];
        for b in &blobs {
            let c = cell_of(b);
            packed[fill[c] as usize] = Packed {
                x: b.x,
                y: b.y,
                k: 0.5 / (b.sigma * b.sigma),
                amp: b.amplitude,
                r2: CUTOFF_SIGMA2 * b.sigma * b.sigma,
            };
            fill[c] += 1;
        }
        Ok(SpecklePattern {
            low,
            high,
            origin: [x0, y0],
            cell,
            ncx,
            ncy,
            cell_start,
            packed,
            blobs,
        })
    }

    /// The blobs, in generation order.
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// The same pattern with every blob moved by (dx, dy).
    pub fn translated(&self, dx: f64, dy: f64) -> Result<Self> {
        let blobs = self
            .blobs
            .iter()
            .map(|b| Blob {
                x: b.x + dx,
                y: b.y + dy,
                ..*b
            })
            .collect();
        Self::from_blobs(blobs, self.low, self.high)
    }

    /// Intensity response to an optical density S.
    pub fn response(&self, s: f64) -> f64 {
        self.low + (self.high - self.low) * (1.0 - (-s).exp())
    }

    /// Optical density S at a point (brute force over nearby cells).
    pub fn density_at(&self, x: f64, y: f64) -> f64 {
        let mut cand = Vec::new();
        self.gather(x, y, 0.0, &mut cand);
        cand.iter()
            .map(|&i| {
                let b = &self.packed[i as usize];
                let r2 = (x - b.x).powi(2) + (y - b.y).powi(2);
                if r2 < b.r2 {
                    b.amp * (-b.k * r2).exp()
                } else {
                    0.0
                }
            })
            .sum()
    }

    /// Intensity at a reference point.
    pub fn value(&self, x: f64, y: f64) -> f64 {
        self.response(self.density_at(x, y))
    }

    /// Indices of blobs whose cut-off disk may reach within `radius` of (x, y).
    fn gather(&self, x: f64, y: f64, radius: f64, out: &mut Vec<u32>) {
        out.clear();
        let reach = self.cell + radius;
        let fx0 = ((x - reach - self.origin[0]) / self.cell).floor();
        let fx1 = ((x + reach - self.origin[0]) / self.cell).floor();
        let fy0 = ((y - reach - self.origin[1]) / self.cell).floor();
        let fy1 = ((y + reach - self.origin[1]) / self.cell).floor();
        if fx1 < 0.0 || fy1 < 0.0 || fx0 >= self.ncx as f64 || fy0 >= self.ncy as f64 {
            return;
        }
        let cx0 = fx0.max(0.0) as usize;
        let cy0 = fy0.max(0.0) as usize;
        let cx1 = (fx1 as usize).min(self.ncx - 1);
        let cy1 = (fy1 as usize).min(self.ncy - 1);
        for cy in cy0..=cy1 {
            let row = cy * self.ncx;
            let s = self.cell_start[row + cx0] as usize;
            let e = self.cell_start[row + cx1 + 1] as usize;
            for i in s..e {
                let b = &self.packed[i];
                let d = ((x - b.x).powi(2) + (y - b.y).powi(2)).sqrt();
                if d < b.r2.sqrt() + radius {
                    out.push(i as u32);
                }
            }
        }
    }
}

/// Renders the pattern as seen after deformation `field`: a `width x height` image, each pixel
/// the mean of `supersample x supersample` exact samples.
pub fn render(
    pattern: &SpecklePattern,
    field: &Deformation,
    width: usize,
    height: usize,
    supersample: usize,
) -> Result<Image> {
    field.validate()?;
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
    let separable = field.separable();
    let (col_x, row_y) = if separable {
        let mut cx = Vec::with_capacity(width * n);
        for i in 0..width {
            for o in &offsets {
                cx.push(field.inverse(i as f64 + o, 0.0)?.0[0]);
            }
        }
        let mut ry = Vec::with_capacity(height * n);
        for j in 0..height {
            for o in &offsets {
                ry.push(field.inverse(0.0, j as f64 + o)?.0[1]);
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
            let mut pts: Vec<[f64; 2]> = vec![[0.0; 2]; n * n];
            for (i, out) in row.iter_mut().enumerate() {
                for q in 0..n {
                    for p in 0..n {
                        pts[q * n + p] = if separable {
                            [col_x[i * n + p], row_y[j * n + q]]
                        } else {
                            field
                                .inverse(i as f64 + offsets[p], j as f64 + offsets[q])?
                                .0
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
                pattern.gather(mx, my, spread, &mut cand);
                let mut acc = 0.0;
                for pt in &pts {
                    let mut s = 0.0;
                    for &c in &cand {
                        // SAFETY-free indexing: `cand` holds valid indices from `gather`.
                        let b = &pattern.packed[c as usize];
                        let dx = pt[0] - b.x;
                        let dy = pt[1] - b.y;
                        let r2 = dx * dx + dy * dy;
                        if r2 < b.r2 {
                            s += b.amp * (-b.k * r2).exp();
                        }
                    }
                    acc += pattern.response(s);
                }
                *out = (acc * inv_n2) as f32;
            }
            Ok(())
        })?;
    Image::new(width, height, data)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
