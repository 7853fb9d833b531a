//! The capture folder: frames, their views and fields, and the processing settings.
//!
//! A capture is resolved from an optional manifest `capture.toml` (see README for a full
//! example) or, without one (or without `[[frames]]` in it), by discovery:
//! - images in `front/` and `side/` subfolders take their view from the folder;
//! - otherwise the images at the top of the folder are classified by content
//!   ([`crate::image::inspect::frame_stats`]: speckle = front, a strip on a plain background = side).
//!
//! The applied voltage or nominal field of a frame comes from the manifest or its file name
//! ([`parse_field_from_name`]): `0.80kV` (kV), `V800` or `1600V` (volts), `E16.0` (MV/m).
//! Voltage and field are related through one cell: `Φ0 [MV/m] = V [kV] / t_cell [mm]`.
//! The reference is the front frame marked `reference = true`, else the front frame at 0 V,
//! else the first front frame (with a warning).
//!
//! Frames are ordered by view (front, then side), then by field (unknown last), then by file
//! name; this order is the processing order and the order of every output table.
//! Manifest errors carry the 1-based line and the dotted key ([`Error::Manifest`]).

use crate::error::{Error, Result};
use crate::model::Actuator;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File extensions treated as frames.
pub const IMAGE_EXTENSIONS: [&str; 9] = [
    "tif", "tiff", "png", "pgm", "ppm", "pnm", "bmp", "jpg", "jpeg",
];

/// Front (speckle, DIC) or side (curvature) view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    Front,
    Side,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
        }
    }
}

/// DIC and strain settings (`[dic]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DicSettings {
    pub subset: usize,
    pub step: usize,
    pub strain_window: usize,
    pub strain_order: usize,
    /// X0, Y0, X1, Y1 (px, X1/Y1 exclusive).
    pub roi: Option<[usize; 4]>,
    /// Mask image relative to the capture folder (brighter than half scale = measured).
    pub mask: Option<PathBuf>,
    /// Gaussian pre-filter σ (px).
    pub prefilter: f64,
    /// Fixed minimum ZNCC; absent: each match is judged against the noise of the frames.
    pub min_zncc: Option<f64>,
    /// Share of a subset's pixels that must remain when saturated pixels are left out.
    pub min_valid_share: f64,
    /// Largest predicted σ (px) of an ok point.
    pub max_sigma: f64,
    /// Texture threshold ((full scale/px)², see `CorrelateOptions::min_texture`); absent:
    /// derived from the frames' noise.
    pub min_texture: Option<f64>,
    /// Per-frame exports: csv, npy, vtk, png.
    pub formats: Vec<String>,
}

impl Default for DicSettings {
    fn default() -> Self {
        let c = crate::correlate::CorrelateOptions::DEFAULT;
        let s = crate::strain::StrainOptions::DEFAULT;
        DicSettings {
            subset: c.subset,
            step: c.step,
            strain_window: s.window,
            strain_order: s.order,
            roi: None,
            mask: None,
            prefilter: c.prefilter_sigma,
            min_zncc: c.min_zncc,
            min_valid_share: c.min_valid_share,
            max_sigma: c.max_sigma,
            min_texture: c.min_texture,
            formats: vec!["csv".into(), "npy".into(), "vtk".into(), "png".into()],
        }
    }
}

/// A line along which E_yy profiles are taken (`[[stiffener_lines]]`): it starts at the
/// stiffener edge (`from`, distance 0) and runs away from it, normal to the stiffener.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffenerLine {
    pub name: String,
    /// Start (on the stiffener edge) and end points (px).
    pub from: [f64; 2],
    pub to: [f64; 2],
    /// Band width across the line over which values are averaged (px).
    #[serde(default)]
    pub width_px: f64,
    /// Distance from `from` beyond which the profile counts as far field (mm; default: the
    /// last 40 % of the line).
    #[serde(default)]
    pub far_from_mm: Option<f64>,
}

/// An FE strain profile to compare (`[[fe.profiles]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeProfileSpec {
    /// The stiffener line it belongs to.
    pub line: String,
    /// CSV or whitespace table (ABAQUS report): distance (mm) from the line start, E_yy.
    pub file: PathBuf,
    /// The voltage (kV) or field (MV/m) of the FE load case; compared with the front frame
    /// nearest in field.
    pub voltage_kv: Option<f64>,
    pub field_mv_per_m: Option<f64>,
}

