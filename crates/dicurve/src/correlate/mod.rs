//! Subset DIC: displacement fields from a reference and a deformed frame.
//!
//! Pipeline per frame pair ([`correlate`], in this file):
//! 1. Both frames standardised (`(I − mean)/s`) and pre-filtered ([`crate::image::smooth`]);
//!    the deformed frame's B-spline ([`crate::image::interp`]), the reference's gradients at
//!    its pixels, both frames' noise ([`crate::image::noise`]) and their exclusion maps
//!    (`exclusion.rs`: saturated, masked and plain pixels, [`plain`], [`occupancy`]). The
//!    reference's half is a [`PreparedReference`] (`reference.rs`), which a sequence computes
//!    once and passes to [`correlate_prepared`] for every frame.
//! 2. The grid of points (step, ROI; `grid.rs`, [`make_grid`]) and, before any solving, each
//!    point's mask, saturation and texture check (`precheck.rs`, [`texture_threshold`]).
//! 3. Reliability-guided IC-GN ([`icgn`], on the reference subsets of [`subset`]) in fixed
//!    tiles of grid points, solved in parallel (`propagate.rs`): in each tile a seed gets its
//!    integer guess from FFT cross-correlation ([`fftcc`]) (or every point from a supplied
//!    initial field), then the best-correlated solved point hands its warp, extrapolated, to
//!    its unsolved 4-neighbours (Pan 2009). One point's solve, with the pixels saturated or
//!    plain in the deformed frame left out through its warp, is `worker.rs`.
//! 4. A global fill of points no tile reached, then up to two consistency passes
//!    (`consistency.rs`): a point whose displacement disagrees with what its neighbours
//!    predict (or that failed next to solved neighbours) is re-solved from the neighbours'
//!    prediction and kept only if it then agrees.
//! 5. Final checks: the quadrants of unevenly textured subsets (`consistency.rs`), and each ok
//!    point's predicted σ of u and v from the noise ([`uncertainty`]); a point measured less
//!    precisely than `max_sigma` is `no-texture`.
//!
//! Tiles, seeds and passes are fixed by the grid alone, so the field is identical for any
//! thread count. The settings are in `options.rs` ([`CorrelateOptions`], [`Roi`], [`Mask`]),
//! what comes back in `result.rs` ([`Correlation`]); the vector kernels of the IC-GN passes
//! are in [`simd`].

mod consistency;
mod context;
mod correlator;
mod deformed;
mod exclusion;
pub(crate) mod fftcc;
pub(crate) mod global_motion;
mod grid;
pub mod icgn;
pub mod matched_prefilter;
pub(crate) mod occupancy;
mod options;
pub mod plain;
mod precheck;
pub mod prefilter_choice;
mod propagate;
mod reference;
pub mod residual_noise;
mod result;
pub mod shapes;
pub mod simd;
pub mod subset;
mod subset2;
mod subset_n;
mod sums;
#[cfg(test)]
mod testing;
pub mod tracking;
pub(crate) mod uncertainty;
mod worker;

pub use context::ACCEPTANCE_NOISE;
pub use correlator::Correlator;
pub use grid::{make_grid, Placement, BORDER};
pub use options::{
    auto_size_serde, parse_auto_size, parse_prefilter, parse_subset, prefilter_serde,
    CorrelateOptions, Mask, Roi, AUTO, AUTO_SMALLEST_SUBSET, FALLBACK_PREFILTER,
};
pub use precheck::{texture_threshold, MIN_TEXTURE_FLOOR};
pub use reference::PreparedReference;
pub use result::{Correlation, FrameFacts, SolverStats, Timings};

