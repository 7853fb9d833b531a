//! The columns `field.csv` can hold, and `field.csv` with a chosen set of them (`--fields`).
//!
//! The default set is [`FieldColumn::DEFAULT`] (the header [`super::export::FIELD_CSV_HEADER`],
//! written by the fast path [`super::export::field_csv`]). The others:
//!
//! | column | unit | meaning |
//! |---|---|---|
//! | `x_mm`, `y_mm` | mm | reference position over the scale (`x_px / S`) |
//! | `u_mm`, `v_mm` | mm | displacement over the scale |
//! | `ux`, `uy`, `vx`, `vy` | 1 | the displacement gradient of the strain fit (∂u/∂x, ...) |
//! | `e1`, `e2` | 1 | principal strains of the chosen measure, `e1 ≥ e2` |
//! | `angle_deg` | ° | direction of `e1`, from +x toward +y (clockwise on screen), (−90, 90] |
//! | `max_shear` | 1 | `(e1 − e2)/2` (tensor) |
//! | `eq_strain` | 1 | equivalent (von Mises) strain `(2/√3)√(e1² + e1e2 + e2²)` |
//! | `rotation_deg` | ° | rotation of the polar decomposition `F = RU`, from +x toward +y |
//!
//! (formulas in [`crate::strain::measure`]). Values are written with 6 decimals, σ columns in
//! scientific notation with 7 significant digits; an invalid point has NaN in every value column
//! and a point without strain NaN in every strain-derived one. mm columns need a scale.
//! [`parse_columns`] reads a comma-separated list of names, where `default` stands for the
//! default set and `all` for every column; a list that starts with `default` (and so with the
//! standard header) stays readable by `dicurve strain` and `profile`.

use crate::error::{Error, Result};
use crate::field::Field;
use crate::output::number::push_fixed;
use crate::strain::{StrainField, StrainStatus};
use std::fmt::Write;

/// One column of `field.csv` (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
#[non_exhaustive]
pub enum FieldColumn {
    XPx,
    YPx,
    UPx,
    VPx,
    Exx,
    Eyy,
    Exy,
    Zncc,
    Valid,
    Status,
    SigmaUPx,
    SigmaVPx,
    SigmaExx,
    SigmaEyy,
    SigmaExy,
    SubsetPx,
    XMm,
    YMm,
    UMm,
    VMm,
    Ux,
    Uy,
    Vx,
    Vy,
    E1,
    E2,
    AngleDeg,
    MaxShear,
    EqStrain,
    RotationDeg,
}

use FieldColumn as C;

impl FieldColumn {
    /// The standard columns, in `field.csv`'s order.
    pub const DEFAULT: [FieldColumn; 16] = [
        C::XPx,
        C::YPx,
        C::UPx,
        C::VPx,
        C::Exx,
        C::Eyy,
        C::Exy,
        C::Zncc,
        C::Valid,
        C::Status,
        C::SigmaUPx,
        C::SigmaVPx,
        C::SigmaExx,
        C::SigmaEyy,
        C::SigmaExy,
        C::SubsetPx,
    ];
    /// The columns beyond the standard ones.
    pub const EXTRA: [FieldColumn; 14] = [
        C::XMm,
        C::YMm,
        C::UMm,
        C::VMm,
        C::Ux,
        C::Uy,
        C::Vx,
        C::Vy,
        C::E1,
        C::E2,
        C::AngleDeg,
        C::MaxShear,
        C::EqStrain,
        C::RotationDeg,
    ];

    /// The column's header name.
    pub fn name(self) -> &'static str {
        match self {
            C::XPx => "x_px",
            C::YPx => "y_px",
            C::UPx => "u_px",
            C::VPx => "v_px",
            C::Exx => "exx",
            C::Eyy => "eyy",
            C::Exy => "exy",
            C::Zncc => "zncc",
            C::Valid => "valid",
            C::Status => "status",
            C::SigmaUPx => "sigma_u_px",
            C::SigmaVPx => "sigma_v_px",
            C::SigmaExx => "sigma_exx",
            C::SigmaEyy => "sigma_eyy",
            C::SigmaExy => "sigma_exy",
            C::SubsetPx => "subset_px",
            C::XMm => "x_mm",
            C::YMm => "y_mm",
            C::UMm => "u_mm",
            C::VMm => "v_mm",
            C::Ux => "ux",
            C::Uy => "uy",
            C::Vx => "vx",
            C::Vy => "vy",
            C::E1 => "e1",
            C::E2 => "e2",
            C::AngleDeg => "angle_deg",
            C::MaxShear => "max_shear",
            C::EqStrain => "eq_strain",
            C::RotationDeg => "rotation_deg",
        }
    }

    /// Whether the column needs a scale (px/mm).
    pub fn needs_scale(self) -> bool {
        matches!(self, C::XMm | C::YMm | C::UMm | C::VMm)
    }

    fn is_sigma(self) -> bool {
        matches!(
            self,
            C::SigmaUPx | C::SigmaVPx | C::SigmaExx | C::SigmaEyy | C::SigmaExy
        )
    }
}

