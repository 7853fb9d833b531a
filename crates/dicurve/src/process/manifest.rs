//! The manifest `capture.toml`: its tables as written, and their checks.
//!
//! Every table is optional and every key has a default (the settings' defaults:
//! [`crate::correlate::CorrelateOptions::DEFAULT`], [`crate::strain::StrainOptions::DEFAULT`],
//! the default [`Actuator`]); unknown keys are errors. [`parse_manifest`] checks the values with
//! the same rules as the library (correlation and strain options, export formats, actuator) and
//! the manifest's own (positive scale, ordered ROI, distinct stiffener lines with distinct
//! finite ends, FE profiles on known lines, one voltage or field per frame, at most one front
//! reference). Errors carry the 1-based line and the dotted key ([`Error::Manifest`]):
//! `dic.subset`, `frames[1].voltage_kv` (the second `[[frames]]`).

use super::view::View;
use crate::error::{Error, Result};
use crate::image::DepthOverride;
use crate::model::Actuator;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// DIC and strain settings (`[dic]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DicSettings {
    /// Subset size (px, odd), or `"auto"`: each point's subset chosen for `max_sigma` (then
    /// the target σ, key also `target_sigma`; see `CorrelateOptions::auto_subset`).
    #[serde(with = "crate::correlate::auto_size_serde")]
    pub subset: Option<usize>,
    /// Grid step (px).
    pub step: usize,
    /// Strain window (grid points across), or `"auto"`: the smallest whose median predicted
    /// strain σ meets `target_strain_noise` ([`crate::strain::window_choice`]).
    #[serde(with = "crate::correlate::auto_size_serde")]
    pub strain_window: Option<usize>,
    /// The strain noise (dimensionless σ of each component, median over the points) an
    /// automatic strain window is chosen for.
    pub target_strain_noise: f64,
    /// Order of the strain fit's polynomial.
    pub strain_order: usize,
    /// Strain measure: green, engineering, log or almansi.
    pub strain_measure: crate::strain::StrainMeasure,
    /// How the reference moves through the front frames: fixed, incremental or auto
    /// ([`crate::correlate::tracking`]).
    pub reference: crate::correlate::tracking::ReferenceMode,
    /// The columns of each front frame's `field.csv` (default: the standard set).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fields: Option<Vec<String>>,
    /// X0, Y0, X1, Y1 (px, X1/Y1 exclusive).
    pub roi: Option<[usize; 4]>,
    /// Mask image relative to the capture folder (brighter than half scale = measured).
    pub mask: Option<PathBuf>,
    /// ROI shapes (`[[dic.shapes]]`), added or cut in order ([`crate::correlate::shapes`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub shapes: Vec<crate::correlate::shapes::ShapeSpec>,
    /// Gaussian pre-filter σ (px, default 0.7), or `"auto"`: chosen from the reference frame
    /// (see `CorrelateOptions::prefilter_sigma`).
    #[serde(
        serialize_with = "crate::correlate::prefilter_serde::serialize",
        deserialize_with = "crate::correlate::prefilter_serde::deserialize"
    )]
    pub prefilter: Option<f64>,
    /// Fixed minimum ZNCC; absent: each match is judged against the noise of the frames.
    pub min_zncc: Option<f64>,
    /// Share of a subset's pixels that must remain when saturated pixels are left out.
    pub min_valid_share: f64,
    /// Largest predicted σ (px) of an ok point: with `subset = "auto"` the target σ each
    /// point's subset is chosen for (`target_sigma` is the same key).
    #[serde(alias = "target_sigma")]
    pub max_sigma: f64,
    /// Largest side (px) a point's subset may grow to (see `CorrelateOptions::max_subset`);
    /// absent: 6 × the subset, at most 81.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_subset: Option<usize>,
    /// Texture threshold ((full scale/px)², see `CorrelateOptions::min_texture`); absent:
    /// derived from the frames' noise.
    pub min_texture: Option<f64>,
    /// Per-frame exports: csv, npy, vtk, png, `all` or `default`; absent: the default set
    /// ([`crate::output::export::Format::DEFAULT`]).
    pub formats: Vec<String>,
    /// The frame the PNG strain maps are drawn over: reference or deformed.
    pub maps_on: crate::output::export::MapsOn,
    /// Bit depth of every frame: `auto` (detected, the default), `N` (as-is) or `Nmsb`
    /// (MSB-aligned); a frame's own `bit_depth` overrides it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bit_depth: Option<String>,
}

