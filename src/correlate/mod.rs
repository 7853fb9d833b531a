//! Subset DIC: displacement fields from a reference and a deformed frame.
//!
//! Pipeline per frame pair:
//! 1. B-spline prefilter of both frames ([`crate::image::interp`]); reference gradients at pixels.
//! 2. The grid of points (step, ROI, mask) and, before any solving, each point's texture and
//!    saturation check ([`subset`]).
//! 3. Reliability-guided IC-GN ([`icgn`]) in fixed tiles of grid points, solved in parallel:
//!    in each tile a seed gets its integer guess from FFT cross-correlation ([`fftcc`]) (or
//!    every point from a supplied initial field), then the best-correlated solved point hands
//!    its warp, extrapolated, to its unsolved 4-neighbours (Pan 2009).
//! 4. A global fill of points no tile reached, then a consistency pass: a point whose
//!    displacement disagrees with what its neighbours predict (or that failed next to solved
//!    neighbours) is re-solved from the neighbours' prediction and kept only if it then agrees.
//! 5. Deformed-subset saturation check.
//!
//! Tiles, seeds and passes are fixed by the grid alone, so the field is identical for any
//! thread count.

pub mod fftcc;
pub mod icgn;
pub mod occupancy;
pub mod plain;
pub mod simd;
pub mod subset;
pub mod uncertainty;

use crate::error::{Error, Result};
use crate::field::{Field, Grid, Point, Status, Warp};
use crate::image::interp::{BSpline, Kernel};
use crate::image::Image;
use fftcc::FftCc;
use icgn::first_order::Stopping;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BinaryHeap;
use std::time::Instant;
use subset::{Reference, Subset};
use uncertainty::NoiseModel;

/// A rectangle of the reference frame, `x0 <= x < x1`, `y0 <= y < y1` (px).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Roi {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

/// Which pixels of the reference frame may be measured (`true` = inside).
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    pub width: usize,
    pub height: usize,
    pub inside: Vec<bool>,
}

impl Mask {
    /// Pixels brighter than half scale are inside.
    pub fn from_image(img: &Image) -> Mask {
        Mask {
            width: img.width(),
            height: img.height(),
            inside: img.data().iter().map(|&v| v > 0.5).collect(),
        }
    }
}

/// Correlation settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CorrelateOptions {
    /// Subset side (px, odd, 7..=61).
    pub subset: usize,
    /// Grid step (px).
    pub step: usize,
    pub roi: Option<Roi>,
    pub kernel: Kernel,
    /// Convergence: largest displacement of the subset edge by the last update (px).
    pub tolerance: f64,
    pub max_iterations: u32,
    /// Points with a lower ZNCC are reported as low-correlation; `None` (the default) judges
    /// each match against the residual the frames' noise predicts ([`uncertainty`]).
    pub min_zncc: Option<f64>,
    /// Share of a subset's pixels that must remain when saturated pixels (either frame) are
    /// left out; below it the point is `saturated`.
    pub min_valid_share: f64,
    /// Largest predicted σ of u or v (px) of an ok point; a point measured less precisely is
    /// `no-texture` (judged at no less than [`ACCEPTANCE_NOISE`]). The noise-derived texture
    /// threshold uses it too ([`texture_threshold`]).
    pub max_sigma: f64,
    /// Mean squared gradient (full scale²/px²) a subset needs in both x and y; `None` (the
    /// default) derives it from the frames' noise ([`texture_threshold`]).
    pub min_texture: Option<f64>,
    /// Largest disagreement (px) with the neighbours' prediction before a point is re-solved.
    pub max_mismatch: f64,
    /// FFT window for seeds (px, power of two); finds shifts up to a quarter of it.
    pub seed_window: usize,
    /// Tile side in grid points.
    pub tile: usize,
    /// Gaussian pre-filter σ (px) applied to both frames before interpolation; 0 = off.
    pub prefilter_sigma: f64,
    /// Shape function order: 1 (affine subsets, the vector path) or 2 (adds the second
    /// derivatives of the displacement, [`icgn::second_order`]).
    pub shape_order: u8,
}

impl Default for CorrelateOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl CorrelateOptions {
    /// The defaults: the one place every caller (the library, `capture.toml`, the command
    /// line, the sweep) takes them from.
    pub const DEFAULT: CorrelateOptions = CorrelateOptions {
        subset: 15,
        step: 7,
        roi: None,
        kernel: Kernel::CubicBSpline,
        tolerance: 1e-3,
        max_iterations: 30,
        min_zncc: None,
        min_valid_share: 0.75,
        max_sigma: 0.1,
        min_texture: None,
        max_mismatch: 0.25,
        seed_window: 128,
        tile: 32,
        prefilter_sigma: 0.7,
        shape_order: 1,
    };

    pub fn validate(&self) -> Result<()> {
        if !(1..=2).contains(&self.shape_order) {
            return Err(Error::setting(
                "shape_order",
                format!("shape function order {}: expected 1 or 2", self.shape_order),
            ));
        }
        if self.subset.is_multiple_of(2) || !(7..=61).contains(&self.subset) {
            return Err(Error::setting(
                "subset",
                format!("subset {}: must be odd, 7..61 px", self.subset),
            ));
        }
        if self.step == 0 || self.step > 1000 {
            return Err(Error::setting(
                "step",
                format!("step {}: must be 1..1000 px", self.step),
            ));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::setting(
                "tolerance",
                format!("tolerance {}: must be in (0, 1) px", self.tolerance),
            ));
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return Err(Error::setting(
                "max_iterations",
                "max iterations must be 1..1000",
            ));
        }
        if self.min_zncc.is_some_and(|z| !(-1.0..=1.0).contains(&z)) {
            return Err(Error::setting("min_zncc", "min ZNCC must be in [-1, 1]"));
        }
        if !(self.max_sigma > 0.0 && self.max_sigma.is_finite()) {
            return Err(Error::setting(
                "max_sigma",
                format!(
                    "max sigma {}: expected a positive number of px",
                    self.max_sigma
                ),
            ));
        }
        if !(self.min_valid_share > 0.0 && self.min_valid_share <= 1.0) {
            return Err(Error::setting(
                "min_valid_share",
                format!(
                    "min valid share {}: expected a share in (0, 1]",
                    self.min_valid_share
                ),
            ));
        }
        if let Some(t) = self.min_texture.filter(|t| !(*t >= 0.0 && t.is_finite())) {
            return Err(Error::setting(
                "min_texture",
                format!("min texture {t}: expected a finite number >= 0 ((full scale/px)²)"),
            ));
        }
        if !(self.max_mismatch > 0.0) {
            return Err(Error::setting(
                "max_mismatch",
                "mismatch tolerance must be > 0",
            ));
        }
        if !(16..=1024).contains(&self.seed_window) || !self.seed_window.is_power_of_two() {
            return Err(Error::setting(
                "seed_window",
                "seed window must be a power of two, 16..1024",
            ));
        }
        if !(0.0..=5.0).contains(&self.prefilter_sigma) {
            return Err(Error::setting(
                "prefilter_sigma",
                "pre-filter sigma must be 0..5 px",
            ));
        }
        if self.tile == 0 {
            return Err(Error::setting("tile", "tile must be >= 1"));
        }
        Ok(())
    }
}

