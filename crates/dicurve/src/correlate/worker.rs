//! The per-point work of a correlation: the per-thread [`Worker`] that solves a point, reading
//! the shared context of the frame pair ([`super::context::Ctx`]) (IC-GN of any shape order, pixel
//! exclusions of both frames as weights, predicted σ factors) or seeds one by FFT
//! cross-correlation. One solve path serves every order ([`Shape`]): the first order differs
//! only in its noise-derived ZNCC threshold and in growing a subset without excluded pixels
//! whose solve ran away.
//!
//! A solved ok point carries `(H⁻¹)_uu` and `(H⁻¹)_vv` (times the share of the gradient energy
//! above the noise) in `sigma_u`, `sigma_v`; the driver scales them by the noise.

use super::context::Ctx;
use super::exclusion::{mark_deformed, warped_box, EX_SATURATED};
use super::fftcc::FftCc;
use super::global_motion::Similarity;
use super::icgn;
use super::icgn::first_order::Stopping;
use super::icgn::polynomial::SubsetN;
use super::icgn::second_order::Subset2;
use super::result::SolverStats;
use super::subset::{Reference, Subset};
use super::uncertainty;
use crate::field::{Point, Status, Warp};
use crate::image::interp::BSpline;
use std::time::Instant;

/// Per-thread solver with timing.
pub(super) struct Worker {
    /// The subsets of each shape order by growth level, each made when first needed.
    levels: Levels,
    /// Per-pixel exclusion of the current subset (row-major, `side²` entries).
    pub(super) excluded: Vec<bool>,
    /// This worker's work: seeds tried, IC-GN runs and their iterations, CPU seconds in FFT
    /// seeding and in IC-GN (`re_solved` stays 0).
    pub(super) work: SolverStats,
}

thread_local! {
    /// This thread's FFT seeder (made on its first seed).
    static SEEDER: std::cell::RefCell<Option<FftCc>> = const { std::cell::RefCell::new(None) };
}

/// Runs `f` on this thread's FFT seeder for the context's window (made on first use; its
/// buffers are reused by every tile and frame).
fn with_seeder<T>(ctx: &Ctx, f: impl FnOnce(&mut FftCc) -> Option<T>) -> Option<T> {
    SEEDER.with_borrow_mut(|cached| {
        if cached
            .as_ref()
            .is_none_or(|c| c.window() != FftCc::window_for(ctx.seed_window))
        {
            *cached = Some(FftCc::new(ctx.seed_window));
        }
        f(cached.as_mut()?)
    })
}

/// Largest difference (px, in u and in v) between a seed and its confirmation by the larger
/// subset ([`Worker::confirmed`]) or by a neighbour solved from it.
pub(super) const SEED_AGREEMENT: f64 = 0.5;

/// What checking a seed's match found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Confirmation {
    /// A subset about twice as large found the same match.
    Confirmed,
    /// The larger subset could not judge: the seed's neighbours must.
    Undecided,
    /// The larger subset found no match, or another one.
    Refuted,
}

/// Neighbours (of the 4) that must solve from an undecided seed and agree with it.
pub(super) const NEIGHBOURS_TO_CONFIRM: usize = 2;

/// Half-side growth per step (px) of `ctx`'s options.
fn grow(ctx: &Ctx) -> usize {
    ctx.opts.growth_step() / 2
}

/// The next half side above `h`, [`grow`] px larger, when it is at most `h_max` and the
/// subset at (cx, cy) may be solved at that size ([`super::precheck::may_grow_to`]).
fn next_half(ctx: &Ctx, (cx, cy): (usize, usize), h: usize, h_max: usize) -> Option<usize> {
    let g = h + grow(ctx);
    (g <= h_max && super::precheck::may_grow_to(ctx, cx, cy, g)).then_some(g)
}

impl Worker {
    /// A worker for the subsets of `ctx`'s options.
    pub(super) fn new(ctx: &Ctx) -> Self {
        let levels = (ctx.opts.largest_subset() - ctx.opts.subset) / (2 * grow(ctx)) + 1;
        Worker {
            levels: Levels {
                first: (0..levels).map(|_| None).collect(),
                second: (0..levels).map(|_| None).collect(),
                higher: (0..levels).map(|_| None).collect(),
            },
            excluded: Vec::with_capacity(ctx.opts.largest_subset().pow(2)),
            work: SolverStats::default(),
        }
    }

