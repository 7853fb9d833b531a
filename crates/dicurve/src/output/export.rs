//! Writers of results to bytes (the caller writes them atomically, [`crate::io`]).
//!
//! `field.csv`: one row per grid point, row-major, reference coordinates ([`FIELD_CSV_HEADER`]):
//!
//! | column | unit | meaning |
//! |---|---|---|
//! | `x_px`, `y_px` | px | reference position of the grid point |
//! | `u_px`, `v_px` | px | displacement |
//! | `exx`, `eyy`, `exy` | 1 | strain of the chosen measure (`field.json` `strain.measure`; default Green–Lagrange), tensor shear |
//! | `zncc` | 1 | zero-normalised cross-correlation of the match |
//! | `valid` | 0/1 | 1 for status ok, else 0 |
//! | `status` | name | the point's status ([`crate::field::Status::name`]: `ok`, `no-texture`, ...) |
//! | `sigma_u_px`, `sigma_v_px` | px | predicted standard deviation of u, v from the frames' estimated noise ([`crate::field::Point::sigma_u`]) |
//! | `sigma_exx`, `sigma_eyy`, `sigma_exy` | 1 | predicted standard deviation of the strains, propagated from the points' σ, correlated between overlapping subsets ([`crate::strain`]) |
//! | `subset_px` | px | side of the subset the point was measured with: the chosen subset, or larger where that one held too little texture ([`crate::field::Point::subset_px`]) |
//!
//! Every value column of an invalid point is `NaN`, the strain columns also where the strain is
//! not ok, the σ columns also where no σ is known. Displacements, strains and ZNCC are written
//! with 6 decimals, the σ columns in scientific notation with 7 significant digits (a strain σ
//! is often below 1e-4).
//! Files with the earlier headers (without `subset_px`; without status and σ) are still read
//! ([`crate::output::fieldio`]).
//!
//! NumPy arrays (`x.npy`, `y.npy`, `u.npy`, `v.npy`, `exx.npy`, `eyy.npy`, `exy.npy`,
//! `zncc.npy`, `sigma_u.npy`, `sigma_v.npy` (px), `sigma_exx.npy`, `sigma_eyy.npy`,
//! `sigma_exy.npy`, `subset.npy` (px) as `<f8`; `status.npy`, `strain_status.npy` as `|u1`), each of shape
//! (ny, nx), C order, row j = grid row (y), column i = grid column (x); legacy binary VTK
//! structured grid `field.vtk` with the same arrays; PNG strain maps ([`crate::render::strainmap`]) and
//! the status map `status.png` ([`crate::render::statusmap`]). Other `field.csv` columns (mm,
//! gradient, principal strains, ...) are chosen with [`crate::output::columns`].

use crate::error::{Error, Result};
use crate::field::Field;
use crate::image::Image;
use crate::output::number::{push_fixed, push_scientific, push_uint};
use crate::render::statusmap::status_map_png;
use crate::render::strainmap::{strain_map_png, MapBase, StrainComponent};
use crate::strain::kinematics::GreenLagrange;
use crate::strain::{StrainField, StrainStatus};
use serde::Serialize;

/// The CSV header of `field.csv` (columns and units in the module docs).
pub const FIELD_CSV_HEADER: &str = "x_px,y_px,u_px,v_px,exx,eyy,exy,zncc,valid,status,sigma_u_px,sigma_v_px,sigma_exx,sigma_eyy,sigma_exy,subset_px";

const NAN_STRAIN: GreenLagrange = GreenLagrange {
    exx: f64::NAN,
    eyy: f64::NAN,
    exy: f64::NAN,
};

/// `field.csv` text (module docs); `strain` (on the field's grid) fills the strain and strain-σ
/// columns where its status is ok.
pub fn field_csv(field: &Field, strain: Option<&StrainField>) -> String {
    use rayon::prelude::*;
    // rows formatted in parallel blocks, joined in order
    const ROWS: usize = 2048;
    let n = field.points.len();
    let blocks: Vec<String> = (0..n.div_ceil(ROWS))
        .into_par_iter()
        .map(|b| {
            let mut s = String::with_capacity(ROWS * 150);
            for k in b * ROWS..((b + 1) * ROWS).min(n) {
                field_csv_row(&mut s, field, strain, k);
            }
            s
        })
        .collect();
    let mut s = String::with_capacity(
        FIELD_CSV_HEADER.len() + 1 + blocks.iter().map(String::len).sum::<usize>(),
    );
    s.push_str(FIELD_CSV_HEADER);
    s.push('\n');
    for b in &blocks {
        s.push_str(b);
    }
    s
}

