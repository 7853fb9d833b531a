//! The report's inline SVG charts: a 720 x 380 px plot with linear axes, "nice" ticks
//! ([`crate::render::axis::linear_ticks`]; the y range always includes 0), data mapped to a
//! fixed plot box with y up, lines and/or markers per series, and a legend **under the plot**,
//! so that it never covers data (one row per named series, its swatch drawn as the series is:
//! line, dashes, marker). Marker series take turns in shape, so that series on the same points
//! all show: a hollow circle (r 5), a filled dot (r 2.5), a hollow square, a cross. Also used
//! for the chart of `dicurve resolution`.

use super::esc;
use crate::render::axis::{linear_label, linear_ticks};

/// A series on a chart.
pub struct Series<'a> {
    /// Legend text.
    pub name: &'a str,
    /// (x, y) in data units; non-finite points are left out.
    pub points: &'a [(f64, f64)],
    /// CSS colour.
    pub colour: &'a str,
    /// Joined by a line.
    pub line: bool,
    /// Drawn as circles.
    pub marker: bool,
    /// The line is dashed.
    pub dashed: bool,
    /// Half-widths of a band drawn around the line (shaded, one per point; empty for none),
    /// e.g. 2σ.
    pub band: &'a [f64],
}

/// The SVG of marker shape `k` (module docs) at `(x, y)`.
fn marker(k: usize, x: f64, y: f64, colour: &str) -> String {
    match k % 4 {
        0 => format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"5\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>"
        ),
        1 => format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"{colour}\"/>"),
        2 => format!(
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"8\" height=\"8\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\"/>",
            x - 4.0,
            y - 4.0
        ),
        _ => format!(
            "<path d=\"M{:.1},{:.1}l8,8m0,-8l-8,8\" stroke=\"{colour}\" stroke-width=\"1.5\"/>",
            x - 4.0,
            y - 4.0
        ),
    }
}

/// Height of one legend row under the plot (px).
const LEGEND_ROW: f64 = 18.0;

/// A chart as an `<svg>` element, its legend under the plot (module docs).
pub fn chart(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    chart_shaded(title, xlabel, ylabel, series, None)
}

