//! The interactive report's data: every front frame's grid values, packed compactly into the
//! page for its script ([`super::interactive`]).
//!
//! **Quantisation.** Each value component of each frame (u, v in px; E_xx, E_yy, E_xy,
//! dimensionless) is stored as one unsigned 16-bit code per grid point: with `lo` and `hi` the
//! smallest and largest finite value of that component in that frame, `scale = (hi − lo) /
//! 65534` and `code = round((v − lo) / scale)` (0 when `hi = lo`); the code 65535 means no
//! value (NaN). The page decodes `v = lo + code · scale`, so a decoded value is within
//! **`scale / 2 = (hi − lo) / 131068`** of the stored one (plus the rounding of f64
//! arithmetic), about 7.6·10⁻⁶ of the frame's range. The σ components (of u, v, E_xx, E_yy,
//! E_xy) are stored as 8-bit codes of their logarithm: `lo`, `hi` the smallest and largest
//! ln σ over the positive finite σ, `scale = (hi − lo) / 254`, `code = round((ln σ − lo) /
//! scale)` (a σ ≤ 0 takes code 0), 255 for none; decoded `σ = exp(lo + code · scale)`, within
//! a factor **`exp(± scale / 2)`** of the stored σ (0.9 % for σ spanning a factor 100): σ is
//! read to two significant digits. The page derives the principal strains e1 ≥ e2 from the
//! decoded tensor, within `b_xx + b_yy + b_xy` (the three components' bounds). The page states
//! each bound in its read-out. The point status is one byte, the index into
//! [`EmbeddedData::statuses`].
//!
//! **Layout.** A frame's bytes are byte planes, so that deflate finds the slowly varying high
//! bytes together: for each 16-bit component in [`COMPONENTS`] order the `nx · ny` high bytes
//! then the `nx · ny` low bytes (row-major over the grid, x fastest), for each 8-bit component
//! its `nx · ny` codes, then the `nx · ny` status bytes; the whole compressed with zlib (RFC
//! 1950, decompressed by the browser's own `DecompressionStream('deflate')`) and written as
//! standard base64. The rest (grid, scale, frame names, voltages, `lo` and `scale` of each
//! component) is JSON in a `<script type="application/json">` block
//! ([`EmbeddedData::to_json`]).
//!
//! **Size.** Budget: 20 bytes per grid point and front frame in the page (measured 16.7 for the
//! full demo, 18.6 for the small one; checked by `tests/browser`), plus the reference frame as
//! a JPEG ([`reference_jpeg`]) and the script (`docs/capture.md`, `report.html`).
//!
//! **Values.** u, v and the strains are those of the frame's `field.csv` as `dicurve profile`
//! reads them ([`crate::strain::profile::ProfileComponent::values`]: NaN where the point is not
//! ok), the σ those of its σ columns (NaN where the point is not ok).

use crate::error::{Error, Result};
use crate::field::Grid;
use crate::output::fieldio::FieldTable;
use crate::strain::profile::ProfileComponent;
use serde::Serialize;

/// A component the page shows: key, label, unit, the key of its σ (empty for none), and
/// whether it is stored as the 8-bit code of its logarithm (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ComponentInfo {
    /// The key (the `field.csv` column's stem).
    pub key: &'static str,
    /// The label on the page.
    pub label: &'static str,
    /// Its unit (`px`, or `1` for dimensionless).
    pub unit: &'static str,
    /// The key of the component that is its σ, empty for none.
    pub sigma: &'static str,
    /// Stored as 8-bit codes of ln v (a σ), else 16-bit linear codes.
    pub log8: bool,
}

const fn comp(
    key: &'static str,
    label: &'static str,
    unit: &'static str,
    sigma: &'static str,
) -> ComponentInfo {
    ComponentInfo {
        key,
        label,
        unit,
        sigma,
        log8: false,
    }
}

const fn sigma(key: &'static str, label: &'static str, unit: &'static str) -> ComponentInfo {
    ComponentInfo {
        key,
        label,
        unit,
        sigma: "",
        log8: true,
    }
}

