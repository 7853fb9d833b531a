//! `report.html`: one self-contained page from plain data.
//!
//! Images are inline `data:image/png;base64,` URIs (base64 written here, RFC 4648 with
//! padding); charts are inline SVG drawn here: linear axes with "nice" ticks (1, 2, 5 x 10^k),
//! data mapped to a fixed plot box, y up. The page references no external resource (no
//! external scripts, fonts, style sheets or links), so a browser shows it offline; its one
//! script, the interactive section's ([`interactive`]), is inline and fetches nothing.

mod data;
pub mod embedded_data;
mod interactive;
pub mod resolution_chart;
pub(crate) mod svg_chart;

pub use data::{
    FrameMaps, FrameRow, KappaPoint, KappaRow, MapImage, MapLegend, MapPanel, NoiseTable,
    ProfilePlot, ProfileSeries, ReportData, ScaleBar, SideOverlay, SideSection,
};

use crate::error::Result;
use crate::output::number::fixed;
use svg_chart::{chart, Series};

/// The side frames' curvatures with σ against the model and the FE (nothing without rows).
fn kappa_table(h: &mut String, rows: &[KappaRow]) {
    if rows.is_empty() {
        return;
    }
    let fe = rows.iter().any(|r| r.fe.is_some());
    h.push_str(
        "<p>Each curvature carries its σ from the frame's own pixel noise (a bootstrap: the \
         frame measured again under 32 fresh draws of its noise); the residual's σ includes \
         the fit of α, which pulls the residuals toward zero. A difference within 2σ is \
         consistent. The σ covers the noise only: the scale, focus and lens are not in it.</p>\n\
         <table><tr><th>side frame</th><th>Φ0 (MV/m)</th><th>κ chord/dome ± σ (1/mm)</th>\
         <th>κ circle ± σ (1/mm)</th><th>κ − model ± σ (1/mm)</th><th>verdict</th>",
    );
    if fe {
        h.push_str("<th>κ FE (1/mm)</th><th>κ − FE ± σ (1/mm)</th><th>verdict</th>");
    }
    h.push_str("</tr>\n");
    let pm = |v: (f64, f64)| format!("{} ± {}", sig_at(v.0, v.1), sig(v.1));
    let diff = |d: &Option<crate::compare::verdict::Difference>| match d {
        Some(d) => (
            format!("{} ± {}", sig_at(d.value, d.sigma), sig(d.sigma)),
            d.phrase(),
        ),
        None => ("–".into(), "–".into()),
    };
    for r in rows {
        let (m, mv) = diff(&r.model);
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{m}</td><td>{mv}</td>",
            esc(&r.file),
            r.field.map_or("–".into(), |f| format!("{f:.2}")),
            pm(r.kappa),
            pm(r.circle),
        ));
        if fe {
            let (f, fv) = diff(&r.fe);
            h.push_str(&format!(
                "<td>{}</td><td>{f}</td><td>{fv}</td>",
                r.fe.map_or("–".into(), |d| sig_at(d.predicted, r.kappa.1)),
            ));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    for r in rows {
        if let Some(n) = &r.note {
            h.push_str(&format!(
                "<p class=\"note\">{}: {}</p>\n",
                esc(&r.file),
                esc(n)
            ));
        }
    }
}

/// Colours of the DIC curves of a profile chart, in turn.
const PALETTE: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#17becf",
];

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= ch.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// HTML-escapes text.
pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Two significant digits.
fn sig(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let d = (1 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.d$}")
}

/// `v` with as many decimals as [`sig`] gives its σ `s` (6 significant digits without a σ).
fn sig_at(v: f64, s: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if !(s.is_finite() && s > 0.0) {
        return crate::output::number::significant(v, 6);
    }
    let d = (1 - s.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.d$}")
}

/// `v` with `d` decimals, `–` when not finite.
fn num(v: f64, d: usize) -> String {
    fixed(v, d, "–")
}

