//! Reliability-guided propagation (Pan 2009) over a rectangle of grid points.
//!
//! A max-heap holds solved points by ZNCC (ties: lower index first, so the order is
//! deterministic). The best one hands its warp, extrapolated to the neighbour
//! ([`crate::field::Warp::shifted`]), to each unsolved 4-neighbour as the starting guess; a
//! neighbour that solves joins the heap. When the heap runs dry, a new seed is tried (FFT
//! cross-correlation, [`super::fftcc`]) at the pending point nearest the rectangle's centre,
//! at most 12 seed tries per rectangle. A seed stands when a subset about twice as large
//! confirms its match ([`Worker::seed`]), or, where that one cannot judge, when at least
//! [`NEIGHBOURS_TO_CONFIRM`] of its pending 4-neighbours (all of them, when fewer are
//! pending) solve from it and agree. Failed points are retried from other neighbours up to
//! [`MAX_TRIES`] times within their tile; the global fill (no seeds) only reaches points no
//! tile reached.

use super::context::Ctx;
use super::worker::{Confirmation, Worker, NEIGHBOURS_TO_CONFIRM, SEED_AGREEMENT};
use crate::field::{Field, Grid, Point, Status};
use std::collections::BinaryHeap;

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
pub(super) enum Slot {
    /// Not yet tried (and allowed to be).
    Pending,
    /// Tried `n` times and failed with status.
    Failed(Status, u8),
    /// Excluded before solving.
    Blocked(Status),
    /// Solved (ok).
    Done(Point),
}

/// Tries of a point (from different neighbours) before it stays failed, within a tile.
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
pub(super) fn propagate(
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
                let (ox, oy) = ctx.offset(k, nb);
                let p = worker.solve(ctx, nb, src.warp.shifted(ox, oy));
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
            let Some((p, c)) = worker.seed(ctx, k) else {
                continue;
            };
            // an undecided seed stands only when its neighbours solve from it and agree
            if c == Confirmation::Undecided {
                let mut solved: Vec<(usize, Point)> = Vec::new();
                let mut open = 0;
                for nb in neighbours4(&ctx.grid, k, rect) {
                    if !matches!(slots[loc(nb)], Slot::Pending) {
                        continue;
                    }
                    open += 1;
                    let (ox, oy) = ctx.offset(k, nb);
                    let want = p.warp.shifted(ox, oy);
                    let q = worker.solve(ctx, nb, want);
                    let agrees = (q.warp.u - want.u).abs() <= SEED_AGREEMENT
                        && (q.warp.v - want.v).abs() <= SEED_AGREEMENT;
                    if q.is_ok() && agrees {
                        solved.push((nb, q));
                    }
                }
                // (a seed with fewer open neighbours, down to none on a one-point grid,
                // needs only those)
                if solved.len() < NEIGHBOURS_TO_CONFIRM.min(open) {
                    continue;
                }
                for (nb, q) in solved {
                    slots[loc(nb)] = Slot::Done(q);
                    heap.push(Entry(q.zncc, nb));
                }
            }
            slots[loc(k)] = Slot::Done(p);
            heap.push(Entry(p.zncc, k));
            seeded = true;
            break;
        }
        if !seeded {
            break;
        }
    }
}

/// The slot of a point solved to `p` at its `tries`-th try.
fn record(p: Point, tries: u8) -> Slot {
    if p.is_ok() {
        Slot::Done(p)
    } else {
        Slot::Failed(p.status, tries)
    }
}