/// The stored components, in the order of the byte planes.
pub const COMPONENTS: [ComponentInfo; 10] = [
    comp("u", "u", "px", "sigma_u"),
    comp("v", "v", "px", "sigma_v"),
    comp("exx", "E_xx", "1", "sigma_exx"),
    comp("eyy", "E_yy", "1", "sigma_eyy"),
    comp("exy", "E_xy", "1", "sigma_exy"),
    sigma("sigma_u", "σ of u", "px"),
    sigma("sigma_v", "σ of v", "px"),
    sigma("sigma_exx", "σ of E_xx", "1"),
    sigma("sigma_eyy", "σ of E_yy", "1"),
    sigma("sigma_exy", "σ of E_xy", "1"),
];

/// The code of a missing value.
pub const NO_VALUE: u16 = u16::MAX;

/// The 8-bit code of a missing σ.
pub const NO_SIGMA: u8 = u8::MAX;

/// One front frame's values: per component of [`COMPONENTS`], one value per grid point (NaN
/// for none), and each point's status index.
#[derive(Clone, Debug, PartialEq)]
pub struct EmbeddedFrame {
    /// The frame's file.
    pub file: String,
    /// Applied voltage (kV).
    pub voltage_kv: Option<f64>,
    /// Nominal field (MV/m).
    pub field_mv_per_m: Option<f64>,
    /// Values per component, row-major over the grid.
    pub values: Vec<Vec<f64>>,
    /// Status index per grid point ([`EmbeddedData::statuses`]).
    pub status: Vec<u8>,
}

/// Everything the page's script reads.
#[derive(Clone, Debug, PartialEq)]
pub struct EmbeddedData {
    /// The grid of every frame (that of the first frame's `field.csv`).
    pub grid: Grid,
    /// Frame size (px).
    pub size: (usize, usize),
    /// Scale (px/mm), when known.
    pub px_per_mm: Option<f64>,
    /// Status names, by index.
    pub statuses: Vec<String>,
    /// Their CSS colours.
    pub status_colours: Vec<String>,
    /// The front frames, in sequence order.
    pub frames: Vec<EmbeddedFrame>,
    /// The reference frame in grey (JPEG bytes, [`reference_jpeg`]), when readable.
    pub reference_jpeg: Option<Vec<u8>>,
    /// The capture's stiffener lines, with the FE profiles compared along them.
    pub lines: Vec<EmbeddedLine>,
}

/// A stiffener line of the capture (px) and the FE predictions along it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EmbeddedLine {
    /// Its name.
    pub name: String,
    /// Start point (px).
    pub from: [f64; 2],
    /// End point (px).
    pub to: [f64; 2],
    /// Band width (px).
    pub width: f64,
    /// The FE profiles compared along it.
    pub fe: Vec<EmbeddedFe>,
}

/// An FE profile along a stiffener line, as the comparison with one front frame holds it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EmbeddedFe {
    /// The front frame it was compared with (its file).
    pub frame: String,
    /// Legend text.
    pub label: String,
    /// Distance from the line's start (px).
    pub distance_px: Vec<f64>,
    /// The levelled FE E_yy (passed through the DIC filter; NaN where none).
    pub levelled: Vec<Option<f64>>,
    /// The raw FE E_yy (NaN where none).
    pub raw: Vec<Option<f64>>,
}

/// `lo` and `scale` of a component (module docs); `(NaN, 0)` without a finite value.
pub fn quantisation(values: &[f64]) -> (f64, f64) {
    let (lo, hi) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if lo > hi {
        return (f64::NAN, 0.0);
    }
    (lo, (hi - lo) / f64::from(NO_VALUE - 1))
}

/// The code of `x` under `(lo, scale)` with `none` the code of no value: `none` for `None`,
/// else `(x − lo)/scale` rounded into `0..none`, 0 without a scale.
fn code(x: Option<f64>, (lo, scale): (f64, f64), none: u16) -> u16 {
    match x {
        None => none,
        Some(x) if scale > 0.0 => ((x - lo) / scale).round().clamp(0.0, f64::from(none - 1)) as u16,
        Some(_) => 0,
    }
}

/// The value of code `c` under `(lo, scale)`: NaN for `none`.
fn value(c: u16, (lo, scale): (f64, f64), none: u16) -> f64 {
    if c == none {
        f64::NAN
    } else {
        lo + f64::from(c) * scale
    }
}

