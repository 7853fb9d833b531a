//! Finishing a capture from its frame records alone: the model fit, the FE comparisons,
//! `curvature.csv`, `segments.csv`, `summary.json` and `report.html`.
//!
//! - Model fit: α by least squares through the origin ([`fit_alpha`]) on the side frames'
//!   (Φ0, κ) with κ = chord/dome curvature (1/px) × scale (px/mm), for both width models; the
//!   capture's `width_model` is the primary one, whose curve and residuals are reported. Without
//!   a scale nothing is fitted.
//! - `curvature.csv`: one row per side frame ([`CurvatureRow`]), numbers with 9 decimals, empty
//!   where unknown, text fields quoted when they hold a comma, quote or line break.
//! - `segments.csv` (when `[side]` gives stiffeners): the mean curvature of each segment of each
//!   side frame ([`crate::output::segments_csv`]).
//! - FE comparisons: each FE profile against the front frame whose field is nearest to the FE
//!   load case among those with its line (without an FE field: the frame with the largest
//!   field), far field from `far_from_mm`, else the last 40 % of the line; needs a scale.
//! - `summary.json`: settings, every parameter with its source (`parameters`), actuator,
//!   model fits with the defaults they assumed (`model.assumed`, also one warning), curvature
//!   rows, comparisons, every frame's record, timings and sources, warnings and units. Wall-clock times appear only in `timings` and the
//!   frames' timings.

use super::capture::{Capture, View};
use super::curvature_row::CurvatureRow;
use super::record::{
    correlate_options, js, strain_options, strain_options_at, FrameRecord, FrameRun,
};
use super::report_data::report_data;
use crate::compare::levelling::levelled_profile;
use crate::compare::subset_response::SubsetModel;
use crate::compare::verdict::{Difference, Verdict};
use crate::compare::{interpolate, metrics, Comparison, ComparisonRow, MetricDifferences};
use crate::error::Result;
use crate::io::write_atomic;
use crate::model::{fit_alpha, AlphaFit, WidthModel};
use crate::output::number::{csv_field, fixed};
use std::path::{Path, PathBuf};

/// A CSV number: 9 decimals, empty when absent or not finite.
fn opt(v: Option<f64>) -> String {
    fixed(v.unwrap_or(f64::NAN), 9, "")
}

