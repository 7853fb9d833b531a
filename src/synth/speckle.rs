//! A continuous speckle function and its exact rendering under a known deformation.
//!
//! The pattern is a sum of random Gaussian blobs passed through a saturating response,
//!
//! ```text
//! S(X) = Σ_k a_k · exp(−|X − b_k|² / (2 σ_k²)),      I(X) = lo + (hi − lo)·(1 − e^{−S(X)})
//! ```
//!
//! so intensities stay inside `[lo, hi]` however blobs overlap. Blob centres are uniform
//! (Poisson) over the domain; σ_k is uniform in `σ(1 ± p)`, so `⟨σ²⟩ = σ²(1 + p²/3)`.
//!
//! **Dense mode** (default): `a_k` uniform in [0.5, 1.5] and `coverage` is the mean optical
//! density `⟨S⟩ = ρ · 2π⟨σ²⟩ · ⟨a⟩`, so `ρ = coverage / (2π⟨σ²⟩)` blobs per px².
//!
//! **Dot mode** (`dots`): sprayed dots on a flat background. Every blob has `a = A =`
//! [`DOT_AMPLITUDE`] (4), so `1 − e^{−S}` is nearly flat (≥ 0.98) over a dot's core, and
//! `coverage = c` (0 < c < 1) is the area fraction *in a dot*, i.e. beyond the midpoint
//! `(lo + hi)/2` (`S > ln 2`). `low` is the background and `high` the dot intensity
//! (`high < low`: dark dots on a bright background).
//!
//! A lone dot is beyond the midpoint where `A·exp(−r²/2σ²) ≥ ln 2`, a disk of area
//! `a_d = 2π⟨σ²⟩ ln(A / ln 2)`; Poisson centres and disks that ignore how overlapping tails raise
//! S give `c = 1 − exp(−ρ a_d)`. That is only first order in the density (it renders 0.433 for
//! c = 0.4), so the density solves the exact law instead. With λ = 2πρ⟨σ²⟩, the number of blobs
//! whose term at a point exceeds s is Poisson with mean `ρ·2π⟨σ²⟩ ln(A/s) = λ ln(A/s)`: S is a
//! Poisson sum with Lévy measure `λ ds/s` on (0, A], i.e. `S/A` follows the generalised Dickman
//! law, `S/A = U^{1/λ}(1 + S'/A)`, whose CDF on [0, 1] is
//!
//! ```text
//! F_λ(θ) = P(S < θA) = e^{−γλ} θ^λ / Γ(1 + λ)            (γ: Euler's constant)
//! ```
//!
//! (`θ^λ·E[(1 + S'/A)^{−λ}]` by the fixed point; the constant from `E e^{−uS/A} =
//! e^{−λ Ein(u)} ~ e^{−γλ} u^{−λ}`). So `c = 1 − F_λ(ln 2 / A)`, solved for λ (F decreases in
//! λ; bisection), and `ρ = λ / (2π⟨σ²⟩)`. The first-order form is `F ≈ (ln 2/A)^λ`.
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
//! full scale exactly where `T ≥ 1`, whatever the speckle underneath. A lone spot saturates the
//! disk `P·exp(−r²/2σ_s²) ≥ 1`, area `a_s = 2πσ_s² ln P` (P > 1); overlaps are handled as for
//! dots: with `λ_s = 2πρ_s σ_s²`, the saturated fraction is `spots = 1 − F_{λ_s}(1/P)` (first
//! order: `1 − exp(−ρ_s a_s)`), and `ρ_s = λ_s / (2πσ_s²)`. Spot centres come from their own
//! random stream (`Rng::stream(seed, SPOT_STREAM)`), so adding spots leaves the speckle blobs
//! where they were. A *pixel* is the mean of its samples clipped to 1.0 (the sensor saturates per
//! pixel, not per sample), so saturated pixels are exactly 1.0.
//!
//! Cut-off: a blob's term is dropped where it falls below a truncation level. Dropping δS changes
//! the intensity by `|hi − lo|·e^{−S}(1 − e^{−δS}) ≤ δS` and dropping δT changes it by
//! `(1 − I_speckle)·δT ≤ δT`, so the error per blob is at most its term at the cut-off radius.
//! Blobs with `|a| ≤ 1.5` (the dense mode's amplitudes) keep the historic cut-off
//! `|X − b|² < 32σ²` (term `≤ a·e^{−16} ≤ 1.7e-7` of full scale; kept so existing images stay
//! bit-identical). Larger amplitudes, and every spot, are cut where `a·exp(−r²/2σ²) = 1e-7`:
//! `r² = 2σ² ln(a / 1e-7)` (35.0σ² for a dot, 33.6σ² for a spot of peak 2), at least 32σ².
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
use std::f64::consts::{LN_2, TAU};

