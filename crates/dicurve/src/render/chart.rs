//! Log-log scatter charts drawn into an RGB buffer and encoded as PNG (no plotting crate).
//!
//! Both axes are logarithmic: a value v maps to pixel `x0 + (ln v − ln v_min)/(ln v_max − ln v_min)·W`
//! (y upwards), the range being the positive finite data padded by 8 % of its log span on each
//! side (at least a factor 2 overall). Ticks sit at `m·10^k` with m ∈ {1, 2, 5} (m = 1 only when
//! the range spans more than two decades). Non-positive or non-finite values are not drawn.
//! Points marked as on the Pareto front are joined by a staircase in increasing x (the region the
//! front dominates lies above and to its right) and ringed in black; highlighted points get a
//! red ring. Text uses the 5 x 7 bitmap font ([`crate::render::font`]), upper case; the y label is drawn
//! rotated by 90°.

use crate::error::{Error, Result};
use crate::render::axis::{log_label, log_ticks};
use crate::render::font::{draw_text, text_height, text_width};

/// A named colour group of points.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (drawn upper case).
    pub name: String,
    /// Fill colour of its points (RGB).
    pub colour: [u8; 3],
}

/// One point of a chart.
#[derive(Clone, Copy, Debug)]
pub struct ChartPoint {
    /// Value on the x axis (drawn only when positive and finite).
    pub x: f64,
    /// Value on the y axis (drawn only when positive and finite).
    pub y: f64,
    /// Index into [`Chart::series`].
    pub series: usize,
    /// On the Pareto front: joined by the staircase and ringed in black.
    pub front: bool,
    /// Ringed in red and named by [`Chart::highlight_label`] in the legend.
    pub highlight: bool,
}

/// A log-log scatter chart.
#[derive(Clone, Debug)]
pub struct Chart {
    /// Title above the plot (drawn upper case).
    pub title: String,
    /// Label under the x axis (drawn upper case).
    pub x_label: String,
    /// Label beside the y axis (drawn upper case, rotated to read bottom to top).
    pub y_label: String,
    /// The colour groups; only those with a drawn point appear in the legend.
    pub series: Vec<Series>,
    /// The points, drawn in this order.
    pub points: Vec<ChartPoint>,
    /// Legend text of the highlighted points.
    pub highlight_label: String,
}

/// Width of the rendered chart (px).
pub const WIDTH: usize = 960;
/// Height of the rendered chart (px).
pub const HEIGHT: usize = 600;
const LEFT: usize = 120;
const RIGHT: usize = 660;
const TOP: usize = 50;
const BOTTOM: usize = 520;
const SCALE: usize = 2;

/// A distinguishable palette (Tableau 10).
pub(crate) const PALETTE: [[u8; 3]; 11] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [23, 190, 207],
    [188, 189, 34],
    [127, 127, 127],
    [0, 0, 128],
    [214, 39, 40],
];

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Canvas {
            w,
            h,
            rgb: vec![255; 3 * w * h],
        }
    }
    fn put(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let k = 3 * (y as usize * self.w + x as usize);
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }
    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3], thick: i64) {
        let n = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            for d in 0..thick {
                for e in 0..thick {
                    self.put(x.round() as i64 + d, y.round() as i64 + e, c);
                }
            }
        }
    }
    fn disc(&mut self, (x, y): (f64, f64), r: f64, c: [u8; 3]) {
        let ri = r.ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                if ((dx * dx + dy * dy) as f64) <= r * r {
                    self.put(x.round() as i64 + dx, y.round() as i64 + dy, c);
                }
            }
        }
    }
    fn ring(&mut self, (x, y): (f64, f64), r: f64, width: f64, c: [u8; 3]) {
        let ri = (r + width).ceil() as i64;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let d = ((dx * dx + dy * dy) as f64).sqrt();
                if d >= r && d <= r + width {
                    self.put(x.round() as i64 + dx, y.round() as i64 + dy, c);
                }
            }
        }
    }
    fn text(&mut self, (x, y): (usize, usize), s: &str, c: [u8; 3]) {
        draw_text(&mut self.rgb, self.w, self.h, (x, y), s, SCALE, c);
    }
    /// Text rotated by 90° counter-clockwise (reads bottom to top), its left end at `(x, y_bottom)`.
    fn text_up(&mut self, (x, y_bottom): (usize, usize), s: &str, c: [u8; 3]) {
        let (tw, th) = (text_width(s, SCALE), text_height(SCALE));
        let mut tmp = vec![255u8; 3 * tw * th];
        draw_text(&mut tmp, tw, th, (0, 0), s, SCALE, c);
        for ty in 0..th {
            for tx in 0..tw {
                let k = 3 * (ty * tw + tx);
                if tmp[k..k + 3] != [255, 255, 255] {
                    self.put(
                        (x + ty) as i64,
                        y_bottom as i64 - tx as i64,
                        [tmp[k], tmp[k + 1], tmp[k + 2]],
                    );
                }
            }
        }
    }
}

/// Log range of the positive finite values, padded.
fn log_range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite() && *x > 0.0) {
        lo = lo.min(x.ln());
        hi = hi.max(x.ln());
    }
    if !lo.is_finite() {
        return None;
    }
    let span = (hi - lo).max(2f64.ln());
    let mid = 0.5 * (hi + lo);
    let half = 0.5 * span * 1.16;
    Some((mid - half, mid + half))
}

