//! The deformed frame's pre-filter matched through the warp (issue 39).
//!
//! **Why.** Each frame is pre-filtered in its own pixels. Where the pair deforms by
//! `F = I + ∇u`, the reference's Gaussian `G_σ` (covariance `σ² I`) seen through the warp is a
//! Gaussian of covariance `σ² F Fᵀ` in the deformed frame's pixels; the deformed frame filtered
//! with `σ² I` instead is sharper along a stretch (λ > 1) and blurrier along a compression, so
//! a correct match leaves more than noise: a systematic error growing with the strain (a 60 %
//! stretch without noise, σ 0.7 px: E_yy off by 2.45e-3 in a 5 x 5 window, 2.7e-4 without
//! pre-filter). Matched as below: 2.6e-4 without the pixel term, 1.0e-4 with it
//! (`tests/matched_prefilter.rs`). Without a pre-filter nothing is matched (a compression
//! would call for sharpening the deformed frame).
//!
//! **Match.** The camera's pixels blur each frame in its own pixels too, before any filter: a
//! 1 px box, variance `c = 1/12` px² per axis ([`PIXEL_FOOTPRINT`]). Matching the second
//! moments of the whole blur, pixel and pre-filter, through the warp,
//! `Σ_d + c I = (σ² + c) F Fᵀ`, the deformed frame is filtered with
//!
//! ```text
//! Σ_d = (σ² + c) F_m F_mᵀ − c I
//! ```
//!
//! ([`crate::image::smooth::gaussian_covariance`]; positive definite while
//! `(σ² + c) λ_min² > c`, else no match) for one gradient `F_m` per frame: the
//! component-wise median of the ok points' `F`, from the initial field when one is given,
//! else from a first pass ([`MatchSource`]). A rotation `F = R` leaves `Σ_d = σ² I`. The
//! filter in use is left as it is while what it leaves, `M = F_used⁻¹ F_m` (`F_used = I`
//! unmatched), has principal stretches (`√eig(MᵀM)`) within [`MATCH_STRETCH`] of 1; beyond,
//! the frame is filtered again with `F_m` and correlated once more, from the first pass's field
//! ([`wanted`]). At most one such pass is made. A field whose gradient varies across the frame
//! keeps, at each point, the mismatch `F_m⁻¹ F`; the large-strain warning
//! ([`super::Correlation::warnings`]) judges the median of it.
//!
//! **Noise.** Seen in the reference's coordinates, white noise of the deformed frame filtered by
//! `Σ_d` has about the reference filter's correlation and the point variance `σ_d² Σ k_d²`
//! (`k_d` the sampled matched kernel; `≈ σ_d² σ² / √det Σ_d` of the unmatched `σ_d² Σ k_r²`). The noise model's deformed term is therefore scaled by
//! [`PrefilterMatch::noise_ratio`] `= Σ k_d² / Σ k_r²`.

use crate::field::{Field, Warp};
use crate::image::smooth::{kernel, kernel_covariance};
use serde::Serialize;

/// How far from 1 a principal stretch of the mismatch left by the filter in use may be before
/// the deformed frame is filtered again ([`wanted`]). 5 %: at a 5 % stretch the unmatched
/// filter's noise-free E_yy error is 2e-4 on dense speckle (σ 0.7 px, 5 x 5 window), a fifth of
/// the default target strain noise; frames strained less pay no second pass.
pub(crate) const MATCH_STRETCH: f64 = 0.05;

/// The variance (px², per axis) of a camera pixel's footprint, a 1 px box: `1/12`. Each frame
/// is integrated by its own pixels, a blur that does not deform with the material; it is
/// matched with the pre-filter (module docs).
pub(crate) const PIXEL_FOOTPRINT: f64 = 1.0 / 12.0;

/// Smallest `det F_m` matched: a gradient that folds the frame (or nearly so) is not a warp a
/// Gaussian can follow.
pub(crate) const MIN_DET: f64 = 0.1;

/// Where the matched gradient came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MatchSource {
    /// The median gradient of the initial field (e.g. the previous frame's): one pass.
    InitialField,
    /// The median gradient of a first pass with the filter in use: a second pass followed.
    FirstPass,
}