/// Wall-clock seconds per stage, and CPU seconds inside the solver split by kind.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    pub prefilter_s: f64,
    /// Everything after the pre-filter: the next four parts and the bookkeeping between them.
    pub solve_s: f64,
    /// Wall seconds of the solve's parts: pre-checks, seeded propagation over the tiles (and
    /// the global fill), consistency passes, final saturation and quadrant checks.
    pub precheck_s: f64,
    pub propagate_s: f64,
    pub consistency_s: f64,
    pub final_checks_s: f64,
    pub total_s: f64,
    /// CPU seconds (summed over threads) in FFT seeding and in IC-GN.
    pub guess_cpu_s: f64,
    pub icgn_cpu_s: f64,
}

/// Counters of the solver's work.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SolverStats {
    /// FFT seeds tried.
    pub seeds_tried: usize,
    /// IC-GN runs (including retries and re-solves) and their total iterations.
    pub solves: usize,
    pub iterations: usize,
    /// Points changed by the consistency passes.
    pub re_solved: usize,
    pub guess_cpu_s: f64,
    pub icgn_cpu_s: f64,
}

impl SolverStats {
    fn add(&mut self, w: &Worker) {
        self.seeds_tried += w.seeds;
        self.solves += w.solves;
        self.iterations += w.iterations;
        self.guess_cpu_s += w.guess_s;
        self.icgn_cpu_s += w.icgn_s;
    }
    fn merge(&mut self, o: &SolverStats) {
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
    pub field: Field,
    pub timings: Timings,
    pub stats: SolverStats,
    /// What the frames themselves told: their noise, and the texture threshold in force.
    pub frames: FrameFacts,
}

/// Facts the correlation read off the frames.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FrameFacts {
    pub noise_reference: crate::image::noise::NoiseEstimate,
    pub noise_deformed: crate::image::noise::NoiseEstimate,
    /// Texture threshold used ((full scale / px)², given or noise-derived).
    pub min_texture: f64,
    /// Share of the reference's pixels excluded as plain region, saturated or masked.
    pub excluded_share: f64,
}

/// Distance (px) a reference subset keeps from the image edge.
pub const BORDER: usize = 2;

/// The grid of points whose subsets fit inside the image (BORDER px from its edge) and the ROI.
pub fn make_grid(width: usize, height: usize, opts: &CorrelateOptions) -> Result<Grid> {
    let half = opts.subset / 2;
    let roi = opts.roi.unwrap_or(Roi {
        x0: 0,
        y0: 0,
        x1: width,
        y1: height,
    });
    if roi.x0 >= roi.x1 || roi.y0 >= roi.y1 || roi.x1 > width || roi.y1 > height {
        return Err(Error::param(format!(
            "ROI {},{},{},{} is empty or outside the {width} x {height} image",
            roi.x0, roi.y0, roi.x1, roi.y1
        )));
    }
    // subsets keep BORDER px from the image edge: the outermost pixel's interpolant depends on
    // the boundary rule, and one more pixel leaves room for updates at the noise level
    let b = half + BORDER;
    let lo_x = roi.x0.max(b);
    let lo_y = roi.y0.max(b);
    let hi_x = (roi.x1 - 1).min(width.saturating_sub(b + 1));
    let hi_y = (roi.y1 - 1).min(height.saturating_sub(b + 1));
    if width < opts.subset + 2 * BORDER
        || height < opts.subset + 2 * BORDER
        || hi_x < lo_x
        || hi_y < lo_y
    {
        return Err(Error::param(format!(
            "no {0} x {0} subset fits in the {width} x {height} image and ROI",
            opts.subset
        )));
    }
    Ok(Grid {
        x0: lo_x,
        y0: lo_y,
        step: opts.step,
        nx: (hi_x - lo_x) / opts.step + 1,
        ny: (hi_y - lo_y) / opts.step + 1,
    })
}

/// Everything the per-point work reads.
struct Ctx<'a> {
    /// The frames as correlated (pre-filtered when asked).
    reference: &'a Image,
    deformed: &'a Image,
    /// Why a reference pixel has weight 0 ([`EX_SATURATED`], [`EX_MASK`], [`EX_PLAIN`]; 0: it
    /// has weight 1); `None` when every pixel has weight 1.
    excluded: Option<Vec<u8>>,
    /// The deformed frame's exclusions ([`deformed_map`]); `None` when it has none.
    excluded_def: Option<Vec<u8>>,
    /// Summed-area tables of the two maps (which subsets meet an excluded pixel at all).
    occupancy: Option<occupancy::Occupancy>,
    occupancy_def: Option<occupancy::Occupancy>,
    noise: NoiseModel,
    /// Noise variance of one reference gradient value in the standardised units.
    gradient_noise: f64,
    refs: Reference<'a>,
    spline: &'a BSpline,
    grid: Grid,
    opts: &'a CorrelateOptions,
    stop: Stopping,
    /// FFT seed window: the option, shrunk to fit the frame (largest power of two <= its
    /// smaller side, at least 16).
    seed_window: usize,
    /// The texture threshold in the units of the standardised reference ([`standardise`]):
    /// `min_texture / s²` for the reference's standard deviation `s`.
    min_texture: f64,
}

/// Reasons for a reference pixel's weight 0.
const EX_SATURATED: u8 = 1;
const EX_MASK: u8 = 2;
const EX_PLAIN: u8 = 3;
const EX_NEAR_SATURATED: u8 = 4;

/// Per-thread solver with timing.
struct Worker {
    subset: Subset,
    /// The second-order subset, when the options ask for it.
    subset2: Option<icgn::second_order::Subset2>,
    /// Per-pixel exclusion of the current subset (row-major, `subset²` entries).
    excluded: Vec<bool>,
    fft: Option<FftCc>,
    guess_s: f64,
    icgn_s: f64,
    seeds: usize,
    solves: usize,
    iterations: usize,
}

impl Worker {
    fn new(ctx: &Ctx) -> Self {
        Worker {
            subset: Subset::new(ctx.opts.subset / 2),
            subset2: (ctx.opts.shape_order == 2)
                .then(|| icgn::second_order::Subset2::new(ctx.opts.subset / 2)),
            excluded: vec![false; ctx.opts.subset * ctx.opts.subset],
            fft: None,
            guess_s: 0.0,
            icgn_s: 0.0,
            seeds: 0,
            solves: 0,
            iterations: 0,
        }
    }

