//! The JSON sidecars that say how a result was made.
//!
//! `field.json` sits beside the exports of one correlated frame pair. `dicurve correlate`
//! writes it, and so does `process` for every front frame: the same keys, from the same
//! function ([`field_json`]). Only what a capture alone knows differs between the two: the file
//! names (as given on the command line, or relative to the capture folder) and the timings.
//! Keys:
//!
//! | key | content |
//! |---|---|
//! | `reference`, `deformed` | `file`, `frame` (container, bit depth and how it was found), `stats` ([`crate::image::inspect::FrameStats`], texture judged on subsets of the correlation's size) |
//! | `mask` | the mask file, or null |
//! | `settings` | the [`CorrelateOptions`] used |
//! | `frames` | the frames' estimated noise, the derived texture threshold, the excluded share ([`crate::correlate::FrameFacts`]) |
//! | `grid`, `points`, `valid`, `status_counts` | the grid and how many points ended in each status |
//! | `strain` | window, order, method, VSG (px, and mm with a scale), strain status counts ([`strain_json`]) |
//! | `uncertainty` | medians of the predicted σ ([`UncertaintySummary`]) |
//! | `subsets` | `subset_px` and `largest_px` (the settings' subset and the largest it may grow to), `grown` (ok points measured with a larger subset), `median_px`, `max_px` (of the ok points' sides) |
//! | `formats`, `solver`, `timings` | the exports written, solver statistics, seconds per stage (`process` leaves the seconds out: they are in the frame's `timings.json`) |
//! | `units` | the unit of every quantity above |
//!
//! `strain.json` is the sidecar of `dicurve strain` (a strain recomputed from a `field.csv`).

use crate::correlate::{CorrelateOptions, Correlation};
use crate::field::Field;
use crate::image::inspect::{frame_stats_with_noise, FrameStats};
use crate::image::noise::NoiseEstimate;
use crate::image::Frame;
use crate::output::export::Format;
use crate::output::status_counts::status_counts_json;
use crate::strain::{StrainField, UncertaintySummary};
use serde::Serialize;
use serde_json::{json, Value};

/// One input frame of a correlation: how the user named it, and what was read.
pub struct Source<'a> {
    /// The file as the user gave it (command line) or relative to the capture folder.
    pub file: String,
    /// The decoded frame.
    pub frame: &'a Frame,
    /// Its statistics with texture judged on subsets of the correlation's size, when the
    /// caller has them already (a reference shared by many frames); computed otherwise.
    pub stats: Option<FrameStats>,
}

impl<'a> Source<'a> {
    /// A frame named `file`, its statistics to be computed.
    pub fn new(file: impl Into<String>, frame: &'a Frame) -> Self {
        Source {
            file: file.into(),
            frame,
            stats: None,
        }
    }

    /// The frame's statistics for subsets of `subset` px: the given ones, or computed.
    fn stats(&self, subset: usize, noise: NoiseEstimate) -> FrameStats {
        self.stats
            .clone()
            .unwrap_or_else(|| frame_stats_with_noise(&self.frame.image, subset, noise))
    }
}

/// Everything `field.json` describes: the inputs, the settings and the results of one pair.
pub struct FieldRun<'a> {
    /// The reference frame.
    pub reference: Source<'a>,
    /// The deformed frame.
    pub deformed: Source<'a>,
    /// The mask file, if one was used.
    pub mask: Option<String>,
    /// The correlation settings.
    pub settings: &'a CorrelateOptions,
    /// The correlation's result.
    pub correlation: &'a Correlation,
    /// The strain computed from it.
    pub strain: &'a StrainField,
    /// Image scale (px per mm), if known.
    pub px_per_mm: Option<f64>,
    /// The exports written beside the sidecar.
    pub formats: &'a [Format],
    /// The columns of `field.csv`; `None` = the standard set
    /// ([`crate::output::columns::FieldColumn::DEFAULT`]).
    pub columns: Option<&'a [crate::output::columns::FieldColumn]>,
    /// Which frame the PNG strain maps are drawn over.
    pub maps_on: crate::output::export::MapsOn,
    /// The hardware as a capture states it (`process`); `None` for `correlate`, whose
    /// specification table then says "not given".
    pub setup: Option<&'a crate::metrology::specification::Setup>,
}

