//! The part of a measurement that a line profile depends on, and what levelling needs of it.
//!
//! A profile station is the band mean of bilinear samples of a strain that each grid point fits
//! over a `w x w` window of its neighbours, so the profile along a line of band width `W`
//! depends on the grid points within `W/2 + (h + 1)·step` of the line (`h = (w − 1)/2`, the extra
//! point for the bilinear corners): the **region**, the grid points in the bounding box of that
//! band ([`region`]). A strain computed on the region alone equals the strain of the whole field
//! at every point the profile reads, since each of those windows lies inside it (or is cut by
//! the field's own edge, where the region stops too).
//!
//! A [`Footprint`] records, per region point, the side of the subset it was measured with (0 =
//! not measured): a levelled FE profile ([`super::levelling`]) is computed on exactly these
//! points with exactly these subsets, so that partial strain windows, holes and grown subsets
//! are the same in the levelled profile as in the measured one. It is stored run-length
//! encoded, `[count, side]` pairs in row-major order (a few pairs for a typical band).

use crate::field::{Field, Grid};
use crate::strain::profile::ProfileLine;
use serde::{Deserialize, Serialize};

/// The sub-grid of `grid` (and its first column and row in `grid`) holding every point the
/// profile along `line` reads through a strain window of `window` points (module docs); `None`
/// when the band misses the grid.
pub fn region(grid: &Grid, line: &ProfileLine, window: usize) -> Option<(Grid, usize, usize)> {
    if grid.is_empty() || grid.step == 0 {
        return None;
    }
    let (tx, ty) = line.direction();
    if !(tx.is_finite() && ty.is_finite()) {
        return None;
    }
    let half = 0.5 * line.width.max(0.0);
    let (nx, ny) = (-ty * half, tx * half);
    let s = grid.step as f64;
    let margin = ((window.max(1) - 1) / 2 + 1) as f64 * s;
    let xs = [
        line.from.0 + nx,
        line.from.0 - nx,
        line.to.0 + nx,
        line.to.0 - nx,
    ];
    let ys = [
        line.from.1 + ny,
        line.from.1 - ny,
        line.to.1 + ny,
        line.to.1 - ny,
    ];
    let fold = |v: &[f64; 4], f: fn(f64, f64) -> f64| v.iter().copied().fold(v[0], f);
    let (x_lo, x_hi) = (fold(&xs, f64::min) - margin, fold(&xs, f64::max) + margin);
    let (y_lo, y_hi) = (fold(&ys, f64::min) - margin, fold(&ys, f64::max) + margin);
    let index = |p: f64, o: usize, n: usize| -> f64 { ((p - o as f64) / s).clamp(-1.0, n as f64) };
    let (i0, i1) = (
        index(x_lo, grid.x0, grid.nx).floor(),
        index(x_hi, grid.x0, grid.nx).ceil(),
    );
    let (j0, j1) = (
        index(y_lo, grid.y0, grid.ny).floor(),
        index(y_hi, grid.y0, grid.ny).ceil(),
    );
    let (i0, j0) = (i0.max(0.0) as usize, j0.max(0.0) as usize);
    let (i1, j1) = (
        (i1 as i64).min(grid.nx as i64 - 1),
        (j1 as i64).min(grid.ny as i64 - 1),
    );
    if i1 < i0 as i64 || j1 < j0 as i64 {
        return None;
    }
    let (i1, j1) = (i1 as usize, j1 as usize);
    let sub = Grid {
        x0: grid.x0 + i0 * grid.step,
        y0: grid.y0 + j0 * grid.step,
        step: grid.step,
        nx: i1 - i0 + 1,
        ny: j1 - j0 + 1,
    };
    Some((sub, i0, j0))
}

/// The points of `field` on the sub-grid `sub` that starts at column `i0`, row `j0`.
pub fn crop(field: &Field, sub: &Grid, i0: usize, j0: usize) -> Field {
    let g = field.grid;
    let points = (0..sub.ny)
        .flat_map(|j| (0..sub.nx).map(move |i| (j0 + j) * g.nx + i0 + i))
        .map(|k| field.points[k])
        .collect();
    Field { grid: *sub, points }
}

/// Which region points were measured, and with which subset side (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// The region (a sub-grid of the measurement's grid).
    pub grid: Grid,
    /// `[count, subset side px]` runs over the region's points, row-major; side 0 = not
    /// measured.
    pub runs: Vec<[u32; 2]>,
}