    /// Solves point k from warp `p0` (the subset passed its pre-check). Pixels excluded in the
    /// reference have weight 0; when the deformed frame has saturated pixels, those the solved
    /// warp puts next to one are excluded too and the point is solved again from its result
    /// (twice at most). An ok point carries `(H⁻¹)_uu` and `(H⁻¹)_vv` in `sigma_u`, `sigma_v`
    /// until [`correlate`] scales them by the noise.
    fn solve(&mut self, ctx: &Ctx, k: usize, p0: Warp) -> Point {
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
                    if let (true, Some(map)) = (meets, ctx.excluded_def.as_deref()) {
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
        self.icgn_s += t.elapsed().as_secs_f64();
        self.solves += 1;
        self.iterations += pt.iterations as usize;
        pt
    }

    /// Fills `excluded` with the reference exclusions of the subset at (cx, cy); returns
    /// whether any pixel is excluded and how many of them are saturated.
    fn reference_exclusions(&mut self, ctx: &Ctx, cx: usize, cy: usize) -> (bool, usize) {
        let Some(ex) = ctx.excluded.as_deref() else {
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
    fn seed(&mut self, ctx: &Ctx, k: usize) -> Option<Point> {
        let t = Instant::now();
        self.seeds += 1;
        let fft = self.fft.get_or_insert_with(|| FftCc::new(ctx.seed_window));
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
        let shift = fft.estimate(ctx.reference, ctx.deformed, wx, wy);
        self.guess_s += t.elapsed().as_secs_f64();
        let s = shift?;
        let pt = self.solve(ctx, k, Warp::translation(s.u as f64, s.v as f64));
        pt.is_ok().then_some(pt)
    }
}

/// Pre-check of point k before solving: the centre inside the mask; saturated reference pixels
/// at most `1 − min_valid_share` of the subset (else `saturated`); at least
/// [`MIN_USABLE_SHARE`] of the subset usable once saturated, masked and plain-region pixels
/// ([`plain`]) are left out (else the status of the largest cause); texture of the usable
/// pixels (`min(Σ f_x², Σ f_y²)/N` with `N` the whole square's pixel count
/// above the threshold and the gradient matrix's eigenvalue ratio above [`MIN_ISOTROPY`]: plain
/// or one-directional subsets fail). On success it tells whether the subset's texture is uneven
/// across its quadrants (one holds less than [`QUADRANT_RATIO`] of another's gradient energy),
/// which earns a quadrant check after solving.
fn precheck(ctx: &Ctx, mask: Option<&Mask>, k: usize) -> std::result::Result<bool, Status> {
    let (cx, cy) = ctx.grid.position_of(k);
    if let Some(m) = mask {
        if !m.inside[cy * m.width + cx] {
            return Err(Status::OutsideMask);
        }
    }
    let h = ctx.opts.subset / 2;
    let w = ctx.refs.width;
    let side = 2 * h + 1;
    let total = (side * side) as f64;
    let (mut ex, mut ey, mut exy) = (0.0f64, 0.0f64, 0.0f64);
    let mut quad = [0.0f64; 4];
    // excluded pixels by cause: saturated, mask, plain
    let mut causes = [0usize; 4];
    // weight of one row's pixels (written before it is read: no clearing per row)
    let mut wt = [1.0f64; 61];
    for y in cy - h..=cy + h {
        let o = y * w + cx - h;
        if let Some(ex) = ctx.excluded.as_deref() {
            for (d, &e) in wt.iter_mut().zip(&ex[o..o + side]) {
                *d = f64::from(u8::from(e == 0));
                if e != 0 {
                    causes[usize::from(e - 1)] += 1;
                }
            }
        }
        let (fx, fy) = (&ctx.refs.fx[o..o + side], &ctx.refs.fy[o..o + side]);
        let (mut rx, mut ry, mut rxy) = (0.0f64, 0.0f64, 0.0f64);
        let (mut left, mut right) = (0.0f64, 0.0f64);
        for (i, ((&a, &b), &q)) in fx.iter().zip(fy).zip(&wt[..side]).enumerate() {
            let (a, b) = (f64::from(a) * q, f64::from(b) * q);
            rx += a * a;
            ry += b * b;
            rxy += a * b;
            let e = a * a + b * b;
            if i < h {
                left += e;
            } else if i > h {
                right += e;
            }
        }
        ex += rx;
        ey += ry;
        exy += rxy;
        if y != cy {
            let qy = 2 * usize::from(y > cy);
            quad[qy] += left;
            quad[qy + 1] += right;
        }
    }
    let [sat, masked, plain, near] = causes;
    if sat as f64 > (1.0 - ctx.opts.min_valid_share) * total {
        return Err(Status::Saturated);
    }
    let n = total - (sat + masked + plain + near) as f64;
    if n < MIN_USABLE_SHARE * total {
        return Err(if sat + near >= masked.max(plain) {
            Status::Saturated
        } else if masked >= plain {
            Status::OutsideMask
        } else {
            Status::NoTexture
        });
    }
    // eigenvalues mean ± r of the gradient matrix [ex, exy; exy, ey]: a one-directional
    // texture at any angle (stripes) has a near-zero smaller eigenvalue
    let (mean, r) = (
        0.5 * (ex + ey),
        (0.25 * (ex - ey).powi(2) + exy * exy).sqrt(),
    );
    if ex.min(ey) / total < ctx.min_texture || !(mean - r >= MIN_ISOTROPY * (mean + r)) {
        return Err(Status::NoTexture);
    }
    let (lo, hi) = quad
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, u), &e| (l.min(e), u.max(e)));
    Ok(lo < QUADRANT_RATIO * hi)
}

/// Share of a subset's pixels that must remain usable, whatever excluded the others (the
/// texture of the rest decides; a sparse pattern's subset may hold mostly plain gaps).
const MIN_USABLE_SHARE: f64 = 0.125;

/// Smallest accepted ratio of the gradient matrix's eigenvalues in the pre-check. Speckle
/// subsets of 15 px measure 0.03 and more (blob σ 0.8–3 px); sampled sine stripes at any angle
/// stay below 1e-4, stripes with mild harmonics below 2e-3.
const MIN_ISOTROPY: f64 = 0.01;

/// True when the bounding box of the subset at (cx, cy) warped by `p`, grown by 2 px, meets a
/// set pixel of `o`.
fn warped_box(ctx: &Ctx, cx: usize, cy: usize, p: &Warp, o: &occupancy::Occupancy) -> bool {
    let h = (ctx.opts.subset / 2) as f64;
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (sx, sy) in [(-h, -h), (h, -h), (-h, h), (h, h)] {
        let x = cx as f64 + p.u + (1.0 + p.ux) * sx + p.uy * sy;
        let y = cy as f64 + p.v + p.vx * sx + (1.0 + p.vy) * sy;
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return true;
    }
    o.any(
        x0.floor() as i64 - 2,
        y0.floor() as i64 - 2,
        x1.ceil() as i64 + 2,
        y1.ceil() as i64 + 2,
    )
}

/// Excludes the subset pixels (not yet excluded) whose position under `p` has a saturated or
/// plain pixel of the deformed frame ([`deformed_map`]) among its four neighbours; returns how
/// many of them are nearest to a saturated pixel (those count against the valid share).
fn mark_deformed(
    excluded: &mut [bool],
    map: &[u8],
    ctx: &Ctx,
    cx: usize,
    cy: usize,
    p: &Warp,
) -> usize {
    let h = (ctx.opts.subset / 2) as i64;
    let side = 2 * h + 1;
    let (w, hh) = (ctx.refs.width as i64, ctx.refs.height as i64);
    let mut added = 0;
    for dy in -h..=h {
        for dx in -h..=h {
            let q = ((dy + h) * side + dx + h) as usize;
            if excluded[q] {
                continue;
            }
            let (fx, fy) = (dx as f64, dy as f64);
            let x = cx as f64 + p.u + (1.0 + p.ux) * fx + p.uy * fy;
            let y = cy as f64 + p.v + p.vx * fx + (1.0 + p.vy) * fy;
            let code = |xx: i64, yy: i64| {
                if xx >= 0 && yy >= 0 && xx < w && yy < hh {
                    map[(yy * w + xx) as usize]
                } else {
                    0
                }
            };
            let (x0, y0) = (x.floor() as i64, y.floor() as i64);
            let hit = (y0..=y0 + 1)
                .any(|yy| (x0..=x0 + 1).any(|xx| matches!(code(xx, yy), EX_SATURATED | EX_PLAIN)));
            if hit {
                excluded[q] = true;
                added += usize::from(code(x.round() as i64, y.round() as i64) == EX_SATURATED);
            }
        }
    }
    added
}

/// True when some pixel of the frame is at full scale (saturated), checked in parallel rows.
fn has_saturated(img: &Image) -> bool {
    img.data()
        .par_chunks(img.width().max(1))
        .any(|r| r.iter().any(|&v| v >= 1.0))
}

/// Frame standardised for correlation, `(I − mean) / s` with the frame's standard deviation
/// `s` (1 for a constant frame), computed in `f64`. ZNSSD is blind to gain and offset; doing
/// this before the `f32` pre-filter and spline makes the stored values blind to them too, so
/// `a·I + b` gives the same field as `I`. Returns the image and `s`.
fn standardise(img: &Image) -> (Image, f64) {
    let w = img.width().max(1);
    // per-row sums in parallel, added in row order: the same result for any thread count
    let rows: Vec<(f64, f64)> = img
        .data()
        .par_chunks(w)
        .map(|r| {
            r.iter().fold((0.0, 0.0), |(s, q), &v| {
                let v = f64::from(v);
                (s + v, q + v * v)
            })
        })
        .collect();
    let (sum, sq) = rows
        .iter()
        .fold((0.0, 0.0), |(s, q), &(a, b)| (s + a, q + b));
    let n = img.data().len().max(1) as f64;
    let mean = sum / n;
    let var = (sq / n - mean * mean).max(0.0);
    let s = if var > 1e-24 { var.sqrt() } else { 1.0 };
    let mut out = img.clone();
    out.data_mut().par_chunks_mut(w).for_each(|r| {
        for v in r {
            *v = ((f64::from(*v) - mean) / s) as f32;
        }
    });
    (out, s)
}

/// Priority-queue entry: higher ZNCC first, then lower index (deterministic).
#[derive(PartialEq)]
struct Entry(f64, usize);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0).then_with(|| o.1.cmp(&self.1))
    }
}

