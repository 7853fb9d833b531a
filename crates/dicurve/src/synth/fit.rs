//! A speckle model fitted to a real frame, so that analytic cases can be rendered with a pattern
//! like the user's (`dicurve sweep --like`).
//!
//! The renderer's intensity ([`crate::synth::speckle`]) is `I = lo + (hi − lo)(1 − Z)`,
//! `Z = e^{−S}` with `S` a Poisson shot-noise sum of Gaussian blobs (amplitude a uniform in
//! [0.5, 1.5]). Campbell's theorem gives `E[Z^k] = exp(−c·q_k)`, `q_k = E_a[Ein(k·a)]`,
//! `Ein(x) = ∫₀ˣ (1 − e^{−t})/t dt`, c the coverage. So the skewness of I (= −skew Z, blobs
//! brighter than the background) fixes c, the standard deviation fixes `hi − lo`, the mean fixes
//! `lo`; blob σ comes from the gradient-to-variance ratio `⟨|∇I|²⟩/Var I` (= 1/σ² for S).
//! A few rounds of rendering a pattern with the fitted parameters and correcting each quantity by
//! the ratio of the frame's statistic to the rendered one absorb pixel integration and the
//! non-linear response. The frame itself is never warped.
//!
//! Statistics are taken over the central (at most 1024 x 1024 px) part of the frame; gradients
//! are central differences.

use crate::error::{Error, Result};
use crate::image::Image;
use crate::synth::{render, Deformation, SpeckleParams, SpecklePattern};
use serde::Serialize;

/// Statistics of a frame used by the pattern fit.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PatternStats {
    /// Mean intensity (fraction of full scale).
    pub mean: f64,
    /// Standard deviation of the intensity (fraction of full scale).
    pub std: f64,
    /// Skewness of the intensity (positive for bright blobs on a dark background).
    pub skewness: f64,
    /// `⟨|∇I|²⟩ / Var I` (1/px²), central differences.
    pub gradient_ratio: f64,
}

/// Statistics of the central (at most 1024 x 1024 px) part of an image.
pub(crate) fn pattern_stats(img: &Image) -> Result<PatternStats> {
    let (w, h) = (img.width(), img.height());
    if w < 16 || h < 16 {
        return Err(Error::param(format!(
            "pattern fit: frame {w} x {h} px is too small (16 x 16 at least)"
        )));
    }
    let (cw, ch) = (w.min(1024), h.min(1024));
    let (x0, y0) = ((w - cw) / 2, (h - ch) / 2);
    let d = img.data();
    let at = |x: usize, y: usize| f64::from(d[y * w + x]);
    let (mut n, mut s1) = (0.0, 0.0);
    for y in y0..y0 + ch {
        for x in x0..x0 + cw {
            s1 += at(x, y);
            n += 1.0;
        }
    }
    let mean = s1 / n;
    let (mut s2, mut s3) = (0.0, 0.0);
    for y in y0..y0 + ch {
        for x in x0..x0 + cw {
            let e = at(x, y) - mean;
            s2 += e * e;
            s3 += e * e * e;
        }
    }
    let var = s2 / n;
    let (mut g2, mut ng) = (0.0, 0.0);
    for y in y0 + 1..y0 + ch - 1 {
        for x in x0 + 1..x0 + cw - 1 {
            let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
            let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
            g2 += gx * gx + gy * gy;
            ng += 1.0;
        }
    }
    if !(var > 1e-10) || !var.is_finite() {
        return Err(Error::Measurement(
            "pattern fit: the frame has no texture (constant intensity)".into(),
        ));
    }
    Ok(PatternStats {
        mean,
        std: var.sqrt(),
        skewness: s3 / n / var.powf(1.5),
        gradient_ratio: g2 / ng / var,
    })
}

/// `Ein(x) = ∫₀ˣ (1 − e^{−t})/t dt` (power series; x ≤ 30).
fn ein(x: f64) -> f64 {
    let (mut term, mut sum) = (1.0, 0.0);
    for k in 1..200 {
        term *= x / k as f64; // x^k / k!
        let t = term / k as f64;
        sum += if k % 2 == 1 { t } else { -t };
        if t.abs() < 1e-17 * sum.abs().max(1e-300) {
            break;
        }
    }
    sum
}

