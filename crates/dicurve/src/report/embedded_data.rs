//! The interactive report's data: every front frame's grid values, packed compactly into the
//! page for its script ([`super::interactive`]).
//!
//! **Quantisation.** Each component of each frame (u, v in px; E_xx, E_yy, E_xy and the
//! principal strains e1 ≥ e2, dimensionless; ZNCC; the σ of u, v, E_xx, E_yy, E_xy) is stored
//! as one unsigned 16-bit code per grid point: with `lo` and `hi` the smallest and largest finite
//! value of that component in that frame, `scale = (hi − lo) / 65534` and `code = round((v − lo)
//! / scale)` (0 when `hi = lo`); the code 65535 means no value (NaN). The page decodes
//! `v = lo + code · scale`, so a decoded value is within **`scale / 2 = (hi − lo) / 131068`**
//! of the stored one (plus the rounding of f64 arithmetic), about 7.6·10⁻⁶ of the frame's
//! range; the page states this bound per component and frame. The point status is one byte, the
//! index into [`EmbeddedData::statuses`].
//!
//! **Layout.** A frame's bytes are byte planes, so that deflate finds the slowly varying high
//! bytes together: for each component in [`COMPONENTS`] order the `nx · ny` high bytes then the
//! `nx · ny` low bytes (row-major over the grid, x fastest), then the `nx · ny` status bytes;
//! the whole compressed with zlib (RFC 1950, decompressed by the browser's own
//! `DecompressionStream('deflate')`) and written as standard base64. The rest (grid, scale,
//! frame names, voltages, `lo` and `scale` of each component) is JSON in a
//! `<script type="application/json">` block ([`EmbeddedData::to_json`]).
//!
//! **Values.** u, v, the strains and ZNCC are those of the frame's `field.csv` as `dicurve
//! profile` reads them ([`crate::strain::profile::ProfileComponent::values`]: NaN where the
//! point is not ok); e1 and e2 are the eigenvalues of the stored (E_xx, E_yy, E_xy) tensor.

use crate::error::{Error, Result};
use crate::field::Grid;
use crate::output::fieldio::FieldTable;
use crate::strain::profile::ProfileComponent;
use serde::Serialize;

/// A component the page shows: key, label, unit, the key of its σ (empty for none).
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
    }
}

/// The stored components, in the order of the byte planes.
pub const COMPONENTS: [ComponentInfo; 13] = [
    comp("u", "u", "px", "sigma_u"),
    comp("v", "v", "px", "sigma_v"),
    comp("exx", "E_xx", "1", "sigma_exx"),
    comp("eyy", "E_yy", "1", "sigma_eyy"),
    comp("exy", "E_xy", "1", "sigma_exy"),
    comp("e1", "e1 (principal)", "1", ""),
    comp("e2", "e2 (principal)", "1", ""),
    comp("zncc", "ZNCC", "1", ""),
    comp("sigma_u", "σ of u", "px", ""),
    comp("sigma_v", "σ of v", "px", ""),
    comp("sigma_exx", "σ of E_xx", "1", ""),
    comp("sigma_eyy", "σ of E_yy", "1", ""),
    comp("sigma_exy", "σ of E_xy", "1", ""),
];

/// The code of a missing value.
pub const NO_VALUE: u16 = u16::MAX;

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
    /// The reference frame in grey (JPEG bytes, frame size), when readable.
    pub reference_jpeg: Option<Vec<u8>>,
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

/// The codes of `values` under `(lo, scale)`.
pub fn quantise(values: &[f64], (lo, scale): (f64, f64)) -> Vec<u16> {
    values
        .iter()
        .map(|&v| {
            if !v.is_finite() {
                NO_VALUE
            } else if scale > 0.0 {
                ((v - lo) / scale).round().clamp(0.0, f64::from(NO_VALUE - 1)) as u16
            } else {
                0
            }
        })
        .collect()
}

/// The values of `codes` (what the page computes).
pub fn dequantise(codes: &[u16], (lo, scale): (f64, f64)) -> Vec<f64> {
    codes
        .iter()
        .map(|&c| {
            if c == NO_VALUE {
                f64::NAN
            } else {
                lo + f64::from(c) * scale
            }
        })
        .collect()
}

