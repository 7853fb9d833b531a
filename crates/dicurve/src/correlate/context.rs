//! The shared, read-only context of one frame pair's correlation ([`Ctx`]): both frames as
//! correlated, their exclusion maps and summed-area tables, the B-spline of the deformed frame,
//! the noise model, the options and grid, and the precision rule every solved point is judged
//! by: a point is measured precisely enough when its predicted σ at the judged noise
//! `max(σ_frames², 2·ACCEPTANCE_NOISE²)` (times the pre-filter's gains) is at most `max_sigma`.

use super::global_motion::Similarity;
use super::icgn::first_order::Stopping;
use super::occupancy::Occupancy;
use super::subset::Reference;
use super::uncertainty::NoiseModel;
use super::CorrelateOptions;
use crate::field::Grid;
use crate::image::interp::BSpline;
use crate::image::Image;

/// Least noise the precision rule assumes in each frame, as a share of the frame's standard
/// deviation (0.3 % of full scale for speckle of standard deviation 0.25): a point is
/// `no-texture` when its predicted σ at `max(estimated noise, this)` exceeds `max_sigma`.
pub const ACCEPTANCE_NOISE: f64 = 2.4e-2;

/// Everything the per-point work reads.
pub(super) struct Ctx<'a> {
    /// The frames as correlated (pre-filtered when asked): reference and deformed.
    pub(super) reference: &'a Image,
    pub(super) deformed: &'a Image,
    /// Why a reference pixel has weight 0 (a code of [`super::exclusion`]: saturated, masked,
    /// plain, next to a saturated pixel; 0: it has weight 1); `None` when every pixel has
    /// weight 1 ([`super::exclusion::exclusion_map`]).
    pub(super) excluded: Option<&'a [u8]>,
    /// The deformed frame's exclusions ([`super::exclusion::deformed_map`]); `None` when it has
    /// none.
    pub(super) excluded_def: Option<&'a [u8]>,
    /// Summed-area tables of the two maps (which subsets meet an excluded pixel at all).
    pub(super) occupancy: Option<&'a Occupancy>,
    pub(super) occupancy_def: Option<&'a Occupancy>,
    /// The summed-area table of the reference's plain-region pixels alone (gap, patch, field).
    pub(super) occupancy_plain: Option<&'a Occupancy>,
    /// The frames' noise, as the acceptance rules use it.
    pub(super) noise: NoiseModel,
    /// The residual variance per pixel a noise-limited match expects from each frame,
    /// `(‖K‖² w_r, ‖K‖² w_d)` (the deformed share before interpolation,
    /// [`super::residual_noise`]).
    pub(super) residual_split: (f64, f64),
    /// The share of the deformed frame's pre-filtered noise that interpolation keeps.
    pub(super) interpolation: super::residual_noise::InterpolationShare,
    /// Noise variance of one reference gradient value in the standardised units.
    pub(super) gradient_noise: f64,
    /// The standardised reference and its gradients at the pixels.
    pub(super) refs: Reference<'a>,
    /// The deformed frame's interpolant.
    pub(super) spline: &'a BSpline,
    pub(super) grid: Grid,
    /// The points' pixels when they are not the grid's own positions ([`super::Placement`]).
    pub(super) centres: Option<&'a [(usize, usize)]>,
    pub(super) opts: &'a CorrelateOptions,
    /// IC-GN stopping rules (the ZNCC threshold is replaced per subset by the noise-derived
    /// one unless the options fix it).
    pub(super) stop: Stopping,
    /// FFT seed window: the option, shrunk to fit the frame (largest power of two <= its
    /// smaller side, at least 16).
    pub(super) seed_window: usize,
    /// The texture threshold in the units of the standardised reference
    /// ([`super::standardise`]): `min_texture / s²` for the reference's standard deviation `s`.
    pub(super) min_texture: f64,
    /// Per point, the half side its subset starts from (the pre-check's, [`Ctx::start_half`]);
    /// empty until the pre-checks are done.
    pub(super) halves: Vec<u8>,
    /// The pre-filter's gains `(γ_u, γ_v)` on the displacement variance
    /// ([`uncertainty::filter_gain`], the median over a sample of subsets).
    pub(super) gains: (f64, f64),
    /// The pair's global motion, once the local seeds of a tile have failed and it was
    /// estimated ([`super::global_motion`]): seeds then search around the position it
    /// predicts, with the reference window warped by it.
    pub(super) global: Option<Similarity>,
}

impl Ctx<'_> {
    /// The pixel point k is measured at.
    #[inline]
    pub(super) fn centre(&self, k: usize) -> (usize, usize) {
        match self.centres {
            Some(c) => c[k],
            None => self.grid.position_of(k),
        }
    }

    /// The offset (px) of point `to` from point `from`.
    #[inline]
    pub(super) fn offset(&self, from: usize, to: usize) -> (f64, f64) {
        let (a, b) = (self.centre(from), self.centre(to));
        (b.0 as f64 - a.0 as f64, b.1 as f64 - a.1 as f64)
    }

    /// The half side point k's subset starts from: the pre-check's, else the options'.
    pub(super) fn start_half(&self, k: usize) -> usize {
        self.halves
            .get(k)
            .map_or(self.opts.subset / 2, |&h| usize::from(h))
    }

    /// The noise variance the precision rule judges by: the frames' (standardised), at least
    /// [`ACCEPTANCE_NOISE`](ACCEPTANCE_NOISE) in each.
    pub(super) fn judged_noise(&self) -> f64 {
        let floor = 2.0 * ACCEPTANCE_NOISE * ACCEPTANCE_NOISE;
        self.noise.white.max(floor)
    }

    /// Whether a subset whose scaled inverse diagonal (`(H⁻¹)_uu`, `(H⁻¹)_vv` times the signal
    /// share) is `(du, dv)` measures its point within `max_sigma` at the judged noise.
    pub(super) fn precise_enough(&self, du: f64, dv: f64) -> bool {
        let worst = (self.judged_noise() * (self.gains.0 * du).max(self.gains.1 * dv)).sqrt();
        worst <= self.opts.max_sigma
    }
}
