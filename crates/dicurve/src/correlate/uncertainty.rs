//! What image noise does to a match: the residual a correct match is expected to leave, and the
//! standard deviation of the measured displacement.
//!
//! Both frames carry independent noise of σ_r and σ_d (fraction of full scale, estimated from
//! each frame by [`crate::image::noise`]). The correlation sees the frames standardised by the
//! reference's standard deviation `s` and smoothed by the pre-filter kernel `K` (2-D,
//! separable, `‖K‖² = (Σ k²)²`), so in its units the residual `f − g` of a correct match has
//! per-pixel variance `ν = (σ_r² + σ_d²)·‖K‖² / s²`.
//!
//! **Acceptance.** The ZNSSD of a correct match over `N` usable pixels is then about
//! `C_exp = N ν / Δf²` (`Δf² = Σ f̃²`). A converged point is accepted when
//! `C = 2(1 − ZNCC) <= max(`[`C_FLOOR`]`, `[`NOISE_MARGIN`]` · C_exp)`, capped at [`C_CAP`]:
//! a faint or noisy subset is not rejected for the residual its own noise leaves, and a clean
//! one keeps the floor's allowance for interpolation and shape-function error. An explicit
//! minimum ZNCC replaces the rule.
//!
//! **Uncertainty.** Linearised at the solution, IC-GN moves `p` by `H⁻¹ Σ J r` for a residual
//! `r`; with `r = K n` (`n` white, variance `σ_r² + σ_d²` per pixel, in standardised units)
//! `Var(u) = (σ_r² + σ_d²)/s² · ‖Kᵀ a‖²` with `a = J H⁻¹ e_u`, and `‖a‖² = (H⁻¹)_uu`. The gain
//! `γ_u = ‖Kᵀ a‖² / ‖a‖²` (the share of `a`'s energy the pre-filter passes) depends on the
//! pattern's spectrum, not on the point: it is measured on a sample of solved subsets of the
//! frame ([`filter_gain`], the median is used), and `σ_u = √((σ_r² + σ_d²) γ_u (H⁻¹)_uu) / s`,
//! likewise `σ_v`. Without pre-filter `γ = 1`; the smoothing that interpolation at a sub-pixel
//! position gives the deformed frame's noise is neglected (the prediction is then slightly
//! conservative).
//!
//! **Through the warp.** The inverse-compositional update moves the parameters in the
//! reference's coordinates; the displacement it reports is in the deformed frame's, where a
//! parameter error δ becomes `F δ` with `F = I + ∇u` the warp's gradient at the centre (a
//! subset stretched by λ along y shows its texture's y-gradients λ times weaker in the deformed
//! frame, so the deformed-frame noise, and the reference's mapped through the warp, move v λ
//! times further). The variance factors are therefore `F diag((H⁻¹)_uu, (H⁻¹)_vv) Fᵀ`'s
//! diagonal ([`through_warp`]; the cross term of `H⁻¹` left out): 1 % strain changes σ by
//! 1 %, a 60 % stretch σ_v by 1.6x (against the undeformed frame σ_v was 2.65x too small
//! before the residual-aware σ and 1.58x after it, dense speckle, `tests/large_strain_sigma.rs`),
//! and a rotation turns σ_u and σ_v into each other.
//!
//! The Gauss–Newton matrix is built from the reference's own noisy gradients: each pixel's
//! `f_x²` carries the gradient noise variance `ν_g = (σ_r / s)² Σ d²` (`d` the impulse response
//! of the pre-filter and the spline gradient, [`gradient_noise_gain`]), so `Σ f_x²` over `n`
//! pixels overstates the signal by `n ν_g`. `(H⁻¹)_uu` is scaled by `Σf_x² / (Σf_x² − n ν_g)`
//! ([`signal_share`]; likewise v with `Σ f_y²`): without it faint or noisy subsets were predicted
//! up to 16 % too precise at 2 % noise.

