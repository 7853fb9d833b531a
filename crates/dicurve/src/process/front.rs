//! One front frame: correlation against the reference, strain, the exports, the E_yy profiles
//! along the stiffener lines, the report's preview maps, and the frame's sidecars.
//!
//! The frame is correlated with the settings of the capture ([`correlate_options`]) over the
//! region of its mask image and ROI shapes ([`crate::correlate::shapes`]) and, when
//! its grid matches, the previous front frame's displacement as the initial guess
//! ([`super::guess`]). Every file goes into the frame's folder, written atomically, and is listed
//! in the record's `outputs`: the exports and `field.json`, exactly as `dicurve correlate` writes
//! them ([`write_field_set`]); the report's previews `eyy_preview.png`, `u_preview.png`,
//! `v_preview.png` and `status_preview.png` ([`crate::render::preview`], at most
//! [`PREVIEW_WIDTH`] px wide, with the outlines of the `[[dic.shapes]]` ROI shapes: white added,
//! black cut; their colour ranges in the record); `guess.bin`, and `profile_<line>.csv` per
//! stiffener line (`distance_px,distance_mm,eyy`). Profile distances run from the line's start
//! on the stiffener edge, in mm with a scale, else in px; the far field starts at
//! `far_from_mm`, else at 60 % of the line's length.
//!
//! The sidecars (the record for `done.json` and `timings.json`) are assembled in one place,
//! [`front_sidecars`]; the caller writes them.

use super::capture::{Capture, CaptureFrame, StiffenerLine};
use super::guess::{guess_bytes, load_guess};
use super::record::{
    base_record, correlate_options, frame_dir, read_bytes, strain_options_at, FrameRecord,
};
use super::results::{FeMap, FrontResult, LineProfile, MapKind, MapPreview};
use crate::compare::fe_displacement::FeDisplacement;
use crate::compare::footprint::Footprint;
use crate::compare::metrics;
use crate::compare::profile_sigma::{profile_sigma, ProfileSigma, SAMPLES};
use crate::compare::virtual_dic::{compare_maps, virtual_dic};
use crate::correlate::tracking::{
    degraded, increment_guess, refind, step, zero_field, AutoLimits, ReferenceMode,
};
use crate::correlate::{Correlation, Correlator, Mask, PreparedReference};
use crate::error::{Error, Result};
use crate::image::inspect::{frame_stats_with_noise, FrameStats};
use crate::image::Frame;
use crate::output::export::Format;
use crate::output::profile_csv::{profile_csv, MmColumn};
use crate::output::sidecar::{FieldRun, Source};
use crate::output::status_counts::status_counts_named;
use crate::output::write::{write_field_set, write_files};
use crate::render::preview::{status_preview_rgb, value_preview_rgb};
use crate::stats::median;
use crate::strain::profile::{ProfileComponent, ProfileLine};
use crate::strain::{StrainField, StrainStatus, UncertaintySummary};
use std::path::Path;
use std::time::Instant;

/// Stage progress callback: (stage, state, seconds, message).
pub(super) type Emit<'a> = dyn FnMut(&str, &str, Option<f64>, Option<String>) + 'a;

/// Inputs shared by the front frames of a run: the reference's bytes (decoded on first use) and
/// the mask's bytes and mask.
pub(super) struct Shared {
    pub(super) reference: Option<(Vec<u8>, Option<Frame>)>,
    /// The reference's statistics for `field.json`, computed for the first front frame.
    pub(super) reference_stats: Option<FrameStats>,
    pub(super) mask: Option<(Vec<u8>, Mask)>,
    /// The correlator of the run: the reference prepared for correlation (pre-filter,
    /// gradients, noise, exclusions) and the deformed frames' buffers, made for the first front
    /// frame and reused for the others.
    pub(super) prepared: Option<Correlator>,
}

/// Wall-clock seconds of a front frame's stages, for `timings.json`.
struct FrontTimes {
    /// When the frame started.
    start: Instant,
    read_s: f64,
    strain_s: f64,
    write_s: f64,
}

