//! An FE displacement field on a regular lattice, as the virtual DIC renders it
//! ([`super::virtual_dic`]).
//!
//! The table gives `x, y, u, v` in mm at the nodes of a regular lattice (every combination of its
//! distinct x and y values once, in any row order; lattice spacing even to 1e-6 of itself), in
//! the image's directions (x right, y down) with the FE origin at image pixel `origin_px`. In
//! px: `X = origin + x·s`, `u_px = u·s` (s px/mm). Between nodes the displacement is bilinear
//! (its gradient constant along each cell edge direction); outside the lattice the nearest
//! node's cell is extended (the value is clamped to the lattice's border). The inverse map for
//! rendering, `X + u(X) = x`, is found by Newton's method from `X₀ = x − u(x)` as for the closed
//! forms ([`super::fe_displacement::newton_inverse`]). Nodes off a lattice are a
//! [`super::nodal_field::NodalField`].

use crate::error::{Error, Result};
use crate::strain::kinematics::Gradient;

/// A gridded FE displacement field in px (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct GriddedField {
    x0: f64,
    y0: f64,
    dx: f64,
    dy: f64,
    nx: usize,
    ny: usize,
    /// (u, v) px per node, row-major over y then x.
    uv: Vec<[f64; 2]>,
}

/// The distinct values of a coordinate, sorted, and their even spacing.
fn lattice_axis(values: &mut Vec<f64>, what: &str) -> Result<(f64, f64, usize)> {
    values.sort_by(f64::total_cmp);
    values.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * (1.0 + b.abs()));
    if values.len() < 2 {
        return Err(Error::param(format!(
            "FE field: fewer than 2 distinct {what} values"
        )));
    }
    let step = (values[values.len() - 1] - values[0]) / (values.len() - 1) as f64;
    for (k, v) in values.iter().enumerate() {
        if (v - (values[0] + step * k as f64)).abs() > 1e-6 * step {
            return Err(Error::param(format!(
                "FE field: the {what} values are not evenly spaced (a regular lattice is needed \
                 here; scattered nodes are read as a nodal field)"
            )));
        }
    }
    Ok((values[0], step, values.len()))
}

impl GriddedField {
    /// The field of `rows` = `[x, y, u, v]` mm at scale `px_per_mm` with the FE origin at image
    /// pixel `origin_px` (module docs).
    pub fn from_rows(rows: &[[f64; 4]], px_per_mm: f64, origin_px: [f64; 2]) -> Result<Self> {
        if !(px_per_mm.is_finite() && px_per_mm > 0.0) {
            return Err(Error::param("FE field: the scale must be finite and > 0"));
        }
        if rows.iter().any(|r| r.iter().any(|v| !v.is_finite())) {
            return Err(Error::param(
                "FE field: a row has a value that is not finite",
            ));
        }
        let (x0, dx, nx) = lattice_axis(&mut rows.iter().map(|r| r[0]).collect(), "x")?;
        let (y0, dy, ny) = lattice_axis(&mut rows.iter().map(|r| r[1]).collect(), "y")?;
        if nx * ny != rows.len() {
            return Err(Error::param(format!(
                "FE field: {} rows for a lattice of {nx} x {ny} nodes",
                rows.len()
            )));
        }
        let mut uv = vec![[f64::NAN; 2]; nx * ny];
        for r in rows {
            let i = ((r[0] - x0) / dx).round() as usize;
            let j = ((r[1] - y0) / dy).round() as usize;
            let k = j * nx + i;
            if uv[k][0].is_finite() {
                return Err(Error::param(format!(
                    "FE field: the node ({}, {}) mm is given twice",
                    r[0], r[1]
                )));
            }
            uv[k] = [r[2] * px_per_mm, r[3] * px_per_mm];
        }
        Ok(GriddedField {
            x0: origin_px[0] + x0 * px_per_mm,
            y0: origin_px[1] + y0 * px_per_mm,
            dx: dx * px_per_mm,
            dy: dy * px_per_mm,
            nx,
            ny,
            uv,
        })
    }

    /// The cell of point (x, y) px and the fractions within it (clamped to the lattice).
    fn cell(&self, x: f64, y: f64) -> (usize, usize, f64, f64) {
        let gx = ((x - self.x0) / self.dx).clamp(0.0, (self.nx - 1) as f64);
        let gy = ((y - self.y0) / self.dy).clamp(0.0, (self.ny - 1) as f64);
        let i = (gx.floor() as usize).min(self.nx - 2);
        let j = (gy.floor() as usize).min(self.ny - 2);
        (i, j, gx - i as f64, gy - j as f64)
    }

