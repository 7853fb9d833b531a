//! The measurement specification table in the layout of the iDICs Good Practices Guide (2018):
//! a **hardware** part (camera, lens, image size and depth, scale, field of view, stand-off
//! distance, pattern feature size, image noise) and an **analysis** part (software, image
//! filtering, subset, step, shape function, reference (fixed or updated), matching criterion,
//! interpolant, strain window and formulation, virtual strain gauge, displacement and strain
//! noise floor, spatial resolution).
//!
//! Every entry is a value with its unit, or "not given", and says where it came from: the
//! manifest, the command line, the frames (measured), the settings, still frames, a star
//! measurement or a theory. Derived lengths in mm need a scale: `x_mm = x_px / (px/mm)`; the
//! field of view is the frame size over the scale.

use super::noise_floor::NoiseStats;
use super::resolution::{Bound, Resolution};
use super::uniform_subset::uniform_subset_l10;
use crate::correlate::tracking::ReferenceMode;
use crate::correlate::CorrelateOptions;
use crate::image::interp::Kernel;
use crate::strain::{StrainOptions, UncertaintySummary};
use serde::Serialize;
use serde_json::{json, Value};

/// What the table says where nothing is known.
pub(crate) const NOT_GIVEN: &str = "not given";

/// Which part of the table an entry belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    /// Camera, optics, pattern and images.
    Hardware,
    /// Software and settings, noise floor and resolution.
    Analysis,
}

/// One line of the table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// Hardware or analysis.
    pub part: Part,
    /// What the line states ("subset", "stand-off distance", ...).
    pub item: &'static str,
    /// A number, a text, or [`NOT_GIVEN`].
    pub value: Value,
    /// The unit of a number (`None` for texts).
    pub unit: Option<&'static str>,
    /// Where the value came from (or how to give it).
    pub source: String,
}

impl Entry {
    /// The value and unit as one text (numbers with 4 significant digits, trailing zeros dropped;
    /// below 1e-3 or from 1e5 in exponent form).
    pub fn value_text(&self) -> String {
        match (&self.value, self.unit) {
            (Value::Number(n), u) => {
                let t = crate::output::number::sig4(n.as_f64().unwrap_or(f64::NAN));
                match u {
                    Some(u) => format!("{t} {u}"),
                    None => t,
                }
            }
            (Value::String(s), _) => s.clone(),
            (v, _) => v.to_string(),
        }
    }
}

/// The hardware facts a user states (`capture.toml` `[setup]`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Setup {
    /// Camera make and model.
    pub camera: Option<String>,
    /// Lens (focal length, aperture).
    pub lens: Option<String>,
    /// Distance from the front camera to the specimen (mm).
    pub front_standoff_mm: Option<f64>,
}

/// A noise floor as the table reports it: the pooled figures and how many stills.
#[derive(Clone, Copy, Debug)]
pub struct FloorFacts<'a> {
    /// The pooled figures.
    pub pooled: &'a NoiseStats,
    /// Still frames besides the first.
    pub pairs: usize,
}