    /// The first-order subset scratch of half side `half` (a growth level of `ctx`), beside the
    /// exclusions [`Worker::reference_exclusions`] last filled (no copy).
    pub(super) fn subset_and_exclusions(
        &mut self,
        ctx: &Ctx,
        half: usize,
    ) -> (&mut Subset, &[bool]) {
        (
            level_of::<Subset>(&mut self.levels, ctx, half),
            &self.excluded,
        )
    }

    /// Solves point k from warp `p0` (the subset passed its pre-check) with the options' shape
    /// order. The subset starts at the pre-check's size and grows by [`grow`] px a side, up to
    /// the largest size that fits ([`super::precheck::largest_half`]) and as long as the grown
    /// subset may be solved ([`super::precheck::may_grow_to`]): while its Gauss–Newton matrix
    /// predicts a σ above `max_sigma` ([`Ctx::precise_enough`]) or its texture fails the load,
    /// when the solve diverges or takes more than half the iteration cap (again from `p0`; at
    /// the higher orders only a subset with excluded pixels, as today's unweighted ones keep
    /// their size), and when the deformed frame's exclusions leave it imprecise (from the warp
    /// solved so far). Every decision depends on the point and its starting warp only, so the
    /// field is the same for any thread count. Pixels excluded in the reference have weight 0,
    /// at every shape order; when the deformed frame has saturated (or plain) pixels, those the
    /// solved warp (all its terms) puts next to one are excluded too and the point is solved
    /// again from its result (twice at most); when the saturated ones leave less than
    /// `min_valid_share` of the subset it is `saturated`. An ok point carries `(H⁻¹)_uu` and
    /// `(H⁻¹)_vv` of its weighted Gauss–Newton matrix (times the signal share) in `sigma_u`,
    /// `sigma_v` until [`super::correlate`] scales them by the noise, and its subset side in
    /// `subset_px`.
    pub(super) fn solve(&mut self, ctx: &Ctx, k: usize, p0: Warp) -> Point {
        self.solve_from(ctx, k, p0, ctx.start_half(k))
    }

    /// [`Worker::solve`] with the subset starting at half side `h` (on the growth lattice).
    fn solve_from(&mut self, ctx: &Ctx, k: usize, p0: Warp, h: usize) -> Point {
        let t = Instant::now();
        let (cx, cy) = ctx.centre(k);
        let h_max = super::precheck::largest_half(ctx, cx, cy);
        let (mut pt, h) = match ctx.opts.shape_order {
            1 => self.solve_shape::<Subset>(ctx, (cx, cy), h, h_max, p0),
            2 => self.solve_shape::<Subset2>(ctx, (cx, cy), h, h_max, p0),
            _ => self.solve_shape::<SubsetN>(ctx, (cx, cy), h, h_max, p0),
        };
        if pt.is_ok() {
            pt.subset_px = (2 * h + 1) as u16;
            if let Some(q) = self.residual_ratio(ctx, (cx, cy), h, &pt) {
                self.work.residuals.push((k, q));
            }
        }
        self.work.icgn_cpu_s += t.elapsed().as_secs_f64();
        self.work.solves += 1;
        self.work.iterations += pt.iterations as usize;
        pt
    }

    /// The ratio of the noise the converged residual of first-order point `pt` (centre
    /// `(cx, cy)`, solved at half side `h`, the subset last loaded there) shows to the
    /// estimated noise ([`super::residual_noise`]); `None` at the higher orders.
    fn residual_ratio(
        &mut self,
        ctx: &Ctx,
        (cx, cy): (usize, usize),
        h: usize,
        pt: &Point,
    ) -> Option<f64> {
        if ctx.opts.shape_order != 1 {
            return None;
        }
        let s = level_of::<Subset>(&mut self.levels, ctx, h);
        let (er, ed) = ctx.residual_split;
        let rho = ctx
            .interpolation
            .at(cx as f64 + pt.warp.u, cy as f64 + pt.warp.v);
        let q = super::residual_noise::ratio(pt.zncc, s.count, s.df, er + ed * rho);
        q.is_finite().then_some(q)
    }