/// The larger and smaller eigenvalue of the symmetric tensor (xx, yy, xy).
fn principal(xx: f64, yy: f64, xy: f64) -> (f64, f64) {
    let m = 0.5 * (xx + yy);
    let r = (0.5 * (xx - yy)).hypot(xy);
    (m + r, m - r)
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
        let (exx, eyy, exy) = (
            of(ProfileComponent::Exx),
            of(ProfileComponent::Eyy),
            of(ProfileComponent::Exy),
        );
        let (e1, e2): (Vec<f64>, Vec<f64>) = (0..exx.len())
            .map(|k| principal(exx[k], eyy[k], exy[k]))
            .unzip();
        let ok_sigma = |s: Vec<f64>| -> Vec<f64> {
            s.into_iter()
                .zip(&f.points)
                .map(|(v, p)| if p.is_ok() { v } else { f64::NAN })
                .collect()
        };
        let values = vec![
            of(ProfileComponent::U),
            of(ProfileComponent::V),
            exx,
            eyy,
            exy,
            e1,
            e2,
            of(ProfileComponent::Zncc),
            ok_sigma(f.points.iter().map(|p| p.sigma_u).collect()),
            ok_sigma(f.points.iter().map(|p| p.sigma_v).collect()),
            t.strain_sigma.iter().map(|s| s.exx).collect(),
            t.strain_sigma.iter().map(|s| s.eyy).collect(),
            t.strain_sigma.iter().map(|s| s.exy).collect(),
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
        let mut quant = Vec::new();
        for v in &self.values {
            let q = quantisation(v);
            let codes = quantise(v, q);
            out.extend(codes.iter().map(|c| (c >> 8) as u8));
            out.extend(codes.iter().map(|c| (c & 0xff) as u8));
            quant.push(q);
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
    /// null) and `frames` with `file`, `kv`, `mvm`, `quant [[lo, scale], ...]` and `data`.
    pub fn to_json(&self) -> Result<String> {
        use serde_json::json;
        let g = &self.grid;
        let mut frames = Vec::new();
        for f in &self.frames {
            if f.status.len() != g.len() || f.values.iter().any(|v| v.len() != g.len()) {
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
        });
        // `</` may not appear inside a script element
        Ok(v.to_string().replace("</", "<\\/"))
    }
}

/// The reference frame (pixels 0..1) as a grey JPEG of quality 85.
pub fn reference_jpeg(image: &crate::image::Image) -> Result<Vec<u8>> {
    let grey: Vec<u8> = image
        .data()
        .iter()
        .map(|&p| (f64::from(p) * 255.0 + 0.5).clamp(0.0, 255.0) as u8)
        .collect();
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 85)
        .encode(
            &grey,
            image.width() as u32,
            image.height() as u32,
            image::ExtendedColorType::L8,
        )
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
        // values over several decades, a NaN hole, a constant component
        let values: Vec<Vec<f64>> = (0..COMPONENTS.len())
            .map(|c| {
                (0..n)
                    .map(|k| match (c, k % 41) {
                        (_, 5) => f64::NAN,
                        (7, _) => 0.25,
                        _ => (k as f64 * 0.731 + c as f64).sin() * 10f64.powi(c as i32 - 6),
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
        };
        let json: serde_json::Value = serde_json::from_str(&data.to_json().unwrap()).unwrap();
        let f = &json["frames"][0];
        let mut bytes = Vec::new();
        flate2::read::ZlibDecoder::new(&unbase64(f["data"].as_str().unwrap())[..])
            .read_to_end(&mut bytes)
            .unwrap();
        assert_eq!(bytes.len(), n * (2 * COMPONENTS.len() + 1));
        for (c, want) in values.iter().enumerate() {
            let q = &f["quant"][c];
            let (lo, scale) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
            let bound = scale / 2.0;
            let (hi, lo_b) = (&bytes[2 * c * n..][..n], &bytes[(2 * c + 1) * n..][..n]);
            for k in 0..n {
                let code = (u16::from(hi[k]) << 8) | u16::from(lo_b[k]);
                let got = dequantise(&[code], (lo, scale))[0];
                if want[k].is_nan() {
                    assert!(got.is_nan(), "component {c} point {k}");
                } else {
                    let err = (got - want[k]).abs();
                    assert!(
                        err <= bound * (1.0 + 1e-9) + 1e-15 * want[k].abs(),
                        "component {c} point {k}: {got} vs {} (error {err}, bound {bound})",
                        want[k]
                    );
                }
            }
        }
        // the constant component decodes exactly
        assert_eq!(f["quant"][7][1].as_f64(), Some(0.0));
        let status = &bytes[2 * COMPONENTS.len() * n..];
        assert!(status.iter().enumerate().all(|(k, &s)| s == (k % 3) as u8));
    }

    #[test]
    fn principal_strains_are_ordered_eigenvalues() {
        let (a, b) = principal(0.01, -0.02, 0.005);
        assert!(a >= b);
        assert!((a + b - (0.01 - 0.02)).abs() < 1e-15);
        assert!((a * b - (0.01 * -0.02 - 0.005 * 0.005)).abs() < 1e-15);
    }
}
