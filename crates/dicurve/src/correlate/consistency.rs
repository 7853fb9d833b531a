//! Checks of solved points against their neighbours and within themselves.
//!
//! [`consistency_pass`] compares every point with what its ok 8-neighbours predict: each
//! neighbour's displacement carried to the point by the trapezoid rule, with the mean of the
//! neighbour's own gradient and the neighbours' median gradient,
//! `u_pred = u_n − ½(∇u_n + ∇u_med) · (x_n − x)`. The rule is exact for a quadratic field (its
//! error is third order in the step), so a field that curves over the step, such as a short
//! sinusoid, is not mistaken for a wrong match; a straight extrapolation
//! `u_n − ∇u_med · (x_n − x)` is off by `½ u'' step²`, which passes 0.25 px at a step of 7 px
//! where a 0.5 px sinusoid is shorter than about 40 px. A point farther than `max_mismatch` px (in u or v) from
//! the median prediction, or a failed point next to ok ones, is re-solved from the prediction
//! closest to the median and kept only if it then agrees; an ok point none of whose tried
//! neighbours converged becomes `inconsistent`. The pass is Jacobi-style (it reads only the
//! points before the pass), so its result does not depend on the thread count; [`dilate8`]
//! gives the points a second pass must look at again.
//!
//! [`quadrants_agree`] checks the ZNCC of each quadrant of a solved subset whose texture is
//! uneven, against the noise-derived threshold of that quadrant.

use super::context::Ctx;
use super::result::SolverStats;
use super::uncertainty;
use super::worker::Worker;
use crate::field::{Grid, Point, Status, Warp};
use crate::image::interp::Kernel;
use rayon::prelude::*;

/// One point's check: the point, whether it changed, `[solves, iterations]`, and the IC-GN
/// seconds with the re-solve's residual ratio ([`super::residual_noise`]).
type Checked = (Point, bool, [usize; 2], (f64, Option<f64>));

/// One Jacobi-style pass: checks every point (only those set in `only`, when given) against
/// its 8-neighbours' predictions; returns the new points, which of them changed, and the
/// solver work.
pub(super) fn consistency_pass(
    ctx: &Ctx,
    points: &[Point],
    only: Option<&[bool]>,
) -> (Vec<Point>, Vec<bool>, SolverStats) {
    let grid = ctx.grid;
    let tol = ctx.opts.max_mismatch;
    let results: Vec<Checked> = (0..points.len())
        .into_par_iter()
        .map_init(
            || Worker::new(ctx),
            |worker, k| {
                let p = points[k];
                if only.is_some_and(|o| !o[k]) {
                    return (p, false, [0, 0], (0.0, None));
                }
                let retry = matches!(
                    p.status,
                    Status::Ok | Status::Diverged | Status::LowCorrelation | Status::Unreached
                );
                if !retry {
                    return (p, false, [0, 0], (0.0, None));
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
                            let (ox, oy) = ctx.offset(k, b as usize * grid.nx + a as usize);
                            nbs[count] = (q.warp, ox, oy);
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
                        return (
                            Point::invalid(Status::Inconsistent),
                            true,
                            [0, 0],
                            (0.0, None),
                        );
                    }
                    return (p, false, [0, 0], (0.0, None));
                }
                let nbs = &nbs[..count];
                let mut buf = [0.0f64; 8];
                // predictions integrate from each neighbour with the mean of its own gradient
                // and the neighbours' median gradient (trapezoid rule: exact to second order in
                // the offset, so a curved field does not trip the check; the median keeps one
                // neighbour's wrong gradient from deciding)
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
                            u: w.u - 0.5 * ((w.ux + gux) * ox + (w.uy + guy) * oy),
                            v: w.v - 0.5 * ((w.vx + gvx) * ox + (w.vy + gvy) * oy),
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
                    return (p, false, [0, 0], (0.0, None));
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
                let before = (worker.work.icgn_cpu_s, worker.work.residuals.len());
                let q = worker.solve(ctx, k, guess);
                let spent = worker.work.icgn_cpu_s - before.0;
                let residual = worker.work.residuals.get(before.1).map(|r| r.1);
                let work = [1, q.iterations as usize];
                if q.is_ok() && agrees(&q.warp) {
                    (q, true, work, (spent, residual))
                } else if p.is_ok() {
                    (
                        Point::invalid(Status::Inconsistent),
                        true,
                        work,
                        (spent, residual),
                    )
                } else {
                    (p, false, work, (spent, residual))
                }
            },
        )
        .collect();
    let changed = results.iter().map(|r| r.1).collect();
    let stats = SolverStats {
        solves: results.iter().map(|r| r.2[0]).sum(),
        iterations: results.iter().map(|r| r.2[1]).sum(),
        icgn_cpu_s: results.iter().map(|r| r.3 .0).sum(),
        residuals: results
            .iter()
            .enumerate()
            .filter_map(|(k, r)| r.3 .1.map(|q| (k, q)))
            .collect(),
        ..Default::default()
    };
    (results.into_iter().map(|r| r.0).collect(), changed, stats)
}

/// Grid points that are set in `marks` or have a set 8-neighbour.
pub(super) fn dilate8(grid: &Grid, marks: &[bool]) -> Vec<bool> {
    let (nx, ny) = (grid.nx, grid.ny);
    (0..marks.len())
        .map(|k| {
            let (i, j) = (k % nx, k / nx);
            (j.saturating_sub(1)..(j + 2).min(ny))
                .any(|b| (i.saturating_sub(1)..(i + 2).min(nx)).any(|a| marks[b * nx + a]))
        })
        .collect()
}

/// Median of a small slice of finite values (sorted in place by insertion, which is what the
/// at most 8 values of a neighbourhood want; the mean of the two middle values for an even
/// count).
///
/// Not [`crate::stats::median`]: that one drops non-finite values, returns NaN for none, orders
/// −0 before +0 (`total_cmp`) and takes an owned `Vec`; this one keeps every value in place,
/// treats ±0 as equal (the first stays first) and allocates nothing, which the per-point
/// consistency check wants. An empty slice is a caller's error (it panics).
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

/// Quadrant check of a solved point with uneven texture ([`super::precheck::precheck`]). Such
/// a subset (e.g. one straddling the edge of a plain region) can match a compromise of two
/// motions with a high overall ZNCC, so the ZNCC of each quadrant (centre row and column
/// excluded) at the solved warp must also reach the threshold.
pub(super) fn quadrants_agree(ctx: &Ctx, k: usize, point: &Point) -> bool {
    let (cx, cy) = ctx.centre(k);
    let p = &point.warp;
    let h = (usize::from(point.subset_px) / 2).max(ctx.opts.subset / 2) as i64;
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
