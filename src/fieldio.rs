//! Reading `field.csv` (as written by [`crate::export::field_csv`]) back into a [`Field`].
//!
//! The grid is inferred from the `x_px`, `y_px` columns: origin at the smallest x and y, step the
//! greatest common divisor of the coordinate offsets (or the step given), size from the largest.
//! Rows may come in any order; grid points without a row, and rows with `valid = 0`, become
//! invalid points. The CSV does not store *why* a point is invalid, so those points get the
//! status [`Status::Unreached`]. The strain columns are read too ([`FieldTable::strain`]).

use crate::error::{Error, Result};
use crate::export::FIELD_CSV_HEADER;
use crate::field::{Field, Grid, Point, Status, Warp};
use crate::kinematics::GreenLagrange;

/// A parsed `field.csv`: the displacement field and the strain columns as stored (NaN where
/// absent or invalid).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldTable {
    pub field: Field,
    pub strain: Vec<GreenLagrange>,
}

fn perr(line: usize, reason: impl Into<String>) -> Error {
    Error::Parse {
        line,
        reason: reason.into(),
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Parses `field.csv` text into a field (see the module docs).
pub fn parse_field_csv(text: &str) -> Result<Field> {
    parse_field_table(text, None).map(|t| t.field)
}

/// Parses `field.csv` text, with the strain columns; `step` forces the grid step (px).
pub fn parse_field_table(text: &str, step: Option<usize>) -> Result<FieldTable> {
    let mut lines = text.lines().enumerate();
    let header = loop {
        match lines.next() {
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((n, l)) => break (n + 1, l.trim()),
            None => return Err(perr(1, "empty file: no header")),
        }
    };
    if header.1 != FIELD_CSV_HEADER {
        return Err(perr(
            header.0,
            format!(
                "expected the header '{FIELD_CSV_HEADER}', found '{}'",
                header.1
            ),
        ));
    }
    struct Row {
        line: usize,
        x: usize,
        y: usize,
        vals: [f64; 6],
        valid: bool,
    }
    let mut rows = Vec::new();
    for (n, l) in lines {
        let line = n + 1;
        let l = l.trim();
        if l.is_empty() {
            continue;
        }
        let cols: Vec<&str> = l.split(',').map(str::trim).collect();
        if cols.len() != 9 {
            return Err(perr(
                line,
                format!("expected 9 comma-separated columns, found {}", cols.len()),
            ));
        }
        let coord = |c: &str, name: &str| -> Result<usize> {
            c.parse::<usize>().map_err(|_| {
                perr(
                    line,
                    format!("{name} '{c}' is not a non-negative integer pixel position"),
                )
            })
        };
        let x = coord(cols[0], "x_px")?;
        let y = coord(cols[1], "y_px")?;
        let mut vals = [0.0; 6];
        for (k, name) in ["u_px", "v_px", "exx", "eyy", "exy", "zncc"]
            .iter()
            .enumerate()
        {
            let c = cols[2 + k];
            vals[k] = c
                .parse::<f64>()
                .map_err(|_| perr(line, format!("{name} '{c}' is not a number")))?;
        }
        let valid = match cols[8] {
            "1" => true,
            "0" => false,
            other => return Err(perr(line, format!("valid '{other}' is not 0 or 1"))),
        };
        if valid && !(vals[0].is_finite() && vals[1].is_finite()) {
            return Err(perr(line, "valid point without a finite displacement"));
        }
        rows.push(Row {
            line,
            x,
            y,
            vals,
            valid,
        });
    }
    if rows.is_empty() {
        return Err(perr(header.0 + 1, "no data rows"));
    }
    let x0 = rows.iter().map(|r| r.x).min().unwrap_or(0);
    let y0 = rows.iter().map(|r| r.y).min().unwrap_or(0);
    let x1 = rows.iter().map(|r| r.x).max().unwrap_or(0);
    let y1 = rows.iter().map(|r| r.y).max().unwrap_or(0);
    let step = match step {
        Some(0) => return Err(Error::param("step 0: must be >= 1 px")),
        Some(s) => s,
        None => {
            let g = rows.iter().fold(0, |g, r| gcd(gcd(g, r.x - x0), r.y - y0));
            if g == 0 {
                1
            } else {
                g
            }
        }
    };
    let (nx, ny) = ((x1 - x0) / step + 1, (y1 - y0) / step + 1);
    if nx.saturating_mul(ny) > 50_000_000 {
        return Err(perr(
            rows[0].line,
            format!("grid of {nx} x {ny} points is implausibly large"),
        ));
    }
    let grid = Grid {
        x0,
        y0,
        step,
        nx,
        ny,
    };
    let mut points = vec![Point::invalid(Status::Unreached); grid.len()];
    let nan = GreenLagrange {
        exx: f64::NAN,
        eyy: f64::NAN,
        exy: f64::NAN,
    };
    let mut strain = vec![nan; grid.len()];
    let mut seen = vec![false; grid.len()];
    for r in &rows {
        if (r.x - x0) % step != 0 || (r.y - y0) % step != 0 {
            return Err(perr(
                r.line,
                format!(
                    "position ({}, {}) is not on the grid of step {step} from ({x0}, {y0})",
                    r.x, r.y
                ),
            ));
        }
        let k = (r.y - y0) / step * nx + (r.x - x0) / step;
        if seen[k] {
            return Err(perr(
                r.line,
                format!("second row for position ({}, {})", r.x, r.y),
            ));
        }
        seen[k] = true;
        if r.valid {
            points[k] = Point {
                warp: Warp::translation(r.vals[0], r.vals[1]),
                zncc: r.vals[5],
                iterations: 0,
                status: Status::Ok,
                sigma_u: f64::NAN,
                sigma_v: f64::NAN,
            };
            strain[k] = GreenLagrange {
                exx: r.vals[2],
                eyy: r.vals[3],
                exy: r.vals[4],
            };
        }
    }
    Ok(FieldTable {
        field: Field { grid, points },
        strain,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_line() {
        let h = FIELD_CSV_HEADER;
        let bad = [
            ("x,y\n", 1),
            (&format!("{h}\n1,2,3\n") as &str, 2),
            (
                &format!("{h}\n1,2,0,0,NaN,NaN,NaN,1,1\n1,x,0,0,0,0,0,1,1\n"),
                3,
            ),
            (&format!("{h}\n1,2,0,0,0,0,0,1,2\n"), 2),
            (&format!("{h}\n1,2,NaN,0,0,0,0,1,1\n"), 2),
            (&format!("{h}\n0,0,0,0,0,0,0,1,1\n0,0,0,0,0,0,0,1,1\n"), 3),
        ];
        for (text, line) in bad {
            match parse_field_csv(text) {
                Err(Error::Parse { line: l, .. }) => assert_eq!(l, line, "{text}"),
                other => panic!("{text}: {other:?}"),
            }
        }
    }
}