    /// Displacement (u, v) px at reference point (x, y) px.
    pub fn displacement(&self, x: f64, y: f64) -> [f64; 2] {
        let (i, j, fx, fy) = self.cell(x, y);
        let at = |i: usize, j: usize| self.uv[j * self.nx + i];
        let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
        std::array::from_fn(|k| {
            (1.0 - fy) * ((1.0 - fx) * a[k] + fx * b[k]) + fy * ((1.0 - fx) * c[k] + fx * d[k])
        })
    }

    /// The displacement gradient at (x, y) px (of the bilinear cell; 0 across a clamped border).
    pub fn gradient(&self, x: f64, y: f64) -> Gradient {
        let (i, j, fx, fy) = self.cell(x, y);
        let at = |i: usize, j: usize| self.uv[j * self.nx + i];
        let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
        let inside_x = x >= self.x0 && x <= self.x0 + self.dx * (self.nx - 1) as f64;
        let inside_y = y >= self.y0 && y <= self.y0 + self.dy * (self.ny - 1) as f64;
        let ddx = |k: usize| {
            if inside_x {
                ((1.0 - fy) * (b[k] - a[k]) + fy * (d[k] - c[k])) / self.dx
            } else {
                0.0
            }
        };
        let ddy = |k: usize| {
            if inside_y {
                ((1.0 - fx) * (c[k] - a[k]) + fx * (d[k] - b[k])) / self.dy
            } else {
                0.0
            }
        };
        Gradient {
            ux: ddx(0),
            uy: ddy(0),
            vx: ddx(1),
            vy: ddy(1),
        }
    }

    /// The reference point X (px) that image point (x, y) shows after the deformation:
    /// `X + u(X) = (x, y)` by Newton's method (module docs).
    pub fn inverse(&self, x: f64, y: f64) -> Result<[f64; 2]> {
        super::fe_displacement::newton_inverse(
            |x, y| self.displacement(x, y),
            |x, y| self.gradient(x, y),
            x,
            y,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_read_in_any_order_and_interpolates_bilinear_fields_exactly() {
        let mut rows = Vec::new();
        for j in (0..6).rev() {
            for i in 0..5 {
                let (x, y) = (0.5 * i as f64 - 1.0, 0.25 * j as f64);
                // u, v bilinear in x, y (mm)
                rows.push([x, y, 0.01 * x + 0.002 * x * y, -0.02 * y + 0.003 * x]);
            }
        }
        let f = GriddedField::from_rows(&rows, 20.0, [100.0, 50.0]).unwrap();
        // at pixel (100 + 20 x, 50 + 20 y)
        for (x, y) in [(-0.8, 0.1), (0.3, 1.2), (0.99, 0.6)] {
            let [u, v] = f.displacement(100.0 + 20.0 * x, 50.0 + 20.0 * y);
            assert!((u - 20.0 * (0.01 * x + 0.002 * x * y)).abs() < 1e-12, "{u}");
            assert!((v - 20.0 * (-0.02 * y + 0.003 * x)).abs() < 1e-12, "{v}");
            let g = f.gradient(100.0 + 20.0 * x, 50.0 + 20.0 * y);
            assert!((g.ux - (0.01 + 0.002 * y)).abs() < 1e-12);
            assert!((g.vy + 0.02).abs() < 1e-12 && (g.vx - 0.003).abs() < 1e-12);
            let px = [100.0 + 20.0 * x, 50.0 + 20.0 * y];
            let [u, v] = f.displacement(px[0], px[1]);
            let back = f.inverse(px[0] + u, px[1] + v).unwrap();
            assert!((back[0] - px[0]).abs() < 1e-8 && (back[1] - px[1]).abs() < 1e-8);
        }
        // a missing node, an uneven axis, a duplicate, a NaN
        assert!(GriddedField::from_rows(&rows[1..], 20.0, [0.0, 0.0]).is_err());
        let mut uneven = rows.clone();
        for r in uneven.iter_mut().filter(|r| r[0] == 1.0) {
            r[0] = 1.1;
        }
        assert!(GriddedField::from_rows(&uneven, 20.0, [0.0, 0.0]).is_err());
        let mut dup = rows.clone();
        dup[3] = dup[4];
        assert!(GriddedField::from_rows(&dup, 20.0, [0.0, 0.0]).is_err());
        let mut nan = rows.clone();
        nan[2][3] = f64::NAN;
        assert!(GriddedField::from_rows(&nan, 20.0, [0.0, 0.0]).is_err());
    }
}
