//! What a correlation returns: the field ([`Correlation`]), the facts read off the frames
//! ([`FrameFacts`]), wall-clock and CPU [`Timings`] and the solver's work ([`SolverStats`]).
//!
//! Times are in seconds (wall clock unless named CPU, which sums over threads); the noise is in
//! fractions of full scale, the texture threshold in (full scale / px)².

use crate::field::Field;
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
}

impl SolverStats {
    /// Adds another count's solver work (not its `re_solved`).
    pub(super) fn merge(&mut self, o: &SolverStats) {
        self.seeds_tried += o.seeds_tried;
        self.solves += o.solves;
        self.iterations += o.iterations;
        self.guess_cpu_s += o.guess_cpu_s;
        self.icgn_cpu_s += o.icgn_cpu_s;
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
}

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
}