use crate::error::{Error, Result};
use crate::field::{Field, Point, Status};
use crate::image::Image;
use consistency::{consistency_pass, dilate8, quadrants_agree};
use context::Ctx;
use deformed::Deformed;
use fftcc::FftCc;
use icgn::first_order::Stopping;
use precheck::{precheck, Passed};
use propagate::{propagate, Slot};
use rayon::prelude::*;
use std::time::Instant;
use subset::Reference;
use uncertainty::NoiseModel;
use worker::Worker;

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
    check_sizes(reference.width(), reference.height(), deformed)?;
    check_finite("reference", reference)?;
    // the pre-filter first (chosen from the reference when asked), both frames then with it
    let noise = crate::image::noise::estimate(reference);
    let (opts, prefilter) = prefilter_choice::resolve(reference, noise.sigma, opts);
    let opts = &opts;
    let matched = matched_prefilter::for_initial(opts.prefilter_px(), initial);
    let (prepared, def) = rayon::join(
        || PreparedReference::with_prefilter(reference, opts, mask, noise, prefilter),
        || Deformed::new(deformed, opts, matched),
    );
    correlate_matched(&prepared?, &mut def?, deformed, None, initial, t0)
}

/// Correlates `deformed` against a reference prepared once ([`PreparedReference::new`]), with
/// the options and mask it was prepared with: the same field as [`correlate`], without the
/// reference's share of the pre-processing.
pub fn correlate_prepared(
    reference: &PreparedReference,
    deformed: &Image,
    initial: Option<&Field>,
) -> Result<Correlation> {
    correlate_prepared_at(reference, deformed, None, initial)
}

/// Correlates `deformed` against a prepared reference at the points of `at` (each at its own
/// pixel of the reference, [`Placement`]) instead of the options' grid: the same per-point
/// solve, propagation between `at.grid`'s neighbours (the starting warp handed on is shifted by
/// the two points' actual offset), seeds, consistency passes and acceptance rules. `initial`,
/// on `at.grid`, supplies starting warps. The field comes back on `at.grid`; point k is the
/// motion of the reference subset at `at.centres[k]`. A point not placed, or whose subset does
/// not fit, is `leaves-image`.
pub fn correlate_at(
    reference: &PreparedReference,
    deformed: &Image,
    at: &Placement,
    initial: Option<&Field>,
) -> Result<Correlation> {
    correlate_prepared_at(reference, deformed, Some(at), initial)
}

/// [`correlate_prepared`] on the options' grid (`at` = `None`) or at placed points.
fn correlate_prepared_at(
    reference: &PreparedReference,
    deformed: &Image,
    at: Option<&Placement>,
    initial: Option<&Field>,
) -> Result<Correlation> {
    let t0 = Instant::now();
    let (w, h) = reference.size();
    check_sizes(w, h, deformed)?;
    let opts = &reference.opts;
    let matched = matched_prefilter::for_initial(opts.prefilter_px(), initial);
    let mut def = Deformed::new(deformed, opts, matched)?;
    correlate_matched(reference, &mut def, deformed, at, initial, t0)
}

/// [`correlate_with`] with the deformed frame's pre-filter matched through the warp
/// ([`matched_prefilter`]): `def` (prepared from `frame`) is filtered as `initial` calls for
/// ([`matched_prefilter::for_initial`]) when it is not already, correlated, and, when the
/// field's median gradient leaves a mismatch of [`matched_prefilter::MATCH_STRETCH`] or more,
/// filtered again to match it and correlated once more from the first field. The time of the
/// first pass and the second filter is `timings.rematch_s`, inside `total_s`.
fn correlate_matched(
    prepared: &PreparedReference,
    def: &mut Deformed,
    frame: &Image,
    placed: Option<&Placement>,
    initial: Option<&Field>,
    t0: Instant,
) -> Result<Correlation> {
    let opts = &prepared.opts;
    let sigma = opts.prefilter_px();
    let want = matched_prefilter::for_initial(sigma, initial);
    if def.matched != want {
        def.rematch(frame, opts, want);
    }
    let first = correlate_with(prepared, def, placed, initial, t0)?;
    let source = matched_prefilter::MatchSource::FirstPass;
    let Some(m) = matched_prefilter::wanted(sigma, def.matched.as_ref(), &first.field, source)
    else {
        return Ok(first);
    };
    let t1 = Instant::now();
    def.rematch(frame, opts, Some(m));
    let mut second = correlate_with(prepared, def, placed, Some(&first.field), t1)?;
    let rematch_s = t0.elapsed().as_secs_f64() - second.timings.total_s;
    second.timings.rematch_s = rematch_s;
    second.timings.total_s += rematch_s;
    Ok(second)
}