    /// [`Worker::solve`] with the subsets of shape `S`, from half side `h` growing up to
    /// `h_max`; returns the point and the half side it was solved at.
    fn solve_shape<S: Shape>(
        &mut self,
        ctx: &Ctx,
        (cx, cy): (usize, usize),
        mut h: usize,
        h_max: usize,
        p0: Warp,
    ) -> (Point, usize) {
        let n0 = (ctx.opts.subset * ctx.opts.subset) as f64;
        let mut warp = p0;
        let mut rounds = 0;
        let (mut any, mut saturated) = self.reference_exclusions(ctx, cx, cy, h);
        let pt = loop {
            let n = self.excluded.len() as f64;
            let excluded = any || rounds > 0;
            let subset = level_of::<S>(&mut self.levels, ctx, h);
            let loaded = subset.load_weighted(
                &ctx.refs,
                cx,
                cy,
                ctx.min_texture * n0 / n,
                excluded.then_some(&self.excluded[..]),
            );
            // the next larger subset, if it fits
            let grown = || next_half(ctx, (cx, cy), h, h_max);
            let (mut pt, params) = match loaded {
                Ok(()) => {
                    let (du, dv) = subset.inverse_diagonal();
                    let (ex, ey) = subset.energy();
                    let noise = subset.count() * ctx.gradient_noise;
                    let du = du * uncertainty::signal_share(ex, noise);
                    let dv = dv * uncertainty::signal_share(ey, noise);
                    // judged in the deformed frame, through the warp it starts from
                    let (su, sv) = uncertainty::through_warp(&warp, du, dv);
                    let imprecise = rounds == 0 && !ctx.precise_enough(su, sv);
                    if let Some(g) = imprecise.then(grown).flatten() {
                        h = g;
                        (any, saturated) = self.reference_exclusions(ctx, cx, cy, h);
                        continue;
                    }
                    let stop = subset.stopping(ctx);
                    let (mut pt, params) = subset.solve(ctx.spline, warp, &stop);
                    // a converged residual beyond what the noise leaves (model mismatch)
                    // widens σ (`uncertainty`, residual-aware σ)
                    let widen = match subset.expected_residual(ctx) {
                        Some(e) if pt.is_ok() => {
                            uncertainty::residual_factor(pt.zncc, e, subset.count())
                        }
                        _ => 1.0,
                    };
                    let (su, sv) = uncertainty::through_warp(&pt.warp, du, dv);
                    (pt.sigma_u, pt.sigma_v) = (su * widen, sv * widen);
                    (pt, Some(params))
                }
                // too little texture, before solving or once the deformed frame's
                // exclusions are added: a larger subset (from the warp solved so far)
                Err(Status::NoTexture) => match grown() {
                    Some(g) => {
                        h = g;
                        (any, saturated) = self.reference_exclusions(ctx, cx, cy, h);
                        rounds = 0;
                        continue;
                    }
                    None => (Point::invalid(Status::NoTexture), None),
                },
                Err(s) => (Point::invalid(s), None),
            };
            if let (true, Some(p)) = (pt.is_ok() && rounds < 2, params) {
                let subset = &*subset;
                let pos = |dx, dy| subset.position(&p, (cx as f64, cy as f64), dx, dy);
                let meets = ctx
                    .occupancy_def
                    .as_ref()
                    .is_some_and(|o| warped_box(h, S::AFFINE, pos, o));
                if let (true, Some(map)) = (meets, ctx.excluded_def) {
                    let before = self.excluded.iter().filter(|&&e| e).count();
                    let added = mark_deformed(&mut self.excluded, map, ctx, h, pos);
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
            // a solve that ran away or crawled (more than half the iteration cap: a flat valley
            // of the ZNSSD, the subset's texture barely fixes the warp), at the first order or
            // on a subset with excluded pixels: a larger subset, from the starting warp
            let slow = pt.iterations > ctx.opts.max_iterations / 2;
            let ran_away =
                (S::REGROWS || excluded) && (pt.status == Status::Diverged || (pt.is_ok() && slow));
            if let Some(g) = ran_away.then(grown).flatten() {
                h = g;
                (any, saturated) = self.reference_exclusions(ctx, cx, cy, h);
                (warp, rounds) = (p0, 0);
                continue;
            }
            // a residual beyond the noise's left the point less precise than `max_sigma`:
            // a larger subset, from the starting warp
            let mismatched =
                pt.is_ok() && rounds == 0 && !ctx.precise_enough(pt.sigma_u, pt.sigma_v);
            if let Some(g) = mismatched.then(grown).flatten() {
                h = g;
                (any, saturated) = self.reference_exclusions(ctx, cx, cy, h);
                (warp, rounds) = (p0, 0);
                continue;
            }
            // the deformed frame's exclusions left too few pixels: a larger subset, from
            // this solution
            let thinned = pt.is_ok() && rounds > 0 && !ctx.precise_enough(pt.sigma_u, pt.sigma_v);
            if let Some(g) = thinned.then(grown).flatten() {
                h = g;
                (any, saturated) = self.reference_exclusions(ctx, cx, cy, h);
                (warp, rounds) = (pt.warp, 0);
                continue;
            }
            if !pt.is_ok() {
                (pt.sigma_u, pt.sigma_v) = (f64::NAN, f64::NAN);
            }
            break pt;
        };
        (pt, h)
    }

    /// Fills `excluded` with the reference exclusions of the subset of half side `h` at
    /// (cx, cy); returns whether any pixel is excluded and how many of them are saturated.
    pub(super) fn reference_exclusions(
        &mut self,
        ctx: &Ctx,
        cx: usize,
        cy: usize,
        h: usize,
    ) -> (bool, usize) {
        let (w, side) = (ctx.refs.width, 2 * h + 1);
        if self.excluded.len() != side * side {
            self.excluded.clear();
            self.excluded.resize(side * side, false);
        }
        let Some(ex) = ctx.excluded else {
            if self.excluded.iter().any(|&e| e) {
                self.excluded.fill(false);
            }
            return (false, 0);
        };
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

    /// FFT seed at point k, then IC-GN: around the point itself, or, once the pair's global
    /// motion is known, around the position it predicts with the reference window warped by it
    /// (the seed's warp then carries its gradient).
    pub(super) fn seed(&mut self, ctx: &Ctx, k: usize) -> Option<(Point, Confirmation)> {
        if let Some(g) = ctx.global {
            return self.seed_global(ctx, k, &g);
        }
        let t = Instant::now();
        self.work.seeds_tried += 1;
        let shift = with_seeder(ctx, |fft| Self::seed_shift(ctx, k, fft));
        self.work.guess_cpu_s += t.elapsed().as_secs_f64();
        let s = shift?;
        let pt = self.solve(ctx, k, Warp::translation(s.u as f64, s.v as f64));
        self.confirm(ctx, k, pt)
    }

    /// The seed `pt` of point k with its confirmation, `None` when it failed or was refuted.
    fn confirm(&mut self, ctx: &Ctx, k: usize, pt: Point) -> Option<(Point, Confirmation)> {
        if !pt.is_ok() {
            return None;
        }
        match self.confirmed(ctx, k, &pt) {
            Confirmation::Refuted => None,
            c => Some((pt, c)),
        }
    }

    /// Whether the seed `pt` of point k is confirmed by a subset about twice as large (the
    /// largest growth step up to twice the starting half side that fits), solved from the
    /// seed's warp: it must be accepted by the same noise-aware rules as any point and land
    /// within [`SEED_AGREEMENT`] px of the seed. A spurious match of a small subset (a wrong
    /// peak that IC-GN polished to a high ZNCC) does not survive the larger one (it diverges
    /// or correlates too little). When the larger subset cannot judge (no room to grow, or it
    /// leaves the deformed frame or meets saturated or texture-less pixels), the seed's
    /// neighbours must ([`Confirmation::Undecided`], `propagate.rs`).
    fn confirmed(&mut self, ctx: &Ctx, k: usize, pt: &Point) -> Confirmation {
        let (cx, cy) = ctx.centre(k);
        let h0 = ctx.start_half(k);
        let h_max = super::precheck::largest_half(ctx, cx, cy).min(2 * h0);
        let g = grow(ctx);
        let h = h0 + (h_max.saturating_sub(h0) / g) * g;
        if h == h0 {
            return Confirmation::Undecided;
        }
        let big = self.solve_from(ctx, k, pt.warp, h);
        match big.status {
            Status::Ok
                if (big.warp.u - pt.warp.u).abs() <= SEED_AGREEMENT
                    && (big.warp.v - pt.warp.v).abs() <= SEED_AGREEMENT =>
            {
                Confirmation::Confirmed
            }
            Status::LeavesImage | Status::Saturated | Status::NoTexture | Status::OutsideMask => {
                Confirmation::Undecided
            }
            _ => Confirmation::Refuted,
        }
    }

    /// The seed of point k from the global motion `g`.
    fn seed_global(
        &mut self,
        ctx: &Ctx,
        k: usize,
        g: &Similarity,
    ) -> Option<(Point, Confirmation)> {
        let t = Instant::now();
        self.work.seeds_tried += 1;
        let (cx, cy) = ctx.centre(k);
        let (cx, cy) = (cx as f64, cy as f64);
        let at = g.map(cx, cy);
        let m = g.matrix();
        // a point the motion takes out of the frame is not seeded
        let inside = at.0 >= 0.0
            && at.1 >= 0.0
            && at.0 <= (ctx.refs.width - 1) as f64
            && at.1 <= (ctx.refs.height - 1) as f64;
        let found = inside
            .then(|| {
                with_seeder(ctx, |fft| {
                    fft.estimate_warped(ctx.reference, ctx.deformed, (cx, cy), m, at)
                })
            })
            .flatten();
        self.work.guess_cpu_s += t.elapsed().as_secs_f64();
        let (u, v, _) = found?;
        let p0 = Warp {
            u,
            ux: m[0][0] - 1.0,
            uy: m[0][1],
            v,
            vx: m[1][0],
            vy: m[1][1] - 1.0,
        };
        let pt = self.solve(ctx, k, p0);
        self.confirm(ctx, k, pt)
    }

    /// The FFT seed's integer shift at point k.
    fn seed_shift(ctx: &Ctx, k: usize, fft: &mut FftCc) -> Option<super::fftcc::Shift> {
        let (cx, cy) = ctx.centre(k);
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

/// The subsets of each shape order by growth level (level `i`: half side `subset/2 + g·i`, g
/// the half-side growth [`grow`]).
struct Levels {
    first: Vec<Option<Subset>>,
    second: Vec<Option<Subset2>>,
    higher: Vec<Option<SubsetN>>,
}

/// The subset of shape `S` and half side `half` (a growth level of `ctx`), made when first
/// needed and reused between points.
fn level_of<'l, S: Shape>(levels: &'l mut Levels, ctx: &Ctx, half: usize) -> &'l mut S {
    let level = (half - ctx.opts.subset / 2) / grow(ctx);
    S::levels(levels)[level].get_or_insert_with(|| S::make(ctx, half))
}

/// A weighted subset of one shape order as the solve path uses it: the first-order [`Subset`],
/// the second-order [`Subset2`] and the higher-order [`SubsetN`].
trait Shape: Sized {
    /// The solved shape parameters (the warp of every subset pixel).
    type Params: Copy;
    /// Whether the warp is affine (its extremes over the square at the corners).
    const AFFINE: bool;
    /// Whether a solve that diverges or crawls is tried again on a larger subset even when no
    /// pixel of it is excluded (one with excluded pixels always is).
    const REGROWS: bool;
    fn levels(l: &mut Levels) -> &mut Vec<Option<Self>>;
    fn make(ctx: &Ctx, half: usize) -> Self;
    fn load_weighted(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
        excluded: Option<&[bool]>,
    ) -> super::subset::Loaded;
    /// `((H⁻¹)_uu, (H⁻¹)_vv)` of the loaded (weighted) Gauss–Newton matrix.
    fn inverse_diagonal(&self) -> (f64, f64);
    /// `Σ f_x²` and `Σ f_y²` over the pixels of weight 1.
    fn energy(&self) -> (f64, f64);
    /// The pixels of weight 1.
    fn count(&self) -> f64;
    /// The stopping rules of a solve: the first order's ZNCC threshold comes from the noise
    /// and the subset; the higher orders keep the context's.
    fn stopping(&self, ctx: &Ctx) -> Stopping;
    /// The ZNSSD a correct match of this loaded subset leaves at the judged noise
    /// ([`Ctx::judged_noise`]), for the residual-aware σ; `None` at the higher orders (their
    /// acceptance is not noise-derived either, and their σ is not widened).
    fn expected_residual(&self, ctx: &Ctx) -> Option<f64>;
    fn solve(&self, g: &BSpline, p0: Warp, stop: &Stopping) -> (Point, Self::Params);
    /// The position of subset offset `(dx, dy)` of the subset centred at `c` under `p`.
    fn position(&self, p: &Self::Params, c: (f64, f64), dx: f64, dy: f64) -> (f64, f64);
}

impl Shape for Subset {
    type Params = Warp;
    const AFFINE: bool = true;
    const REGROWS: bool = true;
    fn levels(l: &mut Levels) -> &mut Vec<Option<Self>> {
        &mut l.first
    }
    fn make(ctx: &Ctx, half: usize) -> Self {
        let mut s = Subset::with_isa(half, ctx.opts.isa());
        s.f64_copies = ctx.opts.kernel != crate::image::interp::Kernel::CubicBSpline;
        s
    }
    fn load_weighted(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
        excluded: Option<&[bool]>,
    ) -> super::subset::Loaded {
        Subset::load_weighted(self, r, cx, cy, min_texture, excluded)
    }
    fn inverse_diagonal(&self) -> (f64, f64) {
        uncertainty::inverse_diagonal(self)
    }
    fn energy(&self) -> (f64, f64) {
        self.energy
    }
    fn count(&self) -> f64 {
        self.count
    }
    fn stopping(&self, ctx: &Ctx) -> Stopping {
        Stopping {
            min_zncc: ctx.noise.min_zncc(self.count, self.df * self.df),
            ..ctx.stop
        }
    }
    fn expected_residual(&self, ctx: &Ctx) -> Option<f64> {
        let judged = uncertainty::NoiseModel {
            white: ctx.judged_noise(),
            ..ctx.noise
        };
        Some(judged.expected_residual(self.count, self.df * self.df))
    }
    fn solve(&self, g: &BSpline, p0: Warp, stop: &Stopping) -> (Point, Warp) {
        let pt = icgn::first_order::solve(self, g, p0, stop);
        (pt, pt.warp)
    }
    fn position(&self, p: &Warp, (cx, cy): (f64, f64), dx: f64, dy: f64) -> (f64, f64) {
        (
            cx + p.u + (1.0 + p.ux) * dx + p.uy * dy,
            cy + p.v + p.vx * dx + (1.0 + p.vy) * dy,
        )
    }
}

impl Shape for Subset2 {
    type Params = [f64; 12];
    const AFFINE: bool = false;
    const REGROWS: bool = false;
    fn levels(l: &mut Levels) -> &mut Vec<Option<Self>> {
        &mut l.second
    }
    fn make(ctx: &Ctx, half: usize) -> Self {
        let mut s = Subset2::with_isa(half, ctx.opts.isa());
        s.f64_copies = ctx.opts.kernel != crate::image::interp::Kernel::CubicBSpline;
        s
    }
    fn load_weighted(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
        excluded: Option<&[bool]>,
    ) -> super::subset::Loaded {
        Subset2::load_weighted(self, r, cx, cy, min_texture, excluded)
    }
    fn inverse_diagonal(&self) -> (f64, f64) {
        Subset2::inverse_diagonal(self)
    }
    fn energy(&self) -> (f64, f64) {
        self.energy
    }
    fn count(&self) -> f64 {
        self.count
    }
    fn stopping(&self, ctx: &Ctx) -> Stopping {
        ctx.stop
    }
    fn expected_residual(&self, _ctx: &Ctx) -> Option<f64> {
        None
    }
    fn solve(&self, g: &BSpline, p0: Warp, stop: &Stopping) -> (Point, [f64; 12]) {
        icgn::second_order::solve_with_params(self, g, p0, stop)
    }
    fn position(&self, p: &[f64; 12], c: (f64, f64), dx: f64, dy: f64) -> (f64, f64) {
        icgn::second_order::position(p, c, dx, dy)
    }
}

impl Shape for SubsetN {
    type Params = [f64; icgn::polynomial::P];
    const AFFINE: bool = false;
    const REGROWS: bool = false;
    fn levels(l: &mut Levels) -> &mut Vec<Option<Self>> {
        &mut l.higher
    }
    fn make(ctx: &Ctx, half: usize) -> Self {
        SubsetN::with_isa(half, ctx.opts.shape_order, ctx.opts.isa())
    }
    fn load_weighted(
        &mut self,
        r: &Reference,
        cx: usize,
        cy: usize,
        min_texture: f64,
        excluded: Option<&[bool]>,
    ) -> super::subset::Loaded {
        SubsetN::load_weighted(self, r, cx, cy, min_texture, excluded)
    }
    fn inverse_diagonal(&self) -> (f64, f64) {
        SubsetN::inverse_diagonal(self)
    }
    fn energy(&self) -> (f64, f64) {
        self.energy
    }
    fn count(&self) -> f64 {
        self.count
    }
    fn stopping(&self, ctx: &Ctx) -> Stopping {
        ctx.stop
    }
    fn expected_residual(&self, _ctx: &Ctx) -> Option<f64> {
        None
    }
    fn solve(&self, g: &BSpline, p0: Warp, stop: &Stopping) -> (Point, Self::Params) {
        self.solve_with_params(g, p0, stop)
    }
    fn position(&self, p: &Self::Params, _c: (f64, f64), dx: f64, dy: f64) -> (f64, f64) {
        SubsetN::position(self, p, (dx, dy))
    }
}
