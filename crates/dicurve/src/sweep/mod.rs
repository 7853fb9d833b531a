//! Run time versus error of the DIC settings, measured on analytic images.
//!
//! **Design of the sweep.** The full product of the settings is too large, so the grid varies one
//! factor at a time around the defaults (subset, step, interpolation, Gaussian pre-filter σ,
//! convergence tolerance, strain window, strain order) plus the two pairs that interact:
//! subset x step (both set the spatial resolution and the point count) and strain window x order
//! (together they set the strain filter). Every strain setting reuses the default correlation.
//! The shape function is varied too (order 1, the default, and order 2).
//!
//! **Levels and the defaults row** ([`grid`]). Every row is a variation of the defaults
//! ([`crate::correlate::CorrelateOptions::DEFAULT`], [`StrainOptions::DEFAULT`]: subset 15 px,
//! step 7 px, cubic B-spline, pre-filter σ 0.7 px, tolerance 1e-3 px, shape order 1, strain
//! window 5, order 3), so the default level of every factor is always measured, whether or not
//! a factor's list holds it: the defaults row is always there, a level equal to the default adds
//! no row of its own, and every other level adds one row (subset x step and window x order cross
//! their non-default levels, window x order with the default levels added). [`expected_rows`]
//! counts them.
//!
//! **Selected cases** ([`SweepGrid::cases`], [`CaseKind`], [`cases`]): only the selected cases
//! are rendered and measured; the metrics of the others are NaN in every row, absent from the
//! summary's tables, front checks and charts. With no strain case (`strain`, `layer`, `sine`)
//! selected the strain window and order are not swept (no strain rows) and the strain time is
//! NaN. The timing frame (the 0.5 %-noise translation) is always rendered and timed; when
//! `noise` is not selected it is correlated once more per setting, untimed, to count its valid
//! points, and its errors are not reported.
//!
//! **Measures** ([`metrics`]): displacement bias and noise, strain bias and noise, the
//! boundary-layer peak error, the smallest sinusoid period resolved, the distance from the
//! solver's fixed point, and the run time: the least over interleaved timing rounds (each round
//! runs every setting once, so load from other processes falls evenly on all settings, and the
//! least time is the one least disturbed by it).
//!
//! **Fronts** ([`fronts`]): where the defaults sit on the Pareto front of each metric's
//! (time, error) points ([`crate::stats::pareto_front`]) and against all errors at once.
//!
//! **Outputs**: [`sweep_csv`] and [`summary_markdown`] ([`summary`]), the PNG [`charts()`]
//! ([`mod@charts`]), all written into a folder by [`write_outputs`] ([`outputs`]). A speckle
//! model fitted to a real frame (`dicurve sweep --like`) is [`crate::synth::fit`].

mod case_kind;
pub(crate) mod cases;
pub(crate) mod charts;
pub(crate) mod fronts;
pub(crate) mod grid;
pub(crate) mod metrics;
pub(crate) mod outputs;
pub(crate) mod summary;

pub use case_kind::CaseKind;
pub use charts::{charts, FACTORS};
pub use fronts::{front_checks, joint_check, FrontCheck, JointCheck, JOINT};
pub use grid::{expected_rows, SweepGrid};
pub use metrics::{Metric, Row, CONVERGED_MAX_ITERATIONS, CONVERGED_TOLERANCE, METRICS};
pub use outputs::{file_names, write_outputs};
pub use summary::{summary_markdown, sweep_csv, CSV_COLUMNS};

use crate::error::{Error, Result};
use crate::strain::StrainOptions;
use serde::Serialize;
use std::time::Instant;

use cases::render_frames;
use grid::{corr_settings, strain_settings};
use metrics::{measure_correlation, row, strain_of};

/// The sweep's result.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    /// The grid measured.
    pub grid: SweepGrid,
    /// One row per measured setting, the defaults first.
    pub rows: Vec<Row>,
    /// Worker threads the correlations ran on.
    pub threads: usize,
    /// Wall-clock time of the whole sweep (s).
    pub elapsed_s: f64,
    /// Settings that could not be measured and why.
    pub not_available: Vec<String>,
    /// The defaults against the front of each metric that has a value ([`front_checks`]).
    pub front: Vec<FrontCheck>,
    /// The defaults against every measured error at once ([`joint_check`]).
    pub joint: Option<JointCheck>,
}

/// Runs the sweep of `g` (validated first): renders the cases, measures every setting, times
/// the settings over interleaved rounds and checks the defaults against the fronts;
/// `progress` receives one line per measured setting and per timing round.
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
    let sd = StrainOptions::DEFAULT;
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
            cs.opts
                .prefilter_sigma
                .map_or(crate::correlate::AUTO.to_string(), |s| s.to_string()),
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
            frames.correlate(timing, &cs.opts)?;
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
