//! Random error (σ) of a side view's curvatures, by a parametric bootstrap over
//! the image noise.
//!
//! The measurement is a smooth function `m(I)` of the image: for pixel noise `n` of standard
//! deviation σ_I, `m(I + n) − m(I) ≈ J n`, whatever the steps in between (threshold, edge
//! crossings, end extension, dome parabola, circle fit). So the frame's own noise is estimated
//! ([`crate::image::noise::estimate`]: σ_I from the frame's flat blocks), `B` fresh
//! realisations of Gaussian noise of `c·σ_I` ([`NOISE_SCALE`] `c = ½`) are added to the
//! frame, each is measured again, and the σ of every quantity is the standard deviation of the
//! `B` replicas (`B − 1` in the denominator) divided by `c`. For a measurement linear over a
//! few σ_I, the spread of `m(I + c n) − m(I)` is `c` times the spread a fresh capture of the
//! same strip would show. The replicas carry `√(1 + c²) = 1.12` times the frame's noise, so a
//! low-contrast strip that the frame itself separates cleanly from its background still
//! separates in every replica (with `c = 1`, `√2` times the noise, it may not). The test
//! `side_curvature_sigma` checks the σ against the scatter over independently rendered noisy
//! views.
//!
//! What σ covers: the pixel noise only. Focus, lens distortion, a strip that is not a circular
//! arc, and the scale's error are systematic and not in it. A replica that fails to measure is
//! counted; more than [`MAX_FAILED_SHARE`] of them leaves σ unknown (NaN) with a note. When the
//! chord or dome of a replica jumps (more than [`JUMP_SPREADS`] robust spreads from the
//! replicas' median: an end found in a different place, as on a strip whose contrast is only a
//! few noise σ), that replica is set aside, the σ is read from the others, and `unstable` says
//! how many jumped: a repeat capture may jump the same way.
//! Deterministic: replica `b` uses noise stream `(seed, b)`, so the σ is the same for every
//! thread count. The noise is added only within [`MARGIN_PX`] of the measured strip (its edges,
//! centre line and ends): nothing farther is read by the measurement, whose segmentation
//! threshold is held (below), and the frame's own pixels there are left as they were.