/// Processes one front frame; returns the record (written) and timings.
#[allow(clippy::too_many_arguments)]
pub(super) fn front_frame(
    c: &Capture,
    f: &CaptureFrame,
    dir: &Path,
    shared: &mut Shared,
    guess: Option<(&str, &[u8], f64)>,
    prior: Option<&PriorFront>,
    hash: &str,
    emit: &mut Emit,
) -> Result<(FrameRecord, serde_json::Value)> {
    let t0 = Instant::now();
    let reference_file = c
        .reference
        .map(|r| c.frames[r].file.clone())
        .unwrap_or_default();
    let reference_depth = c.reference.map(|r| c.frames[r].depth()).unwrap_or_default();
    // decode the reference once
    let (rbytes, rimg) = shared
        .reference
        .as_mut()
        .ok_or_else(|| Error::Capture("no reference frame".into()))?;
    if rimg.is_none() {
        *rimg = Some(crate::image::decode(
            &reference_file,
            rbytes,
            reference_depth,
        )?);
    }
    let reference_frame = rimg
        .as_ref()
        .ok_or_else(|| Error::Capture("reference not decoded".into()))?;
    let reference = &reference_frame.image;
    let bytes = read_bytes(&c.dir.join(&f.file))?;
    let frame = crate::image::decode(&f.file, &bytes, f.depth())?;
    let img = &frame.image;
    if (img.width(), img.height()) != (reference.width(), reference.height()) {
        return Err(Error::Mismatch(format!(
            "{} is {} x {} px but the reference {} is {} x {} px",
            f.file,
            img.width(),
            img.height(),
            reference_file,
            reference.width(),
            reference.height()
        )));
    }
    let read_s = t0.elapsed().as_secs_f64();
    emit("correlate", "start", None, None);
    let opts = correlate_options(c);
    let init = guess.and_then(|(id, b, r)| load_guess(b, r).map(|g| (id.to_string(), g)));
    let mask = shared.mask.as_ref().map(|m| &m.1);
    let init = init.filter(|(_, g)| {
        crate::correlate::make_grid(img.width(), img.height(), &opts)
            .map(|grid| grid == g.grid)
            .unwrap_or(false)
    });
    // the ROI shapes, over the mask image and drawn on the E_yy preview
    let shapes = crate::correlate::shapes::resolve_shapes(&c.dic.shapes, c.scale_px_per_mm)
        .map_err(|(i, e)| Error::Capture(format!("dic.shapes[{i}].{}: {}", e.key, e.reason)))?;
    if shared.prepared.is_none() {
        let region = crate::correlate::shapes::region_mask(
            &shapes,
            mask,
            reference.width(),
            reference.height(),
        )?;
        shared.prepared = Some(Correlator::from_prepared(PreparedReference::new(
            reference,
            &opts,
            region.as_ref(),
        )?));
    }
    let prepared = shared
        .prepared
        .as_ref()
        .ok_or_else(|| Error::Capture("reference not prepared".into()))?;
    let (mut cor, against) =
        correlate_against_chain(c, dir, prepared, img, init.as_ref().map(|g| &g.1), prior)?;
    // against an earlier frame, the points lost on the way are looked for against the
    // reference itself
    let refound = match against {
        Some(_) => refind(prepared.reference(), img, &mut cor.field)?,
        None => 0,
    };
    emit("correlate", "done", Some(cor.timings.total_s), None);
    let t1 = Instant::now();
    let strain = c.dic.strain_of(&cor.field, &opts)?;
    let strain_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let formats = Format::parse_list(&c.dic.formats.join(","))?;
    let columns = match &c.dic.fields {
        Some(f) => {
            let cols = crate::output::columns::parse_columns(&f.join(","))?;
            crate::output::columns::check_columns(&cols, c.scale_px_per_mm)?;
            Some(cols)
        }
        None => None,
    };
    let setup = c.setup.to_setup();
    let run = FieldRun {
        reference: Source {
            file: reference_file.clone(),
            frame: reference_frame,
            stats: Some(
                shared
                    .reference_stats
                    .get_or_insert_with(|| {
                        frame_stats_with_noise(reference, opts.subset, prepared.reference().noise())
                    })
                    .clone(),
            ),
        },
        deformed: Source::new(f.file.clone(), &frame),
        mask: c.dic.mask.as_ref().map(|p| p.display().to_string()),
        settings: &opts,
        correlation: &cor,
        strain: &strain,
        px_per_mm: c.scale_px_per_mm,
        formats: &formats,
        columns: columns.as_deref(),
        maps_on: c.dic.maps_on,
        setup: Some(&setup),
    };
    // the timings go into timings.json, so that a frame's results are the same bytes on every
    // run; the exports and field.json are written while the report's previews and the
    // stiffener profiles are made, then those (and guess.bin, chain.bin) are written in
    // parallel, each atomically, listed in a fixed order after the exports
    let eyy = ProfileComponent::Eyy.values_from_strain(&cor.field, &strain);
    let grid = cor.field.grid;
    let (exports, made) = rayon::join(
        || write_field_set(dir, &run, None),
        || {
            rayon::join(
                || previews(reference, &cor.field, &eyy, &shapes),
                || {
                    use rayon::prelude::*;
                    c.stiffener_lines
                        .par_iter()
                        .map(|l| stiffener_profile(l, &cor.field, &eyy, c, strain.window))
                        .collect::<Result<Vec<_>>>()
                },
            )
        },
    );
    let mut outputs = exports?;
    let (previews, lines) = (made.0?, made.1?);
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let mut maps = Vec::new();
    for (map, png) in previews {
        files.push((map.file.clone(), png));
        maps.push(map);
    }
    // each FE displacement field of this load case, levelled by virtual DIC, map to map
    let mut fe_maps = Vec::new();
    let mut fe_warnings = Vec::new();
    for fe in c.fe_fields.iter().filter(|fe| fe.matches(f.field_mv_per_m)) {
        let Some(s) = c.scale_px_per_mm else {
            fe_warnings.push(format!(
                "FE field {}: no scale_px_per_mm, cannot place it on the frame",
                fe.file
            ));
            continue;
        };
        let compared = FeDisplacement::from_rows(&fe.rows, s, c.fe_origin_px)
            .and_then(|g| virtual_dic(reference, &g, &opts, &strain_options_at(c, strain.window)))
            .and_then(|v| compare_maps(&strain, &v));
        let (z, m) = match compared {
            Ok(x) => x,
            Err(e) => {
                fe_warnings.push(format!("FE field {}: not compared: {e}", fe.file));
                continue;
            }
        };
        let name = format!("fe_z{}_preview.png", fe_maps.len());
        let (w, h, rgb, range) = value_preview_rgb(reference, &grid, &z)?;
        let png = preview_png(with_outlines((w, h, rgb), &shapes), &name)?;
        files.push((name.clone(), png));
        maps.push(MapPreview {
            kind: MapKind::FeZ,
            file: name.clone(),
            range: range.map(|(a, b)| [a, b]),
            width_px: w,
        });
        fe_maps.push(FeMap {
            fe_file: fe.file.clone(),
            comparison: m,
            map: name,
        });
    }
    files.push(("guess.bin".into(), guess_bytes(&cor.field)));
    if c.dic.reference != ReferenceMode::Fixed {
        files.push(("chain.bin".into(), super::chain::chain_bytes(&cor.field)));
    }
    let mut profiles = Vec::new();
    for (name, csv, profile) in lines {
        files.push((name, csv.into_bytes()));
        profiles.push(profile);
    }
    outputs.extend(write_files(dir, files)?);
    let write_s = t2.elapsed().as_secs_f64();
    let (mut rec, timings) = front_sidecars(
        f,
        hash,
        &cor,
        &strain,
        init.map(|g| g.0),
        against,
        refound,
        profiles,
        maps,
        c.probes
            .iter()
            .map(|p| p.read(&cor.field, &strain))
            .collect(),
        cor.warnings(&opts),
        outputs,
        FrontTimes {
            start: t0,
            read_s,
            strain_s,
            write_s,
        },
    );
    // a colour frame or a bit depth unlike the reference's is said (the reference's own
    // conversion once, in its own frame, not in every other)
    let own = format!("{reference_file}:");
    let notes: Vec<String> = crate::correlate::pair_notes(
        (&reference_file, &reference_frame.info),
        (&f.file, &frame.info),
    )
    .into_iter()
    .filter(|n| !n.starts_with(&own))
    .collect();
    if let Some(fr) = rec.front.as_mut() {
        fr.warnings.extend(notes);
        fr.warnings.extend(fe_warnings);
        fr.fe_maps = fe_maps;
    }
    Ok((rec, timings))
}

