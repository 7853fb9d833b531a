//! A correlator for a sequence: the reference prepared once ([`PreparedReference`]), and the
//! deformed frames' buffers (standardised frame, B-spline coefficients, exclusion map,
//! quiet-pixel test) kept between frames, so that after the first frame a correlation
//! allocates nothing proportional to the frame (only the grid-sized field it returns).
//!
//! Each call computes exactly what [`super::correlate`] computes for the pair (the same field,
//! bit for bit, for any order of calls and any thread count). The spare buffers sit in a pool
//! behind a lock that is held only to take or return them, so one `Correlator` serves frames
//! correlated one after another or from several threads at once (each concurrent call has its
//! own buffers).

use super::deformed::Deformed;
use super::{
    check_sizes, correlate_matched, matched_prefilter, CorrelateOptions, Correlation, Mask,
    Placement, PreparedReference,
};
use crate::error::Result;
use crate::field::Field;
use crate::image::Image;
use std::sync::Mutex;
use std::time::Instant;

/// Correlates frame after frame against one reference with the same options.
///
/// ```
/// use dicurve::correlate::{CorrelateOptions, Correlator};
/// use dicurve::synth::{render, Deformation, SpeckleParams, SpecklePattern};
///
/// # fn main() -> dicurve::Result<()> {
/// let pattern = SpecklePattern::random(&SpeckleParams::default(), [-20.0, -20.0, 180.0, 140.0])?;
/// let still = Deformation::translation(0.0, 0.0);
/// let correlator = Correlator::new(&render(&pattern, &still, 160, 120, 2)?, &CorrelateOptions::default())?;
/// for k in 1..=3 {
///     let shift = 0.25 * k as f64;
///     let frame = render(&pattern, &Deformation::translation(shift, 0.0), 160, 120, 2)?;
///     let c = correlator.correlate(&frame)?;
///     for (_, (_x, _y), p) in c.field.ok_points() {
///         assert!((p.warp.u - shift).abs() < 0.02 && p.warp.v.abs() < 0.02);
///     }
///     assert!(c.field.valid_count() > 0);
/// }
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct Correlator {
    reference: PreparedReference,
    spare: Mutex<Vec<Deformed>>,
}

impl Correlator {
    /// Prepares `reference` for correlations with `opts` (checked), every pixel usable.
    pub fn new(reference: &Image, opts: &CorrelateOptions) -> Result<Correlator> {
        Ok(Self::from_prepared(PreparedReference::new(
            reference, opts, None,
        )?))
    }

    /// Prepares `reference` for correlations with `opts`, measuring only the points whose
    /// subsets the mask allows (as `correlate`'s `mask`).
    pub fn with_mask(
        reference: &Image,
        opts: &CorrelateOptions,
        mask: &Mask,
    ) -> Result<Correlator> {
        Ok(Self::from_prepared(PreparedReference::new(
            reference,
            opts,
            Some(mask),
        )?))
    }

    /// A correlator against a reference prepared already.
    pub fn from_prepared(reference: PreparedReference) -> Correlator {
        Correlator {
            reference,
            spare: Mutex::new(Vec::new()),
        }
    }

    /// The prepared reference (its options, noise, pre-filter and size).
    pub fn reference(&self) -> &PreparedReference {
        &self.reference
    }

    /// The options every correlation uses (an automatic pre-filter resolved).
    pub fn options(&self) -> &CorrelateOptions {
        self.reference.options()
    }

    /// Correlates `frame` against the reference on the options' grid, from the seeds.
    pub fn correlate(&self, frame: &Image) -> Result<Correlation> {
        self.run(frame, None, None)
    }

    /// [`Correlator::correlate`] starting from `initial` (e.g. the previous frame's field on
    /// the same grid) where it is valid.
    pub fn correlate_from(&self, frame: &Image, initial: Option<&Field>) -> Result<Correlation> {
        self.run(frame, None, initial)
    }

    /// Correlates `frame` at the placed points of `at` instead of the options' grid
    /// ([`super::correlate_at`]).
    pub fn correlate_at(
        &self,
        frame: &Image,
        at: &Placement,
        initial: Option<&Field>,
    ) -> Result<Correlation> {
        self.run(frame, Some(at), initial)
    }

    /// One correlation with buffers from the pool (new ones when every spare is in use).
    fn run(
        &self,
        frame: &Image,
        at: Option<&Placement>,
        initial: Option<&Field>,
    ) -> Result<Correlation> {
        let t0 = Instant::now();
        let (w, h) = self.reference.size();
        check_sizes(w, h, frame)?;
        let opts = self.reference.options();
        let taken = self.lock().pop();
        let mut def = taken.unwrap_or_else(|| Deformed::empty(opts));
        let matched = matched_prefilter::for_initial(opts.prefilter_px(), initial);
        let out = def
            .refill(frame, opts, matched)
            .and_then(|()| correlate_matched(&self.reference, &mut def, frame, at, initial, t0));
        self.lock().push(def);
        out
    }

    /// The pool, also after a panic in another thread's correlation (the buffers hold no
    /// state a later refill depends on).
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Deformed>> {
        self.spare.lock().unwrap_or_else(|e| e.into_inner())
    }
}