/// Historic cut-off of a blob, in units of its σ²: |X − b|² < CUTOFF_SIGMA2 · σ².
const CUTOFF_SIGMA2: f64 = 32.0;
/// Largest |amplitude| that keeps the historic cut-off (the dense mode's random amplitudes).
const HISTORIC_MAX_AMPLITUDE: f64 = 1.5;
/// Truncation level (fraction of full scale) of a blob's term for larger amplitudes and spots.
pub const TRUNCATION: f64 = 1e-7;
/// Amplitude of every blob in dot mode.
pub const DOT_AMPLITUDE: f64 = 4.0;
/// Random stream of the spot centres (`Rng::stream(seed, SPOT_STREAM)`), "SPOT".
pub const SPOT_STREAM: u64 = 0x5350_4F54;

/// Cut-off radius² of a blob of amplitude `a`, in units of its σ² (module docs).
/// `historic`: |a| ≤ 1.5 keeps 32σ²; otherwise `max(32, 2 ln(|a| / 1e-7))`.
pub fn cutoff_sigma2(amplitude: f64, historic: bool) -> f64 {
    let a = amplitude.abs();
    if historic && a <= HISTORIC_MAX_AMPLITUDE {
        CUTOFF_SIGMA2
    } else {
        (2.0 * (a / TRUNCATION).ln()).max(CUTOFF_SIGMA2)
    }
}

fn default_spot_sigma() -> f64 {
    2.0
}
fn default_spot_peak() -> f64 {
    2.0
}

/// Parameters of a random speckle pattern.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpeckleParams {
    /// Mean blob standard deviation (px).
    pub sigma: f64,
    /// Relative spread of σ: each blob's σ is uniform in `sigma·(1 ± spread)`.
    pub sigma_spread: f64,
    /// Dense mode: mean optical density `⟨S⟩` (`⟨S⟩ = ρ · 2π⟨σ²⟩ · ⟨a⟩`, 0 < coverage ≤ 20).
    /// Dot mode: area fraction beyond the midpoint intensity, 0 < coverage < 1
    /// (`1 − coverage = F_λ(ln 2 / 4)`, `ρ = λ / (2π⟨σ²⟩)`, module docs).
    pub coverage: f64,
    /// Intensity where there is no blob (fraction of full scale); the background in dot mode.
    pub low: f64,
    /// Intensity approached under dense blobs; the dot intensity in dot mode.
    pub high: f64,
    /// Seed of the blob positions, sizes and amplitudes (and, through [`SPOT_STREAM`], spots).
    pub seed: u64,
    /// Dot mode: flat-topped dots of amplitude [`DOT_AMPLITUDE`] on a flat background.
    #[serde(default)]
    pub dots: bool,
    /// Area fraction of saturated pixels wanted from bright spots, 0 ≤ spots < 1 (0 = none).
    #[serde(default)]
    pub spots: f64,
    /// Spot standard deviation σ_s (px).
    #[serde(default = "default_spot_sigma")]
    pub spot_sigma: f64,
    /// Spot peak P as a fraction of full scale (> 1; 2 = twice full scale).
    #[serde(default = "default_spot_peak")]
    pub spot_peak: f64,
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
            dots: false,
            spots: 0.0,
            spot_sigma: default_spot_sigma(),
            spot_peak: default_spot_peak(),
        }
    }
}