/// Model fits, comparisons, `curvature.csv`, `summary.json` and `report.html` from records;
/// returns the paths of the summary and the report.
pub fn finalise(
    c: &Capture,
    out: &Path,
    runs: &[FrameRun],
    process_s: f64,
) -> Result<(PathBuf, PathBuf)> {
    let scale = c.scale_px_per_mm;
    let mut warnings = c.warnings.clone();
    for r in runs {
        if let Some(front) = &r.record.front {
            warnings.extend(
                front
                    .warnings
                    .iter()
                    .map(|w| format!("{}: {w}", r.record.file)),
            );
        }
    }
    let side: Vec<&FrameRecord> = runs
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.view == View::Side)
        .collect();
    let primary = c.actuator.width_model;
    let fits = model_fits(c, &side, &mut warnings);
    // the defaults the fit or the nominal fields rest on: one warning naming them
    let field_from_voltage = c
        .frames
        .iter()
        .any(|f| f.field_mv_per_m.is_some_and(|e| e > 0.0));
    let assumed = super::parameters::assumed(&c.parameters, !fits.is_empty(), field_from_voltage);
    warnings.extend(super::parameters::assumed_warning(
        &c.parameters,
        &assumed,
        !fits.is_empty(),
    ));
    let fit = fits.iter().find(|f| f.width_model == primary).cloned();
    let rows = curvature_rows(c, &side, fit.as_ref());
    write_atomic(&out.join("curvature.csv"), curvature_csv(&rows).as_bytes())?;
    if !c.side.stiffeners_px.is_empty() {
        let mut text = format!("{}\n", crate::output::segments_csv::HEADER);
        for r in &side {
            if let Some(sd) = &r.side {
                text.push_str(&crate::output::segments_csv::segment_rows(
                    &r.file,
                    &sd.segments,
                    scale,
                ));
            }
        }
        write_atomic(&out.join("segments.csv"), text.as_bytes())?;
    } else {
        // a stale table from a run with stiffeners would read as current
        let _ = std::fs::remove_file(out.join("segments.csv"));
    }
    // what the probes read, frame by frame
    if c.probes.is_empty() {
        let _ = std::fs::remove_file(out.join("probes.csv"));
    } else {
        let gauge = |name: &str| {
            c.probes.iter().any(|p| {
                p.name == name && matches!(p.at, crate::strain::probes::ProbeAt::Extensometer(..))
            })
        };
        let mut text = format!("{}\n", crate::output::probes_csv::HEADER);
        for r in runs.iter().map(|r| &r.record) {
            if let Some(fr) = &r.front {
                text.push_str(&crate::output::probes_csv::probe_rows(
                    &r.file,
                    r.voltage_kv,
                    r.field_mv_per_m,
                    &fr.probes,
                    &gauge,
                    scale,
                ));
            }
        }
        write_atomic(&out.join("probes.csv"), text.as_bytes())?;
    }
    // the front frames' field.vtk as one ParaView time series
    let vtk: Vec<(String, Option<f64>)> = runs
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.view == View::Front && r.outputs.iter().any(|o| o == "field.vtk"))
        .map(|r| {
            let name = super::record::record_dir(r).join("field.vtk");
            (name.to_string_lossy().replace('\\', "/"), r.voltage_kv)
        })
        .collect();
    let series_time = if vtk.is_empty() {
        let _ = std::fs::remove_file(out.join("front.vtk.series"));
        None
    } else {
        let (text, kind) = crate::output::series::vtk_series(&vtk);
        write_atomic(&out.join("front.vtk.series"), text.as_bytes())?;
        Some(kind)
    };
    let reference = super::metrology::reference_frame(c, &mut warnings);
    let comparisons = fe_comparisons(c, runs, reference.as_ref(), &mut warnings);
    for cm in &comparisons {
        let name = format!("comparison_{}.csv", super::front::sanitize(&cm.line));
        write_atomic(
            &out.join(name),
            crate::output::comparison_csv::comparison_csv(cm).as_bytes(),
        )?;
    }
    let noise = still_noise_floor(c, out, runs, &mut warnings);
    let out_of_plane = super::metrology::out_of_plane_bounds(c, runs, &mut warnings);
    let spec = super::metrology::capture_specification(
        c,
        runs,
        noise.as_ref().map(|(_, f)| f),
        reference.as_ref(),
    );
    // the noise map over the reference, written beside the summary and shown in the report
    let noise_map = match (&noise, &reference) {
        (Some((_, f)), Some(r)) => {
            let png = crate::render::strainmap::value_map_png(
                &r.image,
                &f.grid,
                &f.map,
                "NOISE (PX)",
                1.0,
                scale,
            )?;
            write_atomic(&out.join("noise_map.png"), &png)?;
            // the report's preview: the map alone, its colour bar drawn by the report
            let (w, h, rgb, range) =
                crate::render::preview::value_preview_rgb(&r.image, &f.grid, &f.map)?;
            let preview = crate::render::thumbnail::shrink_png(
                w,
                h,
                &rgb,
                super::front::PREVIEW_WIDTH,
                "noise map preview",
            )?;
            Some((preview, range, w))
        }
        _ => None,
    };
    let failed = runs.iter().filter(|r| r.record.status == "failed").count();
    let summary = serde_json::json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "capture": c.dir.display().to_string(),
        "manifest": c.manifest,
        "settings": { "scale_px_per_mm": scale, "dic": c.dic, "correlate": correlate_options(c),
                      "strain": strain_options(c), "stiffener_lines": c.stiffener_lines,
                      "side": c.side },
        "actuator": c.actuator,
        "reference": c.reference.map(|r| c.frames[r].file.clone()),
        "parameters": c.parameters,
        "model": { "width_model": primary, "fits": fits, "beta": c.actuator.beta(),
                   "alpha_sigma_noise": fits.iter().map(|f| alpha_sigma_noise(c, &side, f.width_model)).collect::<Vec<_>>(),
                   "bending_length_mm": c.actuator.bending_length_mm(primary),
                   "assumed": assumed },
        "curvature": rows,
        "fe_curvature": c.fe_curvature,
        "comparisons": comparisons,
        "noise_floor": noise.as_ref().map(|(files, f)| {
            let mut v = crate::output::sidecar::noise_floor_json(f, scale);
            v["stills"] = serde_json::json!(files);
            v
        }),
        "specification": spec,
        "out_of_plane": out_of_plane.iter().map(|(front, b)| {
            let mut v = serde_json::json!(b);
            v["front_frame"] = serde_json::json!(front);
            v
        }).collect::<Vec<_>>(),
        "frames": frames_with_sources(c, runs),
        "vtk_series": series_time.map(|t| serde_json::json!({ "file": "front.vtk.series", "time": t })),
        "failed": failed,
        "warnings": warnings,
        "timings": { "process_s": process_s },
        "units": { "curvature": "1/px and 1/mm (positive bows toward the top of the image)",
                   "sigma": "one standard deviation from the pixel noise; side views: a bootstrap over each frame's own noise (curvature::uncertainty); residual σ includes the fit of α; model and fe: measured − predicted, consistent within 2σ",
                   "kappa_profile": "frames[].record.side.kappa_profile: [s px of arc from the clamp face, κ 1/px]; side/<frame>/kappa_profile.csv has px and mm",
                   "segments": "s_start_px, s_end_px: arc length from the clamp face (px); kappa_per_px (1/px)",
                   "field": "MV/m", "voltage": "kV", "strain": "Green-Lagrange, dimensionless",
                   "out_of_plane": "w_mm: the side view's dome height (mm); pseudo_strain = |w| / standoff (dimensionless); share_of_eyy: over the front frame's median |E_yy|",
                   "times": "s" },
    });
    let sp = out.join("summary.json");
    write_atomic(&sp, &js(&summary)?)?;
    let mut data = report_data(
        c,
        out,
        runs,
        &rows,
        fit.as_ref(),
        &comparisons,
        &out_of_plane,
    );
    data.warnings = warnings.clone();
    data.fit_noise_sigma = fit
        .as_ref()
        .map_or(f64::NAN, |f| alpha_sigma_noise(c, &side, f.width_model));
    data.assumed = assumed.clone();
    data.specification = spec
        .iter()
        .map(|e| {
            [
                format!("{:?}", e.part).to_lowercase(),
                e.item.to_string(),
                e.value_text(),
                e.source.clone(),
            ]
        })
        .collect();
    data.noise = noise.as_ref().map(|(files, f)| {
        let mut t = crate::report::NoiseTable::new(files.clone(), f, scale);
        t.map = noise_map.map(|(png, range, width)| crate::report::MapPanel {
            image: crate::report::MapImage {
                title: "noise map: the random part of the displacement per point over the \
                        stills (px)"
                    .into(),
                png,
            },
            legend: match range {
                Some((lo, hi)) => crate::report::MapLegend::ColourBar {
                    lo,
                    hi,
                    factor: 1.0,
                    label: "noise (px)".into(),
                },
                None => crate::report::MapLegend::None,
            },
            scale_bar: scale.and_then(|s| crate::report::ScaleBar::new(width, s)),
        });
        t
    });
    let html = crate::report::render(&data)?;
    let rp = out.join("report.html");
    write_atomic(&rp, html.as_bytes())?;
    Ok((sp, rp))
}