/// The previous successful front frame of a sequence, for the next to be correlated against:
/// its file, its folder (with `chain.bin`) and the frame it was itself correlated against.
pub(super) struct PriorFront {
    /// Its file, relative to the capture folder.
    pub(super) file: String,
    /// Its output folder.
    pub(super) dir: std::path::PathBuf,
    /// The front frame it was correlated against (`None`: the capture's reference).
    pub(super) against: Option<String>,
}

/// The frame's field at the reference's grid points and the frame it was correlated against
/// (`None`: the capture's reference): with `fixed` (or no earlier frame) against the reference;
/// with `incremental` against the previous frame, composed onto its accumulated field; with
/// `auto` against the frame the previous one was correlated against, moved to the previous
/// frame when that correlation falls below the [`AutoLimits`]. The caller re-finds the points
/// lost on the way ([`refind`]).
fn correlate_against_chain(
    c: &Capture,
    dir: &Path,
    prepared: &Correlator,
    img: &crate::image::Image,
    init: Option<&crate::field::Field>,
    prior: Option<&PriorFront>,
) -> Result<(Correlation, Option<String>)> {
    let direct = || prepared.correlate_from(img, init);
    let Some(prior) = prior.filter(|_| c.dic.reference != ReferenceMode::Fixed) else {
        return Ok((direct()?, None));
    };
    let out = dir.parent().and_then(Path::parent).unwrap_or(dir);
    // against an earlier front frame `file` whose folder is `fdir`
    let load = |fdir: &Path| -> Result<crate::field::Field> {
        let chain = std::fs::read(fdir.join("chain.bin")).map_err(|e| Error::io(fdir, e))?;
        super::chain::load_chain(&chain).ok_or_else(|| {
            Error::Capture(format!(
                "{}: chain.bin is not a sequence field",
                fdir.display()
            ))
        })
    };
    let dir_of = |file: &str| -> std::path::PathBuf {
        match c.frames.iter().find(|g| g.file == file) {
            Some(g) => frame_dir(out, g),
            None => out.join("front").join("missing"),
        }
    };
    // against an earlier front frame `file` whose folder is `fdir`, starting from `start`
    let against_frame = |file: &str, fdir: &Path, start: Start| -> Result<Correlation> {
        let base = load(fdir)?;
        let guess = match start {
            Start::Seeds => None,
            // the increment into that frame (the previous one of an incremental chain)
            Start::LastIncrement => {
                let before = match &prior.against {
                    Some(f) => load(&dir_of(f)).ok(),
                    None => Some(zero_field(base.grid)),
                };
                before.and_then(|b| increment_guess(&base, &b).ok())
            }
            // from that frame to where another correlation put this one's points
            Start::Estimate(e) => increment_guess(e, &base).ok(),
        };
        let depth = c
            .frames
            .iter()
            .find(|g| g.file == file)
            .map(|g| g.depth())
            .unwrap_or_default();
        let frame = crate::image::decode(file, &read_bytes(&c.dir.join(file))?, depth)?;
        let reference = PreparedReference::new(&frame.image, &correlate_options(c), None)?;
        let (mut inc, field) = step(&reference, &base, img, guess.as_ref())?;
        inc.field = field;
        Ok(inc)
    };
    match c.dic.reference {
        ReferenceMode::Fixed => Ok((direct()?, None)),
        ReferenceMode::Incremental => Ok((
            against_frame(&prior.file, &prior.dir, Start::LastIncrement)?,
            Some(prior.file.clone()),
        )),
        ReferenceMode::Auto => {
            let current = prior.against.clone();
            let (first, base) = match &current {
                None => {
                    let g =
                        crate::correlate::make_grid(img.width(), img.height(), prepared.options())?;
                    (direct()?, zero_field(g))
                }
                Some(file) => {
                    let d = dir_of(file);
                    let base = std::fs::read(d.join("chain.bin"))
                        .ok()
                        .and_then(|b| super::chain::load_chain(&b))
                        .ok_or_else(|| Error::Capture(format!("{}: no chain.bin", d.display())))?;
                    // from where the previous frame was (as `fixed` starts from the previous
                    // frame's field)
                    let start = match load(&prior.dir) {
                        Ok(previous) => against_frame(file, &d, Start::Estimate(&previous))?,
                        Err(_) => against_frame(file, &d, Start::Seeds)?,
                    };
                    (start, base)
                }
            };
            // the share of the still-tracked points that this correlation keeps, and its ZNCC
            let moved = current.as_deref() != Some(prior.file.as_str());
            if moved && degraded(&base, &first, &AutoLimits::default()) {
                Ok((
                    against_frame(&prior.file, &prior.dir, Start::Estimate(&first.field))?,
                    Some(prior.file.clone()),
                ))
            } else {
                Ok((first, current))
            }
        }
    }
}