impl Default for DicSettings {
    fn default() -> Self {
        let c = crate::correlate::CorrelateOptions::DEFAULT;
        let s = crate::strain::StrainOptions::DEFAULT;
        DicSettings {
            subset: Some(c.subset),
            step: c.step,
            strain_window: Some(s.window),
            target_strain_noise: crate::strain::window_choice::DEFAULT_TARGET_STRAIN_NOISE,
            strain_order: s.order,
            strain_measure: s.measure,
            reference: Default::default(),
            fields: None,
            roi: None,
            mask: None,
            shapes: Vec::new(),
            prefilter: c.prefilter_sigma,
            min_zncc: c.min_zncc,
            min_valid_share: c.min_valid_share,
            max_sigma: c.max_sigma,
            max_subset: c.max_subset,
            min_texture: c.min_texture,
            formats: crate::output::export::Format::DEFAULT
                .iter()
                .map(|f| f.name().to_string())
                .collect(),
            maps_on: Default::default(),
            bit_depth: None,
        }
    }
}

impl DicSettings {
    /// The correlation options of these settings (`roi` included; the options not in `[dic]`
    /// at their defaults).
    pub fn correlate_options(&self) -> crate::correlate::CorrelateOptions {
        let base = crate::correlate::CorrelateOptions::for_subset(self.subset, self.max_sigma);
        crate::correlate::CorrelateOptions {
            step: self.step,
            roi: self.roi.map(|r| crate::correlate::Roi {
                x0: r[0],
                y0: r[1],
                x1: r[2],
                y1: r[3],
            }),
            prefilter_sigma: self.prefilter,
            min_zncc: self.min_zncc,
            min_valid_share: self.min_valid_share,
            max_sigma: self.max_sigma,
            max_subset: self.max_subset,
            min_texture: self.min_texture,
            ..base
        }
    }

    /// The strain options of these settings (with `strain_window = "auto"` the window is the
    /// default until [`crate::strain::window_choice`] chooses it for [`DicSettings::strain_target`]).
    pub fn strain_options(&self) -> crate::strain::StrainOptions {
        crate::strain::StrainOptions {
            window: self
                .strain_window
                .unwrap_or(crate::strain::StrainOptions::DEFAULT.window),
            order: self.strain_order,
            measure: self.strain_measure,
        }
    }

    /// The strain of a field these settings correlated with `opts`
    /// ([`DicSettings::correlate_options`]): with the window given, or chosen for
    /// [`DicSettings::strain_target`]; an automatic subset enters as its median side.
    pub fn strain_of(
        &self,
        field: &crate::field::Field,
        opts: &crate::correlate::CorrelateOptions,
    ) -> Result<crate::strain::StrainField> {
        crate::strain::window_choice::strain_with(
            field,
            &self.strain_options(),
            opts.subset_of(field),
            self.strain_target(),
        )
    }

    /// The target strain noise when the window is chosen for it (`strain_window = "auto"`).
    pub fn strain_target(&self) -> Option<f64> {
        self.strain_window
            .is_none()
            .then_some(self.target_strain_noise)
    }

