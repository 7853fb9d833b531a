//! The capture folder: frames, their views and fields, and the processing settings.
//!
//! Frames are discovered and listed together:
//! - the images in `front/` and `side/` subfolders (any letter case) are always found, their
//!   view from the folder; without those folders and without `[[frames]]`, the images at the top
//!   of the folder, classified by content ([`crate::image::inspect::frame_stats`]: speckle =
//!   front, a strip on a plain background = side);
//! - each `[[frames]]` entry of the manifest `capture.toml` (docs/capture.md has a full example) adds a frame or annotates the
//!   discovered image it names (voltage or field, view, `reference`, `static`, `skip = true` to
//!   leave it out); `discover = false` processes the listed frames alone, with one warning naming
//!   every image of `front/` and `side/` left unlisted.
//!
//! Every frame records where its voltage (`capture.toml line N`, `file name`, `none`), view and
//! role (reference, still, loaded, side) came from ([`CaptureFrame`]).
//!
//! The applied voltage or nominal field of a frame comes from the manifest or its file name
//! ([`read_file_name`]: `0.80kV`, `1,60kV`, `2p24 kV` in kV, `V=800` or `1600V` in volts,
//! `E16.0` or `16MVm` in MV/m; an ambiguous name is a warning and gives no value).
//! Voltage and field are related through one cell: `Φ0 [MV/m] = V [kV] / t_cell [mm]`.
//! The reference is the front frame the caller names ([`resolve_with`]), else the one marked
//! `reference = true`, else the front frame at 0 V; then, with a manifest, the first front
//! frame (with a warning), and without one an error that lists every front frame considered,
//! what its name reads as, why a name was refused and the rename or `[[frames]]` entry that
//! fixes it.
//!
//! A file-name voltage that is implausible — a field above [`MAX_PLAUSIBLE_FIELD_MV_PER_M`], or
//! a spike in its view's frame order ([`super::sequence`]) — is a warning, and the frame stays
//! out of the model fit unless the manifest gives its voltage.
//!
//! Frames are ordered by view (front, then side), then, within a view, as the manifest's
//! `[[frames]]` list them when every frame of the view is listed, else by field (unknown last)
//! and then by the natural order of the file names ([`natural_cmp`]: `img_2` before `img_10`).
//! This order is the
//! processing order, the order of a sequence's chain (`[dic] reference`: a load–unload cycle
//! listed in time order stays in time order) and the order of every output table.
//! Manifest errors carry the 1-based line and the dotted key ([`Error::Manifest`]).
//!
//! The manifest's tables and checks are in `manifest.rs` and the file-name parser in
//! `file_names.rs`; both are re-exported here.

use std::cmp::Ordering;

pub use super::file_names::{decimal_rename, parse_field_from_name, read_file_name, NameReading};
pub use super::manifest::{
    find_key, parse_manifest, parse_manifest_scaled, DicSettings, FeProfileSpec, FeSpec,
    FrameEntry, Manifest, StiffenerLine,
};
pub use super::sequence::{natural_cmp, spikes};

use crate::error::{Error, Result};
use crate::model::Actuator;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use super::file_names::IMAGE_EXTENSIONS;
pub use super::view::View;

/// The largest nominal field (MV/m) a file name may give without confirmation: far above the
/// dielectric breakdown of the elastomers these actuators are made of (about 20–150 MV/m). A
/// frame whose name reads higher is a warning and stays out of the model fit unless the
/// manifest gives its voltage.
pub(crate) const MAX_PLAUSIBLE_FIELD_MV_PER_M: f64 = 200.0;

impl CaptureFrame {
    /// Whether the frame's field came from its file name and is above
    /// [`MAX_PLAUSIBLE_FIELD_MV_PER_M`] (a misread name, most likely).
    pub fn implausible_field(&self) -> bool {
        self.field_source == "file name"
            && self
                .field_mv_per_m
                .is_some_and(|e| e > MAX_PLAUSIBLE_FIELD_MV_PER_M)
    }

    /// Whether its voltage is in doubt and unconfirmed: above the plausible field, or out of its
    /// frame order. Such a frame stays out of the model fit.
    pub fn doubtful_voltage(&self) -> bool {
        self.implausible_field() || self.out_of_sequence
    }
}

