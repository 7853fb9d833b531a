//! `curvature`: chord, dome height, curvature and κ(s) of side views.

use crate::args::{parse_spans, CurvatureArgs};
use crate::named;
use anyhow::{bail, Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::{read_frame, write_atomic};

/// Returns Ok(false) when some image could not be measured (its row carries the error).
pub(crate) fn cmd_curvature(a: &CurvatureArgs) -> Result<bool> {
    use dicurve::curvature::{measure_side_view, overlay::overlay_png, segment_means};
    use dicurve::output::{curvature_csv as report, kappa_profile_csv, segments_csv};
    if let Some(s) = a.px_per_mm {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--px-per-mm {s}: expected a positive number");
        }
    }
    let stiffeners: Vec<[f64; 2]> = match (&a.stiffeners, &a.stiffeners_mm, a.px_per_mm) {
        (Some(s), _, _) => parse_spans(s).context("--stiffeners")?,
        (None, Some(s), Some(scale)) => parse_spans(s)
            .context("--stiffeners-mm")?
            .into_iter()
            .map(|[p, q]| [p * scale, q * scale])
            .collect(),
        _ => Vec::new(),
    };
    dicurve::curvature::check_stiffeners(&stiffeners).context("--stiffeners")?;
    let opts = dicurve::curvature::CurvatureOptions {
        threshold: a.threshold,
        root_side: a.root_side,
        kappa_window_px: a.kappa_window,
        ..Default::default()
    };
    // every option before any work: a bad one is a usage error (exit 2), not a failed image
    opts.validate().map_err(|e| match e {
        dicurve::Error::InvalidParameter { reason, .. } if reason.starts_with("threshold") => {
            anyhow::anyhow!("--{reason}")
        }
        dicurve::Error::InvalidParameter { reason, .. }
            if reason.starts_with("curvature window") =>
        {
            anyhow::anyhow!("--kappa-window: {reason}")
        }
        e => e.into(),
    })?;
    let bases = base_names(&a.images);
    // the outputs never replace an input; the folders follow the rules of an output folder
    let files: Vec<(&str, &std::path::Path)> = [("-o", &a.output), ("--segments", &a.segments)]
        .into_iter()
        .filter_map(|(o, p)| p.as_deref().map(|p| (o, p)))
        .collect();
    dicurve::output::guard::check_files("curvature", &files, &a.images)?;
    // one claim per folder (--overlay and --profiles may name the same one)
    let mut claims: Vec<dicurve::output::guard::Claim> = Vec::new();
    for (dir, ext) in [
        (&a.overlay, "overlay.png"),
        (&a.profiles, "kappa_profile.csv"),
    ] {
        let Some(d) = dir.as_deref() else { continue };
        let names = bases.iter().map(|b| format!("{b}.{ext}"));
        let resolved = dicurve::output::guard::resolve_path(d);
        match claims
            .iter_mut()
            .find(|c| dicurve::output::guard::resolve_path(c.out) == resolved)
        {
            Some(c) => c.names.extend(names),
            None => claims.push(crate::output_claim(
                "curvature",
                d,
                a.images.clone(),
                names.collect(),
                a.force,
            )),
        }
    }
    for c in &claims {
        dicurve::output::guard::check(c)?;
    }
    let _locks = claims
        .iter()
        .map(dicurve::output::guard::claim)
        .collect::<dicurve::Result<Vec<_>>>()?;
    let joints: Vec<f64> = stiffeners.iter().flatten().copied().collect();
    let mut csv = format!("{}\n", report::HEADER);
    let mut seg_csv = format!("{}\n", segments_csv::HEADER);
    let mut all_ok = true;
    for (path, base) in a.images.iter().zip(&bases) {
        let name = path.display().to_string();
        let measured = read_frame(path, DepthOverride::Auto).and_then(|f| {
            let m = measure_side_view(&f.image, &opts)?;
            let segs = match a.segments {
                Some(_) => Some(segment_means(&m, &stiffeners)?),
                None => None,
            };
            Ok((f, m, segs))
        });
        let result = match measured {
            Ok((f, m, segs)) => {
                // an overlay or profile that cannot be written stops the command (exit 2); the
                // measurement is not a failed image
                if let Some(dir) = &a.overlay {
                    let png = overlay_png(&f.image, &m, &joints)?;
                    write_atomic(&dir.join(format!("{base}.overlay.png")), &png)?;
                }
                if let Some(dir) = &a.profiles {
                    let text = kappa_profile_csv::kappa_profile_csv(&m, a.px_per_mm);
                    write_atomic(
                        &dir.join(format!("{base}.kappa_profile.csv")),
                        text.as_bytes(),
                    )?;
                }
                if let Some(segs) = segs {
                    seg_csv.push_str(&segments_csv::segment_rows(&name, &segs, a.px_per_mm));
                }
                Ok(m)
            }
            Err(e) => Err(e),
        };
        if let Err(e) = &result {
            tell!("error: {}", named(&name, e));
            all_ok = false;
        }
        let row = report::csv_row(&name, &result.map_err(|e| e.to_string()), a.px_per_mm);
        csv.push_str(&row);
        csv.push('\n');
    }
    if let Some(p) = &a.segments {
        write_atomic(p, seg_csv.as_bytes()).with_context(|| "writing the segments CSV")?;
    }
    match &a.output {
        Some(p) => write_atomic(p, csv.as_bytes()).with_context(|| "writing the CSV")?,
        None => say_raw!("{csv}"),
    }
    Ok(all_ok)
}

/// The base name of each image's overlay and profile files: its stem, with `-2`, `-3`, ...
/// for a stem met before.
fn base_names(images: &[std::path::PathBuf]) -> Vec<String> {
    let mut used = std::collections::HashSet::new();
    images
        .iter()
        .map(|path| {
            let stem = path.file_stem().unwrap_or_default().to_string_lossy();
            let mut base = stem.to_string();
            for k in 2.. {
                if used.insert(base.clone()) {
                    break;
                }
                base = format!("{stem}-{k}");
            }
            base
        })
        .collect()
}