    /// The checks of `[dic]` (the library's rules for the correlation and strain options, an
    /// ordered ROI, the shapes with the scale `px_per_mm`, the columns, formats and bit depth):
    /// the first failure as (table, key, reason), the table `dic` or `dic.shapes[i]`.
    pub fn check(
        &self,
        px_per_mm: Option<f64>,
    ) -> std::result::Result<(), (String, &'static str, String)> {
        let dic = |key: &'static str, reason: String| Err(("dic".to_string(), key, reason));
        let opts = crate::correlate::CorrelateOptions {
            roi: None,
            ..self.correlate_options()
        };
        if let Err(e) = opts.validate() {
            return dic(dic_key(&e), bare(&e));
        }
        if let Err(e) = self.strain_options().validate() {
            return dic(dic_key(&e), bare(&e));
        }
        if let Err(e) = crate::strain::window_choice::check_target(self.target_strain_noise) {
            return dic(dic_key(&e), bare(&e));
        }
        if let Some(r) = self.roi {
            if r[0] >= r[2] || r[1] >= r[3] {
                return dic(
                    "roi",
                    "expected [x0, y0, x1, y1] with x0 < x1 and y0 < y1".into(),
                );
            }
        }
        if let Err((i, e)) = crate::correlate::shapes::resolve_shapes(&self.shapes, px_per_mm) {
            return Err((format!("dic.shapes[{i}]"), e.key, e.reason));
        }
        if let Some(f) = &self.fields {
            let checked = crate::output::columns::parse_columns(&f.join(","))
                .and_then(|c| crate::output::columns::check_columns(&c, px_per_mm).map(|_| c));
            if let Err(e) = checked {
                return dic("fields", bare(&e));
            }
        }
        if let Err(e) = crate::output::export::Format::parse_list(&self.formats.join(",")) {
            return dic("formats", bare(&e));
        }
        if let Some(Err(e)) = self.bit_depth.as_deref().map(str::parse::<DepthOverride>) {
            return dic("bit_depth", bare(&e));
        }
        Ok(())
    }

    /// Settings from a JSON object with the keys of `[dic]` (absent keys at their defaults,
    /// unknown keys an error), checked as [`DicSettings::check`]: how a program that is not a
    /// manifest (the Python package's keyword arguments) states them. An error is one line,
    /// `KEY: reason`.
    pub fn from_json(value: serde_json::Value, px_per_mm: Option<f64>) -> Result<DicSettings> {
        let d: DicSettings = serde_json::from_value(value).map_err(|e| {
            // serde's message without its position (there is no text to point into)
            let m = e.to_string();
            let m = m.split(" at line ").next().unwrap_or(&m).to_string();
            Error::param(m)
        })?;
        d.check(px_per_mm).map_err(|(table, key, reason)| {
            let table = table
                .strip_prefix("dic")
                .unwrap_or(&table)
                .trim_start_matches('.');
            let at = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            // a reason that names its key already stands alone
            if reason.starts_with(key) {
                Error::param(reason)
            } else {
                Error::param(format!("{at}: {reason}"))
            }
        })?;
        Ok(d)
    }
}

/// A line along which E_yy profiles are taken (`[[stiffener_lines]]`): it starts at the
/// stiffener edge (`from`, distance 0) and runs away from it, normal to the stiffener.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffenerLine {
    /// The line's name (unique).
    pub name: String,
    /// Start point, on the stiffener edge (px).
    pub from: [f64; 2],
    /// End point (px).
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
    /// The field (MV/m) of the FE load case (instead of `voltage_kv`).
    pub field_mv_per_m: Option<f64>,
}

/// An FE displacement field to compare map to map (`[[fe.fields]]`, [`crate::compare::virtual_dic`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeFieldSpec {
    /// CSV or whitespace table of x, y, u, v (mm) per node, four columns or an ABAQUS-style
    /// report with named columns ([`super::fe_fields`]); a regular lattice or scattered nodes.
    pub file: PathBuf,
    /// The voltage (kV) of the FE load case; compared with the front frame at its field.
    pub voltage_kv: Option<f64>,
    /// The field (MV/m) of the FE load case (instead of `voltage_kv`).
    pub field_mv_per_m: Option<f64>,
}

/// FE results (`[fe]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeSpec {
    /// The strain profiles (`[[fe.profiles]]`).
    pub profiles: Vec<FeProfileSpec>,
    /// Displacement fields (`[[fe.fields]]`).
    pub fields: Vec<FeFieldSpec>,
    /// Image pixel (x, y) of the FE fields' origin (default [0, 0]).
    pub origin_px: Option<[f64; 2]>,
    /// Table of field (MV/m) and curvature (1/mm).
    pub curvature: Option<PathBuf>,
}