/// State of a point during propagation.
#[derive(Clone, Copy)]
enum Slot {
    /// Not yet tried (and allowed to be).
    Pending,
    /// Tried `n` times and failed with status.
    Failed(Status, u8),
    /// Excluded before solving.
    Blocked(Status),
    Done(Point),
}

const MAX_TRIES: u8 = 3;

/// Neighbours (4-connected) of grid index k inside the index rectangle.
fn neighbours4(grid: &Grid, k: usize, rect: [usize; 4]) -> impl Iterator<Item = usize> {
    let (i, j) = (k % grid.nx, k / grid.nx);
    let nx = grid.nx;
    [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)]
        .into_iter()
        .filter_map(move |(di, dj)| {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            (a >= rect[0] as i64 && a < rect[2] as i64 && b >= rect[1] as i64 && b < rect[3] as i64)
                .then(|| b as usize * nx + a as usize)
        })
}

/// Reliability-guided propagation over the points of `rect` (i0, j0, i1, j1 in grid indices).
/// `slots` holds the rectangle's points row-major (local indexing). Seeds come from `initial`
/// where given, else (when `allow_seeds`) from FFT cross-correlation.
fn propagate(
    ctx: &Ctx,
    worker: &mut Worker,
    slots: &mut [Slot],
    rect: [usize; 4],
    initial: Option<&Field>,
    allow_seeds: bool,
) {
    let nx = ctx.grid.nx;
    let rw = rect[2] - rect[0];
    let loc = |k: usize| (k / nx - rect[1]) * rw + (k % nx - rect[0]);
    let step = ctx.grid.step as f64;
    let mut heap = BinaryHeap::new();
    let idx: Vec<usize> = (rect[1]..rect[3])
        .flat_map(|j| (rect[0]..rect[2]).map(move |i| j * nx + i))
        .collect();
    for &k in &idx {
        if let Slot::Done(p) = slots[loc(k)] {
            // only solved points with something left to reach seed the queue
            let open = neighbours4(&ctx.grid, k, rect).any(|nb| match slots[loc(nb)] {
                Slot::Pending => true,
                Slot::Failed(_, t) => allow_seeds && t < MAX_TRIES,
                _ => false,
            });
            if open {
                heap.push(Entry(p.zncc, k));
            }
        }
    }
    if let Some(init) = initial {
        for &k in &idx {
            if let (Slot::Pending, Some(ip)) = (slots[loc(k)], init.points.get(k)) {
                if ip.is_ok() {
                    let p = worker.solve(ctx, k, ip.warp);
                    slots[loc(k)] = record(p, 1);
                    if p.is_ok() {
                        heap.push(Entry(p.zncc, k));
                    }
                }
            }
        }
    }
    // seed candidates: pending points ordered by distance from the rectangle's centre
    let (ci, cj) = (
        (rect[0] + rect[2]) as f64 / 2.0,
        (rect[1] + rect[3]) as f64 / 2.0,
    );
    // (a point once solved or failed never becomes pending again, so taking the nearest
    // pending point not yet tried as a seed visits the points in that order without sorting
    // them all)
    let distance = |k: usize| ((k % nx) as f64 - ci).powi(2) + ((k / nx) as f64 - cj).powi(2);
    let mut seed_tried: Vec<usize> = Vec::new();
    let mut seeds_left = 12;
    loop {
        while let Some(Entry(_, k)) = heap.pop() {
            let Slot::Done(src) = slots[loc(k)] else {
                continue;
            };
            for nb in neighbours4(&ctx.grid, k, rect) {
                let tries = match slots[loc(nb)] {
                    Slot::Pending => 0,
                    // failed points are retried within their tile only; the global fill
                    // (no seeds) reaches points no tile reached
                    Slot::Failed(_, t) if allow_seeds && t < MAX_TRIES => t,
                    _ => continue,
                };
                let di = (nb % nx) as f64 - (k % nx) as f64;
                let dj = (nb / nx) as f64 - (k / nx) as f64;
                let p = worker.solve(ctx, nb, src.warp.shifted(di * step, dj * step));
                slots[loc(nb)] = record(p, tries + 1);
                if p.is_ok() {
                    heap.push(Entry(p.zncc, nb));
                }
            }
        }
        if !allow_seeds || seeds_left == 0 {
            break;
        }
        // a new seed among points never tried
        let mut seeded = false;
        while seeds_left > 0 {
            let nearest = idx
                .iter()
                .copied()
                .filter(|&k| matches!(slots[loc(k)], Slot::Pending) && !seed_tried.contains(&k))
                .min_by(|&a, &b| distance(a).total_cmp(&distance(b)).then(a.cmp(&b)));
            let Some(k) = nearest else {
                break;
            };
            seed_tried.push(k);
            seeds_left -= 1;
            if let Some(p) = worker.seed(ctx, k) {
                slots[loc(k)] = Slot::Done(p);
                heap.push(Entry(p.zncc, k));
                seeded = true;
                break;
            }
        }
        if !seeded {
            break;
        }
    }
}