/// Wall-clock seconds of the stages around the correlation (which times itself).
#[derive(Clone, Copy, Debug, Default)]
pub struct RunTimes {
    /// Reading and decoding the frames (and the mask).
    pub load_s: f64,
    /// The strain fit.
    pub strain_s: f64,
    /// Writing the exports.
    pub write_s: f64,
}

/// The `strain` part of the sidecars: window, order, method, VSG, scale and status counts.
pub(crate) fn strain_json(s: &StrainField, px_per_mm: Option<f64>) -> Value {
    json!({
        "window": s.window, "order": s.order,
        "method": "least-squares polynomial over window x window grid points, derivative at the centre",
        "measure": s.measure.name(),
        "vsg_px": s.vsg_px, "vsg_mm": px_per_mm.map(|p| s.vsg_px / p), "px_per_mm": px_per_mm,
        "status_counts": status_counts_json(&s.status_counts()),
        "window_choice": s.window_choice,
    })
}

/// The subset sides of a field's ok points (`field.json`'s `subsets`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SubsetSummary {
    /// The settings' subset side (px).
    pub subset_px: usize,
    /// The largest side a subset may grow to (px, [`CorrelateOptions::largest_subset`]).
    pub largest_px: usize,
    /// Ok points measured with a subset larger than `subset_px`.
    pub grown: usize,
    /// Median and largest side of the ok points' subsets (px); `None` without an ok point of
    /// known side.
    pub median_px: Option<u16>,
    /// See `median_px`.
    pub max_px: Option<u16>,
}

impl SubsetSummary {
    /// The summary of `field`'s ok points under `settings`.
    pub fn of(field: &Field, settings: &CorrelateOptions) -> Self {
        let sides = field.subset_sides();
        SubsetSummary {
            subset_px: settings.subset,
            largest_px: settings.largest_subset(),
            grown: sides
                .iter()
                .filter(|&&s| usize::from(s) > settings.subset)
                .count(),
            median_px: sides.get(sides.len() / 2).copied(),
            max_px: sides.last().copied(),
        }
    }
}

/// The content of `noise.json` (`dicurve noise`): the still frames (the first is the
/// reference), the settings, the scale, and the noise floor per pair and pooled
/// ([`crate::metrology::noise_floor`]), with the pooled displacements also in mm when the scale
/// is known.
pub fn noise_json(
    frames: &[String],
    settings: &CorrelateOptions,
    strain: &crate::strain::StrainOptions,
    px_per_mm: Option<f64>,
    floor: &crate::metrology::NoiseFloor,
) -> Value {
    json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "frames": frames,
        "settings": settings,
        "strain": { "window": strain.window, "order": strain.order },
        "px_per_mm": px_per_mm,
        "units": { "displacements": "px (and mm in pooled_mm)", "strain": "dimensionless Green-Lagrange (tensor shear)",
                   "mean": "systematic part: mean over the ok points", "std": "random part: standard deviation about the mean",
                   "predicted": "root mean square of the points' predicted sigma" },
        "noise_floor": noise_floor_json(floor, px_per_mm),
    })
}

/// The content of `resolution.json` (`dicurve resolution`): the frames, the star, the settings
/// (with the centre-line ROI), the uniform-subset theory (displacement stars), and ℓ10 %, n and
/// MEI.
pub fn resolution_json(
    frames: [&str; 2],
    star: &crate::synth::Deformation,
    m: &crate::metrology::StarMeasurement,
    strain: &crate::strain::StrainOptions,
) -> Value {
    let r = &m.resolution;
    let theory = (r.quantity == crate::metrology::resolution::Quantity::Displacement)
        .then(|| crate::metrology::uniform_subset_l10(m.options.subset, m.options.shape_order));
    json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "frames": frames,
        "star": star,
        "settings": m.options,
        "strain": { "window": strain.window, "order": strain.order },
        "resolution": r,
        "uniform_subset_theory_l10_px": theory,
        "solver": m.correlation.stats,
        "units": { "l10_px": "px", "noise": if r.quantity == crate::metrology::resolution::Quantity::Displacement { "px" } else { "strain" },
                   "mei": if r.quantity == crate::metrology::resolution::Quantity::Displacement { "px^2 (noise px x l10 px)" } else { "px (noise x l10 px)" } },
    })
}

