//! Run time versus error of the DIC settings, measured on analytic images.
//!
//! **Design of the sweep.** The full product of the settings is too large, so the grid varies one
//! factor at a time around the defaults (subset, step, interpolation, Gaussian pre-filter σ,
//! convergence tolerance, strain window, strain order) plus the two pairs that interact:
//! subset x step (both set the spatial resolution and the point count) and strain window x order
//! (together they set the strain filter). Every strain setting reuses the default correlation.
//! The shape function is varied too (order 1, the default, and order 2).
//!
//! **Levels and the defaults row.** Every row is a variation of the defaults
//! ([`CorrelateOptions::default`], [`StrainOptions::default`]: subset 15 px, step 7 px, cubic
//! B-spline, pre-filter σ 0.7 px, tolerance 1e-3 px, shape order 1, strain window 5, order 3), so
//! the default level of every factor is always measured, whether or not a factor's list holds it:
//! the defaults row is always there, a level equal to the default adds no row of its own, and
//! every other level adds one row (subset x step and window x order cross their non-default
//! levels, window x order with the default levels added). [`expected_rows`] counts them.
//!
//! **Selected cases** ([`SweepGrid::cases`], [`CaseKind`]): only the selected cases are rendered
//! and measured; the metrics of the others are NaN in every row, absent from the summary's tables,
//! front checks and charts. With no strain case (`strain`, `layer`, `sine`) selected the strain
//! window and order are not swept (no strain rows) and the strain time is NaN. The timing frame
//! (the 0.5 %-noise translation, below) is always rendered and timed; when `noise` is not
//! selected it is correlated once more per setting, untimed, to count its valid points, and its
//! errors are not reported.
//!
//! **Cases** (all rendered exactly from one speckle pattern, [`crate::synth`]; the reference
//! image is rendered once):
//! - sub-pixel translations `(s, s)`, noise-free: displacement bias `b = max_s max(|ē_u|, |ē_v|)`
//!   with `ē` the mean error over valid points;
//! - translation (0.3, 0.6) px with noise 0.5 % and 2 % of full scale in both images:
//!   displacement noise `√((σ_u² + σ_v²)/2)` of the errors;
//! - uniform strain (u_x = 0.004, v_y = 0.012), noise 0.5 %: strain noise
//!   `√((σ²_Exx + σ²_Eyy + σ²_Exy)/3)` and bias `max |mean error|` against the exact
//!   Green–Lagrange strain;
//! - the stiffener boundary layer (`E_yy` = 0 in a band, `e_far·(1 + 2·exp(−d/δ))` outside,
//!   e_far = 0.01, δ = 55 px), noise 0.5 %: peak error `100·(max_y median_x E_yy − 3·e_far)/(3·e_far)` %;
//! - sinusoids `v = A·sin(2πy/P)` with strain amplitude `A·2π/P` = 2 %, noise-free, periods
//!   40–200 px: the measured amplitude is the least-squares fit of `a·cos + b·sin + c` at the known
//!   frequency to `v_y` (strain) or to `v` (displacement); the amplitude ratio is
//!   `√(a² + b²)` over the true amplitude. The smallest resolved period is where the ratio
//!   crosses 0.9 (≤ 10 % loss), linearly interpolated between the tested periods, scanning
//!   down from the longest; NaN when even the longest loses more than 10 %.
//!
//! **Run time** per frame is the least wall-clock time of correlating the 0.5 %-noise frame
//! over interleaved rounds (each round runs every setting once, so load from other processes
//! falls evenly on all settings, and the least time is the one least disturbed by it), plus for
//! strain the median strain time over the strain cases; points per second is that frame's
//! valid points over that time.
//!
//! **Convergence** is an error too: the solver stops when its update is below the tolerance,
//! so its result depends on where it started (the propagation path, the seed) by up to about
//! the tolerance. [`Row::disp_converge_px`] measures it as the distance from the fixed point
//! (the same setting run to [`CONVERGED_TOLERANCE`]); the sweep's other errors do not see it.
//!
//! **Pareto front** in (time, error), both minimised: a point is on the front when no other point
//! has time ≤ and error ≤ with at least one strictly smaller; ties (identical points) are all on
//! the front; points with a non-finite coordinate are never on it. The *gap* of a point is its
//! time over the least time of a front point with error ≤ its error (1 on the front).
//!
//! **Pattern fit** ([`fit_speckle`]): the renderer's intensity is `I = lo + (hi − lo)(1 − Z)`,
//! `Z = e^{−S}` with `S` a Poisson shot-noise sum of Gaussian blobs (amplitude a uniform in
//! [0.5, 1.5]). Campbell's theorem gives `E[Z^k] = exp(−c·q_k)`, `q_k = E_a[Ein(k·a)]`,
//! `Ein(x) = ∫₀ˣ (1 − e^{−t})/t dt`, c the coverage. So the skewness of I (= −skew Z, blobs
//! brighter than the background) fixes c, the standard deviation fixes `hi − lo`, the mean fixes
//! `lo`; blob σ comes from the gradient-to-variance ratio `⟨|∇I|²⟩/Var I` (= 1/σ² for S).
//! A few rounds of rendering a pattern with the fitted parameters and correcting each quantity by
//! the ratio of the frame's statistic to the rendered one absorb pixel integration and the
//! non-linear response. The frame itself is never warped.

use crate::correlate::{correlate, CorrelateOptions, Correlation};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::image::interp::Kernel;
use crate::image::Image;
use crate::render::chart::{render_png, Chart, ChartPoint, Series, PALETTE};
use crate::strain::{compute_strain, StrainField, StrainOptions, StrainStatus};
use crate::synth::{
    add_noise, render, Axis, Component, Deformation, SpeckleParams, SpecklePattern,
};
use serde::Serialize;
use std::time::Instant;

/// The levels of each factor and the images they are measured on.
#[derive(Clone, Debug, Serialize)]
pub struct SweepGrid {
    pub width: usize,
    pub height: usize,
    pub supersample: usize,
    pub speckle: SpeckleParams,
    pub subsets: Vec<usize>,
    pub steps: Vec<usize>,
    pub windows: Vec<usize>,
    pub orders: Vec<usize>,
    pub kernels: Vec<Kernel>,
    pub prefilters: Vec<f64>,
    pub tolerances: Vec<f64>,
    /// Shape-function orders (1, 2).
    pub shape_orders: Vec<u8>,
    /// Diagonal sub-pixel shifts (px) of the bias cases.
    pub shifts: Vec<f64>,
    /// Sinusoid periods (px) of the spatial-resolution cases.
    pub periods: Vec<f64>,
    /// Band width of the boundary-layer case (px).
    pub band_width: f64,
    /// Interleaved timing rounds: each round correlates the 0.5 %-noise frame once with every
    /// setting; the run time is the least over rounds (other load on the machine is spread
    /// evenly over the settings, and the least time is the least disturbed).
    pub timing_rounds: usize,
    /// The analytic cases rendered and measured (module docs); the timing frame is rendered
    /// whatever this holds.
    pub cases: Vec<CaseKind>,
}

/// A group of analytic cases, named as `dicurve sweep --cases` takes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseKind {
    /// Noise-free sub-pixel translations ([`SweepGrid::shifts`]): displacement bias.
    Bias,
    /// Translation (0.3, 0.6) px at 0.5 % and 2 % image noise: displacement noise.
    Noise,
    /// Uniform strain at 0.5 % noise: strain bias and noise.
    Strain,
    /// The stiffener boundary layer at 0.5 % noise: peak error.
    Layer,
    /// Noise-free sinusoids ([`SweepGrid::periods`]): smallest period resolved.
    Sine,
}

impl CaseKind {
    /// Every case group, in the order the cases are rendered.
    pub const ALL: [CaseKind; 5] = [
        CaseKind::Bias,
        CaseKind::Noise,
        CaseKind::Strain,
        CaseKind::Layer,
        CaseKind::Sine,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CaseKind::Bias => "bias",
            CaseKind::Noise => "noise",
            CaseKind::Strain => "strain",
            CaseKind::Layer => "layer",
            CaseKind::Sine => "sine",
        }
    }

    /// True for the cases measured through the strain (strain rows need one of them).
    pub fn needs_strain(self) -> bool {
        matches!(self, CaseKind::Strain | CaseKind::Layer | CaseKind::Sine)
    }
}

impl std::str::FromStr for CaseKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim().to_ascii_lowercase();
        CaseKind::ALL
            .into_iter()
            .find(|c| c.name() == t)
            .ok_or_else(|| {
                Error::param(format!(
                    "case '{s}': expected bias, noise, strain, layer or sine"
                ))
            })
    }
}

/// The message of a parameter error without the "invalid parameter: " its Display adds.
fn message(e: Error) -> String {
    match e {
        Error::InvalidParameter { reason, .. } => reason,
        e => e.to_string(),
    }
}

/// Levels of one option: at least one, none listed twice.
fn check_levels<T: PartialEq + std::fmt::Display>(option: &str, levels: &[T]) -> Result<()> {
    if levels.is_empty() {
        return Err(Error::param(format!(
            "sweep --{option}: needs at least one level"
        )));
    }
    for (k, v) in levels.iter().enumerate() {
        if levels[..k].contains(v) {
            return Err(Error::param(format!(
                "sweep --{option}: {v} is listed twice"
            )));
        }
    }
    Ok(())
}