/// Row `k` of [`field_csv`], appended to `s` (numbers written in place, no allocation).
fn field_csv_row(s: &mut String, field: &Field, strain: Option<&StrainField>, k: usize) {
    let p = &field.points[k];
    let (x, y) = field.grid.position_of(k);
    let (e, se) = match strain {
        Some(st) if st.status.get(k) == Some(&StrainStatus::Ok) => (
            st.values.get(k).copied().unwrap_or(NAN_STRAIN),
            st.sigma.get(k).copied().unwrap_or(NAN_STRAIN),
        ),
        _ => (NAN_STRAIN, NAN_STRAIN),
    };
    let ok = p.is_ok();
    // a value (6 decimals) or a σ (7 significant digits); NaN for a failed point
    let val = |s: &mut String, v: f64| {
        if ok && v.is_finite() {
            s.push(',');
            push_fixed(s, v, 6);
        } else {
            s.push_str(",NaN");
        }
    };
    let sg = |s: &mut String, v: f64| {
        if ok && v.is_finite() {
            s.push(',');
            push_scientific(s, v, 6);
        } else {
            s.push_str(",NaN");
        }
    };
    push_uint(s, x as u64);
    s.push(',');
    push_uint(s, y as u64);
    for v in [p.warp.u, p.warp.v, e.exx, e.eyy, e.exy, p.zncc] {
        val(s, v);
    }
    s.push_str(if ok { ",1," } else { ",0," });
    s.push_str(p.status.name());
    for v in [p.sigma_u, p.sigma_v, se.exx, se.eyy, se.exy] {
        sg(s, v);
    }
    if ok && p.subset_px > 0 {
        s.push(',');
        push_uint(s, u64::from(p.subset_px));
    } else {
        s.push_str(",NaN");
    }
    s.push('\n');
}

/// The header of a NumPy `.npy` file (format version 1.0, C order) of `shape` from its dtype
/// descriptor, in a buffer with room for `data_len` more bytes (the elements, written after it).
fn npy_header(descr: &str, shape: (usize, usize), data_len: usize) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '{descr}', 'fortran_order': False, 'shape': ({}, {}), }}",
        shape.0, shape.1
    );
    // magic (6) + version (2) + header length (2) + header, padded to a multiple of 64, '\n' last
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data_len);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out
}