fn record(p: Point, tries: u8) -> Slot {
    if p.is_ok() {
        Slot::Done(p)
    } else {
        Slot::Failed(p.status, tries)
    }
}

/// Correlates `deformed` against `reference`. `mask` restricts the points; `initial` (e.g. the
/// previous frame's field on the same grid) supplies starting warps where it is valid.
pub fn correlate(
    reference: &Image,
    deformed: &Image,
    opts: &CorrelateOptions,
    mask: Option<&Mask>,
    initial: Option<&Field>,
) -> Result<Correlation> {
    opts.validate()?;
    let t0 = Instant::now();
    let (w, h) = (reference.width(), reference.height());
    if deformed.width() != w || deformed.height() != h {
        return Err(Error::Mismatch(format!(
            "reference is {w} x {h} px but the deformed frame is {} x {} px",
            deformed.width(),
            deformed.height()
        )));
    }
    if let Some(m) = mask {
        if m.width != w || m.height != h || m.inside.len() != w * h {
            return Err(Error::Mismatch(format!(
                "mask is {} x {} px but the frames are {w} x {h} px",
                m.width, m.height
            )));
        }
    }
    for (name, img) in [("reference", reference), ("deformed", deformed)] {
        let bad = img.data().iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            return Err(Error::Measurement(format!(
                "cannot correlate: the {name} frame has {bad} non-finite pixel(s) (NaN or infinity)"
            )));
        }
    }
    let grid = make_grid(w, h, opts)?;
    let initial = match initial {
        Some(f) if f.grid == grid => Some(f),
        Some(_) => {
            return Err(Error::Mismatch(
                "the initial field's grid differs from this correlation's grid".into(),
            ))
        }
        None => None,
    };
    let prepare = |img: &Image| {
        let (mut std, s) = standardise(img);
        crate::image::smooth::gaussian_in_place(&mut std, opts.prefilter_sigma);
        (std, s)
    };
    let ((sref, ref_scale), (sdef, def_scale)) =
        rayon::join(|| prepare(reference), || prepare(deformed));
    let (spline, (fx, fy)) = rayon::join(
        || BSpline::new(&sdef, opts.kernel),
        || BSpline::new(&sref, opts.kernel).gradients_at_pixels(),
    );
    let (noise_ref, noise_def) = rayon::join(
        || crate::image::noise::estimate(reference),
        || crate::image::noise::estimate(deformed),
    );
    let (excluded, excluded_def) = rayon::join(
        || exclusion_map(reference, mask, noise_ref.sigma, opts),
        || deformed_map(deformed, noise_def.sigma, opts),
    );
    let kernel = crate::image::smooth::kernel(opts.prefilter_sigma);
    let noise = NoiseModel {
        white: (noise_ref.sigma / ref_scale).powi(2) + (noise_def.sigma / def_scale).powi(2),
        kernel_norm2: kernel.iter().map(|k| k * k).sum::<f64>().powi(2),
        fixed_min_zncc: opts.min_zncc,
    };
    let prefilter_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let ctx = Ctx {
        reference: &sref,
        deformed: &sdef,
        occupancy: excluded
            .as_deref()
            .map(|e| occupancy::Occupancy::new(e, w, h)),
        occupancy_def: excluded_def
            .as_deref()
            .map(|e| occupancy::Occupancy::new(e, w, h)),
        excluded,
        excluded_def,
        noise,
        gradient_noise: (noise_ref.sigma / ref_scale).powi(2)
            * uncertainty::gradient_noise_gain(opts.prefilter_sigma, opts.kernel),
        refs: Reference {
            width: w,
            height: h,
            f: sref.data(),
            fx: &fx,
            fy: &fy,
        },
        spline: &spline,
        grid,
        opts,
        stop: Stopping {
            tolerance: opts.tolerance,
            max_iterations: opts.max_iterations,
            min_zncc: opts.min_zncc.unwrap_or(0.9),
        },
        seed_window: {
            let side = w.min(h);
            let fit = 1usize << (usize::BITS - 1 - side.leading_zeros());
            opts.seed_window.min(fit).max(16)
        },
        // the deformed frame's noise in the reference's units (its own scale undone)
        min_texture: opts.min_texture.unwrap_or(texture_threshold(
            noise_ref.sigma,
            noise_def.sigma * ref_scale / def_scale,
            opts.subset,
            opts.max_sigma,
        )) / (ref_scale * ref_scale),
    };
    let n = grid.len();
    // pre-checks
    let tp = Instant::now();
    let checks: Vec<std::result::Result<bool, Status>> = (0..n)
        .into_par_iter()
        .map(|k| precheck(&ctx, mask, k))
        .collect();
    let mut slots: Vec<Slot> = checks
        .iter()
        .map(|c| match c {
            Err(s) => Slot::Blocked(*s),
            Ok(_) => Slot::Pending,
        })
        .collect();
    let precheck_s = tp.elapsed().as_secs_f64();
    let tp = Instant::now();
    // tiles in parallel, each on its own copy of its slots
    let t = opts.tile;
    let rects: Vec<[usize; 4]> = (0..grid.ny.div_ceil(t))
        .flat_map(|tj| {
            (0..grid.nx.div_ceil(t)).map(move |ti| {
                [
                    ti * t,
                    tj * t,
                    ((ti + 1) * t).min(grid.nx),
                    ((tj + 1) * t).min(grid.ny),
                ]
            })
        })
        .collect();
    let tile_results: Vec<(Vec<(usize, Slot)>, Worker)> = rects
        .par_iter()
        .map(|&rect| {
            let mut worker = Worker::new(&ctx);
            let keys: Vec<usize> = (rect[1]..rect[3])
                .flat_map(|j| (rect[0]..rect[2]).map(move |i| j * grid.nx + i))
                .collect();
            let mut local: Vec<Slot> = keys.iter().map(|&k| slots[k]).collect();
            propagate(&ctx, &mut worker, &mut local, rect, initial, true);
            let out = keys.into_iter().zip(local).collect();
            worker.fft = None; // free the FFT buffers before the tile's result is kept
            (out, worker)
        })
        .collect();
    let mut timings = Timings {
        prefilter_s,
        precheck_s,
        ..Default::default()
    };
    let mut stats = SolverStats::default();
    for (out, w) in tile_results {
        stats.add(&w);
        for (k, slot) in out {
            slots[k] = slot;
        }
    }
    // global fill of points no tile reached (sequential, rare)
    let mut worker = Worker::new(&ctx);
    let unreached = slots.iter().any(|s| matches!(s, Slot::Pending));
    if unreached {
        propagate(
            &ctx,
            &mut worker,
            &mut slots,
            [0, 0, grid.nx, grid.ny],
            None,
            false,
        );
    }
    let mut points: Vec<Point> = slots
        .iter()
        .map(|s| match *s {
            Slot::Done(p) => p,
            Slot::Blocked(st) | Slot::Failed(st, _) => Point::invalid(st),
            Slot::Pending => Point::invalid(Status::Unreached),
        })
        .collect();
    stats.add(&worker);
    timings.propagate_s = tp.elapsed().as_secs_f64();
    let tp = Instant::now();
    // consistency passes; a point's check depends only on itself and its 8-neighbours, so
    // the second pass re-checks only the points changed by the first and their neighbours
    // (the others would come out unchanged again)
    let mut dirty: Option<Vec<bool>> = None;
    for _ in 0..2 {
        let (next, changed, pass) = consistency_pass(&ctx, &points, dirty.as_deref());
        stats.merge(&pass);
        let count = changed.iter().filter(|&&c| c).count();
        stats.re_solved += count;
        points = next;
        if count == 0 {
            break;
        }
        dirty = Some(dilate8(&grid, &changed));
    }
    timings.consistency_s = tp.elapsed().as_secs_f64();
    let tp = Instant::now();
    // local agreement of unevenly textured subsets
    points.par_iter_mut().enumerate().for_each(|(k, p)| {
        if p.is_ok() && checks[k] == Ok(true) && !quadrants_agree(&ctx, k, &p.warp) {
            *p = Point::invalid(Status::LowCorrelation);
        }
    });
    // predicted σ of u and v: the filter gains of a sample of solved subsets, then each ok
    // point's (H⁻¹)_uu, (H⁻¹)_vv scaled by the noise
    let (gain_u, gain_v) = filter_gains(&ctx, &points, &kernel);
    // the precision rule assumes at least ACCEPTANCE_NOISE in each frame: an ill-conditioned
    // subset (one dot, whose shift trades off against its stretch) is not trusted on a
    // noise-free frame either
    let floor = 2.0 * ACCEPTANCE_NOISE * ACCEPTANCE_NOISE;
    let judged = noise.white.max(floor);
    for p in &mut points {
        if p.is_ok() {
            let worst = (judged * (gain_u * p.sigma_u).max(gain_v * p.sigma_v)).sqrt();
            p.sigma_u = (noise.white * gain_u * p.sigma_u).sqrt();
            p.sigma_v = (noise.white * gain_v * p.sigma_v).sqrt();
            // too little texture for the noise in one direction at least
            if !(worst <= opts.max_sigma) {
                *p = Point::invalid(Status::NoTexture);
            }
        } else {
            (p.sigma_u, p.sigma_v) = (f64::NAN, f64::NAN);
        }
    }
    timings.final_checks_s = tp.elapsed().as_secs_f64();
    timings.solve_s = t1.elapsed().as_secs_f64();
    timings.total_s = t0.elapsed().as_secs_f64();
    timings.guess_cpu_s = stats.guess_cpu_s;
    timings.icgn_cpu_s = stats.icgn_cpu_s;
    let excluded_share = ctx.excluded.as_ref().map_or(0.0, |e| {
        e.iter().filter(|&&x| x != 0).count() as f64 / e.len().max(1) as f64
    });
    Ok(Correlation {
        field: Field { grid, points },
        timings,
        stats,
        frames: FrameFacts {
            noise_reference: noise_ref,
            noise_deformed: noise_def,
            min_texture: ctx.min_texture * ref_scale * ref_scale,
            excluded_share,
        },
    })
}