/// Levels of a real-valued option: as [`check_levels`], and finite.
fn check_real_levels(option: &str, levels: &[f64]) -> Result<()> {
    if let Some(v) = levels.iter().find(|v| !v.is_finite()) {
        return Err(Error::param(format!(
            "sweep --{option}: {v} is not a finite number"
        )));
    }
    check_levels(option, levels)
}

/// Each level checked by `f`, its error prefixed with the option.
fn check_each<T: Copy>(option: &str, levels: &[T], f: impl Fn(T) -> Result<()>) -> Result<()> {
    levels.iter().try_for_each(|&v| {
        f(v).map_err(|e| Error::param(format!("sweep --{option}: {}", message(e))))
    })
}

/// Each level set into the default correlation options by `set` and checked by their
/// [`CorrelateOptions::validate`], the error prefixed with the option.
fn check_option<T: Copy>(
    option: &str,
    levels: &[T],
    set: impl Fn(&mut CorrelateOptions, T),
) -> Result<()> {
    check_each(option, levels, |v| {
        let mut o = CorrelateOptions::default();
        set(&mut o, v);
        o.validate()
    })
}

impl SweepGrid {
    /// The default grid: 800 x 600 px frames, all levels of the issue.
    pub fn full() -> Self {
        SweepGrid {
            width: 800,
            height: 600,
            supersample: 4,
            speckle: SpeckleParams::default(),
            subsets: vec![11, 15, 21, 31],
            steps: vec![3, 7, 15],
            windows: vec![3, 5, 7, 9],
            orders: vec![1, 2, 3],
            kernels: vec![
                Kernel::Bilinear,
                Kernel::CubicBSpline,
                Kernel::QuinticBSpline,
            ],
            prefilters: vec![0.0, 0.7, 1.0],
            tolerances: vec![1e-2, 1e-3, 1e-4],
            shape_orders: vec![1, 2],
            shifts: vec![0.1, 0.25, 0.4],
            periods: vec![40.0, 50.0, 60.0, 80.0, 100.0, 140.0, 200.0],
            band_width: 60.0,
            timing_rounds: 7,
            cases: CaseKind::ALL.to_vec(),
        }
    }

    /// A reduced grid on 400 x 300 px frames (under a minute; what the tests run).
    pub fn quick() -> Self {
        SweepGrid {
            width: 400,
            height: 300,
            subsets: vec![11, 15, 21],
            steps: vec![7, 15],
            windows: vec![3, 5, 7],
            orders: vec![1, 3],
            prefilters: vec![0.0, 0.7],
            tolerances: vec![1e-2, 1e-3],
            shape_orders: vec![1, 2],
            shifts: vec![0.25],
            periods: vec![40.0, 60.0, 100.0, 200.0],
            band_width: 40.0,
            timing_rounds: 3,
            ..Self::full()
        }
    }

    /// Checks every level; the messages name the `dicurve sweep` option of the field. The
    /// correlation and strain levels are checked by the engine's own rules
    /// ([`CorrelateOptions::validate`], [`StrainOptions::validate`]); a window x order pair that
    /// is valid level by level but too small for its fit (3 x 3 at order 3) is no error: it is
    /// reported as not available.
    pub fn validate(&self) -> Result<()> {
        if !(100..=10_000).contains(&self.width) || !(100..=10_000).contains(&self.height) {
            return Err(Error::param(format!(
                "sweep --size {}x{}: frames must be 100..10000 px on each side",
                self.width, self.height
            )));
        }
        if self.supersample == 0 {
            return Err(Error::param("sweep grid: supersample must be >= 1"));
        }
        if self.timing_rounds == 0 {
            return Err(Error::param(
                "sweep --rounds 0: at least one timing round is needed",
            ));
        }
        let names: Vec<&str> = self.cases.iter().map(|c| c.name()).collect();
        check_levels("cases", &names)?;
        check_levels("subsets", &self.subsets)?;
        check_option("subsets", &self.subsets, |o, v| o.subset = v)?;
        check_levels("steps", &self.steps)?;
        check_option("steps", &self.steps, |o, v| o.step = v)?;
        let kernels: Vec<&str> = self.kernels.iter().map(|&k| kernel_name(k)).collect();
        check_levels("kernels", &kernels)?;
        check_real_levels("prefilters", &self.prefilters)?;
        if let Some(p) = self.prefilters.iter().find(|p| !(0.0..=5.0).contains(*p)) {
            return Err(Error::param(format!(
                "sweep --prefilters: σ {p} px is outside 0..5 px"
            )));
        }
        check_option("prefilters", &self.prefilters, |o, v| o.prefilter_sigma = v)?;
        check_real_levels("tolerances", &self.tolerances)?;
        check_option("tolerances", &self.tolerances, |o, v| o.tolerance = v)?;
        check_levels("shape-orders", &self.shape_orders)?;
        check_option("shape-orders", &self.shape_orders, |o, v| o.shape_order = v)?;
        // each level on its own: a window with the plainest fit, an order with the widest window
        check_levels("windows", &self.windows)?;
        check_each("windows", &self.windows, |window| {
            StrainOptions { window, order: 1 }.validate()
        })?;
        check_levels("orders", &self.orders)?;
        check_each("orders", &self.orders, |order| {
            StrainOptions { window: 15, order }.validate()
        })?;
        check_real_levels("shifts", &self.shifts)?;
        if let Some(s) = self.shifts.iter().find(|s| s.abs() > 1.0) {
            return Err(Error::param(format!(
                "sweep --shifts: {s} px is not sub-pixel (expected -1..1 px; the bias repeats \
                 with a period of 1 px)"
            )));
        }
        check_real_levels("periods", &self.periods)?;
        if let Some(p) = self.periods.iter().find(|&&p| p < 4.0) {
            return Err(Error::param(format!(
                "sweep --periods: {p} px is below 4 px"
            )));
        }
        if !(self.band_width > 0.0 && self.band_width < self.height as f64) {
            return Err(Error::param(format!(
                "sweep --band-width {}: must be > 0 and less than the frame height ({} px)",
                self.band_width, self.height
            )));
        }
        self.speckle.validate()
    }

    /// The levels of each `dicurve sweep` option in this grid as the command line writes them:
    /// `(option, levels)`, e.g. `("subsets", "11,15,21,31")`.
    pub fn option_levels(&self) -> Vec<(&'static str, String)> {
        fn list<T: std::fmt::Display>(v: &[T]) -> String {
            v.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(",")
        }
        let kernels: Vec<&str> = self.kernels.iter().map(|&k| kernel_name(k)).collect();
        let cases: Vec<&str> = self.cases.iter().map(|c| c.name()).collect();
        vec![
            ("subsets", list(&self.subsets)),
            ("steps", list(&self.steps)),
            ("windows", list(&self.windows)),
            ("orders", list(&self.orders)),
            ("kernels", list(&kernels)),
            ("prefilters", list(&self.prefilters)),
            ("tolerances", list(&self.tolerances)),
            ("shape-orders", list(&self.shape_orders)),
            ("shifts", list(&self.shifts)),
            ("periods", list(&self.periods)),
            ("band-width", self.band_width.to_string()),
            ("size", format!("{}x{}", self.width, self.height)),
            ("rounds", self.timing_rounds.to_string()),
            ("cases", list(&cases)),
        ]
    }

    /// True when the case group is selected.
    pub fn runs(&self, case: CaseKind) -> bool {
        self.cases.contains(&case)
    }

    /// True when some strain case is selected (and so the strain settings are swept).
    pub fn runs_strain(&self) -> bool {
        self.cases.iter().any(|c| c.needs_strain())
    }
}

/// One measured setting (a CSV row).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Which factor this row varies: `default`, `subset`, `step`, `subset x step`, `interp`,
    /// `prefilter`, `tolerance`, `shape order`, `strain window`, `strain order`, `window x order`.
    pub factor: String,
    pub subset_px: usize,
    pub step_px: usize,
    pub strain_window: usize,
    pub strain_order: usize,
    pub interp: Kernel,
    pub prefilter_sigma_px: f64,
    pub tolerance_px: f64,
    /// Shape-function order (1 or 2).
    pub shape_order: usize,
    pub vsg_px: f64,
    pub is_default: bool,
    pub grid_points: usize,
    pub valid_fraction: f64,
    pub time_correlate_s: f64,
    pub time_strain_s: f64,
    pub time_per_frame_s: f64,
    pub points_per_s: f64,
    pub disp_bias_px: f64,
    pub disp_noise_05_px: f64,
    pub disp_noise_2_px: f64,
    pub strain_bias_ustrain: f64,
    pub strain_noise_ustrain: f64,
    pub layer_peak_err_pct: f64,
    pub min_period_strain_px: f64,
    pub min_period_disp_px: f64,
    /// 99th percentile over the 0.5 %-noise frame's points of the distance (max of |Δu|, |Δv|)
    /// from the solver's fixed point: the same setting run to [`CONVERGED_TOLERANCE`].
    pub disp_converge_px: f64,
}

