//! `segments.csv`: the mean curvature of the stated segments of side views (stiffeners and the
//! strip between them; [`crate::curvature::segment_means`]).
//!
//! One row per segment of each image: `file, segment, kind, s_start_px, s_end_px, s_start_mm,
//! s_end_mm, kappa_per_px, kappa_per_mm, points, rms_px, note`. `segment` counts from 1 at the
//! clamp; `s` is arc length from the clamp face; the mm columns are `px / S` (curvature `κ · S`)
//! for a scale S in px/mm and empty without one; a segment without a number has empty κ cells
//! and says why in `note`. Text fields are quoted as RFC 4180 asks.

use crate::curvature::SegmentCurvature;
use crate::output::number::{csv_field, shortest};

/// The header line (without newline).
pub const HEADER: &str = "file,segment,kind,s_start_px,s_end_px,s_start_mm,s_end_mm,\
kappa_per_px,kappa_per_mm,points,rms_px,note";

/// The rows (each with its newline) of one image's segments.
pub fn segment_rows(file: &str, segs: &[SegmentCurvature], px_per_mm: Option<f64>) -> String {
    let mut out = String::new();
    let opt = |v: Option<f64>| v.filter(|v| v.is_finite()).map_or(String::new(), shortest);
    for (i, sg) in segs.iter().enumerate() {
        let kind = sg.kind.name();
        let mm = |v: f64| px_per_mm.map_or(String::new(), |s| shortest(v / s));
        out.push_str(&format!(
            "{},{},{kind},{},{},{},{},{},{},{},{},{}\n",
            csv_field(file),
            i + 1,
            shortest(sg.s_start_px),
            shortest(sg.s_end_px),
            mm(sg.s_start_px),
            mm(sg.s_end_px),
            opt(sg.kappa_per_px),
            opt(sg.kappa_per_px.and_then(|k| px_per_mm.map(|s| k * s))),
            sg.points,
            opt(sg.rms_residual_px),
            csv_field(sg.note.as_deref().unwrap_or(""))
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curvature::SegmentKind;

    #[test]
    fn rows_have_as_many_fields_as_the_header() {
        let segs = [
            SegmentCurvature {
                kind: SegmentKind::Between,
                s_start_px: 0.0,
                s_end_px: 110.0,
                kappa_per_px: Some(0.002),
                points: 80,
                rms_residual_px: Some(0.03),
                note: None,
            },
            SegmentCurvature {
                kind: SegmentKind::Stiffener,
                s_start_px: 110.0,
                s_end_px: 220.0,
                kappa_per_px: None,
                points: 0,
                rms_residual_px: None,
                note: Some("past the free end, sorry".into()),
            },
        ];
        let rows = segment_rows("a.tif", &segs, Some(50.0));
        let lines: Vec<&str> = rows.lines().collect();
        assert_eq!(lines[0], "a.tif,1,between,0,110,0,2.2,0.002,0.1,80,0.03,");
        assert_eq!(
            lines[1],
            "a.tif,2,stiffener,110,220,2.2,4.4,,,0,,\"past the free end, sorry\""
        );
        assert_eq!(HEADER.split(',').count(), 12);
        assert_eq!(lines[0].split(',').count(), 12);
    }
}