/// Every frame's run with where its voltage, view and role came from (`sources`: `voltage`
/// `capture.toml line N`, `file name` or `none`; `view`; `role` reference, still, loaded or
/// side; `role_source`), from the capture as resolved for this run.
fn frames_with_sources(c: &Capture, runs: &[FrameRun]) -> Vec<serde_json::Value> {
    runs.iter()
        .map(|r| {
            let mut v = serde_json::json!(r);
            if let Some(f) = c.frames.iter().find(|f| f.file == r.record.file) {
                v["sources"] = serde_json::json!({
                    "voltage": f.field_source, "view": f.view_source,
                    "role": f.role, "role_source": f.role_source,
                });
            }
            v
        })
        .collect()
}

/// The noise floor of the capture's stills ([`crate::process::capture::CaptureFrame::still`])
/// against the reference, from their `field.csv`: the stills' files and the floor, or `None`
/// without a still. A still whose field cannot be read (failed, or no csv export) is a warning
/// and left out.
fn still_noise_floor(
    c: &Capture,
    out: &Path,
    runs: &[FrameRun],
    warnings: &mut Vec<String>,
) -> Option<(Vec<String>, crate::metrology::NoiseFloor)> {
    use crate::output::fieldio::parse_field_table;
    let mut tables = Vec::new();
    for f in c.frames.iter().filter(|f| f.still) {
        let ran = runs
            .iter()
            .any(|r| r.record.file == f.file && r.record.status != "failed");
        let path = super::record::frame_dir(out, f).join("field.csv");
        let table = ran
            .then(|| std::fs::read_to_string(&path).ok())
            .flatten()
            .and_then(|text| parse_field_table(&text, None).ok());
        match table {
            Some(t) => tables.push((f.file.clone(), t)),
            None => warnings.push(format!(
                "{}: a still (0 V or `static = true`), but its field could not be read from \
                 field.csv (failed, or csv not among the formats): left out of the noise floor",
                f.file
            )),
        }
    }
    if tables.is_empty() {
        return None;
    }
    let pairs: Vec<crate::metrology::PairFields> = tables
        .iter()
        .map(|(_, t)| crate::metrology::PairFields {
            field: &t.field,
            strain: &t.strain,
            strain_sigma: &t.strain_sigma,
        })
        .collect();
    match crate::metrology::noise_floor(&pairs) {
        Ok(floor) => {
            warnings.extend(floor.warnings.iter().map(|w| format!("noise floor: {w}")));
            Some((tables.iter().map(|t| t.0.clone()).collect(), floor))
        }
        Err(e) => {
            warnings.push(format!("noise floor: {e}"));
            None
        }
    }
}