/// Everything the table is made from.
#[derive(Clone, Debug)]
pub struct SpecInputs<'a> {
    /// What the user stated about the hardware.
    pub setup: &'a Setup,
    /// Where `setup` came from ("capture.toml [setup]"), or why there is none.
    pub setup_source: &'a str,
    /// Image scale (px/mm) and where it came from.
    pub scale: Option<(f64, &'a str)>,
    /// Frame size (px).
    pub frame_size: (usize, usize),
    /// Bit depth of the frames and how it was found.
    pub bit_depth: Option<(u8, String)>,
    /// The reference frame's noise σ (fraction of full scale).
    pub image_noise: Option<f64>,
    /// The reference frame's mean speckle size (px).
    pub speckle_px: Option<f64>,
    /// The correlation settings.
    pub correlate: &'a CorrelateOptions,
    /// The strain settings.
    pub strain: &'a StrainOptions,
    /// How the reference moves through a sequence, and where that was set.
    pub reference_mode: (ReferenceMode, &'a str),
    /// Virtual strain gauge (px).
    pub vsg_px: f64,
    /// The noise floor from stills, when measured.
    pub floor: Option<FloorFacts<'a>>,
    /// The points' predicted σ (medians), when known.
    pub predicted: Option<&'a UncertaintySummary>,
    /// A star measurement of these settings, when made.
    pub resolution: Option<&'a Resolution>,
    /// The pre-filter the correlation used and its predicted errors, when correlated.
    pub prefilter: Option<crate::correlate::prefilter_choice::PrefilterFacts>,
    /// The median subset side of the ok points (px), when the subset was chosen per point
    /// ([`CorrelateOptions::auto_subset`]) and correlated.
    pub measured_subset: Option<usize>,
    /// How the strain window was chosen for a target noise, when it was (`strain` then holds
    /// the chosen window).
    pub window_choice: Option<&'a crate::strain::window_choice::WindowChoice>,
}

/// The pre-filter as the table states it: the σ used (or asked for) and, when known, the
/// displacement errors predicted with it.
fn prefilter_text(
    c: &CorrelateOptions,
    facts: Option<&crate::correlate::prefilter_choice::PrefilterFacts>,
) -> String {
    let sigma = facts.map(|f| f.sigma_px).or(c.prefilter_sigma);
    let mut t = match sigma {
        None => "Gaussian, σ chosen from the reference frame".to_string(),
        Some(s) if s > 0.0 => format!("Gaussian, σ = {s} px"),
        Some(_) => "none".to_string(),
    };
    if let Some(p) = facts.and_then(|f| f.predicted) {
        t += &format!(
            " (predicted error {:.4} px: bias {:.4}, random {:.4})",
            p.total_px, p.bias_px, p.random_px
        );
    }
    t
}

fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        json!(NOT_GIVEN)
    }
}