/// A comma-separated list of column names (`default` and `all` stand for those sets) as
/// columns, in the order given, each once.
pub fn parse_columns(s: &str) -> Result<Vec<FieldColumn>> {
    let mut out: Vec<FieldColumn> = Vec::new();
    let push = |c: FieldColumn, out: &mut Vec<FieldColumn>| {
        if !out.contains(&c) {
            out.push(c);
        }
    };
    for t in s.split(',').map(str::trim).filter(|t| !t.is_empty()) {
        match t {
            "default" => FieldColumn::DEFAULT.iter().for_each(|&c| push(c, &mut out)),
            "all" => FieldColumn::DEFAULT
                .iter()
                .chain(&FieldColumn::EXTRA)
                .for_each(|&c| push(c, &mut out)),
            name => {
                let c = FieldColumn::DEFAULT
                    .iter()
                    .chain(&FieldColumn::EXTRA)
                    .find(|c| c.name() == name)
                    .ok_or_else(|| {
                        let names: Vec<&str> = FieldColumn::DEFAULT
                            .iter()
                            .chain(&FieldColumn::EXTRA)
                            .map(|c| c.name())
                            .collect();
                        Error::setting(
                            "fields",
                            format!(
                                "field column '{name}': expected default, all or one of {}",
                                names.join(", ")
                            ),
                        )
                    })?;
                push(*c, &mut out);
            }
        }
    }
    if out.is_empty() {
        return Err(Error::setting("fields", "no field column given"));
    }
    Ok(out)
}

/// Checks that every column can be written: mm columns need `px_per_mm`.
pub fn check_columns(cols: &[FieldColumn], px_per_mm: Option<f64>) -> Result<()> {
    if px_per_mm.is_none() {
        if let Some(c) = cols.iter().find(|c| c.needs_scale()) {
            return Err(Error::setting(
                "fields",
                format!("field column '{}' needs a scale (px per mm)", c.name()),
            ));
        }
    }
    Ok(())
}

/// `field.csv` text with the columns `cols` (module docs), column by column; the writer of a
/// field set takes the fast path [`super::export::field_csv`] for the default set instead (the
/// same bytes, `tests/derived.rs`).
pub fn field_csv_columns(
    field: &Field,
    strain: Option<&StrainField>,
    cols: &[FieldColumn],
    px_per_mm: Option<f64>,
) -> Result<String> {
    check_columns(cols, px_per_mm)?;
    let scale = px_per_mm.unwrap_or(f64::NAN);
    let names: Vec<&str> = cols.iter().map(|c| c.name()).collect();
    let mut s = names.join(",");
    s.push('\n');
    for (k, p) in field.points.iter().enumerate() {
        let (x, y) = field.grid.position_of(k);
        let ok = p.is_ok();
        let strain_ok = ok && strain.is_some_and(|st| st.status.get(k) == Some(&StrainStatus::Ok));
        let d = if strain_ok {
            strain.and_then(|st| st.derived(k))
        } else {
            None
        };
        let sig = strain.filter(|_| strain_ok).and_then(|st| st.sigma.get(k));
        for (i, &c) in cols.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let v = match c {
                C::XPx => {
                    let _ = write!(s, "{x}");
                    continue;
                }
                C::YPx => {
                    let _ = write!(s, "{y}");
                    continue;
                }
                C::Valid => {
                    s.push(if ok { '1' } else { '0' });
                    continue;
                }
                C::Status => {
                    s.push_str(p.status.name());
                    continue;
                }
                C::SubsetPx => {
                    if ok && p.subset_px > 0 {
                        let _ = write!(s, "{}", p.subset_px);
                    } else {
                        s.push_str("NaN");
                    }
                    continue;
                }
                C::XMm => x as f64 / scale,
                C::YMm => y as f64 / scale,
                C::UPx if ok => p.warp.u,
                C::VPx if ok => p.warp.v,
                C::UMm if ok => p.warp.u / scale,
                C::VMm if ok => p.warp.v / scale,
                C::Zncc if ok => p.zncc,
                C::SigmaUPx if ok => p.sigma_u,
                C::SigmaVPx if ok => p.sigma_v,
                C::SigmaExx => sig.map_or(f64::NAN, |e| e.exx),
                C::SigmaEyy => sig.map_or(f64::NAN, |e| e.eyy),
                C::SigmaExy => sig.map_or(f64::NAN, |e| e.exy),
                _ => match d {
                    None => f64::NAN,
                    Some(d) => match c {
                        C::Exx => d.strain.exx,
                        C::Eyy => d.strain.eyy,
                        C::Exy => d.strain.exy,
                        C::Ux => d.gradient.ux,
                        C::Uy => d.gradient.uy,
                        C::Vx => d.gradient.vx,
                        C::Vy => d.gradient.vy,
                        C::E1 => d.e1,
                        C::E2 => d.e2,
                        C::AngleDeg => d.angle_deg,
                        C::MaxShear => d.max_shear,
                        C::EqStrain => d.equivalent,
                        C::RotationDeg => d.rotation_deg,
                        _ => f64::NAN,
                    },
                },
            };
            if !v.is_finite() {
                s.push_str("NaN");
            } else if c.is_sigma() {
                let _ = write!(s, "{v:.6e}");
            } else {
                push_fixed(&mut s, v, 6);
            }
        }
        s.push('\n');
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_set_is_the_standard_header() {
        let names: Vec<&str> = FieldColumn::DEFAULT.iter().map(|c| c.name()).collect();
        assert_eq!(names.join(","), super::super::export::FIELD_CSV_HEADER);
        assert_eq!(parse_columns("default").unwrap(), FieldColumn::DEFAULT);
        let all = parse_columns("all").unwrap();
        assert_eq!(all.len(), 30);
        let some = parse_columns("x_px, y_px,e1,e1,rotation_deg").unwrap();
        assert_eq!(some, [C::XPx, C::YPx, C::E1, C::RotationDeg]);
        let e = parse_columns("x_px,E1").unwrap_err().to_string();
        assert!(e.contains("'E1'") && e.contains("rotation_deg"), "{e}");
        assert!(parse_columns(" , ").is_err());
        assert!(check_columns(&[C::UMm], None).is_err());
        assert!(check_columns(&[C::UMm], Some(20.0)).is_ok());
    }
}
