//! The frames' noise read back from the converged residuals (issue 34): where the single-frame
//! noise estimate ([`crate::image::noise`]) takes fine texture for noise, the match says how
//! much noise there is.
//!
//! **Residual of a noise-limited match.** A first-order match of `N` usable pixels, converged
//! where the warp is right, leaves in the correlation's units (standardised, pre-filtered by
//! `K`) the per-pixel residual variance
//!
//! ```text
//! e = ‖K‖² (w_r + w_d ρ(δ)),      ρ(δ) = ρ₁(δ_x) ρ₁(δ_y),
//! ρ₁(δ) = Σ_m (Σ_i K_i h(δ − m − i))² / Σ_i K_i²
//! ```
//!
//! with `w_r`, `w_d` the reference's and the deformed frame's white noise variances
//! ([`super::uncertainty::NoiseModel`]; `w_d` with its matched share,
//! [`super::matched_prefilter`]) and `ρ₁` the share of the pre-filtered deformed noise that the
//! interpolation at the fractional position `δ` keeps (`h` the spline's interpolant of a unit
//! impulse: 1 at `δ = 0`, least at `δ = ½`). The ZNSSD `C = 2(1 − ZNCC)` then has
//! `E[C Δf²] = (N − 8) e` (six warp parameters, the two means and the scale of ZNSSD fitted), so
//! each such point gives the ratio `q = C Δf² / ((N − 8) e)` of the noise its residual shows to
//! the noise estimated; its relative spread is `√(2/(N − 8))`, 0.1 at 15 x 15.
//!
//! **Calibration.** Over the frame, `s` = the median `q` of the ok first-order points (at
//! least [`MIN_POINTS`]). Model mismatch (large strain, interpolation error, a noise-free
//! frame) makes `q` exceed 1; a noise estimate that read texture as noise makes it fall below
//! (fine speckle of σ 0.6–1 px at 0.25–2 % noise: `s` 0.05–0.8). Frames whose noise is
//! estimated right show `s` ≈ 0.8–0.9, not 1: the fit absorbs more of the pre-filtered noise
//! than its 8 degrees of freedom (the filtered noise shares the band of the pattern's
//! gradients), and the σ model, validated there, has that in its other terms. So the noise is
//! recalibrated only where `s` is clearly below that: when `s <` [`REFERENCE_RATIO`], both
//! frames' noise variances are taken `s / REFERENCE_RATIO` times the estimate for the points'
//! σ (continuous at the threshold); the acceptance rules and the growth decisions keep the
//! estimate. A frame whose noise is underestimated (pixel-correlated noise, which the
//! estimator's fourth difference sees too little of) is not corrected (`s > 1` cannot be told
//! from model mismatch here; the per-point residual-aware σ covers the latter). Pure numbers in
//! and out.

use crate::image::interp::{BSpline, Kernel};
use crate::image::Image;
use serde::Serialize;

/// Fewest ok first-order points whose residuals calibrate a frame.
pub(crate) const MIN_POINTS: usize = 30;

/// The median ratio below which the noise is recalibrated: frames whose noise is estimated
/// right show 0.79–0.82 (dense speckle of σ 1.5–2 px at 0.25–2 % noise, σ 0.7 px pre-filter,
/// `tests/residual_noise.rs`); 0.75 leaves them as they are.
pub(crate) const REFERENCE_RATIO: f64 = 0.75;

/// Fractional positions of the interpolation table.
const STEPS: usize = 32;

/// `ρ₁(δ)` at `δ = i / STEPS` (module docs).
#[derive(Clone, Debug)]
pub(crate) struct InterpolationShare {
    table: [f64; STEPS],
}

impl InterpolationShare {
    /// The table of `kernel` after the sampled pre-filter `prefilter` (its 1-D taps).
    pub(crate) fn new(kernel: Kernel, prefilter: &[f64]) -> InterpolationShare {
        const N: usize = 65;
        const C: usize = N / 2;
        const REACH: i64 = 12;
        let mut data = vec![0.0f32; N * N];
        data[C * N + C] = 1.0;
        let img = Image::new(N, N, data).expect("a fixed-size impulse frame");
        let spline = BSpline::new(&img, kernel);
        let h = |x: f64| spline.value(C as f64 + x, C as f64).unwrap_or(0.0);
        let r = (prefilter.len() / 2) as i64;
        let k2: f64 = prefilter.iter().map(|k| k * k).sum();
        let table = std::array::from_fn(|s| {
            let d = s as f64 / STEPS as f64;
            let total: f64 = (-REACH..=REACH)
                .map(|m| {
                    let a: f64 = prefilter
                        .iter()
                        .enumerate()
                        .map(|(i, k)| k * h(d - (m + i as i64 - r) as f64))
                        .sum();
                    a * a
                })
                .sum();
            total / k2
        });
        InterpolationShare { table }
    }