/// The codes of `values` under `(lo, scale)`.
pub fn quantise(values: &[f64], q: (f64, f64)) -> Vec<u16> {
    values
        .iter()
        .map(|&v| code(v.is_finite().then_some(v), q, NO_VALUE))
        .collect()
}

/// The values of `codes` (what the page computes).
pub fn dequantise(codes: &[u16], q: (f64, f64)) -> Vec<f64> {
    codes.iter().map(|&c| value(c, q, NO_VALUE)).collect()
}

/// `lo` and `scale` of a σ component's logarithm (module docs); `(NaN, 0)` without a
/// positive finite σ.
pub fn log_quantisation(values: &[f64]) -> (f64, f64) {
    let logs: Vec<f64> = values
        .iter()
        .filter(|v| v.is_finite() && **v > 0.0)
        .map(|v| v.ln())
        .collect();
    let (lo, _) = quantisation(&logs);
    let hi = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_nan() {
        return (f64::NAN, 0.0);
    }
    (lo, (hi - lo) / f64::from(NO_SIGMA - 1))
}

/// The 8-bit codes of σ `values` under `(lo, scale)` of their logarithm (0 for σ ≤ 0).
pub fn log_quantise(values: &[f64], q: (f64, f64)) -> Vec<u8> {
    let none = u16::from(NO_SIGMA);
    values
        .iter()
        .map(|&v| {
            let x = v
                .is_finite()
                .then_some(if v > 0.0 { v.ln() } else { f64::NEG_INFINITY });
            code(x, q, none) as u8
        })
        .collect()
}

/// The σ of 8-bit `codes` (what the page computes).
pub fn log_dequantise(codes: &[u8], q: (f64, f64)) -> Vec<f64> {
    let none = u16::from(NO_SIGMA);
    codes
        .iter()
        .map(|&c| value(u16::from(c), q, none).exp())
        .collect()
}

impl EmbeddedFrame {
    /// A frame's values from its parsed `field.csv` (`statuses`: the status names by index).
    pub fn from_table(
        file: String,
        voltage_kv: Option<f64>,
        field_mv_per_m: Option<f64>,
        t: &FieldTable,
        statuses: &[String],
    ) -> EmbeddedFrame {
        let f = &t.field;
        let of = |c: ProfileComponent| c.values(f, &t.strain);
        let ok_only = |s: Vec<f64>| -> Vec<f64> {
            s.into_iter()
                .zip(&f.points)
                .map(|(v, p)| if p.is_ok() { v } else { f64::NAN })
                .collect()
        };
        let values = vec![
            of(ProfileComponent::U),
            of(ProfileComponent::V),
            of(ProfileComponent::Exx),
            of(ProfileComponent::Eyy),
            of(ProfileComponent::Exy),
            ok_only(f.points.iter().map(|p| p.sigma_u).collect()),
            ok_only(f.points.iter().map(|p| p.sigma_v).collect()),
            ok_only(t.strain_sigma.iter().map(|s| s.exx).collect()),
            ok_only(t.strain_sigma.iter().map(|s| s.eyy).collect()),
            ok_only(t.strain_sigma.iter().map(|s| s.exy).collect()),
        ];
        let status = f
            .points
            .iter()
            .map(|p| {
                statuses
                    .iter()
                    .position(|n| n == p.status.name())
                    .unwrap_or(0) as u8
            })
            .collect();
        EmbeddedFrame {
            file,
            voltage_kv,
            field_mv_per_m,
            values,
            status,
        }
    }

    /// The frame's bytes before compression (module docs), and each component's `(lo, scale)`.
    pub fn planes(&self) -> (Vec<u8>, Vec<(f64, f64)>) {
        let n = self.status.len();
        let mut out = Vec::with_capacity(n * (2 * self.values.len() + 1));
        debug_assert_eq!(self.values.len(), COMPONENTS.len());
        let mut quant = Vec::new();
        for (v, c) in self.values.iter().zip(&COMPONENTS) {
            if c.log8 {
                let q = log_quantisation(v);
                out.extend(log_quantise(v, q));
                quant.push(q);
            } else {
                let q = quantisation(v);
                let codes = quantise(v, q);
                out.extend(codes.iter().map(|c| (c >> 8) as u8));
                out.extend(codes.iter().map(|c| (c & 0xff) as u8));
                quant.push(q);
            }
        }
        out.extend_from_slice(&self.status);
        (out, quant)
    }
}

