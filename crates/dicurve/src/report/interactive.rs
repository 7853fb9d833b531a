//! The report's interactive section: the front frames' maps with a read-out under the cursor,
//! pinned probes against voltage, a frame slider on a fixed colour scale, a second map to
//! compare, zoom and pan, a line-profile tool and an ROI tool that writes `[[dic.shapes]]`.
//!
//! The page's script and style are plain files of this folder (`interactive.js`,
//! `interactive.css`) included as they are; the data are the JSON of
//! [`super::embedded_data::EmbeddedData::to_json`] in a `<script type="application/json">`
//! block, with the 256 colours of the static maps' viridis scale
//! ([`crate::render::strainmap::colour`]) so that both draw the same colours. Nothing is
//! fetched: the packed arrays are inflated by the browser's own `DecompressionStream`. In
//! print the section is hidden and the static figures below it stand.

use super::embedded_data::EmbeddedData;
use crate::error::Result;

/// The page's script.
const SCRIPT: &str = include_str!("interactive.js");
/// The section's style (including its `@media print` rule).
const STYLE: &str = include_str!("interactive.css");
/// The section's markup: controls, maps, read-out, probe, profile and ROI panels.
const MARKUP: &str = include_str!("interactive.html");

/// The viridis colours of the static maps at 256 levels, as `#rrggbb`.
fn viridis() -> Vec<String> {
    (0..256)
        .map(|k| {
            let [r, g, b] = crate::render::strainmap::colour(k as f64 / 255.0);
            format!("#{r:02x}{g:02x}{b:02x}")
        })
        .collect()
}

/// The section: heading, markup, style, data and script.
pub(super) fn section(data: &EmbeddedData) -> Result<String> {
    let lut = serde_json::to_string(&viridis()).unwrap_or_else(|_| "[]".into());
    Ok(format!(
        "<style>{STYLE}</style>\n{MARKUP}\n<script type=\"application/json\" \
         id=\"dicurve-data\">{}</script>\n<script type=\"application/json\" \
         id=\"dicurve-viridis\">{lut}</script>\n<script>{SCRIPT}</script>\n",
        data.to_json()?
    ))
}
