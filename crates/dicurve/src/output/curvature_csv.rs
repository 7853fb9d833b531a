//! CSV rows of side-view measurements.
//!
//! One row per image: `file, chord_px, dome_px, radius_px, curvature_per_px, chord_mm, dome_mm,
//! curvature_per_mm, circle_radius_px, circle_curvature_per_px, circle_rms_px, non_circular,
//! error`. Millimetre columns are `px / S` (curvature `κ · S`) for a scale S in px/mm and empty
//! without one; a failed image has empty numbers and the message in `error`. Radii of a flat
//! strip are written `inf`. Fields holding commas, quotes or line breaks are quoted (RFC 4180).

use crate::curvature::Curvature;
use crate::output::number::{csv_field, shortest};

/// The header line (without newline).
pub const HEADER: &str = "file,chord_px,dome_px,radius_px,curvature_per_px,chord_mm,dome_mm,\
curvature_per_mm,circle_radius_px,circle_curvature_per_px,circle_rms_px,non_circular,error";

/// One CSV row (without newline) for a measured or failed image.
pub fn csv_row(
    file: &str,
    result: &std::result::Result<Curvature, String>,
    px_per_mm: Option<f64>,
) -> String {
    let mut f: Vec<String> = vec![csv_field(file)];
    match result {
        Ok(m) => {
            f.push(shortest(m.chord_px));
            f.push(shortest(m.dome_px));
            f.push(shortest(m.radius_px));
            f.push(shortest(m.curvature_per_px));
            match px_per_mm {
                Some(s) => {
                    f.push(shortest(m.chord_px / s));
                    f.push(shortest(m.dome_px / s));
                    f.push(shortest(m.curvature_per_px * s));
                }
                None => f.extend([String::new(), String::new(), String::new()]),
            }
            f.push(shortest(m.circle.radius_px));
            f.push(shortest(m.circle.curvature_per_px));
            f.push(shortest(m.circle.rms_residual_px));
            f.push(m.non_circular.to_string());
            f.push(String::new());
        }
        Err(e) => {
            f.extend(std::iter::repeat_n(String::new(), 11));
            f.push(csv_field(e));
        }
    }
    f.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_rows_have_as_many_fields_as_the_header() {
        let r = csv_row("a,b.tif", &Err("bad \"thing\"".into()), None);
        assert_eq!(r, "\"a,b.tif\",,,,,,,,,,,,\"bad \"\"thing\"\"\"");
        assert_eq!(HEADER.split(',').count(), 13);
    }
}
