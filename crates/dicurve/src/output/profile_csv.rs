//! A line profile ([`crate::strain::profile::line_profile`]) as CSV, for `dicurve profile` and
//! the stiffener-line profiles of `process`: `distance_px` with 3 decimals, `distance_mm` with
//! 5 (empty without a scale), the value with 8 decimals or `NaN`; one row per station.

use crate::output::number::fixed;

/// Whether a profile CSV has the `distance_mm` column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MmColumn {
    /// Only when a scale is known (`dicurve profile`).
    WithScale,
    /// Always; empty without a scale (the `process` profiles, so that every frame's file has
    /// the same columns).
    Always,
}

/// A profile as CSV: header `distance_px[,distance_mm],<value>` and one row per station
/// (see the module docs for the number formats).
pub fn profile_csv(
    points: &[(f64, f64)],
    px_per_mm: Option<f64>,
    value: &str,
    mm: MmColumn,
) -> String {
    let with_mm = mm == MmColumn::Always || px_per_mm.is_some();
    let mut out = if with_mm {
        format!("distance_px,distance_mm,{value}\n")
    } else {
        format!("distance_px,{value}\n")
    };
    for &(d, v) in points {
        let v = fixed(v, 8, "NaN");
        match (with_mm, px_per_mm) {
            (true, Some(s)) => out.push_str(&format!("{d:.3},{:.5},{v}\n", d / s)),
            (true, None) => out.push_str(&format!("{d:.3},,{v}\n")),
            (false, _) => out.push_str(&format!("{d:.3},{v}\n")),
        }
    }
    out
}
