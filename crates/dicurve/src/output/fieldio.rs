//! Reading `field.csv` (as written by [`crate::output::export::field_csv`]) back into a [`Field`].
//!
//! The grid is inferred from the `x_px`, `y_px` columns: origin at the smallest x and y, step the
//! greatest common divisor of the coordinate offsets (or the step given), size from the largest.
//! Rows may come in any order; grid points without a row become invalid points of status
//! [`Status::Unreached`]. Rows with `valid = 0` become invalid points of the status named in
//! the `status` column ([`Status::name`]; it must agree with `valid`, and an unknown name is an
//! error naming the line). The points' `sigma_u_px`, `sigma_v_px` are read into
//! [`Point::sigma_u`], [`Point::sigma_v`] (NaN or non-negative), the strain columns into
//! [`FieldTable::strain`] and the strain σ columns into [`FieldTable::strain_sigma`].
//!
//! A header that is the current one followed by more columns (`--fields default,e1,...`) is
//! read the same way, the extra columns skipped. The `subset_px` column is read into [`Point::subset_px`] (a positive integer for a valid
//! point, or NaN: unknown or invalid, read as 0). Files with the earlier headers are read too: [`FIELD_CSV_HEADER_V2`] (no
//! `subset_px`: every point's is 0, unknown) and [`FIELD_CSV_HEADER_V1`] (no status, no σ: their
//! invalid points get the status [`Status::Unreached`], as that file does not store why a point
//! is invalid, and every σ is NaN).

use crate::error::{Error, Result};
use crate::field::{Field, Grid, Point, Status, Warp};
use crate::output::export::FIELD_CSV_HEADER;
use crate::strain::kinematics::GreenLagrange;

/// The header of `field.csv` before the `subset_px` column: still read.
pub(crate) const FIELD_CSV_HEADER_V2: &str = "x_px,y_px,u_px,v_px,exx,eyy,exy,zncc,valid,status,sigma_u_px,sigma_v_px,sigma_exx,sigma_eyy,sigma_exy";

/// The header of `field.csv` before the status and σ columns: still read.
pub(crate) const FIELD_CSV_HEADER_V1: &str = "x_px,y_px,u_px,v_px,exx,eyy,exy,zncc,valid";