/// [`chart`] with the x range `shade = (from, to, legend text)` shaded grey over the plot's
/// height (clipped to the axis), with its own legend row.
pub(crate) fn chart_shaded(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    shade: Option<(f64, f64, &str)>,
) -> String {
    let named = series.iter().filter(|s| !s.name.is_empty()).count() + usize::from(shade.is_some());
    let plot_h = 380.0;
    let (w, h) = (
        720.0,
        plot_h + LEGEND_ROW * named as f64 + if named > 0 { 6.0 } else { 0.0 },
    );
    let (l, r, t, b) = (80.0, 20.0, 30.0, 50.0);
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| {
            s.points.iter().enumerate().flat_map(move |(i, &(x, y))| {
                let b = s.band.get(i).copied().unwrap_or(0.0);
                let b = if b.is_finite() { b } else { 0.0 };
                [(x, y - b), (x, y + b)]
            })
        })
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let mut svg = format!(
        "<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" \
         font-family=\"sans-serif\" font-size=\"12\"><rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\
         <text x=\"{}\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">{}</text>",
        w / 2.0,
        esc(title)
    );
    if all.is_empty() {
        svg.push_str("<text x=\"360\" y=\"190\" text-anchor=\"middle\">no data</text></svg>");
        return svg;
    }
    let fold = |f: fn(&(f64, f64)) -> f64, init: f64, m: fn(f64, f64) -> f64| {
        all.iter().map(f).fold(init, m)
    };
    let (x0, x1, xt) = linear_ticks(
        fold(|p| p.0, f64::INFINITY, f64::min),
        fold(|p| p.0, f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1, yt) = linear_ticks(
        fold(|p| p.1, f64::INFINITY, f64::min).min(0.0),
        fold(|p| p.1, f64::NEG_INFINITY, f64::max),
    );
    let px = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let py = |y: f64| plot_h - b - (y - y0) / (y1 - y0) * (plot_h - t - b);
    for &x in &xt {
        svg.push_str(&format!(
            "<line x1=\"{0:.1}\" y1=\"{1}\" x2=\"{0:.1}\" y2=\"{2}\" stroke=\"#ddd\"/>\
             <text x=\"{0:.1}\" y=\"{3}\" text-anchor=\"middle\">{4}</text>",
            px(x),
            t,
            plot_h - b,
            plot_h - b + 16.0,
            linear_label(x)
        ));
    }
    for &y in &yt {
        svg.push_str(&format!(
            "<line x1=\"{0}\" y1=\"{1:.1}\" x2=\"{2}\" y2=\"{1:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{3}\" y=\"{4:.1}\" text-anchor=\"end\">{5}</text>",
            l,
            py(y),
            w - r,
            l - 6.0,
            py(y) + 4.0,
            linear_label(y)
        ));
    }
    svg.push_str(&format!(
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#333\"/>\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\
         <text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        w - l - r,
        plot_h - t - b,
        l + (w - l - r) / 2.0,
        plot_h - 10.0,
        esc(xlabel),
        t + (plot_h - t - b) / 2.0,
        esc(ylabel)
    ));
    // the legend's rows (named series only), under the plot
    let mut legend = String::new();
    let mut row = 0;
    if let Some((a, b, text)) = shade {
        let (xa, xb) = (px(a.max(x0).min(x1)), px(b.max(x0).min(x1)));
        if xb > xa {
            svg.push_str(&format!(
                "<rect x=\"{xa:.1}\" y=\"{t}\" width=\"{:.1}\" height=\"{}\" fill=\"#888\" \
                 fill-opacity=\"0.15\"/>",
                xb - xa,
                plot_h - t - b
            ));
        }
        let ly = plot_h + 6.0 + LEGEND_ROW * 0.5;
        row += 1;
        legend.push_str(&format!(
            "<rect x=\"{}\" y=\"{}\" width=\"24\" height=\"10\" fill=\"#888\" fill-opacity=\"0.3\"/>\
             <text x=\"{}\" y=\"{}\">{}</text>",
            l + 10.0,
            ly - 5.0,
            l + 44.0,
            ly + 4.0,
            esc(text)
        ));
    }
    let mut shape = 0;
    for s in series {
        let my_shape = shape;
        if s.marker {
            shape += 1;
        }
        let fin: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let banded: Vec<(f64, f64, f64)> = s
            .points
            .iter()
            .zip(s.band)
            .map(|(&(x, y), &b)| (x, y, b))
            .filter(|(x, y, b)| x.is_finite() && y.is_finite() && b.is_finite())
            .collect();
        if banded.len() > 1 {
            let upper = banded.iter().map(|&(x, y, b)| (x, y + b));
            let lower = banded.iter().rev().map(|&(x, y, b)| (x, y - b));
            let d: Vec<String> = upper
                .chain(lower)
                .map(|(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            svg.push_str(&format!(
                "<polygon fill=\"{}\" fill-opacity=\"0.2\" stroke=\"none\" points=\"{}\"/>",
                s.colour,
                d.join(" ")
            ));
        }
        if s.line && fin.len() > 1 {
            let d: Vec<String> = fin
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y)))
                .collect();
            svg.push_str(&format!(
                "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{} points=\"{}\"/>",
                s.colour,
                if s.dashed {
                    " stroke-dasharray=\"6 3\""
                } else {
                    ""
                },
                d.join(" ")
            ));
        }
        if s.marker {
            for &(x, y) in &fin {
                svg.push_str(&marker(my_shape, px(x), py(y), s.colour));
            }
        }
        if s.name.is_empty() {
            continue;
        }
        let ly = plot_h + 6.0 + LEGEND_ROW * (row as f64 + 0.5);
        row += 1;
        let lx0 = l + 10.0;
        if s.line || !s.marker {
            legend.push_str(&format!(
                "<line x1=\"{lx0}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{}\" stroke-width=\"2\"{}/>",
                lx0 + 24.0,
                s.colour,
                if s.dashed { " stroke-dasharray=\"6 3\"" } else { "" },
            ));
        }
        if s.marker {
            legend.push_str(&marker(my_shape, lx0 + 12.0, ly, s.colour));
        }
        legend.push_str(&format!(
            "<text x=\"{}\" y=\"{}\">{}</text>",
            lx0 + 34.0,
            ly + 4.0,
            esc(s.name)
        ));
    }
    svg.push_str(&legend);
    svg.push_str("</svg>");
    svg
}