/// The specification table (module docs).
pub fn specification(s: &SpecInputs) -> Vec<Entry> {
    use Part::{Analysis, Hardware};
    let mut t = Vec::new();
    let mut add = |part, item, value: Value, unit, source: String| {
        let given = value != json!(NOT_GIVEN);
        t.push(Entry {
            part,
            item,
            value,
            unit: if given { unit } else { None },
            source,
        })
    };
    let text = |v: &Option<String>| v.as_deref().map_or(json!(NOT_GIVEN), |s| json!(s));
    add(
        Hardware,
        "camera",
        text(&s.setup.camera),
        None,
        format!("{} camera", s.setup_source),
    );
    add(
        Hardware,
        "lens",
        text(&s.setup.lens),
        None,
        format!("{} lens", s.setup_source),
    );
    let (w, h) = s.frame_size;
    add(
        Hardware,
        "image size",
        json!(format!("{w} x {h} px")),
        None,
        "frames".into(),
    );
    match &s.bit_depth {
        Some((b, how)) => add(Hardware, "bit depth", json!(b), Some("bit"), how.clone()),
        None => add(
            Hardware,
            "bit depth",
            json!(NOT_GIVEN),
            None,
            "frames".into(),
        ),
    }
    let mm = |px: f64| s.scale.map(|(k, _)| px / k);
    match s.scale {
        Some((k, src)) => {
            add(Hardware, "scale", json!(k), Some("px/mm"), src.into());
            add(
                Hardware,
                "field of view",
                json!(format!("{:.2} x {:.2} mm", w as f64 / k, h as f64 / k)),
                None,
                "image size / scale".into(),
            );
        }
        None => {
            add(
                Hardware,
                "scale",
                json!(NOT_GIVEN),
                None,
                "scale_px_per_mm (capture.toml) or --px-per-mm".into(),
            );
            add(
                Hardware,
                "field of view",
                json!(NOT_GIVEN),
                None,
                "needs a scale".into(),
            );
        }
    }
    add(
        Hardware,
        "stand-off distance (front camera)",
        s.setup.front_standoff_mm.map_or(json!(NOT_GIVEN), num),
        Some("mm"),
        format!("{} front_standoff_mm", s.setup_source),
    );
    let speckle_src = "reference frame: autocorrelation FWHM / √2".to_string();
    add(
        Hardware,
        "pattern feature size",
        s.speckle_px.map_or(json!(NOT_GIVEN), num),
        Some("px"),
        speckle_src.clone(),
    );
    if let Some(v) = s.speckle_px.and_then(mm) {
        add(
            Hardware,
            "pattern feature size (mm)",
            num(v),
            Some("mm"),
            speckle_src,
        );
    }
    add(
        Hardware,
        "image noise",
        s.image_noise.map_or(json!(NOT_GIVEN), |n| num(100.0 * n)),
        Some("% of full scale"),
        "reference frame: σ from its fourth differences".into(),
    );

    let c = s.correlate;
    let settings = "settings".to_string();
    add(
        Analysis,
        "software",
        json!(format!("dicurve {}", env!("CARGO_PKG_VERSION"))),
        None,
        "build".into(),
    );
    add(
        Analysis,
        "image filtering",
        json!(prefilter_text(c, s.prefilter.as_ref())),
        None,
        match s.prefilter.map(|p| p.source) {
            Some(crate::correlate::prefilter_choice::PrefilterSource::Auto) => {
                "chosen from the reference frame (least predicted error)".into()
            }
            _ => settings.clone(),
        },
    );
    if c.auto_subset {
        add(
            Analysis,
            "subset",
            json!(match s.measured_subset {
                Some(m) => format!(
                    "chosen per point for σ ≤ {} px: median {m} px (from {} px)",
                    c.max_sigma, c.subset
                ),
                None => format!(
                    "chosen per point for σ ≤ {} px (from {} px)",
                    c.max_sigma, c.subset
                ),
            }),
            None,
            "settings (subset = auto): the smallest subset whose Gauss–Newton matrix predicts \
             the target σ at the frames' noise; each point's side in field.csv (subset_px)"
                .into(),
        );
    } else {
        add(
            Analysis,
            "subset",
            json!(c.subset),
            Some("px"),
            settings.clone(),
        );
    }
    add(
        Analysis,
        "largest grown subset",
        json!(c.largest_subset()),
        Some("px"),
        "settings (max_subset): where the texture is too thin".into(),
    );
    add(
        Analysis,
        "step",
        json!(c.step),
        Some("px"),
        settings.clone(),
    );
    add(
        Analysis,
        "shape function",
        json!(match c.shape_order {
            1 => "first order (affine)",
            2 => "second order (quadratic)",
            3 => "third order (cubic)",
            _ => "fourth order (quartic)",
        }),
        None,
        settings.clone(),
    );
    add(
        Analysis,
        "reference",
        json!(match s.reference_mode.0 {
            ReferenceMode::Fixed => "fixed: every deformed frame against the reference",
            ReferenceMode::Incremental =>
                "incremental: each frame against the one before, accumulated at the reference's \
                 grid points (Lagrangian)",
            ReferenceMode::Auto =>
                "auto: against the reference until the correlation degrades, then against the \
                 last good frame, accumulated at the reference's grid points (Lagrangian)",
        }),
        None,
        s.reference_mode.1.to_string(),
    );
    add(
        Analysis,
        "matching criterion",
        json!("ZNSSD (zero-normalised sum of squared differences), IC-GN"),
        None,
        "method".into(),
    );
    add(
        Analysis,
        "interpolant",
        json!(match c.kernel {
            Kernel::CubicBSpline => "bicubic B-spline",
            Kernel::QuinticBSpline => "biquintic B-spline",
            Kernel::Bilinear => "bilinear",
        }),
        None,
        settings.clone(),
    );
    let window = format!(
        "{0} x {0} points ({1} px)",
        s.strain.window,
        (s.strain.window - 1) * c.step + 1
    );
    match s.window_choice {
        Some(w) => add(
            Analysis,
            "strain window",
            json!(format!(
                "{window}, chosen for a strain noise of {}{}",
                w.target,
                if w.met {
                    String::new()
                } else {
                    " (not met by the largest, 15 x 15)".into()
                }
            )),
            None,
            "settings (strain_window = auto): the smallest window whose median predicted \
             strain σ meets the target"
                .into(),
        ),
        None => add(
            Analysis,
            "strain window",
            json!(window),
            None,
            settings.clone(),
        ),
    }
    add(
        Analysis,
        "strain formulation",
        json!(format!(
            "Green–Lagrange, from a polynomial of order {} fitted over the window",
            s.strain.order
        )),
        None,
        settings.clone(),
    );
    add(
        Analysis,
        "virtual strain gauge",
        num(s.vsg_px),
        Some("px"),
        "strain window span + subset".into(),
    );
    let (u_noise, strain_noise, noise_src) = match (s.floor, s.predicted) {
        (Some(f), _) => (
            (f.pooled.std_u_px.powi(2) + f.pooled.std_v_px.powi(2)).sqrt() / 2f64.sqrt(),
            ((f.pooled.std_exx.powi(2) + f.pooled.std_eyy.powi(2) + f.pooled.std_exy.powi(2))
                / 3.0)
                .sqrt(),
            format!(
                "measured: std over {} still pair{} (RMS of u, v and of the three strains)",
                f.pairs,
                if f.pairs == 1 { "" } else { "s" }
            ),
        ),
        (None, Some(p)) => (
            (p.median_sigma_u_px.powi(2) + p.median_sigma_v_px.powi(2)).sqrt() / 2f64.sqrt(),
            ((p.median_sigma_exx.powi(2)
                + p.median_sigma_eyy.powi(2)
                + p.median_sigma_exy.powi(2))
                / 3.0)
                .sqrt(),
            "predicted from the frames' noise (median point σ; no stills: see dicurve noise)"
                .into(),
        ),
        (None, None) => (
            f64::NAN,
            f64::NAN,
            "no stills (dicurve noise, or static = true frames)".into(),
        ),
    };
    add(
        Analysis,
        "displacement noise floor",
        num(u_noise),
        Some("px"),
        noise_src.clone(),
    );
    if let Some(v) = mm(u_noise).filter(|v| v.is_finite()) {
        add(
            Analysis,
            "displacement noise floor (mm)",
            num(v),
            Some("mm"),
            noise_src.clone(),
        );
    }
    add(
        Analysis,
        "strain noise floor",
        num(strain_noise),
        Some("strain"),
        noise_src,
    );
    match s.resolution {
        Some(r) => {
            let bound = match r.bound {
                Bound::Measured => "",
                Bound::BelowRange => " (at most)",
                Bound::AboveRange => " (more than)",
            };
            add(
                Analysis,
                "spatial resolution ℓ10 %",
                num(r.l10_px),
                Some("px"),
                format!("measured on a star (dicurve resolution){bound}"),
            );
            add(
                Analysis,
                "metrological efficiency indicator (MEI)",
                num(r.mei),
                Some(if r.quantity.unit() == "px" {
                    "px²"
                } else {
                    "px"
                }),
                "measured on a star: noise × ℓ10 %".into(),
            );
        }
        None => add(
            Analysis,
            "spatial resolution ℓ10 %",
            num(uniform_subset_l10(
                s.measured_subset.unwrap_or(c.subset),
                c.shape_order,
            )),
            Some("px"),
            if s.measured_subset.is_some() {
                "predicted: transfer function of a uniform subset of the median side (measure \
                 with dicurve resolution)"
            } else {
                "predicted: transfer function of a uniform subset (measure with dicurve resolution)"
            }
            .into(),
        ),
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs<'a>(
        setup: &'a Setup,
        c: &'a CorrelateOptions,
        s: &'a StrainOptions,
    ) -> SpecInputs<'a> {
        SpecInputs {
            setup,
            setup_source: "capture.toml [setup]",
            scale: None,
            frame_size: (1624, 1224),
            bit_depth: Some((14, "file metadata".into())),
            image_noise: Some(0.005),
            speckle_px: Some(4.7),
            correlate: c,
            strain: s,
            reference_mode: (ReferenceMode::Fixed, "a single pair"),
            vsg_px: 43.0,
            floor: None,
            predicted: None,
            resolution: None,
            prefilter: None,
            measured_subset: None,
            window_choice: None,
        }
    }

    fn entry<'a>(t: &'a [Entry], item: &str) -> &'a Entry {
        t.iter()
            .find(|e| e.item == item)
            .unwrap_or_else(|| panic!("{item}"))
    }

    #[test]
    fn every_entry_is_a_value_or_not_given_with_a_source() {
        let (c, s) = (CorrelateOptions::DEFAULT, StrainOptions::DEFAULT);
        let setup = Setup::default();
        let t = specification(&inputs(&setup, &c, &s));
        for e in &t {
            assert!(!e.source.is_empty(), "{e:?}");
            match &e.value {
                Value::Number(_) => assert!(e.unit.is_some(), "{e:?}"),
                Value::String(_) => {}
                v => panic!("{}: {v}", e.item),
            }
        }
        assert_eq!(entry(&t, "camera").value, json!(NOT_GIVEN));
        assert_eq!(entry(&t, "scale").value, json!(NOT_GIVEN));
        assert_eq!(
            entry(&t, "displacement noise floor").value,
            json!(NOT_GIVEN)
        );
        assert_eq!(entry(&t, "subset").value, json!(15));
        assert_eq!(entry(&t, "image noise").value_text(), "0.5 % of full scale");
        assert_eq!(
            entry(&t, "spatial resolution ℓ10 %").value_text(),
            "59.77 px"
        );
        assert_eq!(entry(&t, "subset").value_text(), "15 px");
        assert_eq!(entry(&t, "pattern feature size").value_text(), "4.7 px");
        // no star: the theory, said to be one
        let l10 = entry(&t, "spatial resolution ℓ10 %");
        assert!(l10.source.starts_with("predicted"));
        assert!((l10.value.as_f64().unwrap() - uniform_subset_l10(15, 1)).abs() < 1e-12);
    }

    #[test]
    fn given_facts_and_a_scale_fill_the_table() {
        let (c, s) = (CorrelateOptions::DEFAULT, StrainOptions::DEFAULT);
        let setup = Setup {
            camera: Some("Basler acA1600".into()),
            lens: None,
            front_standoff_mm: Some(350.0),
        };
        let mut i = inputs(&setup, &c, &s);
        i.scale = Some((20.0, "capture.toml scale_px_per_mm"));
        let summary = UncertaintySummary {
            median_sigma_u_px: 0.01,
            median_sigma_v_px: 0.01,
            median_sigma_exx: 1e-4,
            median_sigma_eyy: 1e-4,
            median_sigma_exy: 1e-4,
        };
        i.predicted = Some(&summary);
        let t = specification(&i);
        assert_eq!(entry(&t, "camera").value, json!("Basler acA1600"));
        assert_eq!(entry(&t, "field of view").value, json!("81.20 x 61.20 mm"));
        assert_eq!(
            entry(&t, "stand-off distance (front camera)").value,
            json!(350.0)
        );
        assert!(
            (entry(&t, "pattern feature size (mm)")
                .value
                .as_f64()
                .unwrap()
                - 0.235)
                .abs()
                < 1e-12
        );
        let floor = entry(&t, "displacement noise floor");
        assert!((floor.value.as_f64().unwrap() - 0.01).abs() < 1e-12);
        assert!(floor.source.starts_with("predicted"));
        assert!(
            (entry(&t, "displacement noise floor (mm)")
                .value
                .as_f64()
                .unwrap()
                - 5e-4)
                .abs()
                < 1e-12
        );
    }
}
