//! What a correlation returns: the field ([`Correlation`]), the facts read off the frames
//! ([`FrameFacts`]), wall-clock and CPU [`Timings`] and the solver's work ([`SolverStats`]),
//! and what a user should be told about it beside the counts ([`Correlation::warnings`]).
//!
//! Times are in seconds (wall clock unless named CPU, which sums over threads); the noise is in
//! fractions of full scale, the texture threshold in (full scale / px)².

use super::CorrelateOptions;
use crate::field::{Field, Status};
use serde::Serialize;

/// Wall-clock seconds per stage, and CPU seconds inside the solver split by kind.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    /// Standardising and pre-filtering both frames, their splines, noise estimates and
    /// exclusion maps.
    pub prefilter_s: f64,
    /// Everything after the pre-filter: the next four parts and the bookkeeping between them.
    pub solve_s: f64,
    /// The pre-checks of every point (wall seconds); this and the next three fields are the
    /// parts of the solve: pre-checks, seeded propagation over the tiles (and the global fill),
    /// consistency passes, final saturation and quadrant checks.
    pub precheck_s: f64,
    /// Seeded propagation over the tiles and the global fill (wall seconds).
    pub propagate_s: f64,
    /// The consistency passes (wall seconds).
    pub consistency_s: f64,
    /// The final quadrant checks and predicted σ (wall seconds).
    pub final_checks_s: f64,
    /// The whole correlation (wall seconds).
    pub total_s: f64,
    /// CPU seconds (summed over threads) in FFT seeding.
    pub guess_cpu_s: f64,
    /// CPU seconds (summed over threads) in IC-GN.
    pub icgn_cpu_s: f64,
    /// Estimating the pair's global motion (wall seconds; 0 when the local seeds sufficed).
    pub global_s: f64,
    /// A first pass and the deformed frame's second pre-filter, when the field called for the
    /// pre-filter matched through the warp (wall seconds, inside `total_s`; the other parts
    /// are the second pass's; 0 with one pass, [`super::matched_prefilter`]).
    pub rematch_s: f64,
}

/// Counters of the solver's work.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SolverStats {
    /// FFT seeds tried.
    pub seeds_tried: usize,
    /// IC-GN runs (including retries and re-solves) and their total iterations.
    pub solves: usize,
    /// IC-GN iterations, summed over all runs.
    pub iterations: usize,
    /// Points changed by the consistency passes.
    pub re_solved: usize,
    /// CPU seconds (summed over threads) in FFT seeding.
    pub guess_cpu_s: f64,
    /// CPU seconds (summed over threads) in IC-GN.
    pub icgn_cpu_s: f64,
    /// Per solved first-order point, in solve order, its residual's noise ratio
    /// ([`super::residual_noise`]); the last entry of a point is its final solve's.
    #[serde(skip)]
    pub(crate) residuals: Vec<(usize, f64)>,
}

impl SolverStats {
    /// Adds another count's solver work (not its `re_solved`).
    pub(super) fn merge(&mut self, o: &SolverStats) {
        self.seeds_tried += o.seeds_tried;
        self.solves += o.solves;
        self.iterations += o.iterations;
        self.guess_cpu_s += o.guess_cpu_s;
        self.icgn_cpu_s += o.icgn_cpu_s;
        self.residuals.extend_from_slice(&o.residuals);
    }
}

/// A correlation result.
#[derive(Clone, Debug)]
pub struct Correlation {
    /// The measured points on the grid.
    pub field: Field,
    /// Where the time went.
    pub timings: Timings,
    /// How much work the solver did.
    pub stats: SolverStats,
    /// What the frames themselves told: their noise, and the texture threshold in force.
    pub frames: FrameFacts,
    /// The pair's global motion, when tiles were seeded from it (some tile's local seeds all
    /// failed; [`super::global_motion`]).
    pub global_motion: Option<super::global_motion::Similarity>,
}

/// Share of the measurable points (those inside the ROI and mask) below which a correlation
/// is worth a warning ([`Correlation::warnings`]).
pub(crate) const FEW_VALID: f64 = 0.5;

impl Correlation {
    /// What a user should be told beside the counts, one sentence each (empty when nothing is
    /// amiss): no valid point because no seed found the deformed pattern (every measurable
    /// point unreached), or fewer than [`FEW_VALID`] of the measurable points valid, with the
    /// commonest reason; a pre-filter at large strain (a median principal stretch
    /// [`LARGE_STRETCH`] or more from 1). `opts` are the settings the correlation ran with.
    pub fn warnings(&self, opts: &CorrelateOptions) -> Vec<String> {
        let points = &self.field.points;
        let measurable = points
            .iter()
            .filter(|p| p.status != Status::OutsideMask)
            .count();
        let valid = self.field.valid_count();
        if measurable == 0 {
            return vec!["no grid point lies inside the region of interest and the mask".into()];
        }
        let unreached = points
            .iter()
            .filter(|p| p.status == Status::Unreached)
            .count();
        if valid == 0 && unreached == measurable {
            return vec![format!(
                "no point was measured: none of the {} seeds matched the deformed frame, neither \
                 around each point (shifts up to {} px, a quarter of the {} px seed window) nor \
                 from the pair's global motion (any rotation, scale 0.5–2, translation up to \
                 about half the frame's smaller side). Frames of different scenes, or a pattern changed beyond \
                 recognition, give this",
                self.stats.seeds_tried,
                opts.seed_window / 4,
                opts.seed_window
            )];
        }
        let mut told = self
            .large_strain_prefilter()
            .into_iter()
            .collect::<Vec<_>>();
        let share = valid as f64 / measurable as f64;
        if share >= FEW_VALID {
            return told;
        }
        let mut counts: Vec<(Status, usize)> = Status::ALL
            .iter()
            .filter(|&&s| s != Status::Ok && s != Status::OutsideMask)
            .map(|&s| (s, points.iter().filter(|p| p.status == s).count()))
            .collect();
        counts.sort_by_key(|c| std::cmp::Reverse(c.1));
        let (why, n) = counts[0];
        told.insert(
            0,
            format!(
                "only {valid} of the {measurable} measurable points are valid ({:.0} %); the commonest \
                 reason is '{}' ({n} points, field.json's status counts give them all)",
                100.0 * share,
                why.name()
            ),
        );
        told
    }

