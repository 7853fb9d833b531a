//! `process`: every result of a capture folder, resumable and reproducible.
//!
//! Order of work (the capture order, [`crate::process::capture`]): front frames by field, each
//! correlated against the reference with the displacement of the previous successful front
//! frame as the initial guess, scaled by `(Φ0/Φ0_prev)²` since strain grows with ε_el ∝ Φ0²
//! (read back from that frame's `guess.bin`, so the guess is the same whether that frame was
//! computed in this run or an earlier one), then strain, the
//! exports, E_yy profiles along the stiffener lines; then side frames (curvature). Side views
//! never enter DIC and front views never enter the curvature path.
//!
//! Every frame's outputs go to `OUT/<view>/<id>/`, each written atomically, then `timings.json`,
//! then the completion record `done.json` last, holding the frame's results and a 64-bit
//! FNV-1a hash of the settings (as JSON) and the input bytes (frame, reference, mask, and the
//! `guess.bin` it was seeded from, so a changed previous frame recomputes the next). A frame
//! whose record exists with the same hash and all listed outputs present is not recomputed
//! (unless `force`). A killed run therefore leaves only complete frames behind, and a rerun
//! finishes the rest. A frame that fails leaves `failed.json` (never trusted for skipping).
//!
//! Finishing ([`finalise`]) works from the records alone: model fit (α by least squares,
//! [`crate::model`]), FE comparisons ([`crate::compare`]), `curvature.csv`, `summary.json` and
//! `report.html`. Wall-clock timings appear only in `timings.json` files and `summary.json`;
//! every other output is a function of the inputs and settings.
//!
//! Sharding: `shard = (k, n)` (1-based k) processes the frames whose index in the capture
//! order is `≡ k − 1 (mod n)`, writes `shard-k-of-n.json` instead of the summary and report,
//! and [`merge`] joins shard outputs. Within a shard the initial guess comes from the previous
//! front frame of the same shard.

pub mod capture;

use crate::compare::{metrics, rms_difference, serde_nan, Comparison, ProfileMetrics};
use crate::correlate::{correlate, CorrelateOptions, Mask, Roi};
use crate::curvature::{measure_side_view, overlay::overlay_png, CurvatureOptions};
use crate::error::{Error, Result};
use crate::field::{Field, Grid, Point, Status, Warp};
use crate::image::{DepthOverride, Image};
use crate::io::{create_dir, write_atomic};
use crate::model::{fit_alpha, AlphaFit, WidthModel};
use crate::output::export::{render_outputs, Format, Outputs};
use crate::process::capture::{Capture, CaptureFrame, View};
use crate::render::statusmap::status_map_rgb;
use crate::render::strainmap::{strain_map_rgb, StrainComponent};
use crate::stats::median;
use crate::strain::profile::{line_profile, ProfileComponent};
use crate::strain::{compute_strain, StrainOptions, StrainStatus, UncertaintySummary};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// 64-bit FNV-1a.
#[derive(Clone, Copy, Debug)]
pub struct Fnv(pub u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    pub fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    /// Writes the length first, so that concatenations are unambiguous.
    pub fn part(&mut self, bytes: &[u8]) {
        self.write(&(bytes.len() as u64).to_le_bytes());
        self.write(bytes);
    }
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// How `process` runs.
#[derive(Clone, Debug, Default)]
pub struct ProcessOptions {
    pub out: PathBuf,
    pub force: bool,
    /// (k, n), 1-based k.
    pub shard: Option<(usize, usize)>,
}

/// One progress event.
#[derive(Clone, Debug, Serialize)]
pub struct Progress {
    /// 1-based position among the frames this run handles, and their count.
    pub index: usize,
    pub total: usize,
    pub file: String,
    pub view: View,
    /// read, correlate, strain, write, curvature, frame, finalise.
    pub stage: String,
    /// start, done, skipped (up to date), failed.
    pub state: String,
    pub seconds: Option<f64>,
    pub message: Option<String>,
}

/// Results of a front frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontResult {
    pub points: usize,
    pub valid: usize,
    pub strain_ok: usize,
    pub status_counts: Vec<(String, usize)>,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub vsg_px: f64,
    /// Median E_yy and E_xx over the points with strain.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_eyy: f64,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_exx: f64,
    /// Medians of the predicted σ of u, v (px) and of the strains (all NaN in a record written
    /// before they existed).
    #[serde(default)]
    pub uncertainty: UncertaintySummary,
    /// The frame whose displacement seeded this one.
    pub guess_from: Option<String>,
    pub profiles: Vec<LineProfile>,
}

/// An E_yy profile along a stiffener line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineProfile {
    pub line: String,
    pub file: String,
    /// "mm" with a scale, else "px".
    pub unit: String,
    /// (distance, E_yy) in `unit`.
    #[serde(deserialize_with = "serde_nan::pairs")]
    pub points: Vec<(f64, f64)>,
    pub metrics: ProfileMetrics,
}

/// Results of a side frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideResult {
    #[serde(deserialize_with = "serde_nan::f64")]
    pub chord_px: f64,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub dome_px: f64,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub curvature_per_px: f64,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub circle_curvature_per_px: f64,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub circle_rms_px: f64,
    pub non_circular: bool,
    #[serde(deserialize_with = "serde_nan::f64")]
    pub thickness_px: f64,
}

