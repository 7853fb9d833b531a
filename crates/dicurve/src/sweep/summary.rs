//! The sweep's text outputs: `sweep.csv` ([`sweep_csv`], one line per row, units in the column
//! names, `NaN` where not measured) and `summary.md` ([`summary_markdown`]: the table of rows
//! with the metric columns of the cases run, where the defaults sit on each front and against
//! all errors at once, and what was not measured and why).
//!
//! Numbers in `sweep.csv` are `{:.6e}` (the valid fraction `{:.4}`, settings as given); in
//! `summary.md` times are in ms and kilo-points per second, errors to a fixed number of
//! decimals per column, `–` where not finite.

use crate::correlate::CorrelateOptions;

use super::{CaseKind, Metric, Row, SweepReport, JOINT, METRICS};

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

/// The subset, step, strain window and order, kernel and pre-filter σ of a row, as both
/// outputs write them.
fn setting_cells(r: &Row) -> [String; 6] {
    [
        r.subset_px.to_string(),
        r.step_px.to_string(),
        r.strain_window.to_string(),
        r.strain_order.to_string(),
        r.interp.name().to_string(),
        r.prefilter_sigma_px.to_string(),
    ]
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
        let mut cells = vec![r.factor.clone()];
        cells.extend(setting_cells(r));
        cells.extend([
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
        ]);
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
        let mut cells = vec![name];
        cells.extend(setting_cells(r));
        cells.extend([
            format!("{:e}", r.tolerance_px),
            r.vsg_px.to_string(),
            f(1e3 * time(r), 0),
            f(1e-3 * r.points_per_s, 0),
        ]);
        cells.extend(columns.iter().map(|c| f((c.2)(r), c.3)));
        s.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    if !rep.front.is_empty() {
        let step = CorrelateOptions::DEFAULT.step;
        s.push_str(&format!(
            "\n| metric | defaults on the front | time gap (default / fastest front point at ≤ its \
             error) | that point | on the front among step-{step} rows | gap among step-{step} \
             rows | that point |\n|---|---|---|---|---|---|---|\n",
        ));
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
                    r.interp.name(),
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
