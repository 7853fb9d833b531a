//! `curvature`: chord, dome height and curvature of side views.

use crate::named;
use anyhow::{bail, Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::{create_dir, read_frame, write_atomic};
use std::path::PathBuf;

/// Returns Ok(false) when some image could not be measured (its row carries the error).
pub(crate) fn cmd_curvature(
    images: &[PathBuf],
    px_per_mm: Option<f64>,
    output: Option<&std::path::Path>,
    threshold: Option<f64>,
    root_side: Option<dicurve::curvature::RootSide>,
    overlay: Option<&std::path::Path>,
) -> Result<bool> {
    use dicurve::curvature::{measure_side_view, overlay::overlay_png, CurvatureOptions};
    use dicurve::output::curvature_csv as report;
    if let Some(s) = px_per_mm {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--px-per-mm {s}: expected a positive number");
        }
    }
    if let Some(dir) = overlay {
        create_dir(dir)?;
    }
    let opts = CurvatureOptions {
        threshold,
        root_side,
        ..Default::default()
    };
    let mut csv = format!("{}\n", report::HEADER);
    let mut all_ok = true;
    let mut used = std::collections::HashSet::new();
    for path in images {
        let name = path.display().to_string();
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        let mut png = format!("{stem}.overlay.png");
        for k in 2.. {
            if used.insert(png.clone()) {
                break;
            }
            png = format!("{stem}-{k}.overlay.png");
        }
        let result = read_frame(path, DepthOverride::Auto).and_then(|f| {
            let m = measure_side_view(&f.image, &opts)?;
            if let Some(dir) = overlay {
                write_atomic(&dir.join(&png), &overlay_png(&f.image, &m)?)?;
            }
            Ok(m)
        });
        if let Err(e) = &result {
            eprintln!("error: {}", named(&name, e));
            all_ok = false;
        }
        let row = report::csv_row(&name, &result.map_err(|e| e.to_string()), px_per_mm);
        csv.push_str(&row);
        csv.push('\n');
    }
    match output {
        Some(p) => write_atomic(p, csv.as_bytes()).with_context(|| "writing the CSV")?,
        None => print!("{csv}"),
    }
    Ok(all_ok)
}