/// FE results (`[fe]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeSpec {
    pub profiles: Vec<FeProfileSpec>,
    /// Table of field (MV/m) and curvature (1/mm).
    pub curvature: Option<PathBuf>,
}

/// One `[[frames]]` entry as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameEntry {
    pub file: PathBuf,
    pub view: Option<View>,
    pub voltage_kv: Option<f64>,
    pub field_mv_per_m: Option<f64>,
    #[serde(default)]
    pub reference: bool,
}

/// The manifest as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Manifest {
    /// Image scale (px/mm).
    pub scale_px_per_mm: Option<f64>,
    pub dic: DicSettings,
    pub actuator: Actuator,
    pub stiffener_lines: Vec<StiffenerLine>,
    pub fe: FeSpec,
    pub frames: Vec<FrameEntry>,
}

/// Line (1-based) of byte `offset` and the dotted key path in effect there.
fn locate(text: &str, offset: usize) -> (usize, String) {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    let line_no = before.matches('\n').count() + 1;
    let mut table = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    for l in before.lines() {
        let t = l.trim();
        if let Some(h) = t.strip_prefix("[[").and_then(|h| h.split("]]").next()) {
            let h = h.trim().to_string();
            let c = counts.entry(h.clone()).or_insert(0);
            table = format!("{h}[{c}]");
            *c += 1;
        } else if let Some(h) = t.strip_prefix('[').and_then(|h| h.split(']').next()) {
            table = h.trim().to_string();
        }
    }
    let line = text.lines().nth(line_no - 1).unwrap_or("");
    let key = line
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"').to_string())
        .unwrap_or_default();
    let path = match (table.is_empty(), key.is_empty()) {
        (true, _) => key,
        (false, true) => table,
        (false, false) => format!("{table}.{key}"),
    };
    (line_no, path)
}

/// The line (1-based; 0 when absent) where `key` is set in table `table` (`""` = top level,
/// `frames[2]` = the third `[[frames]]`).
pub fn find_key(text: &str, table: &str, key: &str) -> usize {
    let mut current = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut header_line = 0;
    for (i, l) in text.lines().enumerate() {
        let t = l.trim();
        if let Some(h) = t.strip_prefix("[[").and_then(|h| h.split("]]").next()) {
            let h = h.trim().to_string();
            let c = counts.entry(h.clone()).or_insert(0);
            current = format!("{h}[{c}]");
            *c += 1;
            header_line = i + 1;
            continue;
        } else if let Some(h) = t.strip_prefix('[').and_then(|h| h.split(']').next()) {
            current = h.trim().to_string();
            header_line = i + 1;
            continue;
        }
        if current == table {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim().trim_matches('"') == key {
                    return i + 1;
                }
            }
        }
    }
    if !table.is_empty() && current == table {
        return header_line;
    }
    0
}

/// The message of a library error without its kind prefix.
fn bare(e: &Error) -> String {
    match e {
        Error::InvalidParameter { reason, .. } => reason.clone(),
        e => e.to_string(),
    }
}

/// The `[dic]` key of a settings error: the manifest names the options' fields the same,
/// except the pre-filter.
fn dic_key(e: &Error) -> &'static str {
    match e.key() {
        Some("prefilter_sigma") => "prefilter",
        Some(k) => k,
        None => "dic",
    }
}

fn manifest_err(text: &str, table: &str, key: &str, reason: impl Into<String>) -> Error {
    Error::Manifest {
        line: find_key(text, table, key),
        key: if table.is_empty() {
            key.to_string()
        } else {
            format!("{table}.{key}")
        },
        reason: reason.into(),
    }
}