/// A frame of the resolved capture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaptureFrame {
    /// Path relative to the capture folder (forward slashes).
    pub file: String,
    /// Output folder name, unique within the view.
    pub id: String,
    /// Front or side view.
    pub view: View,
    /// Applied voltage (kV), when known (given, or from the field).
    pub voltage_kv: Option<f64>,
    /// Nominal field Φ0 (MV/m), when known (given, or from the voltage).
    pub field_mv_per_m: Option<f64>,
    /// Where the voltage or field came from: `capture.toml line N`, `file name` or `none`.
    pub field_source: String,
    /// Where the view came from: `front/ folder`, `side/ folder`, `capture.toml line N` or
    /// `content`.
    #[serde(default)]
    pub view_source: String,
    /// reference, still, loaded (a front frame against the reference) or side.
    #[serde(default)]
    pub role: String,
    /// Where the role came from: `--reference`, `capture.toml line N (reference = true)`,
    /// `at 0 V (file name)`, `default: ...`, or the view's source for loaded and side frames.
    #[serde(default)]
    pub role_source: String,
    /// A problem found while resolving (the frame is reported as failed).
    pub error: Option<String>,
    /// Whether it is a still of the unloaded specimen besides the reference (a front frame marked
    /// `static = true` or at 0 V): correlated against the reference, it measures the noise floor.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub still: bool,
    /// Whether its voltage came from its file name and stands out of its view's frame order as
    /// a spike ([`super::sequence`]; a misread name, most likely).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub out_of_sequence: bool,
    /// The bit depth the manifest gives this frame (`[[frames]] bit_depth`, else
    /// `[dic] bit_depth`); absent: detected ([`CaptureFrame::depth`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bit_depth: Option<String>,
}

impl CaptureFrame {
    /// How to read this frame's bit depth (checked when the manifest was parsed).
    pub fn depth(&self) -> crate::image::DepthOverride {
        depth_of(self.bit_depth.as_deref())
    }
}

/// A manifest's `bit_depth` text as a [`crate::image::DepthOverride`] (auto when absent; the
/// text was checked when the manifest was parsed).
fn depth_of(bit_depth: Option<&str>) -> crate::image::DepthOverride {
    bit_depth.and_then(|d| d.parse().ok()).unwrap_or_default()
}

/// Parsed FE profile data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeProfile {
    /// The stiffener line it belongs to.
    pub line: String,
    /// Its table, as given in the manifest.
    pub file: String,
    /// The field of the FE load case (MV/m), given or from its voltage.
    pub field_mv_per_m: Option<f64>,
    /// (distance mm, E_yy).
    pub points: Vec<(f64, f64)>,
}

/// The resolved capture: everything processing needs besides the frame bytes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Capture {
    /// The capture folder.
    pub dir: PathBuf,
    /// Whether it has a manifest (`capture.toml`).
    pub manifest: bool,
    /// Image scale (px/mm), when given.
    pub scale_px_per_mm: Option<f64>,
    /// Camera, lens and stand-off distance as stated (`[setup]`).
    pub setup: crate::process::manifest::SetupSpec,
    /// DIC and strain settings.
    pub dic: DicSettings,
    /// The side views' κ(s) window and stiffener segments, in px.
    #[serde(default)]
    pub side: crate::process::manifest::SideSpec,
    /// The actuator's layers and materials.
    pub actuator: Actuator,
    /// The lines along which E_yy profiles are taken.
    pub stiffener_lines: Vec<StiffenerLine>,
    /// Points and virtual extensometers read in every front frame (px).
    #[serde(default)]
    pub probes: Vec<crate::strain::probes::Probe>,
    /// FE strain profiles to compare with.
    pub fe_profiles: Vec<FeProfile>,
    /// FE displacement fields to compare map to map.
    #[serde(default)]
    pub fe_fields: Vec<super::fe_fields::FeField>,
    /// Image pixel of the FE fields' origin.
    #[serde(default)]
    pub fe_origin_px: [f64; 2],
    /// FE curvature: (field MV/m, κ 1/mm).
    pub fe_curvature: Vec<(f64, f64)>,
    /// Every frame, in processing order.
    pub frames: Vec<CaptureFrame>,
    /// Index into `frames` of the reference (None when there is no front frame).
    pub reference: Option<usize>,
    /// Problems that do not stop processing.
    pub warnings: Vec<String>,
    /// Every actuator and model parameter with its unit and source
    /// ([`super::parameters::parameters`]).
    #[serde(default)]
    pub parameters: Vec<super::parameters::Parameter>,
    /// Every file the capture reads (manifest, frames, mask, FE tables), for the rules of the
    /// output folder ([`crate::output::guard`]); not written to `capture.json`.
    #[serde(skip)]
    pub inputs: Vec<PathBuf>,
}

