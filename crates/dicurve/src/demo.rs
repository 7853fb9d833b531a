//! A synthetic capture with known truth, for `dicurve demo` and the tests.
//!
//! A 3-cell actuator (the default [`Actuator`]) seen at `scale` px/mm:
//! - front frames (speckle, 14-bit TIFF, noise 0.5 % of full scale) at 0, 0.8, 1.6 and
//!   2.24 kV; the 0 kV frame is the reference. The deformation is the stiffener boundary layer
//!   ([`Deformation::BoundaryLayer`]): a 3 mm stiffener band along x at mid-height with
//!   `E_yy = 0` under it and `E_yy(d) = e_far (1 + 2 e^{−d/δ})` beside it (peak ratio 3,
//!   δ = 1 mm), `e_far = 0.01 · ε_el(Φ0)/ε_el(22.4 MV/m)`, and a uniform `E_xx = e_far / 2`;
//! - side frames (strip, noise 1 %) at six voltages, bent to the model curvature with
//!   α = [`DEMO_ALPHA`]: `κ_px = κ_model(Φ0) / scale`;
//! - `capture.toml` listing every frame, two stiffener lines (from the band edges outward), an
//!   FE-like profile (`fe/eyy_2.24kV.rpt`, the closed-form layer as an ABAQUS-style report)
//!   and an FE-like curvature table (`fe/curvature.csv`, the model at α = 0.6);
//! - `truth.json` with the exact curvatures and layer parameters.
//!
//! Rendering is deterministic (fixed seeds per frame).

use crate::error::Result;
use crate::image::Image;
use crate::io::{create_dir, write_atomic};
use crate::model::{Actuator, WidthModel};
use crate::synth::{add_noise, render_side_view, Deformation, SideViewParams, SpeckleParams};
use crate::synth_capture::{frame_entry, kv_name, FrameFormat, FrontSequence};
use serde::Serialize;
use std::path::Path;

/// The knock-down factor the demo's side views follow.
pub const DEMO_ALPHA: f64 = 0.55;

/// What to synthesise.
#[derive(Clone, Debug, Serialize)]
pub struct DemoOptions {
    /// Image width (px).
    pub width: usize,
    /// Image height (px).
    pub height: usize,
    /// Image scale (px/mm).
    pub scale_px_per_mm: f64,
    /// Voltages (kV) of the front frames; 0 kV is the reference.
    pub front_kv: Vec<f64>,
    /// Voltages (kV) of the side frames.
    pub side_kv: Vec<f64>,
    /// Thickness of the strip in the side views (px).
    pub strip_thickness_px: f64,
    /// Samples per pixel along each axis when rendering.
    pub supersample: usize,
    /// Noise σ of the front frames (fraction of full scale).
    pub front_noise: f64,
    /// Noise σ of the side frames (fraction of full scale).
    pub side_noise: f64,
    /// Seed of the speckle pattern and the noise.
    pub seed: u64,
}

impl DemoOptions {
    /// The full-size capture: 1624 x 1224 px at 55 px/mm.
    pub fn full() -> Self {
        DemoOptions {
            width: 1624,
            height: 1224,
            scale_px_per_mm: 55.0,
            front_kv: vec![0.0, 0.8, 1.6, 2.24],
            side_kv: vec![0.8, 1.2, 1.6, 1.8, 2.0, 2.24],
            strip_thickness_px: 22.0,
            supersample: 4,
            front_noise: 0.005,
            side_noise: 0.01,
            seed: 7,
        }
    }
    /// A 400 x 300 px capture at 13.75 px/mm (for tests).
    pub fn small() -> Self {
        DemoOptions {
            width: 400,
            height: 300,
            scale_px_per_mm: 13.75,
            side_kv: vec![0.8, 1.6, 2.24],
            strip_thickness_px: 8.0,
            supersample: 2,
            ..Self::full()
        }
    }
}

