//! The plain data `report.html` shows ([`ReportData`]): settings, curvatures with the model
//! curve and fit, FE comparisons, per-frame maps, E_yy profiles, the side views' κ(s), the frame
//! table and warnings.
//! Units: fields in MV/m, curvatures in 1/mm, voltages in kV; profile distances in their
//! plot's `unit`.

use crate::compare::Comparison;

/// A measured curvature point: field (MV/m), chord/dome and circle-fit κ (1/mm).
#[derive(Clone, Debug)]
pub struct KappaPoint {
    /// Nominal field Φ0 (MV/m); the voltage (kV) on a capture without a scale
    /// ([`ReportData::kappa_axes`]).
    pub field: f64,
    /// Chord/dome curvature (1/mm; 1/px without a scale).
    pub chord_dome: f64,
    /// Circle-fit curvature (1/mm; NaN when unknown).
    pub circle: f64,
}

/// One side frame's curvature with its σ, against the model and the FE (the report's
/// curvature table).
#[derive(Clone, Debug, PartialEq)]
pub struct KappaRow {
    /// The side frame's file.
    pub file: String,
    /// Nominal field Φ0 (MV/m), when known.
    pub field: Option<f64>,
    /// Chord/dome curvature and its σ (1/mm).
    pub kappa: (f64, f64),
    /// Circle-fit curvature and its σ (1/mm).
    pub circle: (f64, f64),
    /// Chord/dome curvature against the model at the fitted α (σ of the residual).
    pub model: Option<crate::compare::verdict::Difference>,
    /// Chord/dome curvature against the FE at the frame's field.
    pub fe: Option<crate::compare::verdict::Difference>,
    /// Why the σ is unknown or too large, when it is.
    pub note: Option<String>,
}

/// An inline image.
#[derive(Clone, Debug, PartialEq)]
pub struct MapImage {
    /// Caption and alt text.
    pub title: String,
    /// The PNG bytes.
    pub png: Vec<u8>,
}

/// The maps of one front frame, shown two by two: E_yy and the point status, u and v.
#[derive(Clone, Debug)]
pub struct FrameMaps {
    /// The frame, for the heading of its maps.
    pub title: String,
    /// The maps, in order.
    pub panels: Vec<MapPanel>,
}

/// One map with the legend the report draws beside it.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPanel {
    /// The map (a preview without legend, [`crate::render::preview`]) and its caption.
    pub image: MapImage,
    /// Its legend.
    pub legend: MapLegend,
    /// A scale bar under it, when the scale is known.
    pub scale_bar: Option<ScaleBar>,
}

/// The legend of a map.
#[derive(Clone, Debug, PartialEq)]
pub enum MapLegend {
    /// A viridis colour bar from `lo` to `hi` (the quantity's own unit), labelled with the
    /// values times `factor` under the heading `label` (e.g. `E_yy (%)` with factor 100).
    ColourBar {
        /// Low end.
        lo: f64,
        /// High end.
        hi: f64,
        /// Label factor.
        factor: f64,
        /// Heading.
        label: String,
    },
    /// Status swatches: (name, CSS colour, count).
    Statuses(Vec<(String, String, usize)>),
    /// Nothing to show (no value on the map).
    None,
}

/// A scale bar: `mm` long, `share` of the map's width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleBar {
    /// Its length (mm).
    pub mm: f64,
    /// Its length over the map's width.
    pub share: f64,
}

impl ScaleBar {
    /// A bar of a round length (1, 2 or 5 × 10^k mm) near a fifth of a `width_px` wide map at
    /// `px_per_mm`.
    pub fn new(width_px: usize, px_per_mm: f64) -> Option<ScaleBar> {
        if !(px_per_mm > 0.0 && px_per_mm.is_finite()) || width_px == 0 {
            return None;
        }
        let target = width_px as f64 / 5.0 / px_per_mm;
        let p10 = 10f64.powf(target.log10().floor());
        let mm = [5.0, 2.0, 1.0]
            .iter()
            .map(|m| m * p10)
            .find(|&v| v <= target)
            .unwrap_or(p10);
        Some(ScaleBar {
            mm,
            share: mm * px_per_mm / width_px as f64,
        })
    }
}

