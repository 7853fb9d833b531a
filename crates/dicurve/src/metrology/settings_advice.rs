//! The subset and strain window a frame calls for (`dicurve info`): for each target σ of the
//! displacement, the subsets `--subset auto` would give its points, and the strain window
//! `--strain-window auto` would choose from them for a target strain noise.
//!
//! The frame is correlated against itself with [`CorrelateOptions::auto`] for each target: the
//! subset rule ([`CorrelateOptions::auto_subset`]) and the predicted σ depend on the reference's
//! gradients and the noise of both frames only, not on the motion, so a still pair with the
//! frame's own noise estimate in both frames gives the subsets and σ a pair of such frames
//! would. The strain window follows from those σ ([`crate::strain::window_choice`]). The
//! spatial resolution is ℓ10 % of a uniform subset of the median side
//! ([`crate::metrology::uniform_subset_l10`]).

use crate::correlate::{correlate, CorrelateOptions};
use crate::error::Result;
use crate::image::Image;
use crate::strain::window_choice::strain_for_target;
use crate::strain::StrainOptions;
use serde::Serialize;

/// What `--subset auto` and `--strain-window auto` would give a frame for one target σ.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SubsetAdvice {
    /// The target σ of u and v (px).
    pub target_sigma_px: f64,
    /// Share of the grid points measurable to it (their subset found within 81 px).
    pub measured_share: f64,
    /// The 10th, 50th and 90th percentile of the measurable points' subset sides (px).
    pub subset_px: Option<[u16; 3]>,
    /// ℓ10 % of a uniform subset of the median side (px, first-order shape function).
    pub l10_px: Option<f64>,
    /// The strain window (grid points at the default step) whose median predicted strain σ
    /// meets `target_strain_noise`, and whether one up to 15 does.
    pub strain_window: Option<(usize, bool)>,
    /// The target strain noise the window is chosen for.
    pub target_strain_noise: f64,
}

/// The advice for `frame` at each of `targets` (px), the window for `strain_target`.
pub fn settings_advice(
    frame: &Image,
    targets: &[f64],
    strain_target: f64,
) -> Result<Vec<SubsetAdvice>> {
    targets
        .iter()
        .map(|&t| {
            let opts = CorrelateOptions::auto(t);
            let c = correlate(frame, frame, &opts, None, None)?;
            let sides = c.field.subset_sides();
            let n = sides.len();
            let at = |q: usize| sides[(q * (n - 1)) / 100];
            let subset_px = (n > 0).then(|| [at(10), at(50), at(90)]);
            let strain_window = match n {
                0 => None,
                _ => {
                    let s = strain_for_target(
                        &c.field,
                        &StrainOptions::DEFAULT,
                        opts.subset_of(&c.field),
                        strain_target,
                    )?;
                    s.window_choice.map(|w| (w.window, w.met))
                }
            };
            Ok(SubsetAdvice {
                target_sigma_px: t,
                measured_share: n as f64 / c.field.points.len().max(1) as f64,
                subset_px,
                l10_px: subset_px
                    .map(|s| super::uniform_subset_l10(usize::from(s[1]), opts.shape_order)),
                strain_window,
                target_strain_noise: strain_target,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{Deformation, SpeckleCase, SpeckleParams};

    fn frame(noise: f64, speckle: SpeckleParams) -> Image {
        let mut case = SpeckleCase::new(200, 160, Deformation::translation(0.0, 0.0));
        case.speckle = speckle;
        case.noise = noise;
        case.render().unwrap().0
    }

    #[test]
    fn tighter_targets_and_noisier_frames_call_for_larger_subsets_and_windows() {
        let dense = frame(0.005, SpeckleParams::default());
        let a = settings_advice(&dense, &[0.05, 0.01], 1e-3).unwrap();
        let (loose, tight) = (&a[0], &a[1]);
        let (l, t) = (loose.subset_px.unwrap(), tight.subset_px.unwrap());
        assert!(t[1] > l[1], "{a:?}");
        assert!(loose.measured_share > 0.95, "{a:?}");
        assert!(
            tight.strain_window.unwrap().0 <= loose.strain_window.unwrap().0,
            "{a:?}"
        );
        assert!(loose.l10_px.unwrap() < tight.l10_px.unwrap());
        let noisy = frame(0.02, SpeckleParams::default());
        let b = settings_advice(&noisy, &[0.05], 1e-3).unwrap();
        assert!(b[0].subset_px.unwrap()[1] > l[1], "{a:?} {b:?}");
    }

    #[test]
    fn a_plain_frame_gets_no_subset() {
        let plain = Image::new(120, 100, vec![0.4; 120 * 100]).unwrap();
        let a = settings_advice(&plain, &[0.02], 1e-3).unwrap();
        assert_eq!(a[0].measured_share, 0.0);
        assert!(a[0].subset_px.is_none() && a[0].strain_window.is_none());
    }
}