/// Median of a small slice of finite values (sorted in place by insertion, which is what the
/// at most 8 values of a neighbourhood want).
fn median(v: &mut [f64]) -> f64 {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1] > x {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Grid points that are set in `marks` or have a set 8-neighbour.
fn dilate8(grid: &Grid, marks: &[bool]) -> Vec<bool> {
    let (nx, ny) = (grid.nx, grid.ny);
    (0..marks.len())
        .map(|k| {
            let (i, j) = (k % nx, k / nx);
            (j.saturating_sub(1)..(j + 2).min(ny))
                .any(|b| (i.saturating_sub(1)..(i + 2).min(nx)).any(|a| marks[b * nx + a]))
        })
        .collect()
}

/// One Jacobi-style pass: checks every point (only those set in `only`, when given) against
/// its 8-neighbours' predictions; returns the new points, which of them changed, and the
/// solver work.
fn consistency_pass(
    ctx: &Ctx,
    points: &[Point],
    only: Option<&[bool]>,
) -> (Vec<Point>, Vec<bool>, SolverStats) {
    let grid = ctx.grid;
    let step = grid.step as f64;
    let tol = ctx.opts.max_mismatch;
    let results: Vec<(Point, bool, [usize; 2], f64)> = (0..points.len())
        .into_par_iter()
        .map_init(
            || Worker::new(ctx),
            |worker, k| {
                let p = points[k];
                if only.is_some_and(|o| !o[k]) {
                    return (p, false, [0, 0], 0.0);
                }
                let retry = matches!(
                    p.status,
                    Status::Ok | Status::Diverged | Status::LowCorrelation | Status::Unreached
                );
                if !retry {
                    return (p, false, [0, 0], 0.0);
                }
                let (i, j) = ((k % grid.nx) as i64, (k / grid.nx) as i64);
                // ok 8-neighbours and their offsets (px) from this point
                // fixed-size buffers: no allocation per point
                let mut nbs = [(Warp::ZERO, 0.0f64, 0.0f64); 8];
                let mut count = 0;
                for dj in -1..=1i64 {
                    for di in -1..=1i64 {
                        let (a, b) = (i + di, j + dj);
                        if (di, dj) == (0, 0)
                            || a < 0
                            || b < 0
                            || a >= grid.nx as i64
                            || b >= grid.ny as i64
                        {
                            continue;
                        }
                        let q = points[b as usize * grid.nx + a as usize];
                        if q.is_ok() {
                            nbs[count] = (q.warp, di as f64 * step, dj as f64 * step);
                            count += 1;
                        }
                    }
                }
                if count == 0 {
                    // an ok point none of whose tried neighbours converged is a lone match
                    // nothing confirms (e.g. a seed locked onto a wrong, distorted match)
                    let tried = (-1..=1i64).any(|dj| {
                        (-1..=1i64).any(|di| {
                            let (a, b) = (i + di, j + dj);
                            (di, dj) != (0, 0)
                                && a >= 0
                                && b >= 0
                                && a < grid.nx as i64
                                && b < grid.ny as i64
                                && matches!(
                                    points[b as usize * grid.nx + a as usize].status,
                                    Status::Diverged
                                        | Status::LowCorrelation
                                        | Status::Inconsistent
                                        | Status::Unreached
                                )
                        })
                    });
                    if p.is_ok() && tried {
                        return (Point::invalid(Status::Inconsistent), true, [0, 0], 0.0);
                    }
                    return (p, false, [0, 0], 0.0);
                }
                let nbs = &nbs[..count];
                let mut buf = [0.0f64; 8];
                // predictions extrapolate each neighbour with the neighbours' median gradient
                // (robust to one neighbour's gradient being wrong)
                let mut mg = |f: fn(&Warp) -> f64| {
                    for (b, n) in buf.iter_mut().zip(nbs) {
                        *b = f(&n.0);
                    }
                    median(&mut buf[..count])
                };
                let (gux, guy, gvx, gvy) = (mg(|w| w.ux), mg(|w| w.uy), mg(|w| w.vx), mg(|w| w.vy));
                let mut preds = [(Warp::ZERO, 0.0f64); 8];
                for (pr, (w, ox, oy)) in preds.iter_mut().zip(nbs) {
                    *pr = (
                        Warp {
                            u: w.u - gux * ox - guy * oy,
                            v: w.v - gvx * ox - gvy * oy,
                            ux: gux,
                            uy: guy,
                            vx: gvx,
                            vy: gvy,
                        },
                        0.0,
                    );
                }
                let preds = &preds[..count];
                let med = |f: fn(&Warp) -> f64| {
                    let mut b = [0.0f64; 8];
                    for (x, pr) in b.iter_mut().zip(preds) {
                        *x = f(&pr.0);
                    }
                    median(&mut b[..count])
                };
                let (mu, mv) = (med(|w| w.u), med(|w| w.v));
                let agrees = |w: &Warp| (w.u - mu).abs() <= tol && (w.v - mv).abs() <= tol;
                if p.is_ok() && agrees(&p.warp) {
                    return (p, false, [0, 0], 0.0);
                }
                // re-solve from the neighbour prediction closest to the median
                let guess = preds
                    .iter()
                    .min_by(|a, b| {
                        let da = (a.0.u - mu).abs() + (a.0.v - mv).abs();
                        let db = (b.0.u - mu).abs() + (b.0.v - mv).abs();
                        da.total_cmp(&db)
                    })
                    .map(|(w, _)| *w)
                    .unwrap_or(Warp::translation(mu, mv));
                let before = worker.icgn_s;
                let q = worker.solve(ctx, k, guess);
                let spent = worker.icgn_s - before;
                let work = [1, q.iterations as usize];
                if q.is_ok() && agrees(&q.warp) {
                    (q, true, work, spent)
                } else if p.is_ok() {
                    (Point::invalid(Status::Inconsistent), true, work, spent)
                } else {
                    (p, false, work, spent)
                }
            },
        )
        .collect();
    let changed = results.iter().map(|r| r.1).collect();
    let stats = SolverStats {
        solves: results.iter().map(|r| r.2[0]).sum(),
        iterations: results.iter().map(|r| r.2[1]).sum(),
        icgn_cpu_s: results.iter().map(|r| r.3).sum(),
        ..Default::default()
    };
    (results.into_iter().map(|r| r.0).collect(), changed, stats)
}

/// Quadrant energy ratio below which a solved subset's quadrants are checked one by one.
const QUADRANT_RATIO: f64 = 0.25;

/// Quadrant check of a solved point with uneven texture ([`precheck`]). Such a subset (e.g.
/// one straddling the edge of a plain region) can match a compromise of two motions with a high
/// overall ZNCC, so the ZNCC of each quadrant (centre row and column excluded) at the solved
/// warp must also reach the threshold.
fn quadrants_agree(ctx: &Ctx, k: usize, p: &Warp) -> bool {
    let (cx, cy) = ctx.grid.position_of(k);
    let h = (ctx.opts.subset / 2) as i64;
    let w = ctx.refs.width;
    let quadrant = |dx: i64, dy: i64| usize::from(dx > 0) + 2 * usize::from(dy > 0);
    let cubic = ctx.spline.kernel() == Kernel::CubicBSpline;
    // per-quadrant sums of f, f², g, g², f g and the pixel count
    let mut acc = [[0.0f64; 6]; 4];
    for dy in -h..=h {
        for dx in -h..=h {
            if dx == 0 || dy == 0 {
                continue;
            }
            let (fdx, fdy) = (dx as f64, dy as f64);
            let x = cx as f64 + p.u + (1.0 + p.ux) * fdx + p.uy * fdy;
            let y = cy as f64 + p.v + p.vx * fdx + (1.0 + p.vy) * fdy;
            let g = if cubic && ctx.spline.contains(x, y) {
                // SAFETY: a cubic spline and a point inside its valid range.
                unsafe { ctx.spline.cubic_unchecked(x, y) }
            } else {
                match ctx.spline.value(x, y) {
                    Some(g) => g,
                    None => return false,
                }
            };
            let o = (cy as i64 + dy) as usize * w + (cx as i64 + dx) as usize;
            if ctx.excluded.as_ref().is_some_and(|e| e[o] != 0) {
                continue;
            }
            let f = f64::from(ctx.refs.f[o]);
            let a = &mut acc[quadrant(dx, dy)];
            a[5] += 1.0;
            a[0] += f;
            a[1] += f * f;
            a[2] += g;
            a[3] += g * g;
            a[4] += f * g;
        }
    }
    // a quadrant mostly excluded says nothing; the others must each reach the acceptance
    // threshold for their own pixel count and contrast
    acc.iter().all(|a| {
        let n = a[5];
        if n < 0.25 * (h * h) as f64 {
            return true;
        }
        let vf = a[1] - a[0] * a[0] / n;
        let vg = a[3] - a[2] * a[2] / n;
        let cov = a[4] - a[0] * a[2] / n;
        // a quadrant whose contrast is near its noise (a sparse pattern's empty corner) cannot
        // be judged: a correct match leaves it a residual like a wrong one's
        if ctx.noise.expected_residual(n, vf) > 0.5 * uncertainty::C_CAP {
            return true;
        }
        vf > 0.0 && vg > 0.0 && cov / (vf * vg).sqrt() >= ctx.noise.min_zncc(n, vf)
    })
}

/// Least noise the precision rule assumes in each frame, as a share of the frame's standard
/// deviation (0.3 % of full scale for speckle of standard deviation 0.25): a point is
/// `no-texture` when its predicted σ at `max(estimated noise, this)` exceeds `max_sigma`.
pub const ACCEPTANCE_NOISE: f64 = 1.2e-2;

/// Smallest noise-derived texture threshold ((full scale / px)²: an rms gradient of 0.01 % of
/// full scale per px, 1.6 codes per px at 14 bits).
pub const MIN_TEXTURE_FLOOR: f64 = 1e-8;

/// The texture threshold the frames' noise implies: a subset of `N = subset²` pixels whose
/// mean squared gradient is `t` in x has a displacement noise of about `√((σ_r² + σ_d²) / (N t))`
/// (the bound of [`uncertainty`] without pre-filter), so `t = (σ_r² + σ_d²) / (N σ_max²)` with
/// `σ_max` the largest predicted σ allowed ([`CorrelateOptions::max_sigma`]), and at least
/// [`MIN_TEXTURE_FLOOR`]. With 1 % noise in both frames, 15 px subsets and 0.1 px this is
/// 8.9e-5, close to the fixed 1e-4 of earlier versions.
pub fn texture_threshold(sigma_ref: f64, sigma_def: f64, subset: usize, max_sigma: f64) -> f64 {
    let n = (subset * subset) as f64;
    ((sigma_ref * sigma_ref + sigma_def * sigma_def) / (n * max_sigma * max_sigma))
        .max(MIN_TEXTURE_FLOOR)
}

/// Subsets sampled for the pre-filter's gain on the displacement noise.
const GAIN_SAMPLES: usize = 64;

/// Median `(γ_u, γ_v)` ([`uncertainty::filter_gain`]) over up to [`GAIN_SAMPLES`] ok points
/// spread evenly over the field; `(1, 1)` without pre-filter or ok point.
fn filter_gains(ctx: &Ctx, points: &[Point], kernel: &[f64]) -> (f64, f64) {
    let ok: Vec<usize> = (0..points.len()).filter(|&k| points[k].is_ok()).collect();
    if kernel.len() == 1 || ok.is_empty() {
        return (1.0, 1.0);
    }
    let step = ok.len().div_ceil(GAIN_SAMPLES);
    let gains: Vec<(f64, f64)> = ok
        .par_iter()
        .step_by(step)
        .map_init(
            || Worker::new(ctx),
            |w, &k| {
                let (cx, cy) = ctx.grid.position_of(k);
                let (any, _) = w.reference_exclusions(ctx, cx, cy);
                let ex = any.then_some(&w.excluded[..]);
                match w.subset.load_weighted(&ctx.refs, cx, cy, 0.0, ex) {
                    Ok(()) => uncertainty::filter_gain(&w.subset, kernel),
                    Err(_) => (f64::NAN, f64::NAN),
                }
            },
        )
        .collect();
    let gu = crate::stats::median(gains.iter().map(|g| g.0).collect());
    let gv = crate::stats::median(gains.iter().map(|g| g.1).collect());
    if gu.is_finite() && gv.is_finite() {
        (gu, gv)
    } else {
        (1.0, 1.0)
    }
}

/// The reference's exclusion map ([`Ctx::excluded`]): saturated pixels and those next to one
/// ([`EX_SATURATED`]; only the saturated pixels themselves count against the valid share, as
/// [`EX_NEAR_SATURATED`] marks the ring), pixels outside the mask, and the plain regions of the
/// frame; `None` when nothing is excluded.
fn exclusion_map(
    reference: &Image,
    mask: Option<&Mask>,
    noise: f64,
    opts: &CorrelateOptions,
) -> Option<Vec<u8>> {
    let plain = plain::plain_regions(reference, noise, (opts.subset / 2) | 1, opts.subset);
    let saturated = has_saturated(reference).then(|| saturated_map(reference));
    if plain.is_none() && saturated.is_none() && mask.is_none() {
        return None;
    }
    let (w, h) = (reference.width(), reference.height());
    let d = reference.data();
    let mut ex = vec![0u8; w * h];
    ex.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let k0 = y * w;
        // lowest priority first: plain, mask, near-saturated, saturated
        if let Some(p) = plain.as_ref() {
            for (e, &q) in row.iter_mut().zip(&p[k0..k0 + w]) {
                *e = if q { EX_PLAIN } else { 0 };
            }
        }
        if let Some(m) = mask {
            for (e, &inside) in row.iter_mut().zip(&m.inside[k0..k0 + w]) {
                if !inside {
                    *e = EX_MASK;
                }
            }
        }
        if let Some(sat) = saturated.as_ref() {
            for ((e, &c), &v) in row.iter_mut().zip(&sat[k0..k0 + w]).zip(&d[k0..k0 + w]) {
                if v >= 1.0 {
                    *e = EX_SATURATED;
                } else if c != 0 {
                    *e = EX_NEAR_SATURATED;
                }
            }
        }
    });
    Some(ex)
}

