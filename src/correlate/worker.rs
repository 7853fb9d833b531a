//! The per-point work of a correlation: the shared, read-only context [`Ctx`] of one frame pair
//! and the per-thread [`Worker`] that solves a point (first- or second-order IC-GN, pixel
//! exclusions of both frames, predicted σ factors) or seeds one by FFT cross-correlation.
//!
//! A solved ok point carries `(H⁻¹)_uu` and `(H⁻¹)_vv` (times the share of the gradient energy
//! above the noise) in `sigma_u`, `sigma_v`; the driver scales them by the noise.

use super::exclusion::{mark_deformed, warped_box, EX_SATURATED};
use super::fftcc::FftCc;
use super::icgn::first_order::Stopping;
use super::icgn::second_order::Subset2;
use super::occupancy::Occupancy;
use super::result::SolverStats;
use super::subset::{Reference, Subset};
use super::uncertainty::{self, NoiseModel};
use super::{icgn, CorrelateOptions};
use crate::field::{Grid, Point, Status, Warp};
use crate::image::interp::BSpline;
use crate::image::Image;
use std::time::Instant;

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
    pub(super) occupancy: Option<Occupancy>,
    pub(super) occupancy_def: Option<Occupancy>,
    /// The frames' noise, as the acceptance rules use it.
    pub(super) noise: NoiseModel,
    /// Noise variance of one reference gradient value in the standardised units.
    pub(super) gradient_noise: f64,
    /// The standardised reference and its gradients at the pixels.
    pub(super) refs: Reference<'a>,
    /// The deformed frame's interpolant.
    pub(super) spline: &'a BSpline,
    pub(super) grid: Grid,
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
}

/// Per-thread solver with timing.
pub(super) struct Worker {
    /// The first-order subset (scratch reused between points).
    pub(super) subset: Subset,
    /// The second-order subset, when the options ask for it.
    subset2: Option<Subset2>,
    /// Per-pixel exclusion of the current subset (row-major, `subset²` entries).
    pub(super) excluded: Vec<bool>,
    /// This worker's work: seeds tried, IC-GN runs and their iterations, CPU seconds in FFT
    /// seeding and in IC-GN (`re_solved` stays 0).
    pub(super) work: SolverStats,
}

thread_local! {
    /// This thread's FFT seeder (made on its first seed).
    static SEEDER: std::cell::RefCell<Option<FftCc>> = const { std::cell::RefCell::new(None) };
}

impl Worker {
    /// A worker for the subsets of `ctx`'s options.
    pub(super) fn new(ctx: &Ctx) -> Self {
        let mut subset = Subset::with_isa(ctx.opts.subset / 2, ctx.opts.isa());
        subset.f64_copies = ctx.opts.kernel != crate::image::interp::Kernel::CubicBSpline;
        Worker {
            subset,
            subset2: (ctx.opts.shape_order == 2)
                .then(|| Subset2::with_isa(ctx.opts.subset / 2, ctx.opts.isa())),
            excluded: vec![false; ctx.opts.subset * ctx.opts.subset],
            work: SolverStats::default(),
        }
    }

