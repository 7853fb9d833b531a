//! Writing a synthetic capture folder: front frames of one speckle pattern under known
//! deformations, side views, their `[[frames]]` entries — what `demo` and `synth --frames`
//! share.
//!
//! - [`claim_capture`]: the folder goes through the output guard ([`crate::output::guard`]) and
//!   must be new, empty or an earlier capture of the same command: a capture is never
//!   overwritten.
//! - [`FrontSequence`]: one pattern ([`SpecklePattern::random`], depending only on the speckle
//!   parameters) covering every frame's reach, each frame rendered exactly under its
//!   deformation, with its own noise stream (frame k: seed `31·s + 1 + k`, so frame 0 is the
//!   reference `synth` writes with the same options).
//! - [`sequence`]: `synth --frames N`: N front frames at voltages `V_k = V_max·k/(N − 1)`
//!   (rounded to 10 V, as the file names give them) whose
//!   deformation is the case's scaled by `(V_k/V_max)²` (strain grows with the field squared),
//!   optionally a side view at every loaded voltage bent to `κ_max·(V_k/V_max)²`, a
//!   `capture.toml` listing them and `truth.json` with every frame's exact answer.

use crate::error::{Error, Result};
use crate::image::{encode, quantise, Image, OutputFormat};
use crate::io::{create_dir, write_atomic};
use crate::output::guard::{claim, marker_command, Claim};
use crate::output::lock::OutputLock;
use crate::synth::speckle::{render, SpecklePattern};
use crate::synth::truth::{side_truth, speckle_truth, Storage};
use crate::synth::{
    add_noise, render_side_view, Deformation, SideViewParams, SpeckleCase, SpeckleParams,
};
use serde_json::json;
use std::path::Path;

/// The most front frames `synth --frames` writes.
pub(crate) const MAX_FRAMES: usize = 1000;

/// The voltage (kV) of the last frame of `synth --frames` unless given: the study's largest.
pub const DEFAULT_MAX_KV: f64 = 2.24;

/// Takes `dir` for a synthetic capture written by `command`: it must be new, empty or an earlier
/// capture of the same command (its marker says so), and then goes through the output guard.
pub(crate) fn claim_capture(dir: &Path, command: &str) -> Result<OutputLock> {
    let empty = std::fs::read_dir(dir).map_or(true, |mut rd| rd.next().is_none());
    if dir.exists() && !empty && marker_command(dir).as_deref() != Some(command) {
        return Err(Error::Output(format!(
            "{}: the folder is not empty and is not a dicurve {command} capture; choose a new \
             or empty folder",
            dir.display()
        )));
    }
    claim(&Claim {
        command,
        out: dir,
        inputs: Vec::new(),
        scanned: Vec::new(),
        names: Vec::new(),
        force: true,
        shard: None,
    })
}

/// How frames are stored.
#[derive(Clone, Copy, Debug)]
pub struct FrameFormat {
    /// Bits per pixel (8, 14 or 16).
    pub bits: u8,
    /// 14-bit codes MSB-aligned in 16-bit words.
    pub msb: bool,
    /// The container.
    pub format: OutputFormat,
}

impl FrameFormat {
    /// 14-bit TIFF, as the camera writes.
    pub const TIFF14: FrameFormat = FrameFormat {
        bits: 14,
        msb: false,
        format: OutputFormat::Tiff,
    };

    /// Quantises and encodes `img` and writes it to `path` (atomically).
    pub fn save(&self, path: &Path, img: &Image) -> Result<()> {
        let stored = quantise(img, self.bits, self.msb)?;
        let max = (self.bits == 14 && !self.msb).then_some(16383u16);
        write_atomic(path, &encode(&stored, self.format, max)?)
    }

    /// The file name `stem.ext` of this container.
    pub fn name(&self, stem: &str) -> String {
        format!("{stem}.{}", self.format.extension())
    }

    /// As the truth files state it.
    pub fn storage(&self) -> Storage {
        Storage {
            bits: self.bits,
            msb_aligned: self.msb,
        }
    }
}

/// Front frames of one pattern: size, sampling, speckle and noise.
#[derive(Clone, Debug)]
pub struct FrontSequence {
    /// Image width (px).
    pub width: usize,
    /// Image height (px).
    pub height: usize,
    /// Samples per pixel side.
    pub supersample: usize,
    /// The speckle (its seed also seeds the noise).
    pub speckle: SpeckleParams,
    /// Noise σ (fraction of full scale) of every frame.
    pub noise: f64,
}

impl FrontSequence {
    /// The one pattern of the sequence, covering every reference point the `deformations` show.
    pub fn pattern(&self, deformations: &[&Deformation]) -> Result<SpecklePattern> {
        let (w, h) = (self.width as f64, self.height as f64);
        let reach = deformations
            .iter()
            .map(|d| d.max_displacement(w, h))
            .fold(0.0, f64::max);
        let m = reach + 8.0 * self.speckle.sigma + 4.0;
        SpecklePattern::random(&self.speckle, [-m, -m, w + m, h + m])
    }

    /// Frame `k` of the sequence under `d`, with its noise (seed `31·s + 1 + k`).
    pub fn frame(&self, pattern: &SpecklePattern, d: &Deformation, k: usize) -> Result<Image> {
        let mut img = render(pattern, d, self.width, self.height, self.supersample)?;
        let s = self.speckle.seed;
        add_noise(
            &mut img,
            self.noise,
            s.wrapping_mul(31).wrapping_add(1 + k as u64),
        )?;
        Ok(img)
    }
}