/// The deformed frame's exclusions: [`EX_SATURATED`] and [`EX_PLAIN`] pixels ([`plain`]);
/// `None` when there are none.
fn deformed_map(deformed: &Image, noise: f64, opts: &CorrelateOptions) -> Option<Vec<u8>> {
    let plain = plain::plain_regions(deformed, noise, (opts.subset / 2) | 1, opts.subset);
    if plain.is_none() && !has_saturated(deformed) {
        return None;
    }
    let (w, d) = (deformed.width(), deformed.data());
    let mut ex = vec![0u8; d.len()];
    ex.par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            let k0 = y * w;
            if let Some(p) = plain.as_ref() {
                for (e, &q) in row.iter_mut().zip(&p[k0..k0 + w]) {
                    *e = if q { EX_PLAIN } else { 0 };
                }
            }
            for (e, &v) in row.iter_mut().zip(&d[k0..k0 + w]) {
                if v >= 1.0 {
                    *e = EX_SATURATED;
                }
            }
        });
    Some(ex)
}

/// Saturated pixels of `img` (1) and the pixels of their 8-neighbourhood (2); 0 elsewhere.
fn saturated_map(img: &Image) -> Vec<u8> {
    let (w, h) = (img.width(), img.height());
    let d = img.data();
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            if d[y * w + x] >= 1.0 {
                *o = 1;
                continue;
            }
            let near = (y.saturating_sub(1)..(y + 2).min(h)).any(|yy| {
                d[yy * w + x.saturating_sub(1)..yy * w + (x + 2).min(w)]
                    .iter()
                    .any(|&v| v >= 1.0)
            });
            *o = if near { 2 } else { 0 };
        }
    });
    out
}
