//! What the sweep measures for each setting: the row it writes ([`Row`]), the error measures it
//! charts ([`Metric`], [`METRICS`]), and measuring them on the rendered cases.
//!
//! **Errors** (`ē` the mean and `σ` the standard deviation of the error over the valid points,
//! each taken over at least 10 points, NaN below):
//! - displacement bias `b = max_s max(|ē_u|, |ē_v|)` over the noise-free sub-pixel shifts;
//! - displacement noise `√((σ_u² + σ_v²)/2)` at 0.5 % and at 2 % image noise;
//! - strain noise `√((σ²_Exx + σ²_Eyy + σ²_Exy)/3)` and bias `max |ē|` on the uniform strain,
//!   against the exact Green–Lagrange strain;
//! - boundary-layer peak error `100·(max_y median_x E_yy − 3·e_far)/(3·e_far)` %, the median
//!   over the rows with at least half their points valid;
//! - smallest period resolved: the least-squares fit of `a·cos + b·sin + c` at the known
//!   frequency to `v_y` (strain) or to `v` (displacement); the amplitude ratio is `√(a² + b²)`
//!   over the true amplitude. The smallest resolved period is where the ratio crosses 0.9
//!   (≤ 10 % loss), linearly interpolated between the tested periods, scanning down from the
//!   longest; NaN when even the longest loses more than 10 %.
//!
//! **Run time** per frame is the least wall-clock time of correlating the 0.5 %-noise frame
//! over interleaved rounds (set by [`super::run_sweep`]), plus for strain the median strain time
//! over the strain cases; points per second is that frame's valid points over that time.
//!
//! **Convergence** is an error too: the solver stops when its update is below the tolerance,
//! so its result depends on where it started (the propagation path, the seed) by up to about
//! the tolerance. [`Row::disp_converge_px`] measures it as the distance from the fixed point
//! (the same setting run to [`CONVERGED_TOLERANCE`]); the sweep's other errors do not see it.

use crate::correlate::{CorrelateOptions, Correlation};
use crate::error::Result;
use crate::field::Field;
use crate::image::interp::Kernel;
use crate::stats::{self, median};
use crate::strain::{compute_strain, StrainField, StrainOptions, StrainStatus};
use crate::synth::Deformation;
use serde::Serialize;
use std::time::Instant;

use super::cases::{Case, Frames, Kind, LAYER_PEAK, SINE_STRAIN};
use super::CaseKind;

/// One measured setting (a CSV row).
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Which factor this row varies: `default`, `subset`, `step`, `subset x step`, `interp`,
    /// `prefilter`, `tolerance`, `shape order`, `strain window`, `strain order`, `window x order`.
    pub factor: String,
    /// Subset size (px).
    pub subset_px: usize,
    /// Grid step (px).
    pub step_px: usize,
    /// Strain window (grid points).
    pub strain_window: usize,
    /// Strain fit order.
    pub strain_order: usize,
    /// Interpolation kernel.
    pub interp: Kernel,
    /// Gaussian pre-filter σ (px; 0 = off).
    pub prefilter_sigma_px: f64,
    /// Convergence tolerance (px).
    pub tolerance_px: f64,
    /// Shape-function order (1 or 2).
    pub shape_order: usize,
    /// Virtual strain gauge of the strain window at this step and subset (px).
    pub vsg_px: f64,
    /// True for the defaults row (every setting at its default).
    pub is_default: bool,
    /// Points of the correlation grid.
    pub grid_points: usize,
    /// Share of valid points, the mean over the cases.
    pub valid_fraction: f64,
    /// Correlation time of the timing frame, the least over the rounds (s).
    pub time_correlate_s: f64,
    /// Strain time, the median over the strain cases (s; NaN without a strain case).
    pub time_strain_s: f64,
    /// Correlation plus strain time (s).
    pub time_per_frame_s: f64,
    /// Valid points of the timing frame per second of correlation.
    pub points_per_s: f64,
    /// Displacement bias: the largest |mean error| over the shifts (px).
    pub disp_bias_px: f64,
    /// Displacement noise at 0.5 % image noise (px).
    pub disp_noise_05_px: f64,
    /// Displacement noise at 2 % image noise (px).
    pub disp_noise_2_px: f64,
    /// Strain bias on the uniform strain, the largest |mean error| of a component (1e-6).
    pub strain_bias_ustrain: f64,
    /// Strain noise on the uniform strain (1e-6).
    pub strain_noise_ustrain: f64,
    /// Peak error of the boundary layer (%; signed).
    pub layer_peak_err_pct: f64,
    /// Smallest sinusoid period resolved in strain (px).
    pub min_period_strain_px: f64,
    /// Smallest sinusoid period resolved in displacement (px).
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
    /// error); [`super::charts()`] writes no chart otherwise.
    pub fn chartable(&self, rows: &[Row]) -> bool {
        self.points(rows)
            .iter()
            .any(|(_, (t, e))| t.is_finite() && e.is_finite() && *t > 0.0 && *e > 0.0)
    }

    /// The (time, error) points of this metric and the row index of each.
    pub fn points(&self, rows: &[Row]) -> Vec<(usize, (f64, f64))> {
        let d = StrainOptions::DEFAULT;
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

/// Fewest valid points a mean, standard deviation or sinusoid fit is taken over (NaN below);
/// only a tiny frame or a step near the frame size leaves fewer.
const MIN_POINTS: usize = 10;

/// [`stats::mean_std`] of at least [`MIN_POINTS`] values; NaN for fewer.
fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.len() < MIN_POINTS {
        return (f64::NAN, f64::NAN);
    }
    stats::mean_std(v)
}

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

