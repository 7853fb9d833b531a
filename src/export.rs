//! Writers of results to bytes (the caller writes them atomically, [`crate::io`]).
//!
//! `field.csv`: one row per grid point, row-major, reference coordinates:
//! `x_px,y_px,u_px,v_px,exx,eyy,exy,zncc,valid` — positions and displacements in px, strains
//! dimensionless (Green–Lagrange, tensor shear), `valid` 1 for status ok and 0 otherwise, with
//! `NaN` in every value column of an invalid point (why a point is invalid is in the JSON
//! sidecar's counts and the status array exports).

use crate::field::Field;
use crate::kinematics::GreenLagrange;
use std::fmt::Write;

/// The CSV header of `field.csv`.
pub const FIELD_CSV_HEADER: &str = "x_px,y_px,u_px,v_px,exx,eyy,exy,zncc,valid";

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.6}")
    } else {
        "NaN".to_string()
    }
}

/// `field.csv` text; `strain` (same length as the field's points) fills the strain columns.
pub fn field_csv(field: &Field, strain: Option<&[GreenLagrange]>) -> String {
    let mut s = String::with_capacity(field.points.len() * 80);
    s.push_str(FIELD_CSV_HEADER);
    s.push('\n');
    for (k, p) in field.points.iter().enumerate() {
        let (x, y) = field.grid.position_of(k);
        let e = strain
            .and_then(|st| st.get(k))
            .copied()
            .unwrap_or(GreenLagrange {
                exx: f64::NAN,
                eyy: f64::NAN,
                exy: f64::NAN,
            });
        let ok = p.is_ok();
        let val = |v: f64| if ok { num(v) } else { "NaN".to_string() };
        let _ = writeln!(
            s,
            "{x},{y},{},{},{},{},{},{},{}",
            val(p.warp.u),
            val(p.warp.v),
            val(e.exx),
            val(e.eyy),
            val(e.exy),
            val(p.zncc),
            u8::from(ok)
        );
    }
    s
}
