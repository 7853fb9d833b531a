//! Analytic synthetic images with exact ground truth: speckle front views under known
//! deformations ([`speckle`], [`deform`]) and side views of a bent strip ([`side`]), their
//! `truth.json` ([`truth`]), and a speckle model fitted to a real frame ([`fit`]) so that the
//! sweep can render cases that look like the user's pattern.
//!
//! Noise is independent Gaussian noise of a given standard deviation (fraction of full scale),
//! drawn per pixel from a stream seeded by `(seed, row)`, so images do not depend on the thread
//! count. Quantisation to 8/14/16-bit codes is [`crate::image::quantise`].

pub(crate) mod deform;
pub mod fit;
pub(crate) mod side;
pub(crate) mod speckle;
mod speckle_blobs;
mod speckle_params;
mod speckle_tiles;
pub mod truth;

pub use deform::{Axis, Component, Deformation};
pub use side::{render_side_view, KappaPiece, SideViewParams, SideViewTruth, Wire};
pub use speckle::{render, render_inverse, Blob, SpeckleParams, SpecklePattern};

use crate::error::{Error, Result};
use crate::image::Image;
use crate::rng::Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Adds Gaussian noise of standard deviation `sigma` (fraction of full scale) in place.
pub fn add_noise(image: &mut Image, sigma: f64, seed: u64) -> Result<()> {
    if !(0.0..=1.0).contains(&sigma) {
        return Err(Error::param(format!(
            "noise {sigma}: expected 0..1 of full scale"
        )));
    }
    if sigma == 0.0 {
        return Ok(());
    }
    let w = image.width();
    image
        .data_mut()
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(j, row)| {
            let mut rng = Rng::stream(seed, j as u64);
            for p in row {
                *p = (f64::from(*p) + sigma * rng.normal()) as f32;
            }
        });
    Ok(())
}

/// A reference/deformed speckle pair with everything needed to reproduce it.
#[derive(Clone, Debug, Serialize)]
pub struct SpeckleCase {
    /// Image width (px).
    pub width: usize,
    /// Image height (px).
    pub height: usize,
    /// Samples per pixel side: each pixel is the mean of `supersample x supersample` exact
    /// samples (1..=16).
    pub supersample: usize,
    /// The random speckle pattern's parameters.
    pub speckle: SpeckleParams,
    /// The deformation the deformed image shows (the reference is undeformed).
    pub deformation: Deformation,
    /// Noise σ as a fraction of full scale, independent in both images.
    pub noise: f64,
}

impl SpeckleCase {
    /// A case with the default speckle, 4 x 4 supersampling and no noise.
    pub fn new(width: usize, height: usize, deformation: Deformation) -> Self {
        SpeckleCase {
            width,
            height,
            supersample: 4,
            speckle: SpeckleParams::default(),
            deformation,
            noise: 0.0,
        }
    }

    /// The pattern, covering the image plus every reference point the deformed image shows.
    pub fn pattern(&self) -> Result<SpecklePattern> {
        let m = self
            .deformation
            .max_displacement(self.width as f64, self.height as f64)
            + 8.0 * self.speckle.sigma
            + 4.0;
        SpecklePattern::random(
            &self.speckle,
            [-m, -m, self.width as f64 + m, self.height as f64 + m],
        )
    }

    /// Renders (reference, deformed), noise added (seeds derived from the speckle seed).
    pub fn render(&self) -> Result<(Image, Image)> {
        let pattern = self.pattern()?;
        let mut reference = render(
            &pattern,
            &Deformation::translation(0.0, 0.0),
            self.width,
            self.height,
            self.supersample,
        )?;
        let mut deformed = render(
            &pattern,
            &self.deformation,
            self.width,
            self.height,
            self.supersample,
        )?;
        let s = self.speckle.seed;
        add_noise(
            &mut reference,
            self.noise,
            s.wrapping_mul(31).wrapping_add(1),
        )?;
        add_noise(
            &mut deformed,
            self.noise,
            s.wrapping_mul(31).wrapping_add(2),
        )?;
        Ok((reference, deformed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_deterministic_and_has_the_requested_sigma() {
        let mut a = Image::filled(300, 200, 0.5).unwrap();
        let mut b = a.clone();
        add_noise(&mut a, 0.01, 5).unwrap();
        add_noise(&mut b, 0.01, 5).unwrap();
        assert_eq!(a, b);
        let n = a.data().len() as f64;
        let var = a
            .data()
            .iter()
            .map(|&p| (f64::from(p) - 0.5).powi(2))
            .sum::<f64>()
            / n;
        assert!((var.sqrt() - 0.01).abs() < 2e-4);
    }
}