/// The fitted amplitude of a sinusoid of `period` over its true `amplitude`; NaN with fewer than
/// [`MIN_POINTS`] points.
fn amplitude_ratio(pts: &[(f64, f64)], period: f64, amplitude: f64) -> f64 {
    if pts.len() < MIN_POINTS {
        f64::NAN
    } else {
        sine_amplitude(pts, period) / amplitude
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
pub(super) struct StrainMetrics {
    bias: f64,
    noise: f64,
    layer_peak_pct: f64,
    min_period: f64,
}

/// The strain errors of one strain setting from the strain fields of the strain cases.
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
                ratios.push((p, amplitude_ratio(&pts, p, SINE_STRAIN)));
            }
            _ => {}
        }
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    m.min_period = resolved_period(&ratios);
    m
}

/// Everything measured for one correlation setting.
pub(super) struct Measured {
    /// The correlation of each case, in the order of [`Frames::cases`].
    results: Vec<Correlation>,
    /// Median correlation time over the cases (s); the timing rounds replace it.
    pub(super) time_s: f64,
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
    pub(super) timing_valid: f64,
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
    stats::percentile(&mut d, 0.99)
}

/// Correlates every case with `opts` and measures the displacement errors (and, on the timing
/// frame, the distance to the fixed point).
pub(super) fn measure_correlation(frames: &Frames, opts: &CorrelateOptions) -> Result<Measured> {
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
        let c = frames.correlate(case, opts)?;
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
                let f = frames.correlate(case, &fixed)?;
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
                ratios.push((p, amplitude_ratio(&pts, p, amp)));
            }
            _ => {}
        }
        results.push(c);
    }
    if let Some(case) = &frames.timing_only {
        // not measured, only counted: the valid points of the timing frame
        let c = frames.correlate(case, opts)?;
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
pub(super) fn strain_of(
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

/// The row of a correlation and a strain setting with what was measured for them.
pub(super) fn row(
    factor: &str,
    opts: &CorrelateOptions,
    s: &StrainOptions,
    m: &Measured,
    sm: StrainMetrics,
    strain_s: f64,
) -> Row {
    let d = CorrelateOptions::DEFAULT;
    let is_default = *s == StrainOptions::DEFAULT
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
        // (an automatic pre-filter: the σ chosen on the first case)
        prefilter_sigma_px: m
            .results
            .first()
            .map_or(opts.prefilter_px(), |c| c.frames.prefilter.sigma_px),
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

#[cfg(test)]
mod tests {
    use super::*;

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
        let pt = |u: f64, v: f64| Point::from_warp(Warp::translation(u, v));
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
    fn resolved_period_interpolates_the_crossing() {
        let r = [(40.0, 0.5), (60.0, 0.8), (100.0, 1.0), (200.0, 1.0)];
        // crossing between 60 (0.8) and 100 (1.0): 60 + 0.1/0.2·40 = 80
        assert!((resolved_period(&r) - 80.0).abs() < 1e-9);
        assert!(resolved_period(&[(40.0, 0.5), (200.0, 0.6)]).is_nan());
        assert_eq!(resolved_period(&[(40.0, 0.95), (200.0, 1.0)]), 40.0);
    }
}
