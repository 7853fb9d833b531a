//! FE displacement fields of a capture (`[[fe.fields]]`): their tables read and matched to the
//! front frames.
//!
//! A table gives `x, y, u, v` in mm per node (FE origin at `[fe] origin_px`, x right, y down as
//! in the image), CSV or whitespace separated, in one of two layouts:
//! - **four numbers per row**, `x, y, u, v`, in that order (lines that do not start with a
//!   number, such as a header, are skipped);
//! - **named columns**, as ABAQUS/CAE's *Report > Field Output* writes them: a header line
//!   whose words include the column names `COOR1`, `COOR2`, `U1`, `U2` (case-insensitive, as the
//!   last part of a word split at `.`, `-` or `:`: `COORD.COOR1`, `COORD-COOR1`, `U-U1`, `U.U1`),
//!   then rows of numbers (node label and other columns allowed). Each column name is one word;
//!   leading label columns may be several (`Node Label`), so the names are matched to the
//!   numbers **from the right**. Every row of a block has as many numbers as its first. A new
//!   header starts a new block (one per part instance). Text lines (report banners, the
//!   `@Loc 1` line, the `Minimum`/`Maximum`/`At Node`/`Total` footer) are skipped.
//!
//! A header line that names some of the four columns but not all is an error naming what is
//! missing; so are a row with a value that is not a number or not finite, a row with another
//! count of numbers than its block's first (or, without a header, than four), and two rows at
//! the same node (within 1e-9 of the table's extent), each naming the file and line. The nodes
//! must then make a 2-D field: a regular lattice ([`crate::compare::fe_field`]) or at least
//! three nodes off one line ([`crate::compare::nodal_field`]), which
//! [`crate::compare::fe_displacement::FeDisplacement`] chooses between.
//!
//! A field is compared with the front frame at its field (MV/m, from the voltage with the
//! actuator's cell thickness) within 0.5 %.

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

/// The column names of a named-column table, for x, y, u, v.
const NAMES: [&str; 4] = ["COOR1", "COOR2", "U1", "U2"];

/// Which of [`NAMES`] a header word is (module docs).
fn column_name(word: &str) -> Option<usize> {
    let last = word.rsplit(['.', '-', ':']).next()?;
    NAMES.iter().position(|n| n.eq_ignore_ascii_case(last))
}