/// α for each width model (actuator, then effective) from the side frames with a field, when
/// the capture has a scale; a failed fit is a warning and ends the fitting.
fn model_fits(c: &Capture, side: &[&FrameRecord], warnings: &mut Vec<String>) -> Vec<AlphaFit> {
    let pts: Vec<(f64, f64)> = match c.scale_px_per_mm {
        Some(s) => side
            .iter()
            // a voltage in doubt (misread from a file name, most likely) stays out of the fit
            .filter(|r| {
                !c.frames
                    .iter()
                    .any(|f| f.file == r.file && f.doubtful_voltage())
            })
            .filter_map(|r| Some((r.field_mv_per_m?, r.side.as_ref()?.curvature_per_px * s)))
            .collect(),
        None => Vec::new(),
    };
    let mut fits: Vec<AlphaFit> = Vec::new();
    if !pts.is_empty() {
        for m in [WidthModel::Actuator, WidthModel::Effective] {
            match fit_alpha(&c.actuator, &pts, m) {
                Ok(f) => fits.push(f),
                Err(e) => {
                    warnings.push(format!("model fit: {e}"));
                    break;
                }
            }
        }
    }
    fits
}

/// Whether a side frame entered the model fit ([`model_fits`]).
fn in_fit(c: &Capture, r: &FrameRecord) -> bool {
    let doubtful = c
        .frames
        .iter()
        .any(|f| f.file == r.file && f.doubtful_voltage());
    !doubtful
        && r.field_mv_per_m.is_some()
        && r.side
            .as_ref()
            .is_some_and(|s| s.curvature_per_px.is_finite())
}

/// The σ of each side frame's chord/dome curvature (1/mm; NaN when unknown).
fn kappa_sigmas(side: &[&FrameRecord], scale: f64) -> Vec<f64> {
    side.iter()
        .map(|r| {
            r.side
                .as_ref()
                .and_then(|s| s.sigma.as_ref())
                .map_or(f64::NAN, |g| g.curvature_per_px * scale)
        })
        .collect()
}

/// The σ of α (width model `m`) that the side frames' measurement σ gives
/// ([`crate::compare::kappa::alpha_sigma`]); NaN without a scale or a σ.
fn alpha_sigma_noise(c: &Capture, side: &[&FrameRecord], m: WidthModel) -> f64 {
    let Some(scale) = c.scale_px_per_mm else {
        return f64::NAN;
    };
    let sig = kappa_sigmas(side, scale);
    let (x, s): (Vec<f64>, Vec<f64>) = side
        .iter()
        .zip(&sig)
        .filter(|(r, _)| in_fit(c, r))
        .map(|(r, s)| (c.actuator.curvature(r.field_mv_per_m.unwrap(), 1.0, m), *s))
        .unzip();
    crate::compare::kappa::alpha_sigma(&x, &s)
}

