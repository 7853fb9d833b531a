//! What a correlation computes from the reference frame alone: the standardised and
//! pre-filtered reference (`(I − mean)/s`, then the Gaussian pre-filter), the gradients of its
//! B-spline at the pixel centres, its noise estimate and its exclusion map (saturated, masked
//! and plain pixels). A sequence of deformed frames against one reference computes this once
//! ([`PreparedReference::new`]) and passes it to [`super::correlate_prepared`] for every frame;
//! [`super::correlate`] builds it beside the deformed frame's own preparation.
//!
//! The options and the mask it was built with are kept inside, so that a prepared reference
//! cannot be used with settings it does not match.

use super::exclusion::{exclusion_map, is_plain, EX_FIELD};
use super::occupancy::Occupancy;
use super::prefilter_choice::{resolve, PrefilterFacts};
use super::{standardise, CorrelateOptions, Mask};
use crate::error::{Error, Result};
use crate::image::interp::BSpline;
use crate::image::noise::NoiseEstimate;
use crate::image::Image;
use rayon::prelude::*;

/// The reference frame, prepared for correlating any number of deformed frames against it.
#[derive(Clone, Debug)]
pub struct PreparedReference {
    pub(super) opts: CorrelateOptions,
    pub(super) mask: Option<Mask>,
    /// Standardised, pre-filtered reference.
    pub(super) image: Image,
    /// Its standard deviation `s` (the standardisation's scale).
    pub(super) scale: f64,
    /// `∂f/∂x`, `∂f/∂y` of its B-spline at the pixel centres.
    pub(super) fx: Vec<f32>,
    pub(super) fy: Vec<f32>,
    /// The raw frame's noise.
    pub(super) noise: NoiseEstimate,
    /// Exclusion codes per pixel ([`super::exclusion`]), `None` when nothing is excluded.
    pub(super) excluded: Option<Vec<u8>>,
    /// The pre-filter in force and how it was set.
    pub(super) prefilter: PrefilterFacts,
    /// The summed-area table of `excluded` ([`super::occupancy`]).
    pub(super) occupancy: Option<Occupancy>,
    /// The table of its plain pixels, when a plain field is present (only the pre-check of
    /// points centred in one reads it).
    pub(super) occupancy_plain: Option<Occupancy>,
}

/// The summed-area tables of a reference's exclusion map `excluded` (`w x h`): all excluded
/// pixels, and the plain ones when the map holds a plain field.
fn tables(excluded: Option<&[u8]>, w: usize, h: usize) -> (Option<Occupancy>, Option<Occupancy>) {
    let all = excluded.map(|e| Occupancy::new(e, w, h));
    let plain = excluded
        .filter(|e| e.par_iter().any(|&c| c == EX_FIELD))
        .map(|e| Occupancy::of(e, w, h, is_plain));
    (all, plain)
}

impl PreparedReference {
    /// Prepares `reference` for correlations with `opts` (checked) and `mask`; an automatic
    /// pre-filter is chosen from `reference` here ([`super::prefilter_choice`]) and kept for
    /// every correlation against it.
    pub fn new(
        reference: &Image,
        opts: &CorrelateOptions,
        mask: Option<&Mask>,
    ) -> Result<PreparedReference> {
        opts.validate()?;
        super::check_finite("reference", reference)?;
        let noise = crate::image::noise::estimate(reference);
        let (opts, prefilter) = resolve(reference, noise.sigma, opts);
        Self::with_prefilter(reference, &opts, mask, noise, prefilter)
    }

    /// [`PreparedReference::new`] with the pre-filter resolved (`opts.prefilter_sigma` given)
    /// and the reference's noise estimated already.
    pub(super) fn with_prefilter(
        reference: &Image,
        opts: &CorrelateOptions,
        mask: Option<&Mask>,
        noise: NoiseEstimate,
        prefilter: PrefilterFacts,
    ) -> Result<PreparedReference> {
        opts.validate()?;
        let (w, h) = (reference.width(), reference.height());
        if let Some(m) = mask {
            if m.width != w || m.height != h || m.inside.len() != w * h {
                return Err(Error::Mismatch(format!(
                    "mask is {} x {} px but the frames are {w} x {h} px",
                    m.width, m.height
                )));
            }
        }
        let (image, scale) = standardise(reference, opts.prefilter_px());
        let ((fx, fy), excluded) = rayon::join(
            || BSpline::new(&image, opts.kernel).gradients_at_pixels(),
            || exclusion_map(reference, mask, noise.sigma, opts),
        );
        let (occupancy, occupancy_plain) = tables(excluded.as_deref(), w, h);
        Ok(PreparedReference {
            opts: opts.clone(),
            mask: mask.cloned(),
            image,
            scale,
            fx,
            fy,
            noise,
            excluded,
            prefilter,
            occupancy,
            occupancy_plain,
        })
    }

    /// `raw` prepared as a reference without a mask, from its own preparation as a deformed
    /// frame `def` with the same options (a sequence's frame that becomes the next reference):
    /// the standardised frame and its B-spline are the same, so only the gradients at the
    /// pixels and the reference's exclusion map are computed. The pre-filter stays the one of
    /// the sequence's first reference (`prefilter`).
    pub(super) fn from_deformed(
        raw: &Image,
        def: super::Deformed,
        opts: &CorrelateOptions,
        prefilter: PrefilterFacts,
    ) -> PreparedReference {
        let noise = def.noise;
        let ((fx, fy), excluded) = rayon::join(
            || def.spline.gradients_at_pixels(),
            || exclusion_map(raw, None, noise.sigma, opts),
        );
        let (occupancy, occupancy_plain) = tables(excluded.as_deref(), raw.width(), raw.height());
        PreparedReference {
            opts: opts.clone(),
            mask: None,
            image: def.image,
            scale: def.scale,
            fx,
            fy,
            noise,
            excluded,
            prefilter,
            occupancy,
            occupancy_plain,
        }
    }

    /// The pre-filter its correlations use, and how it was set.
    pub fn prefilter(&self) -> PrefilterFacts {
        self.prefilter
    }

    /// The options it was prepared with (and that its correlations use).
    pub fn options(&self) -> &CorrelateOptions {
        &self.opts
    }

    /// The raw reference frame's noise estimate.
    pub fn noise(&self) -> NoiseEstimate {
        self.noise
    }

    /// Width and height (px).
    pub fn size(&self) -> (usize, usize) {
        (self.image.width(), self.image.height())
    }

    /// `∂f/∂x` and `∂f/∂y` of the standardised, pre-filtered reference at every pixel centre
    /// (row-major), the gradients a subset's Gauss–Newton matrix is built from.
    pub fn gradients(&self) -> (&[f32], &[f32]) {
        (&self.fx, &self.fy)
    }

    /// Per-pixel exclusion codes (0 = used; saturated, masked or plain otherwise), `None`
    /// when no pixel is excluded.
    pub fn exclusions(&self) -> Option<&[u8]> {
        self.excluded.as_deref()
    }
}