/// The rows of a field table's text (module docs); `what` names it in errors.
pub(crate) fn parse_field_rows(text: &str, what: &str) -> Result<Vec<[f64; 4]>> {
    let err = |line: usize, msg: String| Error::Capture(format!("{what}: line {line}: {msg}"));
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    // named columns: the place of x, y, u, v counted from the right, and the block's width
    let mut named: Option<[usize; 4]> = None;
    let mut width: Option<usize> = None;
    for (n, line) in text.lines().enumerate() {
        let n = n + 1;
        let cells: Vec<&str> = line
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        let Some(first) = cells.first() else {
            continue;
        };
        if first.parse::<f64>().is_err() {
            let found: Vec<(usize, usize)> = cells
                .iter()
                .enumerate()
                .filter_map(|(k, c)| column_name(c).map(|m| (m, cells.len() - 1 - k)))
                .collect();
            if found.is_empty() {
                continue;
            }
            let mut place = [usize::MAX; 4];
            for &(m, from_right) in &found {
                if place[m] != usize::MAX {
                    return Err(err(n, format!("the header names {} twice", NAMES[m])));
                }
                place[m] = from_right;
            }
            let missing: Vec<&str> = (0..4)
                .filter(|&m| place[m] == usize::MAX)
                .map(|m| NAMES[m])
                .collect();
            if !missing.is_empty() {
                return Err(err(
                    n,
                    format!(
                        "the header has no {} column (x, y, u, v are read from the columns \
                         named COOR1, COOR2, U1, U2, e.g. COORD-COOR1 and U-U1)",
                        missing.join(", ")
                    ),
                ));
            }
            named = Some(place);
            width = None;
            continue;
        }
        let vals: Vec<f64> = cells
            .iter()
            .map(|c| c.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| err(n, "a value is not a number".into()))?;
        let row = match named {
            None => {
                if vals.len() != 4 {
                    return Err(err(
                        n,
                        format!(
                            "{} values; expected four numbers x, y, u, v (mm), or a header \
                             naming the columns COOR1, COOR2, U1, U2",
                            vals.len()
                        ),
                    ));
                }
                [vals[0], vals[1], vals[2], vals[3]]
            }
            Some(place) => {
                let need = place.iter().max().map_or(0, |m| m + 1);
                match width {
                    Some(w) if w != vals.len() => {
                        return Err(err(
                            n,
                            format!("{} values where the rows above have {w}", vals.len()),
                        ))
                    }
                    _ if vals.len() < need => {
                        return Err(err(
                            n,
                            format!("{} values; the header's columns need {need}", vals.len()),
                        ))
                    }
                    _ => width = Some(vals.len()),
                }
                place.map(|m| vals[vals.len() - 1 - m])
            }
        };
        if row.iter().any(|v| !v.is_finite()) {
            return Err(err(n, "a value of x, y, u, v is not finite".into()));
        }
        rows.push(row);
        lines.push(n);
    }
    if rows.is_empty() {
        return Err(Error::Capture(format!(
            "{what}: no rows of x, y, u, v found"
        )));
    }
    duplicate_nodes(&rows, &lines, what)?;
    crate::compare::fe_displacement::FeDisplacement::from_rows(&rows, 1.0, [0.0, 0.0]).map_err(
        |e| match e {
            Error::InvalidParameter { reason, .. } => Error::Capture(format!("{what}: {reason}")),
            e => Error::Capture(format!("{what}: {e}")),
        },
    )?;
    Ok(rows)
}

/// An error naming the lines of two rows at the same node (within 1e-9 of the extent).
fn duplicate_nodes(rows: &[[f64; 4]], lines: &[usize], what: &str) -> Result<()> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for r in rows {
        for a in 0..2 {
            lo[a] = lo[a].min(r[a]);
            hi[a] = hi[a].max(r[a]);
        }
    }
    let tol = 1e-9 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let mut order: Vec<usize> = (0..rows.len()).collect();
    order.sort_by(|&a, &b| {
        rows[a][0]
            .total_cmp(&rows[b][0])
            .then(rows[a][1].total_cmp(&rows[b][1]))
    });
    for (k, &a) in order.iter().enumerate() {
        for &b in &order[k + 1..] {
            if rows[b][0] - rows[a][0] > tol {
                break;
            }
            if (rows[b][1] - rows[a][1]).abs() <= tol {
                let (a, b) = (a.min(b), a.max(b));
                return Err(Error::Capture(format!(
                    "{what}: lines {} and {} give the same node ({}, {}) mm; give each node once",
                    lines[a], lines[b], rows[a][0], rows[a][1]
                )));
            }
        }
    }
    Ok(())
}

/// Reads a field table (module docs).
pub(crate) fn read_field_rows(path: &Path) -> Result<Vec<[f64; 4]>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_field_rows(&text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_headers_and_bad_lines() {
        let csv = "x_mm,y_mm,u_mm,v_mm\n0,0,0.1,0.2\n1 0 0.3 0.4\n0,1,0,0\n";
        let r = parse_field_rows(csv, "t").unwrap();
        assert_eq!(r[..2], [[0.0, 0.0, 0.1, 0.2], [1.0, 0.0, 0.3, 0.4]]);
        let e = parse_field_rows("x\n0,0,0.1\n", "t.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv: line 2"), "{e}");
        assert!(parse_field_rows("0,0,nan,1\n1,0,0,0\n0,1,0,0\n", "t").is_err());
        assert!(parse_field_rows("header only\n", "t").is_err());
        let f = FeField {
            file: "f".into(),
            field_mv_per_m: Some(22.4),
            rows: r,
        };
        assert!(f.matches(Some(22.45)) && !f.matches(Some(20.0)) && !f.matches(None));
    }

    /// A report as ABAQUS/CAE's Report > Field Output lays it out (written for this test):
    /// banner, a two-line header with a two-word label column, the values, the footer.
    const REPORT: &str = "\
********************************************************************************
Field Output Report, written Thu Dec 24 10:12:40 2026