/// A parsed `field.csv`: the displacement field and the strain columns as stored (NaN where
/// absent or invalid).
#[derive(Clone, Debug, PartialEq)]
pub struct FieldTable {
    /// The displacement field; an ok point's warp is the stored (u, v) as a pure translation
    /// (the file holds no gradient) and its iteration count is 0.
    pub field: Field,
    /// Green–Lagrange strain per grid point as stored (row-major over `field.grid`; NaN where
    /// absent or invalid).
    pub strain: Vec<GreenLagrange>,
    /// Predicted standard deviation of the strain components as stored (NaN where absent,
    /// invalid, or the file has the earlier header).
    pub strain_sigma: Vec<GreenLagrange>,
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

/// At most this many grid points per data row: `field.csv` as dicurve writes it has a row for
/// every grid point, and the grid (about 140 bytes a point) is allocated before the rows fill it.
pub(crate) const MAX_POINTS_PER_ROW: usize = 16;

/// Grids of up to this many points may have fewer rows than [`MAX_POINTS_PER_ROW`] asks.
pub(crate) const MIN_POINTS_LIMIT: usize = 65_536;

/// An error (the reason) unless an `nx x ny` grid for `rows` data rows is within the limits:
/// at most [`MAX_POINTS_PER_ROW`] points per row (or [`MIN_POINTS_LIMIT`] points), and at most
/// the pixel limit of the decoders ([`crate::image::limits::max_pixels`]).
fn check_grid_size(nx: usize, ny: usize, rows: usize) -> std::result::Result<(), String> {
    let n = nx.saturating_mul(ny);
    let sparse = MIN_POINTS_LIMIT.max(rows.saturating_mul(MAX_POINTS_PER_ROW));
    let max = crate::image::limits::max_pixels();
    if n > sparse {
        return Err(format!(
            "the positions span a grid of {nx} x {ny} points for {rows} rows (at most \
             {MAX_POINTS_PER_ROW} grid points per row, or {MIN_POINTS_LIMIT} in all, are \
             read): rows too sparse for one grid, or positions that do not belong to it"
        ));
    }
    if n as u64 > max {
        return Err(format!(
            "a grid of {nx} x {ny} points is over the limit of {max} points (the pixel limit; \
             raise it with --max-megapixels)"
        ));
    }
    Ok(())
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
    // the current header has the 9 earlier columns first, then status and the 5 σ columns
    // a file written with `--fields default,...` has extra columns after the standard ones:
    // they are not read back
    let width = header.1.split(',').count();
    let extended = header.1.len() > FIELD_CSV_HEADER.len()
        && header.1.starts_with(FIELD_CSV_HEADER)
        && header.1.as_bytes()[FIELD_CSV_HEADER.len()] == b',';
    let ncols = if header.1 == FIELD_CSV_HEADER || extended {
        16
    } else if header.1 == FIELD_CSV_HEADER_V2 {
        15
    } else if header.1 == FIELD_CSV_HEADER_V1 {
        9
    } else {
        return Err(perr(
            header.0,
            format!(
                "expected the header '{FIELD_CSV_HEADER}' (or it followed by more columns, as \
                 --fields default,... writes; or an earlier one, '{FIELD_CSV_HEADER_V2}' or \
                 '{FIELD_CSV_HEADER_V1}'), found '{}'",
                header.1
            ),
        ));
    };
    struct Row {
        line: usize,
        x: usize,
        y: usize,
        vals: [f64; 6],
        valid: bool,
        status: Status,
        sigma: [f64; 5],
        subset_px: u16,
    }
    let mut rows = Vec::new();
    for (n, l) in lines {
        let line = n + 1;
        let l = l.trim();
        if l.is_empty() {
            continue;
        }
        let cols: Vec<&str> = l.split(',').map(str::trim).collect();
        if cols.len() != width {
            return Err(perr(
                line,
                format!(
                    "expected {width} comma-separated columns, found {}",
                    cols.len()
                ),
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
        let mut sigma = [f64::NAN; 5];
        let subset_px = match cols.get(15) {
            Some(&"NaN") => 0,
            Some(c) => match c.parse::<u16>() {
                Ok(s) if s > 0 && valid => s,
                _ => {
                    return Err(perr(
                        line,
                        format!(
                            "subset_px '{c}' is not a positive integer (or NaN: unknown, or an \
                             invalid point)"
                        ),
                    ))
                }
            },
            None => 0,
        };
        let status = if ncols == 9 {
            if valid {
                Status::Ok
            } else {
                Status::Unreached
            }
        } else {
            let status = Status::from_name(cols[9]).ok_or_else(|| {
                let names: Vec<&str> = Status::ALL.iter().map(|s| s.name()).collect();
                perr(
                    line,
                    format!("status '{}' is not one of {}", cols[9], names.join(", ")),
                )
            })?;
            if valid != (status == Status::Ok) {
                return Err(perr(
                    line,
                    format!(
                        "valid {} disagrees with status '{}'",
                        cols[8],
                        status.name()
                    ),
                ));
            }
            for (k, name) in [
                "sigma_u_px",
                "sigma_v_px",
                "sigma_exx",
                "sigma_eyy",
                "sigma_exy",
            ]
            .iter()
            .enumerate()
            {
                let c = cols[10 + k];
                sigma[k] = match c.parse::<f64>() {
                    Ok(v) if v.is_nan() || (v.is_finite() && v >= 0.0) => v,
                    _ => {
                        return Err(perr(
                            line,
                            format!("{name} '{c}' is not NaN or a non-negative number"),
                        ))
                    }
                };
            }
            status
        };
        rows.push(Row {
            line,
            x,
            y,
            vals,
            valid,
            status,
            sigma,
            subset_px,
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
    check_grid_size(nx, ny, rows.len()).map_err(|reason| perr(rows[0].line, reason))?;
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
    let mut strain_sigma = vec![nan; grid.len()];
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
                sigma_u: r.sigma[0],
                sigma_v: r.sigma[1],
                subset_px: r.subset_px,
            };
            strain[k] = GreenLagrange {
                exx: r.vals[2],
                eyy: r.vals[3],
                exy: r.vals[4],
            };
            strain_sigma[k] = GreenLagrange {
                exx: r.sigma[2],
                eyy: r.sigma[3],
                exy: r.sigma[4],
            };
        } else {
            points[k] = Point::invalid(r.status);
        }
    }
    Ok(FieldTable {
        field: Field { grid, points },
        strain,
        strain_sigma,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sparse_grid_is_refused_before_it_is_allocated() {
        let h = FIELD_CSV_HEADER;
        let row =
            |x: usize, y: usize| format!("{x},{y},0,0,0,0,0,1,1,ok,0.01,0.01,1e-4,1e-4,1e-4,15");
        // three rows whose common step is 1 px spanning 5001 x 5001 points
        let text = format!("{h}\n{}\n{}\n{}\n", row(0, 0), row(1, 0), row(5000, 5000));
        let e = parse_field_table(&text, None).unwrap_err().to_string();
        assert!(
            e.contains("line 2") && e.contains("5001 x 5001 points for 3 rows"),
            "{e}"
        );
        // far apart but on a coarse grid: read
        let text = format!("{h}\n{}\n{}\n", row(0, 0), row(5000, 5000));
        assert_eq!(parse_field_table(&text, None).unwrap().field.grid.len(), 4);
    }

    #[test]
    fn errors_name_the_line() {
        let h = FIELD_CSV_HEADER;
        let ok = "1,2,0,0,0,0,0,1,1,ok,0.01,0.01,1e-4,1e-4,1e-4,15";
        let bad = [
            // unknown status, status against valid, bad and negative σ, old column count
            (
                &format!("{h}\n{ok}\n3,2,0,0,0,0,0,1,1,fine,1,1,1,1,1,15\n") as &str,
                3,
            ),
            (
                &format!("{h}\n1,2,0,0,0,0,0,1,1,no-texture,1,1,1,1,1,15\n"),
                2,
            ),
            (
                &format!("{h}\n1,2,NaN,NaN,NaN,NaN,NaN,NaN,0,ok,NaN,NaN,NaN,NaN,NaN,NaN\n"),
                2,
            ),
            (
                &format!("{h}\n{ok}\n8,2,0,0,0,0,0,1,1,ok,x,1,1,1,1,15\n"),
                3,
            ),
            (&format!("{h}\n1,2,0,0,0,0,0,1,1,ok,-0.1,1,1,1,1,15\n"), 2),
            (&format!("{h}\n1,2,0,0,0,0,0,1,1,ok,0.1,1,1,1,inf,15\n"), 2),
            (&format!("{h}\n1,2,0,0,0,0,0,1,1\n"), 2),
            (&format!("{FIELD_CSV_HEADER_V1}\n{ok}\n"), 2),
            (&format!("{FIELD_CSV_HEADER_V2}\n{ok}\n"), 2),
            // subset side: zero, not a number, given on an invalid point
            (&format!("{h}\n1,2,0,0,0,0,0,1,1,ok,0.1,1,1,1,1,0\n"), 2),
            (&format!("{h}\n1,2,0,0,0,0,0,1,1,ok,0.1,1,1,1,1,x\n"), 2),
            (
                &format!("{h}\n1,2,NaN,NaN,NaN,NaN,NaN,NaN,0,diverged,NaN,NaN,NaN,NaN,NaN,15\n"),
                2,
            ),
        ];
        for (text, line) in bad {
            match parse_field_csv(text) {
                Err(Error::Parse { line: l, reason }) => {
                    assert_eq!(l, line, "{text}");
                    assert!(!reason.is_empty());
                }
                other => panic!("{text}: {other:?}"),
            }
        }
        let unknown = parse_field_csv(&format!("{h}\n1,2,0,0,0,0,0,1,0,fine,1,1,1,1,1,NaN\n"));
        let msg = unknown.unwrap_err().to_string();
        assert!(
            msg.contains("line 2") && msg.contains("'fine'") && msg.contains("no-texture"),
            "{msg}"
        );
        let h = FIELD_CSV_HEADER_V1;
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

#[cfg(test)]
mod round_trip {
    use super::*;
    use crate::output::export::field_csv;
    use crate::strain::{compute_strain, StrainOptions, StrainStatus};

    /// A 9 x 8 field with every status, varying σ, and strain with its σ.
    fn sample() -> (Field, crate::strain::StrainField) {
        let grid = Grid {
            x0: 3,
            y0: 4,
            step: 5,
            nx: 9,
            ny: 8,
        };
        let points = (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                let (x, y) = (x as f64, y as f64);
                match [10, 20, 30, 40, 50, 60, 64, 70, 71]
                    .iter()
                    .position(|&b| b == k)
                {
                    Some(n) => Point::invalid(Status::ALL[n + 1]),
                    None => Point {
                        warp: Warp::translation(0.01 * x - 0.3, 0.02 * y + 1e-4 * x * y),
                        zncc: 0.99,
                        iterations: 4,
                        status: Status::Ok,
                        sigma_u: 0.004 + 1e-5 * x,
                        sigma_v: if k == 22 { f64::NAN } else { 0.006 + 1e-5 * y },
                        subset_px: if k == 23 { 21 } else { 15 },
                    },
                }
            })
            .collect();
        let f = Field { grid, points };
        let opts = StrainOptions {
            window: 3,
            order: 1,
            ..StrainOptions::DEFAULT
        };
        let s = compute_strain(&f, &opts, 15).unwrap();
        (f, s)
    }

    #[test]
    fn statuses_and_sigmas_survive_write_then_parse() {
        let (f, s) = sample();
        assert!(s.status.contains(&StrainStatus::Ok));
        let t = parse_field_table(&field_csv(&f, Some(&s)), None).unwrap();
        assert_eq!(t.field.grid, f.grid);
        let close = |a: f64, b: f64| (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-6 * a.abs();
        let mut seen = std::collections::BTreeSet::new();
        let mut finite_strain_sigma = 0;
        for k in 0..f.grid.len() {
            let (a, b) = (f.points[k], t.field.points[k]);
            assert_eq!(a.status, b.status, "{k}");
            seen.insert(b.status);
            if a.is_ok() {
                assert!(
                    close(a.sigma_u, b.sigma_u),
                    "{k}: {} {}",
                    a.sigma_u,
                    b.sigma_u
                );
                assert!(
                    close(a.sigma_v, b.sigma_v),
                    "{k}: {} {}",
                    a.sigma_v,
                    b.sigma_v
                );
                assert!((a.warp.u - b.warp.u).abs() <= 5e-7);
                assert_eq!(a.subset_px, b.subset_px, "{k}");
            } else {
                assert!(b.sigma_u.is_nan() && b.sigma_v.is_nan() && b.warp.u.is_nan());
                assert_eq!(b.subset_px, 0, "{k}");
            }
            let (ea, eb) = (s.sigma[k], t.strain_sigma[k]);
            if s.status[k] == StrainStatus::Ok && a.is_ok() {
                for (x, y) in [(ea.exx, eb.exx), (ea.eyy, eb.eyy), (ea.exy, eb.exy)] {
                    assert!(close(x, y), "{k}: {x} {y}");
                }
                finite_strain_sigma += usize::from(ea.exx.is_finite());
            } else {
                assert!(eb.exx.is_nan() && eb.eyy.is_nan() && eb.exy.is_nan());
            }
        }
        assert_eq!(
            seen.len(),
            Status::ALL.len(),
            "every status written and read"
        );
        assert!(finite_strain_sigma > 5, "{finite_strain_sigma}");
        // writing the parsed table again gives the same text (σ to 7 significant digits)
        let again = field_csv(&t.field, Some(&s));
        assert_eq!(again, field_csv(&f, Some(&s)));
    }

    #[test]
    fn the_earlier_header_still_loads() {
        let (f, s) = sample();
        // the earlier format: the first 9 columns of each row under the earlier header
        let text = field_csv(&f, Some(&s));
        let old: String = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').take(9).collect::<Vec<_>>().join(",") + "\n")
            .collect();
        let t = parse_field_table(&format!("{FIELD_CSV_HEADER_V1}\n{old}"), None).unwrap();
        assert_eq!(t.field.grid, f.grid);
        for k in 0..f.grid.len() {
            let (a, b) = (f.points[k], t.field.points[k]);
            if a.is_ok() {
                assert!(b.is_ok() && (a.warp.v - b.warp.v).abs() <= 5e-7);
                assert!((a.zncc - b.zncc).abs() <= 5e-7);
            } else {
                assert_eq!(b.status, Status::Unreached, "{k}");
            }
            assert!(b.sigma_u.is_nan() && b.sigma_v.is_nan());
            assert!(t.strain_sigma[k].exx.is_nan());
        }
        let st = |t: &FieldTable| t.strain.iter().filter(|e| e.exx.is_finite()).count();
        let t_new = parse_field_table(&text, None).unwrap();
        assert_eq!(st(&t), st(&t_new));
        // the format before the subset side: everything but it, which is unknown (0)
        let v2: String = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').take(15).collect::<Vec<_>>().join(",") + "\n")
            .collect();
        let t2 = parse_field_table(&format!("{FIELD_CSV_HEADER_V2}\n{v2}"), None).unwrap();
        for (k, (a, b)) in t_new.field.points.iter().zip(&t2.field.points).enumerate() {
            // (Debug text: NaN fields compare equal)
            assert_eq!(
                format!("{:?}", Point { subset_px: 0, ..*a }),
                format!("{b:?}"),
                "{k}"
            );
        }
        assert!(t_new.field.points.iter().any(|p| p.subset_px == 21));
    }
}