//!
//! **Residual-aware σ.** The noise model assumes the converged residual is the noise's. Where it
//! is larger (the shape function, the pixel footprint or the interpolation leave the warped
//! subset unlike its reference: large strain, strong gradients), the least-squares estimate of
//! the residual variance is the honest one: with `C = 2(1 − ZNCC)` and `C_exp` at the judged
//! noise, the variance is scaled by `r = C / C_exp` once `r` exceeds what the residual's own
//! scatter allows of a noise-limited match, `1 + `[`RESIDUAL_SIGMAS`]` · √(2/(N − 6))`
//! ([`residual_factor`]); below that σ is the noise model's, unchanged. (At the judged noise,
//! not the frames' own: a noise-free frame's tiny noise would make every interpolation residual
//! look large.) The precision rule (`max_sigma`) and the subset growth follow the widened σ: a
//! point it leaves imprecise is solved again on a larger subset, where one fits. First order
//! only (the higher orders' acceptance is not noise-derived either).

use super::subset::Subset;

/// Standard deviations of a noise-limited residual (χ² of `N − 6` degrees of freedom,
/// relative spread `√(2/(N − 6))`) above its expectation before σ is widened.
pub(crate) const RESIDUAL_SIGMAS: f64 = 4.0;

/// The factor on the displacement variance for a converged ZNCC `zncc` of a subset of `count`
/// usable pixels whose noise-limited residual is `expected` (module docs): `C / C_exp` when
/// that exceeds `1 + RESIDUAL_SIGMAS·√(2/(count − 6))`, else 1.
pub(crate) fn residual_factor(zncc: f64, expected: f64, count: f64) -> f64 {
    let c = 2.0 * (1.0 - zncc);
    let dof = (count - 6.0).max(1.0);
    let r = c / expected;
    if r.is_finite() && r > 1.0 + RESIDUAL_SIGMAS * (2.0 / dof).sqrt() {
        r
    } else {
        1.0
    }
}

/// Smallest residual allowance (ZNSSD): that of ZNCC 0.9.
pub(crate) const C_FLOOR: f64 = 0.2;

/// Multiple of the expected residual a correct match may leave.
pub(crate) const NOISE_MARGIN: f64 = 3.0;

/// Largest residual ever accepted (ZNCC 0.5).
pub(crate) const C_CAP: f64 = 1.0;

/// Noise model of a frame pair, in the correlation's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseModel {
    /// `(σ_r² + σ_d²) / s²`: white noise variance of the residual before the pre-filter.
    pub white: f64,
    /// `‖K‖²` of the 2-D pre-filter kernel.
    pub kernel_norm2: f64,
    /// An explicit minimum ZNCC, replacing the noise rule.
    pub fixed_min_zncc: Option<f64>,
}

impl NoiseModel {
    /// `C_exp`, the ZNSSD a correct match of `count` usable pixels and `Δf² = df2` leaves.
    pub fn expected_residual(&self, count: f64, df2: f64) -> f64 {
        count * self.white * self.kernel_norm2 / df2.max(1e-300)
    }

    /// The minimum ZNCC for a subset of `count` usable pixels and `Δf² = df2`.
    pub fn min_zncc(&self, count: f64, df2: f64) -> f64 {
        if let Some(z) = self.fixed_min_zncc {
            return z;
        }
        let expected = self.expected_residual(count, df2);
        // (a NaN expectation falls back to the floor)
        let wanted = NOISE_MARGIN * expected;
        let allowed = if !(wanted > C_FLOOR) {
            C_FLOOR
        } else {
            wanted.min(C_CAP)
        };
        1.0 - 0.5 * allowed
    }
}