/// Where a correlation against an earlier frame of a sequence starts.
enum Start<'a> {
    /// FFT seeds.
    Seeds,
    /// The increment into that frame, again.
    LastIncrement,
    /// The increment from that frame to this frame's accumulated field as estimated otherwise
    /// (the degraded correlation that moved `auto`'s reference).
    Estimate(&'a crate::field::Field),
}

/// The line of a stiffener line's profile.
pub(super) fn profile_line(l: &StiffenerLine) -> ProfileLine {
    ProfileLine {
        from: (l.from[0], l.from[1]),
        to: (l.to[0], l.to[1]),
        width: l.width_px,
    }
}

/// Where a stiffener line's far field starts, in the profile's unit (mm with a scale, else px).
pub(super) fn far_from(l: &StiffenerLine, scale_px_per_mm: Option<f64>) -> f64 {
    let k = scale_px_per_mm.map_or(1.0, |s| 1.0 / s);
    match l.far_from_mm {
        Some(mm) => mm, // without a scale taken as px
        None => 0.6 * profile_line(l).length() * k,
    }
}

/// The E_yy profile along one stiffener line: its CSV's file name, the CSV text and the
/// profile with its metrics, their σ and the footprint (`window`: the strain window the frame
/// used).
fn stiffener_profile(
    l: &StiffenerLine,
    field: &crate::field::Field,
    eyy: &[f64],
    c: &Capture,
    window: usize,
) -> Result<(String, String, LineProfile)> {
    let line = profile_line(l);
    let p = line.sample(&field.grid, eyy)?;
    let scale_px_per_mm = c.scale_px_per_mm;
    let (unit, k) = match scale_px_per_mm {
        Some(s) => ("mm", 1.0 / s),
        None => ("px", 1.0),
    };
    let far = far_from(l, scale_px_per_mm);
    let in_unit =
        |p: &[(f64, f64)]| -> Vec<(f64, f64)> { p.iter().map(|&(d, v)| (d * k, v)).collect() };
    let pts = in_unit(&p);
    let opts = correlate_options(c);
    let strain = strain_options_at(c, window);
    let subset = opts.subset_of(field);
    let of = |q: &[(f64, f64)]| metrics(&in_unit(q), far);
    // one seed per line, so that a rerun gives the same σ
    let seed = l.name.bytes().fold(0xD1CE_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3)
    });
    // a frame without measured points near the line has a profile of NaN and no σ
    let sigma = profile_sigma(field, &line, &strain, subset, &of, SAMPLES, seed)
        .unwrap_or_else(|_| ProfileSigma::unknown(pts.len()));
    let footprint = Footprint::of(field, &line, strain.window, subset);
    let name = format!("profile_{}.csv", sanitize(&l.name));
    let profile = LineProfile {
        line: l.name.clone(),
        file: name.clone(),
        unit: unit.into(),
        metrics: metrics(&pts, far),
        points: pts,
        sigma,
        footprint,
    };
    Ok((
        name,
        profile_csv(&p, scale_px_per_mm, "eyy", MmColumn::Always),
        profile,
    ))
}