/// Draws the chart; returns the RGB buffer (WIDTH x HEIGHT).
pub(crate) fn render_rgb(chart: &Chart) -> Vec<u8> {
    let mut cv = Canvas::new(WIDTH, HEIGHT);
    let black = [0, 0, 0];
    let grey = [215, 215, 215];
    let xr = log_range(chart.points.iter().map(|p| p.x)).unwrap_or((0.0, 1.0));
    let yr = log_range(chart.points.iter().map(|p| p.y)).unwrap_or((0.0, 1.0));
    let (pw, ph) = ((RIGHT - LEFT) as f64, (BOTTOM - TOP) as f64);
    let px = |v: f64| LEFT as f64 + (v.ln() - xr.0) / (xr.1 - xr.0) * pw;
    let py = |v: f64| BOTTOM as f64 - (v.ln() - yr.0) / (yr.1 - yr.0) * ph;
    // grid and ticks
    for t in log_ticks(xr) {
        let x = px(t);
        cv.line((x, TOP as f64), (x, BOTTOM as f64), grey, 1);
        cv.line((x, BOTTOM as f64), (x, BOTTOM as f64 + 6.0), black, 1);
        let s = log_label(t);
        let tw = text_width(&s, SCALE);
        cv.text(
            ((x as usize).saturating_sub(tw / 2), BOTTOM + 10),
            &s,
            black,
        );
    }
    for t in log_ticks(yr) {
        let y = py(t);
        cv.line((LEFT as f64, y), (RIGHT as f64, y), grey, 1);
        cv.line((LEFT as f64 - 6.0, y), (LEFT as f64, y), black, 1);
        let s = log_label(t);
        let tw = text_width(&s, SCALE);
        cv.text(
            (
                LEFT.saturating_sub(10 + tw),
                (y as usize).saturating_sub(text_height(SCALE) / 2),
            ),
            &s,
            black,
        );
    }
    // frame
    let (l, r, t, b) = (LEFT as f64, RIGHT as f64, TOP as f64, BOTTOM as f64);
    cv.line((l, t), (r, t), black, 2);
    cv.line((l, b), (r, b), black, 2);
    cv.line((l, t), (l, b), black, 2);
    cv.line((r, t), (r, b), black, 2);
    // labels
    let title = chart.title.to_uppercase();
    cv.text((LEFT, 18), &title, black);
    let xl = chart.x_label.to_uppercase();
    cv.text(
        (
            LEFT + (RIGHT - LEFT).saturating_sub(text_width(&xl, SCALE)) / 2,
            BOTTOM + 40,
        ),
        &xl,
        black,
    );
    let yl = chart.y_label.to_uppercase();
    cv.text_up(
        (
            12,
            (TOP + BOTTOM) / 2 + text_width(&yl, SCALE).min(BOTTOM - TOP) / 2,
        ),
        &yl,
        black,
    );
    // Pareto staircase
    let visible = |p: &&ChartPoint| p.x.is_finite() && p.y.is_finite() && p.x > 0.0 && p.y > 0.0;
    let mut front: Vec<&ChartPoint> = chart
        .points
        .iter()
        .filter(visible)
        .filter(|p| p.front)
        .collect();
    front.sort_by(|a, b| a.x.total_cmp(&b.x).then(b.y.total_cmp(&a.y)));
    for w in front.windows(2) {
        let (a, c) = ((px(w[0].x), py(w[0].y)), (px(w[1].x), py(w[1].y)));
        cv.line(a, (c.0, a.1), black, 2);
        cv.line((c.0, a.1), c, black, 2);
    }
    // points
    for p in chart.points.iter().filter(visible) {
        let c = chart.series.get(p.series).map_or(black, |s| s.colour);
        cv.disc((px(p.x), py(p.y)), 4.5, c);
    }
    for p in chart.points.iter().filter(visible) {
        let at = (px(p.x), py(p.y));
        if p.front {
            cv.ring(at, 6.0, 1.5, black);
        }
        if p.highlight {
            cv.ring(at, 10.0, 2.5, PALETTE[10]);
        }
    }
    // legend
    let lx = RIGHT + 25;
    let mut ly = TOP + 5;
    let step = text_height(SCALE) + 12;
    let used: Vec<bool> = (0..chart.series.len())
        .map(|k| chart.points.iter().filter(visible).any(|p| p.series == k))
        .collect();
    for (k, s) in chart.series.iter().enumerate().filter(|(k, _)| used[*k]) {
        let _ = k;
        cv.disc((lx as f64 + 6.0, ly as f64 + 7.0), 4.5, s.colour);
        cv.text((lx + 20, ly), &s.name.to_uppercase(), black);
        ly += step;
    }
    ly += 6;
    let (y0, y1) = (ly as f64 + 2.0, ly as f64 + 12.0);
    cv.line((lx as f64, y0), (lx as f64 + 6.0, y0), black, 2);
    cv.line((lx as f64 + 6.0, y0), (lx as f64 + 6.0, y1), black, 2);
    cv.line((lx as f64 + 6.0, y1), (lx as f64 + 12.0, y1), black, 2);
    cv.text((lx + 20, ly), "PARETO FRONT", black);
    ly += step;
    cv.ring((lx as f64 + 6.0, ly as f64 + 7.0), 6.0, 1.5, black);
    cv.text((lx + 20, ly), "ON THE FRONT", black);
    ly += step;
    cv.ring((lx as f64 + 6.0, ly as f64 + 7.0), 9.0, 2.5, PALETTE[10]);
    cv.text((lx + 24, ly), &chart.highlight_label.to_uppercase(), black);
    cv.rgb
}

/// The chart as an 8-bit RGB PNG.
pub(crate) fn render_png(chart: &Chart) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let rgb = render_rgb(chart);
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &rgb,
            WIDTH as u32,
            HEIGHT as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Encode {
            what: "chart PNG".into(),
            reason: e.to_string(),
        })?;
    Ok(out)
}