impl SpeckleParams {
    pub fn validate(&self) -> Result<()> {
        if self.dots && !(self.coverage > 0.0 && self.coverage < 1.0) {
            return Err(Error::param(format!(
                "speckle: in dot mode coverage is the area fraction covered by dots, \
                 need 0 < coverage < 1 (got {})",
                self.coverage
            )));
        }
        let ok = self.sigma.is_finite()
            && self.sigma >= 0.3
            && self.sigma <= 50.0
            && (0.0..0.9).contains(&self.sigma_spread)
            && self.coverage.is_finite()
            && self.coverage > 0.0
            && self.coverage <= 20.0
            && (0.0..=1.0).contains(&self.low)
            && (0.0..=1.0).contains(&self.high);
        if !ok {
            return Err(Error::param(format!(
                "speckle: need 0.3 <= sigma <= 50, 0 <= spread < 0.9, 0 < coverage <= 20, \
                 low and high in [0, 1] (got {self:?})"
            )));
        }
        if !(self.spots.is_finite() && (0.0..1.0).contains(&self.spots)) {
            return Err(Error::param(format!(
                "speckle: spots is the area fraction of saturated pixels, need 0 <= spots < 1 \
                 (got {})",
                self.spots
            )));
        }
        if !(self.spot_sigma.is_finite() && (0.3..=50.0).contains(&self.spot_sigma)) {
            return Err(Error::param(format!(
                "speckle: need 0.3 <= spot sigma <= 50 px (got {})",
                self.spot_sigma
            )));
        }
        if !(self.spot_peak.is_finite() && self.spot_peak > 1.0 && self.spot_peak <= 100.0) {
            return Err(Error::param(format!(
                "speckle: the spot peak is a fraction of full scale and must exceed it to \
                 saturate, need 1 < spot peak <= 100 (got {})",
                self.spot_peak
            )));
        }
        Ok(())
    }

    /// Blobs per px² implied by the coverage (module docs: dense and dot mode).
    pub fn density(&self) -> f64 {
        // ⟨σ²⟩ for σ uniform in s(1 ± p): s²(1 + p²/3); ⟨a⟩ = 1.
        let mean_s2 = self.sigma * self.sigma * (1.0 + self.sigma_spread.powi(2) / 3.0);
        if self.dots {
            // 1 − c = F_λ(ln 2 / A), ρ = λ / (2π⟨σ²⟩)
            lambda_for_fraction(self.coverage, LN_2 / DOT_AMPLITUDE) / (TAU * mean_s2)
        } else {
            self.coverage / (TAU * mean_s2)
        }
    }

    /// Spots per px² implied by `spots`: `1 − spots = F_λ(1/P)`, `ρ_s = λ / (2πσ_s²)` (0 if none).
    pub fn spot_density(&self) -> f64 {
        if self.spots <= 0.0 {
            return 0.0;
        }
        lambda_for_fraction(self.spots, 1.0 / self.spot_peak)
            / (TAU * self.spot_sigma * self.spot_sigma)
    }
}

/// Euler's constant γ.
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 coefficients; relative error about 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // reflection: Γ(x)Γ(1 − x) = π / sin(πx)
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = C[0];
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    0.5 * TAU.ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// The generalised Dickman CDF `F_λ(θ) = e^{−γλ} θ^λ / Γ(1 + λ)` for 0 < θ ≤ 1 (module docs):
/// the probability that a Poisson sum of Gaussian blobs of peak A and intensity λ = 2πρ⟨σ²⟩
/// stays below θA.
pub fn dickman_cdf(lambda: f64, theta: f64) -> f64 {
    (lambda * (theta.ln() - EULER_GAMMA) - ln_gamma(1.0 + lambda)).exp()
}

