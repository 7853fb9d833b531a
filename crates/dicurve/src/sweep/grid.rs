//! The sweep's grid: the levels of each setting, the two presets, their validation, and the
//! settings (rows) a grid expands to.
//!
//! **Levels and the defaults row.** Every row is a variation of the defaults
//! ([`CorrelateOptions::DEFAULT`], [`StrainOptions::DEFAULT`]), so the default level of every
//! factor is always measured, whether or not a factor's list holds it: the defaults row is
//! always there, a level equal to the default adds no row of its own, and every other level adds
//! one row. Subset x step crosses their non-default levels; window x order crosses the levels
//! with the default window and order added, leaving out the default pair and the pairs whose fit
//! is not valid (listed as not measured). [`expected_rows`] counts the rows.
//!
//! **Errors.** [`SweepGrid::validate`] returns [`Error::InvalidParameter`] with the grid field
//! as key (`subsets`, `timing_rounds`, ...; `width` or `height` for the frame size), and a
//! message that starts with the name of the setting: the field, or `width x height` for the
//! frame size (`subsets: subset 4: must be odd, 7..61 px`, `timing_rounds 0: ...`), so that a
//! caller can put its own name for it in front.

use crate::correlate::CorrelateOptions;
use crate::error::{Error, Result};
use crate::image::interp::Kernel;
use crate::strain::StrainOptions;
use crate::synth::SpeckleParams;
use serde::Serialize;

use super::CaseKind;

