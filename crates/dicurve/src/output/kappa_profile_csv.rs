//! `kappa_profile.csv`: the curvature along the arc of one side view.
//!
//! One row per centre-line point, root to tip: `s_px, s_mm, x_px, y_px, kappa_per_px,
//! kappa_per_mm`. `s` is the arc length from the clamp face, `(x, y)` the centre-line point in
//! image coordinates (px, y down), κ signed as the strip's curvature (positive bowing toward the
//! top for a strip leaving its clamp toward +x), smoothed over the measurement's window. The mm
//! columns are `s / S` and `κ · S` for a scale S in px/mm, empty without one; a point whose
//! window held too few points has empty κ cells.

use crate::curvature::Curvature;
use crate::output::number::shortest;

/// The header line (without newline).
pub const HEADER: &str = "s_px,s_mm,x_px,y_px,kappa_per_px,kappa_per_mm";

/// The whole file, header included.
pub fn kappa_profile_csv(m: &Curvature, px_per_mm: Option<f64>) -> String {
    let mut out = String::with_capacity(64 * (m.centre_line.len() + 1));
    out.push_str(HEADER);
    out.push('\n');
    let finite = |v: f64| {
        if v.is_finite() {
            shortest(v)
        } else {
            String::new()
        }
    };
    for ((p, &s), &k) in m
        .centre_line
        .iter()
        .zip(&m.arc_px)
        .zip(&m.kappa_profile_per_px)
    {
        let (s_mm, k_mm) = match px_per_mm {
            Some(sc) => (finite(s / sc), finite(k * sc)),
            None => (String::new(), String::new()),
        };
        out.push_str(&format!(
            "{},{s_mm},{},{},{},{k_mm}\n",
            shortest(s),
            shortest(p[0]),
            shortest(p[1]),
            finite(k)
        ));
    }
    out
}
