//! Displacement fields made and read by the tests and benches: an ok point carrying a given
//! warp (ZNCC 1, no iterations, no σ), a field from a function of the grid position, the exact
//! warp of an analytic deformation, the points of a strain window, a one-line status summary
//! and a bit-for-bit comparison of two fields.

#![allow(dead_code)]

use dicurve::field::{Field, Grid, Point, Status, Warp};
use dicurve::synth::Deformation;

/// An ok point with `warp`, ZNCC 1, 0 iterations and σ_u = σ_v = NaN (what a starting field or
/// a made-up field holds).
pub fn ok_point(warp: Warp) -> Point {
    Point::from_warp(warp)
}

/// The field on `grid` whose point at pixel (x, y) is `f(x, y)`, the points taken in grid order.
pub fn field_from(grid: Grid, mut f: impl FnMut(f64, f64) -> Point) -> Field {
    let points = (0..grid.len())
        .map(|k| {
            let (x, y) = grid.position_of(k);
            f(x as f64, y as f64)
        })
        .collect();
    Field { grid, points }
}

/// The exact warp of `d` at (x, y): its displacement and displacement gradient.
pub fn exact_warp(d: &Deformation, x: f64, y: f64) -> Warp {
    let [u, v] = d.displacement(x, y);
    let g = d.gradient(x, y);
    Warp {
        u,
        ux: g.ux,
        uy: g.uy,
        v,
        vx: g.vx,
        vy: g.vy,
    }
}

/// The ok points of the `w x w` window (grid units) around grid point (i, j), row by row: their
/// offsets (di, dj) from (i, j) and the point.
pub fn window_points(field: &Field, i: usize, j: usize, w: usize) -> Vec<(i64, i64, Point)> {
    let g = field.grid;
    let h = (w / 2) as i64;
    let mut out = Vec::new();
    for dj in -h..=h {
        for di in -h..=h {
            let (x, y) = (i as i64 + di, j as i64 + dj);
            if x < 0 || y < 0 || x >= g.nx as i64 || y >= g.ny as i64 {
                continue;
            }
            let p = field.points[y as usize * g.nx + x as usize];
            if p.is_ok() {
                out.push((di, dj, p));
            }
        }
    }
    out
}

/// The statuses present in `f` with their counts, as `name:count` words.
pub fn status_line(f: &Field) -> String {
    f.status_counts()
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(s, n)| format!("{}:{n}", s.name()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Every bit of a point (warp, ZNCC, predicted σ, iterations, status, subset side).
pub fn point_bits(p: &Point) -> ([u64; 9], u32, Status, u16) {
    let w = p.warp;
    (
        [
            w.u, w.ux, w.uy, w.v, w.vx, w.vy, p.zncc, p.sigma_u, p.sigma_v,
        ]
        .map(f64::to_bits),
        p.iterations,
        p.status,
        p.subset_px,
    )
}

/// The first point where two fields on the same grid differ in any bit of [`point_bits`].
pub fn first_difference(a: &Field, b: &Field) -> Option<usize> {
    assert_eq!(a.grid, b.grid);
    (0..a.points.len()).find(|&k| point_bits(&a.points[k]) != point_bits(&b.points[k]))
}