/// One `[[frames]]` entry as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameEntry {
    /// The image, relative to the capture folder.
    pub file: PathBuf,
    /// Its view (absent: classified by content).
    pub view: Option<View>,
    /// Applied voltage (kV).
    pub voltage_kv: Option<f64>,
    /// Nominal field (MV/m; instead of `voltage_kv`).
    pub field_mv_per_m: Option<f64>,
    /// This front frame is the reference.
    #[serde(default)]
    pub reference: bool,
    /// This front frame is a still of the unloaded specimen (`static = true`): with the
    /// reference it gives the noise floor ([`crate::metrology::noise_floor`]). Front frames at
    /// 0 V other than the reference are stills too.
    #[serde(default, rename = "static")]
    pub still: bool,
    /// Bit depth of this frame (as `[dic] bit_depth`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bit_depth: Option<String>,
    /// Leave this frame out (`skip = true`): a discovered image that is not to be processed.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub skip: bool,
}

/// `[setup]`: what the user states about the hardware.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SetupSpec {
    /// Camera make and model.
    pub camera: Option<String>,
    /// Lens (focal length, aperture).
    pub lens: Option<String>,
    /// Distance from the front camera to the specimen (mm).
    pub front_standoff_mm: Option<f64>,
}

impl SetupSpec {
    /// As the specification table takes it.
    pub fn to_setup(&self) -> crate::metrology::specification::Setup {
        crate::metrology::specification::Setup {
            camera: self.camera.clone(),
            lens: self.lens.clone(),
            front_standoff_mm: self.front_standoff_mm,
        }
    }
}

/// `[side]`: the side views' curvature along the arc, κ(s), and the stiffener segments whose
/// mean curvature is reported. Lengths are arc lengths along the strip, in mm (needs
/// `scale_px_per_mm`) or in px, one or the other.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SideSettings {
    /// Smoothing length of κ(s) (mm).
    pub kappa_window_mm: Option<f64>,
    /// Smoothing length of κ(s) (px).
    pub kappa_window_px: Option<f64>,
    /// Stiffeners as `[start, end]` distances from the clamp face along the strip (mm).
    pub stiffeners_mm: Vec<[f64; 2]>,
    /// Stiffeners as `[start, end]` distances from the clamp face along the strip (px).
    pub stiffeners_px: Vec<[f64; 2]>,
}

/// [`SideSettings`] in px, as the side frames use them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideSpec {
    /// Smoothing length of κ(s) (px).
    pub kappa_window_px: f64,
    /// Stiffener spans along the strip from the clamp face (px).
    pub stiffeners_px: Vec<[f64; 2]>,
}

impl Default for SideSpec {
    fn default() -> Self {
        SideSpec {
            kappa_window_px: crate::curvature::DEFAULT_KAPPA_WINDOW_PX,
            stiffeners_px: Vec::new(),
        }
    }
}

impl SideSettings {
    /// In px with the capture's scale (checked by [`parse_manifest`]: mm values come with a
    /// scale).
    pub fn to_spec(&self, px_per_mm: Option<f64>) -> SideSpec {
        let s = px_per_mm.unwrap_or(f64::NAN);
        SideSpec {
            kappa_window_px: self
                .kappa_window_px
                .or(self.kappa_window_mm.map(|w| w * s))
                .unwrap_or(crate::curvature::DEFAULT_KAPPA_WINDOW_PX),
            stiffeners_px: if self.stiffeners_mm.is_empty() {
                self.stiffeners_px.clone()
            } else {
                self.stiffeners_mm
                    .iter()
                    .map(|[a, b]| [a * s, b * s])
                    .collect()
            },
        }
    }
}