/// Parses and checks a manifest's text.
pub fn parse_manifest(text: &str) -> Result<Manifest> {
    let m: Manifest = toml::from_str(text).map_err(|e| {
        let (line, key) = match e.span() {
            Some(s) => locate(text, s.start),
            None => (0, String::new()),
        };
        Error::Manifest {
            line,
            key,
            reason: e.message().trim().to_string(),
        }
    })?;
    if let Some(s) = m.scale_px_per_mm {
        if !(s > 0.0 && s.is_finite()) {
            return Err(manifest_err(
                text,
                "",
                "scale_px_per_mm",
                format!("{s}: expected a positive number of px per mm"),
            ));
        }
    }
    let d = &m.dic;
    let opts = crate::correlate::CorrelateOptions {
        subset: d.subset,
        step: d.step,
        prefilter_sigma: d.prefilter,
        min_zncc: d.min_zncc,
        min_valid_share: d.min_valid_share,
        max_sigma: d.max_sigma,
        min_texture: d.min_texture,
        ..Default::default()
    };
    if let Err(e) = opts.validate() {
        return Err(manifest_err(text, "dic", dic_key(&e), bare(&e)));
    }
    let so = crate::strain::StrainOptions {
        window: d.strain_window,
        order: d.strain_order,
    };
    if let Err(e) = so.validate() {
        return Err(manifest_err(text, "dic", dic_key(&e), bare(&e)));
    }
    if let Some(r) = d.roi {
        if r[0] >= r[2] || r[1] >= r[3] {
            return Err(manifest_err(
                text,
                "dic",
                "roi",
                "expected [x0, y0, x1, y1] with x0 < x1 and y0 < y1",
            ));
        }
    }
    if let Err(e) = crate::output::export::Format::parse_list(&d.formats.join(",")) {
        return Err(manifest_err(text, "dic", "formats", bare(&e)));
    }
    if let Err(e) = m.actuator.validate() {
        let s = bare(&e);
        let key = s
            .split("actuator.")
            .nth(1)
            .and_then(|r| r.split([' ', '=']).next())
            .unwrap_or("cells")
            .to_string();
        return Err(manifest_err(text, "actuator", &key, s));
    }
    let mut names = std::collections::HashSet::new();
    for (i, l) in m.stiffener_lines.iter().enumerate() {
        let t = format!("stiffener_lines[{i}]");
        if !names.insert(l.name.clone()) {
            return Err(manifest_err(text, &t, "name", "duplicate line name"));
        }
        if !l.from.iter().chain(&l.to).all(|v| v.is_finite()) || l.from == l.to {
            return Err(manifest_err(
                text,
                &t,
                "to",
                "the line needs two distinct finite end points",
            ));
        }
        if !(l.width_px >= 0.0 && l.width_px.is_finite()) {
            return Err(manifest_err(text, &t, "width_px", "expected >= 0 px"));
        }
    }
    for (i, p) in m.fe.profiles.iter().enumerate() {
        if !names.contains(&p.line) {
            return Err(manifest_err(
                text,
                &format!("fe.profiles[{i}]"),
                "line",
                format!("no stiffener line named '{}'", p.line),
            ));
        }
    }
    let mut refs = 0;
    for (i, f) in m.frames.iter().enumerate() {
        let t = format!("frames[{i}]");
        if f.voltage_kv.is_some() && f.field_mv_per_m.is_some() {
            return Err(manifest_err(
                text,
                &t,
                "field_mv_per_m",
                "give voltage_kv or field_mv_per_m, not both",
            ));
        }
        for (k, v) in [
            ("voltage_kv", f.voltage_kv),
            ("field_mv_per_m", f.field_mv_per_m),
        ] {
            if let Some(v) = v {
                if !(v >= 0.0 && v.is_finite()) {
                    return Err(manifest_err(text, &t, k, format!("{v}: expected >= 0")));
                }
            }
        }
        if f.reference {
            refs += 1;
            if f.view == Some(View::Side) {
                return Err(manifest_err(
                    text,
                    &t,
                    "reference",
                    "the reference must be a front frame",
                ));
            }
            if refs > 1 {
                return Err(manifest_err(
                    text,
                    &t,
                    "reference",
                    "more than one frame is marked as the reference",
                ));
            }
        }
    }
    Ok(m)
}

/// Voltage (kV) or field (MV/m) read from a file name: `0.80kV` → 0.80 kV, `V800` and `1600V`
/// → volts, `E16.0` → 16.0 MV/m (case-insensitive; the letter must not follow another letter,
/// and a unit must not be followed by a letter). Returns `(voltage_kv, field_mv_per_m)` with
/// one of them set, or `None`.
pub fn parse_field_from_name(name: &str) -> Option<(Option<f64>, Option<f64>)> {
    let stem = match name.rfind('.') {
        Some(i) if IMAGE_EXTENSIONS.contains(&name[i + 1..].to_ascii_lowercase().as_str()) => {
            &name[..i]
        }
        _ => name,
    };
    let b = stem.as_bytes();
    let lower: Vec<u8> = b.iter().map(|c| c.to_ascii_lowercase()).collect();
    let is_letter = |i: usize| lower.get(i).is_some_and(|c| c.is_ascii_alphabetic());
    let mut i = 0;
    while i < b.len() {
        if !b[i].is_ascii_digit() {
            i += 1;
            continue;
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
            i += 1;
        }
        let mut end = i;
        while end > start && b[end - 1] == b'.' {
            end -= 1;
        }
        let Ok(v) = stem[start..end].parse::<f64>() else {
            continue;
        };
        // suffix units
        if lower[end..].starts_with(b"kv") && !is_letter(end + 2) {
            return Some((Some(v), None));
        }
        if lower.get(end) == Some(&b'v') && !is_letter(end + 1) && end == i {
            return Some((Some(v / 1000.0), None));
        }
        // prefix letters
        if start > 0 && !(start >= 2 && is_letter(start - 2)) {
            match lower[start - 1] {
                b'v' => return Some((Some(v / 1000.0), None)),
                b'e' => return Some((None, Some(v))),
                _ => {}
            }
        }
    }
    None
}