    /// `ρ(δ) = ρ₁(δ_x) ρ₁(δ_y)` at the position `(x, y)` (px; only the fractional parts count),
    /// linear between the table's entries.
    pub(crate) fn at(&self, x: f64, y: f64) -> f64 {
        self.one(x) * self.one(y)
    }

    fn one(&self, x: f64) -> f64 {
        let f = (x - x.floor()) * STEPS as f64;
        if !f.is_finite() {
            return 1.0;
        }
        let i = (f.floor() as usize).min(STEPS - 1);
        let t = f - i as f64;
        (1.0 - t) * self.table[i] + t * self.table[(i + 1) % STEPS]
    }
}

/// `q = C Δf² / ((N − 8) e)` of a converged point (module docs): ZNCC `zncc`, `count` usable
/// pixels, `Δf = df`, per-pixel residual variance `e` expected from the estimated noise.
pub(crate) fn ratio(zncc: f64, count: f64, df: f64, e: f64) -> f64 {
    2.0 * (1.0 - zncc) * df * df / ((count - 8.0).max(1.0) * e)
}

/// What the residuals said of a frame's noise (recorded in `field.json` under
/// `frames.residual_noise`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ResidualNoise {
    /// The median ratio `s` of the noise the residuals show to the estimated noise.
    pub ratio: f64,
    /// The ok first-order points it was read from.
    pub points: usize,
    /// The factor on the noise variance in the points' σ: `s / REFERENCE_RATIO` below it,
    /// else 1.
    pub variance_factor: f64,
}

/// The calibration of a frame from its points' ratios (NaN entries skipped); `None` with fewer
/// than [`MIN_POINTS`].
pub(crate) fn calibrate(ratios: Vec<f64>) -> Option<ResidualNoise> {
    let q: Vec<f64> = ratios.into_iter().filter(|q| q.is_finite()).collect();
    if q.len() < MIN_POINTS {
        return None;
    }
    let points = q.len();
    let s = crate::stats::median(q);
    let variance_factor = if s < REFERENCE_RATIO {
        s / REFERENCE_RATIO
    } else {
        1.0
    };
    Some(ResidualNoise {
        ratio: s,
        points,
        variance_factor,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_keeps_all_noise_at_a_pixel_and_least_half_way() {
        for prefilter in [vec![1.0], crate::image::smooth::kernel(0.7)] {
            let s = InterpolationShare::new(Kernel::CubicBSpline, &prefilter);
            assert!((s.at(3.0, 7.0) - 1.0).abs() < 1e-6, "{}", s.at(3.0, 7.0));
            let half = s.one(0.5);
            // the pre-filter has taken most of what interpolation would smooth (σ 0.7 px:
            // 0.96 kept half-way)
            let most = if prefilter.len() == 1 { 0.9 } else { 0.99 };
            assert!(half < most && half > 0.3, "{half}");
            for i in 1..STEPS {
                let v = s.table[i];
                assert!(v <= 1.0 + 1e-9 && v >= half - 1e-9, "{i}: {v}");
            }
            // symmetric about ½
            assert!((s.one(0.25) - s.one(0.75)).abs() < 1e-6);
        }
        // a pre-filter leaves less for interpolation to smooth
        let plain = InterpolationShare::new(Kernel::CubicBSpline, &[1.0]);
        let filtered =
            InterpolationShare::new(Kernel::CubicBSpline, &crate::image::smooth::kernel(0.7));
        assert!(filtered.one(0.5) > plain.one(0.5));
    }

    #[test]
    fn a_calibration_needs_points_and_a_clear_shortfall() {
        assert!(calibrate(vec![0.5; MIN_POINTS - 1]).is_none());
        let c = calibrate(vec![0.375; 40]).unwrap();
        assert!((c.variance_factor - 0.5).abs() < 1e-12);
        assert_eq!(calibrate(vec![0.8; 40]).unwrap().variance_factor, 1.0);
        assert_eq!(calibrate(vec![3.0; 40]).unwrap().variance_factor, 1.0);
        let mut v = vec![f64::NAN; 100];
        v.extend([0.3; 40]);
        assert_eq!(calibrate(v).unwrap().points, 40);
    }
}