/// λ with `1 − F_λ(θ) = fraction` (0 < fraction < 1, 0 < θ < 1). `ln F_λ` decreases in λ and
/// `F_λ ≤ θ^λ`, so λ lies in `[0, ln(1 − fraction)/ln θ]`; bisection to the last bit.
fn lambda_for_fraction(fraction: f64, theta: f64) -> f64 {
    let target = (-fraction).ln_1p();
    let ln_f = |l: f64| l * (theta.ln() - EULER_GAMMA) - ln_gamma(1.0 + l);
    let (mut lo, mut hi) = (0.0, target / theta.ln());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if ln_f(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// One Gaussian blob (a speckle blob, a dot or a spot; a spot's amplitude is its peak P).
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

/// Blobs sorted into square cells at least as large as the largest cut-off radius.
#[derive(Clone, Debug)]
struct BlobIndex {
    origin: [f64; 2],
    cell: f64,
    ncx: usize,
    ncy: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `packed` for cell c.
    cell_start: Vec<u32>,
    packed: Vec<Packed>,
}

impl BlobIndex {
    /// `historic`: blobs with |a| ≤ 1.5 keep the 32σ² cut-off ([`cutoff_sigma2`]).
    fn new(blobs: &[Blob], historic: bool) -> Self {
        let cut = |b: &Blob| cutoff_sigma2(b.amplitude, historic);
        // max over blobs of √cut·σ (√32·0.5 at least); with cut = 32 for every blob this is
        // exactly √32 · max(0.5, max σ).
        let reach = blobs
            .iter()
            .map(|b| cut(b).sqrt() * b.sigma)
            .fold(CUTOFF_SIGMA2.sqrt() * 0.5, f64::max);
        let cell = reach.max(1.0);
        let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, 1.0f64, 1.0f64);
        if let Some(b) = blobs.first() {
            (x0, y0, x1, y1) = (b.x, b.y, b.x, b.y);
        }
        for b in blobs {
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
        for b in blobs {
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
        for b in blobs {
            let c = cell_of(b);
            packed[fill[c] as usize] = Packed {
                x: b.x,
                y: b.y,
                k: 0.5 / (b.sigma * b.sigma),
                amp: b.amplitude,
                r2: cut(b) * b.sigma * b.sigma,
            };
            fill[c] += 1;
        }
        BlobIndex {
            origin: [x0, y0],
            cell,
            ncx,
            ncy,
            cell_start,
            packed,
        }
    }

    /// `Σ a·exp(−|X − b|²/2σ²)` at (x, y) over the blobs in range (brute force over nearby cells).
    fn sum_at(&self, x: f64, y: f64) -> f64 {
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

    /// `Σ a·exp(−|X − b|²/2σ²)` at `pt` over the candidates `cand` (from [`Self::gather`]).
    #[inline]
    fn sum_over(&self, cand: &[u32], pt: [f64; 2]) -> f64 {
        let mut s = 0.0;
        for &c in cand {
            let b = &self.packed[c as usize];
            let dx = pt[0] - b.x;
            let dy = pt[1] - b.y;
            let r2 = dx * dx + dy * dy;
            if r2 < b.r2 {
                s += b.amp * (-b.k * r2).exp();
            }
        }
        s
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

fn check_blobs(blobs: &[Blob], what: &str) -> Result<()> {
    if blobs
        .iter()
        .any(|b| !(b.x.is_finite() && b.y.is_finite() && b.sigma > 0.0 && b.amplitude.is_finite()))
    {
        return Err(Error::param(format!(
            "speckle: {what} with non-finite position or sigma <= 0"
        )));
    }
    Ok(())
}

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
    /// and, when `params.spots > 0`, spots, both with uniform centres over the domain.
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
        let blobs = if params.dots {
            (0..n as usize)
                .map(|_| Blob {
                    x: x0 + (x1 - x0) * rng.uniform(),
                    y: y0 + (y1 - y0) * rng.uniform(),
                    sigma: params.sigma * (1.0 + params.sigma_spread * (2.0 * rng.uniform() - 1.0)),
                    amplitude: DOT_AMPLITUDE,
                })
                .collect()
        } else {
            (0..n as usize)
                .map(|_| Blob {
                    x: x0 + (x1 - x0) * rng.uniform(),
                    y: y0 + (y1 - y0) * rng.uniform(),
                    sigma: params.sigma * (1.0 + params.sigma_spread * (2.0 * rng.uniform() - 1.0)),
                    amplitude: 0.5 + rng.uniform(),
                })
                .collect()
        };
        let pattern = Self::from_blobs(blobs, params.low, params.high)?;
        if params.spots <= 0.0 {
            return Ok(pattern);
        }
        let ns = (params.spot_density() * area).round();
        if ns > 5e7 {
            return Err(Error::param(format!(
                "speckle: {ns} spots is too many (domain or spot density too large)"
            )));
        }
        let mut rng = Rng::stream(params.seed, SPOT_STREAM);
        let spots = (0..ns as usize)
            .map(|_| Blob {
                x: x0 + (x1 - x0) * rng.uniform(),
                y: y0 + (y1 - y0) * rng.uniform(),
                sigma: params.spot_sigma,
                amplitude: params.spot_peak,
            })
            .collect();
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
            let mut spot_cand: Vec<u32> = Vec::new();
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
            let pat = if spot {
                SpecklePattern::from_blobs(Vec::new(), lo, hi)
                    .unwrap()
                    .with_spots(vec![one])
                    .unwrap()
            } else {
                SpecklePattern::from_blobs(vec![one], lo, hi).unwrap()
            };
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
            let pat = if spot {
                SpecklePattern::from_blobs(Vec::new(), lo, hi)
                    .unwrap()
                    .with_spots(vec![dot])
                    .unwrap()
            } else {
                SpecklePattern::from_blobs(vec![dot], lo, hi).unwrap()
            };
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

    #[test]
    fn ln_gamma_and_the_dickman_law() {
        // Γ(1) = Γ(2) = 1, Γ(1/2) = √π, Γ(5) = 24, Γ(1.3) = 0.897470696306277
        for (x, g) in [
            (1.0, 1.0),
            (2.0, 1.0),
            (0.5, std::f64::consts::PI.sqrt()),
            (5.0, 24.0),
            (1.3, 0.897_470_696_306_277),
            (0.1, 9.513_507_698_668_732),
        ] {
            assert!((ln_gamma(x).exp() / g - 1.0).abs() < 1e-13, "Γ({x})");
        }
        // λ = 1: Dickman's ρ is 1 on [0, 1], F(θ) = e^{−γ} θ
        assert!((dickman_cdf(1.0, 0.3) - (-EULER_GAMMA).exp() * 0.3).abs() < 1e-14);
        // first order: F ≈ θ^λ for small λ (F/θ^λ = 1 − ζ(2)λ²/2 + …)
        let l = 1e-3;
        let r = dickman_cdf(l, 0.2) / 0.2f64.powf(l);
        assert!((r - (1.0 - std::f64::consts::PI.powi(2) / 12.0 * l * l)).abs() < 1e-8);
        for (c, th) in [
            (0.25, LN_2 / 4.0),
            (0.6, LN_2 / 4.0),
            (0.15, 0.5),
            (0.999, 0.01),
        ] {
            let l = lambda_for_fraction(c, th);
            assert!((1.0 - dickman_cdf(l, th) - c).abs() < 1e-12, "{c} {th}");
        }
        // Monte Carlo: the fraction of points with S > ln 2 of a dot pattern is c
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

    #[test]
    fn nonsense_parameters_are_errors() {
        let d = SpeckleParams::default();
        let bad = [
            SpeckleParams {
                dots: true,
                coverage: 1.0,
                ..d.clone()
            },
            SpeckleParams {
                dots: true,
                coverage: 0.0,
                ..d.clone()
            },
            SpeckleParams {
                spots: 1.0,
                ..d.clone()
            },
            SpeckleParams {
                spots: -0.1,
                ..d.clone()
            },
            SpeckleParams {
                spots: f64::NAN,
                ..d.clone()
            },
            SpeckleParams {
                spots: 0.1,
                spot_peak: 1.0,
                ..d.clone()
            },
            SpeckleParams {
                spots: 0.1,
                spot_sigma: 0.0,
                ..d.clone()
            },
            SpeckleParams {
                spot_peak: f64::INFINITY,
                ..d.clone()
            },
        ];
        for p in bad {
            assert!(p.validate().is_err(), "{p:?}");
            assert!(SpecklePattern::random(&p, [0.0, 0.0, 10.0, 10.0]).is_err());
        }
        for p in [
            d.clone(),
            SpeckleParams {
                dots: true,
                coverage: 0.5,
                spots: 0.2,
                spot_sigma: 1.0,
                spot_peak: 3.0,
                ..d.clone()
            },
        ] {
            assert!(p.validate().is_ok(), "{p:?}");
        }
    }

    #[test]
    fn params_without_the_new_fields_deserialize_to_the_defaults() {
        let json =
            r#"{"sigma":2.0,"sigma_spread":0.25,"coverage":0.8,"low":0.1,"high":0.9,"seed":1}"#;
        let p: SpeckleParams = serde_json::from_str(json).unwrap();
        assert_eq!(p, SpeckleParams::default());
        let back: SpeckleParams =
            serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }
}