/// A frame of the resolved capture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureFrame {
    /// Path relative to the capture folder (forward slashes).
    pub file: String,
    /// Output folder name, unique within the view.
    pub id: String,
    pub view: View,
    pub voltage_kv: Option<f64>,
    pub field_mv_per_m: Option<f64>,
    /// Where the field came from: manifest, file name or none.
    pub field_source: String,
    /// A problem found while resolving (the frame is reported as failed).
    pub error: Option<String>,
}

/// Parsed FE profile data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeProfile {
    pub line: String,
    pub file: String,
    pub field_mv_per_m: Option<f64>,
    /// (distance mm, E_yy).
    pub points: Vec<(f64, f64)>,
}

/// The resolved capture: everything processing needs besides the frame bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Capture {
    pub dir: PathBuf,
    pub manifest: bool,
    pub scale_px_per_mm: Option<f64>,
    pub dic: DicSettings,
    pub actuator: Actuator,
    pub stiffener_lines: Vec<StiffenerLine>,
    pub fe_profiles: Vec<FeProfile>,
    /// FE curvature: (field MV/m, κ 1/mm).
    pub fe_curvature: Vec<(f64, f64)>,
    pub frames: Vec<CaptureFrame>,
    /// Index into `frames` of the reference (None when there is no front frame).
    pub reference: Option<usize>,
    pub warnings: Vec<String>,
}

fn is_image(p: &Path) -> bool {
    p.is_file()
        && p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        && !p
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.starts_with('.'))
}

fn images_in(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_image(p))
        .collect();
    v.sort();
    Ok(v)
}

fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Reads a two-column numeric table (CSV or whitespace separated; lines that do not start with
/// two numbers, such as headers and ABAQUS report banners, are skipped).
pub fn read_table(path: &Path) -> Result<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let rows = parse_table(&text);
    if rows.is_empty() {
        return Err(Error::Capture(format!(
            "{}: no rows of two numbers found",
            path.display()
        )));
    }
    Ok(rows)
}

/// The numeric rows of a table text (see [`read_table`]).
pub fn parse_table(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .filter_map(|l| {
            let mut it = l
                .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
                .filter(|t| !t.is_empty());
            let a = it.next()?.parse::<f64>().ok()?;
            let b = it.next()?.parse::<f64>().ok()?;
            (a.is_finite() && b.is_finite()).then_some((a, b))
        })
        .collect()
}