/// The deformed frame's pre-filter matched to a gradient (recorded in `field.json` under
/// `frames.prefilter_match`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PrefilterMatch {
    /// `F_m = [F11, F12, F21, F22] = [1 + u_x, u_y, v_x, 1 + v_y]`, row-major.
    pub gradient: [f64; 4],
    /// `Σ_d = σ² F_m F_mᵀ` as `[Σxx, Σxy, Σyy]` (px², the deformed frame's pixels).
    pub covariance_px2: [f64; 3],
    /// Where `F_m` came from.
    pub source: MatchSource,
    /// `Σ k_d² / Σ k_r²`: the deformed frame's filtered-noise variance relative to an
    /// unmatched one (module docs).
    pub noise_ratio: f64,
}

impl PrefilterMatch {
    /// The match of a pre-filter of σ `sigma` px to `f`; `None` without pre-filter or when
    /// `det f` < [`MIN_DET`] or `f` is not finite.
    pub fn new(sigma: f64, f: [f64; 4], source: MatchSource) -> Option<PrefilterMatch> {
        let det = f[0] * f[3] - f[1] * f[2];
        if !(sigma > 0.0) || !(det >= MIN_DET) || f.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let c = PIXEL_FOOTPRINT;
        let s2 = sigma * sigma + c;
        let covariance_px2 = [
            s2 * (f[0] * f[0] + f[1] * f[1]) - c,
            s2 * (f[0] * f[2] + f[1] * f[3]),
            s2 * (f[2] * f[2] + f[3] * f[3]) - c,
        ];
        // (σ² + c) F Fᵀ − c I is positive definite while (σ² + c) λ_min² > c
        let [a, b, d] = covariance_px2;
        if !(a > 0.0 && d > 0.0 && a * d - b * b > 1e-6 * a * d) {
            return None;
        }
        let reference: f64 = kernel(sigma).iter().map(|k| k * k).sum::<f64>().powi(2);
        Some(PrefilterMatch {
            gradient: f,
            covariance_px2,
            source,
            noise_ratio: kernel_covariance(covariance_px2).norm2() / reference,
        })
    }
}

/// `F = I + ∇u` of a point's warp, row-major.
pub(crate) fn gradient_of(w: &Warp) -> [f64; 4] {
    [1.0 + w.ux, w.uy, w.vx, 1.0 + w.vy]
}

/// The component-wise median gradient of the ok points; `None` when there is none.
pub(crate) fn median_gradient(field: &Field) -> Option<[f64; 4]> {
    let ok: Vec<[f64; 4]> = field
        .points
        .iter()
        .filter(|p| p.is_ok())
        .map(|p| gradient_of(&p.warp))
        .collect();
    if ok.is_empty() {
        return None;
    }
    Some(std::array::from_fn(|c| {
        crate::stats::median(ok.iter().map(|f| f[c]).collect())
    }))
}

/// `a⁻¹ b` (`a` invertible; NaN otherwise).
pub(crate) fn relative(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let det = a[0] * a[3] - a[1] * a[2];
    let inv = [a[3] / det, -a[1] / det, -a[2] / det, a[0] / det];
    [
        inv[0] * b[0] + inv[1] * b[2],
        inv[0] * b[1] + inv[1] * b[3],
        inv[2] * b[0] + inv[3] * b[2],
        inv[2] * b[1] + inv[3] * b[3],
    ]
}

/// How far from 1 the principal stretch further from 1 is (`√eig(MᵀM)`): a rotation alone
/// gives 0.
pub(crate) fn principal_deviation(m: [f64; 4]) -> f64 {
    let (a, b, c, d) = (m[0], m[1], m[2], m[3]);
    let (c11, c22, c12) = (a * a + c * c, b * b + d * d, a * b + c * d);
    let (mean, r) = (
        0.5 * (c11 + c22),
        (0.25 * (c11 - c22).powi(2) + c12 * c12).sqrt(),
    );
    let (l1, l2) = ((mean + r).sqrt(), (mean - r).max(0.0).sqrt());
    (l1 - 1.0).abs().max((l2 - 1.0).abs())
}

/// The match an initial field calls for: to its median gradient when that deviates from a
/// rotation by [`MATCH_STRETCH`] or more, else `None` (the frame filtered as the reference is).
/// A function of the initial field alone, so that a correlation's filter does not depend on
/// what the buffers held before.
pub(crate) fn for_initial(sigma: f64, initial: Option<&Field>) -> Option<PrefilterMatch> {
    wanted(sigma, None, initial?, MatchSource::InitialField)
}