/// The curvature row of each side frame, with the model at the primary fit, the σ of each
/// curvature and residual, and the FE at the frame's field.
fn curvature_rows(c: &Capture, side: &[&FrameRecord], fit: Option<&AlphaFit>) -> Vec<CurvatureRow> {
    let scale = c.scale_px_per_mm;
    let primary = c.actuator.width_model;
    // the residuals' σ: the frames in the fit share it through α; a frame outside the fit gets
    // its own σ and α's (from the fitted frames' σ) in quadrature
    let sig = kappa_sigmas(side, scale.unwrap_or(f64::NAN));
    let fitted: Vec<usize> = (0..side.len()).filter(|&i| in_fit(c, side[i])).collect();
    let unit = |i: usize| {
        c.actuator
            .curvature(side[i].field_mv_per_m.unwrap(), 1.0, primary)
    };
    let x: Vec<f64> = fitted.iter().map(|&i| unit(i)).collect();
    let xs: Vec<f64> = fitted.iter().map(|&i| sig[i]).collect();
    let rsig = crate::compare::kappa::residual_sigmas(&x, &xs);
    let asig = crate::compare::kappa::alpha_sigma(&x, &xs);
    let mut rows = Vec::new();
    for (i, r) in side.iter().enumerate() {
        let s = r.side.as_ref();
        let model = match (fit, r.field_mv_per_m) {
            (Some(f), Some(phi)) => Some(c.actuator.curvature(phi, f.alpha, primary)),
            _ => None,
        };
        let kmm = s.and_then(|s| scale.map(|k| s.curvature_per_px * k));
        let kcmm = s.and_then(|s| scale.map(|k| s.circle_curvature_per_px * k));
        let sg = s.and_then(|s| s.sigma.as_ref());
        let finite = |v: f64| v.is_finite().then_some(v);
        let sk = sg.and_then(|g| scale.and_then(|k| finite(g.curvature_per_px * k)));
        let skc = sg.and_then(|g| scale.and_then(|k| finite(g.circle_curvature_per_px * k)));
        let sres = model.and_then(|_| match fitted.iter().position(|&j| j == i) {
            Some(p) => finite(rsig[p]),
            None => finite(
                (sig[i].powi(2) + (r.field_mv_per_m.map_or(0.0, |_| unit(i)) * asig).powi(2))
                    .sqrt(),
            ),
        });
        let kfe = r
            .field_mv_per_m
            .and_then(|phi| crate::compare::kappa::fe_at(&c.fe_curvature, phi));
        rows.push(CurvatureRow {
            sigma_kappa_per_mm: sk,
            sigma_kappa_circle_per_mm: skc,
            sigma_residual_per_mm: sres,
            model: kmm
                .zip(model)
                .map(|(k, m)| Difference::of(k, m, sres.unwrap_or(f64::NAN))),
            kappa_fe_per_mm: kfe,
            fe: kmm
                .zip(kfe)
                .map(|(k, f)| Difference::of(k, f, sk.unwrap_or(f64::NAN))),
            sigma_note: sg.and_then(|g| g.note.clone()),
            file: r.file.clone(),
            voltage_kv: r.voltage_kv,
            field_mv_per_m: r.field_mv_per_m,
            kappa_per_px: s.map_or(f64::NAN, |s| s.curvature_per_px),
            kappa_circle_per_px: s.map_or(f64::NAN, |s| s.circle_curvature_per_px),
            kappa_per_mm: kmm,
            kappa_circle_per_mm: kcmm,
            kappa_model_per_mm: model,
            residual_per_mm: kmm.zip(model).map(|(a, b)| a - b),
            residual_circle_per_mm: kcmm.zip(model).map(|(a, b)| a - b),
            error: r.error.clone(),
        });
    }
    rows
}

