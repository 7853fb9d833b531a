//! The parameters of a random speckle pattern ([`SpeckleParams`]) and the blob densities they
//! imply: the coverage law.
//!
//! Blob centres are uniform (Poisson) over the domain; σ_k is uniform in `σ(1 ± p)`, so
//! `⟨σ²⟩ = σ²(1 + p²/3)`.
//!
//! **Dense mode** (default): `a_k` uniform in [0.5, 1.5] and `coverage` is the mean optical
//! density `⟨S⟩ = ρ · 2π⟨σ²⟩ · ⟨a⟩`, so `ρ = coverage / (2π⟨σ²⟩)` blobs per px².
//!
//! **Dot mode** (`dots`): every blob has `a = A =` [`DOT_AMPLITUDE`] (4), and `coverage = c`
//! (0 < c < 1) is the area fraction *in a dot*, i.e. beyond the midpoint intensity (`S > ln 2`).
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
//! **Saturated spots** (`spots > 0`): a spot of σ_s and peak P saturates the disk
//! `P·exp(−r²/2σ_s²) ≥ 1`, area `a_s = 2πσ_s² ln P` (P > 1); overlaps are handled as for dots:
//! with `λ_s = 2πρ_s σ_s²`, the saturated fraction is `spots = 1 − F_{λ_s}(1/P)` (first order:
//! `1 − exp(−ρ_s a_s)`), and `ρ_s = λ_s / (2πσ_s²)`.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::{LN_2, TAU};

/// Amplitude of every blob in dot mode.
pub const DOT_AMPLITUDE: f64 = 4.0;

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
    /// Seed of the blob positions, sizes and amplitudes (and, through
    /// [`SPOT_STREAM`](super::speckle::SPOT_STREAM), spots).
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
    /// Checks the ranges given with each field; the error says which is wrong.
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
#[cfg(test)]
pub(crate) fn dickman_cdf(lambda: f64, theta: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::SpecklePattern;

    #[test]
    fn ln_gamma_and_the_dickman_law() {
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