    /// Solves point k from warp `p0` (the subset passed its pre-check). Pixels excluded in the
    /// reference have weight 0; when the deformed frame has saturated pixels, those the solved
    /// warp puts next to one are excluded too and the point is solved again from its result
    /// (twice at most). An ok point carries `(H⁻¹)_uu` and `(H⁻¹)_vv` in `sigma_u`, `sigma_v`
    /// until [`super::correlate`] scales them by the noise.
    pub(super) fn solve(&mut self, ctx: &Ctx, k: usize, p0: Warp) -> Point {
        let t = Instant::now();
        let (cx, cy) = ctx.grid.position_of(k);
        let (any, saturated) = self.reference_exclusions(ctx, cx, cy);
        let n = self.excluded.len() as f64;
        let pt = if let Some(s2) = self.subset2.as_mut() {
            // the second-order subset has no pixel weights: a subset with an excluded pixel
            // is not solved
            if any {
                Point::invalid(if saturated > 0 {
                    Status::Saturated
                } else {
                    Status::NoTexture
                })
            } else {
                match s2.load(&ctx.refs, cx, cy, ctx.min_texture) {
                    Ok(()) => {
                        let mut pt = icgn::second_order::solve(s2, ctx.spline, p0, &ctx.stop);
                        if pt.is_ok() {
                            let (du, dv) = s2.inverse_diagonal();
                            let (ex, ey) = s2.energy;
                            let noise =
                                (ctx.opts.subset * ctx.opts.subset) as f64 * ctx.gradient_noise;
                            pt.sigma_u = du * uncertainty::signal_share(ex, noise);
                            pt.sigma_v = dv * uncertainty::signal_share(ey, noise);
                        }
                        pt
                    }
                    Err(s) => Point::invalid(s),
                }
            }
        } else {
            let mut saturated = saturated;
            let mut warp = p0;
            let mut rounds = 0;
            loop {
                let excluded = any || rounds > 0;
                let loaded = self.subset.load_weighted(
                    &ctx.refs,
                    cx,
                    cy,
                    ctx.min_texture,
                    excluded.then_some(&self.excluded[..]),
                );
                let mut pt = match loaded {
                    Ok(()) => {
                        let stop = Stopping {
                            min_zncc: ctx
                                .noise
                                .min_zncc(self.subset.count, self.subset.df * self.subset.df),
                            ..ctx.stop
                        };
                        icgn::first_order::solve(&self.subset, ctx.spline, warp, &stop)
                    }
                    Err(s) => Point::invalid(s),
                };
                if pt.is_ok() && rounds < 2 {
                    let meets = ctx
                        .occupancy_def
                        .as_ref()
                        .is_some_and(|o| warped_box(ctx, cx, cy, &pt.warp, o));
                    if let (true, Some(map)) = (meets, ctx.excluded_def) {
                        let before = self.excluded.iter().filter(|&&e| e).count();
                        let added = mark_deformed(&mut self.excluded, map, ctx, cx, cy, &pt.warp);
                        if self.excluded.iter().filter(|&&e| e).count() > before {
                            saturated += added;
                            if saturated as f64 > (1.0 - ctx.opts.min_valid_share) * n {
                                break Point::invalid(Status::Saturated);
                            }
                            warp = pt.warp;
                            rounds += 1;
                            continue;
                        }
                    }
                }
                if pt.is_ok() {
                    let (du, dv) = uncertainty::inverse_diagonal(&self.subset);
                    let (ex, ey) = self.subset.energy;
                    let noise = self.subset.count * ctx.gradient_noise;
                    pt.sigma_u = du * uncertainty::signal_share(ex, noise);
                    pt.sigma_v = dv * uncertainty::signal_share(ey, noise);
                }
                break pt;
            }
        };
        self.work.icgn_cpu_s += t.elapsed().as_secs_f64();
        self.work.solves += 1;
        self.work.iterations += pt.iterations as usize;
        pt
    }

    /// Fills `excluded` with the reference exclusions of the subset at (cx, cy); returns
    /// whether any pixel is excluded and how many of them are saturated.
    pub(super) fn reference_exclusions(
        &mut self,
        ctx: &Ctx,
        cx: usize,
        cy: usize,
    ) -> (bool, usize) {
        let Some(ex) = ctx.excluded else {
            if self.excluded.iter().any(|&e| e) {
                self.excluded.fill(false);
            }
            return (false, 0);
        };
        let h = ctx.opts.subset / 2;
        let (w, side) = (ctx.refs.width, 2 * h + 1);
        let (x, y, hi) = (cx as i64, cy as i64, h as i64);
        if ctx
            .occupancy
            .as_ref()
            .is_some_and(|o| !o.any(x - hi, y - hi, x + hi, y + hi))
        {
            if self.excluded.iter().any(|&e| e) {
                self.excluded.fill(false);
            }
            return (false, 0);
        }
        let (mut any, mut saturated) = (false, 0);
        for j in 0..side {
            let row = &ex[(cy + j - h) * w + cx - h..][..side];
            for (d, &e) in self.excluded[j * side..(j + 1) * side].iter_mut().zip(row) {
                *d = e != 0;
                any |= e != 0;
                saturated += usize::from(e == EX_SATURATED);
            }
        }
        (any, saturated)
    }

    /// FFT seed at point k, then IC-GN.
    pub(super) fn seed(&mut self, ctx: &Ctx, k: usize) -> Option<Point> {
        let t = Instant::now();
        self.work.seeds_tried += 1;
        let shift = SEEDER.with_borrow_mut(|cached| {
            // one seeder per thread, its buffers reused by every tile and frame
            if cached
                .as_ref()
                .is_none_or(|f| f.window() != FftCc::window_for(ctx.seed_window))
            {
                *cached = Some(FftCc::new(ctx.seed_window));
            }
            let fft = cached.as_mut()?;
            Self::seed_shift(ctx, k, fft)
        });
        self.work.guess_cpu_s += t.elapsed().as_secs_f64();
        let s = shift?;
        let pt = self.solve(ctx, k, Warp::translation(s.u as f64, s.v as f64));
        pt.is_ok().then_some(pt)
    }

    /// The FFT seed's integer shift at point k.
    fn seed_shift(ctx: &Ctx, k: usize, fft: &mut FftCc) -> Option<super::fftcc::Shift> {
        let (cx, cy) = ctx.grid.position_of(k);
        // near the border the window is moved inward until it fits: the guess is the
        // displacement a little further in, which IC-GN then refines at the point itself
        let n = fft.window();
        let fit = |c: usize, len: usize| {
            if len >= n {
                c.clamp(n / 2, len - n / 2)
            } else {
                c
            }
        };
        let (wx, wy) = (fit(cx, ctx.refs.width), fit(cy, ctx.refs.height));
        fft.estimate(ctx.reference, ctx.deformed, wx, wy)
    }
}