/// `.npy` bytes of a `(ny, nx)` array of little-endian f64 (`<f8`), the values written
/// straight after the header.
pub(crate) fn npy_f64(shape: (usize, usize), values: &[f64]) -> Vec<u8> {
    let mut out = npy_header("<f8", shape, 8 * values.len());
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// `.npy` bytes of a `(ny, nx)` array of bytes (`|u1`).
pub(crate) fn npy_u8(shape: (usize, usize), values: &[u8]) -> Vec<u8> {
    let mut out = npy_header("|u1", shape, values.len());
    out.extend_from_slice(values);
    out
}

/// One named per-point array of the exports.
pub struct Column {
    /// Array name: the `.npy` file stem and the VTK scalar name (`u`, `sigma_exx`, ...).
    pub name: &'static str,
    /// One value per grid point, row-major (units in [`columns`]).
    pub values: Vec<f64>,
}

/// The per-point value arrays shared by the NPY and VTK writers, row-major: positions `x`, `y`
/// (px), displacements `u`, `v` (px), strains `exx`, `eyy`, `exy` (dimensionless), `zncc`, the
/// predicted standard deviations `sigma_u`, `sigma_v` (px) of the displacement and `sigma_exx`,
/// `sigma_eyy`, `sigma_exy` (dimensionless) of the strain, and the side `subset` (px) of the
/// subset each point was measured with. NaN where the point (or its strain) is not ok, or no σ
/// (no subset side) is known.
pub fn columns(field: &Field, strain: Option<&StrainField>) -> Vec<Column> {
    let g = field.grid;
    let n = g.len();
    let ok = |k: usize| field.points.get(k).is_some_and(|p| p.is_ok());
    let take = |f: &dyn Fn(&crate::field::Point) -> f64| -> Vec<f64> {
        (0..n)
            .map(|k| if ok(k) { f(&field.points[k]) } else { f64::NAN })
            .collect()
    };
    // strain values or their σ, NaN where the strain is not ok
    let st = |values: fn(&StrainField) -> &[GreenLagrange],
              f: &dyn Fn(&GreenLagrange) -> f64|
     -> Vec<f64> {
        (0..n)
            .map(|k| match strain {
                Some(s) if s.status.get(k) == Some(&StrainStatus::Ok) => {
                    values(s).get(k).map_or(f64::NAN, f)
                }
                _ => f64::NAN,
            })
            .collect()
    };
    let val: fn(&StrainField) -> &[GreenLagrange] = |s| &s.values;
    let sig: fn(&StrainField) -> &[GreenLagrange] = |s| &s.sigma;
    let col = |name: &'static str, values: Vec<f64>| Column { name, values };
    vec![
        col("x", (0..n).map(|k| g.position_of(k).0 as f64).collect()),
        col("y", (0..n).map(|k| g.position_of(k).1 as f64).collect()),
        col("u", take(&|p| p.warp.u)),
        col("v", take(&|p| p.warp.v)),
        col("exx", st(val, &|e| e.exx)),
        col("eyy", st(val, &|e| e.eyy)),
        col("exy", st(val, &|e| e.exy)),
        col("zncc", take(&|p| p.zncc)),
        col("sigma_u", take(&|p| p.sigma_u)),
        col("sigma_v", take(&|p| p.sigma_v)),
        col("sigma_exx", st(sig, &|e| e.exx)),
        col("sigma_eyy", st(sig, &|e| e.eyy)),
        col("sigma_exy", st(sig, &|e| e.exy)),
        col(
            "subset",
            take(&|p| match p.subset_px {
                0 => f64::NAN,
                s => f64::from(s),
            }),
        ),
    ]
}

/// Strain status codes per point ([`StrainStatus::code`]; no-displacement when no strain given).
fn strain_codes(field: &Field, strain: Option<&StrainField>) -> Vec<u8> {
    (0..field.grid.len())
        .map(|k| match strain.and_then(|s| s.status.get(k)) {
            Some(s) => s.code(),
            None => StrainStatus::NoDisplacement.code(),
        })
        .collect()
}

/// The NPY exports as (file name, bytes): one `<name>.npy` per [`columns`] entry (`x, y, u, v,
/// exx, eyy, exy, zncc, sigma_u, sigma_v, sigma_exx, sigma_eyy, sigma_exy, subset`, `<f8`) and
/// `status` (field status code, [`crate::field::Status::code`]), `strain_status`
/// ([`StrainStatus::code`]) (`|u1`), each of shape (ny, nx), C order.
pub fn npy_files(field: &Field, strain: Option<&StrainField>) -> Vec<(String, Vec<u8>)> {
    let shape = (field.grid.ny, field.grid.nx);
    let mut out: Vec<(String, Vec<u8>)> = columns(field, strain)
        .into_iter()
        .map(|c| (format!("{}.npy", c.name), npy_f64(shape, &c.values)))
        .collect();
    let status: Vec<u8> = field.points.iter().map(|p| p.status.code()).collect();
    out.push(("status.npy".into(), npy_u8(shape, &status)));
    out.push((
        "strain_status.npy".into(),
        npy_u8(shape, &strain_codes(field, strain)),
    ));
    out
}

/// Legacy binary VTK (`.vtk`, version 3.0, `BINARY`: big-endian arrays, each after its
/// header line and followed by a newline) STRUCTURED_GRID of dimensions `nx ny 1` with points
/// at the reference pixel positions (z = 0) and POINT_DATA scalars: every [`columns`] entry but
/// `x`, `y` (`u, v, exx, eyy, exy, zncc, sigma_u, sigma_v, sigma_exx, sigma_eyy, sigma_exy,
/// subset`,
/// double; NaN where not ok), `status`, `strain_status` (int codes) and the vector
/// `displacement` (u, v, 0). Binary keeps every double exactly and is what ParaView reads
/// fastest.
pub fn vtk_structured_grid(field: &Field, strain: Option<&StrainField>) -> Vec<u8> {
    let g = field.grid;
    let n = g.len();
    let cols = columns(field, strain);
    let mut s: Vec<u8> = Vec::with_capacity(n * 8 * 12 + 1024);
    let doubles = |s: &mut Vec<u8>, vals: &mut dyn Iterator<Item = f64>| {
        for v in vals {
            s.extend_from_slice(&v.to_be_bytes());
        }
        s.push(b'\n');
    };
    s.extend_from_slice(
        format!(
            "# vtk DataFile Version 3.0\ndicurve displacement, Green-Lagrange strain and their predicted sigma (px, dimensionless)\nBINARY\nDATASET STRUCTURED_GRID\nDIMENSIONS {} {} 1\nPOINTS {n} double\n",
            g.nx, g.ny
        )
        .as_bytes(),
    );
    doubles(
        &mut s,
        &mut (0..n).flat_map(|k| {
            let (x, y) = g.position_of(k);
            [x as f64, y as f64, 0.0]
        }),
    );
    s.extend_from_slice(format!("POINT_DATA {n}\n").as_bytes());
    for c in cols.iter().filter(|c| c.name != "x" && c.name != "y") {
        s.extend_from_slice(
            format!("SCALARS {} double 1\nLOOKUP_TABLE default\n", c.name).as_bytes(),
        );
        doubles(&mut s, &mut c.values.iter().copied());
    }
    let status: Vec<u8> = field.points.iter().map(|p| p.status.code()).collect();
    for (name, codes) in [
        ("status", status),
        ("strain_status", strain_codes(field, strain)),
    ] {
        s.extend_from_slice(format!("SCALARS {name} int 1\nLOOKUP_TABLE default\n").as_bytes());
        for c in codes {
            s.extend_from_slice(&i32::from(c).to_be_bytes());
        }
        s.push(b'\n');
    }
    s.extend_from_slice(b"VECTORS displacement double\n");
    let col = |name: &str| -> &[f64] {
        cols.iter()
            .find(|c| c.name == name)
            .map_or(&[], |c| c.values.as_slice())
    };
    doubles(
        &mut s,
        &mut col("u")
            .iter()
            .zip(col("v"))
            .flat_map(|(&u, &v)| [u, v, 0.0]),
    );
    s
}

/// Output formats of `correlate` and `strain`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum Format {
    /// `field.csv`.
    Csv,
    /// The NumPy arrays ([`npy_files`]).
    Npy,
    /// `field.vtk` ([`vtk_structured_grid`]).
    Vtk,
    /// The strain maps `exx.png`, `eyy.png`, `exy.png` and the status map `status.png`.
    Png,
}

