//! The report's data ([`crate::report::ReportData`]) from a capture's records: the measured
//! curvatures (without the frames whose voltage is in doubt; the frame table lists them) and the
//! model curve at the fitted α (61 points from 0 to the largest field of the
//! measurements and the FE curve), each front frame's E_yy and status previews with their
//! captions, the E_yy profiles per stiffener line (one curve per frame, the compared FE
//! profiles dashed), the frame table and the settings (the caller adds the warnings).

use super::capture::Capture;
use super::curvature_row::CurvatureRow;
use super::record::{record_dir, FrameRun};
use super::results::{FrontResult, MapKind};
use crate::compare::Comparison;
use crate::correlate::tracking::ReferenceMode;
use crate::model::AlphaFit;
use std::path::Path;

/// The report of a finished capture (`out` holds the frames' preview maps).
pub(super) fn report_data(
    c: &Capture,
    out: &Path,
    runs: &[FrameRun],
    rows: &[CurvatureRow],
    fit: Option<&AlphaFit>,
    comparisons: &[Comparison],
    out_of_plane: &[(String, crate::metrology::out_of_plane::OutOfPlane)],
) -> crate::report::ReportData {
    use crate::report::*;
    // a frame whose voltage is in doubt (left out of the fit) is not charted either: its field
    // is most likely misread, and would stretch the field axis
    let doubtful = |file: &str| {
        c.frames
            .iter()
            .any(|f| f.file == file && f.doubtful_voltage())
    };
    // without a scale the chart still shows the measurement: κ in 1/px against the voltage
    let scaled = c.scale_px_per_mm.is_some();
    let measured: Vec<KappaPoint> = rows
        .iter()
        .filter(|r| !doubtful(&r.file))
        .filter_map(|r| {
            Some(if scaled {
                KappaPoint {
                    field: r.field_mv_per_m?,
                    chord_dome: r.kappa_per_mm?,
                    circle: r.kappa_circle_per_mm.unwrap_or(f64::NAN),
                }
            } else {
                KappaPoint {
                    field: r.voltage_kv?,
                    chord_dome: r.kappa_per_px.is_finite().then_some(r.kappa_per_px)?,
                    circle: r.kappa_circle_per_px,
                }
            })
        })
        .collect();
    let kappa_axes = if scaled {
        ("nominal field Φ0 (MV/m)", "curvature κ (1/mm)")
    } else {
        (
            "applied voltage (kV)",
            "curvature κ (1/px: no scale_px_per_mm or --px-per-mm given)",
        )
    };
    let fmax = measured
        .iter()
        .map(|p| p.field)
        .chain(c.fe_curvature.iter().map(|p| p.0))
        .fold(0.0f64, f64::max);
    let model_curve = fit
        .map(|f| {
            (0..=60)
                .map(|k| {
                    let phi = fmax * k as f64 / 60.0;
                    (phi, c.actuator.curvature(phi, f.alpha, f.width_model))
                })
                .collect()
        })
        .unwrap_or_default();
    let mut maps = Vec::new();
    let mut profiles = Vec::new();
    for r in runs.iter().map(|r| &r.record) {
        let Some(fr) = &r.front else { continue };
        let dir = out.join(record_dir(r));
        let bound = out_of_plane
            .iter()
            .find(|(f, _)| *f == r.file)
            .map_or(String::new(), |(_, b)| {
                format!(", out-of-plane pseudo-strain ≤ {:.1e}", b.pseudo_strain)
            });
        let mut panels = Vec::new();
        // two by two: E_yy beside the statuses, u beside v
        let mut order = fr.maps.clone();
        order.sort_by_key(|m| match m.kind {
            MapKind::Eyy => 0,
            MapKind::Status => 1,
            MapKind::U => 2,
            MapKind::V => 3,
            MapKind::FeZ => 4,
        });
        for m in &order {
            let Ok(png) = std::fs::read(dir.join(&m.file)) else {
                continue;
            };
            let measure = c.dic.strain_measure.description();
            let (title, legend) = match m.kind {
                MapKind::Eyy => (
                    format!("E_yy ({measure}), median {:.4}{bound}", fr.median_eyy),
                    colour_bar(m.range, 1.0, "E_yy"),
                ),
                MapKind::U => (
                    "u, displacement along x (px)".to_string(),
                    colour_bar(m.range, 1.0, "u (px)"),
                ),
                MapKind::V => (
                    "v, displacement along y (px)".to_string(),
                    colour_bar(m.range, 1.0, "v (px)"),
                ),
                MapKind::FeZ => {
                    let what =
                        fr.fe_maps
                            .iter()
                            .find(|x| x.map == m.file)
                            .map_or(String::new(), |x| {
                                format!(
                                    " against FE {}: RMS {:.2}, {:.1} % beyond 3σ{}, {}",
                                    x.fe_file,
                                    x.comparison.rms_z,
                                    100.0 * x.comparison.beyond_3,
                                    block_text(&x.comparison),
                                    x.comparison.verdict.name()
                                )
                            });
                    (
                        format!("(E_yy DIC − E_yy levelled FE) / σ{what}"),
                        colour_bar(m.range, 1.0, "z (σ)"),
                    )
                }
                MapKind::Status => (
                    format!("point status: {}", counts_text(fr)),
                    MapLegend::Statuses(
                        fr.status_counts
                            .iter()
                            .filter(|(_, k)| *k > 0)
                            .map(|(n, k)| {
                                let css = crate::render::statusmap::status_named(n).map_or(
                                    "#000".to_string(),
                                    crate::render::statusmap::css_colour,
                                );
                                (n.clone(), css, *k)
                            })
                            .collect(),
                    ),
                ),
            };
            panels.push(MapPanel {
                image: MapImage { title, png },
                legend,
                scale_bar: c.scale_px_per_mm.and_then(|s| ScaleBar::new(m.width_px, s)),
            });
        }
        if !panels.is_empty() {
            maps.push(FrameMaps {
                title: format!(
                    "{} ({} kV, {} MV/m)",
                    r.file,
                    fmt_opt(r.voltage_kv, 2),
                    fmt_opt(r.field_mv_per_m, 1)
                ),
                panels,
            });
        }
        for p in &fr.profiles {
            let k = match profiles.iter().position(|q: &ProfilePlot| q.line == p.line) {
                Some(k) => k,
                None => {
                    profiles.push(ProfilePlot {
                        line: p.line.clone(),
                        title: format!("E_yy along '{}'", p.line),
                        unit: p.unit.clone(),
                        vsg_half: {
                            // the frame's own VSG (an automatic subset or window is known
                            // only from the frame)
                            let px = 0.5 * fr.vsg_px;
                            match (p.unit.as_str(), c.scale_px_per_mm) {
                                ("mm", Some(s)) => px / s,
                                _ => px,
                            }
                        },
                        series: Vec::new(),
                    });
                    profiles.len() - 1
                }
            };
            profiles[k].series.push(ProfileSeries {
                name: format!(
                    "{} kV: peak/far {:.2} ± {:.2}, decay {:.3} ± {:.3} {}{bound}",
                    fmt_opt(r.voltage_kv, 2),
                    p.metrics.peak_to_far,
                    p.sigma.metrics.peak_to_far,
                    p.metrics.decay_length,
                    p.sigma.metrics.decay_length,
                    p.unit
                ),
                points: p.points.clone(),
                fe: false,
                band: p.sigma.stations.iter().map(|s| 2.0 * s).collect(),
                colour: None,
            });
        }
    }
    for cm in comparisons {
        if let Some(k) = profiles.iter().position(|q| q.line == cm.line) {
            let field = fmt_opt(cm.fe_field_mv_per_m, 1);
            profiles[k].series.push(ProfileSeries {
                name: format!(
                    "FE {} ({field} MV/m) levelled: peak/far {:.2}, decay {:.3} {}",
                    cm.fe_file, cm.levelled.peak_to_far, cm.levelled.decay_length, cm.distance_unit
                ),
                points: cm.rows.iter().map(|r| (r.distance, r.levelled)).collect(),
                fe: false,
                band: Vec::new(),
                colour: Some("#000000"),
            });
            profiles[k].series.push(ProfileSeries {
                name: format!(
                    "FE {} ({field} MV/m) raw: peak/far {:.2}, decay {:.3} {}",
                    cm.fe_file, cm.fe.peak_to_far, cm.fe.decay_length, cm.distance_unit
                ),
                points: c
                    .fe_profiles
                    .iter()
                    .find(|f| f.file == cm.fe_file)
                    .map(|f| f.points.clone())
                    .unwrap_or_default(),
                fe: true,
                band: Vec::new(),
                colour: None,
            });
        }
    }
    let side = side_section(c, out, runs);
    let probes = probe_series(c, runs);
    let frames = runs
        .iter()
        .map(|r| FrameRow {
            file: r.record.file.clone(),
            view: r.record.view.name().into(),
            voltage_kv: r.record.voltage_kv,
            field_mv_per_m: r.record.field_mv_per_m,
            voltage_source: c
                .frames
                .iter()
                .find(|f| f.file == r.record.file)
                .map_or_else(
                    || "none".to_string(),
                    |f| {
                        let voltage = if f.doubtful_voltage() {
                            format!("{} (in doubt, not fitted)", f.field_source)
                        } else {
                            f.field_source.clone()
                        };
                        // where the role came from too: `reference: at 0 V (file name)`
                        if f.role.is_empty() {
                            voltage
                        } else {
                            format!("{voltage}; {}: {}", f.role, f.role_source)
                        }
                    },
                ),
            status: r.record.status.clone(),
            detail: match (&r.record.front, &r.record.side, &r.record.error) {
                (_, _, Some(e)) => e.clone(),
                (Some(f), _, _) => {
                    let mut d = format!(
                        "{} of {} points valid, strain at {}, median E_yy {:.5}",
                        f.valid, f.points, f.strain_ok, f.median_eyy
                    );
                    // a frame of an incremental or auto sequence says what it was against
                    if let Some(a) = &f.correlated_against {
                        d.push_str(&format!("; correlated against {a}"));
                    }
                    if f.refound > 0 {
                        d.push_str(&format!(
                            "; {} lost point(s) re-found against the reference",
                            f.refound
                        ));
                    }
                    d
                }
                (_, Some(s), _) => match c.scale_px_per_mm {
                    Some(k) => format!(
                        "κ {:.5} 1/mm (circle {:.5}), chord {:.1} px, dome {:.1} px",
                        s.curvature_per_px * k,
                        s.circle_curvature_per_px * k,
                        s.chord_px,
                        s.dome_px
                    ),
                    None => format!("κ {:.3e} 1/px", s.curvature_per_px),
                },
                _ => String::new(),
            },
            status_counts: r
                .record
                .front
                .as_ref()
                .map(|f| f.status_counts.clone())
                .unwrap_or_default(),
        })
        .collect();
    ReportData {
        title: format!("dicurve report: {}", c.dir.display()),
        settings: vec![
            (
                "scale".into(),
                c.scale_px_per_mm
                    .map_or("none".into(), |s| format!("{s} px/mm")),
            ),
            (
                "DIC".into(),
                format!(
                    "subset {}, step {} px, strain window {}, order {}",
                    match c.dic.subset {
                        Some(s) => format!("{s} px"),
                        None => format!("auto (σ ≤ {} px)", c.dic.max_sigma),
                    },
                    c.dic.step,
                    match c.dic.strain_window {
                        Some(w) => format!("{w} x {w}"),
                        None => format!("auto (strain σ ≤ {})", c.dic.target_strain_noise),
                    },
                    c.dic.strain_order
                ),
            ),
            (
                "reference".into(),
                format!(
                    "{}; {}",
                    c.reference
                        .map_or("none".into(), |r| c.frames[r].file.clone()),
                    match c.dic.reference {
                        ReferenceMode::Fixed => "fixed: every front frame against it",
                        ReferenceMode::Incremental =>
                            "incremental: each front frame against the one before, \
                             accumulated at the reference's grid points",
                        ReferenceMode::Auto =>
                            "auto: front frames against it until the correlation \
                             degrades, then against the last good frame, accumulated at the \
                             reference's grid points",
                    }
                ),
            ),
            (
                "actuator".into(),
                format!(
                    "{} cells x {} mm, stiffener {} mm x {} mm at {} MPa, {} segment(s)",
                    c.actuator.cells,
                    c.actuator.cell_thickness_mm,
                    c.actuator.stiffener_thickness_mm,
                    c.actuator.stiffener_width_mm,
                    c.actuator.stiffener_modulus_mpa,
                    c.actuator.stiffener_segments
                ),
            ),
            ("parameter sources".into(), parameter_sources(c)),
        ],
        assumed: Vec::new(),
        measured,
        model_curve,
        fit: fit.map(|f| {
            (
                f.alpha,
                f.alpha_sigma,
                format!("{:?}", f.width_model).to_lowercase(),
            )
        }),
        // the caller sets it (it needs the side records)
        fit_noise_sigma: f64::NAN,
        kappa_rows: rows
            .iter()
            .filter(|r| r.kappa_per_mm.is_some())
            .map(|r| KappaRow {
                file: r.file.clone(),
                field: r.field_mv_per_m,
                kappa: (
                    r.kappa_per_mm.unwrap_or(f64::NAN),
                    r.sigma_kappa_per_mm.unwrap_or(f64::NAN),
                ),
                circle: (
                    r.kappa_circle_per_mm.unwrap_or(f64::NAN),
                    r.sigma_kappa_circle_per_mm.unwrap_or(f64::NAN),
                ),
                model: r.model,
                fe: r.fe,
                note: r.sigma_note.clone(),
            })
            .collect(),
        kappa_axes: (kappa_axes.0.into(), kappa_axes.1.into()),
        // the FE table is in 1/mm against the field: charted only with a scale
        fe_curvature: if scaled {
            c.fe_curvature.clone()
        } else {
            Vec::new()
        },
        comparisons: comparisons.to_vec(),
        fe_maps: runs
            .iter()
            .filter_map(|r| r.record.front.as_ref().map(|f| (&r.record.file, f)))
            .flat_map(|(file, f)| {
                f.fe_maps.iter().map(move |m| {
                    let c = &m.comparison;
                    format!(
                        "{file} against FE field {}: {} points, RMS of (DIC − levelled FE)/σ \
                         {:.2}, {:.1} % beyond 2σ, {:.2} % beyond 3σ, {} beyond 5σ (largest \
                         {:.1}σ){}: {}.",
                        m.fe_file,
                        c.points,
                        c.rms_z,
                        100.0 * c.beyond_2,
                        100.0 * c.beyond_3,
                        c.beyond_5,
                        c.max_abs_z,
                        block_text(c),
                        match c.verdict {
                            crate::compare::verdict::Verdict::Consistent => {
                                "consistent, the differences are the measurement's noise"
                            }
                            crate::compare::verdict::Verdict::Differs => {
                                "differs beyond the measurement's noise"
                            }
                            crate::compare::verdict::Verdict::Undetermined => "undetermined",
                        }
                    )
                })
            })
            .collect(),
        maps,
        profiles,
        frames,
        warnings: Vec::new(),
        noise: None,
        specification: Vec::new(),
        side,
        probes,
        interactive: super::report_fields::embedded(c, out, runs, comparisons),
    }
}