/// A probe as written (`[[probes]]`): a point (`at`) or a virtual extensometer (`from`, `to`),
/// in px or mm (`unit`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSpec {
    /// Its name (unique), for the CSV and the report.
    pub name: String,
    /// A point probe's position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<[f64; 2]>,
    /// An extensometer's first end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<[f64; 2]>,
    /// An extensometer's second end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<[f64; 2]>,
    /// px (default) or mm (needs scale_px_per_mm).
    #[serde(default)]
    pub unit: crate::correlate::shapes::ShapeUnit,
}

impl ProbeSpec {
    /// The probe in px, or (key, reason).
    pub fn resolve(
        &self,
        px_per_mm: Option<f64>,
    ) -> std::result::Result<crate::strain::probes::Probe, (&'static str, String)> {
        use crate::strain::probes::{Probe, ProbeAt};
        let s = match self.unit {
            crate::correlate::shapes::ShapeUnit::Px => 1.0,
            crate::correlate::shapes::ShapeUnit::Mm => {
                px_per_mm.ok_or(("unit", "a probe in mm needs scale_px_per_mm".to_string()))?
            }
        };
        let sc = |p: [f64; 2]| [p[0] * s, p[1] * s];
        let at = match (self.at, self.from, self.to) {
            (Some(p), None, None) => ProbeAt::Point(sc(p)),
            (None, Some(a), Some(b)) => ProbeAt::Extensometer(sc(a), sc(b)),
            (Some(_), _, _) => {
                return Err((
                    "at",
                    "a probe is a point (at) or a gauge (from, to), not both".into(),
                ))
            }
            (None, _, _) => {
                return Err((
                    "from",
                    "a probe needs at = [x, y], or from = [x, y] and to = [x, y]".into(),
                ))
            }
        };
        let p = Probe {
            name: self.name.clone(),
            at,
        };
        p.validate().map_err(|e| {
            let key = if self.at.is_some() { "at" } else { "to" };
            (key, bare(&e))
        })?;
        Ok(p)
    }
}

/// The manifest as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Manifest {
    /// Image scale (px/mm).
    pub scale_px_per_mm: Option<f64>,
    /// `[setup]`: camera, lens and the front camera's stand-off distance, for the measurement
    /// specification table and the out-of-plane bound.
    pub setup: SetupSpec,
    /// `[dic]`.
    pub dic: DicSettings,
    /// `[side]`.
    pub side: SideSettings,
    /// `[actuator]`.
    pub actuator: Actuator,
    /// `[[stiffener_lines]]`.
    pub stiffener_lines: Vec<StiffenerLine>,
    /// `[[probes]]`: points and virtual extensometers read in every front frame.
    pub probes: Vec<ProbeSpec>,
    /// `[fe]`.
    pub fe: FeSpec,
    /// Whether the images in `front/` and `side/` are found besides the `[[frames]]` listed
    /// (absent: yes); `discover = false` processes the listed frames alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discover: Option<bool>,
    /// `[[frames]]`: frames added to the discovered ones, or annotating or overriding them
    /// (voltage, view, reference, static, skip).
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

/// A manifest error at `key` of `table` (its line from [`find_key`]).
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

/// The checks of `[side]`: one unit per quantity, mm only with a scale, positive window,
/// ordered stiffeners.
fn check_side(text: &str, m: &Manifest) -> Result<()> {
    let sd = &m.side;
    if sd.kappa_window_mm.is_some() && sd.kappa_window_px.is_some() {
        return Err(manifest_err(
            text,
            "side",
            "kappa_window_px",
            "give kappa_window_mm or kappa_window_px, not both",
        ));
    }
    if !sd.stiffeners_mm.is_empty() && !sd.stiffeners_px.is_empty() {
        return Err(manifest_err(
            text,
            "side",
            "stiffeners_px",
            "give stiffeners_mm or stiffeners_px, not both",
        ));
    }
    for (key, w) in [
        ("kappa_window_mm", sd.kappa_window_mm),
        ("kappa_window_px", sd.kappa_window_px),
    ] {
        if let Some(w) = w {
            if !(w > 0.0 && w.is_finite()) {
                return Err(manifest_err(
                    text,
                    "side",
                    key,
                    format!("{w}: expected a positive length"),
                ));
            }
        }
    }
    let mm_used = sd.kappa_window_mm.is_some() || !sd.stiffeners_mm.is_empty();
    if mm_used && m.scale_px_per_mm.is_none() {
        let key = if sd.kappa_window_mm.is_some() {
            "kappa_window_mm"
        } else {
            "stiffeners_mm"
        };
        return Err(manifest_err(
            text,
            "side",
            key,
            "lengths in mm need scale_px_per_mm (or give them in px)",
        ));
    }
    for (key, list) in [
        ("stiffeners_mm", &sd.stiffeners_mm),
        ("stiffeners_px", &sd.stiffeners_px),
    ] {
        if let Err(e) = crate::curvature::check_stiffeners(list) {
            return Err(manifest_err(text, "side", key, bare(&e)));
        }
    }
    Ok(())
}

