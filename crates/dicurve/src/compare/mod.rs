//! DIC versus FE along a stiffener line: localisation metrics of an E_yy profile, the FE
//! profile levelled through dicurve's own filter ([`levelling`]), the metrics' uncertainty
//! ([`profile_sigma`]) and the verdict on each difference ([`verdict`]).
//!
//! A profile is `(d, E_yy)` with `d` the distance (mm, or px when no scale is known) from the
//! line start on the stiffener edge, running away from the stiffener. Metrics:
//! - far field `E_far` = mean of the finite values with `d ≥ d_far`;
//! - peak `E_peak`, at `d_peak`: the vertex of the parabola through the largest finite value
//!   and its two neighbours (when both exist at distinct distances, the three are concave and
//!   both neighbours lie within half the peak excess `E_peak − E_far` of the top, i.e. a rounded
//!   top and not a kink; else the largest value itself): the vertex follows a noisy top smoothly, where the largest
//!   value alone jumps from station to station and is biased up by the noise; peak-to-far ratio
//!   `E_peak / E_far`;
//! - boundary-layer decay length δ: least-squares fit of `E − E_far = A·e^{−(d − d_peak)/δ}` (the
//!   exponential `E_far(1 + (k − 1) e^{−d/δ})` of the boundary layer) to the points with
//!   `d_peak ≤ d < d_far`, on E itself, so that every point weighs by the same strain error
//!   (no threshold, whose noisy crossing would decide which points count): for each δ the best
//!   A is linear, δ is found on a log-spaced scan from 1/1000 to 100 times the fitted range and
//!   refined by golden section; none (NaN) when the best δ is at the scan's end or A ≤ 0;
//! - RMS difference between two profiles: the second interpolated linearly at the first's
//!   distances, over the distances both cover.

pub mod fe_displacement;
pub mod fe_field;
pub mod footprint;
pub(crate) mod kappa;
pub mod levelling;
pub mod map_blocks;
pub(crate) mod nodal_field;
pub mod profile_sigma;
pub mod subset_response;
pub(crate) mod triangulation;
pub mod verdict;
pub mod virtual_dic;

use serde::{Deserialize, Serialize};

pub(crate) use crate::serde_nan;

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
    let top = fin
        .iter()
        .enumerate()
        .fold(None, |best: Option<usize>, (i, &(_, v))| match best {
            Some(b) if !(v > fin[b].1) => Some(b),
            _ => Some(i),
        });
    let (peak_at, peak) = match top {
        None => (f64::NAN, f64::NAN),
        Some(i) => vertex(&fin, i, far),
    };
    let excess = peak - far;
    let pts: Vec<(f64, f64)> = fin
        .iter()
        .filter(|(d, _)| *d >= peak_at && *d < far_from)
        .map(|&(d, v)| (d - peak_at, v - far))
        .collect();
    let decay_length = if pts.len() >= 3 && excess > 0.0 {
        exponential_decay(&pts)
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

/// The vertex (d, value) of the parabola through point `i` of `p` and its neighbours, or the
/// point itself when that parabola does not exist, is not concave or the top is a kink above a
/// far field `far` (module docs).
fn vertex(p: &[(f64, f64)], i: usize, far: f64) -> (f64, f64) {
    let own = p[i];
    if i == 0 || i + 1 >= p.len() {
        return own;
    }
    let ((x0, y0), (x1, y1), (x2, y2)) = (p[i - 1], own, p[i + 1]);
    let floor = if far.is_finite() {
        y1 - 0.5 * (y1 - far)
    } else {
        f64::NEG_INFINITY
    };
    if !(x0 < x1 && x1 < x2 && y0 >= floor && y2 >= floor) {
        return own;
    }
    // y = a (x − x1)² + b (x − x1) + y1 through the three points
    let (h0, h2) = (x0 - x1, x2 - x1);
    let (r0, r2) = ((y0 - y1) / h0, (y2 - y1) / h2);
    let a = (r2 - r0) / (h2 - h0);
    let b = r0 - a * h0;
    if !(a < 0.0) {
        return own;
    }
    let t = (-b / (2.0 * a)).clamp(h0, h2);
    (x1 + t, y1 + a * t * t + b * t)
}

/// δ of the least-squares fit `y = A e^{−x/δ}` to `(x, y)` (module docs); NaN without a decay.
fn exponential_decay(pts: &[(f64, f64)]) -> f64 {
    let range = pts.iter().map(|p| p.0).fold(0.0, f64::max);
    if !(range > 0.0) {
        return f64::NAN;
    }
    // the residual of the best A for a given ln δ, and that A
    let fit = |ln_delta: f64| -> (f64, f64) {
        let delta = ln_delta.exp();
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for &(x, y) in pts {
            let e = (-x / delta).exp();
            sxy += e * y;
            sxx += e * e;
            syy += y * y;
        }
        let a = sxy / sxx;
        (syy - a * sxy, a)
    };
    let (lo, hi) = ((range / 1000.0).ln(), (range * 100.0).ln());
    let n = 80;
    let at = |k: usize| lo + (hi - lo) * k as f64 / n as f64;
    let best = (0..=n)
        .min_by(|&a, &b| fit(at(a)).0.total_cmp(&fit(at(b)).0))
        .unwrap_or(0);
    if best == 0 || best == n {
        return f64::NAN;
    }
    let (mut a, mut b) = (at(best - 1), at(best + 1));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if fit(c).0 < fit(d).0 {
            b = d;
        } else {
            a = c;
        }
    }
    let ln_delta = 0.5 * (a + b);
    if fit(ln_delta).1 > 0.0 {
        ln_delta.exp()
    } else {
        f64::NAN
    }
}

/// Linear interpolation of a profile sorted by distance (NaN outside its range); at a distance
/// given twice (a jump, as an FE node on an interface carries) the later value.
pub(crate) fn interpolate(profile: &[(f64, f64)], d: f64) -> f64 {
    if profile.is_empty() || !(d >= profile[0].0) || !(d <= profile[profile.len() - 1].0) {
        return f64::NAN;
    }
    let k = profile.partition_point(|p| p.0 <= d);
    if k >= profile.len() {
        return profile[profile.len() - 1].1;
    }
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
        // a parabolic top: its vertex between the stations
        let q: Vec<(f64, f64)> = (0..20)
            .map(|k| {
                let d = k as f64;
                (d, 2.0 - 0.01 * (d - 7.3).powi(2))
            })
            .collect();
        let m = metrics(&q, 15.0);
        assert!(
            (m.peak_at - 7.3).abs() < 1e-9 && (m.peak - 2.0).abs() < 1e-12,
            "{m:?}"
        );
        // a jump: the later value at its distance, linear on either side
        let j = [(0.0, 1.0), (1.0, 1.0), (1.0, 3.0), (2.0, 5.0)];
        assert_eq!(interpolate(&j, 1.0), 3.0);
        assert_eq!(interpolate(&j, 0.5), 1.0);
        assert_eq!(interpolate(&j, 1.5), 4.0);
        assert_eq!(interpolate(&j, 2.0), 5.0);
        assert!(interpolate(&j, 2.5).is_nan() && interpolate(&j, -0.1).is_nan());
    }
}