/// Chart curves of `series`, in the palette's colours in turn (FE curves red and dashed).
fn curves(series: &[ProfileSeries], marker: bool) -> Vec<Series<'_>> {
    series
        .iter()
        .enumerate()
        .map(|(k, q)| Series {
            name: &q.name,
            band: &q.band,
            points: &q.points,
            colour: match (q.colour, q.fe) {
                (Some(c), _) => c,
                (None, true) => "#d62728",
                (None, false) => PALETTE[k % PALETTE.len()],
            },
            line: true,
            marker,
            dashed: q.fe,
        })
        .collect()
}

/// Table rows of escaped cells; the cells from column `first_numeric` on are right-aligned.
fn push_rows<'a>(h: &mut String, rows: impl Iterator<Item = &'a [String]>, first_numeric: usize) {
    for row in rows {
        h.push_str("<tr>");
        for (i, c) in row.iter().enumerate() {
            let class = if i >= first_numeric {
                " class=\"n\""
            } else {
                ""
            };
            h.push_str(&format!("<td{class}>{}</td>", esc(c)));
        }
        h.push_str("</tr>");
    }
}

/// Labels of a colour bar: `n` values from `lo` to `hi` times `factor`, with as many decimals
/// Round ticks of a colour bar over `lo..hi` (values times `factor`): the steps of 1, 2 or 5 x
/// 10^k of [`crate::render::axis::linear_ticks`] that fall inside the range, each with its
/// position along the bar (0 at `lo`, 1 at `hi`) and its label.
fn bar_ticks(lo: f64, hi: f64, factor: f64) -> Vec<(f64, String)> {
    let (a, b) = (factor * lo, factor * hi);
    let (a, b) = (a.min(b), a.max(b));
    if !(b > a) {
        return vec![(0.5, crate::render::axis::linear_label(a))];
    }
    let eps = 1e-9 * (b - a);
    crate::render::axis::linear_ticks(a, b)
        .2
        .into_iter()
        .filter(|v| *v >= a - eps && *v <= b + eps)
        .map(|v| ((v - a) / (b - a), crate::render::axis::linear_label(v)))
        .collect()
}

/// An SVG colour bar (viridis in 40 bands, high end on top) with round ticks; text in CSS px,
/// so it reads the same at any page size.
fn colour_bar_svg(lo: f64, hi: f64, factor: f64, label: &str) -> String {
    let (top, len) = (24.0, 200.0);
    let mut s = format!(
        "<svg class=\"bar\" width=\"96\" height=\"236\" role=\"img\" aria-label=\"{0}\">\
         <text x=\"2\" y=\"14\" font-size=\"13\">{0}</text>",
        esc(label)
    );
    // 40 bands, the high end on top
    const BANDS: usize = 40;
    let step = len / BANDS as f64;
    for b in 0..BANDS {
        let c = crate::render::strainmap::colour((b as f64 + 0.5) / BANDS as f64);
        s.push_str(&format!(
            "<rect x=\"4\" y=\"{:.2}\" width=\"18\" height=\"{:.2}\" fill=\"rgb({},{},{})\"/>",
            top + len - (b + 1) as f64 * step,
            step + 0.3,
            c[0],
            c[1],
            c[2]
        ));
    }
    s.push_str(&format!(
        "<rect x=\"4\" y=\"{top}\" width=\"18\" height=\"{len}\" fill=\"none\" stroke=\"#555\"/>"
    ));
    for (t, l) in bar_ticks(lo, hi, factor) {
        let y = top + len - len * t;
        s.push_str(&format!(
            "<line x1=\"22\" x2=\"27\" y1=\"{y}\" y2=\"{y}\" stroke=\"#333\"/>\
             <text x=\"30\" y=\"{:.1}\" font-size=\"12\">{}</text>",
            y + 4.0,
            esc(&l)
        ));
    }
    s.push_str("</svg>");
    s
}

