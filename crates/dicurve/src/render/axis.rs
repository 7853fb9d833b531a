//! Axis ticks and their labels, for the PNG charts ([`crate::render::chart`], log-log) and the
//! report's SVG charts (linear). Linear axes step by 1, 2 or 5 x 10^k, about five steps over
//! the data, and end on a tick; log axes mark 1, 2, 5 x 10^k (only the decades over more than
//! two). Labels are decimal, without trailing zeros on linear axes, and `me-k` / `meK` outside
//! 1e-4..1e5 on log axes.

/// Axis ends and ticks spanning `lo..hi` at a step of 1, 2 or 5 x 10^k (about five steps);
/// an empty range is widened to `lo ± 1`.
pub(crate) fn linear_ticks(lo: f64, hi: f64) -> (f64, f64, Vec<f64>) {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 1.0, lo + 1.0)
    };
    let raw = (hi - lo) / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let a = (lo / step).floor() * step;
    let b = (hi / step).ceil() * step;
    let n = ((b - a) / step).round() as usize;
    (a, b, (0..=n).map(|k| a + k as f64 * step).collect())
}

/// A tick label: at most 6 decimals, trailing zeros dropped, never `-0`.
pub(crate) fn linear_label(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Tick values inside a log range `(ln lo, ln hi)`: 1, 2, 5 x 10^k, or only the decades when the
/// range spans more than two.
pub(crate) fn log_ticks((lo, hi): (f64, f64)) -> Vec<f64> {
    let decades = (hi - lo) / 10f64.ln();
    let mantissas: &[f64] = if decades > 2.0 {
        &[1.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    let (k0, k1) = (
        (lo / 10f64.ln()).floor() as i32,
        (hi / 10f64.ln()).ceil() as i32,
    );
    let mut out = Vec::new();
    for k in k0..=k1 {
        for &m in mantissas {
            let v = m * 10f64.powi(k);
            if v.ln() >= lo && v.ln() <= hi {
                out.push(v);
            }
        }
    }
    out
}

/// A tick label: decimal notation from 1e-4 to 1e5, `me-k` / `meK` beyond.
pub(crate) fn log_label(v: f64) -> String {
    let k = v.log10().floor() as i32;
    if (-4..5).contains(&k) {
        let d = (-k).max(0) as usize;
        format!("{v:.d$}")
    } else {
        let m = (v / 10f64.powi(k)).round();
        format!("{m}e{k}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_ticks_and_labels() {
        let t = log_ticks((0.01f64.ln(), 1.0f64.ln()));
        assert_eq!(t.len(), 7); // 0.01 0.02 0.05 0.1 0.2 0.5 1
        assert_eq!(log_label(0.05), "0.05");
        assert_eq!(log_label(200.0), "200");
        assert_eq!(log_label(1e-5), "1e-5");
    }

    #[test]
    fn linear_ticks_and_labels() {
        let (a, b, t) = linear_ticks(0.3, 9.2);
        assert_eq!((a, b), (0.0, 10.0));
        assert_eq!(t, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let (a, b, t) = linear_ticks(-0.0012, 0.0031);
        assert_eq!((a, b, t.len()), (-0.002, 0.004, 7));
        // an empty range is widened to lo ± 1
        assert_eq!(linear_ticks(3.0, 3.0).0, 2.0);
        assert_eq!(linear_label(0.25), "0.25");
        assert_eq!(linear_label(-0.0), "0");
        assert_eq!(linear_label(1e-7), "0");
    }
}