/// zlib-compressed bytes (RFC 1950).
fn zlib(bytes: &[u8]) -> Result<Vec<u8>> {
    use std::io::Write;
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    e.write_all(bytes)
        .and_then(|_| e.finish())
        .map_err(|err| Error::Encode {
            what: "report data".into(),
            reason: err.to_string(),
        })
}

/// A JSON number, `null` when not finite.
fn num(v: f64) -> serde_json::Value {
    serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, serde_json::Value::Number)
}

impl EmbeddedData {
    /// The page's JSON (module docs): `grid [x0, y0, step, nx, ny]`, `size [w, h]`,
    /// `pxPerMm`, `components`, `statuses`, `statusColours`, `reference` (a `data:` URI or
    /// null), `frames` with `file`, `kv`, `mvm`, `quant [[lo, scale], ...]` and `data`, and
    /// `lines` ([`EmbeddedLine`]).
    pub fn to_json(&self) -> Result<String> {
        use serde_json::json;
        let g = &self.grid;
        let mut frames = Vec::new();
        for f in &self.frames {
            if f.status.len() != g.len()
                || f.values.len() != COMPONENTS.len()
                || f.values.iter().any(|v| v.len() != g.len())
            {
                return Err(Error::Mismatch(format!(
                    "report data of {}: values for a grid of {} points expected",
                    f.file,
                    g.len()
                )));
            }
            let (bytes, quant) = f.planes();
            frames.push(json!({
                "file": f.file,
                "kv": f.voltage_kv.map(num),
                "mvm": f.field_mv_per_m.map(num),
                "quant": quant.iter().map(|(lo, s)| [num(*lo), num(*s)]).collect::<Vec<_>>(),
                "data": super::base64(&zlib(&bytes)?),
            }));
        }
        let v = json!({
            "version": 1,
            "grid": [g.x0, g.y0, g.step, g.nx, g.ny],
            "size": [self.size.0, self.size.1],
            "pxPerMm": self.px_per_mm.map(num),
            "components": COMPONENTS,
            "statuses": self.statuses,
            "statusColours": self.status_colours,
            "reference": self.reference_jpeg.as_ref()
                .map(|b| format!("data:image/jpeg;base64,{}", super::base64(b))),
            "frames": frames,
            "lines": self.lines,
        });
        // `</` may not appear inside a script element
        Ok(v.to_string().replace("</", "<\\/"))
    }
}

/// The widest reference picture the page embeds (px): the map is drawn 480 px wide, so this
/// keeps the speckle sharp up to a zoom of about 2.
pub const REFERENCE_MAX_WIDTH: usize = 1000;

