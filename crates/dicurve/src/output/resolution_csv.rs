//! The samples of a star measurement as CSV, for `dicurve resolution`: one row per ok sample
//! point, `x_px, y_px, period_px` with 3 decimals, `centre` (1 on the centre line, else 0),
//! `measured, truth, reference` (v in px or ∂v/∂y; the reference is the value the ratio
//! multiplies, [`crate::metrology::resolution`]) with 8, `ratio` (measured / reference) and `fit` (the
//! fitted ratio at that period) with 6.

use crate::metrology::resolution::{Resolution, StarSample};
use crate::output::number::fixed;

/// The samples and the fitted ratio as CSV (module docs).
pub fn resolution_csv(samples: &[StarSample], res: &Resolution) -> String {
    let mut out = String::from("x_px,y_px,period_px,centre,measured,truth,reference,ratio,fit\n");
    for s in samples {
        out.push_str(&format!(
            "{:.3},{:.3},{:.3},{},{},{},{},{},{}\n",
            s.x_px,
            s.y_px,
            s.period_px,
            u8::from(s.centre),
            fixed(s.measured, 8, "NaN"),
            fixed(s.truth, 8, "NaN"),
            fixed(s.reference, 8, "NaN"),
            fixed(s.measured / s.reference, 6, "NaN"),
            fixed(res.ratio_at(s.period_px), 6, "NaN"),
        ));
    }
    out
}