/// The per-frame record (`done.json` / `failed.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    pub file: String,
    pub id: String,
    pub view: View,
    pub voltage_kv: Option<f64>,
    pub field_mv_per_m: Option<f64>,
    /// ok, reference or failed.
    pub status: String,
    pub error: Option<String>,
    pub hash: String,
    pub outputs: Vec<String>,
    pub front: Option<FrontResult>,
    pub side: Option<SideResult>,
}

/// What happened to a frame in this run.
#[derive(Clone, Debug, Serialize)]
pub struct FrameRun {
    pub record: FrameRecord,
    /// Computed in this run (false: up to date from an earlier run, or another shard).
    pub recomputed: bool,
    pub timings: Option<serde_json::Value>,
}

/// The outcome of `process` (or `merge`).
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub frames: usize,
    pub recomputed: usize,
    pub failed: usize,
    pub total_s: f64,
    pub report: Option<PathBuf>,
    pub summary: PathBuf,
}

fn frame_dir(out: &Path, f: &CaptureFrame) -> PathBuf {
    out.join(f.view.name()).join(&f.id)
}

fn js<T: Serialize>(v: &T) -> Result<Vec<u8>> {
    serde_json::to_vec_pretty(v).map_err(|e| Error::Encode {
        what: "JSON".into(),
        reason: e.to_string(),
    })
}

fn read_json<T: for<'de> Deserialize<'de>>(p: &Path) -> Option<T> {
    let b = std::fs::read(p).ok()?;
    serde_json::from_slice(&b).ok()
}

/// The correlation settings of a capture.
pub fn correlate_options(c: &Capture) -> CorrelateOptions {
    CorrelateOptions {
        subset: c.dic.subset,
        step: c.dic.step,
        roi: c.dic.roi.map(|r| Roi {
            x0: r[0],
            y0: r[1],
            x1: r[2],
            y1: r[3],
        }),
        prefilter_sigma: c.dic.prefilter,
        min_zncc: c.dic.min_zncc,
        min_valid_share: c.dic.min_valid_share,
        max_sigma: c.dic.max_sigma,
        min_texture: c.dic.min_texture,
        ..Default::default()
    }
}

fn strain_options(c: &Capture) -> StrainOptions {
    StrainOptions {
        window: c.dic.strain_window,
        order: c.dic.strain_order,
    }
}

/// Settings that enter the hash of front frames.
fn front_settings(c: &Capture) -> Result<Vec<u8>> {
    js(&serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "correlate": correlate_options(c),
        "strain": strain_options(c),
        "formats": c.dic.formats,
        "scale": c.scale_px_per_mm,
        "lines": c.stiffener_lines,
    }))
}

fn side_settings(c: &Capture) -> Result<Vec<u8>> {
    js(&serde_json::json!({
        "version": env!("CARGO_PKG_VERSION"),
        "curvature": "default options",
        "scale": c.scale_px_per_mm,
    }))
}

fn read_bytes(p: &Path) -> Result<Vec<u8>> {
    std::fs::read(p).map_err(|e| Error::io(p, e))
}

