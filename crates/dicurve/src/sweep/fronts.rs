//! Where the defaults sit on the time–error trade-off: per metric, on the Pareto front of its
//! (time, error) points ([`front_checks`]), and against all errors at once ([`joint_check`]).
//!
//! The front and the gap are [`crate::stats::pareto_front`] and [`crate::stats::front_gap`]
//! (time and error both minimised). Each check is made twice: over all rows, and over the rows
//! at the default step only (the step changes the point density, not the per-point error).

use crate::correlate::CorrelateOptions;
use crate::stats::{front_gap, pareto_front};
use serde::Serialize;

use super::{Metric, Row, METRICS};

/// Where the defaults sit relative to the front of one metric.
#[derive(Clone, Debug, Serialize)]
pub struct FrontCheck {
    /// The metric ([`Metric::key`], or [`JOINT`]).
    pub metric: &'static str,
    /// True when the defaults are on the front.
    pub on_front: bool,
    /// Default time / least time of a front point at equal or lower error.
    pub time_gap: f64,
    /// That front point's row.
    pub best_row: Option<usize>,
    /// The same among the rows at the default step only (step changes the point density, not
    /// the per-point displacement error).
    pub on_front_same_step: bool,
    /// [`FrontCheck::time_gap`] among the rows at the default step.
    pub time_gap_same_step: f64,
    /// [`FrontCheck::best_row`] among the rows at the default step.
    pub best_row_same_step: Option<usize>,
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
            let step = CorrelateOptions::DEFAULT.step;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strain::StrainOptions;

    /// A row whose time and seven metric values are given (everything else default-like).
    fn row_of(time: f64, e: [f64; 7], is_default: bool, step: usize) -> Row {
        let (c, s) = (CorrelateOptions::DEFAULT, StrainOptions::DEFAULT);
        Row {
            factor: "test".into(),
            subset_px: c.subset,
            step_px: step,
            strain_window: s.window,
            strain_order: s.order,
            interp: c.kernel,
            prefilter_sigma_px: c.prefilter_px(),
            tolerance_px: c.tolerance,
            shape_order: usize::from(c.shape_order),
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
}