/// The text of `curvature.csv`.
fn curvature_csv(rows: &[CurvatureRow]) -> String {
    let mut csv = String::from(
        "file,voltage_kv,field_mv_per_m,kappa_per_px,kappa_circle_per_px,kappa_per_mm,\
         kappa_circle_per_mm,kappa_model_per_mm,residual_per_mm,residual_circle_per_mm,\
         sigma_kappa_per_mm,sigma_kappa_circle_per_mm,sigma_residual_per_mm,model_verdict,\
         kappa_fe_per_mm,fe_difference_per_mm,fe_verdict,error\n",
    );
    let verdict = |d: &Option<Difference>| d.map_or("", |d| d.verdict.name());
    for r in rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            csv_field(&r.file),
            opt(r.voltage_kv),
            opt(r.field_mv_per_m),
            opt(Some(r.kappa_per_px)),
            opt(Some(r.kappa_circle_per_px)),
            opt(r.kappa_per_mm),
            opt(r.kappa_circle_per_mm),
            opt(r.kappa_model_per_mm),
            opt(r.residual_per_mm),
            opt(r.residual_circle_per_mm),
            opt(r.sigma_kappa_per_mm),
            opt(r.sigma_kappa_circle_per_mm),
            opt(r.sigma_residual_per_mm),
            verdict(&r.model),
            opt(r.kappa_fe_per_mm),
            opt(r.fe.map(|d| d.value)),
            verdict(&r.fe),
            csv_field(r.error.as_deref().unwrap_or(""))
        ));
    }
    csv
}