/// Removes temporary files (`.name.tmp-PID`) left by an interrupted run in `dir`.
fn clean_temps(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if n.starts_with('.') && n.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

fn up_to_date(dir: &Path, hash: &str) -> Option<FrameRecord> {
    let r: FrameRecord = read_json(&dir.join("done.json"))?;
    (r.hash == hash && r.outputs.iter().all(|o| dir.join(o).is_file())).then_some(r)
}

/// `guess.bin`: magic, x0, y0, step, nx, ny (u64 LE), then u, v (f64 LE) per point, NaN where
/// invalid. Read back ([`load_guess`]) scaled, with the displacement gradient of each point from
/// differences of its grid neighbours.
fn guess_bytes(f: &Field) -> Vec<u8> {
    let g = f.grid;
    let mut b = b"DCGUESS1".to_vec();
    for v in [g.x0, g.y0, g.step, g.nx, g.ny] {
        b.extend((v as u64).to_le_bytes());
    }
    for p in &f.points {
        let (u, v) = if p.is_ok() {
            (p.warp.u, p.warp.v)
        } else {
            (f64::NAN, f64::NAN)
        };
        b.extend(u.to_le_bytes());
        b.extend(v.to_le_bytes());
    }
    b
}

fn load_guess(b: &[u8], scale: f64) -> Option<Field> {
    if b.len() < 48 || &b[..8] != b"DCGUESS1" {
        return None;
    }
    let rd = |k: usize| -> Option<[u8; 8]> { b.get(k..k + 8)?.try_into().ok() };
    let mut h = [0usize; 5];
    for (i, v) in h.iter_mut().enumerate() {
        *v = u64::from_le_bytes(rd(8 + 8 * i)?) as usize;
    }
    let grid = Grid {
        x0: h[0],
        y0: h[1],
        step: h[2],
        nx: h[3],
        ny: h[4],
    };
    if b.len() != 48 + 16 * grid.len() {
        return None;
    }
    let uv: Vec<(f64, f64)> = (0..grid.len())
        .map(|k| {
            let u = f64::from_le_bytes(rd(48 + 16 * k).unwrap_or([0; 8]));
            let v = f64::from_le_bytes(rd(56 + 16 * k).unwrap_or([0; 8]));
            (u * scale, v * scale)
        })
        .collect();
    let (nx, ny, st) = (grid.nx, grid.ny, grid.step as f64);
    // gradient by differences of the neighbours (central where both exist, else one-sided)
    let diff = |k: usize, lo: Option<usize>, hi: Option<usize>, comp: fn(&(f64, f64)) -> f64| {
        let c = comp(&uv[k]);
        let l = lo.map(|i| comp(&uv[i])).filter(|x| x.is_finite());
        let h = hi.map(|i| comp(&uv[i])).filter(|x| x.is_finite());
        match (l, h) {
            (Some(l), Some(h)) => (h - l) / (2.0 * st),
            (Some(l), None) => (c - l) / st,
            (None, Some(h)) => (h - c) / st,
            (None, None) => 0.0,
        }
    };
    let points = (0..grid.len())
        .map(|k| {
            let (u, v) = uv[k];
            if !(u.is_finite() && v.is_finite()) {
                return Point::invalid(Status::Unreached);
            }
            let (i, j) = (k % nx, k / nx);
            let xl = (i > 0).then(|| k - 1);
            let xh = (i + 1 < nx).then(|| k + 1);
            let yl = (j > 0).then(|| k - nx);
            let yh = (j + 1 < ny).then(|| k + nx);
            Point {
                warp: Warp {
                    u,
                    ux: diff(k, xl, xh, |p| p.0),
                    uy: diff(k, yl, yh, |p| p.0),
                    v,
                    vx: diff(k, xl, xh, |p| p.1),
                    vy: diff(k, yl, yh, |p| p.1),
                },
                zncc: 1.0,
                iterations: 0,
                status: Status::Ok,
                sigma_u: f64::NAN,
                sigma_v: f64::NAN,
            }
        })
        .collect();
    Some(Field { grid, points })
}

/// A map's RGB bytes reduced to at most 1000 px wide (box average) as a PNG, for the report;
/// `what` names it in the error.
fn preview_png((w, h, rgb): (usize, usize, Vec<u8>), what: &str) -> Result<Vec<u8>> {
    let f = w.div_ceil(1000).max(1);
    let (ow, oh) = (w / f, h / f);
    let mut out = vec![0u8; ow * oh * 3];
    for j in 0..oh {
        for i in 0..ow {
            for c in 0..3 {
                let mut s = 0u32;
                for b in 0..f {
                    for a in 0..f {
                        s += u32::from(rgb[((j * f + b) * w + i * f + a) * 3 + c]);
                    }
                }
                out[(j * ow + i) * 3 + c] = (s / (f * f) as u32) as u8;
            }
        }
    }
    crate::render::strainmap::encode_rgb_png(ow, oh, &out, what)
}

/// The factor the previous frame's displacement is scaled by as this frame's guess: strains
/// grow with ε_el ∝ Φ0², so `(Φ0 / Φ0_prev)²` when both fields are known and positive, else 1.
pub fn guess_ratio(prev: Option<f64>, this: Option<f64>) -> f64 {
    match (prev, this) {
        (Some(p), Some(t)) if p > 0.0 && t >= 0.0 && p.is_finite() && t.is_finite() => {
            (t / p).powi(2).clamp(0.0, 100.0)
        }
        _ => 1.0,
    }
}

fn base_record(f: &CaptureFrame, status: &str, hash: &str) -> FrameRecord {
    FrameRecord {
        file: f.file.clone(),
        id: f.id.clone(),
        view: f.view,
        voltage_kv: f.voltage_kv,
        field_mv_per_m: f.field_mv_per_m,
        status: status.into(),
        error: None,
        hash: hash.into(),
        outputs: Vec::new(),
        front: None,
        side: None,
    }
}

/// Stage progress callback: (stage, state, seconds, message).
type Emit<'a> = dyn FnMut(&str, &str, Option<f64>, Option<String>) + 'a;

struct Shared {
    reference: Option<(Vec<u8>, Option<Image>)>,
    mask: Option<(Vec<u8>, Mask)>,
}

/// Processes one front frame; returns the record (written) and timings.
#[allow(clippy::too_many_arguments)]
fn front_frame(
    c: &Capture,
    f: &CaptureFrame,
    dir: &Path,
    shared: &mut Shared,
    guess: Option<(&str, &[u8], f64)>,
    hash: &str,
    emit: &mut Emit,
) -> Result<(FrameRecord, serde_json::Value)> {
    let t0 = Instant::now();
    let reference_file = c
        .reference
        .map(|r| c.frames[r].file.clone())
        .unwrap_or_default();
    // decode the reference once
    let (rbytes, rimg) = shared
        .reference
        .as_mut()
        .ok_or_else(|| Error::Capture("no reference frame".into()))?;
    if rimg.is_none() {
        *rimg = Some(crate::image::decode(&reference_file, rbytes, DepthOverride::Auto)?.image);
    }
    let reference = rimg
        .as_ref()
        .ok_or_else(|| Error::Capture("reference not decoded".into()))?;
    let bytes = read_bytes(&c.dir.join(&f.file))?;
    let img = crate::image::decode(&f.file, &bytes, DepthOverride::Auto)?.image;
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
    let cor = correlate(reference, &img, &opts, mask, init.as_ref().map(|g| &g.1))?;
    emit("correlate", "done", Some(cor.timings.total_s), None);
    let t1 = Instant::now();
    let strain = compute_strain(&cor.field, &strain_options(c), opts.subset)?;
    let strain_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let formats = Format::parse_list(&c.dic.formats.join(","))?;
    let mut outputs = Vec::new();
    let put = |name: &str, b: &[u8], outputs: &mut Vec<String>| -> Result<()> {
        write_atomic(&dir.join(name), b)?;
        outputs.push(name.to_string());
        Ok(())
    };
    for (name, b) in render_outputs(&Outputs {
        field: &cor.field,
        strain: Some(&strain),
        reference: Some(reference),
        px_per_mm: c.scale_px_per_mm,
        formats: &formats,
    })? {
        put(&name, &b, &mut outputs)?;
    }
    put(
        "eyy_preview.png",
        &preview_png(
            strain_map_rgb(reference, &strain, StrainComponent::Eyy, c.scale_px_per_mm)?,
            "E_yy preview PNG",
        )?,
        &mut outputs,
    )?;
    put(
        "status_preview.png",
        &preview_png(status_map_rgb(reference, &cor.field)?, "status preview PNG")?,
        &mut outputs,
    )?;
    put("guess.bin", &guess_bytes(&cor.field), &mut outputs)?;
    let eyy = ProfileComponent::Eyy.values_from_strain(&cor.field, &strain);
    let mut profiles = Vec::new();
    for l in &c.stiffener_lines {
        let p = line_profile(
            &cor.field.grid,
            &eyy,
            (l.from[0], l.from[1]),
            (l.to[0], l.to[1]),
            l.width_px,
        )?;
        let len = ((l.to[0] - l.from[0]).powi(2) + (l.to[1] - l.from[1]).powi(2)).sqrt();
        let (unit, k) = match c.scale_px_per_mm {
            Some(s) => ("mm", 1.0 / s),
            None => ("px", 1.0),
        };
        let far_from = match (l.far_from_mm, c.scale_px_per_mm) {
            (Some(mm), Some(_)) => mm,
            (Some(mm), None) => mm, // no scale: taken as px
            (None, _) => 0.6 * len * k,
        };
        let pts: Vec<(f64, f64)> = p.iter().map(|&(d, v)| (d * k, v)).collect();
        let mut csv = String::from("distance_px,distance_mm,eyy\n");
        for &(d, v) in &p {
            let mm = c
                .scale_px_per_mm
                .map(|s| format!("{:.5}", d / s))
                .unwrap_or_default();
            let v = if v.is_finite() {
                format!("{v:.8}")
            } else {
                "NaN".into()
            };
            csv.push_str(&format!("{d:.3},{mm},{v}\n"));
        }
        let name = format!("profile_{}.csv", sanitize(&l.name));
        put(&name, csv.as_bytes(), &mut outputs)?;
        profiles.push(LineProfile {
            line: l.name.clone(),
            file: name,
            unit: unit.into(),
            metrics: metrics(&pts, far_from),
            points: pts,
        });
    }
    let write_s = t2.elapsed().as_secs_f64();
    let ok: Vec<usize> = (0..strain.status.len())
        .filter(|&k| strain.status[k] == StrainStatus::Ok)
        .collect();
    let mut rec = base_record(f, "ok", hash);
    rec.front = Some(FrontResult {
        points: cor.field.points.len(),
        valid: cor.field.valid_count(),
        strain_ok: ok.len(),
        status_counts: cor
            .field
            .status_counts()
            .into_iter()
            .map(|(s, k)| (s.name().to_string(), k))
            .collect(),
        vsg_px: strain.vsg_px,
        median_eyy: median(ok.iter().map(|&k| strain.values[k].eyy).collect()),
        median_exx: median(ok.iter().map(|&k| strain.values[k].exx).collect()),
        uncertainty: UncertaintySummary::of(&cor.field, &strain),
        guess_from: init.map(|g| g.0),
        profiles,
    });
    let timings = serde_json::json!({
        "read_s": read_s, "correlation": cor.timings, "strain_s": strain_s, "write_s": write_s,
        "total_s": t0.elapsed().as_secs_f64(), "solver": cor.stats,
    });
    rec.outputs = outputs;
    Ok((rec, timings))
}

fn sanitize(s: &str) -> String {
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

fn side_frame(
    c: &Capture,
    f: &CaptureFrame,
    dir: &Path,
    bytes: &[u8],
    hash: &str,
) -> Result<(FrameRecord, serde_json::Value)> {
    let t0 = Instant::now();
    let img = crate::image::decode(&f.file, bytes, DepthOverride::Auto)?.image;
    let m = measure_side_view(&img, &CurvatureOptions::default())?;
    let measure_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    write_atomic(&dir.join("overlay.png"), &overlay_png(&img, &m)?)?;
    let mut rec = base_record(f, "ok", hash);
    rec.outputs = vec!["overlay.png".into()];
    rec.side = Some(SideResult {
        chord_px: m.chord_px,
        dome_px: m.dome_px,
        curvature_per_px: m.curvature_per_px,
        circle_curvature_per_px: m.circle.curvature_per_px,
        circle_rms_px: m.circle.rms_residual_px,
        non_circular: m.non_circular,
        thickness_px: m.thickness_px,
    });
    let _ = c;
    Ok((
        rec,
        serde_json::json!({ "measure_s": measure_s, "write_s": t1.elapsed().as_secs_f64(),
                            "total_s": t0.elapsed().as_secs_f64() }),
    ))
}

/// Runs `process` on a resolved capture. `progress` receives one event per stage.
pub fn process(
    c: &Capture,
    o: &ProcessOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunSummary> {
    let t0 = Instant::now();
    if let Some((k, n)) = o.shard {
        if n == 0 || k == 0 || k > n {
            return Err(Error::param(format!(
                "shard {k}/{n}: expected K/N with 1 <= K <= N"
            )));
        }
    }
    create_dir(&o.out)?;
    if o.shard.is_none() {
        clean_temps(&o.out);
    }
    write_atomic(&o.out.join("capture.json"), &js(c)?)?;
    let mine: Vec<usize> = (0..c.frames.len())
        .filter(|&i| o.shard.is_none_or(|(k, n)| i % n == k - 1))
        .collect();
    let total = mine.len();
    let fs = front_settings(c)?;
    let ss = side_settings(c)?;
    let mut shared = Shared {
        reference: None,
        mask: None,
    };
    let needs_front = mine.iter().any(|&i| c.frames[i].view == View::Front);
    if needs_front {
        if let Some(r) = c.reference {
            shared.reference = Some((read_bytes(&c.dir.join(&c.frames[r].file))?, None));
        }
        if let Some(mp) = &c.dic.mask {
            let p = c.dir.join(mp);
            let b = read_bytes(&p)?;
            let img = crate::image::decode(&p.display().to_string(), &b, DepthOverride::Auto)?;
            shared.mask = Some((b, Mask::from_image(&img.image)));
        }
    }
    let mut runs: Vec<FrameRun> = Vec::new();
    let mut last_ok_front: Option<(String, PathBuf, Option<f64>)> = None;
    for (pos, &i) in mine.iter().enumerate() {
        let f = &c.frames[i];
        let dir = frame_dir(&o.out, f);
        let mut emit = |stage: &str, state: &str, seconds: Option<f64>, message: Option<String>| {
            progress(&Progress {
                index: pos + 1,
                total,
                file: f.file.clone(),
                view: f.view,
                stage: stage.into(),
                state: state.into(),
                seconds,
                message,
            })
        };
        let tf = Instant::now();
        let result: Result<(FrameRecord, Option<serde_json::Value>, bool)> = (|| {
            // temporary files of a killed run, also in folders whose frame is not recomputed
            // (the reference's done.json cut short is rewritten, not recomputed)
            clean_temps(&dir);
            if let Some(e) = &f.error {
                return Err(Error::Capture(e.clone()));
            }
            if Some(i) == c.reference {
                let mut h = Fnv::default();
                h.part(&fs);
                if let Some((b, _)) = &shared.reference {
                    h.part(b);
                }
                let rec = base_record(f, "reference", &h.hex());
                if o.force || up_to_date(&dir, &rec.hash).is_none() {
                    create_dir(&dir)?;
                    write_atomic(&dir.join("done.json"), &js(&rec)?)?;
                }
                return Ok((rec, None, false));
            }
            let bytes = read_bytes(&c.dir.join(&f.file))?;
            let guess: Option<(String, Vec<u8>, f64)> = match (&last_ok_front, f.view) {
                (Some((id, p, prev)), View::Front) => std::fs::read(p)
                    .ok()
                    .map(|b| (id.clone(), b, guess_ratio(*prev, f.field_mv_per_m))),
                _ => None,
            };
            let mut h = Fnv::default();
            match f.view {
                View::Front => {
                    h.part(&fs);
                    if let Some((b, _)) = &shared.reference {
                        h.part(b);
                    }
                    if let Some((b, _)) = &shared.mask {
                        h.part(b);
                    }
                    // the initial guess is an input too: a changed previous frame recomputes
                    // this one
                    match &guess {
                        Some((id, g, r)) => {
                            h.part(id.as_bytes());
                            h.part(g);
                            h.part(&r.to_le_bytes());
                        }
                        None => h.part(b"no guess"),
                    }
                }
                View::Side => h.part(&ss),
            }
            h.part(&bytes);
            drop(bytes);
            let hash = h.hex();
            if !o.force {
                if let Some(r) = up_to_date(&dir, &hash) {
                    let t = read_json(&dir.join("timings.json"));
                    return Ok((r, t, false));
                }
            }
            create_dir(&dir)?;
            clean_temps(&dir);
            let _ = std::fs::remove_file(dir.join("done.json"));
            let _ = std::fs::remove_file(dir.join("failed.json"));
            let (mut rec, timings) = match f.view {
                View::Front => {
                    let g = guess
                        .as_ref()
                        .map(|(id, b, r)| (id.as_str(), b.as_slice(), *r));
                    front_frame(c, f, &dir, &mut shared, g, &hash, &mut emit)?
                }
                View::Side => {
                    emit("curvature", "start", None, None);
                    let bytes = read_bytes(&c.dir.join(&f.file))?;
                    side_frame(c, f, &dir, &bytes, &hash)?
                }
            };
            write_atomic(&dir.join("timings.json"), &js(&timings)?)?;
            rec.outputs.push("timings.json".into());
            write_atomic(&dir.join("done.json"), &js(&rec)?)?;
            Ok((rec, Some(timings), true))
        })();
        match result {
            Ok((rec, timings, recomputed)) => {
                if rec.view == View::Front && rec.status == "ok" {
                    last_ok_front =
                        Some((rec.id.clone(), dir.join("guess.bin"), rec.field_mv_per_m));
                }
                let state = if recomputed || rec.status == "reference" {
                    "done"
                } else {
                    "skipped"
                };
                let msg = (rec.status == "reference").then(|| "reference frame".to_string());
                emit("frame", state, Some(tf.elapsed().as_secs_f64()), msg);
                runs.push(FrameRun {
                    record: rec,
                    recomputed,
                    timings,
                });
            }
            Err(e) => {
                let mut rec = base_record(f, "failed", "");
                rec.error = Some(e.to_string());
                if create_dir(&dir).is_ok() {
                    let _ = write_atomic(&dir.join("failed.json"), &js(&rec)?);
                }
                emit("frame", "failed", None, Some(e.to_string()));
                runs.push(FrameRun {
                    record: rec,
                    recomputed: true,
                    timings: None,
                });
            }
        }
    }
    let failed = runs.iter().filter(|r| r.record.status == "failed").count();
    let recomputed = runs
        .iter()
        .filter(|r| r.recomputed && r.record.status == "ok")
        .count();
    let process_s = t0.elapsed().as_secs_f64();
    if let Some((k, n)) = o.shard {
        let p = o.out.join(format!("shard-{k}-of-{n}.json"));
        write_atomic(
            &p,
            &js(&serde_json::json!({ "shard": [k, n], "frames": runs, "process_s": process_s }))?,
        )?;
        return Ok(RunSummary {
            frames: runs.len(),
            recomputed,
            failed,
            total_s: t0.elapsed().as_secs_f64(),
            report: None,
            summary: p,
        });
    }
    progress(&Progress {
        index: total,
        total,
        file: String::new(),
        view: View::Front,
        stage: "finalise".into(),
        state: "start".into(),
        seconds: None,
        message: None,
    });
    let (summary, report) = finalise(c, &o.out, &runs, process_s)?;
    Ok(RunSummary {
        frames: runs.len(),
        recomputed,
        failed,
        total_s: t0.elapsed().as_secs_f64(),
        report: Some(report),
        summary,
    })
}

/// Joins shard outputs: frame folders of `others` are copied into `dest` (when missing there),
/// then the summary, curvature table and report are made from the records in `dest`.
pub fn merge(dest: &Path, others: &[PathBuf]) -> Result<RunSummary> {
    let t0 = Instant::now();
    for o in others {
        if o == dest {
            continue;
        }
        for view in ["front", "side"] {
            let Ok(rd) = std::fs::read_dir(o.join(view)) else {
                continue;
            };
            for e in rd.flatten() {
                let target = dest.join(view).join(e.file_name());
                if target.join("done.json").is_file() {
                    continue;
                }
                create_dir(&target)?;
                for fe in std::fs::read_dir(e.path())
                    .map_err(|er| Error::io(e.path(), er))?
                    .flatten()
                {
                    let n = fe.file_name().to_string_lossy().to_string();
                    if n.starts_with('.') || n == "done.json" {
                        continue;
                    }
                    write_atomic(&target.join(&n), &read_bytes(&fe.path())?)?;
                }
                let done = e.path().join("done.json");
                if done.is_file() {
                    write_atomic(&target.join("done.json"), &read_bytes(&done)?)?;
                }
            }
        }
    }
    let cj = dest.join("capture.json");
    let c: Capture = read_json(&cj).ok_or_else(|| {
        Error::Capture(format!(
            "{}: missing or unreadable (is this a dicurve process output?)",
            cj.display()
        ))
    })?;
    let mut runs = Vec::new();
    for f in &c.frames {
        let dir = frame_dir(dest, f);
        let rec: Option<FrameRecord> =
            read_json(&dir.join("done.json")).or_else(|| read_json(&dir.join("failed.json")));
        let rec = rec.unwrap_or_else(|| {
            let mut r = base_record(f, "failed", "");
            r.error = Some("not processed by any shard".into());
            r
        });
        runs.push(FrameRun {
            timings: read_json(&dir.join("timings.json")),
            record: rec,
            recomputed: false,
        });
    }
    let failed = runs.iter().filter(|r| r.record.status == "failed").count();
    let (summary, report) = finalise(&c, dest, &runs, f64::NAN)?;
    Ok(RunSummary {
        frames: runs.len(),
        recomputed: 0,
        failed,
        total_s: t0.elapsed().as_secs_f64(),
        report: Some(report),
        summary,
    })
}

/// A row of `curvature.csv`.
#[derive(Clone, Debug, Serialize)]
pub struct CurvatureRow {
    pub file: String,
    pub voltage_kv: Option<f64>,
    pub field_mv_per_m: Option<f64>,
    /// Chord/dome and circle-fit curvature (1/px, and 1/mm with a scale).
    pub kappa_per_px: f64,
    pub kappa_circle_per_px: f64,
    pub kappa_per_mm: Option<f64>,
    pub kappa_circle_per_mm: Option<f64>,
    /// The model at the fitted α (1/mm) and measured − model.
    pub kappa_model_per_mm: Option<f64>,
    pub residual_per_mm: Option<f64>,
    pub residual_circle_per_mm: Option<f64>,
    pub error: Option<String>,
}

fn opt(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.9}"),
        _ => String::new(),
    }
}

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Model fits, comparisons, `curvature.csv`, `summary.json` and `report.html` from records.
pub fn finalise(
    c: &Capture,
    out: &Path,
    runs: &[FrameRun],
    process_s: f64,
) -> Result<(PathBuf, PathBuf)> {
    let scale = c.scale_px_per_mm;
    let mut warnings = c.warnings.clone();
    let side: Vec<&FrameRecord> = runs
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.view == View::Side)
        .collect();
    let pts: Vec<(f64, f64)> = match scale {
        Some(s) => side
            .iter()
            .filter_map(|r| Some((r.field_mv_per_m?, r.side.as_ref()?.curvature_per_px * s)))
            .collect(),
        None => Vec::new(),
    };
    let primary = c.actuator.width_model;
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
    let fit = fits.iter().find(|f| f.width_model == primary).cloned();
    let mut rows = Vec::new();
    for r in &side {
        let s = r.side.as_ref();
        let model = match (&fit, r.field_mv_per_m) {
            (Some(f), Some(phi)) => Some(c.actuator.curvature(phi, f.alpha, primary)),
            _ => None,
        };
        let kmm = s.and_then(|s| scale.map(|k| s.curvature_per_px * k));
        let kcmm = s.and_then(|s| scale.map(|k| s.circle_curvature_per_px * k));
        rows.push(CurvatureRow {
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
    let mut csv = String::from(
        "file,voltage_kv,field_mv_per_m,kappa_per_px,kappa_circle_per_px,kappa_per_mm,\
         kappa_circle_per_mm,kappa_model_per_mm,residual_per_mm,residual_circle_per_mm,error\n",
    );
    for r in &rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            quote(&r.file),
            opt(r.voltage_kv),
            opt(r.field_mv_per_m),
            opt(Some(r.kappa_per_px)),
            opt(Some(r.kappa_circle_per_px)),
            opt(r.kappa_per_mm),
            opt(r.kappa_circle_per_mm),
            opt(r.kappa_model_per_mm),
            opt(r.residual_per_mm),
            opt(r.residual_circle_per_mm),
            quote(r.error.as_deref().unwrap_or(""))
        ));
    }
    write_atomic(&out.join("curvature.csv"), csv.as_bytes())?;
    // FE comparisons
    let fronts: Vec<&FrameRecord> = runs
        .iter()
        .map(|r| &r.record)
        .filter(|r| r.front.is_some())
        .collect();
    let mut comparisons = Vec::new();
    for fe in &c.fe_profiles {
        let Some(s) = scale else {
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
        let Some(p) = r
            .front
            .as_ref()
            .and_then(|f| f.profiles.iter().find(|p| p.line == fe.line))
        else {
            continue;
        };
        let far_from = c
            .stiffener_lines
            .iter()
            .find(|l| l.name == fe.line)
            .map(|l| {
                l.far_from_mm.unwrap_or_else(|| {
                    0.6 * ((l.to[0] - l.from[0]).powi(2) + (l.to[1] - l.from[1]).powi(2)).sqrt() / s
                })
            })
            .unwrap_or(f64::INFINITY);
        let (rms, n) = rms_difference(&p.points, &fe.points);
        comparisons.push(Comparison {
            line: fe.line.clone(),
            fe_file: fe.file.clone(),
            frame: r.file.clone(),
            frame_field_mv_per_m: r.field_mv_per_m,
            fe_field_mv_per_m: fe.field_mv_per_m,
            dic: p.metrics.clone(),
            fe: metrics(&fe.points, far_from),
            rms_difference: rms,
            rms_points: n,
            distance_unit: "mm".into(),
        });
    }
    let failed = runs.iter().filter(|r| r.record.status == "failed").count();
    let summary = serde_json::json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "capture": c.dir.display().to_string(),
        "manifest": c.manifest,
        "settings": { "scale_px_per_mm": scale, "dic": c.dic, "correlate": correlate_options(c),
                      "strain": strain_options(c), "stiffener_lines": c.stiffener_lines },
        "actuator": c.actuator,
        "reference": c.reference.map(|r| c.frames[r].file.clone()),
        "model": { "width_model": primary, "fits": fits, "beta": c.actuator.beta(),
                   "bending_length_mm": c.actuator.bending_length_mm(primary) },
        "curvature": rows,
        "fe_curvature": c.fe_curvature,
        "comparisons": comparisons,
        "frames": runs,
        "failed": failed,
        "warnings": warnings,
        "timings": { "process_s": process_s },
        "units": { "curvature": "1/px and 1/mm (positive bows toward the top of the image)",
                   "field": "MV/m", "voltage": "kV", "strain": "Green-Lagrange, dimensionless",
                   "times": "s" },
    });
    let sp = out.join("summary.json");
    write_atomic(&sp, &js(&summary)?)?;
    let html = crate::report::render(&report_data(
        c,
        out,
        runs,
        &rows,
        fit.as_ref(),
        &comparisons,
        &warnings,
    ))?;
    let rp = out.join("report.html");
    write_atomic(&rp, html.as_bytes())?;
    Ok((sp, rp))
}