/// Resolves the capture in `dir` (see the module docs).
pub fn resolve(dir: &Path) -> Result<Capture> {
    if !dir.is_dir() {
        return Err(Error::Capture(format!(
            "{}: not a folder (point dicurve at the capture folder)",
            dir.display()
        )));
    }
    let mpath = dir.join("capture.toml");
    let (manifest, text) = if mpath.is_file() {
        let text = std::fs::read_to_string(&mpath).map_err(|e| Error::io(&mpath, e))?;
        (Some(parse_manifest(&text)?), text)
    } else {
        (None, String::new())
    };
    let m = manifest.clone().unwrap_or_default();
    let mut warnings = Vec::new();
    let act = &m.actuator;
    // frames: (path, view or None, voltage, field, source, reference flag)
    struct Raw {
        path: PathBuf,
        view: Option<View>,
        kv: Option<f64>,
        field: Option<f64>,
        source: &'static str,
        reference: bool,
        error: Option<String>,
    }
    let mut raw: Vec<Raw> = Vec::new();
    let from_name = |p: &Path| -> (Option<f64>, Option<f64>, &'static str) {
        match p
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(parse_field_from_name)
        {
            Some((kv, f)) => (kv, f, "file name"),
            None => (None, None, "none"),
        }
    };
    let mask = m.dic.mask.as_ref().map(|p| dir.join(p));
    if !m.frames.is_empty() {
        for (i, f) in m.frames.iter().enumerate() {
            let path = dir.join(&f.file);
            let (kv, field, source) = if f.voltage_kv.is_some() || f.field_mv_per_m.is_some() {
                (f.voltage_kv, f.field_mv_per_m, "manifest")
            } else {
                from_name(&path)
            };
            if f.reference && !path.is_file() {
                return Err(Error::Capture(format!(
                    "the reference frame {} (capture.toml line {}) does not exist",
                    f.file.display(),
                    find_key(&text, &format!("frames[{i}]"), "file")
                )));
            }
            let error = (!path.is_file()).then(|| format!("{}: file not found", f.file.display()));
            raw.push(Raw {
                path,
                view: f.view,
                kv,
                field,
                source,
                reference: f.reference,
                error,
            });
        }
    } else {
        let (fd, sd) = (dir.join("front"), dir.join("side"));
        if fd.is_dir() || sd.is_dir() {
            for (d, v) in [(fd, View::Front), (sd, View::Side)] {
                if d.is_dir() {
                    for p in images_in(&d)? {
                        let (kv, field, source) = from_name(&p);
                        raw.push(Raw {
                            path: p,
                            view: Some(v),
                            kv,
                            field,
                            source,
                            reference: false,
                            error: None,
                        });
                    }
                }
            }
        } else {
            for p in images_in(dir)? {
                if Some(&p) == mask.as_ref()
                    || p.file_stem().and_then(|s| s.to_str()) == Some("mask")
                {
                    continue;
                }
                let (kv, field, source) = from_name(&p);
                raw.push(Raw {
                    path: p,
                    view: None,
                    kv,
                    field,
                    source,
                    reference: false,
                    error: None,
                });
            }
        }
    }
    if raw.is_empty() {
        return Err(Error::Capture(format!(
            "no frames found in {}: expected images in front/ and side/ subfolders, images at \
             the top of the folder, or [[frames]] in capture.toml",
            dir.display()
        )));
    }
    // views from content where unknown
    for r in raw
        .iter_mut()
        .filter(|r| r.view.is_none() && r.error.is_none())
    {
        match crate::io::read_frame(&r.path, crate::image::DepthOverride::Auto) {
            Ok(f) => match crate::image::inspect::frame_stats(&f.image, m.dic.subset).view {
                crate::image::inspect::ViewGuess::Front => r.view = Some(View::Front),
                crate::image::inspect::ViewGuess::Side => r.view = Some(View::Side),
                crate::image::inspect::ViewGuess::Unknown => {
                    r.error = Some(
                        "cannot tell whether this is a front or a side view: put it in front/ \
                         or side/, or give its view in capture.toml"
                            .into(),
                    )
                }
            },
            Err(e) => r.error = Some(e.to_string()),
        }
    }
    let mut frames: Vec<(CaptureFrame, bool)> = raw
        .into_iter()
        .map(|r| {
            let field = r.field.or(r.kv.map(|v| act.field_of_voltage(v)));
            let kv = r.kv.or(r.field.map(|f| act.voltage_of_field(f)));
            (
                CaptureFrame {
                    file: rel(dir, &r.path),
                    id: String::new(),
                    view: r.view.unwrap_or(View::Front),
                    voltage_kv: kv,
                    field_mv_per_m: field,
                    field_source: r.source.to_string(),
                    error: r.error,
                },
                r.reference,
            )
        })
        .collect();
    frames.sort_by(|(a, _), (b, _)| {
        a.view
            .cmp(&b.view)
            .then(
                a.field_mv_per_m
                    .unwrap_or(f64::INFINITY)
                    .total_cmp(&b.field_mv_per_m.unwrap_or(f64::INFINITY)),
            )
            .then(a.file.cmp(&b.file))
    });
    let mut used = std::collections::HashSet::new();
    for (f, _) in frames.iter_mut() {
        let stem = Path::new(&f.file)
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "frame".into());
        let clean: String = stem
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "._-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let mut id = clean.clone();
        let mut k = 2;
        while !used.insert((f.view, id.clone())) {
            id = format!("{clean}-{k}");
            k += 1;
        }
        f.id = id;
        if f.field_mv_per_m.is_none() && f.error.is_none() {
            warnings.push(format!(
                "{}: no voltage or field (manifest or file name); it is processed but not \
                 used in the model fit",
                f.file
            ));
        }
    }
    let fronts: Vec<usize> = (0..frames.len())
        .filter(|&i| frames[i].0.view == View::Front)
        .collect();
    let reference = if fronts.is_empty() {
        None
    } else if let Some(&i) = fronts.iter().find(|&&i| frames[i].1) {
        Some(i)
    } else if let Some(&i) = fronts
        .iter()
        .find(|&&i| frames[i].0.field_mv_per_m == Some(0.0) && frames[i].0.error.is_none())
    {
        Some(i)
    } else {
        let i = fronts
            .iter()
            .copied()
            .find(|&i| frames[i].0.error.is_none())
            .ok_or_else(|| {
                Error::Capture(
                    "no readable front frame to serve as the reference (every front frame \
                     failed to load or classify)"
                        .into(),
                )
            })?;
        warnings.push(format!(
            "no front frame at 0 V: the first front frame {} is the reference",
            frames[i].0.file
        ));
        Some(i)
    };
    if let Some(r) = reference {
        if let Some(e) = &frames[r].0.error {
            return Err(Error::Capture(format!(
                "the reference frame {}: {e}",
                frames[r].0.file
            )));
        }
    }
    let mut fe_profiles = Vec::new();
    for p in &m.fe.profiles {
        let points = read_table(&dir.join(&p.file))?;
        fe_profiles.push(FeProfile {
            line: p.line.clone(),
            file: p.file.to_string_lossy().to_string(),
            field_mv_per_m: p
                .field_mv_per_m
                .or(p.voltage_kv.map(|v| act.field_of_voltage(v))),
            points,
        });
    }
    let fe_curvature = match &m.fe.curvature {
        Some(p) => read_table(&dir.join(p))?,
        None => Vec::new(),
    };
    if m.scale_px_per_mm.is_none() && frames.iter().any(|(f, _)| f.view == View::Side) {
        warnings.push(
            "no scale_px_per_mm: curvatures stay in 1/px and are not compared with the model"
                .into(),
        );
    }
    Ok(Capture {
        dir: dir.to_path_buf(),
        manifest: manifest.is_some(),
        scale_px_per_mm: m.scale_px_per_mm,
        dic: m.dic.clone(),
        actuator: m.actuator.clone(),
        stiffener_lines: m.stiffener_lines.clone(),
        fe_profiles,
        fe_curvature,
        frames: frames.into_iter().map(|(f, _)| f).collect(),
        reference,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_give_voltage_or_field() {
        assert_eq!(
            parse_field_from_name("f_0.80kV.tif"),
            Some((Some(0.8), None))
        );
        assert_eq!(
            parse_field_from_name("dea3_V800.png"),
            Some((Some(0.8), None))
        );
        assert_eq!(
            parse_field_from_name("side-1600V.tif"),
            Some((Some(1.6), None))
        );
        assert_eq!(
            parse_field_from_name("run2_E16.0.tif"),
            Some((None, Some(16.0)))
        );
        assert_eq!(parse_field_from_name("img_0001.tif"), None);
        assert_eq!(
            parse_field_from_name("FRONT_2.24KV.TIF"),
            Some((Some(2.24), None))
        );
    }

    #[test]
    fn manifest_errors_name_line_and_key() {
        let e = parse_manifest("scale_px_per_mm = 55\n[dic]\nsubset = 14\n").unwrap_err();
        match e {
            Error::Manifest { line, key, .. } => {
                assert_eq!((line, key.as_str()), (3, "dic.subset"))
            }
            e => panic!("{e}"),
        }
        let e = parse_manifest("[dic]\nstep = \"seven\"\n").unwrap_err();
        match e {
            Error::Manifest { line, key, .. } => assert_eq!((line, key.as_str()), (2, "dic.step")),
            e => panic!("{e}"),
        }
        let e = parse_manifest(
            "[[frames]]\nfile = \"a.tif\"\n[[frames]]\nfile = \"b.tif\"\nvoltge_kv = 1\n",
        )
        .unwrap_err();
        match e {
            Error::Manifest { line, key, reason } => {
                assert_eq!((line, key.as_str()), (5, "frames[1].voltge_kv"), "{reason}")
            }
            e => panic!("{e}"),
        }
    }
}