/// The tolerance (px) of the reference run that stands in for the solver's fixed point in
/// [`Row::disp_converge_px`] (with up to [`CONVERGED_MAX_ITERATIONS`] iterations): below it
/// the `f32` sums stop the updates from shrinking.
pub const CONVERGED_TOLERANCE: f64 = 1e-5;
/// Iteration cap of the fixed-point run.
pub const CONVERGED_MAX_ITERATIONS: u32 = 100;

/// An error measure charted against run time.
#[derive(Clone, Copy, Debug)]
pub struct Metric {
    /// CSV column and chart file stem.
    pub key: &'static str,
    /// Axis label (with unit).
    pub label: &'static str,
    /// Strain metrics are charted against correlation + strain time over every row;
    /// displacement metrics against correlation time over the rows with default strain.
    pub needs_strain: bool,
    /// The case group it is measured on.
    pub case: CaseKind,
    /// The value minimised (absolute value of a signed error).
    pub value: fn(&Row) -> f64,
}

/// The charted error measures.
pub const METRICS: [Metric; 7] = [
    Metric {
        key: "disp_bias_px",
        label: "displacement bias (px)",
        needs_strain: false,
        case: CaseKind::Bias,
        value: |r| r.disp_bias_px.abs(),
    },
    Metric {
        key: "disp_noise_05_px",
        label: "displacement noise at 0.5 % noise (px)",
        needs_strain: false,
        case: CaseKind::Noise,
        value: |r| r.disp_noise_05_px,
    },
    Metric {
        key: "disp_noise_2_px",
        label: "displacement noise at 2 % noise (px)",
        needs_strain: false,
        case: CaseKind::Noise,
        value: |r| r.disp_noise_2_px,
    },
    Metric {
        key: "disp_converge_px",
        label: "convergence error, 99th percentile (px)",
        needs_strain: false,
        case: CaseKind::Noise,
        value: |r| r.disp_converge_px,
    },
    Metric {
        key: "strain_noise_ustrain",
        label: "strain noise (1e-6)",
        needs_strain: true,
        case: CaseKind::Strain,
        value: |r| r.strain_noise_ustrain,
    },
    Metric {
        key: "layer_peak_err_pct",
        label: "boundary-layer peak error (%)",
        needs_strain: true,
        case: CaseKind::Layer,
        value: |r| r.layer_peak_err_pct.abs(),
    },
    Metric {
        key: "min_period_strain_px",
        label: "smallest period resolved in strain (px)",
        needs_strain: true,
        case: CaseKind::Sine,
        value: |r| r.min_period_strain_px,
    },
];

impl Metric {
    /// The chart's file name.
    pub fn chart_file(&self) -> String {
        format!("time_vs_{}.png", self.key)
    }

    /// True when some point has a finite time and error (something to compare).
    pub fn has_values(&self, rows: &[Row]) -> bool {
        self.points(rows)
            .iter()
            .any(|(_, (t, e))| t.is_finite() && e.is_finite())
    }

    /// True when some point can be drawn on the log-log chart (finite and positive time and
    /// error); [`charts`] writes no chart otherwise.
    pub fn chartable(&self, rows: &[Row]) -> bool {
        self.points(rows)
            .iter()
            .any(|(_, (t, e))| t.is_finite() && e.is_finite() && *t > 0.0 && *e > 0.0)
    }

    /// The (time, error) points of this metric and the row index of each.
    pub fn points(&self, rows: &[Row]) -> Vec<(usize, (f64, f64))> {
        let d = StrainOptions::default();
        rows.iter()
            .enumerate()
            .filter(|(_, r)| {
                self.needs_strain || (r.strain_window == d.window && r.strain_order == d.order)
            })
            .map(|(k, r)| {
                let t = if self.needs_strain {
                    r.time_per_frame_s
                } else {
                    r.time_correlate_s
                };
                (k, (t, (self.value)(r)))
            })
            .collect()
    }
}

/// Where the defaults sit relative to the front of one metric.
#[derive(Clone, Debug, Serialize)]
pub struct FrontCheck {
    pub metric: &'static str,
    pub on_front: bool,
    /// Default time / least time of a front point at equal or lower error.
    pub time_gap: f64,
    /// That front point's row.
    pub best_row: Option<usize>,
    /// The same among the rows at the default step only (step changes the point density, not
    /// the per-point displacement error).
    pub on_front_same_step: bool,
    pub time_gap_same_step: f64,
    pub best_row_same_step: Option<usize>,
}

/// The sweep's result.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    pub grid: SweepGrid,
    pub rows: Vec<Row>,
    pub threads: usize,
    pub elapsed_s: f64,
    /// Settings that could not be measured and why.
    pub not_available: Vec<String>,
    pub front: Vec<FrontCheck>,
    /// The defaults against every measured error at once ([`joint_check`]).
    pub joint: Option<JointCheck>,
}

/// Where the defaults sit when all errors are compared at once: a row is *at ≤ the defaults'
/// error* when every error measured for the defaults is ≤ theirs in that row too.
#[derive(Clone, Debug, Serialize)]
pub struct JointCheck {
    /// The errors compared ([`Metric::key`]; those with a finite value for the defaults).
    pub metrics: Vec<&'static str>,
    /// The check itself (`metric` = [`JOINT`]): on the front when no row at ≤ the defaults'
    /// error is faster; the gap is default time / least time of such a row.
    pub check: FrontCheck,
}

/// The `metric` name of the all-errors check.
pub const JOINT: &str = "all errors at once";

/// Non-dominated points of `(time, error)`, both minimised (see the module docs).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(t, e)| {
            t.is_finite()
                && e.is_finite()
                && !points.iter().any(|&(t2, e2)| {
                    t2.is_finite() && e2.is_finite() && t2 <= t && e2 <= e && (t2 < t || e2 < e)
                })
        })
        .collect()
}

/// Time of point `k` over the least time of a front point with error ≤ its error, and that
/// point's index; `None` when point k is not finite.
pub fn front_gap(points: &[(f64, f64)], k: usize) -> Option<(f64, usize)> {
    let (t, e) = *points.get(k)?;
    if !(t.is_finite() && e.is_finite()) {
        return None;
    }
    let front = pareto_front(points);
    points
        .iter()
        .enumerate()
        .filter(|&(i, p)| front[i] && p.1 <= e)
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .map(|(i, p)| (t / p.0, i))
}

/// A correlation setting and the factor it varies.
struct CorrSetting {
    factor: &'static str,
    opts: CorrelateOptions,
}

fn corr_settings(g: &SweepGrid) -> Vec<CorrSetting> {
    let base = CorrelateOptions::default();
    let mut out = vec![CorrSetting {
        factor: "default",
        opts: base.clone(),
    }];
    let mut push = |factor, opts: CorrelateOptions| out.push(CorrSetting { factor, opts });
    for &s in g.subsets.iter().filter(|&&s| s != base.subset) {
        push(
            "subset",
            CorrelateOptions {
                subset: s,
                ..base.clone()
            },
        );
    }
    for &st in g.steps.iter().filter(|&&s| s != base.step) {
        push(
            "step",
            CorrelateOptions {
                step: st,
                ..base.clone()
            },
        );
    }
    for &s in g.subsets.iter().filter(|&&s| s != base.subset) {
        for &st in g.steps.iter().filter(|&&s| s != base.step) {
            push(
                "subset x step",
                CorrelateOptions {
                    subset: s,
                    step: st,
                    ..base.clone()
                },
            );
        }
    }
    for &k in g.kernels.iter().filter(|&&k| k != base.kernel) {
        push(
            "interp",
            CorrelateOptions {
                kernel: k,
                ..base.clone()
            },
        );
    }
    for &p in g.prefilters.iter().filter(|&&p| p != base.prefilter_sigma) {
        push(
            "prefilter",
            CorrelateOptions {
                prefilter_sigma: p,
                ..base.clone()
            },
        );
    }
    for &t in g.tolerances.iter().filter(|&&t| t != base.tolerance) {
        push(
            "tolerance",
            CorrelateOptions {
                tolerance: t,
                ..base.clone()
            },
        );
    }
    for &o in g.shape_orders.iter().filter(|&&o| o != base.shape_order) {
        push(
            "shape order",
            CorrelateOptions {
                shape_order: o,
                ..base.clone()
            },
        );
    }
    out
}

/// `levels` with `default` put first when it is not among them.
fn with_default(levels: &[usize], default: usize) -> Vec<usize> {
    let mut v = levels.to_vec();
    if !v.contains(&default) {
        v.insert(0, default);
    }
    v
}

/// Strain settings measured on the default correlation (besides the default), with their factor;
/// and the combinations that are not valid; both empty when no strain case is selected. The default
/// window and order are added to the levels (module docs).
fn strain_settings(g: &SweepGrid) -> (Vec<(&'static str, StrainOptions)>, Vec<String>) {
    let d = StrainOptions::default();
    let (mut out, mut bad) = (Vec::new(), Vec::new());
    if !g.runs_strain() {
        return (out, bad);
    }
    for &w in &with_default(&g.windows, d.window) {
        for &o in &with_default(&g.orders, d.order) {
            let s = StrainOptions {
                window: w,
                order: o,
            };
            if s == d {
                continue;
            }
            if let Err(e) = s.validate() {
                bad.push(format!("strain window {w} order {o}: {e}"));
                continue;
            }
            let factor = if o == d.order {
                "strain window"
            } else if w == d.window {
                "strain order"
            } else {
                "window x order"
            };
            out.push((factor, s));
        }
    }
    (out, bad)
}

/// Number of rows the sweep of `g` produces: the defaults row, one per non-default level of each
/// correlation factor, the subset x step pairs of non-default levels, and (when a strain case is
/// selected) one per valid window x order pair other than the default.
pub fn expected_rows(g: &SweepGrid) -> usize {
    corr_settings(g).len() + strain_settings(g).0.len()
}

/// What a case measures.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Bias,
    Noise05,
    Noise2,
    Uniform,
    Layer,
    Sine(f64),
}