fn report_data(
    c: &Capture,
    out: &Path,
    runs: &[FrameRun],
    rows: &[CurvatureRow],
    fit: Option<&AlphaFit>,
    comparisons: &[Comparison],
    warnings: &[String],
) -> crate::report::ReportData {
    use crate::report::*;
    let measured: Vec<KappaPoint> = rows
        .iter()
        .filter_map(|r| {
            Some(KappaPoint {
                field: r.field_mv_per_m?,
                chord_dome: r.kappa_per_mm?,
                circle: r.kappa_circle_per_mm.unwrap_or(f64::NAN),
            })
        })
        .collect();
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
        let dir = frame_dir(
            out,
            &CaptureFrame {
                file: r.file.clone(),
                id: r.id.clone(),
                view: r.view,
                voltage_kv: None,
                field_mv_per_m: None,
                field_source: String::new(),
                error: None,
            },
        );
        if let Ok(png) = std::fs::read(dir.join("eyy_preview.png")) {
            let status = std::fs::read(dir.join("status_preview.png"))
                .ok()
                .map(|png| MapImage {
                    title: format!("{}: point status, {}", r.file, counts_text(fr)),
                    png,
                });
            maps.push(FrameMaps {
                eyy: MapImage {
                    title: format!(
                        "{} ({} kV, {} MV/m): E_yy, median {:.4}",
                        r.file,
                        fmt_opt(r.voltage_kv, 2),
                        fmt_opt(r.field_mv_per_m, 1),
                        fr.median_eyy
                    ),
                    png,
                },
                status,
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
                        series: Vec::new(),
                    });
                    profiles.len() - 1
                }
            };
            profiles[k].series.push(ProfileSeries {
                name: format!(
                    "{} kV: peak/far {:.2}, decay {:.3} {}",
                    fmt_opt(r.voltage_kv, 2),
                    p.metrics.peak_to_far,
                    p.metrics.decay_length,
                    p.unit
                ),
                points: p.points.clone(),
                fe: false,
            });
        }
    }
    for cm in comparisons {
        if let (Some(k), Some(fe)) = (
            profiles.iter().position(|q| q.line == cm.line),
            c.fe_profiles.iter().find(|f| f.file == cm.fe_file),
        ) {
            profiles[k].series.push(ProfileSeries {
                name: format!(
                    "FE {} ({} MV/m): peak/far {:.2}, decay {:.3} {}",
                    fe.file,
                    fmt_opt(fe.field_mv_per_m, 1),
                    cm.fe.peak_to_far,
                    cm.fe.decay_length,
                    cm.distance_unit
                ),
                points: fe.points.clone(),
                fe: true,
            });
        }
    }
    let frames = runs
        .iter()
        .map(|r| FrameRow {
            file: r.record.file.clone(),
            view: r.record.view.name().into(),
            voltage_kv: r.record.voltage_kv,
            field_mv_per_m: r.record.field_mv_per_m,
            status: r.record.status.clone(),
            detail: match (&r.record.front, &r.record.side, &r.record.error) {
                (_, _, Some(e)) => e.clone(),
                (Some(f), _, _) => format!(
                    "{} of {} points valid, strain at {}, median E_yy {:.5}",
                    f.valid, f.points, f.strain_ok, f.median_eyy
                ),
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
                    "subset {} px, step {} px, strain window {} x {}, order {}",
                    c.dic.subset,
                    c.dic.step,
                    c.dic.strain_window,
                    c.dic.strain_window,
                    c.dic.strain_order
                ),
            ),
            (
                "reference".into(),
                c.reference
                    .map_or("none".into(), |r| c.frames[r].file.clone()),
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
        ],
        measured,
        model_curve,
        fit: fit.map(|f| {
            (
                f.alpha,
                f.alpha_sigma,
                format!("{:?}", f.width_model).to_lowercase(),
            )
        }),
        fe_curvature: c.fe_curvature.clone(),
        comparisons: comparisons.to_vec(),
        maps,
        profiles,
        frames,
        warnings: warnings.to_vec(),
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

fn fmt_opt(v: Option<f64>, d: usize) -> String {
    v.map_or("?".into(), |x| format!("{x:.d$}"))
}