/// `(γ_u, γ_v)` of a loaded subset for the separable kernel `k` (odd length, sum 1).
pub(crate) fn filter_gain(s: &Subset, k: &[f64]) -> (f64, f64) {
    let side = 2 * s.half + 1;
    let r = k.len() / 2;
    let big = side + 2 * r;
    let mut out = [0.0f64; 2];
    let mut a = vec![0.0f64; side * side];
    let mut rows = vec![0.0f64; side * big];
    let mut full = vec![0.0f64; big * big];
    for (o, e) in out.iter_mut().zip([0usize, 3]) {
        let mut unit = [0.0f64; 6];
        unit[e] = 1.0;
        let c = s.solve(&unit);
        let h = s.half as f64;
        for j in 0..side {
            let dy = j as f64 - h;
            for i in 0..side {
                let dx = i as f64 - h;
                let q = j * side + i;
                let l = j * s.lanes + i;
                a[q] = f64::from(s.vfx[l]) * (c[0] + c[1] * dx + c[2] * dy)
                    + f64::from(s.vfy[l]) * (c[3] + c[4] * dx + c[5] * dy);
            }
        }
        let norm: f64 = a.iter().map(|v| v * v).sum();
        if !(norm > 0.0) {
            *o = 1.0;
            continue;
        }
        // rows: side x big, then columns: big x big (full convolution)
        rows.fill(0.0);
        for j in 0..side {
            for i in 0..side {
                let v = a[j * side + i];
                for (t, kv) in k.iter().enumerate() {
                    rows[j * big + i + t] += kv * v;
                }
            }
        }
        full.fill(0.0);
        for j in 0..side {
            for x in 0..big {
                let v = rows[j * big + x];
                for (t, kv) in k.iter().enumerate() {
                    full[(j + t) * big + x] += kv * v;
                }
            }
        }
        *o = full.iter().map(|v| v * v).sum::<f64>() / norm;
    }
    (out[0], out[1])
}

/// `Σ d²` of the gradient `f_x` at pixel centres after the pre-filter of σ `prefilter` and the
/// interpolation `kernel`, from the response to a unit impulse.
pub fn gradient_noise_gain(prefilter: f64, kernel: crate::image::interp::Kernel) -> f64 {
    let n = 41;
    let mut data = vec![0.0f32; n * n];
    data[(n / 2) * n + n / 2] = 1.0;
    let Ok(mut img) = crate::image::Image::new(n, n, data) else {
        return 0.0;
    };
    crate::image::smooth::gaussian_in_place(&mut img, prefilter);
    let (fx, _) = crate::image::interp::BSpline::new(&img, kernel).gradients_at_pixels();
    fx.iter().map(|&v| f64::from(v).powi(2)).sum()
}

/// The factor `e / (e − noise)` by which gradient noise energy `noise` in a gradient energy `e`
/// understates `(H⁻¹)`; infinite when noise makes up half of `e` or more.
pub(crate) fn signal_share(e: f64, noise: f64) -> f64 {
    if e > 2.0 * noise {
        e / (e - noise)
    } else {
        f64::INFINITY
    }
}

/// `((H⁻¹)_uu, (H⁻¹)_vv)` of a loaded subset.
pub(crate) fn inverse_diagonal(s: &Subset) -> (f64, f64) {
    let mut e = [0.0f64; 6];
    e[0] = 1.0;
    let cu = s.solve(&e);
    e = [0.0; 6];
    e[3] = 1.0;
    let cv = s.solve(&e);
    (cu[0], cv[3])
}

/// The variance factors of the displacement in the deformed frame from those of the solve's
/// parameters `(du, dv)` (reference coordinates): the diagonal of `F diag(du, dv) Fᵀ` with
/// `F = I + ∇u` of the warp `w` at the subset's centre (module docs, "Through the warp").
pub(super) fn through_warp(w: &crate::field::Warp, du: f64, dv: f64) -> (f64, f64) {
    let (f11, f12, f21, f22) = (1.0 + w.ux, w.uy, w.vx, 1.0 + w.vy);
    (
        f11 * f11 * du + f12 * f12 * dv,
        f21 * f21 * du + f22 * f22 * dv,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_rule_relaxes_with_noise_and_keeps_the_floor() {
        let m = NoiseModel {
            white: 0.0,
            kernel_norm2: 0.16,
            fixed_min_zncc: None,
        };
        assert!((m.min_zncc(225.0, 50.0) - 0.9).abs() < 1e-12);
        let noisy = NoiseModel { white: 0.02, ..m };
        // expected C = 225·0.02·0.16/2 = 0.36: allowed 1.0 (capped) -> 0.5
        assert!((noisy.min_zncc(225.0, 2.0) - 0.5).abs() < 1e-12);
        // expected 0.108 -> allowed 0.324 -> 0.838
        assert!((noisy.min_zncc(225.0, 6.666_666_666_666_667) - 0.838).abs() < 1e-9);
        let fixed = NoiseModel {
            fixed_min_zncc: Some(0.95),
            ..noisy
        };
        assert_eq!(fixed.min_zncc(225.0, 2.0), 0.95);
    }
}
