//! Small statistics shared by the stages, the sidecars and the sweep: the median, percentiles,
//! the mean and (population) standard deviation, and the Pareto front of (time, error) points.
//!
//! **Percentile** `q` of n values: the order statistic of rank `round((n − 1)·q)` (0-based), no
//! interpolation between neighbours.
//!
//! **Pareto front** in (time, error), both minimised: a point is on the front when no other point
//! has time ≤ and error ≤ with at least one strictly smaller; ties (identical points) are all on
//! the front; points with a non-finite coordinate are never on it. The *gap* of a point is its
//! time over the least time of a front point with error ≤ its error (1 on the front).

/// Median of the finite values of a list (the mean of the two middle values for an even count);
/// NaN when there is none.
/// Found by selection (linear time), the same values as sorting.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (below, &mut mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        return mid;
    }
    // the largest of the lower half is the other middle value
    let low = below.iter().copied().max_by(f64::total_cmp).unwrap_or(mid);
    0.5 * (low + mid)
}

/// Percentile `q` (0..=1) of the values (module docs), found by selection: `v` is reordered;
/// NaN for an empty list.
pub fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Mean and population standard deviation `√(Σ(x − m)²/n)` of a list (NaN for an empty one).
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Non-dominated points of `(time, error)`, both minimised (see the module docs): `true` for
/// each point on the front.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            t.is_finite()
                && e.is_finite()
                && !points.iter().any(|&(t2, e2)| {
                    t2.is_finite() && e2.is_finite() && t2 <= t && e2 <= e && (t2 < t || e2 < e)
                })
        })
        .collect()
}

/// Time of point `k` over the least time of a front point with error ≤ its error, and that
/// point's index; `None` when point k is missing or not finite.
pub fn front_gap(points: &[(f64, f64)], k: usize) -> Option<(f64, usize)> {
    let (t, e) = *points.get(k)?;
    if !(t.is_finite() && e.is_finite()) {
        return None;
    }
    let front = pareto_front(points);
    points
        .iter()
        .enumerate()
        .filter(|&(i, p)| front[i] && p.1 <= e)
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .map(|(i, p)| (t / p.0, i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_selected_median_is_the_sorted_one() {
        let mut r = crate::rng::Rng::new(5);
        for n in 1..60 {
            // with ties: values on a coarse lattice
            let v: Vec<f64> = (0..n).map(|_| (r.uniform() * 7.0).floor() - 3.0).collect();
            let mut s = v.clone();
            s.sort_by(f64::total_cmp);
            let want = if n % 2 == 1 {
                s[n / 2]
            } else {
                0.5 * (s[n / 2 - 1] + s[n / 2])
            };
            assert_eq!(median(v).to_bits(), want.to_bits(), "n {n}");
        }
    }

    #[test]
    fn median_skips_non_finite_values() {
        assert_eq!(median(vec![3.0, f64::NAN, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, f64::INFINITY, 2.0, 3.0]), 2.5);
        assert!(median(vec![f64::NAN]).is_nan());
        assert!(median(Vec::new()).is_nan());
    }

    #[test]
    fn percentile_is_the_nearest_rank() {
        let mut v: Vec<f64> = (0..200).rev().map(f64::from).collect();
        // round(199 · 0.99) = 197
        assert_eq!(percentile(&mut v, 0.99), 197.0);
        assert_eq!(percentile(&mut v, 0.0), 0.0);
        assert!(percentile(&mut [], 0.5).is_nan());
    }

    #[test]
    fn mean_std_is_the_population_statistic() {
        assert_eq!(mean_std(&[1.0, 3.0]), (2.0, 1.0));
        let (m, s) = mean_std(&[]);
        assert!(m.is_nan() && s.is_nan());
    }
}
