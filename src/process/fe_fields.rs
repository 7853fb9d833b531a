//! FE displacement fields of a capture (`[[fe.fields]]`): their tables read and matched to the
//! front frames.
//!
//! A table is CSV or whitespace separated with four numbers per row, `x, y, u, v` in mm (FE
//! origin at `[fe] origin_px`, x right, y down as in the image); lines that do not start with a
//! number (headers, report banners) are skipped, a numeric row without four finite numbers is an
//! error naming its line. A field is compared with the front frame at its field (MV/m, from the
//! voltage with the actuator's cell thickness) within 0.5 %.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A parsed FE displacement field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeField {
    /// Its table, as given in the manifest.
    pub file: String,
    /// The field of the FE load case (MV/m).
    pub field_mv_per_m: Option<f64>,
    /// `[x, y, u, v]` mm per node.
    pub rows: Vec<[f64; 4]>,
}

impl FeField {
    /// True when this load case is at `field_mv_per_m` (within 0.5 %).
    pub fn matches(&self, field_mv_per_m: Option<f64>) -> bool {
        match (self.field_mv_per_m, field_mv_per_m) {
            (Some(a), Some(b)) => (a - b).abs() <= 0.005 * a.abs().max(b.abs()),
            _ => false,
        }
    }
}

/// The rows of a field table's text (module docs); `what` names it in errors.
pub fn parse_field_rows(text: &str, what: &str) -> Result<Vec<[f64; 4]>> {
    let mut rows = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let cells: Vec<&str> = line
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        if cells.first().is_none_or(|c| c.parse::<f64>().is_err()) {
            continue;
        }
        let vals: Vec<f64> = cells.iter().filter_map(|c| c.parse().ok()).collect();
        if vals.len() != 4 || cells.len() != 4 || vals.iter().any(|v| !v.is_finite()) {
            return Err(Error::Capture(format!(
                "{what}: line {}: expected four finite numbers x, y, u, v (mm)",
                n + 1
            )));
        }
        rows.push([vals[0], vals[1], vals[2], vals[3]]);
    }
    if rows.is_empty() {
        return Err(Error::Capture(format!(
            "{what}: no rows of four numbers found"
        )));
    }
    Ok(rows)
}

/// Reads a field table (module docs).
pub fn read_field_rows(path: &Path) -> Result<Vec<[f64; 4]>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_field_rows(&text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_headers_and_bad_lines() {
        let r = parse_field_rows("x_mm,y_mm,u_mm,v_mm\n0,0,0.1,0.2\n1 0 0.3 0.4\n", "t").unwrap();
        assert_eq!(r, vec![[0.0, 0.0, 0.1, 0.2], [1.0, 0.0, 0.3, 0.4]]);
        let e = parse_field_rows("x\n0,0,0.1\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv: line 2"), "{e}");
        assert!(parse_field_rows("0,0,nan,1\n", "t").is_err());
        assert!(parse_field_rows("header only\n", "t").is_err());
        let f = FeField {
            file: "f".into(),
            field_mv_per_m: Some(22.4),
            rows: r,
        };
        assert!(f.matches(Some(22.45)) && !f.matches(Some(20.0)) && !f.matches(None));
    }
}