Source 1
---------

   ODB: /home/lab/dea/stiffener_2p24kV.odb
   Step: Actuate
   Frame: Increment     20: Step Time =    1.000

Loc 1 : Nodal values from source 1

Output sorted by column \"Node Label\".

Field Output reported at nodes for part: DEA-1

      Node      COORD-COOR1      COORD-COOR2             U-U1             U-U2
     Label           @Loc 1           @Loc 1           @Loc 1           @Loc 1
-----------------------------------------------------------------------------
         1              0.               0.               0.               0.
         2             0.5               0.         1.00E-03               0.
         3              0.              0.5               0.        -2.50E-03
         4             0.5              0.5         1.00E-03        -2.50E-03
         7            0.25             0.12        5.000E-04       -6.00E-04


  Minimum                 0.               0.               0.        -2.50E-03

  At Node                  1                1                1                3

  Maximum                0.5              0.5         1.00E-03               0.
  At Node                  4                4                4                1

  Total                 1.25             1.12         2.50E-03        -5.60E-03
";

    #[test]
    fn an_abaqus_report_is_read_by_its_column_names() {
        let r = parse_field_rows(REPORT, "r.rpt").unwrap();
        assert_eq!(r.len(), 5);
        assert_eq!(r[1], [0.5, 0.0, 1.0e-3, 0.0]);
        assert_eq!(r[4], [0.25, 0.12, 5.0e-4, -6.0e-4]);
        // the columns in another order, comma separated, with a magnitude column
        let csv = "Node,U-U2,COORD-COOR2,U-Magnitude,COORD-COOR1,U-U1\n\
                   1,0.2,0,0.3,0,0.1\n2,0.4,0,0.5,1,0.3\n3,0,1,0,0,0\n";
        let r = parse_field_rows(csv, "t").unwrap();
        assert_eq!(r[..2], [[0.0, 0.0, 0.1, 0.2], [1.0, 0.0, 0.3, 0.4]]);
        let e = |text: &str| parse_field_rows(text, "r.rpt").unwrap_err().to_string();
        // a missing column, named
        let msg = e(&REPORT.replace("U-U2", "U-Magnitude"));
        assert!(
            msg.contains("r.rpt: line 17: the header has no U2 column"),
            "{msg}"
        );
        let msg = e(&REPORT.replace("COORD-COOR1", "X").replace("U-U1", "UR3"));
        assert!(msg.contains("no COOR1, U1 column"), "{msg}");
        // a short row, a NaN, a word among the values
        let msg = e(&REPORT.replace("         7            0.25", "         7     "));
        assert!(
            msg.contains("line 24: 4 values where the rows above have 5"),
            "{msg}"
        );
        let msg = e(&REPORT.replace("5.000E-04", "NaN"));
        assert!(
            msg.contains("line 24: a value of x, y, u, v is not finite"),
            "{msg}"
        );
        let msg = e(&REPORT.replace("5.000E-04", "5.0E-04*"));
        assert!(msg.contains("line 24: a value is not a number"), "{msg}");
        // the same node twice
        let msg = e(&REPORT.replace("0.25             0.12", " 0.5              0.5"));
        assert!(
            msg.contains("lines 23 and 24 give the same node (0.5, 0.5) mm"),
            "{msg}"
        );
        // too few nodes, nodes on one line
        let three: String = REPORT.lines().take(21).collect::<Vec<_>>().join("\n");
        let msg = e(&three);
        assert!(msg.contains("r.rpt: FE field: 2 rows; at least 3"), "{msg}");
        let msg = e("0,0,0,0\n1,1,0,0\n2,2,0,0\n3,3,0,0\n");
        assert!(
            msg.contains("r.rpt: FE field: all rows lie on one line"),
            "{msg}"
        );
    }
}