/// The match a field calls for, given the one in use (`None`: the unmatched filter): a new
/// [`PrefilterMatch`] to the field's median gradient when what the filter in use leaves
/// deviates by [`MATCH_STRETCH`] or more, else `None` (keep the filter in use).
pub(crate) fn wanted(
    sigma: f64,
    used: Option<&PrefilterMatch>,
    field: &Field,
    source: MatchSource,
) -> Option<PrefilterMatch> {
    let f = median_gradient(field)?;
    let left = used.map_or(f, |m| relative(m.gradient, f));
    if !(principal_deviation(left) >= MATCH_STRETCH) {
        return None;
    }
    PrefilterMatch::new(sigma, f, source)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rotation_needs_no_match_and_a_stretch_is_matched_along_it() {
        let (c, s) = (0.6f64, 0.8f64);
        assert!(principal_deviation([c, -s, s, c]) < 1e-12);
        assert!((principal_deviation([1.0, 0.0, 0.0, 1.6]) - 0.6).abs() < 1e-12);
        assert!((principal_deviation([1.0, 0.0, 0.0, 0.7]) - 0.3).abs() < 1e-12);
        // simple shear γ: stretches (√(γ²+4) ± γ)/2
        let g = 0.2f64;
        let want = ((g * g + 4.0).sqrt() + g) / 2.0 - 1.0;
        assert!((principal_deviation([1.0, g, 0.0, 1.0]) - want).abs() < 1e-12);
        // (σ² + c) F Fᵀ − c I: a stretch by 1.6 along y widens y only; a rotation leaves σ² I
        let m = PrefilterMatch::new(0.7, [1.0, 0.0, 0.0, 1.6], MatchSource::FirstPass).unwrap();
        let (s2, c2) = (0.49, 1.0 / 12.0);
        assert!((m.covariance_px2[0] - s2).abs() < 1e-12);
        assert!(m.covariance_px2[1].abs() < 1e-12);
        assert!((m.covariance_px2[2] - ((s2 + c2) * 2.56 - c2)).abs() < 1e-12);
        // a strong compression the blur cannot follow: no match
        assert!(PrefilterMatch::new(0.3, [1.0, 0.0, 0.0, 0.5], MatchSource::FirstPass).is_none());
        assert!(PrefilterMatch::new(0.7, [1.0, 0.0, 0.0, 0.5], MatchSource::FirstPass).is_some());
        let r = PrefilterMatch::new(0.7, [c, -s, s, c], MatchSource::FirstPass).unwrap();
        for (got, want) in r.covariance_px2.iter().zip([s2, 0.0, s2]) {
            assert!((got - want).abs() < 1e-12);
        }
        assert!((r.noise_ratio - 1.0).abs() < 1e-9);
        // the noise ratio ≈ σ² / √det Σ_d (sampled kernels: within 3 %)
        let sy = ((s2 + c2) * 2.56 - c2).sqrt();
        assert!(
            (m.noise_ratio * sy / 0.7 - 1.0).abs() < 0.03,
            "{}",
            m.noise_ratio
        );
        // no pre-filter, a fold or NaN: no match
        assert!(PrefilterMatch::new(0.0, [1.0, 0.0, 0.0, 1.6], MatchSource::FirstPass).is_none());
        assert!(PrefilterMatch::new(0.7, [1.0, 0.0, 0.0, -1.0], MatchSource::FirstPass).is_none());
        assert!(
            PrefilterMatch::new(0.7, [f64::NAN, 0.0, 0.0, 1.0], MatchSource::FirstPass).is_none()
        );
    }

    #[test]
    fn relative_undoes_the_match() {
        let a = [1.1, 0.2, -0.1, 1.4];
        let b = [0.9, 0.05, 0.3, 1.2];
        let m = relative(a, b);
        // a · m = b
        let am = [
            a[0] * m[0] + a[1] * m[2],
            a[0] * m[1] + a[1] * m[3],
            a[2] * m[0] + a[3] * m[2],
            a[2] * m[1] + a[3] * m[3],
        ];
        for (x, y) in am.iter().zip(b) {
            assert!((x - y).abs() < 1e-12);
        }
        assert!(principal_deviation(relative(a, a)) < 1e-12);
    }
}