impl Format {
    /// Every format, in the order [`Format::parse_list`] returns them.
    pub const ALL: [Format; 4] = [Format::Csv, Format::Npy, Format::Vtk, Format::Png];
    /// What is written when no format is asked for (`default`; `dicurve correlate` and
    /// `process`, capture.toml `[dic] formats`): `field.csv`, the one table of every value that
    /// users open and that `dicurve strain`, `profile` and the noise floor of `process` read
    /// back. The NPY arrays, `field.vtk` and the full-size PNG maps (each costs more to write
    /// than a correlation's share of the frame) are written on request (`all`, or by name);
    /// `process` writes the report's preview maps whatever the formats.
    pub const DEFAULT: [Format; 1] = [Format::Csv];
    /// The name of the format in a list (`csv`, `npy`, `vtk`, `png`).
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Npy => "npy",
            Format::Vtk => "vtk",
            Format::Png => "png",
        }
    }
    /// The names [`Format::parse_list`] reads (besides `all` and `default`).
    pub const NAMES: &'static str = "csv, npy, vtk or png";
    /// Parses a comma-separated list such as `csv,npy,vtk,png`, `all` (every format) or
    /// `default` ([`Format::DEFAULT`]).
    pub fn parse_list(s: &str) -> Result<Vec<Format>> {
        let mut out = Vec::new();
        for t in s.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            let f = match t {
                "all" => {
                    out.extend(Format::ALL);
                    continue;
                }
                "default" => {
                    out.extend(Format::DEFAULT);
                    continue;
                }
                "csv" => Format::Csv,
                "npy" => Format::Npy,
                "vtk" => Format::Vtk,
                "png" => Format::Png,
                other => {
                    return Err(Error::param(format!(
                        "format '{other}': expected {}, all or default",
                        Format::NAMES
                    )))
                }
            };
            out.push(f);
        }
        if out.is_empty() {
            return Err(Error::param("no output format given"));
        }
        out.sort_by_key(|f| *f as u8);
        out.dedup();
        Ok(out)
    }
}

/// What to export.
pub struct Outputs<'a> {
    /// The displacement field.
    pub field: &'a Field,
    /// Its strain, if computed (on the field's grid); without it the strain columns are NaN.
    /// Required for PNG.
    pub strain: Option<&'a StrainField>,
    /// Reference image for the PNG maps (required for PNG).
    pub reference: Option<&'a Image>,
    /// Image scale (px/mm) for the strain maps' scale bar; None draws no scale bar.
    pub px_per_mm: Option<f64>,
    /// The formats to write; the files come out in this order.
    pub formats: &'a [Format],
    /// The columns of `field.csv`; `None` = the standard set ([`field_csv`]).
    pub columns: Option<&'a [crate::output::columns::FieldColumn]>,
    /// Which frame the strain maps are drawn over.
    pub maps_on: MapsOn,
    /// The deformed frame (required for maps on it).
    pub deformed: Option<&'a Image>,
}

