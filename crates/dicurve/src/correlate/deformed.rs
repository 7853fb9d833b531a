//! What a correlation computes from the deformed frame alone: the frame standardised
//! (`(I − mean)/s`) and pre-filtered as the reference is, its B-spline coefficients, its noise
//! estimate and its exclusion map (saturated and plain pixels).
//!
//! With a pre-filter matched through the warp ([`super::matched_prefilter`]) the frame is
//! filtered by the Gaussian of that match's covariance instead.
//!
//! Every buffer is the size of the frame; [`Deformed::refill`] computes the next frame of a
//! sequence into the buffers of the previous one (same values as a fresh [`Deformed::new`]), so
//! that a [`super::Correlator`] allocates nothing proportional to the frame after its first.

use super::exclusion::deformed_map;
use super::matched_prefilter::PrefilterMatch;
use super::occupancy::Occupancy;
use super::plain::PlainScratch;
use super::{check_finite, standardise_covariance_into, standardise_into, CorrelateOptions};
use crate::error::Result;
use crate::image::interp::BSpline;
use crate::image::noise::{estimate, NoiseEstimate};
use crate::image::Image;

/// The deformed frame, prepared for correlation against a reference.
#[derive(Debug)]
pub(super) struct Deformed {
    /// Standardised, pre-filtered frame.
    pub(super) image: Image,
    /// Its standard deviation `s` (the standardisation's scale).
    pub(super) scale: f64,
    /// The B-spline of `image`.
    pub(super) spline: BSpline,
    /// The raw frame's noise.
    pub(super) noise: NoiseEstimate,
    /// Exclusion codes per pixel, `None` when nothing is excluded.
    pub(super) excluded: Option<Vec<u8>>,
    /// The summed-area table of `excluded` ([`super::occupancy`]), current while `excluded`
    /// is `Some` ([`Deformed::occupancy`]); its buffer is kept for the next frame.
    table: Occupancy,
    /// The quiet-pixel test's buffers, kept for the next frame.
    plain: PlainScratch,
    /// The pre-filter's match through the warp, `None` when the frame is filtered as the
    /// reference is ([`super::matched_prefilter`]).
    pub(super) matched: Option<PrefilterMatch>,
}

impl Deformed {
    /// Prepares `deformed` with `opts`, its pre-filter matched to `matched` when given; an
    /// error when it has a non-finite pixel.
    pub(super) fn new(
        deformed: &Image,
        opts: &CorrelateOptions,
        matched: Option<PrefilterMatch>,
    ) -> Result<Deformed> {
        let mut d = Deformed::empty(opts);
        d.refill(deformed, opts, matched)?;
        Ok(d)
    }

    /// Buffers for a first frame (nothing allocated yet).
    pub(super) fn empty(opts: &CorrelateOptions) -> Deformed {
        Deformed {
            image: Image::empty(),
            scale: 1.0,
            spline: BSpline::empty(opts.kernel),
            noise: NoiseEstimate {
                sigma: 0.0,
                blocks_used: 0,
                blocks: 0,
            },
            excluded: None,
            table: Occupancy::new(&[], 0, 0),
            plain: PlainScratch::default(),
            matched: None,
        }
    }

    /// Prepares `deformed` in place of the frame these buffers held: the same values as
    /// [`Deformed::new`], in buffers that are only grown, never re-allocated, for frames of
    /// one size. On an error the buffers are left as they are, to be refilled.
    pub(super) fn refill(
        &mut self,
        deformed: &Image,
        opts: &CorrelateOptions,
        matched: Option<PrefilterMatch>,
    ) -> Result<()> {
        check_finite("deformed", deformed)?;
        self.filter(deformed, opts, matched);
        let (image, spline, plain) = (&self.image, &mut self.spline, &mut self.plain);
        let old = self.excluded.take();
        let ((), (noise, excluded)) = rayon::join(
            || spline.refill(image, opts.kernel),
            || {
                let noise = estimate(deformed);
                (noise, deformed_map(deformed, noise.sigma, opts, old, plain))
            },
        );
        self.noise = noise;
        if let Some(e) = &excluded {
            self.table
                .refill_of(e, deformed.width(), deformed.height(), |v| v != 0);
        }
        self.excluded = excluded;
        Ok(())
    }

    /// Filters the frame again with its pre-filter matched to `matched` (`None`: as the
    /// reference is), and its spline; noise and exclusion map (read off the raw frame) are
    /// kept. `deformed` is the frame these buffers were filled from.
    pub(super) fn rematch(
        &mut self,
        deformed: &Image,
        opts: &CorrelateOptions,
        matched: Option<PrefilterMatch>,
    ) {
        self.filter(deformed, opts, matched);
        self.spline.refill(&self.image, opts.kernel);
    }

    /// The standardised, pre-filtered frame into `image` (and its scale).
    fn filter(
        &mut self,
        deformed: &Image,
        opts: &CorrelateOptions,
        matched: Option<PrefilterMatch>,
    ) {
        self.scale = match &matched {
            Some(m) => standardise_covariance_into(deformed, m.covariance_px2, &mut self.image),
            None => standardise_into(deformed, opts.prefilter_px(), &mut self.image),
        };
        self.matched = matched;
    }

    /// The summed-area table of the exclusion map, `None` when nothing is excluded.
    pub(super) fn occupancy(&self) -> Option<&Occupancy> {
        self.excluded.as_ref().map(|_| &self.table)
    }
}
