//! Coverage cases shared by `tests/coverage.rs` (assertions) and `benches/coverage.rs` (the
//! table in BENCHMARKS.md): analytic speckle of several kinds (dense blobs, sparse flat dots on
//! a flat background at low and high contrast, bright saturated spots), 14-bit quantised, with
//! independent Gaussian noise in both frames, under a translation, a 2° rotation or a 1 %
//! stretch, correlated with the default settings (or the case's subset).
//!
//! Interior points: the largest subset a point may grow to (`CorrelateOptions::largest_subset`)
//! and its deformed position (true field, subset corners) stay 2 px inside the frame. The
//! border band, where the options' subset fits but the largest does not (a subset there
//! cannot grow fully), is counted apart. Errors are against the exact field of the
//! deformation, over every ok point (interior and border band).

#![allow(dead_code)]

use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::field::Status;
use dicurve::image::Image;
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

// the interior test of `truth.rs` (a bench including this file includes that one beside it)
use super::truth::{inside, MARGIN};

/// The deformations of the matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    Translation,
    Rotation,
    Stretch,
}

impl Motion {
    pub const ALL: [Motion; 3] = [Motion::Translation, Motion::Rotation, Motion::Stretch];
    pub fn name(self) -> &'static str {
        match self {
            Motion::Translation => "shift (0.3, -0.2)",
            Motion::Rotation => "rotation 2°",
            Motion::Stretch => "stretch 1 %",
        }
    }
    pub fn deformation(self, w: usize, h: usize) -> Deformation {
        let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
        match self {
            Motion::Translation => Deformation::translation(0.3, -0.2),
            Motion::Rotation => Deformation::rotation(2.0, [0.3, -0.2], c),
            Motion::Stretch => Deformation::uniform_strain(0.01, 0.01, [0.3, -0.2], c),
        }
    }
}

/// A speckle kind of the matrix.
#[derive(Clone, Debug)]
pub struct Pattern {
    pub name: &'static str,
    pub speckle: SpeckleParams,
}

/// Dense blobs (the default speckle, σ 2 px).
pub fn dense() -> Pattern {
    Pattern {
        name: "dense blobs σ2",
        speckle: SpeckleParams::default(),
    }
}

/// Sparse flat dots: area fraction `coverage`, dot σ, background `low`, dots `high`.
pub fn dots(name: &'static str, coverage: f64, sigma: f64, low: f64, high: f64) -> Pattern {
    Pattern {
        name,
        speckle: SpeckleParams {
            dots: true,
            coverage,
            sigma,
            low,
            high,
            ..Default::default()
        },
    }
}

/// The sparse patterns of the matrix (coverage 0.25–0.6, dot σ 1.5–3 px, contrast
/// 15–40 % of full scale).
pub fn sparse_patterns() -> Vec<Pattern> {
    vec![
        dots("dots 25 % σ1.5 c15", 0.25, 1.5, 0.3, 0.45),
        dots("dots 25 % σ3 c40", 0.25, 3.0, 0.3, 0.7),
        dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5),
        dots("dots 60 % σ1.5 c40 dark", 0.6, 1.5, 0.7, 0.3),
        dots("dots 60 % σ3 c15", 0.6, 3.0, 0.3, 0.45),
    ]
}

/// One correlation of the matrix and what it measured.
pub struct Outcome {
    pub interior: usize,
    pub ok: usize,
    /// Points of the border band, and how many of them are ok.
    pub border: usize,
    pub border_ok: usize,
    /// Ok points measured with a subset larger than the options' one.
    pub grown: usize,
    /// Largest error (px, larger of |Δu|, |Δv|) of an ok point, and its |error|/σ.
    pub max_err: f64,
    pub max_z: f64,
    /// The subset side (px) of the point with the largest error.
    pub worst_subset: u16,
    /// Ok points off by more than 0.5 px and by more than 6 σ_predicted.
    pub over_half: usize,
    pub over_6sigma: usize,
    pub rms: f64,
    /// Status counts of the interior points that are not ok.
    pub failed: Vec<(Status, usize)>,
    /// (predicted σ_u, error u) of the ok interior points.
    pub pairs: Vec<(f64, f64)>,
    pub correlation: Correlation,
    /// The reference frame as correlated (14-bit), when rendered by [`run`].
    pub reference: Option<Image>,
}