impl Kind {
    fn group(self) -> CaseKind {
        match self {
            Kind::Bias => CaseKind::Bias,
            Kind::Noise05 | Kind::Noise2 => CaseKind::Noise,
            Kind::Uniform => CaseKind::Strain,
            Kind::Layer => CaseKind::Layer,
            Kind::Sine(_) => CaseKind::Sine,
        }
    }
}

/// A rendered analytic case.
struct Case {
    kind: Kind,
    deformation: Deformation,
    reference: usize,
    deformed: Image,
}

/// Rendered frames: the references (clean, 0.5 %, 2 % noise), the selected cases and, when the
/// noise cases are not selected, the timing frame on its own.
struct Frames {
    references: [Image; 3],
    cases: Vec<Case>,
    timing_only: Option<Case>,
}

impl Frames {
    /// The frame the timing rounds correlate (0.5 %-noise translation).
    fn timing(&self) -> Option<&Case> {
        self.cases
            .iter()
            .find(|c| c.kind == Kind::Noise05)
            .or(self.timing_only.as_ref())
    }
}

fn layer(g: &SweepGrid) -> Deformation {
    Deformation::BoundaryLayer {
        band_centre_y: 0.5 * (g.height as f64 - 1.0),
        band_width: g.band_width,
        e_band: 0.0,
        e_far: 0.01,
        peak_ratio: 3.0,
        decay_length: 55.0,
        e_xx: 0.0,
        cx: 0.5 * (g.width as f64 - 1.0),
    }
}

const LAYER_PEAK: f64 = 0.03;
const SINE_STRAIN: f64 = 0.02;

fn render_frames(g: &SweepGrid) -> Result<Frames> {
    let (w, h) = (g.width as f64, g.height as f64);
    let centre = [0.5 * (w - 1.0), 0.5 * (h - 1.0)];
    let mut defs: Vec<(Kind, Deformation, usize)> = Vec::new();
    for &s in &g.shifts {
        defs.push((Kind::Bias, Deformation::translation(s, s), 0));
    }
    defs.push((Kind::Noise05, Deformation::translation(0.3, 0.6), 1));
    defs.push((Kind::Noise2, Deformation::translation(0.3, 0.6), 2));
    defs.push((
        Kind::Uniform,
        Deformation::uniform_strain(0.004, 0.012, [0.5, 0.25], centre),
        1,
    ));
    defs.push((Kind::Layer, layer(g), 1));
    for &p in &g.periods {
        defs.push((
            Kind::Sine(p),
            Deformation::Sinusoid {
                component: Component::V,
                along: Axis::Y,
                amplitude: SINE_STRAIN * p / std::f64::consts::TAU,
                period: p,
                phase: 0.0,
            },
            0,
        ));
    }
    let reach = defs
        .iter()
        .map(|d| d.1.max_displacement(w, h))
        .fold(0.0, f64::max);
    let m = reach + 8.0 * g.speckle.sigma + 4.0;
    let pattern = SpecklePattern::random(&g.speckle, [-m, -m, w + m, h + m])?;
    let clean = render(
        &pattern,
        &Deformation::translation(0.0, 0.0),
        g.width,
        g.height,
        g.supersample,
    )?;
    let seed = g.speckle.seed.wrapping_mul(1000);
    let noisy = |img: &Image, sigma: f64, s: u64| -> Result<Image> {
        let mut out = img.clone();
        add_noise(&mut out, sigma, s)?;
        Ok(out)
    };
    let references = [
        clean.clone(),
        noisy(&clean, 0.005, seed + 1)?,
        noisy(&clean, 0.02, seed + 2)?,
    ];
    // every case keeps its place in `defs` (its noise seed) and the pattern covers the reach of
    // all cases, so a case's frame is the same whichever cases are selected
    let mut cases = Vec::with_capacity(defs.len());
    let mut timing_only = None;
    for (n, (kind, deformation, reference)) in defs.into_iter().enumerate() {
        let selected = g.runs(kind.group());
        if !selected && kind != Kind::Noise05 {
            continue;
        }
        let img = render(&pattern, &deformation, g.width, g.height, g.supersample)?;
        let sigma = [0.0, 0.005, 0.02][reference];
        let deformed = noisy(&img, sigma, seed + 10 + n as u64)?;
        let case = Case {
            kind,
            deformation,
            reference,
            deformed,
        };
        if selected {
            cases.push(case);
        } else {
            timing_only = Some(case);
        }
    }
    Ok(Frames {
        references,
        cases,
        timing_only,
    })
}

/// Fewest valid points a mean, standard deviation or sinusoid fit is taken over (NaN below);
/// only a tiny frame or a step near the frame size leaves fewer.
const MIN_POINTS: usize = 10;

fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.len() < MIN_POINTS {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

pub use crate::stats::median;

/// Displacement errors (du, dv) of the valid points.
fn disp_errors(f: &Field, d: &Deformation) -> (Vec<f64>, Vec<f64>) {
    let (mut eu, mut ev) = (Vec::new(), Vec::new());
    for (k, p) in f.points.iter().enumerate() {
        if p.is_ok() {
            let (x, y) = f.grid.position_of(k);
            let [u, v] = d.displacement(x as f64, y as f64);
            eu.push(p.warp.u - u);
            ev.push(p.warp.v - v);
        }
    }
    (eu, ev)
}

/// Least-squares amplitude of `a·cos(ωy) + b·sin(ωy) + c` fitted to (y, value) pairs.
fn sine_amplitude(pts: &[(f64, f64)], period: f64) -> f64 {
    let w = std::f64::consts::TAU / period;
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for &(y, val) in pts {
        let r = nalgebra::Vector3::new((w * y).cos(), (w * y).sin(), 1.0);
        ata += r * r.transpose();
        atb += r * val;
    }
    match ata.cholesky() {
        Some(c) => {
            let x = c.solve(&atb);
            x[0].hypot(x[1])
        }
        None => f64::NAN,
    }
}

/// Smallest period with amplitude ratio ≥ 0.9 (module docs); `ratios` sorted by period.
fn resolved_period(ratios: &[(f64, f64)]) -> f64 {
    let mut prev: Option<(f64, f64)> = None;
    for &(p, r) in ratios.iter().rev() {
        if !(r >= 0.9) {
            return match prev {
                None => f64::NAN,
                Some((pp, rp)) => {
                    if r.is_finite() && rp > r {
                        p + (0.9 - r) / (rp - r) * (pp - p)
                    } else {
                        pp
                    }
                }
            };
        }
        prev = Some((p, r));
    }
    prev.map_or(f64::NAN, |p| p.0)
}

/// Strain metrics of one strain setting over the strain cases.
#[derive(Clone, Copy)]
struct StrainMetrics {
    bias: f64,
    noise: f64,
    layer_peak_pct: f64,
    min_period: f64,
}

fn strain_metrics(cases: &[(&Case, &StrainField)]) -> StrainMetrics {
    let mut m = StrainMetrics {
        bias: f64::NAN,
        noise: f64::NAN,
        layer_peak_pct: f64::NAN,
        min_period: f64::NAN,
    };
    let mut ratios = Vec::new();
    for &(case, s) in cases {
        let g = s.grid;
        let ok = |k: usize| s.status[k] == StrainStatus::Ok;
        match case.kind {
            Kind::Uniform => {
                let mut e: [Vec<f64>; 3] = Default::default();
                for k in (0..g.len()).filter(|&k| ok(k)) {
                    let (x, y) = g.position_of(k);
                    let t = case.deformation.strain(x as f64, y as f64);
                    let v = s.values[k];
                    e[0].push(v.exx - t.exx);
                    e[1].push(v.eyy - t.eyy);
                    e[2].push(v.exy - t.exy);
                }
                let st = [mean_std(&e[0]), mean_std(&e[1]), mean_std(&e[2])];
                m.bias = 1e6 * st.iter().map(|x| x.0.abs()).fold(0.0, f64::max);
                m.noise = 1e6 * (st.iter().map(|x| x.1 * x.1).sum::<f64>() / 3.0).sqrt();
                if e[0].len() < MIN_POINTS {
                    m.bias = f64::NAN;
                    m.noise = f64::NAN;
                }
            }
            Kind::Layer => {
                let peak = (0..g.ny)
                    .filter_map(|j| {
                        let vals: Vec<f64> = (0..g.nx)
                            .map(|i| j * g.nx + i)
                            .filter(|&k| ok(k))
                            .map(|k| s.values[k].eyy)
                            .collect();
                        (vals.len() >= g.nx / 2 && !vals.is_empty()).then(|| median(vals))
                    })
                    .fold(f64::NAN, f64::max);
                m.layer_peak_pct = 100.0 * (peak - LAYER_PEAK) / LAYER_PEAK;
            }
            Kind::Sine(p) => {
                let pts: Vec<(f64, f64)> = (0..g.len())
                    .filter(|&k| ok(k))
                    .map(|k| (g.position_of(k).1 as f64, s.gradients[k].vy))
                    .collect();
                let r = if pts.len() < MIN_POINTS {
                    f64::NAN
                } else {
                    sine_amplitude(&pts, p) / SINE_STRAIN
                };
                ratios.push((p, r));
            }
            _ => {}
        }
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    m.min_period = resolved_period(&ratios);
    m
}

/// Everything measured for one correlation setting.
struct Measured {
    results: Vec<Correlation>,
    time_s: f64,
    points_per_s: f64,
    grid_points: usize,
    valid_fraction: f64,
    bias: f64,
    noise05: f64,
    noise2: f64,
    min_period_disp: f64,
    /// See [`Row::disp_converge_px`].
    converge: f64,
    /// Valid points on the timing (0.5 % noise) frame.
    timing_valid: f64,
}

/// 99th percentile of `max(|Δu|, |Δv|)` between `a` and `b` over the points valid in both
/// (NaN when fewer than [`MIN_POINTS`]).
fn distance_p99(a: &Field, b: &Field) -> f64 {
    let mut d: Vec<f64> = a
        .points
        .iter()
        .zip(&b.points)
        .filter(|(p, q)| p.is_ok() && q.is_ok())
        .map(|(p, q)| (p.warp.u - q.warp.u).abs().max((p.warp.v - q.warp.v).abs()))
        .collect();
    if d.len() < MIN_POINTS {
        return f64::NAN;
    }
    let k = ((d.len() - 1) as f64 * 0.99).round() as usize;
    *d.select_nth_unstable_by(k, f64::total_cmp).1
}

fn measure_correlation(frames: &Frames, opts: &CorrelateOptions) -> Result<Measured> {
    let mut results = Vec::with_capacity(frames.cases.len());
    let (mut times, mut rates, mut fractions) = (Vec::new(), Vec::new(), Vec::new());
    let (mut noise05, mut noise2) = (f64::NAN, f64::NAN);
    // |mean error| of each shift (NaN where too few points were valid)
    let mut biases = Vec::new();
    let mut ratios = Vec::new();
    let mut timing_valid = f64::NAN;
    let mut converge = f64::NAN;
    for case in &frames.cases {
        let t = Instant::now();
        let c = correlate(
            &frames.references[case.reference],
            &case.deformed,
            opts,
            None,
            None,
        )?;
        let dt = t.elapsed().as_secs_f64();
        let n = c.field.points.len();
        let valid = c.field.valid_count();
        times.push(dt);
        rates.push(valid as f64 / dt);
        fractions.push(valid as f64 / n.max(1) as f64);
        let (eu, ev) = disp_errors(&c.field, &case.deformation);
        let ((mu, su), (mv, sv)) = (mean_std(&eu), mean_std(&ev));
        let pooled = ((su * su + sv * sv) / 2.0).sqrt();
        match case.kind {
            Kind::Bias => biases.push(mu.abs().max(mv.abs())),
            Kind::Noise05 => {
                noise05 = pooled;
                timing_valid = valid as f64;
                let fixed = CorrelateOptions {
                    tolerance: CONVERGED_TOLERANCE.min(opts.tolerance),
                    max_iterations: CONVERGED_MAX_ITERATIONS,
                    ..opts.clone()
                };
                let f = correlate(
                    &frames.references[case.reference],
                    &case.deformed,
                    &fixed,
                    None,
                    None,
                )?;
                converge = distance_p99(&c.field, &f.field);
            }
            Kind::Noise2 => noise2 = pooled,
            Kind::Sine(p) => {
                let pts: Vec<(f64, f64)> = c
                    .field
                    .points
                    .iter()
                    .enumerate()
                    .filter(|(_, q)| q.is_ok())
                    .map(|(k, q)| (c.field.grid.position_of(k).1 as f64, q.warp.v))
                    .collect();
                let amp = SINE_STRAIN * p / std::f64::consts::TAU;
                let r = if pts.len() < MIN_POINTS {
                    f64::NAN
                } else {
                    sine_amplitude(&pts, p) / amp
                };
                ratios.push((p, r));
            }
            _ => {}
        }
        results.push(c);
    }
    if let Some(case) = &frames.timing_only {
        // not measured, only counted: the valid points of the timing frame
        let c = correlate(
            &frames.references[case.reference],
            &case.deformed,
            opts,
            None,
            None,
        )?;
        timing_valid = c.field.valid_count() as f64;
    }
    // the largest over the shifts, NaN when some shift could not be measured
    let bias = if biases.is_empty() || biases.iter().any(|b| b.is_nan()) {
        f64::NAN
    } else {
        biases.iter().copied().fold(0.0, f64::max)
    };
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    let grid_points = results.first().map_or(0, |c| c.field.points.len());
    Ok(Measured {
        results,
        time_s: median(times),
        points_per_s: median(rates),
        grid_points,
        valid_fraction: fractions.iter().sum::<f64>() / fractions.len().max(1) as f64,
        bias,
        noise05,
        noise2,
        min_period_disp: resolved_period(&ratios),
        converge,
        timing_valid,
    })
}

/// Strain of every strain case of a correlation, and the median strain time.
fn strain_of(
    frames: &Frames,
    m: &Measured,
    s: &StrainOptions,
    subset: usize,
) -> Result<(StrainMetrics, f64)> {
    let mut fields = Vec::new();
    let mut times = Vec::new();
    for (case, c) in frames.cases.iter().zip(&m.results) {
        if matches!(case.kind, Kind::Uniform | Kind::Layer | Kind::Sine(_)) {
            let t = Instant::now();
            let sf = compute_strain(&c.field, s, subset)?;
            times.push(t.elapsed().as_secs_f64());
            fields.push((case, sf));
        }
    }
    let refs: Vec<(&Case, &StrainField)> = fields.iter().map(|(c, f)| (*c, f)).collect();
    Ok((strain_metrics(&refs), median(times)))
}

fn row(
    factor: &str,
    opts: &CorrelateOptions,
    s: &StrainOptions,
    m: &Measured,
    sm: StrainMetrics,
    strain_s: f64,
) -> Row {
    let d = CorrelateOptions::default();
    let is_default = *s == StrainOptions::default()
        && opts.subset == d.subset
        && opts.step == d.step
        && opts.kernel == d.kernel
        && opts.prefilter_sigma == d.prefilter_sigma
        && opts.tolerance == d.tolerance
        && opts.shape_order == d.shape_order;
    Row {
        factor: factor.to_string(),
        subset_px: opts.subset,
        step_px: opts.step,
        strain_window: s.window,
        strain_order: s.order,
        interp: opts.kernel,
        prefilter_sigma_px: opts.prefilter_sigma,
        tolerance_px: opts.tolerance,
        shape_order: usize::from(opts.shape_order),
        vsg_px: s.vsg_px(opts.step, opts.subset),
        is_default,
        grid_points: m.grid_points,
        valid_fraction: m.valid_fraction,
        time_correlate_s: m.time_s,
        time_strain_s: strain_s,
        time_per_frame_s: m.time_s + strain_s,
        points_per_s: m.points_per_s,
        disp_bias_px: m.bias,
        disp_noise_05_px: m.noise05,
        disp_noise_2_px: m.noise2,
        strain_bias_ustrain: sm.bias,
        strain_noise_ustrain: sm.noise,
        layer_peak_err_pct: sm.layer_peak_pct,
        min_period_strain_px: sm.min_period,
        min_period_disp_px: m.min_period_disp,
        disp_converge_px: m.converge,
    }
}

/// Runs the sweep; `progress` receives one line per measured setting.
pub fn run_sweep(g: &SweepGrid, mut progress: impl FnMut(&str)) -> Result<SweepReport> {
    g.validate()?;
    let t0 = Instant::now();
    let frames = render_frames(g)?;
    progress(&format!(
        "rendered {} cases of {} x {} px in {:.1} s",
        frames.cases.len() + usize::from(frames.timing_only.is_some()),
        g.width,
        g.height,
        t0.elapsed().as_secs_f64()
    ));
    let (strains, not_available) = strain_settings(g);
    let sd = StrainOptions::default();
    let mut rows = Vec::new();
    let settings = corr_settings(g);
    // rows of each correlation setting, and its valid points on the timing frame
    let mut owned: Vec<(Vec<usize>, f64)> = Vec::new();
    for cs in &settings {
        let m = measure_correlation(&frames, &cs.opts)?;
        let first = rows.len();
        let (sm, st) = strain_of(&frames, &m, &sd, cs.opts.subset)?;
        rows.push(row(cs.factor, &cs.opts, &sd, &m, sm, st));
        progress(&format!(
            "{:<14} subset {:>2} step {:>2} {:?} prefilter {} tol {:e}: {:.3} s/frame (first pass)",
            cs.factor,
            cs.opts.subset,
            cs.opts.step,
            cs.opts.kernel,
            cs.opts.prefilter_sigma,
            cs.opts.tolerance,
            m.time_s
        ));
        if cs.factor == "default" {
            for (factor, s) in &strains {
                let (sm, st) = strain_of(&frames, &m, s, cs.opts.subset)?;
                rows.push(row(factor, &cs.opts, s, &m, sm, st));
            }
        }
        owned.push(((first..rows.len()).collect(), m.timing_valid));
    }
    let timing = frames
        .timing()
        .ok_or_else(|| Error::Measurement("sweep: no timing frame".into()))?;
    let mut times = vec![Vec::new(); settings.len()];
    for round in 0..g.timing_rounds {
        // each round starts one setting later, so no setting always follows the same one
        for k in (0..settings.len()).map(|i| (i + round) % settings.len()) {
            let cs = &settings[k];
            let t = Instant::now();
            correlate(
                &frames.references[timing.reference],
                &timing.deformed,
                &cs.opts,
                None,
                None,
            )?;
            times[k].push(t.elapsed().as_secs_f64());
        }
        progress(&format!(
            "timing round {} of {}",
            round + 1,
            g.timing_rounds
        ));
    }
    for ((idx, valid), t) in owned.iter().zip(times) {
        let t = t.iter().copied().fold(f64::INFINITY, f64::min);
        for &r in idx {
            let row = &mut rows[r];
            row.time_correlate_s = t;
            row.time_per_frame_s = t + row.time_strain_s;
            row.points_per_s = valid / t;
        }
    }
    let front = front_checks(&rows);
    let joint = joint_check(&rows, g.runs_strain());
    Ok(SweepReport {
        grid: g.clone(),
        rows,
        threads: rayon::current_num_threads(),
        elapsed_s: t0.elapsed().as_secs_f64(),
        not_available,
        front,
        joint,
    })
}

/// [`JointCheck`] of the default row over all rows (time = correlation + strain when strain
/// was measured, else correlation only); `None` without a default row or a finite default
/// error.
pub fn joint_check(rows: &[Row], with_strain: bool) -> Option<JointCheck> {
    let d = rows.iter().position(|r| r.is_default)?;
    let time = |r: &Row| {
        if with_strain {
            r.time_per_frame_s
        } else {
            r.time_correlate_s
        }
    };
    let metrics: Vec<&Metric> = METRICS
        .iter()
        .filter(|m| (m.value)(&rows[d]).is_finite())
        .collect();
    if metrics.is_empty() || !time(&rows[d]).is_finite() {
        return None;
    }
    let at_most = |r: &Row| metrics.iter().all(|m| (m.value)(r) <= (m.value)(&rows[d]));
    let best = |same_step: bool| {
        rows.iter()
            .enumerate()
            .filter(|(_, r)| !same_step || r.step_px == rows[d].step_px)
            .filter(|(_, r)| time(r).is_finite() && at_most(r))
            .min_by(|a, b| time(a.1).total_cmp(&time(b.1)).then(a.0.cmp(&b.0)))
            .map(|(k, r)| (time(&rows[d]) / time(r), k))
    };
    let (gap, row) = best(false)?;
    let (gap2, row2) = best(true)?;
    Some(JointCheck {
        metrics: metrics.iter().map(|m| m.key).collect(),
        check: FrontCheck {
            metric: JOINT,
            on_front: gap <= 1.0,
            time_gap: gap,
            best_row: Some(row),
            on_front_same_step: gap2 <= 1.0,
            time_gap_same_step: gap2,
            best_row_same_step: Some(row2),
        },
    })
}

/// The defaults' position relative to each metric's front; metrics without a single finite
/// (time, error) point (their case was not run) are left out.
pub fn front_checks(rows: &[Row]) -> Vec<FrontCheck> {
    METRICS
        .iter()
        .filter(|m| m.has_values(rows))
        .filter_map(|m| {
            let check = |pts: &[(usize, (f64, f64))]| {
                let d = pts.iter().position(|(k, _)| rows[*k].is_default)?;
                let xy: Vec<(f64, f64)> = pts.iter().map(|p| p.1).collect();
                let front = pareto_front(&xy);
                let gap = front_gap(&xy, d);
                Some((
                    front[d],
                    gap.map_or(f64::NAN, |g| g.0),
                    gap.map(|g| pts[g.1].0),
                ))
            };
            let pts = m.points(rows);
            let step = CorrelateOptions::default().step;
            let same: Vec<(usize, (f64, f64))> = pts
                .iter()
                .copied()
                .filter(|(k, _)| rows[*k].step_px == step)
                .collect();
            let (on_front, time_gap, best_row) = check(&pts)?;
            let (on2, gap2, best2) = check(&same)?;
            Some(FrontCheck {
                metric: m.key,
                on_front,
                time_gap,
                best_row,
                on_front_same_step: on2,
                time_gap_same_step: gap2,
                best_row_same_step: best2,
            })
        })
        .collect()
}

/// The CSV columns, units in the names.
pub const CSV_COLUMNS: [&str; 26] = [
    "factor",
    "subset_px",
    "step_px",
    "strain_window_points",
    "strain_order",
    "interp",
    "prefilter_sigma_px",
    "tolerance_px",
    "shape_order",
    "vsg_px",
    "is_default",
    "grid_points",
    "valid_fraction",
    "time_correlate_s",
    "time_strain_s",
    "time_per_frame_s",
    "points_per_s",
    "disp_bias_px",
    "disp_noise_05pct_px",
    "disp_noise_2pct_px",
    "strain_bias_1e-6",
    "strain_noise_1e-6",
    "layer_peak_err_pct",
    "min_period_strain_px",
    "min_period_disp_px",
    "disp_converge_p99_px",
];

/// Kernel name as on the command line.
pub fn kernel_name(k: Kernel) -> &'static str {
    match k {
        Kernel::CubicBSpline => "cubic",
        Kernel::QuinticBSpline => "quintic",
        Kernel::Bilinear => "bilinear",
    }
}

/// The kernel of a command-line name (`correlate --interp`, `sweep --kernels`): the inverse of
/// [`kernel_name`].
pub fn kernel_from_name(name: &str) -> Option<Kernel> {
    [
        Kernel::CubicBSpline,
        Kernel::QuinticBSpline,
        Kernel::Bilinear,
    ]
    .into_iter()
    .find(|&k| kernel_name(k) == name)
}

/// `sweep.csv`: a header of [`CSV_COLUMNS`] and one line per row (`NaN` where not measured).
pub fn sweep_csv(rows: &[Row]) -> String {
    let mut s = CSV_COLUMNS.join(",");
    s.push('\n');
    let f = |v: f64| {
        if v.is_finite() {
            format!("{v:.6e}")
        } else {
            "NaN".to_string()
        }
    };
    for r in rows {
        let cells = [
            r.factor.clone(),
            r.subset_px.to_string(),
            r.step_px.to_string(),
            r.strain_window.to_string(),
            r.strain_order.to_string(),
            kernel_name(r.interp).to_string(),
            r.prefilter_sigma_px.to_string(),
            r.tolerance_px.to_string(),
            r.shape_order.to_string(),
            r.vsg_px.to_string(),
            u8::from(r.is_default).to_string(),
            r.grid_points.to_string(),
            format!("{:.4}", r.valid_fraction),
            f(r.time_correlate_s),
            f(r.time_strain_s),
            f(r.time_per_frame_s),
            f(r.points_per_s),
            f(r.disp_bias_px),
            f(r.disp_noise_05_px),
            f(r.disp_noise_2_px),
            f(r.strain_bias_ustrain),
            f(r.strain_noise_ustrain),
            f(r.layer_peak_err_pct),
            f(r.min_period_strain_px),
            f(r.min_period_disp_px),
            f(r.disp_converge_px),
        ];
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// A compact Markdown summary: the table and where the defaults sit on each front.
pub fn summary_markdown(rep: &SweepReport) -> String {
    let g = &rep.grid;
    let mut s = format!(
        "{} x {} px frames, {} rows, {} threads, {:.0} s in all.\n\n",
        g.width,
        g.height,
        rep.rows.len(),
        rep.threads,
        rep.elapsed_s
    );
    // the metric columns of the cases run; the time with strain only when strain was measured
    let (time_head, time): (&str, fn(&Row) -> f64) = if g.runs_strain() {
        ("ms/frame", |r| r.time_per_frame_s)
    } else {
        ("ms/frame (correlation only)", |r| r.time_correlate_s)
    };
    type Column = (&'static str, CaseKind, fn(&Row) -> f64, usize);
    let metric_columns: [Column; 7] = [
        ("bias px", CaseKind::Bias, |r| r.disp_bias_px, 4),
        ("noise 0.5 % px", CaseKind::Noise, |r| r.disp_noise_05_px, 4),
        ("noise 2 % px", CaseKind::Noise, |r| r.disp_noise_2_px, 4),
        (
            "converged p99 px",
            CaseKind::Noise,
            |r| r.disp_converge_px,
            4,
        ),
        (
            "strain noise 1e-6",
            CaseKind::Strain,
            |r| r.strain_noise_ustrain,
            0,
        ),
        ("layer peak %", CaseKind::Layer, |r| r.layer_peak_err_pct, 1),
        (
            "min period px",
            CaseKind::Sine,
            |r| r.min_period_strain_px,
            0,
        ),
    ];
    let columns: Vec<&Column> = metric_columns.iter().filter(|c| g.runs(c.1)).collect();
    let mut head = vec![
        "factor",
        "subset",
        "step",
        "window",
        "order",
        "interp",
        "pre-filter σ",
        "tol",
        "VSG px",
        time_head,
        "kpts/s",
    ];
    head.extend(columns.iter().map(|c| c.0));
    s.push_str(&format!("| {} |\n", head.join(" | ")));
    s.push_str(&format!("|{}\n", "---|".repeat(head.len())));
    let f = |v: f64, d: usize| {
        if v.is_finite() {
            format!("{v:.d$}")
        } else {
            "–".into()
        }
    };
    for r in &rep.rows {
        let name = if r.is_default {
            "**default**".to_string()
        } else {
            r.factor.clone()
        };
        let mut cells = vec![
            name,
            r.subset_px.to_string(),
            r.step_px.to_string(),
            r.strain_window.to_string(),
            r.strain_order.to_string(),
            kernel_name(r.interp).to_string(),
            r.prefilter_sigma_px.to_string(),
            format!("{:e}", r.tolerance_px),
            r.vsg_px.to_string(),
            f(1e3 * time(r), 0),
            f(1e-3 * r.points_per_s, 0),
        ];
        cells.extend(columns.iter().map(|c| f((c.2)(r), c.3)));
        s.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    if !rep.front.is_empty() {
        s.push_str(
            "\n| metric | defaults on the front | time gap (default / fastest front point at ≤ its \
             error) | that point | on the front among step-7 rows | gap among step-7 rows | that point |\n\
             |---|---|---|---|---|---|---|\n",
        );
    }
    let name = |k: Option<usize>| {
        k.and_then(|k| rep.rows.get(k))
            .map_or("–".to_string(), |r| {
                format!(
                    "{} (subset {}, step {}, window {}, order {}, {}, pre-filter {}, tol {:e})",
                    r.factor,
                    r.subset_px,
                    r.step_px,
                    r.strain_window,
                    r.strain_order,
                    kernel_name(r.interp),
                    r.prefilter_sigma_px,
                    r.tolerance_px
                )
            })
    };
    let yes = |b: bool| if b { "yes" } else { "no" };
    let joint = rep
        .joint
        .as_ref()
        .map(|j| (format!("{JOINT} ({})", j.metrics.join(", ")), &j.check));
    let singles = rep.front.iter().map(|c| (c.metric.to_string(), c));
    for (label, c) in singles.chain(joint) {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            label,
            yes(c.on_front),
            f(c.time_gap, 2),
            name(c.best_row),
            yes(c.on_front_same_step),
            f(c.time_gap_same_step, 2),
            name(c.best_row_same_step)
        ));
    }
    if !rep.not_available.is_empty() {
        s.push_str("\nNot measured: ");
        s.push_str(&rep.not_available.join("; "));
        s.push_str(".\n");
    }
    let names = |cases: Vec<CaseKind>| {
        cases
            .iter()
            .map(|c| c.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let skipped: Vec<CaseKind> = CaseKind::ALL.into_iter().filter(|c| !g.runs(*c)).collect();
    if !skipped.is_empty() {
        let unmeasured: Vec<&str> = METRICS
            .iter()
            .filter(|m| !g.runs(m.case))
            .map(|m| m.key)
            .collect();
        s.push_str(&format!(
            "\nCases run: {}. Not run: {}, so not measured: {} (NaN in sweep.csv; no column, \
             front check or chart here). The timing frame (translation (0.3, 0.6) px at 0.5 % \
             noise) was rendered and timed all the same.\n",
            names(g.cases.clone()),
            names(skipped),
            unmeasured.join(", ")
        ));
    }
    if !g.runs_strain() {
        s.push_str(
            "\nNo strain case run: the strain window and order were not swept and the strain \
             time was not measured (times are correlation only).\n",
        );
    }
    // metrics of cases that ran but lack what a front check or a chart needs
    let lacking = |s: &mut String, what: &str, has: &dyn Fn(&Metric) -> bool| {
        let keys: Vec<&str> = METRICS
            .iter()
            .filter(|m| g.runs(m.case) && !has(m))
            .map(|m| m.key)
            .collect();
        if !keys.is_empty() {
            s.push_str(&format!("\n{what}: {}.\n", keys.join(", ")));
        }
    };
    lacking(&mut s, "No finite value, so no front check", &|m| {
        m.has_values(&rep.rows)
    });
    lacking(
        &mut s,
        "No chart (no point with a finite, positive time and error)",
        &|m| m.chartable(&rep.rows),
    );
    s
}

/// The factor names, in legend order.
pub const FACTORS: [&str; 11] = [
    "default",
    "subset",
    "step",
    "subset x step",
    "interp",
    "prefilter",
    "tolerance",
    "shape order",
    "strain window",
    "strain order",
    "window x order",
];

/// One chart per metric of [`METRICS`] that has a point to draw ([`Metric::chartable`]; the
/// metrics of cases not run have none): run time against the error, the front marked and the
/// defaults highlighted. Returns `(file name, PNG bytes)`.
pub fn charts(rows: &[Row]) -> Result<Vec<(String, Vec<u8>)>> {
    let series: Vec<Series> = FACTORS
        .iter()
        .enumerate()
        .map(|(k, f)| Series {
            name: f.to_string(),
            colour: if k == 0 { [0, 0, 0] } else { PALETTE[k - 1] },
        })
        .collect();
    METRICS
        .iter()
        .filter(|m| m.chartable(rows))
        .map(|m| {
            let pts = m.points(rows);
            let xy: Vec<(f64, f64)> = pts.iter().map(|p| p.1).collect();
            let front = pareto_front(&xy);
            let points = pts
                .iter()
                .zip(&front)
                .map(|(&(k, (x, y)), &on)| ChartPoint {
                    x,
                    y,
                    series: FACTORS
                        .iter()
                        .position(|f| *f == rows[k].factor)
                        .unwrap_or(0),
                    front: on,
                    highlight: rows[k].is_default,
                })
                .collect();
            let time = if m.needs_strain {
                "run time per frame, correlation + strain (s)"
            } else {
                "run time per frame, correlation (s)"
            };
            let chart = Chart {
                title: format!(
                    "run time vs {}",
                    m.label.split(" (").next().unwrap_or(m.label)
                ),
                x_label: time.into(),
                y_label: m.label.into(),
                series: series.clone(),
                points,
                highlight_label: "defaults".into(),
            };
            Ok((m.chart_file(), render_png(&chart)?))
        })
        .collect()
}

/// Statistics of a frame used by the pattern fit.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PatternStats {
    pub mean: f64,
    pub std: f64,
    pub skewness: f64,
    /// `⟨|∇I|²⟩ / Var I` (1/px²), central differences.
    pub gradient_ratio: f64,
}

/// Statistics of the central (at most 1024 x 1024 px) part of an image.
pub fn pattern_stats(img: &Image) -> Result<PatternStats> {
    let (w, h) = (img.width(), img.height());
    if w < 16 || h < 16 {
        return Err(Error::param(format!(
            "pattern fit: frame {w} x {h} px is too small (16 x 16 at least)"
        )));
    }
    let (cw, ch) = (w.min(1024), h.min(1024));
    let (x0, y0) = ((w - cw) / 2, (h - ch) / 2);
    let d = img.data();
    let at = |x: usize, y: usize| f64::from(d[y * w + x]);
    let (mut n, mut s1) = (0.0, 0.0);
    for y in y0..y0 + ch {
        for x in x0..x0 + cw {
            s1 += at(x, y);
            n += 1.0;
        }
    }
    let mean = s1 / n;
    let (mut s2, mut s3) = (0.0, 0.0);
    for y in y0..y0 + ch {
        for x in x0..x0 + cw {
            let e = at(x, y) - mean;
            s2 += e * e;
            s3 += e * e * e;
        }
    }
    let var = s2 / n;
    let (mut g2, mut ng) = (0.0, 0.0);
    for y in y0 + 1..y0 + ch - 1 {
        for x in x0 + 1..x0 + cw - 1 {
            let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
            let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
            g2 += gx * gx + gy * gy;
            ng += 1.0;
        }
    }
    if !(var > 1e-10) || !var.is_finite() {
        return Err(Error::Measurement(
            "pattern fit: the frame has no texture (constant intensity)".into(),
        ));
    }
    Ok(PatternStats {
        mean,
        std: var.sqrt(),
        skewness: s3 / n / var.powf(1.5),
        gradient_ratio: g2 / ng / var,
    })
}

/// `Ein(x) = ∫₀ˣ (1 − e^{−t})/t dt` (power series; x ≤ 30).
fn ein(x: f64) -> f64 {
    let (mut term, mut sum) = (1.0, 0.0);
    for k in 1..200 {
        term *= x / k as f64; // x^k / k!
        let t = term / k as f64;
        sum += if k % 2 == 1 { t } else { -t };
        if t.abs() < 1e-17 * sum.abs().max(1e-300) {
            break;
        }
    }
    sum
}

/// `q_k = E_a[Ein(k·a)]` for a uniform in [0.5, 1.5] (Simpson, 64 intervals).
fn q(k: f64) -> f64 {
    let n = 64;
    let h = 1.0 / n as f64;
    (0..=n)
        .map(|i| {
            let wgt = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            wgt * ein(k * (0.5 + i as f64 * h))
        })
        .sum::<f64>()
        * h
        / 3.0
}

/// Moments `E[Z]`, `E[Z²]`, `E[Z³]` of `Z = e^{−S}` at coverage c.
fn z_moments(c: f64) -> [f64; 3] {
    [
        (-c * q(1.0)).exp(),
        (-c * q(2.0)).exp(),
        (-c * q(3.0)).exp(),
    ]
}

/// Skewness of I (bright blobs) at coverage c, and the std of Z.
fn model_skew(c: f64) -> (f64, f64) {
    let [m1, m2, m3] = z_moments(c);
    let var = (m2 - m1 * m1).max(1e-300);
    (
        -(m3 - 3.0 * m1 * m2 + 2.0 * m1.powi(3)) / var.powf(1.5),
        var.sqrt(),
    )
}

/// Coverage whose model skewness is `target` (bisection on ln c over [0.02, 20]).
fn coverage_for_skew(target: f64) -> f64 {
    let (mut lo, mut hi) = (0.02f64.ln(), 20f64.ln());
    // skewness decreases with coverage
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if model_skew(mid.exp()).0 > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// A fitted speckle model and the statistics it matches.
#[derive(Clone, Debug, Serialize)]
pub struct SpeckleFit {
    pub params: SpeckleParams,
    pub frame: PatternStats,
    /// Statistics of a pattern rendered with `params` (the last check).
    pub rendered: PatternStats,
}

fn render_stats(p: &SpeckleParams) -> Result<PatternStats> {
    let n = 320usize;
    let m = 8.0 * p.sigma + 4.0;
    let pat = SpecklePattern::random(p, [-m, -m, n as f64 + m, n as f64 + m])?;
    let img = render(&pat, &Deformation::translation(0.0, 0.0), n, n, 4)?;
    pattern_stats(&img)
}

/// Fits blob σ, coverage and the low/high intensities of the speckle model to a frame (module
/// docs). Blobs are taken brighter than the background.
pub fn fit_speckle(frame: &Image) -> Result<SpeckleFit> {
    let st = pattern_stats(frame)?;
    let base = SpeckleParams::default();
    let mut skew_target = st.skewness;
    let mut sigma = (1.0 / st.gradient_ratio).sqrt().clamp(0.3, 50.0);
    let mut contrast_scale = 1.0;
    let mut params = base.clone();
    let mut rendered = st;
    for round in 0..4 {
        let c = coverage_for_skew(skew_target).clamp(0.02, 20.0);
        let (_, zstd) = model_skew(c);
        let [m1, _, _] = z_moments(c);
        let contrast = (contrast_scale * st.std / zstd).min(1.0);
        let low = (st.mean - contrast * (1.0 - m1)).clamp(0.0, 1.0);
        let high = (low + contrast).clamp(0.0, 1.0);
        params = SpeckleParams {
            sigma,
            coverage: c,
            low,
            high,
            ..base.clone()
        };
        if round == 3 {
            break;
        }
        rendered = render_stats(&params)?;
        // correct each quantity by the frame / rendered ratio of its statistic
        sigma = (sigma * (rendered.gradient_ratio / st.gradient_ratio).sqrt()).clamp(0.3, 50.0);
        contrast_scale *= st.std / rendered.std;
        skew_target += st.skewness - rendered.skewness;
    }
    params.validate()?;
    Ok(SpeckleFit {
        params,
        frame: st,
        rendered,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row whose time and seven metric values are given (everything else default-like).
    fn row_of(time: f64, e: [f64; 7], is_default: bool, step: usize) -> Row {
        Row {
            factor: "test".into(),
            subset_px: 15,
            step_px: step,
            strain_window: 5,
            strain_order: 3,
            interp: Kernel::CubicBSpline,
            prefilter_sigma_px: 0.7,
            tolerance_px: 1e-3,
            shape_order: 1,
            vsg_px: 43.0,
            is_default,
            grid_points: 100,
            valid_fraction: 1.0,
            time_correlate_s: time,
            time_strain_s: 0.0,
            time_per_frame_s: time,
            points_per_s: 100.0 / time,
            disp_bias_px: e[0],
            disp_noise_05_px: e[1],
            disp_noise_2_px: e[2],
            disp_converge_px: e[3],
            strain_bias_ustrain: 0.0,
            strain_noise_ustrain: e[4],
            layer_peak_err_pct: e[5],
            min_period_strain_px: e[6],
            min_period_disp_px: f64::NAN,
        }
    }

    #[test]
    fn joint_check_needs_every_error_at_most_the_defaults() {
        let d = [1.0; 7];
        let mut worse_conv = d;
        worse_conv[3] = 5.0;
        let mut better = d;
        better[1] = 0.5;
        let mut unmeasured = d;
        unmeasured[6] = f64::NAN;
        // a faster row worse on one error does not count; NaN where the defaults are finite
        // does not count either
        let rows = vec![
            row_of(1.0, d, true, 7),
            row_of(0.5, worse_conv, false, 7),
            row_of(0.6, unmeasured, false, 7),
        ];
        let j = joint_check(&rows, true).unwrap();
        assert!(j.check.on_front && j.check.time_gap == 1.0 && j.check.best_row == Some(0));
        assert_eq!(j.metrics.len(), 7);
        // a faster row at <= every error: gap 1/0.8; at another step it only counts over all
        let rows = vec![
            row_of(1.0, d, true, 7),
            row_of(0.8, better, false, 7),
            row_of(0.5, d, false, 15),
        ];
        let j = joint_check(&rows, true).unwrap();
        assert!(!j.check.on_front && j.check.time_gap == 2.0 && j.check.best_row == Some(2));
        assert!(!j.check.on_front_same_step && j.check.time_gap_same_step == 1.25);
        assert_eq!(j.check.best_row_same_step, Some(1));
        // an error the defaults lack is not compared
        let mut nd = d;
        nd[0] = f64::NAN;
        let mut fast = d;
        fast[0] = 9.0;
        let rows = vec![row_of(1.0, nd, true, 7), row_of(0.5, fast, false, 7)];
        let j = joint_check(&rows, true).unwrap();
        assert_eq!(j.metrics.len(), 6);
        assert_eq!(j.check.best_row, Some(1));
        // no default row: no check
        assert!(joint_check(&[row_of(1.0, d, false, 7)], true).is_none());
    }

    #[test]
    fn distance_to_the_fixed_point_is_the_99th_percentile() {
        use crate::field::{Grid, Point, Status, Warp};
        let grid = Grid {
            x0: 0,
            y0: 0,
            nx: 200,
            ny: 1,
            step: 1,
        };
        let pt = |u: f64, v: f64| Point {
            warp: Warp::translation(u, v),
            zncc: 1.0,
            iterations: 1,
            status: Status::Ok,
            sigma_u: f64::NAN,
            sigma_v: f64::NAN,
        };
        let a = Field {
            grid,
            points: (0..200).map(|_| pt(0.0, 0.0)).collect(),
        };
        // distances k·1e-4 (k = 0..199) in u or v alternately; point 0 invalid in b
        let mut b = Field {
            grid,
            points: (0..200)
                .map(|k| {
                    let e = k as f64 * 1e-4;
                    if k % 2 == 0 {
                        pt(-e, 0.5 * e)
                    } else {
                        pt(0.25 * e, e)
                    }
                })
                .collect(),
        };
        b.points[0] = Point::invalid(Status::Diverged);
        // 199 valid distances 1..=199 (x 1e-4): index round(198 · 0.99) = 196 → 197e-4
        assert!((distance_p99(&a, &b) - 197e-4).abs() < 1e-15);
        let few = Field {
            grid,
            points: b
                .points
                .iter()
                .take(5)
                .copied()
                .chain((5..200).map(|_| Point::invalid(Status::Diverged)))
                .collect(),
        };
        assert!(distance_p99(&a, &few).is_nan());
    }

    #[test]
    fn ein_matches_known_values() {
        // Ein(1) = γ + ln 1 + E1(1) = 0.5772156649 + 0.2193839344
        assert!((ein(1.0) - 0.796_599_599_3).abs() < 1e-9);
        assert!((ein(1e-3) - (1e-3 - 0.25e-6)).abs() < 1e-10);
    }

    #[test]
    fn names_parse_back() {
        for k in [
            Kernel::CubicBSpline,
            Kernel::QuinticBSpline,
            Kernel::Bilinear,
        ] {
            assert_eq!(kernel_from_name(kernel_name(k)), Some(k));
        }
        assert_eq!(kernel_from_name("lanczos"), None);
        for c in CaseKind::ALL {
            assert_eq!(c.name().parse::<CaseKind>().unwrap(), c);
        }
        assert!("Noise".parse::<CaseKind>().is_ok() && "rotation".parse::<CaseKind>().is_err());
    }

    #[test]
    fn resolved_period_interpolates_the_crossing() {
        let r = [(40.0, 0.5), (60.0, 0.8), (100.0, 1.0), (200.0, 1.0)];
        // crossing between 60 (0.8) and 100 (1.0): 60 + 0.1/0.2·40 = 80
        assert!((resolved_period(&r) - 80.0).abs() < 1e-9);
        assert!(resolved_period(&[(40.0, 0.5), (200.0, 0.6)]).is_nan());
        assert_eq!(resolved_period(&[(40.0, 0.95), (200.0, 1.0)]), 40.0);
    }
}