/// The front frame's sidecars: its record (for `done.json`, with the results and `outputs`) and
/// its timings (for `timings.json`).
#[allow(clippy::too_many_arguments)]
fn front_sidecars(
    f: &CaptureFrame,
    hash: &str,
    cor: &Correlation,
    strain: &StrainField,
    guess_from: Option<String>,
    correlated_against: Option<String>,
    refound: usize,
    profiles: Vec<LineProfile>,
    maps: Vec<MapPreview>,
    probes: Vec<crate::strain::probes::ProbeReading>,
    warnings: Vec<String>,
    outputs: Vec<String>,
    times: FrontTimes,
) -> (FrameRecord, serde_json::Value) {
    let ok: Vec<usize> = (0..strain.status.len())
        .filter(|&k| strain.status[k] == StrainStatus::Ok)
        .collect();
    let mut rec = base_record(f, "ok", hash);
    rec.front = Some(FrontResult {
        points: cor.field.points.len(),
        valid: cor.field.valid_count(),
        strain_ok: ok.len(),
        status_counts: status_counts_named(&cor.field.status_counts()),
        vsg_px: strain.vsg_px,
        strain_window: Some(strain.window),
        median_subset_px: cor.field.median_subset_px(),
        median_eyy: median(ok.iter().map(|&k| strain.values[k].eyy).collect()),
        median_exx: median(ok.iter().map(|&k| strain.values[k].exx).collect()),
        uncertainty: UncertaintySummary::of(&cor.field, strain),
        guess_from,
        correlated_against,
        refound,
        profiles,
        maps,
        probes,
        warnings,
        fe_maps: Vec::new(),
    });
    let timings = serde_json::json!({
        "read_s": times.read_s, "correlation": cor.timings, "strain_s": times.strain_s,
        "write_s": times.write_s, "total_s": times.start.elapsed().as_secs_f64(),
        "solver": cor.stats,
    });
    rec.outputs = outputs;
    (rec, timings)
}