impl Footprint {
    /// The footprint of `field` for the profile along `line` with a strain window of `window`
    /// points; `None` when the band misses the grid. A measured point whose subset side is not
    /// known (0) counts with `default_subset`.
    pub fn of(
        field: &Field,
        line: &ProfileLine,
        window: usize,
        default_subset: usize,
    ) -> Option<Footprint> {
        let (sub, i0, j0) = region(&field.grid, line, window)?;
        let part = crop(field, &sub, i0, j0);
        let sides = part.points.iter().map(|p| {
            if !p.is_ok() {
                0
            } else if p.subset_px > 0 {
                u32::from(p.subset_px)
            } else {
                default_subset as u32
            }
        });
        let mut runs: Vec<[u32; 2]> = Vec::new();
        for s in sides {
            match runs.last_mut() {
                Some(r) if r[1] == s => r[0] += 1,
                _ => runs.push([1, s]),
            }
        }
        Some(Footprint { grid: sub, runs })
    }

    /// The subset side of every region point (0 = not measured), row-major; `None` when the
    /// runs do not add up to the region's size (a damaged record).
    pub fn sides(&self) -> Option<Vec<usize>> {
        let mut out = Vec::with_capacity(self.grid.len());
        for &[n, s] in &self.runs {
            if out.len() + n as usize > self.grid.len() {
                return None;
            }
            out.extend(std::iter::repeat_n(s as usize, n as usize));
        }
        (out.len() == self.grid.len()).then_some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Point, Status, Warp};

    fn field() -> Field {
        let grid = Grid {
            x0: 10,
            y0: 10,
            step: 5,
            nx: 40,
            ny: 60,
        };
        let points = (0..grid.len())
            .map(|k| {
                if k % 97 == 3 {
                    Point::invalid(Status::Diverged)
                } else {
                    let mut p = Point::from_warp(Warp::translation(k as f64, 0.0));
                    p.subset_px = if k % 50 == 0 { 21 } else { 15 };
                    p
                }
            })
            .collect();
        Field { grid, points }
    }

    #[test]
    fn region_holds_the_band_and_the_window_reach_and_crop_keeps_values() {
        let f = field();
        let line = ProfileLine {
            from: (100.0, 60.0),
            to: (100.0, 200.0),
            width: 20.0,
        };
        let (sub, i0, j0) = region(&f.grid, &line, 5).unwrap();
        // x from 90 − 15 to 110 + 15 → columns (75 − 10)/5 = 13 .. (125 − 10)/5 = 23
        assert_eq!((i0, sub.nx), (13, 11));
        // y from 60 − 15 = 45 → row 7, to 215 → row 41
        assert_eq!((j0, sub.ny), (7, 35));
        assert_eq!((sub.x0, sub.y0), (10 + 13 * 5, 10 + 7 * 5));
        let c = crop(&f, &sub, i0, j0);
        for (k, p) in c.points.iter().enumerate() {
            let (x, y) = sub.position_of(k);
            let kk = ((y - 10) / 5) * 40 + (x - 10) / 5;
            assert_eq!(p.warp.u.to_bits(), f.points[kk].warp.u.to_bits());
            assert_eq!(
                (p.status, p.subset_px),
                (f.points[kk].status, f.points[kk].subset_px)
            );
        }
        // a band that leaves the grid is clipped to it; one outside it is none
        let edge = ProfileLine {
            from: (12.0, 12.0),
            to: (12.0, 400.0),
            width: 0.0,
        };
        let (sub, i0, j0) = region(&f.grid, &edge, 5).unwrap();
        assert_eq!((i0, j0, sub.ny), (0, 0, 60));
        let far = ProfileLine {
            from: (1000.0, 12.0),
            to: (1000.0, 40.0),
            width: 0.0,
        };
        assert!(region(&f.grid, &far, 5).is_none());
    }

    #[test]
    fn footprint_runs_round_trip_the_sides() {
        let f = field();
        let line = ProfileLine {
            from: (50.0, 20.0),
            to: (150.0, 250.0),
            width: 30.0,
        };
        let fp = Footprint::of(&f, &line, 5, 15).unwrap();
        let (sub, i0, j0) = region(&f.grid, &line, 5).unwrap();
        let want: Vec<usize> = crop(&f, &sub, i0, j0)
            .points
            .iter()
            .map(|p| if p.is_ok() { p.subset_px as usize } else { 0 })
            .collect();
        assert!(want.contains(&0) && want.contains(&21));
        assert_eq!(fp.sides().unwrap(), want);
        assert!(fp.runs.len() < want.len() / 2);
        let mut bad = fp.clone();
        bad.runs.push([1, 15]);
        assert!(bad.sides().is_none());
    }
}
