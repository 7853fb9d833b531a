//! The report's inline SVG charts: a 720 x 380 px plot with linear axes, "nice" ticks
//! ([`crate::render::axis::linear_ticks`]; the y range always includes 0), data mapped to a
//! fixed plot box with y up, lines and/or circle markers per series, and a legend. Also used for
//! the chart of `dicurve resolution`.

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

/// A chart as an `<svg>` element; the legend sits top left, or top right with `legend_right`.
pub fn chart(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    legend_right: bool,
) -> String {
    let (w, h) = (720.0, 380.0);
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
    let py = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
    for &x in &xt {
        svg.push_str(&format!(
            "<line x1=\"{0:.1}\" y1=\"{1}\" x2=\"{0:.1}\" y2=\"{2}\" stroke=\"#ddd\"/>\
             <text x=\"{0:.1}\" y=\"{3}\" text-anchor=\"middle\">{4}</text>",
            px(x),
            t,
            h - b,
            h - b + 16.0,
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
        h - t - b,
        l + (w - l - r) / 2.0,
        h - 10.0,
        esc(xlabel),
        t + (h - t - b) / 2.0,
        esc(ylabel)
    ));
    // the legend's rows (named series only), drawn last on a white box over the data
    let mut legend = String::new();
    let mut widest = 0usize;
    let mut row = 0;
    for s in series {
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
                svg.push_str(&format!(
                    "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"/>",
                    px(x),
                    py(y),
                    s.colour
                ));
            }
        }
        if s.name.is_empty() {
            continue;
        }
        let ly = t + 14.0 + 16.0 * row as f64;
        row += 1;
        let (lx0, anchor, tx) = if legend_right {
            (w - r - 40.0, "end", w - r - 46.0)
        } else {
            (l + 10.0, "start", l + 36.0)
        };
        widest = widest.max(s.name.chars().count());
        legend.push_str(&format!(
            "<line x1=\"{lx0}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{}\" stroke-width=\"2\"{}/>\
             <text x=\"{tx}\" y=\"{}\" text-anchor=\"{anchor}\">{}</text>",
            lx0 + 20.0,
            s.colour,
            if s.dashed { " stroke-dasharray=\"6 3\"" } else { "" },
            ly + 4.0,
            esc(s.name)
        ));
    }
    if row > 0 {
        // about 5.6 px a character at 12 px sans-serif, plus the swatch
        let width = 5.6 * widest as f64 + 40.0;
        let x = if legend_right {
            w - r - 20.0 - width
        } else {
            l + 6.0
        };
        svg.push_str(&format!(
            "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{width:.1}\" height=\"{:.1}\" fill=\"white\" \
             fill-opacity=\"0.85\"/>",
            t + 5.0,
            16.0 * row as f64 + 2.0
        ));
        svg.push_str(&legend);
    }
    svg.push_str("</svg>");
    svg
}