/// The side views' section: κ(s) of every measured side frame (in mm with a scale, else px),
/// the segment means and the overlay thumbnails; `None` without a measured side frame.
fn side_section(c: &Capture, out: &Path, runs: &[FrameRun]) -> Option<crate::report::SideSection> {
    use crate::output::number::sig4;
    use crate::report::{MapImage, ProfileSeries, SideOverlay, SideSection};
    let (unit, f) = match c.scale_px_per_mm {
        Some(s) => ("mm", s),
        None => ("px", 1.0),
    };
    let mut sec = SideSection {
        length_unit: unit.into(),
        kappa_window: c.side.kappa_window_px / f,
        stiffeners: c
            .side
            .stiffeners_px
            .iter()
            .map(|[a, b]| [a / f, b / f])
            .collect(),
        profiles: Vec::new(),
        segment_heads: Vec::new(),
        segment_rows: Vec::new(),
        overlays: Vec::new(),
    };
    for r in runs.iter().map(|r| &r.record) {
        let Some(sd) = &r.side else { continue };
        let label = match r.voltage_kv {
            Some(v) => format!("{v:.2} kV"),
            None => r.file.clone(),
        };
        sec.profiles.push(ProfileSeries {
            name: format!("{label} ({})", r.file),
            points: sd
                .kappa_profile
                .iter()
                .map(|[s, k]| (s / f, k * f))
                .collect(),
            fe: false,
            band: Vec::new(),
            colour: None,
        });
        if sec.segment_heads.is_empty() {
            let n = sd.segments.len();
            sec.segment_heads = sd
                .segments
                .iter()
                .enumerate()
                .map(|(i, g)| {
                    let kind = g.kind.name();
                    let end = if i + 1 == n && g.kind == crate::curvature::SegmentKind::Between {
                        "tip".to_string()
                    } else {
                        sig4(g.s_end_px / f)
                    };
                    format!("{kind} {}–{end}", sig4(g.s_start_px / f))
                })
                .collect();
        }
        if !sd.segments.is_empty() {
            let mut row = vec![r.file.clone(), fmt_opt(r.voltage_kv, 2)];
            row.extend(sd.segments.iter().map(|g| match g.kappa_per_px {
                Some(k) => format!("{:.5}", k * f),
                None => "–".into(),
            }));
            sec.segment_rows.push(row);
        }
        let dir = record_dir(r);
        if let Ok(png) = std::fs::read(out.join(&dir).join("overlay_thumb.png")) {
            sec.overlays.push(SideOverlay {
                thumb: MapImage {
                    title: format!(
                        "{} ({label}): chord/dome κ {} 1/{unit}",
                        r.file,
                        sig4(sd.curvature_per_px * f)
                    ),
                    png,
                },
                link: dir.join("overlay.png").to_string_lossy().replace('\\', "/"),
            });
        }
    }
    (!sec.profiles.is_empty()).then_some(sec)
}