/// The reference frame (pixels 0..1) as a grey JPEG of quality 85, box-filtered over `f x f`
/// blocks, `f = ⌈width / REFERENCE_MAX_WIDTH⌉` (the page stretches it over the frame).
pub fn reference_jpeg(image: &crate::image::Image) -> Result<Vec<u8>> {
    let (w, h) = (image.width(), image.height());
    let f = w.div_ceil(REFERENCE_MAX_WIDTH).max(1);
    let (ow, oh) = ((w / f).max(1), (h / f).max(1));
    let data = image.data();
    let mut grey = vec![0u8; ow * oh];
    for (j, row) in grey.chunks_exact_mut(ow).enumerate() {
        for (i, g) in row.iter_mut().enumerate() {
            let mut sum = 0.0f64;
            for b in 0..f {
                let line = &data[(j * f + b).min(h - 1) * w..][..w];
                sum += line[(i * f).min(w - 1)..((i + 1) * f).min(w)]
                    .iter()
                    .map(|&p| f64::from(p))
                    .sum::<f64>();
            }
            *g = (sum / (f * f) as f64 * 255.0 + 0.5).clamp(0.0, 255.0) as u8;
        }
    }
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 85)
        .encode(&grey, ow as u32, oh as u32, image::ExtendedColorType::L8)
        .map_err(|e| Error::Encode {
            what: "reference JPEG".into(),
            reason: e.to_string(),
        })?;
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    /// Base64 decoding, for the test only.
    fn unbase64(s: &str) -> Vec<u8> {
        const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = Vec::new();
        let (mut acc, mut bits) = (0u32, 0);
        for c in s.bytes().filter(|&c| c != b'=') {
            let k = A.iter().position(|&a| a == c).unwrap() as u32;
            acc = (acc << 6) | k;
            bits += 6;
            if bits >= 8 {
                bits -= 8;
                out.push((acc >> bits) as u8);
                acc &= (1 << bits) - 1;
            }
        }
        out
    }

    #[test]
    fn packed_arrays_decode_within_the_stated_bound() {
        let grid = Grid {
            x0: 7,
            y0: 7,
            step: 7,
            nx: 23,
            ny: 17,
        };
        let n = grid.len();
        // values over several decades, a NaN hole, a constant component; σ positive
        let values: Vec<Vec<f64>> = (0..COMPONENTS.len())
            .map(|c| {
                (0..n)
                    .map(|k| match (c, k % 41) {
                        (_, 5) => f64::NAN,
                        (4, _) => 0.25,
                        (c, _) if COMPONENTS[c].log8 => {
                            1e-4 * (1.0 + 50.0 * (k as f64 * 0.37).sin().abs())
                        }
                        _ => (k as f64 * 0.731 + c as f64).sin() * 10f64.powi(c as i32 - 4),
                    })
                    .collect()
            })
            .collect();
        let frame = EmbeddedFrame {
            file: "front/a.tif".into(),
            voltage_kv: Some(0.8),
            field_mv_per_m: None,
            values: values.clone(),
            status: (0..n).map(|k| (k % 3) as u8).collect(),
        };
        let data = EmbeddedData {
            grid,
            size: (170, 130),
            px_per_mm: Some(55.0),
            statuses: vec!["ok".into(), "outside-mask".into(), "no-texture".into()],
            status_colours: vec!["#000".into(); 3],
            frames: vec![frame],
            reference_jpeg: None,
            lines: Vec::new(),
        };
        let json: serde_json::Value = serde_json::from_str(&data.to_json().unwrap()).unwrap();
        let f = &json["frames"][0];
        let mut bytes = Vec::new();
        flate2::read::ZlibDecoder::new(&unbase64(f["data"].as_str().unwrap())[..])
            .read_to_end(&mut bytes)
            .unwrap();
        let wide = COMPONENTS.iter().filter(|c| !c.log8).count();
        let narrow = COMPONENTS.len() - wide;
        assert_eq!(bytes.len(), n * (2 * wide + narrow + 1));
        let mut at = 0;
        for (c, want) in values.iter().enumerate() {
            let q = &f["quant"][c];
            let (lo, scale) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
            let got: Vec<f64> = if COMPONENTS[c].log8 {
                let codes = &bytes[at..at + n];
                at += n;
                log_dequantise(codes, (lo, scale))
            } else {
                let (hi, lo_b) = (&bytes[at..at + n], &bytes[at + n..at + 2 * n]);
                at += 2 * n;
                let codes: Vec<u16> = (0..n)
                    .map(|k| (u16::from(hi[k]) << 8) | u16::from(lo_b[k]))
                    .collect();
                dequantise(&codes, (lo, scale))
            };
            for k in 0..n {
                if want[k].is_nan() {
                    assert!(got[k].is_nan(), "component {c} point {k}");
                    continue;
                }
                let (err, bound) = if COMPONENTS[c].log8 {
                    // within a factor exp(± scale / 2)
                    ((got[k] / want[k]).ln().abs(), scale / 2.0)
                } else {
                    ((got[k] - want[k]).abs(), scale / 2.0)
                };
                assert!(
                    err <= bound * (1.0 + 1e-9) + 1e-15 * want[k].abs().max(1.0),
                    "component {c} point {k}: {} vs {} (error {err}, bound {bound})",
                    got[k],
                    want[k]
                );
            }
        }
        // the constant component decodes exactly
        assert_eq!(f["quant"][4][1].as_f64(), Some(0.0));
        let status = &bytes[at..];
        assert!(status.iter().enumerate().all(|(k, &s)| s == (k % 3) as u8));
    }
}
