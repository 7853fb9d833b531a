//! `report.html`: one self-contained page from plain data.
//!
//! Images are inline `data:image/png;base64,` URIs (base64 written here, RFC 4648 with
//! padding); charts are inline SVG drawn here: linear axes with "nice" ticks (1, 2, 5 x 10^k),
//! data mapped to a fixed plot box, y up. The page references no external resource (no
//! scripts, fonts, style sheets or links), so a browser shows it offline.

mod data;
pub mod resolution_chart;
pub mod svg_chart;

pub use data::{
    FrameMaps, FrameRow, KappaPoint, MapImage, NoiseTable, ProfilePlot, ProfileSeries, ReportData,
    SideOverlay, SideSection,
};

use crate::error::Result;
use crate::output::number::fixed;
use svg_chart::{chart, Series};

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
pub fn esc(s: &str) -> String {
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

/// `v` with `d` decimals, `–` when not finite.
fn num(v: f64, d: usize) -> String {
    fixed(v, d, "–")
}

/// Width in px of a PNG from its header (IHDR), if the bytes are a PNG.
fn png_width(png: &[u8]) -> Option<u32> {
    let head = png.get(..24)?;
    if head[..8] != *b"\x89PNG\r\n\x1a\n" || head[12..16] != *b"IHDR" {
        return None;
    }
    Some(u32::from_be_bytes([head[16], head[17], head[18], head[19]]))
}

/// A figure whose flex grow is the image's pixel width, so that the maps of a row are drawn at
/// one scale.
fn figure(m: &MapImage) -> String {
    format!(
        "<figure style=\"flex:{2} 1 0\"><img alt=\"{0}\" src=\"data:image/png;base64,{1}\">\
         <figcaption>{0}</figcaption></figure>",
        esc(&m.title),
        base64(&m.png),
        png_width(&m.png).unwrap_or(1).max(1)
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
    let s: Vec<Series> = sd
        .profiles
        .iter()
        .enumerate()
        .map(|(k, q)| Series {
            name: &q.name,
            points: &q.points,
            colour: PALETTE[k % PALETTE.len()],
            line: true,
            marker: false,
            dashed: false,
        })
        .collect();
    h.push_str(&chart(
        "κ(s)",
        &format!("arc length from the clamp face s ({u})"),
        &format!("curvature κ (1/{u})"),
        &s,
        true,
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
        for row in &sd.segment_rows {
            h.push_str("<tr>");
            for (i, c) in row.iter().enumerate() {
                let class = if i >= 1 { " class=\"n\"" } else { "" };
                h.push_str(&format!("<td{class}>{}</td>", esc(c)));
            }
            h.push_str("</tr>");
        }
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
         .thumbs{display:flex;flex-wrap:wrap;gap:1em}.thumbs figure{margin:0;width:360px}td.n{text-align:right}td.zero{color:#aaa}\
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
        for r in &n.rows {
            h.push_str("<tr>");
            for (i, c) in r.iter().enumerate() {
                let class = if i >= 2 { " class=\"n\"" } else { "" };
                h.push_str(&format!("<td{class}>{}</td>", esc(c)));
            }
            h.push_str("</tr>");
        }
        h.push_str("</table>\n");
        if let Some(m) = &n.map {
            h.push_str(&format!("<div class=\"maps\">{}</div>\n", figure(m)));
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
            points: &cd,
            colour: "#1f77b4",
            line: false,
            marker: true,
            dashed: false,
        },
        Series {
            name: "measured κ (circle fit)",
            points: &ci,
            colour: "#2ca02c",
            line: false,
            marker: true,
            dashed: false,
        },
        Series {
            name: &model_name,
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
            points: &d.fe_curvature,
            colour: "#9467bd",
            line: true,
            marker: true,
            dashed: true,
        });
    }
    h.push_str(&chart(
        "κ(Φ0)",
        "nominal field Φ0 (MV/m)",
        "curvature κ (1/mm)",
        &series,
        false,
    ));
    h.push('\n');
    match &d.fit {
        Some((a, s, m)) => h.push_str(&format!(
            "<p>Least-squares knock-down factor α = <b>{a:.4}</b> ± {} ({m} width model, \
             {} side frames).</p>\n",
            sig(*s),
            d.measured.len()
        )),
        None => h.push_str("<p>No model fit (no side frames with a field and a scale).</p>\n"),
    }
    if let Some(sd) = &d.side {
        side_section(&mut h, sd);
    }
    // comparisons
    if !d.comparisons.is_empty() {
        h.push_str(
            "<h2 id=\"fe\">DIC versus FE</h2>\n<table><tr><th>line</th><th>frame</th><th>FE file</th>\
             <th>peak/far DIC</th><th>peak/far FE</th><th>decay DIC</th><th>decay FE</th>\
             <th>RMS difference</th></tr>",
        );
        for c in &d.comparisons {
            h.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} {u}</td>\
                 <td>{} {u}</td><td>{}</td></tr>",
                esc(&c.line),
                esc(&c.frame),
                esc(&c.fe_file),
                num(c.dic.peak_to_far, 3),
                num(c.fe.peak_to_far, 3),
                num(c.dic.decay_length, 3),
                num(c.fe.decay_length, 3),
                num(c.rms_difference, 5),
                u = esc(&c.distance_unit)
            ));
        }
        h.push_str("</table>\n");
    }
    // profiles
    if !d.profiles.is_empty() {
        h.push_str("<h2 id=\"profiles\">E_yy profiles normal to the stiffener</h2>\n");
        for p in &d.profiles {
            let s: Vec<Series> = p
                .series
                .iter()
                .enumerate()
                .map(|(k, q)| Series {
                    name: &q.name,
                    points: &q.points,
                    colour: if q.fe {
                        "#d62728"
                    } else {
                        PALETTE[k % PALETTE.len()]
                    },
                    line: true,
                    marker: false,
                    dashed: q.fe,
                })
                .collect();
            h.push_str(&chart(
                &p.title,
                &format!("distance from the stiffener edge ({})", p.unit),
                "E_yy",
                &s,
                true,
            ));
            h.push('\n');
        }
    }
    // maps
    if !d.maps.is_empty() {
        h.push_str(
            "<h2 id=\"maps\">E_yy and point-status maps</h2>\n<p>Left: E_yy in % over the grey \
             reference (points without strain show the reference). Right: the status of every grid \
             point (why it has or has no measurement), with the count of each.</p>\n",
        );
        for m in &d.maps {
            h.push_str("<div class=\"maps\">");
            h.push_str(&figure(&m.eyy));
            match &m.status {
                Some(s) => h.push_str(&figure(s)),
                None => h.push_str(&format!(
                    "<figure style=\"flex:{} 1 0\"><figcaption>no status map: this frame was \
                     processed before status maps were written (process --force redraws it)\
                     </figcaption></figure>",
                    png_width(&m.eyy.png).unwrap_or(1).max(1)
                )),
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
