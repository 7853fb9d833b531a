//! A DIC–FE comparison along a stiffener line ([`crate::compare::Comparison`]) as CSV, written
//! by `process` as `comparison_<line>.csv`: one row per DIC station with the distance from the
//! line's start (mm, 5 decimals), the DIC E_yy and its σ (parametric bootstrap), the FE
//! levelled through the frame's filter and the raw FE table at that distance (8 decimals each,
//! `NaN` where undefined).

use crate::compare::Comparison;
use crate::output::number::fixed;

/// The header of a comparison table.
pub const HEADER: &str = "distance_mm,eyy_dic,eyy_dic_sigma,eyy_fe_levelled,eyy_fe_raw";

/// The text of a comparison's CSV.
pub fn comparison_csv(c: &Comparison) -> String {
    let mut out = format!("{HEADER}\n");
    for r in &c.rows {
        out.push_str(&format!(
            "{},{},{},{},{}\n",
            fixed(r.distance, 5, "NaN"),
            fixed(r.dic, 8, "NaN"),
            fixed(r.dic_sigma, 8, "NaN"),
            fixed(r.levelled, 8, "NaN"),
            fixed(r.raw, 8, "NaN")
        ));
    }
    out
}