impl Capture {
    /// The folders whose images the capture lists: the capture folder and each frame's folder.
    pub fn scanned_folders(&self) -> Vec<PathBuf> {
        let mut v = vec![self.dir.clone()];
        for f in &self.frames {
            if let Some(p) = self.dir.join(&f.file).parent() {
                if !v.iter().any(|x| x == p) {
                    v.push(p.to_path_buf());
                }
            }
        }
        v
    }
}

/// A visible file with an image extension.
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

/// The images in `dir`, sorted by path.
fn images_in(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| is_image(p))
        .collect();
    v.sort();
    Ok(v)
}

/// `p` relative to `dir`, with forward slashes.
/// The subfolder of `dir` named `name` in any letter case (`front/`, `Front/`, `FRONT/`), if
/// there is one; two of them (on a case-sensitive file system) are an error.
fn view_folder(dir: &Path, name: &str) -> Result<Option<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut found: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.is_dir()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.eq_ignore_ascii_case(name))
        })
        .collect();
    found.sort();
    match found.len() {
        0 | 1 => Ok(found.pop()),
        _ => Err(Error::Capture(format!(
            "{} has {} folders named {name} in different letter case ({}): keep one",
            dir.display(),
            found.len(),
            found
                .iter()
                .map(|p| rel(dir, p))
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Reads a two-column numeric table (CSV or whitespace separated; lines that do not start with
/// two numbers, such as headers and ABAQUS report banners, are skipped).
pub(crate) fn read_table(path: &Path) -> Result<Vec<(f64, f64)>> {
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
pub(crate) fn parse_table(text: &str) -> Vec<(f64, f64)> {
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

/// The 1-based lines of a table text that hold two numbers of which one is not finite (`nan`,
/// `inf`): rows [`parse_table`] drops.
pub(crate) fn non_finite_rows(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter_map(|(k, l)| {
            let mut it = l
                .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
                .filter(|t| !t.is_empty());
            let a = it.next()?.parse::<f64>().ok()?;
            let b = it.next()?.parse::<f64>().ok()?;
            (!(a.is_finite() && b.is_finite())).then_some(k + 1)
        })
        .collect()
}

/// A warning for each link in `folder` (shown relative to `dir`) that points at nothing: an
/// image that would be skipped without a word.
fn warn_dangling(dir: &Path, folder: &Path, warnings: &mut Vec<String>) {
    let Ok(rd) = std::fs::read_dir(folder) else {
        return;
    };
    let mut v: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_symlink())
                && std::fs::metadata(p).is_err()
        })
        .collect();
    v.sort();
    for p in v {
        warnings.push(format!(
            "{}: a link to a file that does not exist; skipped",
            rel(dir, &p)
        ));
    }
}

/// Marks the frames whose file-name voltage is a spike in their view's frame order
/// ([`super::sequence`]): a view's frames are in manifest order when `listed[view]` (all of
/// them listed), else put in natural file-name order here. Each one is a warning naming the neighbours.
fn flag_out_of_sequence(
    frames: &mut [(CaptureFrame, Option<usize>, Option<usize>)],
    listed: [bool; 2],
    warnings: &mut Vec<String>,
) {
    for view in [View::Front, View::Side] {
        let listed = listed[view as usize];
        let mut order: Vec<usize> = (0..frames.len())
            .filter(|&i| frames[i].0.view == view && frames[i].0.error.is_none())
            .collect();
        if !listed {
            order.sort_by(|&a, &b| natural_cmp(&frames[a].0.file, &frames[b].0.file));
        }
        let values: Vec<Option<f64>> = order.iter().map(|&i| frames[i].0.field_mv_per_m).collect();
        let known: Vec<usize> = (0..order.len()).filter(|&k| values[k].is_some()).collect();
        for (k, spike) in spikes(&values).into_iter().enumerate() {
            let f = &frames[order[k]].0;
            // a field beyond breakdown has its own warning
            if !spike || f.field_source != "file name" || f.implausible_field() {
                continue;
            }
            let at = known.iter().position(|&j| j == k).unwrap_or(0);
            let near: Vec<String> = [at.checked_sub(1), known.get(at + 1).map(|_| at + 1)]
                .into_iter()
                .flatten()
                .map(|j| {
                    let g = &frames[order[known[j]]].0;
                    format!("{} at {:.4} kV", g.file, g.voltage_kv.unwrap_or(f64::NAN))
                })
                .collect();
            warnings.push(format!(
                "{}: the file name gives {:.4} kV ({:.1} MV/m), out of line with the frames next \
                 to it in {} order ({}): left out of the model fit; give its voltage in \
                 capture.toml to confirm it",
                f.file,
                f.voltage_kv.unwrap_or(f64::NAN),
                f.field_mv_per_m.unwrap_or(f64::NAN),
                if listed { "capture.toml" } else { "file-name" },
                near.join(", ")
            ));
            frames[order[k]].0.out_of_sequence = true;
        }
    }
}

/// How to give the voltage of a frame whose name `name` (at `file` in the capture) is refused:
/// the rename that reads ([`decimal_rename`]) and the `[[frames]]` entry.
fn name_fix(file: &str, name: &str) -> String {
    match decimal_rename(name) {
        Some((renamed, NameReading::Voltage(kv))) => format!(
            "rename to {renamed} or add [[frames]] file = \"{file}\" voltage_kv = {kv} to \
             capture.toml"
        ),
        Some((renamed, NameReading::Field(e))) => format!(
            "rename to {renamed} or add [[frames]] file = \"{file}\" field_mv_per_m = {e} to \
             capture.toml"
        ),
        _ => format!(
            "give it in capture.toml: [[frames]] file = \"{file}\" voltage_kv = ... (in kV)"
        ),
    }
}

/// The error of a capture without a manifest whose front frames (`considered`) hold none at
/// 0 V: each candidate with what its name reads as, why it was refused and what fixes it.
fn no_reference(dir: &Path, considered: &[&CaptureFrame]) -> String {
    let name = |f: &CaptureFrame| {
        Path::new(&f.file)
            .file_name()
            .map_or(f.file.clone(), |n| n.to_string_lossy().to_string())
    };
    let mut refused = Vec::new();
    let mut unnamed = Vec::new();
    let mut loaded = Vec::new();
    for f in considered {
        let n = name(f);
        if let Some(e) = &f.error {
            refused.push(format!("{n}: {e}"));
            continue;
        }
        match read_file_name(&n) {
            NameReading::Refused(why) => {
                let why = why.trim_end_matches(": one number or two?");
                refused.push(format!("{n}: {why}: {}", name_fix(&f.file, &n)));
            }
            NameReading::Nothing => unnamed.push(f.file.clone()),
            _ => loaded.push(format!("{n} ({} kV)", f.voltage_kv.unwrap_or(f64::NAN))),
        }
    }
    let mut parts = refused;
    if let Some(first) = unnamed.first() {
        parts.push(format!(
            "{} without a voltage in the name: if {first} is the unloaded frame, add [[frames]] \
             file = \"{first}\" reference = true to capture.toml",
            unnamed.join(", ")
        ));
    }
    if !loaded.is_empty() {
        parts.push(format!("loaded by their names: {}", loaded.join(", ")));
    }
    format!(
        "no front frame at 0 V in {} to serve as the reference; considered: {}; or name the \
         reference in its file name (e.g. front_0.0kV.tif), mark it `reference = true` in a \
         [[frames]] entry of capture.toml, or pass --reference FILE",
        dir.display(),
        parts.join("; ")
    )
}

/// The capture's manifest as read (`None` without one) and its text (for line numbers); the
/// settings in force (the manifest's, else the defaults; the caller's scale over its own); and
/// the warning for a `capture.toml` that is not a readable file. An error for a nonsense scale,
/// a `dir` that is not a folder or a manifest that does not parse.
fn read_manifest(
    dir: &Path,
    px_per_mm: Option<f64>,
) -> Result<(Option<Manifest>, String, Manifest, Vec<String>)> {
    if let Some(s) = px_per_mm {
        if !(s > 0.0 && s.is_finite()) {
            return Err(Error::param(format!(
                "--px-per-mm {s}: expected a positive number of px per mm"
            )));
        }
    }
    if !dir.is_dir() {
        return Err(Error::Capture(format!(
            "{}: not a folder (point dicurve at the capture folder)",
            dir.display()
        )));
    }
    let mpath = dir.join("capture.toml");
    let (manifest, text) = if mpath.is_file() {
        let text = std::fs::read_to_string(&mpath).map_err(|e| Error::io(&mpath, e))?;
        (Some(parse_manifest_scaled(&text, px_per_mm)?), text)
    } else {
        (None, String::new())
    };
    let mut m = manifest.clone().unwrap_or_default();
    if px_per_mm.is_some() {
        m.scale_px_per_mm = px_per_mm;
    }
    let mut warnings = Vec::new();
    if manifest.is_none() && std::fs::symlink_metadata(&mpath).is_ok() {
        warnings.push(format!(
            "capture.toml is not a readable file ({}): ignored, the frames are discovered",
            if mpath.is_dir() {
                "a folder"
            } else {
                "a dangling link or special file"
            }
        ));
    }
    Ok((manifest, text, m, warnings))
}

/// Each `[[frames]]` entry's file resolved (links and `./`, `../` followed) with the entry's
/// index; an error naming both entries when two list the same file.
fn listed_once(dir: &Path, m: &Manifest, text: &str) -> Result<Vec<(PathBuf, usize)>> {
    // the same file twice (also through `./`, `../` or a link) is an error naming both
    let mut seen: Vec<(PathBuf, usize)> = Vec::new();
    for (i, f) in m.frames.iter().enumerate() {
        let resolved = crate::output::guard::resolve_path(&dir.join(&f.file));
        if let Some((_, j)) = seen.iter().find(|(p, _)| *p == resolved) {
            let first = &m.frames[*j].file;
            return Err(Error::Manifest {
                line: find_key(text, &format!("frames[{i}]"), "file"),
                key: format!("frames[{i}].file"),
                reason: format!(
                    "{} is {}, at line {} (frames[{j}]): list each frame once",
                    f.file.display(),
                    if first == &f.file {
                        "listed twice, first".to_string()
                    } else {
                        format!("the file {} again, listed first", first.display())
                    },
                    find_key(text, &format!("frames[{j}]"), "file")
                ),
            });
        }
        seen.push((resolved, i));
    }
    Ok(seen)
}

/// What discovery finds: the images in `front/` and `side/` (any letter case), with their view;
/// without those folders and without a listing, the images at the top of the folder (views
/// from content), the mask left out.
fn discover(
    dir: &Path,
    m: &Manifest,
    mask: Option<&PathBuf>,
    warnings: &mut Vec<String>,
) -> Result<Vec<(PathBuf, Option<View>, &'static str)>> {
    // what discovery finds: the images in front/ and side/ (any letter case); without those
    // folders and without a listing, the images at the top of the folder (views from content)
    let mut found: Vec<(PathBuf, Option<View>, &'static str)> = Vec::new();
    let (fd, sd) = (view_folder(dir, "front")?, view_folder(dir, "side")?);
    if fd.is_some() || sd.is_some() {
        for (d, v, from) in [
            (fd, View::Front, "front/ folder"),
            (sd, View::Side, "side/ folder"),
        ] {
            if let Some(d) = d {
                warn_dangling(dir, &d, warnings);
                for p in images_in(&d)? {
                    found.push((p, Some(v), from));
                }
            }
        }
    } else if m.frames.is_empty() {
        warn_dangling(dir, dir, warnings);
        for p in images_in(dir)? {
            if Some(&p) == mask || p.file_stem().and_then(|s| s.to_str()) == Some("mask") {
                continue;
            }
            found.push((p, None, "content"));
        }
    }
    Ok(found)
}

/// Resolves the capture in `dir` (see the module docs).
pub fn resolve(dir: &Path) -> Result<Capture> {
    resolve_with(dir, None)
}

/// [`resolve`], with the reference front frame named by the caller (a path relative to the
/// capture folder, or one that starts with it), over any manifest flag or 0 V frame.
pub fn resolve_with(dir: &Path, reference: Option<&Path>) -> Result<Capture> {
    resolve_with_scale(dir, reference, None)
}

/// [`resolve_with`], with the image scale (px/mm) given by the caller (`--px-per-mm`) over
/// the manifest's `scale_px_per_mm`; its source is recorded as `--px-per-mm`.
pub fn resolve_with_scale(
    dir: &Path,
    reference: Option<&Path>,
    px_per_mm: Option<f64>,
) -> Result<Capture> {
    let (manifest, text, m, mut warnings) = read_manifest(dir, px_per_mm)?;
    let act = &m.actuator;
    // a frame as found or listed, before its view is known from content
    struct Raw {
        path: PathBuf,
        view: Option<View>,
        view_source: String,
        kv: Option<f64>,
        field: Option<f64>,
        source: String,
        /// The line of its `reference = true`.
        reference: Option<usize>,
        /// The line of its `static = true`.
        still: Option<usize>,
        listed: bool,
        error: Option<String>,
        bit_depth: Option<String>,
    }
    let mut raw: Vec<Raw> = Vec::new();
    // the voltage or field a file name gives; a refused name is a warning naming the file
    let from_name = |p: &Path, warnings: &mut Vec<String>| -> (Option<f64>, Option<f64>, String) {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        match read_file_name(name) {
            NameReading::Voltage(kv) => (Some(kv), None, "file name".into()),
            NameReading::Field(e) => (None, Some(e), "file name".into()),
            NameReading::Nothing => (None, None, "none".into()),
            NameReading::Refused(why) => {
                warnings.push(format!(
                    "{}: no voltage read from the file name: {why}; {}",
                    rel(dir, p),
                    name_fix(&rel(dir, p), name)
                ));
                (None, None, "none".into())
            }
        }
    };
    let mask = m.dic.mask.as_ref().map(|p| dir.join(p));
    let seen = listed_once(dir, &m, &text)?;
    let found = discover(dir, &m, mask.as_ref(), &mut warnings)?;
    let found_resolved: Vec<PathBuf> = found
        .iter()
        .map(|(p, _, _)| crate::output::guard::resolve_path(p))
        .collect();
    // the listed frames: added, or annotating the discovered image they name
    for (i, f) in m.frames.iter().enumerate() {
        let table = format!("frames[{i}]");
        let line = |key: &str| find_key(&text, &table, key);
        if f.skip {
            continue;
        }
        let path = dir.join(&f.file);
        let at = found_resolved
            .iter()
            .position(|r| *r == seen[i].0)
            .map(|k| (found[k].1, found[k].2));
        let (view, view_source) = match (f.view, at) {
            (Some(v), _) => (Some(v), format!("capture.toml line {}", line("view"))),
            (None, Some((Some(v), from))) => (Some(v), from.to_string()),
            _ => (None, "content".to_string()),
        };
        let (kv, field, source) = if f.voltage_kv.is_some() || f.field_mv_per_m.is_some() {
            let key = if f.voltage_kv.is_some() {
                "voltage_kv"
            } else {
                "field_mv_per_m"
            };
            (
                f.voltage_kv,
                f.field_mv_per_m,
                format!("capture.toml line {}", line(key)),
            )
        } else {
            from_name(&path, &mut warnings)
        };
        if f.reference && !path.is_file() {
            return Err(Error::Capture(format!(
                "the reference frame {} (capture.toml line {}) does not exist",
                f.file.display(),
                line("file")
            )));
        }
        let error = (!path.is_file()).then(|| format!("{}: file not found", f.file.display()));
        raw.push(Raw {
            path,
            view,
            view_source,
            kv,
            field,
            source,
            reference: f.reference.then(|| line("reference")),
            still: f.still.then(|| line("static")),
            listed: true,
            error,
            bit_depth: f.bit_depth.clone().or(m.dic.bit_depth.clone()),
        });
    }
    // the discovered images no entry names
    let unlisted: Vec<usize> = (0..found.len())
        .filter(|&k| !seen.iter().any(|(r, _)| *r == found_resolved[k]))
        .collect();
    if m.discover.unwrap_or(true) {
        for k in unlisted {
            let (p, view, from) = &found[k];
            let (kv, field, source) = from_name(p, &mut warnings);
            raw.push(Raw {
                path: p.clone(),
                view: *view,
                view_source: from.to_string(),
                kv,
                field,
                source,
                reference: None,
                still: None,
                listed: false,
                error: None,
                bit_depth: m.dic.bit_depth.clone(),
            });
        }
    } else if !unlisted.is_empty() {
        warnings.push(format!(
            "discover = false in capture.toml: {} image{} in front/ and side/ not listed in \
             [[frames]] {} not processed: {}",
            unlisted.len(),
            if unlisted.len() == 1 { "" } else { "s" },
            if unlisted.len() == 1 { "is" } else { "are" },
            unlisted
                .iter()
                .map(|&k| rel(dir, &found[k].0))
                .collect::<Vec<_>>()
                .join(", ")
        ));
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
        match crate::io::read_frame(&r.path, depth_of(r.bit_depth.as_deref())) {
            Ok(f) => {
                match crate::image::inspect::frame_stats(&f.image, m.dic.correlate_options().subset)
                    .view
                {
                    crate::image::inspect::ViewGuess::Front => r.view = Some(View::Front),
                    crate::image::inspect::ViewGuess::Side => r.view = Some(View::Side),
                    crate::image::inspect::ViewGuess::Unknown => {
                        r.error = Some(
                            "cannot tell whether this is a front or a side view: put it in front/ \
                         or side/, or give its view in capture.toml"
                                .into(),
                        )
                    }
                }
            }
            Err(e) => r.error = Some(e.to_string()),
        }
    }
    // a view whose frames are all listed keeps the listing's order
    let all_listed = |v: View| {
        raw.iter()
            .filter(|r| r.view.unwrap_or(View::Front) == v)
            .all(|r| r.listed)
    };
    let listed = [all_listed(View::Front), all_listed(View::Side)];
    let mut frames: Vec<(CaptureFrame, Option<usize>, Option<usize>)> = raw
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
                    field_source: r.source,
                    view_source: r.view_source,
                    role: String::new(),
                    role_source: String::new(),
                    error: r.error,
                    still: false,
                    out_of_sequence: false,
                    bit_depth: r.bit_depth,
                },
                r.reference,
                r.still,
            )
        })
        .collect();
    flag_out_of_sequence(&mut frames, listed, &mut warnings);
    // a listing is the frames' order; else the field, then the natural order of the names
    frames.sort_by(|(a, ..), (b, ..)| {
        let by_field = || {
            a.field_mv_per_m
                .unwrap_or(f64::INFINITY)
                .total_cmp(&b.field_mv_per_m.unwrap_or(f64::INFINITY))
                .then_with(|| natural_cmp(&a.file, &b.file))
                .then_with(|| a.file.cmp(&b.file))
        };
        match a.view.cmp(&b.view) {
            Ordering::Equal if listed[a.view as usize] => Ordering::Equal,
            Ordering::Equal => by_field(),
            o => o,
        }
    });
    let mut used = std::collections::HashSet::new();
    for (f, ..) in frames.iter_mut() {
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
        if f.implausible_field() {
            warnings.push(format!(
                "{}: the file name gives {:.4} kV, a nominal field of {:.1} MV/m, above the \
                 {MAX_PLAUSIBLE_FIELD_MV_PER_M} MV/m that these elastomers can hold: left out of \
                 the model fit; give its voltage in capture.toml to confirm it",
                f.file,
                f.voltage_kv.unwrap_or(f64::NAN),
                f.field_mv_per_m.unwrap_or(f64::NAN)
            ));
        }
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
    let named = match reference {
        None => None,
        Some(p) => {
            let want = rel(dir, p);
            let i = fronts
                .iter()
                .copied()
                .find(|&i| frames[i].0.file == want)
                .ok_or_else(|| {
                    Error::Capture(format!(
                        "the reference {} is not a front frame of the capture in {}",
                        p.display(),
                        dir.display()
                    ))
                })?;
            Some(i)
        }
    };
    let at_zero = |f: &CaptureFrame| f.field_mv_per_m == Some(0.0) && f.error.is_none();
    let (reference, reference_source) = if fronts.is_empty() {
        (None, String::new())
    } else if let Some(i) = named {
        (Some(i), "--reference".to_string())
    } else if let Some(&i) = fronts.iter().find(|&&i| frames[i].1.is_some()) {
        let line = frames[i].1.unwrap_or(0);
        (
            Some(i),
            format!("capture.toml line {line} (reference = true)"),
        )
    } else if let Some(&i) = fronts.iter().find(|&&i| at_zero(&frames[i].0)) {
        let s = format!("at 0 V ({})", frames[i].0.field_source);
        (Some(i), s)
    } else if manifest.is_none() {
        // without a manifest, a loaded frame must never become the reference silently
        let considered: Vec<&CaptureFrame> = fronts.iter().map(|&i| &frames[i].0).collect();
        return Err(Error::Capture(no_reference(dir, &considered)));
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
        (
            Some(i),
            "default: the first front frame (none at 0 V)".to_string(),
        )
    };
    // stills: marked, or front frames at 0 V, besides the reference; every frame's role
    for (i, (f, _, still)) in frames.iter_mut().enumerate() {
        f.still = f.view == View::Front
            && Some(i) != reference
            && f.error.is_none()
            && (still.is_some() || f.field_mv_per_m == Some(0.0));
        (f.role, f.role_source) = if Some(i) == reference {
            ("reference".into(), reference_source.clone())
        } else if f.view == View::Side {
            ("side".into(), f.view_source.clone())
        } else if f.still {
            (
                "still".into(),
                match still {
                    Some(l) => format!("capture.toml line {l} (static = true)"),
                    None => format!("at 0 V ({})", f.field_source),
                },
            )
        } else {
            ("loaded".into(), f.view_source.clone())
        };
    }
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
    let mut fe_fields = Vec::new();
    for p in &m.fe.fields {
        fe_fields.push(super::fe_fields::FeField {
            file: p.file.to_string_lossy().to_string(),
            field_mv_per_m: p
                .field_mv_per_m
                .or(p.voltage_kv.map(|v| act.field_of_voltage(v))),
            rows: super::fe_fields::read_field_rows(&dir.join(&p.file))?,
        });
    }
    let fe_curvature = match &m.fe.curvature {
        Some(p) => read_table(&dir.join(p))?,
        None => Vec::new(),
    };
    if m.setup.front_standoff_mm.is_some() && m.scale_px_per_mm.is_none() {
        warnings.push(
            "setup.front_standoff_mm without scale_px_per_mm: the out-of-plane bound needs the \
             dome height in mm and is not computed"
                .into(),
        );
    }
    if m.scale_px_per_mm.is_none() && frames.iter().any(|(f, ..)| f.view == View::Side) {
        warnings.push(
            "no scale: curvatures stay in 1/px and are not compared with the model; give it as \
             scale_px_per_mm = N (px per mm) in capture.toml or with --px-per-mm N"
                .into(),
        );
    }
    // every file the capture reads, for the output folder's rules
    let mut inputs: Vec<PathBuf> = Vec::new();
    if manifest.is_some() {
        inputs.push(dir.join("capture.toml"));
    }
    inputs.extend(frames.iter().map(|(f, ..)| dir.join(&f.file)));
    inputs.extend(mask.iter().cloned());
    inputs.extend(m.fe.profiles.iter().map(|p| dir.join(&p.file)));
    inputs.extend(m.fe.fields.iter().map(|p| dir.join(&p.file)));
    inputs.extend(m.fe.curvature.iter().map(|p| dir.join(p)));
    let fe_files = m.fe.profiles.iter().map(|p| &p.file).chain(&m.fe.curvature);
    for f in fe_files {
        let text = std::fs::read_to_string(dir.join(f)).unwrap_or_default();
        let lines = non_finite_rows(&text);
        if !lines.is_empty() {
            warnings.push(format!(
                "{}: {} row{} with a value that is not a finite number dropped (line{} {})",
                f.display(),
                lines.len(),
                if lines.len() == 1 { "" } else { "s" },
                if lines.len() == 1 { "" } else { "s" },
                lines
                    .iter()
                    .take(5)
                    .map(|l| l.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
                    + if lines.len() > 5 { ", ..." } else { "" }
            ));
        }
    }
    let parameters = super::parameters::parameters(
        &text,
        &m.actuator,
        m.scale_px_per_mm,
        px_per_mm.is_some(),
        m.setup.front_standoff_mm,
    );
    Ok(Capture {
        parameters,
        inputs,
        dir: dir.to_path_buf(),
        manifest: manifest.is_some(),
        scale_px_per_mm: m.scale_px_per_mm,
        setup: m.setup.clone(),
        dic: m.dic.clone(),
        side: m.side.to_spec(m.scale_px_per_mm),
        actuator: m.actuator.clone(),
        stiffener_lines: m.stiffener_lines.clone(),
        probes: m
            .probes
            .iter()
            .filter_map(|p| p.resolve(m.scale_px_per_mm).ok())
            .collect(),
        fe_profiles,
        fe_fields,
        fe_origin_px: m.fe.origin_px.unwrap_or([0.0, 0.0]),
        fe_curvature,
        frames: frames.into_iter().map(|(f, ..)| f).collect(),
        reference,
        warnings,
    })
}