/// One curve per probe against the frames' voltage (their position when a voltage is missing):
/// E_yy of a point probe, the gauge strain of an extensometer.
fn probe_series(
    c: &Capture,
    runs: &[FrameRun],
) -> Option<(String, Vec<crate::report::ProfileSeries>)> {
    use crate::strain::probes::ProbeAt;
    if c.probes.is_empty() {
        return None;
    }
    let fronts: Vec<&super::record::FrameRecord> = runs
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.front.is_some())
        .collect();
    let by_voltage = fronts.iter().all(|r| r.voltage_kv.is_some());
    let series = c
        .probes
        .iter()
        .map(|p| {
            let gauge = matches!(p.at, ProbeAt::Extensometer(..));
            let points = fronts
                .iter()
                .enumerate()
                .filter_map(|(k, r)| {
                    let x = if by_voltage {
                        r.voltage_kv?
                    } else {
                        (k + 1) as f64
                    };
                    let rd = r.front.as_ref()?.probes.iter().find(|q| q.name == p.name)?;
                    let y = if gauge { rd.gauge_strain } else { rd.eyy };
                    y.is_finite().then_some((x, y))
                })
                .collect();
            crate::report::ProfileSeries {
                name: if gauge {
                    format!("{}: extensometer strain", p.name)
                } else {
                    format!("{}: E_yy", p.name)
                },
                points,
                fe: false,
                band: Vec::new(),
                colour: None,
            }
        })
        .collect();
    let x = if by_voltage {
        "applied voltage (kV)"
    } else {
        "front frame (position in the sequence)"
    };
    Some((x.to_string(), series))
}

