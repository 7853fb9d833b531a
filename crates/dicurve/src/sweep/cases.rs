//! The sweep's analytic cases: the case groups a user selects ([`CaseKind`]), the deformations
//! each group renders and the frames they are measured on.
//!
//! All cases are rendered exactly from one speckle pattern ([`crate::synth`]) that covers the
//! reach of every case, and every case keeps its place in the list (its noise seed), so a case's
//! frame is the same whichever cases are selected. The references are rendered once: clean, and
//! with 0.5 % and 2 % of full scale Gaussian noise; a deformed frame gets the noise of its
//! reference (seed `1000·speckle seed + 10 + its place`).
//! - bias: translations `(s, s)` for each shift, noise-free;
//! - noise: translation (0.3, 0.6) px at 0.5 % and at 2 % noise;
//! - strain: uniform strain (u_x = 0.004, v_y = 0.012 about the centre, plus a shift
//!   (0.5, 0.25) px) at 0.5 % noise;
//! - layer: the stiffener boundary layer (`E_yy` = 0 in a band at mid-height,
//!   `e_far·(1 + 2·exp(−d/δ))` outside, e_far = 0.01, δ = 55 px) at 0.5 % noise;
//! - sine: `v = A·sin(2πy/P)` with strain amplitude `A·2π/P` = 2 % for each period, noise-free.
//!
//! The 0.5 %-noise translation is the timing frame: it is rendered even when `noise` is not
//! selected.

use crate::correlate::{correlate, CorrelateOptions, Correlation};
use crate::error::Result;
use crate::image::Image;
use crate::synth::{add_noise, render, Axis, Component, Deformation, SpecklePattern};

use super::{CaseKind, SweepGrid};

/// What a case measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Kind {
    /// A sub-pixel translation, noise-free.
    Bias,
    /// The translation at 0.5 % noise (the timing frame).
    Noise05,
    /// The translation at 2 % noise.
    Noise2,
    /// Uniform strain at 0.5 % noise.
    Uniform,
    /// The boundary layer at 0.5 % noise.
    Layer,
    /// A sinusoid of this period (px), noise-free.
    Sine(f64),
}

impl Kind {
    /// The group that selects the case.
    fn group(self) -> CaseKind {
        match self {
            Kind::Bias => CaseKind::Bias,
            Kind::Noise05 | Kind::Noise2 => CaseKind::Noise,
            Kind::Uniform => CaseKind::Strain,
            Kind::Layer => CaseKind::Layer,
            Kind::Sine(_) => CaseKind::Sine,
        }
    }
}

/// A rendered analytic case.
pub(super) struct Case {
    pub(super) kind: Kind,
    /// The exact deformation (ground truth).
    pub(super) deformation: Deformation,
    /// Index of its reference in [`Frames::references`].
    pub(super) reference: usize,
    pub(super) deformed: Image,
}

/// Rendered frames: the references (clean, 0.5 %, 2 % noise), the selected cases and, when the
/// noise cases are not selected, the timing frame on its own.
pub(super) struct Frames {
    pub(super) references: [Image; 3],
    pub(super) cases: Vec<Case>,
    pub(super) timing_only: Option<Case>,
}

impl Frames {
    /// The frame the timing rounds correlate (0.5 %-noise translation).
    pub(super) fn timing(&self) -> Option<&Case> {
        self.cases
            .iter()
            .find(|c| c.kind == Kind::Noise05)
            .or(self.timing_only.as_ref())
    }

    /// Correlates a case's deformed frame against its reference.
    pub(super) fn correlate(&self, case: &Case, opts: &CorrelateOptions) -> Result<Correlation> {
        correlate(
            &self.references[case.reference],
            &case.deformed,
            opts,
            None,
            None,
        )
    }
}

/// The boundary-layer deformation of the grid's frame size and band width.
fn layer(g: &SweepGrid) -> Deformation {
    Deformation::BoundaryLayer {
        band_centre_y: 0.5 * (g.height as f64 - 1.0),
        band_width: g.band_width,
        e_band: 0.0,
        e_far: 0.01,
        peak_ratio: 3.0,
        decay_length: 55.0,
        e_xx: 0.0,
        cx: 0.5 * (g.width as f64 - 1.0),
    }
}

/// Peak `E_yy` of the boundary layer beside the band (`3·e_far`).
pub(super) const LAYER_PEAK: f64 = 0.03;
/// Strain amplitude `A·2π/P` of the sinusoid cases.
pub(super) const SINE_STRAIN: f64 = 0.02;

/// Renders the references and the selected cases of the grid (and the timing frame).
pub(super) fn render_frames(g: &SweepGrid) -> Result<Frames> {
    let (w, h) = (g.width as f64, g.height as f64);
    let centre = [0.5 * (w - 1.0), 0.5 * (h - 1.0)];
    let mut defs: Vec<(Kind, Deformation, usize)> = Vec::new();
    for &s in &g.shifts {
        defs.push((Kind::Bias, Deformation::translation(s, s), 0));
    }
    defs.push((Kind::Noise05, Deformation::translation(0.3, 0.6), 1));
    defs.push((Kind::Noise2, Deformation::translation(0.3, 0.6), 2));
    defs.push((
        Kind::Uniform,
        Deformation::uniform_strain(0.004, 0.012, [0.5, 0.25], centre),
        1,
    ));
    defs.push((Kind::Layer, layer(g), 1));
    for &p in &g.periods {
        defs.push((
            Kind::Sine(p),
            Deformation::Sinusoid {
                component: Component::V,
                along: Axis::Y,
                amplitude: SINE_STRAIN * p / std::f64::consts::TAU,
                period: p,
                phase: 0.0,
            },
            0,
        ));
    }
    let reach = defs
        .iter()
        .map(|d| d.1.max_displacement(w, h))
        .fold(0.0, f64::max);
    let m = reach + 8.0 * g.speckle.sigma + 4.0;
    let pattern = SpecklePattern::random(&g.speckle, [-m, -m, w + m, h + m])?;
    let clean = render(
        &pattern,
        &Deformation::translation(0.0, 0.0),
        g.width,
        g.height,
        g.supersample,
    )?;
    let seed = g.speckle.seed.wrapping_mul(1000);
    let noisy = |img: &Image, sigma: f64, s: u64| -> Result<Image> {
        let mut out = img.clone();
        add_noise(&mut out, sigma, s)?;
        Ok(out)
    };
    let references = [
        clean.clone(),
        noisy(&clean, 0.005, seed + 1)?,
        noisy(&clean, 0.02, seed + 2)?,
    ];
    // every case keeps its place in `defs` (its noise seed) and the pattern covers the reach of
    // all cases, so a case's frame is the same whichever cases are selected
    let mut cases = Vec::with_capacity(defs.len());
    let mut timing_only = None;
    for (n, (kind, deformation, reference)) in defs.into_iter().enumerate() {
        let selected = g.runs(kind.group());
        if !selected && kind != Kind::Noise05 {
            continue;
        }
        let img = render(&pattern, &deformation, g.width, g.height, g.supersample)?;
        let sigma = [0.0, 0.005, 0.02][reference];
        let deformed = noisy(&img, sigma, seed + 10 + n as u64)?;
        let case = Case {
            kind,
            deformation,
            reference,
            deformed,
        };
        if selected {
            cases.push(case);
        } else {
            timing_only = Some(case);
        }
    }
    Ok(Frames {
        references,
        cases,
        timing_only,
    })
}
