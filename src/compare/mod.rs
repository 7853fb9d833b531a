//! DIC versus FE along a stiffener line: localisation metrics of an E_yy profile, the FE
//! profile levelled through dicurve's own filter ([`levelling`]), the metrics' uncertainty
//! ([`profile_sigma`]) and the verdict on each difference ([`verdict`]).
//!
//! A profile is `(d, E_yy)` with `d` the distance (mm, or px when no scale is known) from the
//! line start on the stiffener edge, running away from the stiffener. Metrics:
//! - far field `E_far` = mean of the finite values with `d ≥ d_far`;
//! - peak `E_peak` = largest finite value, at `d_peak`; peak-to-far ratio `E_peak / E_far`;
//! - boundary-layer decay length δ: least-squares fit of `ln(E − E_far) = a − d/δ` over the
//!   points beyond the peak and before `d_far` whose excess `E − E_far` is at least 10 % of the
//!   peak excess (the exponential `E_far(1 + (k − 1) e^{−d/δ})` of the boundary layer), each
//!   point weighted by its squared excess: under an even strain error σ the log of an excess x
//!   has the error σ/x, so the small excesses of the tail, whose logs a ripple of the far field
//!   or noise would swing most, weigh least;
//! - RMS difference between two profiles: the second interpolated linearly at the first's
//!   distances, over the distances both cover.

pub mod footprint;
pub mod levelling;
pub mod profile_sigma;
pub mod subset_response;
pub mod verdict;

use serde::{Deserialize, Serialize};

/// JSON has no NaN: serde_json writes it as `null`. These read `null` back as NaN, so records
/// with undefined values round-trip.
pub mod serde_nan {
    use serde::{Deserialize, Deserializer};

    /// An `f64` that may be `null` (read as NaN).
    pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    /// A vector of `f64` that may hold `null` (read as NaN).
    pub fn vec<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|a| a.unwrap_or(f64::NAN))
            .collect())
    }

    /// Pairs of `f64` that may be `null` (read as NaN).
    pub fn pairs<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(f64, f64)>, D::Error> {
        Ok(Vec::<(Option<f64>, Option<f64>)>::deserialize(d)?
            .into_iter()
            .map(|(a, b)| (a.unwrap_or(f64::NAN), b.unwrap_or(f64::NAN)))
            .collect())
    }
}

/// Localisation metrics of one profile (NaN where undefined).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileMetrics {
    /// The peak `E_peak`: the largest finite value.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub peak: f64,
    /// Its distance `d_peak`.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub peak_at: f64,
    /// The far field `E_far`: mean of the finite values with `d ≥ d_far`.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub far: f64,
    /// `E_peak / E_far`.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub peak_to_far: f64,
    /// Boundary-layer decay length δ (unit of the distances).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub decay_length: f64,
    /// Points used for the decay fit.
    pub decay_points: usize,
}

/// Metrics of `profile` with the far field beyond `far_from` (same unit as the distances).
pub fn metrics(profile: &[(f64, f64)], far_from: f64) -> ProfileMetrics {
    let fin: Vec<(f64, f64)> = profile
        .iter()
        .copied()
        .filter(|(d, v)| d.is_finite() && v.is_finite())
        .collect();
    let far_v: Vec<f64> = fin
        .iter()
        .filter(|(d, _)| *d >= far_from)
        .map(|p| p.1)
        .collect();
    let far = if far_v.is_empty() {
        f64::NAN
    } else {
        far_v.iter().sum::<f64>() / far_v.len() as f64
    };
    let (peak_at, peak) = fin
        .iter()
        .copied()
        .fold((f64::NAN, f64::NAN), |(pd, pv), (d, v)| {
            if !(v <= pv) {
                (d, v)
            } else {
                (pd, pv)
            }
        });
    let excess = peak - far;
    let pts: Vec<(f64, f64)> = fin
        .iter()
        .filter(|(d, v)| *d >= peak_at && *d < far_from && v - far >= 0.1 * excess)
        .map(|&(d, v)| (d, v - far))
        .collect();
    let decay_length = if pts.len() >= 3 && excess > 0.0 {
        let sw: f64 = pts.iter().map(|p| p.1 * p.1).sum();
        let (mx, my) = (
            pts.iter().map(|p| p.1 * p.1 * p.0).sum::<f64>() / sw,
            pts.iter().map(|p| p.1 * p.1 * p.1.ln()).sum::<f64>() / sw,
        );
        let sxy: f64 = pts
            .iter()
            .map(|p| p.1 * p.1 * (p.0 - mx) * (p.1.ln() - my))
            .sum();
        let sxx: f64 = pts.iter().map(|p| p.1 * p.1 * (p.0 - mx).powi(2)).sum();
        let slope = sxy / sxx;
        if slope < 0.0 {
            -1.0 / slope
        } else {
            f64::NAN
        }
    } else {
        f64::NAN
    };
    ProfileMetrics {
        peak,
        peak_at,
        far,
        peak_to_far: peak / far,
        decay_length,
        decay_points: pts.len(),
    }
}

/// Linear interpolation of a profile sorted by distance (NaN outside its range).
pub fn interpolate(profile: &[(f64, f64)], d: f64) -> f64 {
    if profile.is_empty() || !(d >= profile[0].0) || !(d <= profile[profile.len() - 1].0) {
        return f64::NAN;
    }
    let k = profile.partition_point(|p| p.0 < d);
    if k == 0 {
        return profile[0].1;
    }
    let (a, b) = (profile[k - 1], profile[k]);
    if b.0 == a.0 {
        return b.1;
    }
    a.1 + (b.1 - a.1) * (d - a.0) / (b.0 - a.0)
}