/// The exact values of a synthesised capture.
#[derive(Clone, Debug, Serialize)]
pub struct DemoTruth {
    /// The knock-down factor the side views follow ([`DEMO_ALPHA`]).
    pub alpha: f64,
    /// Image scale (px/mm).
    pub scale_px_per_mm: f64,
    /// (voltage kV, field MV/m, κ 1/mm) of each side frame.
    pub side: Vec<(f64, f64, f64)>,
    /// (voltage kV, e_far) of each front frame.
    pub front: Vec<(f64, f64)>,
    /// y of the stiffener band's centre line (px).
    pub band_centre_y: f64,
    /// Width of the stiffener band (px).
    pub band_width_px: f64,
    /// Decay length δ of the boundary layer (px).
    pub decay_length_px: f64,
    /// Peak-to-far ratio of E_yy beside the band.
    pub peak_ratio: f64,
}

/// The boundary layer of a front frame at `kv`.
pub fn layer(o: &DemoOptions, act: &Actuator, kv: f64) -> Deformation {
    let e_far = 0.01 * act.electrical_strain(act.field_of_voltage(kv))
        / act.electrical_strain(act.field_of_voltage(2.24));
    Deformation::BoundaryLayer {
        band_centre_y: 0.5 * (o.height as f64 - 1.0),
        band_width: 3.0 * o.scale_px_per_mm,
        e_band: 0.0,
        e_far,
        peak_ratio: 3.0,
        decay_length: o.scale_px_per_mm,
        e_xx: 0.5 * e_far,
        cx: 0.5 * (o.width as f64 - 1.0),
    }
}

fn save(dir: &Path, name: &str, img: &Image) -> Result<()> {
    FrameFormat::TIFF14.save(&dir.join(name), img)
}

/// Writes the capture into `dir`; returns the truth (also written as `truth.json`). An existing
/// `dir` must be empty or an earlier demo (its marker, [`crate::output::guard::MARKER`], says
/// `demo`): a capture is never overwritten.
pub fn synthesise(dir: &Path, o: &DemoOptions) -> Result<DemoTruth> {
    synthesise_with(dir, o, &|_: &SynthProgress| {})
}

/// One frame of the demo capture written ([`synthesise_with`]).
#[derive(Clone, Debug)]
pub struct SynthProgress {
    /// The frame's file, relative to the capture folder.
    pub file: String,
    /// Frames written so far, this one included.
    pub done: usize,
    /// Frames in all.
    pub total: usize,
}