/// One curve of a profile chart.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileSeries {
    /// Legend text.
    pub name: String,
    /// (distance, E_yy) in the plot's unit.
    pub points: Vec<(f64, f64)>,
    /// FE curves are drawn dashed.
    pub fe: bool,
    /// Half-widths of a shaded band around the curve (2σ of a DIC profile), one per point;
    /// empty for none.
    pub band: Vec<f64>,
    /// A colour of its own (CSS), instead of the palette's.
    pub colour: Option<&'static str>,
}

/// The DIC profiles of one line (one curve per frame) with FE overlays.
#[derive(Clone, Debug)]
pub struct ProfilePlot {
    /// The stiffener line's name.
    pub line: String,
    /// The chart's title.
    pub title: String,
    /// Distance unit: "mm" or "px".
    pub unit: String,
    /// Half-width of the virtual strain gauge (half the strain window's extent plus half the
    /// subset), in `unit`: within it of the line's start the DIC averages across the edge.
    pub vsg_half: f64,
    /// The curves.
    pub series: Vec<ProfileSeries>,
}

/// A row of the frame table.
#[derive(Clone, Debug)]
pub struct FrameRow {
    /// The frame's file.
    pub file: String,
    /// `front` or `side`.
    pub view: String,
    /// Applied voltage (kV).
    pub voltage_kv: Option<f64>,
    /// Nominal field Φ0 (MV/m).
    pub field_mv_per_m: Option<f64>,
    /// Where the voltage or field came from: `manifest`, `file name` or `none`.
    pub voltage_source: String,
    /// ok, reference or failed (failed rows are highlighted).
    pub status: String,
    /// The result in words, or the error.
    pub detail: String,
    /// Grid points per point status ([`crate::field::Status::name`], count) of a front frame;
    /// empty for other frames.
    pub status_counts: Vec<(String, usize)>,
}

/// Everything the report shows.
#[derive(Clone, Debug)]
pub struct ReportData {
    /// Page title and heading.
    pub title: String,
    /// (name, value) rows of the settings table.
    pub settings: Vec<(String, String)>,
    /// The measured curvatures.
    pub measured: Vec<KappaPoint>,
    /// (field MV/m, κ 1/mm) of the model at the fitted α.
    pub model_curve: Vec<(f64, f64)>,
    /// (α, σ_α, width model).
    pub fit: Option<(f64, f64, String)>,
    /// σ of α from the side frames' measurement σ (NaN when unknown).
    pub fit_noise_sigma: f64,
    /// Each side frame's curvature with σ, model and FE differences.
    pub kappa_rows: Vec<KappaRow>,
    /// The default actuator values (`actuator.KEY`) the fit or the nominal fields assumed, not
    /// stated in capture.toml; empty when all were given.
    pub assumed: Vec<String>,
    /// The κ chart's x and y axis labels (field and 1/mm with a scale; voltage and 1/px without).
    pub kappa_axes: (String, String),
    /// FE curvature (field MV/m, κ 1/mm).
    pub fe_curvature: Vec<(f64, f64)>,
    /// DIC-versus-FE rows.
    pub comparisons: Vec<Comparison>,
    /// One sentence per front frame compared map to map with an FE displacement field.
    pub fe_maps: Vec<String>,
    /// The maps of each front frame.
    pub maps: Vec<FrameMaps>,
    /// One chart per stiffener line.
    pub profiles: Vec<ProfilePlot>,
    /// The frame table.
    pub frames: Vec<FrameRow>,
    /// Warnings, listed near the top.
    pub warnings: Vec<String>,
    /// The noise floor of the capture's stills, when it has any.
    pub noise: Option<NoiseTable>,
    /// The measurement specification table: (part, item, value with unit, source) per line
    /// ([`crate::metrology::specification`]).
    pub specification: Vec<[String; 4]>,
    /// The side views: κ(s), segment means, overlays (none without a measured side frame).
    pub side: Option<SideSection>,
    /// The probes against voltage (or frame position): E_yy of a point probe, the gauge strain
    /// of an extensometer; with the x axis's label.
    pub probes: Option<(String, Vec<ProfileSeries>)>,
    /// The front frames' grid values for the interactive maps (none without a readable
    /// `field.csv`).
    pub interactive: Option<super::embedded_data::EmbeddedData>,
}