/// One map with its legend beside it and its scale bar under it.
fn map_panel(p: &MapPanel) -> String {
    let legend = match &p.legend {
        MapLegend::ColourBar {
            lo,
            hi,
            factor,
            label,
        } => colour_bar_svg(*lo, *hi, *factor, label),
        MapLegend::Statuses(items) => {
            let total: usize = items.iter().map(|(_, _, k)| k).sum();
            let mut s = String::from("<div class=\"legend\">");
            for (name, css, k) in items {
                s.push_str(&format!(
                    "<div><span class=\"sw\" style=\"background:{}\"></span>{} {} ({:.1} %)</div>",
                    esc(css),
                    esc(name),
                    k,
                    100.0 * *k as f64 / total.max(1) as f64
                ));
            }
            s.push_str("</div>");
            s
        }
        MapLegend::None => String::from("<div class=\"legend\">no values</div>"),
    };
    let bar = p.scale_bar.map_or(String::new(), |b| {
        let mm = if b.mm >= 1.0 {
            format!("{:.0}", b.mm)
        } else {
            format!("{}", b.mm)
        };
        format!(
            "<div class=\"sbar\"><span style=\"width:{:.2}%\"></span> {mm} mm</div>",
            100.0 * b.share
        )
    });
    format!(
        "<figure class=\"panel\"><div class=\"mp\"><div class=\"pic\"><img alt=\"{0}\" \
         src=\"data:image/png;base64,{1}\">{bar}</div>{legend}</div><figcaption>{0}</figcaption>\
         </figure>",
        esc(&p.image.title),
        base64(&p.image.png)
    )
}

/// The point statuses that occur in any frame, in [`crate::field::Status::ALL`] order (names
/// this build does not know last, in order of appearance).
fn occurring_statuses(frames: &[FrameRow]) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for (n, k) in frames.iter().flat_map(|f| &f.status_counts) {
        if *k > 0 && !names.contains(n) {
            names.push(n.clone());
        }
    }
    let rank = |n: &String| {
        crate::field::Status::ALL
            .iter()
            .position(|s| s.name() == n)
            .unwrap_or(usize::MAX)
    };
    names.sort_by_key(rank); // stable: unknown names keep their order
    names
}

/// The side views: κ(s) chart, segment table, overlay thumbnails linking to the full pictures.
fn side_section(h: &mut String, sd: &SideSection) {
    let u = esc(&sd.length_unit);
    h.push_str("<h2 id=\"side\">Side views: curvature along the arc</h2>\n<p>");
    let spans: Vec<String> = sd
        .stiffeners
        .iter()
        .map(|[a, b]| {
            format!(
                "{}–{}",
                crate::output::number::sig4(*a),
                crate::output::number::sig4(*b)
            )
        })
        .collect();
    h.push_str(&esc(&format!(
        "κ(s) of each side frame against the arc length s from the clamp face, from a \
         parabola fitted over {} {} of arc around each point (a step in κ is spread over about \
         that length; within half of it from either end κ holds the last full window's value). \
         {}",
        crate::output::number::sig4(sd.kappa_window),
        sd.length_unit,
        if spans.is_empty() {
            "No stiffener segments are given ([side] stiffeners_mm in capture.toml).".to_string()
        } else {
            format!(
                "Stiffeners at {} {} from the clamp face.",
                spans.join(", "),
                sd.length_unit
            )
        }
    )));
    h.push_str("</p>\n");
    let s = curves(&sd.profiles, false);
    h.push_str(&chart(
        "κ(s)",
        &format!("arc length from the clamp face s ({u})"),
        &format!("curvature κ (1/{u})"),
        &s,
    ));
    h.push('\n');
    if !sd.segment_rows.is_empty() {
        h.push_str(&format!(
            "<p>Mean curvature (1/{u}) of each stiffener and of the strip between them (a circle \
             fitted to the centre line of the segment, half a strip thickness kept clear of its \
             ends).</p>\n<table><tr><th>file</th><th>V (kV)</th>"
        ));
        for hd in &sd.segment_heads {
            h.push_str(&format!("<th>{} {u}</th>", esc(hd)));
        }
        h.push_str("</tr>");
        push_rows(h, sd.segment_rows.iter().map(Vec::as_slice), 1);
        h.push_str("</table>\n");
    }
    if !sd.overlays.is_empty() {
        h.push_str(
            "<p>Overlays (click for the full picture): edges red and green, centre line yellow, \
             chord cyan, dome magenta, root blue, free end white; the orange comb's teeth are \
             proportional to κ(s), on the strip's convex side; white ticks mark the stiffener \
             ends.</p>\n<div class=\"thumbs\">",
        );
        for o in &sd.overlays {
            h.push_str(&format!(
                "<figure><a href=\"{}\"><img alt=\"{1}\" src=\"data:image/png;base64,{2}\"></a>\
                 <figcaption>{1}</figcaption></figure>",
                esc(&o.link),
                esc(&o.thumb.title),
                base64(&o.thumb.png)
            ));
        }
        h.push_str("</div>\n");
    }
}