/// Which frame the PNG strain maps are drawn over: the reference at the grid points (the
/// default) or the deformed frame at the points' deformed positions
/// ([`crate::render::strainmap::MapBase`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapsOn {
    /// The reference frame.
    #[default]
    Reference,
    /// The deformed frame.
    Deformed,
}

impl std::str::FromStr for MapsOn {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "reference" => Ok(MapsOn::Reference),
            "deformed" => Ok(MapsOn::Deformed),
            _ => Err(Error::setting(
                "maps_on",
                format!("maps on '{s}': expected reference or deformed"),
            )),
        }
    }
}

/// Every file name [`render_outputs`] may write for `formats` (whatever the field), and the
/// sidecar `field.json`: what a correlation's output folder holds.
pub fn file_names(formats: &[Format]) -> Vec<String> {
    let empty = Field {
        grid: crate::field::Grid {
            x0: 0,
            y0: 0,
            step: 1,
            nx: 0,
            ny: 0,
        },
        points: Vec::new(),
    };
    let mut v = vec!["field.json".to_string()];
    for f in formats {
        match f {
            Format::Csv => v.push("field.csv".into()),
            Format::Npy => v.extend(npy_files(&empty, None).into_iter().map(|(n, _)| n)),
            Format::Vtk => v.push("field.vtk".into()),
            Format::Png => {
                v.extend(
                    StrainComponent::ALL
                        .iter()
                        .map(|c| format!("{}.png", c.name())),
                );
                v.push("status.png".into());
            }
        }
    }
    v
}

/// Named output files as bytes.
pub type Files = Vec<(String, Vec<u8>)>;

/// All requested outputs as (file name, bytes): `field.csv`, the NPY arrays, `field.vtk` and
/// the PNG maps `exx.png`, `eyy.png`, `exy.png`, `status.png` (PNG needs the strain and the
/// reference image), each file rendered as its own parallel job.
pub(crate) fn render_outputs(o: &Outputs) -> Result<Files> {
    use rayon::prelude::*;
    if o.formats.contains(&Format::Png) && (o.strain.is_none() || o.reference.is_none()) {
        return Err(Error::param(
            "PNG strain maps need the strain and the reference image",
        ));
    }
    // one job per file, run in parallel; the output order follows `formats`
    #[derive(Clone, Copy)]
    enum Job {
        Csv,
        Npy,
        Vtk,
        Png(StrainComponent),
        StatusPng,
    }
    let jobs: Vec<Job> = o
        .formats
        .iter()
        .flat_map(|f| match f {
            Format::Csv => vec![Job::Csv],
            Format::Npy => vec![Job::Npy],
            Format::Vtk => vec![Job::Vtk],
            Format::Png => StrainComponent::ALL
                .iter()
                .map(|&c| Job::Png(c))
                .chain([Job::StatusPng])
                .collect(),
        })
        .collect();
    let parts: Vec<Result<Files>> = jobs
        .par_iter()
        .map(|job| -> Result<Files> {
            Ok(match *job {
                Job::Csv => vec![(
                    "field.csv".to_string(),
                    match o.columns {
                        // the default set by the fast path (the same bytes)
                        None => field_csv(o.field, o.strain),
                        Some(c) if c == crate::output::columns::FieldColumn::DEFAULT => {
                            field_csv(o.field, o.strain)
                        }
                        Some(c) => crate::output::columns::field_csv_columns(
                            o.field,
                            o.strain,
                            c,
                            o.px_per_mm,
                        )?,
                    }
                    .into_bytes(),
                )],
                Job::Npy => npy_files(o.field, o.strain),
                Job::Vtk => vec![(
                    "field.vtk".to_string(),
                    vtk_structured_grid(o.field, o.strain),
                )],
                Job::Png(c) => match (o.strain, o.reference) {
                    (Some(s), Some(img)) => {
                        let base =
                            match (o.maps_on, o.deformed) {
                                (MapsOn::Reference, _) => MapBase::Reference(img),
                                (MapsOn::Deformed, Some(d)) => MapBase::Deformed {
                                    image: d,
                                    field: o.field,
                                },
                                (MapsOn::Deformed, None) => return Err(Error::param(
                                    "strain maps over the deformed frame need the deformed frame",
                                )),
                            };
                        vec![(
                            format!("{}.png", c.name()),
                            strain_map_png(base, s, c, o.px_per_mm)?,
                        )]
                    }
                    _ => Vec::new(),
                },
                Job::StatusPng => match o.reference {
                    Some(img) => vec![("status.png".to_string(), status_map_png(img, o.field)?)],
                    None => Vec::new(),
                },
            })
        })
        .collect();
    let mut out = Vec::new();
    for p in parts {
        out.extend(p?);
    }
    Ok(out)
}