/// An error unless `deformed` is `w x h` px.
pub fn check_sizes(w: usize, h: usize, deformed: &Image) -> Result<()> {
    if deformed.width() != w || deformed.height() != h {
        return Err(Error::Mismatch(format!(
            "reference is {w} x {h} px but the deformed frame is {} x {} px",
            deformed.width(),
            deformed.height()
        )));
    }
    Ok(())
}

/// What a user should hear about a reference/deformed pair before it is correlated: a colour
/// frame converted to grey, and frames of different bit depths (each normalised to its own full
/// scale, so an 8-bit frame beside a 14-bit one compares intensities only as fractions).
pub fn pair_notes(
    reference: (&str, &crate::image::FrameInfo),
    deformed: (&str, &crate::image::FrameInfo),
) -> Vec<String> {
    let mut notes = Vec::new();
    for (name, info) in [reference, deformed] {
        if info.colour_converted {
            notes.push(format!(
                "{name}: colour frame converted to grey (Rec. 709 luma)"
            ));
        }
    }
    if reference.1.bit_depth != deformed.1.bit_depth {
        notes.push(format!(
            "{} is {}-bit but {} is {}-bit: each is normalised to its own full scale",
            reference.0, reference.1.bit_depth, deformed.0, deformed.1.bit_depth
        ));
    }
    notes
}

/// An error when the frame has a NaN or infinite pixel.
fn check_finite(name: &str, img: &Image) -> Result<()> {
    let bad = img.data().iter().filter(|v| !v.is_finite()).count();
    if bad > 0 {
        return Err(Error::Measurement(format!(
            "cannot correlate: the {name} frame has {bad} non-finite pixel(s) (NaN or infinity)"
        )));
    }
    Ok(())
}

/// Rotation (radians) and scale change within which the local seeds are left to work when the
/// probe seed failed: about 10° and 5 %.
const LOCAL_ROTATION: f64 = 0.175;
const LOCAL_SCALE: f64 = 0.05;

/// The pending point nearest the grid's centre (lowest index on ties), among those whose
/// pre-check passed at the options' own subset when there are any: a point that passed only
/// on a grown subset (the edge of a patch, a sparse gap) is a poor judge of whether the local
/// seeds reach the pair's motion.
fn probe_point(
    slots: &[Slot],
    checks: &[std::result::Result<Passed, Status>],
    grid: &crate::field::Grid,
    half: usize,
) -> Option<usize> {
    let (ci, cj) = ((grid.nx as f64 - 1.0) / 2.0, (grid.ny as f64 - 1.0) / 2.0);
    let nearest = |plain_only: bool| {
        (0..slots.len())
            .filter(|&k| matches!(slots[k], Slot::Pending))
            .filter(|&k| !plain_only || checks[k].is_ok_and(|c| c.half == half))
            .min_by(|&a, &b| {
                let d = |k: usize| {
                    ((k % grid.nx) as f64 - ci).powi(2) + ((k / grid.nx) as f64 - cj).powi(2)
                };
                d(a).total_cmp(&d(b)).then(a.cmp(&b))
            })
    };
    nearest(true).or_else(|| nearest(false))
}

/// Open points (pending or failed, not blocked by its pre-check) that a tile whose every seed
/// failed must hold to count as evidence of a motion beyond the local seeds' reach
/// ([`lost_tiles`]).
const MIN_LOST_OPEN: usize = 16;

/// The failed points of the tiles `rects` made pending again (to be seeded anew).
fn reopen(slots: &mut [Slot], rects: &[[usize; 4]], nx: usize) {
    for r in rects {
        for j in r[1]..r[3] {
            for i in r[0]..r[2] {
                let s = &mut slots[j * nx + i];
                if matches!(s, Slot::Failed(..)) {
                    *s = Slot::Pending;
                }
            }
        }
    }
}