/// Parses and checks a manifest's text.
pub fn parse_manifest(text: &str) -> Result<Manifest> {
    parse_manifest_scaled(text, None)
}

/// [`parse_manifest`] with `scale_px_per_mm` replaced by `px_per_mm` when given (`--px-per-mm`),
/// so that lengths in mm are checked against the scale in use.
pub fn parse_manifest_scaled(text: &str, px_per_mm: Option<f64>) -> Result<Manifest> {
    let mut m: Manifest = toml::from_str(text).map_err(|e| {
        let (line, key) = match e.span() {
            Some(s) => locate(text, s.start),
            None => (0, String::new()),
        };
        Error::Manifest {
            line,
            key,
            // one line: the parser's message may hold several
            reason: e
                .message()
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect::<Vec<_>>()
                .join(": "),
        }
    })?;
    if px_per_mm.is_some() {
        m.scale_px_per_mm = px_per_mm;
    }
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
    if let Some(z) = m.setup.front_standoff_mm {
        if !(z > 0.0 && z.is_finite()) {
            return Err(manifest_err(
                text,
                "setup",
                "front_standoff_mm",
                format!("{z}: expected a positive distance in mm"),
            ));
        }
    }
    check_side(text, &m)?;
    if let Err((table, key, reason)) = m.dic.check(m.scale_px_per_mm) {
        return Err(manifest_err(text, &table, key, reason));
    }
    for (i, f) in m.frames.iter().enumerate() {
        if let Some(Err(e)) = f.bit_depth.as_deref().map(str::parse::<DepthOverride>) {
            return Err(manifest_err(
                text,
                &format!("frames[{i}]"),
                "bit_depth",
                bare(&e),
            ));
        }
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
    let mut probe_names = std::collections::HashSet::new();
    for (i, p) in m.probes.iter().enumerate() {
        let table = format!("probes[{i}]");
        if let Err((key, reason)) = p.resolve(m.scale_px_per_mm) {
            return Err(manifest_err(text, &table, key, reason));
        }
        if !probe_names.insert(p.name.clone()) {
            return Err(manifest_err(
                text,
                &table,
                "name",
                format!("probe '{}' is named twice", p.name),
            ));
        }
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
        if f.skip && (f.reference || f.still) {
            return Err(manifest_err(
                text,
                &t,
                "skip",
                "a skipped frame cannot be the reference or a still",
            ));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    #[test]
    fn a_broken_header_is_a_one_line_error() {
        for text in ["[actuator\ncells = 3\n", "[[frames]\nfile = \"a.tif\"\n"] {
            let e = parse_manifest(text).unwrap_err().to_string();
            assert_eq!(e.lines().count(), 1, "{e}");
            assert!(
                e.starts_with("capture.toml line 1")
                    && e.contains("invalid table header: expected"),
                "{e}"
            );
        }
    }

    #[test]
    fn manifest_errors_name_line_and_key() {
        let e = parse_manifest("[setup]\ncamera = \"x\"\nfront_standoff_mm = -3\n").unwrap_err();
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("setup.front_standoff_mm"),
            "{e}"
        );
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