/// [`synthesise`], telling `progress` of each frame once it is written. The frames are
/// rendered side by side (each from its own seeds, so every file is the same whatever the
/// thread count and whatever order they finish in); `progress` is called from the thread that
/// wrote the frame.
pub fn synthesise_with(
    dir: &Path,
    o: &DemoOptions,
    progress: &(dyn Fn(&SynthProgress) + Sync),
) -> Result<DemoTruth> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let total = o.front_kv.len() + o.side_kv.len();
    let done = AtomicUsize::new(0);
    let tell = |file: String| {
        let done = done.fetch_add(1, Ordering::SeqCst) + 1;
        progress(&SynthProgress { file, done, total });
    };
    let _lock = crate::synth_capture::claim_capture(dir, "demo")?;
    let act = Actuator::default();
    create_dir(&dir.join("front"))?;
    create_dir(&dir.join("side"))?;
    create_dir(&dir.join("fe"))?;
    let (w, h) = (o.width as f64, o.height as f64);
    let s = o.scale_px_per_mm;
    let last = layer(o, &act, o.front_kv.iter().copied().fold(0.0, f64::max));
    let seq = FrontSequence {
        width: o.width,
        height: o.height,
        supersample: o.supersample,
        speckle: SpeckleParams {
            seed: o.seed,
            ..Default::default()
        },
        noise: o.front_noise,
    };
    let pattern = seq.pattern(&[&last])?;
    let front: Vec<Option<(f64, f64)>> = o
        .front_kv
        .par_iter()
        .enumerate()
        .map(|(k, &kv)| -> Result<Option<(f64, f64)>> {
            let d = layer(o, &act, kv);
            let def = if kv == 0.0 {
                Deformation::translation(0.0, 0.0)
            } else {
                d.clone()
            };
            let img = seq.frame(&pattern, &def, k)?;
            let name = format!("front_{}.tif", kv_name(kv));
            save(&dir.join("front"), &name, &img)?;
            tell(format!("front/{name}"));
            Ok(match d {
                Deformation::BoundaryLayer { e_far, .. } => {
                    Some((kv, if kv == 0.0 { 0.0 } else { e_far }))
                }
                _ => None,
            })
        })
        .collect::<Result<_>>()?;
    let front: Vec<(f64, f64)> = front.into_iter().flatten().collect();
    let t = o.strip_thickness_px;
    let side: Vec<(f64, f64, f64)> = o
        .side_kv
        .par_iter()
        .enumerate()
        .map(|(k, &kv)| -> Result<(f64, f64, f64)> {
            let phi = act.field_of_voltage(kv);
            let kappa = act.curvature(phi, DEMO_ALPHA, WidthModel::Actuator);
            let p = SideViewParams {
                width: o.width,
                height: o.height,
                thickness: t,
                arc_length: act.width_mm * s,
                curvature: kappa / s,
                clamp_length: 5.0 * t,
                clamp_height: 4.0 * t,
                supersample: o.supersample,
                ..Default::default()
            };
            let mut img = render_side_view(&p)?;
            add_noise(&mut img, o.side_noise, o.seed * 2000 + k as u64)?;
            let name = format!("side_{}.tif", kv_name(kv));
            save(&dir.join("side"), &name, &img)?;
            tell(format!("side/{name}"));
            Ok((kv, phi, kappa))
        })
        .collect::<Result<_>>()?;
    // FE-like files
    let Deformation::BoundaryLayer {
        band_centre_y,
        band_width,
        ..
    } = last
    else {
        return Err(crate::error::Error::param("demo: no boundary layer"));
    };
    let edge = band_centre_y + 0.5 * band_width;
    let line_end = h - 1.0 - 0.05 * h;
    let mut rpt = String::from(
        "********************************************************************************\n\
         Report: synthetic FE result (closed-form boundary layer), load case 2.24 kV\n\
         ********************************************************************************\n\n\
         \x20          X         E22 (path: normal to the lower stiffener edge; X from the edge, negative inside the stiffener)\n\n",
    );
    let len_mm = (line_end - edge) / s;
    // the path starts at the stiffener's far edge, as an FE path across it would: the
    // levelling reads the field there (half a subset and the strain window before the line's
    // start)
    let across = (band_width / s / 0.05).round() as usize;
    let n = (len_mm / 0.05).floor() as usize + across;
    for k in 0..=n {
        let d = (k as f64 - across as f64) * 0.05;
        if k == across {
            // the node on the edge carries both sides' values, as an FE path across an
            // interface does: the jump stays a jump
            let inside = last.layer_eyy(edge - 1e-9).unwrap_or(f64::NAN);
            rpt.push_str(&format!("{:14.6e}  {inside:14.6e}\n", 0.0));
        }
        let e = last.layer_eyy(edge + d * s + 1e-9).unwrap_or(f64::NAN);
        rpt.push_str(&format!("{d:14.6e}  {e:14.6e}\n"));
    }
    write_atomic(&dir.join("fe/eyy_2.24kV.rpt"), rpt.as_bytes())?;
    let mut fc = String::from("field_mv_per_m,kappa_per_mm\n");
    for k in 0..=8 {
        let phi = 22.4 * k as f64 / 8.0;
        fc.push_str(&format!(
            "{phi:.2},{:.6}\n",
            act.curvature(phi, 0.6, WidthModel::Actuator)
        ));
    }
    write_atomic(&dir.join("fe/curvature.csv"), fc.as_bytes())?;
    // the FE displacement field of the last load case on a 0.1 mm lattice whose origin is the
    // lower stiffener edge at mid-width, so that both band edges are node rows
    let (cx_px, step) = (0.5 * (w - 1.0), 0.1);
    let node = |px: f64, origin: f64| (px - origin) / s;
    let (i0, i1) = (
        (node(-8.0, cx_px) / step).floor() as i64,
        (node(w + 8.0, cx_px) / step).ceil() as i64,
    );
    let (j0, j1) = (
        (node(-8.0, edge) / step).floor() as i64,
        (node(h + 8.0, edge) / step).ceil() as i64,
    );
    let mut disp = String::from("x_mm,y_mm,u_mm,v_mm\n");
    for j in j0..=j1 {
        for i in i0..=i1 {
            let (x, y) = (i as f64 * step, j as f64 * step);
            let [u, v] = last.displacement(cx_px + x * s, edge + y * s);
            disp.push_str(&format!("{x:.4},{y:.4},{:.7},{:.7}\n", u / s, v / s));
        }
    }
    write_atomic(&dir.join("fe/disp_2.24kV.csv"), disp.as_bytes())?;
    // manifest
    let cx = 0.5 * (w - 1.0);
    let top_edge = band_centre_y - 0.5 * band_width;
    let mut m = format!(
        "# dicurve capture manifest (written by `dicurve demo`)\n\
         scale_px_per_mm = {s}\n\n\
         # the hardware, for the specification table; a typical stand-off distance (the\n\
         # rendered front frames carry no out-of-plane pseudo-strain, the bound says what a real\n\
         # camera there would see)\n\
         [setup]\ncamera = \"synthetic (dicurve demo renderer)\"\nlens = \"none: rendered\"\n\
         front_standoff_mm = 300\n\n\
         [dic]\nsubset = 15\nstep = 7\nstrain_window = 5\nstrain_order = 3\n\n\
         [actuator]\ncells = {}\ncell_thickness_mm = {}\ncover_thickness_mm = {}\nwidth_mm = {}\n\
         elastomer_modulus_mpa = {}\npermittivity = {}\nstiffener_thickness_mm = {}\n\
         stiffener_width_mm = {}\nstiffener_modulus_mpa = {}\nstiffener_segments = 1\n\
         sealing_width_mm = {}\nlocalisation_width_mm = {}\nwidth_model = \"actuator\"\n\n\
         [[stiffener_lines]]\nname = \"lower\"\nfrom = [{cx:.1}, {edge:.1}]\nto = [{cx:.1}, {line_end:.1}]\n\
         width_px = {:.0}\n\n\
         [[stiffener_lines]]\nname = \"upper\"\nfrom = [{cx:.1}, {top_edge:.1}]\nto = [{cx:.1}, {:.1}]\n\
         width_px = {:.0}\n\n\
         [fe]\ncurvature = \"fe/curvature.csv\"\norigin_px = [{cx:.1}, {edge:.1}]\n\n\
         [[fe.profiles]]\nline = \"lower\"\nfile = \"fe/eyy_2.24kV.rpt\"\nvoltage_kv = 2.24\n\n\
         # the FE displacement field, compared map to map by virtual DIC; x, y in mm from\n\
         # origin_px (the lower stiffener edge at mid-width), image directions\n\
         [[fe.fields]]\nfile = \"fe/disp_2.24kV.csv\"\nvoltage_kv = 2.24\n\n",
        act.cells,
        act.cell_thickness_mm,
        act.cover_thickness_mm,
        act.width_mm,
        act.elastomer_modulus_mpa,
        act.permittivity,
        act.stiffener_thickness_mm,
        act.stiffener_width_mm,
        act.stiffener_modulus_mpa,
        act.sealing_width_mm,
        act.localisation_width_mm,
        0.4 * w,
        0.05 * h,
        0.4 * w,
    );
    for &kv in &o.front_kv {
        m.push_str(&frame_entry(
            &format!("front/front_{}.tif", kv_name(kv)),
            "front",
            kv,
            kv == 0.0,
        ));
    }
    for &kv in &o.side_kv {
        m.push_str(&frame_entry(
            &format!("side/side_{}.tif", kv_name(kv)),
            "side",
            kv,
            false,
        ));
    }
    write_atomic(&dir.join("capture.toml"), m.as_bytes())?;
    let truth = DemoTruth {
        alpha: DEMO_ALPHA,
        scale_px_per_mm: s,
        side,
        front,
        band_centre_y,
        band_width_px: band_width,
        decay_length_px: s,
        peak_ratio: 3.0,
    };
    let tj = serde_json::to_vec_pretty(&serde_json::json!({ "options": o, "truth": truth }))
        .map_err(|e| crate::error::Error::Encode {
            what: "truth.json".into(),
            reason: e.to_string(),
        })?;
    write_atomic(&dir.join("truth.json"), &tj)?;
    Ok(truth)
}