/// A side frame's overlay thumbnail and the relative path of the full picture.
#[derive(Clone, Debug, PartialEq)]
pub struct SideOverlay {
    /// The thumbnail with its caption.
    pub thumb: MapImage,
    /// Path of the full-size overlay PNG relative to the report.
    pub link: String,
}

/// The side views' section: curvature along the arc of every side frame on one chart, the mean
/// curvature of the stated segments, and the overlays.
#[derive(Clone, Debug, PartialEq)]
pub struct SideSection {
    /// Unit of arc length: "mm" (curvatures in 1/mm) or "px" (1/px).
    pub length_unit: String,
    /// Smoothing length of κ(s), in `length_unit`.
    pub kappa_window: f64,
    /// Stiffener spans from the clamp face, in `length_unit`.
    pub stiffeners: Vec<[f64; 2]>,
    /// One curve per side frame: (s, κ).
    pub profiles: Vec<ProfileSeries>,
    /// The segments' names with their spans (`stiffener 4.5–8.2`, `between 8.2–tip`).
    pub segment_heads: Vec<String>,
    /// Per side frame with segments: file, voltage, then each segment's mean κ, formatted.
    pub segment_rows: Vec<Vec<String>>,
    /// The overlays, in frame order.
    pub overlays: Vec<SideOverlay>,
}

/// The noise floor section: the stills and one row per quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseTable {
    /// The still frames (each correlated against the reference).
    pub stills: Vec<String>,
    /// (quantity, unit, systematic part, random part, predicted σ), formatted.
    pub rows: Vec<[String; 5]>,
    /// The noise map ([`crate::metrology::noise_map`]) over the reference, when drawn.
    pub map: Option<MapPanel>,
}

impl NoiseTable {
    /// The table of a noise floor: u and v in px (and mm with `px_per_mm`), the strains.
    pub fn new(
        stills: Vec<String>,
        f: &crate::metrology::NoiseFloor,
        px_per_mm: Option<f64>,
    ) -> Self {
        let p = &f.pooled;
        let px = |v: f64| format!("{v:.5}");
        let mut rows = vec![
            [
                "u".into(),
                "px".into(),
                px(p.mean_u_px),
                px(p.std_u_px),
                px(p.predicted_sigma_u_px),
            ],
            [
                "v".into(),
                "px".into(),
                px(p.mean_v_px),
                px(p.std_v_px),
                px(p.predicted_sigma_v_px),
            ],
        ];
        if let Some(s) = px_per_mm {
            let mm = |v: f64| format!("{:.6}", v / s);
            rows.push([
                "u".into(),
                "mm".into(),
                mm(p.mean_u_px),
                mm(p.std_u_px),
                mm(p.predicted_sigma_u_px),
            ]);
            rows.push([
                "v".into(),
                "mm".into(),
                mm(p.mean_v_px),
                mm(p.std_v_px),
                mm(p.predicted_sigma_v_px),
            ]);
        }
        let e = |v: f64| format!("{v:.2e}");
        for (name, m, sd, pr) in [
            ("E_xx", p.mean_exx, p.std_exx, p.predicted_sigma_exx),
            ("E_yy", p.mean_eyy, p.std_eyy, p.predicted_sigma_eyy),
            ("E_xy", p.mean_exy, p.std_exy, p.predicted_sigma_exy),
        ] {
            rows.push([name.into(), "1".into(), e(m), e(sd), e(pr)]);
        }
        NoiseTable {
            stills,
            rows,
            map: None,
        }
    }
}
