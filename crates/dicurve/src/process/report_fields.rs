//! The interactive report's data from a finished capture
//! ([`crate::report::embedded_data::EmbeddedData`]): every front frame whose `field.csv` is in
//! its folder, read back as `dicurve profile` reads it, in sequence order, on the grid of the
//! first; the reference frame as a grey JPEG underneath. A frame whose `field.csv` is missing
//! (not written, or unreadable) or whose grid differs is left out of the interactive maps (the
//! static figures still show it); `None` when no frame is left.

use super::capture::Capture;
use super::record::{record_dir, FrameRun};
use crate::report::embedded_data::{reference_jpeg, EmbeddedData, EmbeddedFrame};
use std::path::Path;

/// The interactive maps' data of the front frames of `runs` (module docs).
pub(super) fn embedded(c: &Capture, out: &Path, runs: &[FrameRun]) -> Option<EmbeddedData> {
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
    })
}
