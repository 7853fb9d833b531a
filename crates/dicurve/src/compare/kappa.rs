//! Side-view curvatures against the laminate model and the FE, each difference with its σ.
//!
//! Model residuals. α is fitted through the origin by unweighted least squares
//! ([`crate::model::fit_alpha`]): `α = Σ xᵢ yᵢ / Σ xᵢ²`, `xᵢ` the model at α = 1 at frame i's
//! field, `yᵢ` its measured curvature. The residuals are `r = (I − H) y` with the hat matrix
//! `H = x xᵀ / Σ x²`, so for independent measurement errors of σᵢ
//!
//! `var rᵢ = σᵢ² (1 − 2 hᵢ) + hᵢ Σⱼ hⱼ σⱼ²`, `hᵢ = xᵢ² / Σ x²`
//!
//! ([`residual_sigmas`]): a residual is smaller than its measurement's σ because α was fitted
//! to it, most so where the field is highest. The σ of α that the measurement σ gives is
//! `√(Σ xᵢ² σᵢ²) / Σ x²` ([`alpha_sigma`]); the fit's own `alpha_sigma` (from the residuals'
//! scatter) is kept beside it. A σ that is unknown for one frame leaves every residual's σ
//! unknown (NaN).
//!
//! FE: the FE curvature table `(Φ0 MV/m, κ 1/mm)` is read at the frame's field by linear
//! interpolation ([`fe_at`]; no value outside the table's range). The FE is taken as exact, so
//! the difference's σ is the measurement's.

/// σ of each through-origin residual ([module docs](self)) for model values `x` (α = 1) and
/// measurement σ `sigma`; all NaN when a σ is unknown or `x` is all zero.
pub(crate) fn residual_sigmas(x: &[f64], sigma: &[f64]) -> Vec<f64> {
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    if !(sxx > 0.0) || sigma.iter().any(|s| !s.is_finite()) || x.len() != sigma.len() {
        return vec![f64::NAN; x.len()];
    }
    let h: Vec<f64> = x.iter().map(|v| v * v / sxx).collect();
    let shared: f64 = h.iter().zip(sigma).map(|(h, s)| h * s * s).sum();
    h.iter()
        .zip(sigma)
        .map(|(h, s)| (s * s * (1.0 - 2.0 * h) + h * shared).max(0.0).sqrt())
        .collect()
}

/// σ of the through-origin α from the measurement σ ([module docs](self)); NaN when a σ is
/// unknown.
pub fn alpha_sigma(x: &[f64], sigma: &[f64]) -> f64 {
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let v: f64 = x.iter().zip(sigma).map(|(x, s)| x * x * s * s).sum();
    if sxx > 0.0 && x.len() == sigma.len() {
        v.sqrt() / sxx
    } else {
        f64::NAN
    }
}

/// The FE curvature at field `phi` by linear interpolation in `table` (field ascending or not);
/// `None` outside the table's field range or for a table of fewer than 2 rows.
pub(crate) fn fe_at(table: &[(f64, f64)], phi: f64) -> Option<f64> {
    let mut t: Vec<(f64, f64)> = table
        .iter()
        .copied()
        .filter(|(f, k)| f.is_finite() && k.is_finite())
        .collect();
    t.sort_by(|a, b| a.0.total_cmp(&b.0));
    if t.len() < 2 || !phi.is_finite() || phi < t[0].0 || phi > t[t.len() - 1].0 {
        return None;
    }
    let i = t.partition_point(|p| p.0 < phi).clamp(1, t.len() - 1);
    let ((f0, k0), (f1, k1)) = (t[i - 1], t[i]);
    Some(if f1 > f0 {
        k0 + (k1 - k0) * (phi - f0) / (f1 - f0)
    } else {
        k1
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The residual σ and α σ against the scatter of the through-origin fit over simulated
    /// measurements with known, unequal σ.
    #[test]
    fn residual_and_alpha_sigma_match_a_simulation() {
        let x = [0.01, 0.03, 0.06, 0.1, 0.15, 0.21];
        let sigma = [4e-4, 2e-4, 6e-4, 3e-4, 5e-4, 8e-4];
        let alpha = 0.55;
        let n = 40_000;
        let mut rng = Rng::new(3);
        let (mut r2, mut a2) = ([0.0; 6], 0.0);
        let sxx: f64 = x.iter().map(|v| v * v).sum();
        for _ in 0..n {
            let y: Vec<f64> = x
                .iter()
                .zip(&sigma)
                .map(|(x, s)| alpha * x + s * rng.normal())
                .collect();
            let a = x.iter().zip(&y).map(|(x, y)| x * y).sum::<f64>() / sxx;
            a2 += (a - alpha).powi(2);
            for i in 0..6 {
                r2[i] += (y[i] - a * x[i]).powi(2);
            }
        }
        let want = residual_sigmas(&x, &sigma);
        for i in 0..6 {
            let got = (r2[i] / n as f64).sqrt();
            assert!(
                (got / want[i] - 1.0).abs() < 0.02,
                "residual {i}: simulated {got}, formula {}",
                want[i]
            );
        }
        // the last point, with the most leverage, is pulled toward the fit
        assert!(want[5] < 0.8 * sigma[5], "{} against {}", want[5], sigma[5]);
        let got = (a2 / n as f64).sqrt();
        let want = alpha_sigma(&x, &sigma);
        assert!((got / want - 1.0).abs() < 0.02, "α σ {got} against {want}");
        assert!(
            residual_sigmas(&x, &[1e-4, f64::NAN, 1e-4, 1e-4, 1e-4, 1e-4])
                .iter()
                .all(|s| s.is_nan())
        );
    }

    #[test]
    fn fe_curvature_is_read_at_the_field() {
        let t = [(0.0, 0.0), (10.0, 0.02), (20.0, 0.08)];
        assert_eq!(fe_at(&t, 10.0), Some(0.02));
        assert!((fe_at(&t, 15.0).unwrap() - 0.05).abs() < 1e-15);
        assert!((fe_at(&[(20.0, 0.08), (0.0, 0.0)], 5.0).unwrap() - 0.02).abs() < 1e-15);
        assert_eq!(fe_at(&t, 20.5), None);
        assert_eq!(fe_at(&t, -1.0), None);
        assert_eq!(fe_at(&t[..1], 0.0), None);
    }
}