    /// The warning of a pre-filter at large strain: a pre-filter on, and the ok points'
    /// deformation left unmatched by the deformed frame's filter (`F_m⁻¹ F`, `F_m = I`
    /// unmatched, [`super::matched_prefilter`]) with a median principal stretch at least
    /// [`LARGE_STRETCH`] from 1: the two frames' filters do not match through the warp there.
    fn large_strain_prefilter(&self) -> Option<String> {
        use super::matched_prefilter::{gradient_of, principal_deviation, relative};
        let sigma = self.frames.prefilter.sigma_px;
        let fm = self
            .frames
            .prefilter_match
            .map_or([1.0, 0.0, 0.0, 1.0], |m| m.gradient);
        let g: Vec<f64> = self
            .field
            .points
            .iter()
            .filter(|p| p.is_ok())
            .map(|p| principal_deviation(relative(fm, gradient_of(&p.warp))))
            .collect();
        if sigma <= 0.0 || g.is_empty() {
            return None;
        }
        let m = crate::stats::median(g);
        (m >= LARGE_STRETCH).then(|| {
            format!(
                "the points' deformation left unmatched by the deformed frame's pre-filter (σ \
                 {sigma} px, matched through the warp to one gradient per frame, the median) has \
                 a median principal stretch {m:.2} from 1: the frames' filters differ there and \
                 add a systematic error (a 60 % stretch without noise, unmatched: E_yy off by \
                 2.5e-3 with σ 0.7 px, 2.7e-4 without pre-filter); give --prefilter 0 \
                 (prefilter = 0), or follow the motion with an incremental reference"
            )
        })
    }
}

/// How far from 1 the median principal stretch (the one further from 1, `√eig(FᵀF)`) may be
/// before a pre-filter is warned about ([`Correlation::warnings`]).
pub(crate) const LARGE_STRETCH: f64 = 0.15;

/// Facts the correlation read off the frames.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FrameFacts {
    /// Noise estimated on the reference frame.
    pub noise_reference: crate::image::noise::NoiseEstimate,
    /// Noise estimated on the deformed frame.
    pub noise_deformed: crate::image::noise::NoiseEstimate,
    /// Texture threshold used ((full scale / px)², given or noise-derived).
    pub min_texture: f64,
    /// Share of the reference's pixels excluded as plain region, saturated or masked.
    pub excluded_share: f64,
    /// The Gaussian pre-filter used, how it was set, and the errors predicted from the
    /// reference frame ([`super::prefilter_choice`]).
    pub prefilter: super::prefilter_choice::PrefilterFacts,
    /// The deformed frame's pre-filter matched through the warp, `None` when it was filtered
    /// as the reference ([`super::matched_prefilter`]).
    pub prefilter_match: Option<super::matched_prefilter::PrefilterMatch>,
    /// What the converged residuals said of the frames' noise, and the factor it put on the
    /// noise variance of the points' σ ([`super::residual_noise`]); `None` at the higher
    /// shape orders or with too few ok points.
    pub residual_noise: Option<super::residual_noise::ResidualNoise>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::correlate;
    use crate::image::Image;
    use crate::synth::{Deformation, SpeckleCase};

    fn pair(deformation: Deformation) -> (Image, Image) {
        SpeckleCase::new(240, 180, deformation).render().unwrap()
    }

    #[test]
    fn warnings_name_what_went_wrong_and_stay_silent_otherwise() {
        let opts = CorrelateOptions::DEFAULT;
        // a small shift: nothing to say
        let (r, d) = pair(Deformation::translation(1.3, -0.7));
        let c = correlate(&r, &d, &opts, None, None).unwrap();
        assert!(c.warnings(&opts).is_empty(), "{:?}", c.warnings(&opts));
        // a 40° rotation is found from the pair's global motion
        let (r, d) = pair(Deformation::rotation(40.0, [0.0, 0.0], [120.0, 90.0]));
        let c = correlate(&r, &d, &opts, None, None).unwrap();
        assert!(c.global_motion.is_some() && c.field.valid_count() > 0);
        assert!(c.warnings(&opts).is_empty(), "{:?}", c.warnings(&opts));
        // frames of two different patterns: no seed matches, every point unreached
        let mut other = SpeckleCase::new(240, 180, Deformation::translation(0.0, 0.0));
        other.speckle.seed += 1;
        let (d, _) = other.render().unwrap();
        let c = correlate(&r, &d, &opts, None, None).unwrap();
        let w = c.warnings(&opts);
        assert_eq!(c.field.valid_count(), 0);
        assert!(
            w.len() == 1 && w[0].contains("no point was measured"),
            "{w:?}"
        );
        // the left 220 of 400 px of the deformed frame blank: fewer than half the points valid
        let (r, mut d) = SpeckleCase::new(400, 300, Deformation::translation(0.5, 0.0))
            .render()
            .unwrap();
        for row in d.data_mut().chunks_exact_mut(400) {
            row[..220].fill(0.5);
        }
        let c = correlate(&r, &d, &opts, None, None).unwrap();
        let w = c.warnings(&opts);
        assert!(w.len() == 1 && w[0].starts_with("only "), "{w:?}");
    }
}