use super::{measure_side_view, Curvature, CurvatureOptions};
use crate::error::Result;
use crate::image::Image;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Replicas of the bootstrap by default (the σ's own relative error is about `1/√(2(B − 1))`,
/// 13 % at 32).
pub const DEFAULT_SAMPLES: usize = 32;
/// The replicas' added noise as a share of the frame's own.
pub(crate) const NOISE_SCALE: f64 = 0.5;
/// A replica whose chord or dome lies more than this many robust spreads (1.4826 × median
/// absolute deviation, the standard deviation for Gaussian scatter) from the replicas' median
/// has jumped.
pub(crate) const JUMP_SPREADS: f64 = 6.0;
/// Distance from the measured strip within which the replicas get noise (px).
pub(crate) const MARGIN_PX: f64 = 128.0;
/// Share of failed replicas above which σ is left unknown.
pub(crate) const MAX_FAILED_SHARE: f64 = 0.1;

/// σ of a side view's curvatures (1/px), from the pixel noise. (The replicas' chord and dome
/// serve only to tell a stable measurement from one whose ends jump.)
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvatureSigma {
    /// Curvature from chord and dome (1/px).
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub curvature_per_px: f64,
    /// Curvature of the fitted circle (1/px).
    #[serde(deserialize_with = "crate::compare::serde_nan::f64")]
    pub circle_curvature_per_px: f64,
    /// The frame's pixel noise the replicas were drawn with (fraction of full scale).
    pub noise: f64,
    /// Replicas drawn.
    pub samples: usize,
    /// Replicas whose measurement failed.
    pub failed: usize,
    /// The replicas jump between different readings of the strip's ends ([module docs](self)).
    #[serde(default)]
    pub unstable: bool,
    /// Why σ is unknown or unstable, when it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl CurvatureSigma {
    /// Every σ unknown, with the reason.
    pub fn unknown(noise: f64, samples: usize, failed: usize, note: String) -> Self {
        CurvatureSigma {
            curvature_per_px: f64::NAN,
            circle_curvature_per_px: f64::NAN,
            noise,
            samples,
            failed,
            unstable: false,
            note: Some(note),
        }
    }
}

/// The σ of `base = measure_side_view(img, opts)` ([module docs](self)) from `samples`
/// replicas (at least 2). The replicas segment at `base`'s threshold: whether a strip is there
/// at all was decided on the frame itself, and the doubled noise of a replica must not undo
/// that decision on a low-contrast strip (the threshold's own scatter, a mean over the whole
/// frame, is negligible beside that of the edges).
pub fn curvature_sigma(
    img: &Image,
    opts: &CurvatureOptions,
    base: &Curvature,
    samples: usize,
    seed: u64,
) -> Result<CurvatureSigma> {
    let samples = samples.max(2);
    let noise = crate::image::noise::estimate(img);
    if noise.blocks_used == 0 || noise.sigma <= 0.0 {
        return Ok(CurvatureSigma::unknown(
            0.0,
            samples,
            0,
            "no flat region to read the image noise from".into(),
        ));
    }
    let sigma = noise.sigma;
    let opts = CurvatureOptions {
        threshold: Some(base.threshold),
        ..opts.clone()
    };
    let window = strip_window(base, img.width(), img.height());
    let runs: Vec<Option<Curvature>> = (0..samples)
        .into_par_iter()
        .map(|b| {
            let mut copy = img.clone();
            add_noise_within(&mut copy, window, NOISE_SCALE * sigma, seed, b as u64);
            measure_side_view(&copy, &opts).ok()
        })
        .collect();
    let ok: Vec<&Curvature> = runs.iter().flatten().collect();
    let failed = samples - ok.len();
    if failed as f64 > MAX_FAILED_SHARE * samples as f64 || ok.len() < 2 {
        return Ok(CurvatureSigma::unknown(
            sigma,
            samples,
            failed,
            format!(
                "{failed} of {samples} noise replicas could not be measured: the measurement is \
                 not stable under the frame's own noise"
            ),
        ));
    }
    // replicas whose chord or dome jumped (an end found elsewhere) are set aside
    let robust = |v: &[f64]| {
        let med = crate::stats::median(v.to_vec());
        let dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
        (med, 1.4826 * crate::stats::median(dev))
    };
    let chords: Vec<f64> = ok.iter().map(|c| c.chord_px).collect();
    let domes: Vec<f64> = ok.iter().map(|c| c.dome_px).collect();
    let ((mc, sc), (md, sd)) = (robust(&chords), robust(&domes));
    let jumped = |c: &Curvature| {
        (c.chord_px - mc).abs() > JUMP_SPREADS * sc.max(1e-9)
            || (c.dome_px - md).abs() > JUMP_SPREADS * sd.max(1e-9)
    };
    let kept: Vec<&Curvature> = ok.iter().copied().filter(|c| !jumped(c)).collect();
    let jumps = ok.len() - kept.len();
    let largest = ok
        .iter()
        .map(|c| (c.chord_px - mc).abs().max((c.dome_px - md).abs()))
        .fold(0.0f64, f64::max);
    let std = |f: &dyn Fn(&Curvature) -> f64| {
        let n = kept.len() as f64;
        let mean = kept.iter().map(|c| f(c)).sum::<f64>() / n;
        (kept.iter().map(|c| (f(c) - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / NOISE_SCALE
    };
    let unstable = jumps > 0;
    Ok(CurvatureSigma {
        curvature_per_px: std(&|c| c.curvature_per_px),
        circle_curvature_per_px: std(&|c| c.circle.curvature_per_px),
        noise: sigma,
        samples,
        failed,
        unstable,
        note: unstable.then(|| {
            format!(
                "in {jumps} of {samples} noise replicas the strip's ends were found elsewhere \
                 (chord or dome off by up to {largest:.1} px): the σ is from the others, and a \
                 repeat capture may jump the same way; more contrast or less noise makes the \
                 measurement stable"
            )
        }),
    })
}

/// Pixel window `[x0, y0, x1, y1)` within [`MARGIN_PX`] of the measured strip, in the image.
fn strip_window(m: &Curvature, w: usize, h: usize) -> [usize; 4] {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let pts = m.edges.iter().flatten().chain(&m.centre_line);
    for p in pts.chain([&m.root, &m.tip]) {
        for k in 0..2 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    if !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
        return [0, 0, w, h];
    }
    let at = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
    [
        at(lo[0] - MARGIN_PX, w),
        at(lo[1] - MARGIN_PX, h),
        at(hi[0] + MARGIN_PX + 1.0, w),
        at(hi[1] + MARGIN_PX + 1.0, h),
    ]
}

/// Adds Gaussian noise of `sigma` to the pixels of `window`: both values of each Box–Muller
/// pair, one generator per row from `(seed, replica, row)`.
fn add_noise_within(img: &mut Image, window: [usize; 4], sigma: f64, seed: u64, replica: u64) {
    let [x0, y0, x1, y1] = window;
    let w = img.width();
    let data = img.data_mut();
    for j in y0..y1 {
        let mut rng = Rng::stream(
            seed ^ (replica + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            j as u64,
        );
        let row = &mut data[j * w + x0..j * w + x1];
        for pair in row.chunks_mut(2) {
            let u1 = 1.0 - rng.uniform();
            let u2 = rng.uniform();
            let r = sigma * (-2.0 * u1.ln()).sqrt();
            let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
            for (p, z) in pair.iter_mut().zip([r * c, r * s]) {
                *p = (f64::from(*p) + z) as f32;
            }
        }
    }
}