/// The `[[frames]]` entry of a frame.
pub(crate) fn frame_entry(file: &str, view: &str, kv: f64, reference: bool) -> String {
    format!(
        "[[frames]]\nfile = \"{file}\"\nview = \"{view}\"\nvoltage_kv = {kv}\n{}\n",
        if reference { "reference = true\n" } else { "" }
    )
}

/// A voltage as file names give it: `0.80kV`.
pub(crate) fn kv_name(kv: f64) -> String {
    format!("{kv:.2}kV")
}

/// What `synth --frames` writes.
#[derive(Clone, Debug)]
pub struct SequenceSpec {
    /// The front frames' pattern, size and noise.
    pub front: FrontSequence,
    /// The number of front frames (the first at 0 V, the reference), 2..=[`MAX_FRAMES`].
    pub frames: usize,
    /// The voltage of the last frame (kV).
    pub max_kv: f64,
    /// The case's name (truth.json).
    pub case: String,
    /// Side views: their geometry at the last voltage (its curvature is the largest; the others
    /// scale with the field squared) and their noise; none when absent.
    pub side: Option<(SideViewParams, f64)>,
    /// How the frames are stored.
    pub format: FrameFormat,
}

/// Writes the sequence into `dir` ([`claim_capture`] with the command `synth`): `front/` with
/// the frames, `side/` when asked, `capture.toml` and `truth.json`; `deformation(f)` is the
/// case's deformation at the fraction `f` of its full size (0 = none, 1 = as given). Returns the
/// written front files.
pub fn sequence(
    dir: &Path,
    spec: &SequenceSpec,
    deformation: &dyn Fn(f64) -> Deformation,
) -> Result<Vec<String>> {
    let n = spec.frames;
    if !(2..=MAX_FRAMES).contains(&n) {
        return Err(Error::param(format!(
            "--frames {n}: expected 2..={MAX_FRAMES} (the reference and at least one \
             loaded frame)"
        )));
    }
    if !(spec.max_kv > 0.0 && spec.max_kv.is_finite()) {
        return Err(Error::param(format!(
            "--max-kv {}: expected a positive voltage",
            spec.max_kv
        )));
    }
    // in 10 V steps, as the names give them, so that names, manifest and truth agree
    let kv: Vec<f64> = (0..n)
        .map(|k| (100.0 * spec.max_kv * k as f64 / (n - 1) as f64).round() / 100.0)
        .collect();
    let share = |v: f64| (v / spec.max_kv).powi(2);
    let defs: Vec<Deformation> = kv.iter().map(|&v| deformation(share(v))).collect();
    for d in &defs {
        d.validate()?;
    }
    let pattern = spec.front.pattern(&defs.iter().collect::<Vec<_>>())?;
    let _lock = claim_capture(dir, "synth")?;
    create_dir(&dir.join("front"))?;
    let mut manifest = String::from(
        "# dicurve capture manifest (written by `dicurve synth --frames`): one speckle pattern\n\
         # under a deformation ramped with the field squared; the exact answer is in truth.json\n\n",
    );
    let mut files = Vec::new();
    let mut truths = Vec::new();
    for (k, (d, &v)) in defs.iter().zip(&kv).enumerate() {
        let file = format!(
            "front/{}",
            spec.format.name(&format!("front_{}", kv_name(v)))
        );
        let img = spec.front.frame(&pattern, d, k)?;
        spec.format.save(&dir.join(&file), &img)?;
        manifest.push_str(&frame_entry(&file, "front", v, k == 0));
        let case = SpeckleCase {
            width: spec.front.width,
            height: spec.front.height,
            supersample: spec.front.supersample,
            speckle: spec.front.speckle.clone(),
            deformation: d.clone(),
            noise: spec.front.noise,
        };
        truths.push(json!({ "file": file, "voltage_kv": v, "view": "front",
            "truth": speckle_truth(&spec.case, &case, spec.format.storage()) }));
        files.push(file);
    }
    if let Some((p, noise)) = &spec.side {
        create_dir(&dir.join("side"))?;
        for (k, &v) in kv.iter().enumerate().skip(1) {
            let q = SideViewParams {
                curvature: p.curvature * share(v),
                ..p.clone()
            };
            let mut img = render_side_view(&q)?;
            let s = spec.front.speckle.seed;
            add_noise(&mut img, *noise, s.wrapping_mul(37).wrapping_add(k as u64))?;
            let file = format!("side/{}", spec.format.name(&format!("side_{}", kv_name(v))));
            spec.format.save(&dir.join(&file), &img)?;
            manifest.push_str(&frame_entry(&file, "side", v, false));
            truths.push(json!({ "file": file, "voltage_kv": v, "view": "side",
                "truth": side_truth(&q, *noise, spec.format.storage())? }));
        }
    }
    write_atomic(&dir.join("capture.toml"), manifest.as_bytes())?;
    let tj = serde_json::to_vec_pretty(&json!({
        "case": spec.case, "frames": truths,
        "units": "px; strains dimensionless Green-Lagrange; curvature 1/px; noise fraction of full scale",
    }))
    .map_err(|e| Error::Encode {
        what: "truth.json".into(),
        reason: e.to_string(),
    })?;
    write_atomic(&dir.join("truth.json"), &tj)?;
    Ok(files)
}