/// RMS of `a − b` at the distances of `a` that `b` covers; (rms, points).
pub fn rms_difference(a: &[(f64, f64)], b: &[(f64, f64)]) -> (f64, usize) {
    let mut b = b.to_vec();
    b.sort_by(|x, y| x.0.total_cmp(&y.0));
    let diffs: Vec<f64> = a
        .iter()
        .map(|&(d, v)| v - interpolate(&b, d))
        .filter(|x| x.is_finite())
        .collect();
    if diffs.is_empty() {
        return (f64::NAN, 0);
    }
    (
        (diffs.iter().map(|x| x * x).sum::<f64>() / diffs.len() as f64).sqrt(),
        diffs.len(),
    )
}

/// The difference of each DIC metric from the levelled FE's, with the DIC's σ
/// ([`verdict::Difference`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricDifferences {
    /// Peak.
    pub peak: verdict::Difference,
    /// Peak position.
    pub peak_at: verdict::Difference,
    /// Far field.
    pub far: verdict::Difference,
    /// Peak-to-far ratio.
    pub peak_to_far: verdict::Difference,
    /// Decay length.
    pub decay_length: verdict::Difference,
}

impl MetricDifferences {
    /// `dic − levelled` per metric with the DIC's σ.
    pub fn of(
        dic: &ProfileMetrics,
        sigma: &profile_sigma::MetricSigma,
        levelled: &ProfileMetrics,
    ) -> MetricDifferences {
        use verdict::Difference as D;
        MetricDifferences {
            peak: D::of(dic.peak, levelled.peak, sigma.peak),
            peak_at: D::of(dic.peak_at, levelled.peak_at, sigma.peak_at),
            far: D::of(dic.far, levelled.far, sigma.far),
            peak_to_far: D::of(dic.peak_to_far, levelled.peak_to_far, sigma.peak_to_far),
            decay_length: D::of(dic.decay_length, levelled.decay_length, sigma.decay_length),
        }
    }
}

/// One distance of a comparison: the DIC profile with its σ, the levelled and the raw FE.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComparisonRow {
    /// Distance from the line's start (the comparison's unit).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub distance: f64,
    /// The DIC value.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub dic: f64,
    /// Its σ.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub dic_sigma: f64,
    /// The levelled FE value.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub levelled: f64,
    /// The raw FE value (the table interpolated linearly; NaN outside it).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub raw: f64,
}

/// DIC and FE side by side on one line: the raw FE, the FE levelled through the frame's own
/// filter, the DIC with its σ, and the verdicts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The stiffener line.
    pub line: String,
    /// The FE profile's file.
    pub fe_file: String,
    /// The front frame compared (its file).
    pub frame: String,
    /// The front frame's field (MV/m).
    pub frame_field_mv_per_m: Option<f64>,
    /// The FE load case's field (MV/m).
    pub fe_field_mv_per_m: Option<f64>,
    /// Metrics of the DIC profile.
    pub dic: ProfileMetrics,
    /// Their σ ([`profile_sigma`], a parametric bootstrap).
    pub dic_sigma: profile_sigma::MetricSigma,
    /// Metrics of the raw FE profile (over the line's own distances).
    pub fe: ProfileMetrics,
    /// Metrics of the levelled FE profile ([`levelling`]).
    pub levelled: ProfileMetrics,
    /// DIC − levelled FE per metric, with σ and verdict.
    pub differences: MetricDifferences,
    /// DIC − raw FE of the peak-to-far ratio, with σ: what a comparison without levelling
    /// would conclude.
    pub raw_peak_to_far: verdict::Difference,
    /// "consistent" when the peak-to-far ratio and the decay length both are, "differs" when
    /// either differs, else "undetermined".
    pub verdict: verdict::Verdict,
    /// One sentence for people.
    pub sentence: String,
    /// The subset weights of the levelling: "reference gradients" or "uniform".
    pub subset_model: String,
    /// How far (unit) before the FE table's first row the levelling held its first value.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub extrapolated: f64,
    /// RMS of DIC − levelled FE over the stations both have.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub rms_difference: f64,
    /// RMS of (DIC − levelled FE) / σ over those stations (near 1 for a right model; the
    /// stations' errors are correlated, so read it as a summary, not a test).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub rms_z: f64,
    /// Stations in those RMS.
    pub rms_points: usize,
    /// The profiles side by side.
    pub rows: Vec<ComparisonRow>,
    /// Unit of distances and decay lengths: "mm" or "px".
    pub distance_unit: String,
}

impl Comparison {
    /// The overall verdict of the peak-to-far and decay-length differences.
    pub fn overall(d: &MetricDifferences) -> verdict::Verdict {
        use verdict::Verdict as V;
        let v = [d.peak_to_far.verdict, d.decay_length.verdict];
        if v.contains(&V::Differs) {
            V::Differs
        } else if v.iter().all(|x| *x == V::Consistent) {
            V::Consistent
        } else {
            V::Undetermined
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_layer_metrics() {
        let p: Vec<(f64, f64)> = (0..400)
            .map(|k| {
                let d = k as f64 * 0.02;
                (d, 0.01 * (1.0 + 2.0 * (-d / 1.0).exp()))
            })
            .collect();
        let m = metrics(&p, 6.0);
        assert!((m.peak_to_far - 3.0).abs() < 0.01, "{m:?}");
        assert!((m.decay_length - 1.0).abs() < 0.02, "{m:?}");
        let (r, n) = rms_difference(&p, &p);
        assert!(r < 1e-15 && n == 400);
    }
}