/// The tiles whose every seed failed (no point solved, some open to solving), when they are
/// evidence of a motion beyond the local seeds' reach: together they hold at least
/// [`MIN_LOST_OPEN`] open points or half the grid's open points. A few points on the edge of a
/// textured patch that fail in an otherwise plain tile are no such evidence, and do not cost
/// the pair a global estimate.
fn lost_tiles(slots: &[Slot], rects: &[[usize; 4]], nx: usize) -> Vec<[usize; 4]> {
    let open_in = |r: &[usize; 4]| {
        let tile = (r[1]..r[3]).flat_map(|j| (r[0]..r[2]).map(move |i| j * nx + i));
        let (mut done, mut open) = (false, 0usize);
        for k in tile {
            match slots[k] {
                Slot::Done(_) => done = true,
                Slot::Failed(..) | Slot::Pending => open += 1,
                Slot::Blocked(_) => {}
            }
        }
        if done {
            0
        } else {
            open
        }
    };
    let lost: Vec<([usize; 4], usize)> = rects
        .iter()
        .map(|r| (*r, open_in(r)))
        .filter(|&(_, o)| o > 0)
        .collect();
    let open_lost: usize = lost.iter().map(|l| l.1).sum();
    let open_all = slots
        .iter()
        .filter(|s| matches!(s, Slot::Failed(..) | Slot::Pending))
        .count();
    if open_lost >= MIN_LOST_OPEN.min(open_all.div_ceil(2)) && open_lost > 0 {
        lost.into_iter().map(|l| l.0).collect()
    } else {
        Vec::new()
    }
}