/// A noise floor as JSON: `pairs`, `pooled` ([`crate::metrology::NoiseStats`]) and, with a
/// scale, `pooled_mm` (the pooled displacement figures in mm); `noise.json` and `process`'s
/// `summary.json` share it.
pub(crate) fn noise_floor_json(
    floor: &crate::metrology::NoiseFloor,
    px_per_mm: Option<f64>,
) -> Value {
    let p = &floor.pooled;
    json!({
        "pairs": floor.pairs,
        "pooled": p,
        "warnings": floor.warnings,
        "pooled_mm": px_per_mm.map(|s| json!({
            "mean_u_mm": p.mean_u_px / s, "mean_v_mm": p.mean_v_px / s,
            "std_u_mm": p.std_u_px / s, "std_v_mm": p.std_v_px / s,
            "predicted_sigma_u_mm": p.predicted_sigma_u_px / s, "predicted_sigma_v_mm": p.predicted_sigma_v_px / s,
        })),
    })
}

/// The content of `strain.json`: the strain recomputed from the field file `field_file`.
pub(crate) fn strain_sidecar(
    field_file: &str,
    field: &Field,
    strain: &StrainField,
    subset: usize,
    px_per_mm: Option<f64>,
    formats: &[Format],
) -> Value {
    json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "field": field_file,
        "grid": field.grid,
        "subset_px": subset,
        "strain": strain_json(strain, px_per_mm),
        "uncertainty": UncertaintySummary::of(field, strain),
        "formats": formats,
    })
}

/// One input frame: its file, what was read, and its statistics.
fn source_json(s: &Source, stats: FrameStats) -> Value {
    json!({ "file": s.file, "frame": s.frame.info, "stats": stats })
}

/// The content of `field.json` for one correlated pair (keys in the module docs). Without
/// `times` the sidecar leaves out every timing (the `timings` object and the solver's CPU
/// seconds), so that the same work gives the same bytes on every run: `process` keeps its
/// timings in each frame's `timings.json` instead.
pub fn field_json(run: &FieldRun, times: Option<&RunTimes>) -> Value {
    field_json_with(run, times, source_stats(run))
}

/// The statistics of the run's two frames (computed side by side where the sources do not
/// carry them), texture judged on subsets of the correlation's size.
pub fn source_stats(run: &FieldRun) -> (FrameStats, FrameStats) {
    // (the correlation estimated both frames' noise already)
    let (subset, f) = (run.settings.subset, &run.correlation.frames);
    rayon::join(
        || run.reference.stats(subset, f.noise_reference),
        || run.deformed.stats(subset, f.noise_deformed),
    )
}

/// The specification table of one correlation ([`crate::metrology::specification`]) with what
/// is known there: the frames, the settings, the scale, the points' predicted σ and, from
/// `process`, the capture's `[setup]`.
fn field_specification(
    run: &FieldRun,
    reference_noise: f64,
) -> Vec<crate::metrology::specification::Entry> {
    use crate::metrology::specification::{specification, Setup, SpecInputs};
    let none = Setup::default();
    let frame = run.reference.frame;
    let strain = crate::strain::StrainOptions {
        window: run.strain.window,
        order: run.strain.order,
        measure: run.strain.measure,
    };
    let predicted = UncertaintySummary::of(&run.correlation.field, run.strain);
    let speckle = crate::image::speckle_size::speckle_size(&frame.image, reference_noise);
    specification(&SpecInputs {
        setup: run.setup.unwrap_or(&none),
        setup_source: if run.setup.is_some() {
            "capture.toml [setup]"
        } else {
            "correlate takes no capture.toml: [setup]"
        },
        scale: run.px_per_mm.map(|s| {
            (
                s,
                if run.setup.is_some() {
                    "capture.toml scale_px_per_mm"
                } else {
                    "--px-per-mm"
                },
            )
        }),
        frame_size: (frame.image.width(), frame.image.height()),
        bit_depth: Some((
            frame.info.bit_depth,
            format!(
                "reference frame ({})",
                format!("{:?}", frame.info.depth_source).to_lowercase()
            ),
        )),
        image_noise: Some(reference_noise),
        speckle_px: speckle.map(|s| s.mean_px),
        correlate: run.settings,
        strain: &strain,
        reference_mode: (
            crate::correlate::tracking::ReferenceMode::Fixed,
            "correlate: one pair",
        ),
        vsg_px: run.strain.vsg_px,
        floor: None,
        predicted: predicted
            .median_sigma_u_px
            .is_finite()
            .then_some(&predicted),
        resolution: None,
        prefilter: Some(run.correlation.frames.prefilter),
        measured_subset: run
            .settings
            .auto_subset
            .then(|| run.settings.subset_of(&run.correlation.field)),
        window_choice: run.strain.window_choice.as_ref(),
    })
}

