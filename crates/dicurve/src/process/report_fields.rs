//! The interactive report's data from a finished capture
//! ([`crate::report::embedded_data::EmbeddedData`]): every front frame whose `field.csv` is in
//! its folder, read back as `dicurve profile` reads it, in sequence order, on the grid of the
//! first; the reference frame as a grey JPEG underneath. A frame whose `field.csv` is missing
//! (not written, or unreadable) or whose grid differs is left out of the interactive maps (the
//! static figures still show it); `None` when no frame is left. The stiffener lines come with
//! the FE profiles compared along them (levelled and raw, distances in px).

use super::capture::Capture;
use super::record::{record_dir, FrameRun};
use crate::compare::Comparison;
use crate::report::embedded_data::{
    reference_jpeg, EmbeddedData, EmbeddedFe, EmbeddedFrame, EmbeddedLine,
};
use std::path::Path;

/// The interactive maps' data of the front frames of `runs` (module docs).
pub(super) fn embedded(
    c: &Capture,
    out: &Path,
    runs: &[FrameRun],
    comparisons: &[Comparison],
) -> Option<EmbeddedData> {
    use crate::field::Status;
    let statuses: Vec<String> = Status::ALL.iter().map(|s| s.name().to_string()).collect();
    let status_colours = Status::ALL
        .iter()
        .map(|s| crate::render::statusmap::css_colour(*s))
        .collect();
    let mut frames: Vec<EmbeddedFrame> = Vec::new();
    let mut grid = None;
    for r in runs.iter().map(|r| &r.record).filter(|r| r.front.is_some()) {
        let path = out.join(record_dir(r)).join("field.csv");
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let Ok(t) = crate::output::fieldio::parse_field_table(&text, None) else {
            continue;
        };
        if *grid.get_or_insert(t.field.grid) != t.field.grid {
            continue;
        }
        frames.push(EmbeddedFrame::from_table(
            r.file.clone(),
            r.voltage_kv,
            r.field_mv_per_m,
            &t,
            &statuses,
        ));
    }
    let grid = grid.filter(|_| !frames.is_empty())?;
    let reference = c.reference.and_then(|k| {
        let f = &c.frames[k];
        crate::io::read_frame(&c.dir.join(&f.file), f.depth()).ok()
    });
    Some(EmbeddedData {
        grid,
        size: reference
            .as_ref()
            .map_or((0, 0), |r| (r.image.width(), r.image.height())),
        px_per_mm: c.scale_px_per_mm,
        statuses,
        status_colours,
        frames,
        reference_jpeg: reference.and_then(|r| reference_jpeg(&r.image).ok()),
        lines: lines(c, comparisons),
    })
}

/// The stiffener lines with their FE comparisons (distances in px).
fn lines(c: &Capture, comparisons: &[Comparison]) -> Vec<EmbeddedLine> {
    let finite = |v: f64| v.is_finite().then_some(v);
    c.stiffener_lines
        .iter()
        .map(|l| EmbeddedLine {
            name: l.name.clone(),
            from: l.from,
            to: l.to,
            width: l.width_px,
            fe: comparisons
                .iter()
                .filter(|cm| cm.line == l.name)
                .map(|cm| {
                    let px = match (cm.distance_unit.as_str(), c.scale_px_per_mm) {
                        ("mm", Some(s)) => s,
                        _ => 1.0,
                    };
                    EmbeddedFe {
                        frame: cm.frame.clone(),
                        label: format!("FE {}", cm.fe_file),
                        distance_px: cm.rows.iter().map(|r| r.distance * px).collect(),
                        levelled: cm.rows.iter().map(|r| finite(r.levelled)).collect(),
                        raw: cm.rows.iter().map(|r| finite(r.raw)).collect(),
                    }
                })
                .collect(),
        })
        .collect()
}