/// A colour-bar legend over `range` (or none without one).
fn colour_bar(range: Option<[f64; 2]>, factor: f64, label: &str) -> crate::report::MapLegend {
    match range {
        Some([lo, hi]) => crate::report::MapLegend::ColourBar {
            lo,
            hi,
            factor,
            label: label.into(),
        },
        None => crate::report::MapLegend::None,
    }
}

/// The nonzero point-status counts of a front frame: `ok 1196, no-texture 104`.
fn counts_text(f: &FrontResult) -> String {
    let parts: Vec<String> = f
        .status_counts
        .iter()
        .filter(|(_, k)| *k > 0)
        .map(|(n, k)| format!("{n} {k}"))
        .collect();
    if parts.is_empty() {
        "no points".into()
    } else {
        parts.join(", ")
    }
}

/// Every parameter with its source, defaults marked: `actuator.permittivity 3.21 (default)`.
fn parameter_sources(c: &Capture) -> String {
    c.parameters
        .iter()
        .filter(|p| p.value.is_finite())
        .map(|p| {
            let unit = if p.unit == "1" {
                String::new()
            } else {
                format!(" {}", p.unit)
            };
            format!("{} {}{unit} ({})", p.name, p.value, p.source)
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// An optional number with `d` decimals, `?` when unknown.
fn fmt_opt(v: Option<f64>, d: usize) -> String {
    v.map_or("?".into(), |x| format!("{x:.d$}"))
}

/// The block test of a map comparison as a clause (empty for a record without it).
fn block_text(c: &crate::compare::virtual_dic::MapComparison) -> String {
    if c.blocks == 0 {
        String::new()
    } else {
        format!(
            ", block means χ²/N {:.2} over {} blocks (limit {:.2})",
            c.block_chi2, c.blocks, c.block_limit
        )
    }
}