impl Outcome {
    pub fn ok_share(&self) -> f64 {
        self.ok as f64 / self.interior.max(1) as f64
    }
    pub fn failed_line(&self) -> String {
        self.failed
            .iter()
            .filter(|f| f.1 > 0)
            .map(|(s, n)| format!("{} {n}", s.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
    /// `ok/interior (share %)`.
    pub fn ok_of_interior(&self) -> String {
        format!(
            "{}/{} ({:.2} %)",
            self.ok,
            self.interior,
            100.0 * self.ok_share()
        )
    }
    /// `ok/border (share %)` of the border band.
    pub fn border_line(&self) -> String {
        format!(
            "{}/{} ({:.1} %)",
            self.border_ok,
            self.border,
            100.0 * self.border_ok as f64 / self.border.max(1) as f64
        )
    }
    /// `ok n/m (share %) [not ok], border band, grown, rms r, worst e px (z σ)`, the worst
    /// error to `digits` decimals.
    pub fn summary(&self, digits: usize) -> String {
        format!(
            "ok {} [{}], border {}, grown {}, rms {:.4}, worst {:.digits$} px ({:.1} σ, subset {})",
            self.ok_of_interior(),
            self.failed_line(),
            self.border_line(),
            self.grown,
            self.rms,
            self.max_err,
            self.max_z,
            self.worst_subset
        )
    }
}

/// 14-bit quantisation of a normalised frame (codes 0..=16383, clipped).
pub fn quantise14(img: &mut Image) {
    for v in img.data_mut() {
        *v = ((f64::from(*v).clamp(0.0, 1.0) * 16383.0).round() / 16383.0) as f32;
    }
}

/// A pair of `pattern` (`w` x `h`, 4 x 4 supersampled, 14-bit) under `deformation`, with
/// `noise` in each frame.
pub fn render_pair(
    pattern: &Pattern,
    deformation: Deformation,
    noise: f64,
    seed: u64,
    (w, h): (usize, usize),
) -> (Image, Image) {
    let mut case = SpeckleCase::new(w, h, deformation);
    case.speckle = SpeckleParams {
        seed,
        ..pattern.speckle.clone()
    };
    case.noise = noise;
    let (mut r, mut d) = case.render().expect("render");
    quantise14(&mut r);
    quantise14(&mut d);
    (r, d)
}

/// Renders a case ([`render_pair`]) and correlates it.
pub fn run(
    pattern: &Pattern,
    motion: Motion,
    noise: f64,
    seed: u64,
    (w, h): (usize, usize),
    opts: &CorrelateOptions,
) -> Outcome {
    let deformation = motion.deformation(w, h);
    let (r, d) = render_pair(pattern, deformation.clone(), noise, seed, (w, h));
    let c = correlate(&r, &d, opts, None, None).expect("correlate");
    Outcome {
        reference: Some(r),
        ..evaluate(c, &deformation, w, h, opts)
    }
}

/// The outcome of a correlation against the exact deformation.
pub fn evaluate(
    c: Correlation,
    d: &Deformation,
    w: usize,
    h: usize,
    opts: &CorrelateOptions,
) -> Outcome {
    let hs = (opts.largest_subset() / 2) as f64;
    let nominal = (opts.subset / 2) as f64;
    let g = c.field.grid;
    let mut o = Outcome {
        interior: 0,
        ok: 0,
        border: 0,
        border_ok: 0,
        grown: 0,
        max_err: 0.0,
        max_z: 0.0,
        worst_subset: 0,
        over_half: 0,
        over_6sigma: 0,
        rms: 0.0,
        failed: Status::ALL.iter().map(|&s| (s, 0)).collect(),
        pairs: Vec::new(),
        correlation: c.clone(),
        reference: None,
    };
    let mut se = 0.0;
    for (k, p) in c.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        let (x, y) = (x as f64, y as f64);
        if !inside(d, x, y, nominal, MARGIN, w, h) {
            continue;
        }
        if inside(d, x, y, hs, MARGIN, w, h) {
            o.interior += 1;
            if !p.is_ok() {
                if let Some(f) = o.failed.iter_mut().find(|f| f.0 == p.status) {
                    f.1 += 1;
                }
                continue;
            }
            o.ok += 1;
        } else {
            o.border += 1;
            if !p.is_ok() {
                continue;
            }
            o.border_ok += 1;
        }
        o.grown += usize::from(usize::from(p.subset_px) > opts.subset);
        let [u, v] = d.displacement(x, y);
        let (eu, ev) = (p.warp.u - u, p.warp.v - v);
        let err = eu.abs().max(ev.abs());
        let z = (eu / p.sigma_u).abs().max((ev / p.sigma_v).abs());
        if err > o.max_err {
            o.worst_subset = p.subset_px;
        }
        o.max_err = o.max_err.max(err);
        o.max_z = o.max_z.max(z);
        o.over_half += usize::from(err > 0.5);
        o.over_6sigma += usize::from(z > 6.0);
        se += eu * eu + ev * ev;
        o.pairs.push((p.sigma_u, eu));
    }
    o.rms = (se / (o.ok + o.border_ok).max(1) as f64).sqrt();
    o
}

/// Predicted against empirical σ: the ok points sorted by predicted σ_u into `bins` bins of
/// equal count; per bin (median predicted σ, empirical RMS of the error, count). The RMS about
/// zero (not about the bin's mean) includes any bias, as a user's error does.
pub fn sigma_bins(pairs: &[(f64, f64)], bins: usize) -> Vec<(f64, f64, usize)> {
    let mut p: Vec<(f64, f64)> = pairs.iter().copied().filter(|x| x.0.is_finite()).collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = p.len();
    (0..bins)
        .filter_map(|b| {
            let part = &p[b * n / bins..(b + 1) * n / bins];
            if part.is_empty() {
                return None;
            }
            let med = part[part.len() / 2].0;
            let rms = (part.iter().map(|x| x.1 * x.1).sum::<f64>() / part.len() as f64).sqrt();
            Some((med, rms, part.len()))
        })
        .collect()
}