/// [`field_json`] with the frames' statistics given ([`source_stats`]).
pub fn field_json_with(
    run: &FieldRun,
    times: Option<&RunTimes>,
    stats: (FrameStats, FrameStats),
) -> Value {
    with_times(run, field_json_untimed(run, stats), times)
}

/// [`field_json_with`] before its timings are known: what takes the time (the frames'
/// statistics, the specification table) is made here, side by side with the exports, and
/// [`with_times`] adds the seconds of the writing once the exports are written.
pub(crate) fn field_json_untimed(
    run: &FieldRun,
    (ref_stats, def_stats): (FrameStats, FrameStats),
) -> Value {
    let c = run.correlation;
    let n = c.field.points.len();
    let reference_noise = ref_stats.noise.sigma;
    json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "reference": source_json(&run.reference, ref_stats),
        "deformed": source_json(&run.deformed, def_stats),
        "mask": run.mask,
        "settings": run.settings,
        "frames": c.frames,
        "grid": c.field.grid,
        "units": { "positions": "px (reference frame)", "displacements": "px", "strain": "dimensionless Green-Lagrange (tensor shear)", "times": "s",
                   "uncertainty": "predicted standard deviations from the frames' estimated noise: sigma_u, sigma_v in px; strain sigmas dimensionless, with the noise of overlapping subsets correlated by their overlap",
                   "frames": "noise sigma as a fraction of full scale; min_texture in (full scale/px)^2; excluded_share of the reference's pixels; prefilter_match: the deformed frame's pre-filter matched through the warp (gradient F = [1+u_x, u_y, v_x, 1+v_y], covariance_px2 = [xx, xy, yy] in px^2), null when it was filtered as the reference; residual_noise: the median ratio of the noise the converged residuals show to the estimated noise and the factor it put on the noise variance of sigma_u, sigma_v (below 0.75)" },
        "points": n,
        "valid": c.field.valid_count(),
        "status_counts": status_counts_json(&c.field.status_counts()),
        "strain": strain_json(run.strain, run.px_per_mm),
        "uncertainty": UncertaintySummary::of(&c.field, run.strain),
        "subsets": SubsetSummary::of(&c.field, run.settings),
        "formats": run.formats,
        "maps_on": run.maps_on,
        "fields": run.columns.map(|c| c.iter().map(|k| k.name()).collect::<Vec<_>>()),
        "solver": c.stats,
        "specification": field_specification(run, reference_noise),
    })
}

/// A [`field_json_untimed`] value completed: with `times`, the `timings` (load, correlation,
/// strain, writing, points per second, threads); without, the solver's seconds left out.
pub(crate) fn with_times(run: &FieldRun, mut v: Value, times: Option<&RunTimes>) -> Value {
    let c = run.correlation;
    let n = c.field.points.len();
    match times {
        Some(t) => {
            v["timings"] = json!({ "load_s": t.load_s, "correlation": c.timings, "strain_s": t.strain_s, "write_s": t.write_s,
                                   "points_per_s": n as f64 / c.timings.total_s.max(1e-12),
                                   "threads": rayon::current_num_threads() });
        }
        None => {
            if let Some(solver) = v["solver"].as_object_mut() {
                solver.retain(|k, _| !k.ends_with("_s"));
            }
        }
    }
    v
}
