//! `probes.csv`: what every `[[probes]]` probe read in every front frame, in frame order.
//!
//! Columns: `file, voltage_kv, field_mv_per_m, probe, kind` (`point` or `extensometer`),
//! `u_px, v_px` (at the point, or the mean of the gauge's ends), `u_mm, v_mm` (over the scale,
//! empty without one), `exx, eyy, exy` (the strain measure of the capture, at a point; empty for
//! a gauge), `gauge_strain` (a gauge's change of length over its length; empty for a point).
//! Values NaN where the field has none there; numbers in shortest form.

use crate::output::number::{csv_field, shortest};
use crate::strain::probes::ProbeReading;

/// The header line (without newline).
pub const HEADER: &str =
    "file,voltage_kv,field_mv_per_m,probe,kind,u_px,v_px,u_mm,v_mm,exx,eyy,exy,gauge_strain";

/// The rows (with newlines) of one frame's readings; `gauge(name)` says whether a probe is an
/// extensometer.
pub(crate) fn probe_rows(
    file: &str,
    voltage_kv: Option<f64>,
    field_mv_per_m: Option<f64>,
    readings: &[ProbeReading],
    gauge: &dyn Fn(&str) -> bool,
    px_per_mm: Option<f64>,
) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), shortest);
    let mut out = String::new();
    for r in readings {
        let g = gauge(&r.name);
        let mm = |v: f64| px_per_mm.map_or(String::new(), |s| shortest(v / s));
        let point = |v: f64| if g { String::new() } else { shortest(v) };
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            csv_field(file),
            opt(voltage_kv),
            opt(field_mv_per_m),
            csv_field(&r.name),
            if g { "extensometer" } else { "point" },
            shortest(r.u_px),
            shortest(r.v_px),
            mm(r.u_px),
            mm(r.v_px),
            point(r.exx),
            point(r.eyy),
            point(r.exy),
            if g {
                shortest(r.gauge_strain)
            } else {
                String::new()
            },
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_have_as_many_fields_as_the_header() {
        let r = ProbeReading {
            name: "gauge, left".into(),
            u_px: 1.5,
            v_px: -2.0,
            exx: f64::NAN,
            eyy: f64::NAN,
            exy: f64::NAN,
            gauge_strain: 0.012,
        };
        let rows = probe_rows("f.tif", Some(1.2), None, &[r], &|_| true, Some(10.0));
        assert_eq!(
            rows,
            "f.tif,1.2,,\"gauge, left\",extensometer,1.5,-2,0.15,-0.2,,,,0.012\n"
        );
        assert_eq!(HEADER.split(',').count(), 13);
    }
}