/// Each FE profile against the front frame nearest in field that has its line, levelled through
/// that frame's filter (the subsets weighted by the `reference` frame's gradients, uniform
/// without it); what cannot be compared is a warning.
fn fe_comparisons(
    c: &Capture,
    runs: &[FrameRun],
    reference: Option<&crate::image::Frame>,
    warnings: &mut Vec<String>,
) -> Vec<Comparison> {
    let fronts: Vec<&FrameRecord> = runs
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.front.is_some())
        .collect();
    let opts = correlate_options(c);
    let strain = strain_options(c);
    let prepared = match (c.fe_profiles.is_empty(), reference) {
        (true, _) | (_, None) => None,
        (false, Some(f)) => match crate::correlate::PreparedReference::new(&f.image, &opts, None) {
            Ok(p) => Some(p),
            Err(e) => {
                warnings.push(format!(
                    "FE levelling: the reference could not be prepared ({e}); uniform subset \
                     weights are used"
                ));
                None
            }
        },
    };
    let model = match &prepared {
        Some(p) => SubsetModel::Reference(p),
        None => SubsetModel::Uniform,
    };
    let mut comparisons = Vec::new();
    for fe in &c.fe_profiles {
        let Some(s) = c.scale_px_per_mm else {
            warnings.push(format!(
                "FE profile {}: no scale_px_per_mm, cannot compare in mm",
                fe.file
            ));
            continue;
        };
        let pick = fronts
            .iter()
            .filter(|r| {
                r.front
                    .as_ref()
                    .is_some_and(|f| f.profiles.iter().any(|p| p.line == fe.line))
            })
            .min_by(|a, b| {
                let d = |r: &FrameRecord| match (fe.field_mv_per_m, r.field_mv_per_m) {
                    (Some(x), Some(y)) => (x - y).abs(),
                    (None, Some(y)) => -y,
                    _ => f64::INFINITY,
                };
                d(a).total_cmp(&d(b))
            });
        let Some(r) = pick else {
            warnings.push(format!(
                "FE profile {}: no processed front frame has line '{}'",
                fe.file, fe.line
            ));
            continue;
        };
        let (Some(p), Some(l)) = (
            r.front
                .as_ref()
                .and_then(|f| f.profiles.iter().find(|p| p.line == fe.line)),
            c.stiffener_lines.iter().find(|l| l.name == fe.line),
        ) else {
            continue;
        };
        let line = super::front::profile_line(l);
        let far = super::front::far_from(l, Some(s));
        let table_px: Vec<(f64, f64)> = fe.points.iter().map(|&(d, e)| (d * s, e)).collect();
        let Some(footprint) = &p.footprint else {
            warnings.push(format!(
                "FE profile {}: not levelled: the line '{}' misses the grid of {}",
                fe.file, fe.line, r.file
            ));
            continue;
        };
        // the strain window the frame used (chosen with `strain_window = "auto"`)
        let window = r.front.as_ref().and_then(|f| f.strain_window);
        let used = strain_options_at(c, window.unwrap_or(strain.window));
        let levelled =
            match levelled_profile(&table_px, &line, footprint, model, opts.shape_order, &used) {
                Ok(l) => l,
                Err(e) => {
                    warnings.push(format!("FE profile {}: not levelled: {e}", fe.file));
                    continue;
                }
            };
        let extrapolated = levelled.extrapolated_px / s;
        if extrapolated > 0.5 / s {
            warnings.push(format!(
                "FE profile {}: the table starts {:.3} mm after where the DIC filter reads the \
                 field at the line's start; the levelled FE holds its first value there (give the \
                 FE path from inside the stiffener)",
                fe.file, extrapolated
            ));
        }
        let lev_pts: Vec<(f64, f64)> = levelled.points.iter().map(|&(d, v)| (d / s, v)).collect();
        let lev_metrics = metrics(&lev_pts, far);
        let len_mm = line.length() / s;
        let mut table = fe.points.clone();
        table.sort_by(|a, b| a.0.total_cmp(&b.0));
        // a distance given twice is a jump; on the line the later (outer) side counts
        let raw: Vec<(f64, f64)> = table
            .iter()
            .enumerate()
            .filter(|&(i, &(d, _))| {
                (0.0..=len_mm).contains(&d) && table.get(i + 1).is_none_or(|n| n.0 != d)
            })
            .map(|(_, &p)| p)
            .collect();
        let raw_metrics = metrics(&raw, far);
        let rows: Vec<ComparisonRow> = p
            .points
            .iter()
            .enumerate()
            .map(|(i, &(d, v))| ComparisonRow {
                distance: d,
                dic: v,
                dic_sigma: p.sigma.stations.get(i).copied().unwrap_or(f64::NAN),
                levelled: interpolate(&lev_pts, d),
                raw: interpolate(&table, d),
            })
            .collect();
        let diffs: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (r.dic - r.levelled, r.dic_sigma))
            .filter(|x| x.0.is_finite())
            .collect();
        let rms = |v: &mut dyn Iterator<Item = f64>| {
            let (n, s2) = v.fold((0usize, 0.0), |(n, s2), x| (n + 1, s2 + x * x));
            if n == 0 {
                f64::NAN
            } else {
                (s2 / n as f64).sqrt()
            }
        };
        let differences = MetricDifferences::of(&p.metrics, &p.sigma.metrics, &lev_metrics);
        let raw_peak_to_far = Difference::of(
            p.metrics.peak_to_far,
            raw_metrics.peak_to_far,
            p.sigma.metrics.peak_to_far,
        );
        let verdict = Comparison::overall(&differences);
        let sentence = format!(
            "{} in {}: DIC peak-to-far {} ± {} against levelled FE {} ({}); decay length {} ± {} \
             mm against {} mm ({}); the raw FE's {} would read {}, a difference the DIC filter \
             makes{}.",
            fe.line,
            r.file,
            crate::output::number::significant(p.metrics.peak_to_far, 3),
            crate::output::number::significant(p.sigma.metrics.peak_to_far, 2),
            crate::output::number::significant(lev_metrics.peak_to_far, 3),
            differences.peak_to_far.phrase(),
            crate::output::number::significant(p.metrics.decay_length, 3),
            crate::output::number::significant(p.sigma.metrics.decay_length, 2),
            crate::output::number::significant(lev_metrics.decay_length, 3),
            differences.decay_length.phrase(),
            crate::output::number::significant(raw_metrics.peak_to_far, 3),
            raw_peak_to_far.phrase(),
            if verdict == Verdict::Consistent {
                ": the FE model agrees with the measurement"
            } else if verdict == Verdict::Differs {
                ": the FE model and the measurement differ beyond their uncertainty"
            } else {
                ""
            }
        );
        comparisons.push(Comparison {
            line: fe.line.clone(),
            fe_file: fe.file.clone(),
            frame: r.file.clone(),
            frame_field_mv_per_m: r.field_mv_per_m,
            fe_field_mv_per_m: fe.field_mv_per_m,
            dic: p.metrics.clone(),
            dic_sigma: p.sigma.metrics.clone(),
            fe: raw_metrics,
            levelled: lev_metrics,
            differences,
            raw_peak_to_far,
            verdict,
            sentence,
            subset_model: if prepared.is_some() {
                "reference gradients".into()
            } else {
                "uniform".into()
            },
            extrapolated,
            rms_difference: rms(&mut diffs.iter().map(|x| x.0)),
            rms_z: rms(&mut diffs.iter().filter(|x| x.1 > 0.0).map(|x| x.0 / x.1)),
            rms_points: diffs.len(),
            rows,
            distance_unit: "mm".into(),
        });
    }
    comparisons
}