/// The correlation proper, from the two prepared frames; `t0` is when the preparation began.
fn correlate_with(
    prepared: &PreparedReference,
    def: &Deformed,
    placed: Option<&Placement>,
    initial: Option<&Field>,
    t0: Instant,
) -> Result<Correlation> {
    let opts = &prepared.opts;
    let mask = prepared.mask.as_ref();
    let (w, h) = prepared.size();
    let grid = match placed {
        Some(p) if p.centres.len() == p.grid.len() => p.grid,
        Some(p) => {
            return Err(Error::Mismatch(format!(
                "a placement of {} points on a grid of {}",
                p.centres.len(),
                p.grid.len()
            )))
        }
        None => make_grid(w, h, opts)?,
    };
    // the placed points' pixels, and which of them cannot be measured
    let (centres, unplaced): (Vec<(usize, usize)>, Vec<bool>) = placed.map_or_else(
        || (Vec::new(), Vec::new()),
        |p| {
            p.centres
                .iter()
                .map(|c| match c {
                    Some(c) if Placement::fits(opts.subset, *c, w, h) => (*c, false),
                    _ => ((0, 0), true),
                })
                .unzip()
        },
    );
    let initial = match initial {
        Some(f) if f.grid == grid => Some(f),
        Some(_) => {
            return Err(Error::Mismatch(
                "the initial field's grid differs from this correlation's grid".into(),
            ))
        }
        None => None,
    };
    let (sref, ref_scale, fx, fy) = (
        &prepared.image,
        prepared.scale,
        &prepared.fx[..],
        &prepared.fy[..],
    );
    let (sdef, def_scale, spline) = (&def.image, def.scale, &def.spline);
    let (noise_ref, noise_def) = (prepared.noise, def.noise);
    let (excluded, excluded_def) = (prepared.excluded.as_deref(), def.excluded.as_deref());
    let kernel = crate::image::smooth::kernel(opts.prefilter_px());
    // a matched pre-filter passes the deformed frame's noise in its own share
    let def_noise_share = def.matched.map_or(1.0, |m| m.noise_ratio);
    let kernel_norm2 = kernel.iter().map(|k| k * k).sum::<f64>().powi(2);
    let noise = NoiseModel {
        white: (noise_ref.sigma / ref_scale).powi(2)
            + (noise_def.sigma / def_scale).powi(2) * def_noise_share,
        kernel_norm2,
        fixed_min_zncc: opts.min_zncc,
    };
    let prefilter_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let mut ctx = Ctx {
        reference: sref,
        deformed: sdef,
        occupancy: prepared.occupancy.as_ref(),
        occupancy_def: def.occupancy(),
        occupancy_plain: prepared.occupancy_plain.as_ref(),
        excluded,
        excluded_def,
        noise,
        residual_split: (
            (noise_ref.sigma / ref_scale).powi(2) * kernel_norm2,
            (noise_def.sigma / def_scale).powi(2) * def_noise_share * kernel_norm2,
        ),
        interpolation: residual_noise::InterpolationShare::new(opts.kernel, &kernel),
        gradient_noise: (noise_ref.sigma / ref_scale).powi(2)
            * uncertainty::gradient_noise_gain(opts.prefilter_px(), opts.kernel),
        refs: Reference {
            width: w,
            height: h,
            f: sref.data(),
            fx,
            fy,
        },
        spline,
        grid,
        centres: placed.map(|_| &centres[..]),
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
        halves: Vec::new(),
        gains: (1.0, 1.0),
        global: None,
    };
    let n = grid.len();
    // pre-checks
    let tp = Instant::now();
    let checks: Vec<std::result::Result<Passed, Status>> = (0..n)
        .into_par_iter()
        .map(|k| {
            if unplaced.get(k).copied().unwrap_or(false) {
                Err(Status::LeavesImage)
            } else {
                precheck(&ctx, mask, k)
            }
        })
        .collect();
    ctx.halves = checks
        .iter()
        .map(|c| c.map_or(opts.subset / 2, |p| p.half) as u8)
        .collect();
    // the pre-filter's gains on the displacement noise, from a sample of the subsets to solve
    ctx.gains = filter_gains(&ctx, &checks, &kernel);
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
    let run_tiles = |ctx: &Ctx, rects: &[[usize; 4]], slots: &[Slot]| {
        rects
            .par_iter()
            .map(|&rect| {
                let mut worker = Worker::new(ctx);
                let keys: Vec<usize> = (rect[1]..rect[3])
                    .flat_map(|j| (rect[0]..rect[2]).map(move |i| j * grid.nx + i))
                    .collect();
                let mut local: Vec<Slot> = keys.iter().map(|&k| slots[k]).collect();
                propagate(ctx, &mut worker, &mut local, rect, initial, true);
                let out: Vec<(usize, Slot)> = keys.into_iter().zip(local).collect();
                (out, worker)
            })
            .collect::<Vec<_>>()
    };
    let mut timings = Timings {
        prefilter_s,
        precheck_s,
        ..Default::default()
    };
    let mut stats = SolverStats::default();
    // a probe seed at the point nearest the frame's centre: when it fails and the pair's
    // global motion is large (beyond what the local seeds reach), every tile is seeded from
    // that motion at once, sparing the local seeds that would all fail. Pairs whose probe
    // succeeds pay one seed and go on as before.
    if initial.is_none() {
        if let Some(k) = probe_point(&slots, &checks, &grid, opts.subset / 2) {
            let mut probe = Worker::new(&ctx);
            if probe.seed(&ctx, k).is_none() {
                let tg = Instant::now();
                let g = global_motion::estimate(sref, sdef).map(|g| g.motion);
                timings.global_s = tg.elapsed().as_secs_f64();
                let reach = (FftCc::window_for(ctx.seed_window) / 4) as f64;
                ctx.global = g.filter(|g| {
                    let (x, y) = ctx.centre(k);
                    let u = g.warp_at(x as f64, y as f64);
                    let far = u.u.hypot(u.v) > 0.5 * reach;
                    far || g.angle.abs() > LOCAL_ROTATION || (g.scale - 1.0).abs() > LOCAL_SCALE
                });
            }
            stats.merge(&probe.work);
        }
    }
    let mut merge = |results: Vec<(Vec<(usize, Slot)>, Worker)>, slots: &mut [Slot]| {
        for (out, w) in results {
            stats.merge(&w.work);
            for (k, slot) in out {
                slots[k] = slot;
            }
        }
    };
    merge(run_tiles(&ctx, &rects, &slots), &mut slots);
    // tiles the probe's global motion seeded and lost (the estimate may be wrong: a 60 %
    // uniaxial stretch is no similarity): those tiles again from the local seeds, and the
    // motion kept only if some tile measured with it
    if initial.is_none() && ctx.global.is_some() {
        let lost = lost_tiles(&slots, &rects, grid.nx);
        if !lost.is_empty() {
            let g = ctx.global.take();
            reopen(&mut slots, &lost, grid.nx);
            merge(run_tiles(&ctx, &lost, &slots), &mut slots);
            if lost.len() < rects.len() {
                ctx.global = g;
            }
        }
    }
    // tiles whose every seed failed (none solved, some tried): the pair's global motion, and
    // those tiles again from seeds it predicts; pairs the local seeds handle pay nothing
    let lost: Vec<[usize; 4]> = if initial.is_none() && ctx.global.is_none() {
        lost_tiles(&slots, &rects, grid.nx)
    } else {
        Vec::new()
    };
    if !lost.is_empty() {
        let tg = Instant::now();
        ctx.global = global_motion::estimate(sref, sdef).map(|g| g.motion);
        timings.global_s += tg.elapsed().as_secs_f64();
        if ctx.global.is_some() {
            reopen(&mut slots, &lost, grid.nx);
            merge(run_tiles(&ctx, &lost, &slots), &mut slots);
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
    stats.merge(&worker.work);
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
        let uneven = checks[k].is_ok_and(|c| c.uneven);
        if p.is_ok() && uneven && !quadrants_agree(&ctx, k, p) {
            *p = Point::invalid(Status::LowCorrelation);
        }
    });
    // predicted σ of u and v: each ok point's (H⁻¹)_uu, (H⁻¹)_vv scaled by the noise and the
    // pre-filter's gains. The precision rule assumes at least ACCEPTANCE_NOISE in each frame
    // (Ctx::judged_noise): an ill-conditioned subset (one dot, whose shift trades off against
    // its stretch) is not trusted on a noise-free frame either
    let (gain_u, gain_v) = ctx.gains;
    // what the converged residuals say of the noise: each ok point's final solve's ratio
    let residual_noise = {
        let mut last = vec![f64::NAN; n];
        for (k, q) in std::mem::take(&mut stats.residuals) {
            last[k] = q;
        }
        let ratios = (0..n)
            .filter(|&k| points[k].is_ok())
            .map(|k| last[k])
            .collect();
        residual_noise::calibrate(ratios)
    };
    let white = noise.white * residual_noise.map_or(1.0, |r| r.variance_factor);
    for p in &mut points {
        if p.is_ok() {
            let precise = ctx.precise_enough(p.sigma_u, p.sigma_v);
            p.sigma_u = (white * gain_u * p.sigma_u).sqrt();
            p.sigma_v = (white * gain_v * p.sigma_v).sqrt();
            // too little texture for the noise in one direction at least, at the largest
            // subset that fits (or a residual that widened σ beyond `max_sigma` there)
            if !precise {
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
        global_motion: ctx.global,
        frames: FrameFacts {
            noise_reference: noise_ref,
            noise_deformed: noise_def,
            min_texture: ctx.min_texture * ref_scale * ref_scale,
            excluded_share,
            prefilter: prepared.prefilter,
            prefilter_match: def.matched,
            residual_noise,
        },
    })
}

/// Frame standardised for correlation, `(I − mean) / s` with the frame's standard deviation
/// `s` (1 for a constant frame), computed in `f64`. ZNSSD is blind to gain and offset; doing
/// this before the `f32` pre-filter and spline makes the stored values blind to them too, so
/// `a·I + b` gives the same field as `I`. The Gaussian pre-filter of σ `sigma` px follows in
/// the same pass ([`crate::image::smooth::gaussian_mapped`]). Returns the image and `s`.
pub(super) fn standardise(img: &Image, sigma: f64) -> (Image, f64) {
    let mut out = Image::empty();
    let s = standardise_into(img, sigma, &mut out);
    (out, s)
}

/// [`standardise`] into `out`, reusing its buffer; returns `s`.
pub(super) fn standardise_into(img: &Image, sigma: f64, out: &mut Image) -> f64 {
    let (mean, s) = moments(img);
    crate::image::smooth::gaussian_mapped_into(
        img,
        sigma,
        |v| ((f64::from(v) - mean) / s) as f32,
        out,
    );
    s
}

/// [`standardise_into`] with the Gaussian of covariance `cov` (px²) instead of the isotropic
/// one: the deformed frame's pre-filter matched through the warp ([`matched_prefilter`]).
pub(super) fn standardise_covariance_into(img: &Image, cov: [f64; 3], out: &mut Image) -> f64 {
    let (mean, s) = moments(img);
    crate::image::smooth::gaussian_covariance_mapped_into(
        img,
        cov,
        |v| ((f64::from(v) - mean) / s) as f32,
        out,
    );
    s
}

/// The frame's mean and standard deviation `s` (1 for a constant frame), in `f64`.
fn moments(img: &Image) -> (f64, f64) {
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
    (mean, s)
}

/// Subsets sampled for the pre-filter's gain on the displacement noise.
const GAIN_SAMPLES: usize = 64;

/// Median `(γ_u, γ_v)` ([`uncertainty::filter_gain`]) over the subsets of up to
/// [`GAIN_SAMPLES`] points that passed their pre-check, spread evenly over the grid, each at
/// its pre-check size; `(1, 1)` without pre-filter or such a point.
fn filter_gains(
    ctx: &Ctx,
    checks: &[std::result::Result<Passed, Status>],
    kernel: &[f64],
) -> (f64, f64) {
    let ok: Vec<usize> = (0..checks.len()).filter(|&k| checks[k].is_ok()).collect();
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
                let (cx, cy) = ctx.centre(k);
                let h = ctx.start_half(k);
                let (any, _) = w.reference_exclusions(ctx, cx, cy, h);
                let (s, excluded) = w.subset_and_exclusions(ctx, h);
                match s.load_weighted(&ctx.refs, cx, cy, 0.0, any.then_some(excluded)) {
                    Ok(()) => uncertainty::filter_gain(s, kernel),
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

#[cfg(test)]
mod pair_notes_tests {
    use super::pair_notes;
    use crate::image::{decode, DepthOverride};

    fn png(img: image::DynamicImage) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn colour_frames_and_mixed_depths_are_noted() {
        let grey8 = image::GrayImage::from_fn(16, 16, |x, y| image::Luma([(x * 13 + y * 7) as u8]));
        let rgb =
            image::RgbImage::from_fn(16, 16, |x, y| image::Rgb([x as u8 * 9, y as u8 * 5, 40]));
        let grey16 = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(16, 16, |x, y| {
            image::Luma([((x * 997 + y * 331) % 16384) as u16])
        });
        let f = |name: &str, bytes: Vec<u8>| decode(name, &bytes, DepthOverride::Auto).unwrap();
        let a = f("a.png", png(grey8.into()));
        let b = f("b.png", png(rgb.into()));
        let c = f("c.png", png(image::DynamicImage::ImageLuma16(grey16)));
        assert!(pair_notes(("a.png", &a.info), ("a.png", &a.info)).is_empty());
        let n = pair_notes(("a.png", &a.info), ("b.png", &b.info));
        assert_eq!(n.len(), 1, "{n:?}");
        assert!(
            n[0].starts_with("b.png: colour frame converted to grey"),
            "{n:?}"
        );
        let n = pair_notes(("a.png", &a.info), ("c.png", &c.info));
        assert_eq!(n.len(), 1, "{n:?}");
        assert!(n[0].contains("a.png is 8-bit but c.png is 14-bit"), "{n:?}");
    }
}