/// The levels of each factor and the images they are measured on.
#[derive(Clone, Debug, Serialize)]
pub struct SweepGrid {
    /// Frame width (px, 100..=10000).
    pub width: usize,
    /// Frame height (px, 100..=10000).
    pub height: usize,
    /// Supersampling factor of the renderer per axis (>= 1).
    pub supersample: usize,
    /// The speckle pattern every case is rendered from.
    pub speckle: SpeckleParams,
    /// Subset sizes (px).
    pub subsets: Vec<usize>,
    /// Grid steps (px).
    pub steps: Vec<usize>,
    /// Strain windows (grid points).
    pub windows: Vec<usize>,
    /// Strain fit orders.
    pub orders: Vec<usize>,
    /// Interpolation kernels.
    pub kernels: Vec<Kernel>,
    /// Gaussian pre-filter σ (px; 0 = off).
    pub prefilters: Vec<f64>,
    /// Convergence tolerances (px).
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

/// The message of a parameter error without the "invalid parameter: " its Display adds.
fn message(e: Error) -> String {
    match e {
        Error::InvalidParameter { reason, .. } => reason,
        e => e.to_string(),
    }
}

/// Levels of the list `field`: at least one, none listed twice.
fn check_levels<T: PartialEq + std::fmt::Display>(field: &'static str, levels: &[T]) -> Result<()> {
    if levels.is_empty() {
        return Err(Error::setting(
            field,
            format!("{field}: needs at least one level"),
        ));
    }
    for (k, v) in levels.iter().enumerate() {
        if levels[..k].contains(v) {
            return Err(Error::setting(
                field,
                format!("{field}: {v} is listed twice"),
            ));
        }
    }
    Ok(())
}

/// Levels of a real-valued list: as [`check_levels`], and finite.
fn check_real_levels(field: &'static str, levels: &[f64]) -> Result<()> {
    if let Some(v) = levels.iter().find(|v| !v.is_finite()) {
        return Err(Error::setting(
            field,
            format!("{field}: {v} is not a finite number"),
        ));
    }
    check_levels(field, levels)
}

/// Each level checked by `f`, its error's message put after the list's name.
fn check_each<T: Copy>(
    field: &'static str,
    levels: &[T],
    f: impl Fn(T) -> Result<()>,
) -> Result<()> {
    levels.iter().try_for_each(|&v| {
        f(v).map_err(|e| Error::setting(field, format!("{field}: {}", message(e))))
    })
}

/// Each level set into the default correlation options by `set` and checked by their
/// [`CorrelateOptions::validate`], the error as [`check_each`] words it.
fn check_option<T: Copy>(
    field: &'static str,
    levels: &[T],
    set: impl Fn(&mut CorrelateOptions, T),
) -> Result<()> {
    check_each(field, levels, |v| {
        let mut o = CorrelateOptions::DEFAULT;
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

    /// Checks every level (module docs: the error's key is the grid field, its message starts
    /// with the setting's name). The correlation and strain levels are checked by the engine's
    /// own rules ([`CorrelateOptions::validate`], [`StrainOptions::validate`]); a window x order
    /// pair that is valid level by level but too small for its fit (3 x 3 at order 3) is no
    /// error: it is reported as not available.
    pub fn validate(&self) -> Result<()> {
        let side = |n: usize| (100..=10_000).contains(&n);
        if !side(self.width) || !side(self.height) {
            return Err(Error::setting(
                if side(self.width) { "height" } else { "width" },
                format!(
                    "width x height {}x{}: frames must be 100..10000 px on each side",
                    self.width, self.height
                ),
            ));
        }
        let (pixels, max) = (
            (self.width * self.height) as u64,
            crate::image::limits::max_pixels(),
        );
        if pixels > max {
            return Err(Error::setting(
                "width",
                format!(
                    "width x height {}x{}: {:.1} megapixels is over the limit of {} megapixels \
                     of every frame (each case holds two such frames); raise it with \
                     --max-megapixels",
                    self.width,
                    self.height,
                    pixels as f64 / 1e6,
                    max as f64 / 1e6
                ),
            ));
        }
        if self.supersample == 0 {
            return Err(Error::setting("supersample", "supersample 0: must be >= 1"));
        }
        if self.timing_rounds == 0 {
            return Err(Error::setting(
                "timing_rounds",
                "timing_rounds 0: at least one timing round is needed",
            ));
        }
        let names: Vec<&str> = self.cases.iter().map(|c| c.name()).collect();
        check_levels("cases", &names)?;
        check_levels("subsets", &self.subsets)?;
        check_option("subsets", &self.subsets, |o, v| o.subset = v)?;
        check_levels("steps", &self.steps)?;
        check_option("steps", &self.steps, |o, v| o.step = v)?;
        let kernels: Vec<&str> = self.kernels.iter().map(|k| k.name()).collect();
        check_levels("kernels", &kernels)?;
        check_real_levels("prefilters", &self.prefilters)?;
        if let Some(p) = self.prefilters.iter().find(|p| !(0.0..=5.0).contains(*p)) {
            return Err(Error::setting(
                "prefilters",
                format!("prefilters: σ {p} px is outside 0..5 px"),
            ));
        }
        check_option("prefilters", &self.prefilters, |o, v| {
            o.prefilter_sigma = Some(v)
        })?;
        check_real_levels("tolerances", &self.tolerances)?;
        check_option("tolerances", &self.tolerances, |o, v| o.tolerance = v)?;
        check_levels("shape_orders", &self.shape_orders)?;
        check_option("shape_orders", &self.shape_orders, |o, v| o.shape_order = v)?;
        // each level on its own: a window with the plainest fit, an order with the widest window
        check_levels("windows", &self.windows)?;
        check_each("windows", &self.windows, |window| {
            StrainOptions {
                window,
                order: 1,
                ..StrainOptions::DEFAULT
            }
            .validate()
        })?;
        check_levels("orders", &self.orders)?;
        check_each("orders", &self.orders, |order| {
            StrainOptions {
                window: 15,
                order,
                ..StrainOptions::DEFAULT
            }
            .validate()
        })?;
        check_real_levels("shifts", &self.shifts)?;
        if let Some(s) = self.shifts.iter().find(|s| s.abs() > 1.0) {
            return Err(Error::setting(
                "shifts",
                format!(
                    "shifts: {s} px is not sub-pixel (expected -1..1 px; the bias repeats with a \
                     period of 1 px)"
                ),
            ));
        }
        check_real_levels("periods", &self.periods)?;
        if let Some(p) = self.periods.iter().find(|&&p| p < 4.0) {
            return Err(Error::setting(
                "periods",
                format!("periods: {p} px is below 4 px"),
            ));
        }
        if !(self.band_width > 0.0 && self.band_width < self.height as f64) {
            return Err(Error::setting(
                "band_width",
                format!(
                    "band_width {}: must be > 0 and less than the frame height ({} px)",
                    self.band_width, self.height
                ),
            ));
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
        let kernels: Vec<&str> = self.kernels.iter().map(|k| k.name()).collect();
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

/// A correlation setting and the factor it varies.
pub(super) struct CorrSetting {
    /// The factor varied (the row's `factor`; `default` for the defaults).
    pub(super) factor: &'static str,
    pub(super) opts: CorrelateOptions,
}

/// The correlation settings of a grid: the defaults first, then each factor's non-default
/// levels in the order of [`super::FACTORS`].
pub(super) fn corr_settings(g: &SweepGrid) -> Vec<CorrSetting> {
    let base = CorrelateOptions::DEFAULT;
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
    for &p in g
        .prefilters
        .iter()
        .filter(|&&p| Some(p) != base.prefilter_sigma)
    {
        push(
            "prefilter",
            CorrelateOptions {
                prefilter_sigma: Some(p),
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
pub(super) fn strain_settings(g: &SweepGrid) -> (Vec<(&'static str, StrainOptions)>, Vec<String>) {
    let d = StrainOptions::DEFAULT;
    let (mut out, mut bad) = (Vec::new(), Vec::new());
    if !g.runs_strain() {
        return (out, bad);
    }
    for &w in &with_default(&g.windows, d.window) {
        for &o in &with_default(&g.orders, d.order) {
            let s = StrainOptions {
                window: w,
                order: o,
                ..StrainOptions::DEFAULT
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_names_parse_back() {
        for k in Kernel::ALL {
            assert_eq!(k.name().parse::<Kernel>(), Ok(k));
            assert_eq!(k.to_string(), k.name());
        }
        assert!("lanczos".parse::<Kernel>().is_err() && " cubic".parse::<Kernel>().is_err());
        for c in CaseKind::ALL {
            assert_eq!(c.name().parse::<CaseKind>().unwrap(), c);
        }
        assert!("Noise".parse::<CaseKind>().is_ok() && "rotation".parse::<CaseKind>().is_err());
    }

    #[test]
    fn errors_are_keyed_by_the_field_their_message_starts_with() {
        // (the key of the error, what spoils the quick grid)
        type Spoil = fn(&mut SweepGrid);
        let bad: [(&str, Spoil); 16] = [
            ("width", |g| g.width = 50),
            ("height", |g| g.height = 20_000),
            ("supersample", |g| g.supersample = 0),
            ("timing_rounds", |g| g.timing_rounds = 0),
            ("cases", |g| g.cases.clear()),
            ("subsets", |g| g.subsets = vec![4]),
            ("steps", |g| g.steps = vec![7, 7]),
            ("kernels", |g| g.kernels.clear()),
            ("prefilters", |g| g.prefilters = vec![9.0]),
            ("tolerances", |g| g.tolerances = vec![f64::NAN]),
            ("shape_orders", |g| g.shape_orders = vec![5]),
            ("windows", |g| g.windows = vec![4]),
            ("orders", |g| g.orders = vec![5]),
            ("shifts", |g| g.shifts = vec![2.5]),
            ("periods", |g| g.periods = vec![2.0]),
            ("band_width", |g| g.band_width = 0.0),
        ];
        for (key, spoil) in bad {
            let mut g = SweepGrid::quick();
            spoil(&mut g);
            let e = g.validate().unwrap_err();
            assert_eq!(e.key(), Some(key), "{e}");
            let Error::InvalidParameter { reason, .. } = &e else {
                panic!("{e}")
            };
            let name = match key {
                "width" | "height" => "width x height",
                k => k,
            };
            assert!(
                reason.starts_with(name) && !reason.contains("--"),
                "{reason}"
            );
        }
    }
}