/// The whole page.
pub fn render(d: &ReportData) -> Result<String> {
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>");
    h.push_str(&esc(&d.title));
    h.push_str(
        "</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1200px;color:#222}\
         table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;\
         text-align:left;font-size:13px}th{background:#eee}.failed{color:#b00;font-weight:bold}\
         .ok{color:#070}img{max-width:100%;border:1px solid #ccc}figure{margin:1em 0}\
         .warn{color:#a60}.maps{display:flex;gap:1em;align-items:flex-start;margin:1em 0}\
         .maps figure{margin:0;min-width:0}\
         .thumbs{display:flex;flex-wrap:wrap;gap:1em}\
         .maps{flex-wrap:wrap}.panel{flex:1 1 46%;margin:0;min-width:0}.mp{display:flex;gap:6px;\
         align-items:flex-start}.pic{flex:1 1 auto;min-width:0}.pic img{width:100%}\
         .legend{font-size:13px;line-height:1.6}.bar{flex:0 0 auto}.sbar{font-size:13px}\
         .sbar span{display:inline-block;height:6px;background:#222;vertical-align:middle}.thumbs figure{margin:0;width:360px}td.n{text-align:right}td.zero{color:#aaa}\
         .sw{display:inline-block;width:10px;height:10px;margin-right:4px;border:1px solid #666;\
         vertical-align:-1px}</style>\n</head>\n<body>\n",
    );
    h.push_str(&format!("<h1>{}</h1>\n", esc(&d.title)));
    let failed = d.frames.iter().filter(|f| f.status == "failed").count();
    h.push_str(&format!(
        "<p>{} frames, {} failed.</p>\n<table>",
        d.frames.len(),
        failed
    ));
    for (k, v) in &d.settings {
        h.push_str(&format!("<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(v)));
    }
    h.push_str("</table>\n");
    if !d.warnings.is_empty() {
        h.push_str("<h2>Warnings</h2>\n<ul>");
        for w in &d.warnings {
            h.push_str(&format!("<li class=\"warn\">{}</li>", esc(w)));
        }
        h.push_str("</ul>\n");
    }
    if let Some(n) = &d.noise {
        h.push_str("<h2 id=\"noise\">Noise floor</h2>\n<p>");
        h.push_str(&esc(&format!(
            "{} still(s) of the unloaded specimen ({}) correlated against the reference with the \
             analysis settings: the systematic part is the mean over the ok points, the random \
             part the standard deviation about it, the prediction the RMS of the points' own σ.",
            n.stills.len(),
            n.stills.join(", ")
        )));
        h.push_str(
            "</p>\n<table><tr><th>quantity</th><th>unit</th><th>systematic (mean)</th>\
                    <th>random (std)</th><th>predicted σ</th></tr>",
        );
        push_rows(&mut h, n.rows.iter().map(|r| r.as_slice()), 2);
        h.push_str("</table>\n");
        if let Some(m) = &n.map {
            h.push_str(&format!("<div class=\"maps\">{}</div>\n", map_panel(m)));
        }
    }
    if !d.specification.is_empty() {
        h.push_str(
            "<h2 id=\"specification\">Measurement specification</h2>\n<p>In the layout of the \
             iDICs Good Practices Guide: what is not given is said so, and every line names its \
             source.</p>\n<table><tr><th>part</th><th>item</th><th>value</th><th>source</th></tr>",
        );
        for row in &d.specification {
            h.push_str("<tr>");
            for c in row {
                h.push_str(&format!("<td>{}</td>", esc(c)));
            }
            h.push_str("</tr>");
        }
        h.push_str("</table>\n");
    }
    // curvature
    h.push_str("<h2 id=\"curvature\">Curvature versus nominal field</h2>\n");
    let cd: Vec<(f64, f64)> = d.measured.iter().map(|p| (p.field, p.chord_dome)).collect();
    let ci: Vec<(f64, f64)> = d.measured.iter().map(|p| (p.field, p.circle)).collect();
    let model_name = match &d.fit {
        Some((a, s, m)) => format!(
            "Timoshenko model ({m} width), fitted α = {a:.4} ± {}",
            sig(*s)
        ),
        None => "model".into(),
    };
    let mut series = vec![
        Series {
            name: "measured κ (chord/dome)",
            band: &[],
            points: &cd,
            colour: "#1f77b4",
            line: false,
            marker: true,
            dashed: false,
        },
        Series {
            name: "measured κ (circle fit)",
            band: &[],
            points: &ci,
            colour: "#2ca02c",
            line: false,
            marker: true,
            dashed: false,
        },
        Series {
            name: &model_name,
            band: &[],
            points: &d.model_curve,
            colour: "#d62728",
            line: true,
            marker: false,
            dashed: false,
        },
    ];
    if !d.fe_curvature.is_empty() {
        series.push(Series {
            name: "FE",
            band: &[],
            points: &d.fe_curvature,
            colour: "#9467bd",
            line: true,
            marker: true,
            dashed: true,
        });
    }
    h.push_str(&chart(
        if d.kappa_axes.0.starts_with("applied voltage") {
            "κ(V)"
        } else {
            "κ(Φ0)"
        },
        &d.kappa_axes.0,
        &d.kappa_axes.1,
        &series,
    ));
    h.push('\n');
    match &d.fit {
        Some((a, s, m)) => h.push_str(&format!(
            "<p>Least-squares knock-down factor α = <b>{a:.4}</b> ± {} from the residuals' \
             scatter (± {} from the side views' pixel noise; {m} width model, {} side \
             frames){}.</p>\n",
            sig(*s),
            sig(d.fit_noise_sigma),
            d.measured.len(),
            if d.assumed.is_empty() {
                String::new()
            } else {
                format!(
                    "; <b>assumed</b>: {} (defaults, not in capture.toml)",
                    esc(&d.assumed.join(", "))
                )
            }
        )),
        None => h.push_str("<p>No model fit (no side frames with a field and a scale).</p>\n"),
    }
    kappa_table(&mut h, &d.kappa_rows);
    if let Some(sd) = &d.side {
        side_section(&mut h, sd);
    }
    // comparisons
    if !d.comparisons.is_empty() || !d.fe_maps.is_empty() {
        h.push_str(
            "<h2 id=\"fe\">DIC versus FE</h2>\n<p>DIC does not measure the strain at a point: \
             each subset averages the displacement over its pixels and the strain window fits \
             over its grid points. The FE profile is therefore compared <em>levelled</em>: \
             passed through the same subsets (weighted by the reference frame's own \
             gradients), step, strain window and profile band as the measurement. The raw FE is \
             shown for reference; a difference between it and the DIC is the filter, not the \
             model. Each DIC metric carries its σ (a parametric bootstrap with the points' \
             predicted noise, correlated through their overlapping subsets); a difference \
             within 2σ is consistent. The profile chart shades the DIC's 2σ band; \
             <code>comparison_&lt;line&gt;.csv</code> holds the three profiles.</p>\n",
        );
        if !d.comparisons.is_empty() {
            h.push_str(
                "<table><tr><th>line</th><th>frame</th><th>FE file</th><th>metric</th>\
             <th>DIC ± σ</th><th>levelled FE</th><th>DIC − levelled</th><th>raw FE</th></tr>",
            );
        }
        for c in &d.comparisons {
            let u = esc(&c.distance_unit);
            let rows = [
                (
                    "peak-to-far",
                    &c.differences.peak_to_far,
                    c.fe.peak_to_far,
                    String::new(),
                    4,
                ),
                (
                    "decay length",
                    &c.differences.decay_length,
                    c.fe.decay_length,
                    format!(" {u}"),
                    4,
                ),
                (
                    "peak E_yy",
                    &c.differences.peak,
                    c.fe.peak,
                    String::new(),
                    6,
                ),
                (
                    "far-field E_yy",
                    &c.differences.far,
                    c.fe.far,
                    String::new(),
                    6,
                ),
            ];
            for (i, (name, diff, raw, unit, dp)) in rows.iter().enumerate() {
                let head = if i == 0 {
                    format!(
                        "<td rowspan=\"4\">{}</td><td rowspan=\"4\">{}</td><td rowspan=\"4\">{}</td>",
                        esc(&c.line),
                        esc(&c.frame),
                        esc(&c.fe_file)
                    )
                } else {
                    String::new()
                };
                h.push_str(&format!(
                    "<tr>{head}<td>{name}</td><td class=\"n\">{} ± {}{unit}</td>\
                     <td class=\"n\">{}{unit}</td><td class=\"n\">{} ({})</td>\
                     <td class=\"n\">{}{unit}</td></tr>",
                    num(diff.measured, *dp),
                    num(diff.sigma, *dp),
                    num(diff.predicted, *dp),
                    num(diff.value, *dp),
                    esc(&diff.phrase()),
                    num(*raw, *dp),
                ));
            }
        }
        if !d.comparisons.is_empty() {
            h.push_str("</table>\n");
        }
        for c in &d.comparisons {
            h.push_str(&format!(
                "<p class=\"verdict\"><b>{}:</b> {}</p>\n",
                c.verdict.title(),
                esc(&c.sentence)
            ));
        }
        if !d.fe_maps.is_empty() {
            h.push_str(&format!(
                "<h3>Map to map (virtual DIC)</h3>\n<p>Each FE displacement field is rendered \
                 as the frames DIC would have seen (the reference's speckle statistics, two \
                 speckle realisations, exact rendering, no noise), correlated with the \
                 capture's settings, and the mean of their E_yy maps compared point by point \
                 with the measured one in units of the point's σ (the frame's noise and both \
                 speckles' own pattern error, from the two realisations' difference); the z \
                 map is among the frame's maps below. Consistent: RMS z at most {}, at most \
                 {} % of the points beyond 3σ, and the means of z over blocks one strain gauge \
                 wide within their χ² limit at {} % false alarm.</p>\n",
                crate::compare::virtual_dic::MAX_RMS_Z,
                100.0 * crate::compare::virtual_dic::MAX_BEYOND_3,
                100.0 * crate::compare::map_blocks::FALSE_ALARM
            ));
            for m in &d.fe_maps {
                h.push_str(&format!("<p class=\"verdict\">{}</p>\n", esc(m)));
            }
        }
    }
    // profiles
    if !d.profiles.is_empty() {
        h.push_str("<h2 id=\"profiles\">E_yy profiles normal to the stiffener</h2>\n");
        for p in &d.profiles {
            let s = curves(&p.series, false);
            let shade = format!(
                "within {} {} of the edge the strain gauge (window + subset) averages across it",
                sig(p.vsg_half),
                p.unit
            );
            h.push_str(&svg_chart::chart_shaded(
                &p.title,
                &format!("distance from the stiffener edge ({})", p.unit),
                "E_yy",
                &s,
                p.vsg_half
                    .is_finite()
                    .then_some((0.0, p.vsg_half, shade.as_str())),
            ));
            h.push('\n');
        }
    }
    // probes
    if let Some((xlabel, series)) = &d.probes {
        h.push_str(
            "<h2 id=\"probes\">Probes</h2>\n<p>The [[probes]] of capture.toml in every front \
             frame: E_yy at each point probe, the change of length over length of each virtual \
             extensometer (probes.csv has u, v and every strain).</p>\n",
        );
        let s = curves(series, true);
        h.push_str(&chart("probes", xlabel, "strain", &s));
        h.push('\n');
    }
    if let Some(e) = &d.interactive {
        h.push_str(&interactive::section(e)?);
    }
    // maps
    if !d.maps.is_empty() {
        h.push_str(
            "<h2 id=\"maps\">Maps</h2>\n<p>Per front frame: E_yy and the status of every grid point \
             (why it has or has no measurement), u and v. Colours are viridis over the 1st to \
             99th percentile of the frame's values; where a point has no value the grey reference \
             shows.</p>\n",
        );
        for m in &d.maps {
            h.push_str(&format!("<h3>{}</h3>\n<div class=\"maps\">", esc(&m.title)));
            for p in &m.panels {
                h.push_str(&map_panel(p));
            }
            h.push_str("</div>\n");
        }
    }
    // frames
    let statuses = occurring_statuses(&d.frames);
    let rs = if statuses.is_empty() {
        ""
    } else {
        " rowspan=\"2\""
    };
    h.push_str(&format!(
        "<h2 id=\"frames\">Frames</h2>\n<table><tr><th{rs}>file</th><th{rs}>view</th>\
         <th{rs}>V (kV)</th><th{rs}>Φ0 (MV/m)</th><th{rs}>V from</th><th{rs}>status</th>"
    ));
    if !statuses.is_empty() {
        h.push_str(&format!(
            "<th colspan=\"{}\">grid points by status</th>",
            statuses.len()
        ));
    }
    h.push_str(&format!("<th{rs}>result</th></tr>"));
    if !statuses.is_empty() {
        h.push_str("<tr>");
        for n in &statuses {
            let swatch = crate::render::statusmap::status_named(n).map_or(String::new(), |s| {
                format!(
                    "<span class=\"sw\" style=\"background:{}\"></span>",
                    crate::render::statusmap::css_colour(s)
                )
            });
            h.push_str(&format!("<th>{swatch}{}</th>", esc(n)));
        }
        h.push_str("</tr>");
    }
    for f in &d.frames {
        let cls = if f.status == "failed" { "failed" } else { "ok" };
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{cls}\">{}</td>",
            esc(&f.file),
            esc(&f.view),
            f.voltage_kv.map_or("–".into(), |v| format!("{v:.3}")),
            f.field_mv_per_m.map_or("–".into(), |v| format!("{v:.2}")),
            esc(&f.voltage_source),
            esc(&f.status),
        ));
        if !statuses.is_empty() {
            if f.status_counts.is_empty() {
                h.push_str(&format!("<td colspan=\"{}\"></td>", statuses.len()));
            } else {
                for n in &statuses {
                    let k = f
                        .status_counts
                        .iter()
                        .find(|(m, _)| m == n)
                        .map_or(0, |(_, k)| *k);
                    let cls = if k == 0 { "n zero" } else { "n" };
                    h.push_str(&format!("<td class=\"{cls}\">{k}</td>"));
                }
            }
        }
        h.push_str(&format!("<td>{}</td></tr>", esc(&f.detail)));
    }
    h.push_str("</table>\n</body>\n</html>\n");
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }
}
