//! The sweep's PNG charts: for each metric, run time against the error on log-log axes, one
//! series (colour) per factor in [`FACTORS`] order (the defaults in black), the Pareto-front
//! points marked and the defaults ringed.

use crate::error::Result;
use crate::render::chart::{render_png, Chart, ChartPoint, Series, PALETTE};
use crate::stats::pareto_front;

use super::{Row, METRICS};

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

/// One chart per metric of [`METRICS`] that has a point to draw
/// ([`super::Metric::chartable`]; the metrics of cases not run have none): run time against the
/// error, the front marked and the defaults highlighted. Returns `(file name, PNG bytes)`.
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