/// `q_k = E_a[Ein(k·a)]` for a uniform in [0.5, 1.5] (Simpson, 64 intervals).
fn q(k: f64) -> f64 {
    let n = 64;
    let h = 1.0 / n as f64;
    (0..=n)
        .map(|i| {
            let wgt = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            wgt * ein(k * (0.5 + i as f64 * h))
        })
        .sum::<f64>()
        * h
        / 3.0
}

/// Moments `E[Z]`, `E[Z²]`, `E[Z³]` of `Z = e^{−S}` at coverage c.
fn z_moments(c: f64) -> [f64; 3] {
    [
        (-c * q(1.0)).exp(),
        (-c * q(2.0)).exp(),
        (-c * q(3.0)).exp(),
    ]
}

/// Skewness of I (bright blobs) at coverage c, and the std of Z.
fn model_skew(c: f64) -> (f64, f64) {
    let [m1, m2, m3] = z_moments(c);
    let var = (m2 - m1 * m1).max(1e-300);
    (
        -(m3 - 3.0 * m1 * m2 + 2.0 * m1.powi(3)) / var.powf(1.5),
        var.sqrt(),
    )
}

/// Coverage whose model skewness is `target` (bisection on ln c over [0.02, 20]).
fn coverage_for_skew(target: f64) -> f64 {
    let (mut lo, mut hi) = (0.02f64.ln(), 20f64.ln());
    // skewness decreases with coverage
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if model_skew(mid.exp()).0 > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// A fitted speckle model and the statistics it matches.
#[derive(Clone, Debug, Serialize)]
pub struct SpeckleFit {
    /// The fitted model (blob σ, coverage, low and high intensity; the rest default).
    pub params: SpeckleParams,
    /// Statistics of the frame fitted to.
    pub frame: PatternStats,
    /// Statistics of a pattern rendered with `params` (the last check).
    pub rendered: PatternStats,
}

/// Statistics of a 320 x 320 px pattern rendered with `p`.
fn render_stats(p: &SpeckleParams) -> Result<PatternStats> {
    let n = 320usize;
    let m = 8.0 * p.sigma + 4.0;
    let pat = SpecklePattern::random(p, [-m, -m, n as f64 + m, n as f64 + m])?;
    let img = render(&pat, &Deformation::translation(0.0, 0.0), n, n, 4)?;
    pattern_stats(&img)
}

/// Fits blob σ, coverage and the low/high intensities of the speckle model to a frame (module
/// docs). Blobs are taken brighter than the background.
pub fn fit_speckle(frame: &Image) -> Result<SpeckleFit> {
    let st = pattern_stats(frame)?;
    let base = SpeckleParams::default();
    let mut skew_target = st.skewness;
    let mut sigma = (1.0 / st.gradient_ratio).sqrt().clamp(0.3, 50.0);
    let mut contrast_scale = 1.0;
    let mut params = base.clone();
    let mut rendered = st;
    for round in 0..4 {
        let c = coverage_for_skew(skew_target).clamp(0.02, 20.0);
        let (_, zstd) = model_skew(c);
        let [m1, _, _] = z_moments(c);
        let contrast = (contrast_scale * st.std / zstd).min(1.0);
        let low = (st.mean - contrast * (1.0 - m1)).clamp(0.0, 1.0);
        let high = (low + contrast).clamp(0.0, 1.0);
        params = SpeckleParams {
            sigma,
            coverage: c,
            low,
            high,
            ..base.clone()
        };
        if round == 3 {
            break;
        }
        rendered = render_stats(&params)?;
        // correct each quantity by the frame / rendered ratio of its statistic
        sigma = (sigma * (rendered.gradient_ratio / st.gradient_ratio).sqrt()).clamp(0.3, 50.0);
        contrast_scale *= st.std / rendered.std;
        skew_target += st.skewness - rendered.skewness;
    }
    params.validate()?;
    Ok(SpeckleFit {
        params,
        frame: st,
        rendered,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ein_matches_known_values() {
        // Ein(1) = γ + ln 1 + E1(1) = 0.5772156649 + 0.2193839344
        assert!((ein(1.0) - 0.796_599_599_3).abs() < 1e-9);
        assert!((ein(1e-3) - (1e-3 - 0.25e-6)).abs() < 1e-10);
    }
}