/// The report's preview maps of a front frame, each with its PNG: E_yy, u, v (NaN where not
/// measured) and the point status, with the outlines of the ROI shapes, made in parallel and
/// returned in that order.
fn previews(
    reference: &crate::image::Image,
    field: &crate::field::Field,
    eyy: &[f64],
    shapes: &[crate::correlate::shapes::RoiShape],
) -> Result<Vec<(MapPreview, Vec<u8>)>> {
    use rayon::prelude::*;
    let disp = |f: fn(&crate::field::Point) -> f64| -> Vec<f64> {
        field
            .points
            .iter()
            .map(|p| if p.is_ok() { f(p) } else { f64::NAN })
            .collect()
    };
    [MapKind::Eyy, MapKind::U, MapKind::V, MapKind::Status]
        .par_iter()
        .map(|&kind| -> Result<(MapPreview, Vec<u8>)> {
            let name = format!("{}_preview.png", kind.name());
            let (w, h, rgb, range) = match kind {
                MapKind::Status => {
                    let (w, h, rgb) = status_preview_rgb(reference, field)?;
                    (w, h, rgb, None)
                }
                _ => {
                    let vals = match kind {
                        MapKind::U => disp(|p| p.warp.u),
                        MapKind::V => disp(|p| p.warp.v),
                        _ => eyy.to_vec(),
                    };
                    value_preview_rgb(reference, &field.grid, &vals)?
                }
            };
            let what = match kind {
                MapKind::Status => "status preview PNG".to_string(),
                _ => name.clone(),
            };
            let png = preview_png(with_outlines((w, h, rgb), shapes), &what)?;
            let map = MapPreview {
                kind,
                file: name,
                range: range.map(|(a, b)| [a, b]),
                width_px: w,
            };
            Ok((map, png))
        })
        .collect()
}

/// The outlines of the ROI shapes drawn on a map (3 px wide: white for an added shape, black
/// for a cut one).
fn with_outlines(
    (w, h, rgb): (usize, usize, Vec<u8>),
    shapes: &[crate::correlate::shapes::RoiShape],
) -> (usize, usize, Vec<u8>) {
    if shapes.is_empty() {
        return (w, h, rgb);
    }
    let mut cv = crate::render::canvas::Canvas::new(w, h, rgb);
    cv.pen = 1;
    for sh in shapes {
        let c = if sh.cut { [0, 0, 0] } else { [255, 255, 255] };
        cv.polyline(&sh.geometry.outline(), c);
    }
    (w, h, cv.rgb)
}

/// A map's RGB bytes reduced to at most [`PREVIEW_WIDTH`] px wide (box average) as a PNG;
/// `what` names it in the error.
fn preview_png((w, h, rgb): (usize, usize, Vec<u8>), what: &str) -> Result<Vec<u8>> {
    crate::render::thumbnail::shrink_png(w, h, &rgb, PREVIEW_WIDTH, what)
}

/// Width limit of the report's preview maps (px).
pub(crate) const PREVIEW_WIDTH: usize = 820;

/// A line name as a file-name part: ASCII letters, digits, `-` and `_` kept, others `_`.
pub(super) fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}
