//! An FE displacement field as the virtual DIC takes it ([`super::virtual_dic`]): on a regular
//! lattice ([`super::fe_field::GriddedField`], bilinear per cell) or at scattered nodes
//! ([`super::nodal_field::NodalField`], linear per Delaunay triangle).
//!
//! [`FeDisplacement::from_rows`] takes the rows `x, y, u, v` (mm) of a table: when their nodes
//! form a regular lattice (every combination of the distinct x and y values once, each axis
//! evenly spaced to 1e-6 of its step) the field is gridded, otherwise nodal. Both agree exactly
//! where both are linear: on an affine field, and along the lattice lines (on which bilinear
//! interpolation is linear between nodes, and which are edges of the lattice's Delaunay
//! triangulation); inside a cell they differ by the bilinear term.
//!
//! The inverse map for rendering, the reference point X that image point x shows,
//! `X + u(X) = x`, is found by Newton's method from `X₀ = x − u(x)` with the field's own
//! gradient, as for the closed forms ([`crate::synth::deform`]): at most 50 steps, converged
//! when the residual is below 1e-10 px, refused (an error) when `det(I + ∇u) ≤ 0.05` (the field
//! folds the image) or the residual stays above 1e-6 px.

use super::fe_field::GriddedField;
use super::nodal_field::NodalField;
use crate::error::{Error, Result};
use crate::strain::kinematics::Gradient;

/// A gridded or nodal FE displacement field in px (module docs).
#[derive(Clone, Debug)]
pub enum FeDisplacement {
    /// On a regular lattice, bilinear.
    Gridded(GriddedField),
    /// At scattered nodes, linear per triangle.
    Nodal(NodalField),
}

impl FeDisplacement {
    /// The field of `rows` = `[x, y, u, v]` mm at scale `px_per_mm` with the FE origin at image
    /// pixel `origin_px`: gridded when the nodes form a regular lattice, else nodal (module
    /// docs).
    pub fn from_rows(rows: &[[f64; 4]], px_per_mm: f64, origin_px: [f64; 2]) -> Result<Self> {
        match GriddedField::from_rows(rows, px_per_mm, origin_px) {
            Ok(g) => Ok(FeDisplacement::Gridded(g)),
            Err(_) => Ok(FeDisplacement::Nodal(NodalField::from_rows(
                rows, px_per_mm, origin_px,
            )?)),
        }
    }

    /// "gridded" or "nodal".
    pub fn kind(&self) -> &'static str {
        match self {
            FeDisplacement::Gridded(_) => "gridded",
            FeDisplacement::Nodal(_) => "nodal",
        }
    }

    /// Displacement (u, v) px at reference point (x, y) px.
    pub fn displacement(&self, x: f64, y: f64) -> [f64; 2] {
        match self {
            FeDisplacement::Gridded(g) => g.displacement(x, y),
            FeDisplacement::Nodal(n) => n.displacement(x, y),
        }
    }

    /// The displacement gradient at (x, y) px.
    pub fn gradient(&self, x: f64, y: f64) -> Gradient {
        match self {
            FeDisplacement::Gridded(g) => g.gradient(x, y),
            FeDisplacement::Nodal(n) => n.gradient(x, y),
        }
    }

    /// The reference point X (px) that image point (x, y) shows after the deformation (module
    /// docs).
    pub fn inverse(&self, x: f64, y: f64) -> Result<[f64; 2]> {
        newton_inverse(
            |x, y| self.displacement(x, y),
            |x, y| self.gradient(x, y),
            x,
            y,
        )
    }
}

impl From<GriddedField> for FeDisplacement {
    fn from(g: GriddedField) -> Self {
        FeDisplacement::Gridded(g)
    }
}

impl From<NodalField> for FeDisplacement {
    fn from(n: NodalField) -> Self {
        FeDisplacement::Nodal(n)
    }
}

/// `X` with `X + u(X) = (x, y)` for the displacement `u` with gradient `grad` (module docs).
pub(crate) fn newton_inverse(
    u: impl Fn(f64, f64) -> [f64; 2],
    grad: impl Fn(f64, f64) -> Gradient,
    x: f64,
    y: f64,
) -> Result<[f64; 2]> {
    let [u0, v0] = u(x, y);
    let mut p = [x - u0, y - v0];
    for _ in 0..50 {
        let [du, dv] = u(p[0], p[1]);
        let (fx, fy) = (p[0] + du - x, p[1] + dv - y);
        if (fx * fx + fy * fy).sqrt() < 1e-10 {
            return Ok(p);
        }
        let g = grad(p[0], p[1]);
        let (a, b, c, d) = (1.0 + g.ux, g.uy, g.vx, 1.0 + g.vy);
        let det = a * d - b * c;
        if !(det > 0.05) {
            break;
        }
        p[0] -= (d * fx - b * fy) / det;
        p[1] -= (a * fy - c * fx) / det;
    }
    let [du, dv] = u(p[0], p[1]);
    let res = ((p[0] + du - x).powi(2) + (p[1] + dv - y).powi(2)).sqrt();
    if res < 1e-6 {
        Ok(p)
    } else {
        Err(Error::Measurement(format!(
            "FE field: the inverse map does not converge at ({x:.1}, {y:.1}) px (the field \
             folds the image or moves more than it can be followed)"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lattice given as nodes: the same values as the gridded path at the nodes and along
    /// the lattice lines for any field, everywhere for an affine one; the inverse maps agree
    /// where the values do.
    #[test]
    fn a_lattice_as_nodes_reads_as_the_gridded_field_where_both_are_linear() {
        let lattice = |f: &dyn Fn(f64, f64) -> [f64; 2]| -> Vec<[f64; 4]> {
            let mut rows = Vec::new();
            for j in 0..7 {
                for i in 0..9 {
                    let (x, y) = (0.5 * i as f64 - 2.0, 0.25 * j as f64 + 0.1);
                    let [u, v] = f(x, y);
                    rows.push([x, y, u, v]);
                }
            }
            rows
        };
        let (s, o) = (20.0, [100.0, 50.0]);
        // a curved field: bilinear and linear-per-triangle agree on the lattice lines only
        let curved = |x: f64, y: f64| {
            [
                0.01 * x * x - 0.003 * y,
                0.02 * (3.0 * y).sin() + 0.004 * x * y,
            ]
        };
        let rows = lattice(&curved);
        let g = FeDisplacement::from_rows(&rows, s, o).unwrap();
        let n = FeDisplacement::Nodal(NodalField::from_rows(&rows, s, o).unwrap());
        assert_eq!((g.kind(), n.kind()), ("gridded", "nodal"));
        let px = |x: f64, y: f64| (o[0] + s * x, o[1] + s * y);
        let mut worst_inside: f64 = 0.0;
        for k in 0..=80 {
            let t = k as f64 / 80.0;
            // along a horizontal and a vertical lattice line, and through cell interiors
            for (x, y, on_line) in [
                (-2.0 + 4.0 * t, 0.1 + 0.25 * 3.0, true),
                (-2.0 + 0.5 * 5.0, 0.1 + 1.5 * t, true),
                (-2.0 + 4.0 * t, 0.1 + 1.5 * t * 0.999 + 0.0001, false),
            ] {
                let (a, b) = px(x, y);
                let (dg, dn) = (g.displacement(a, b), n.displacement(a, b));
                let diff = (dg[0] - dn[0]).abs().max((dg[1] - dn[1]).abs());
                if on_line {
                    assert!(diff < 1e-12, "({x}, {y}): {dg:?} {dn:?}");
                } else {
                    worst_inside = worst_inside.max(diff);
                }
            }
        }
        // inside the cells the bilinear term shows: the test can tell the two apart
        assert!(worst_inside > 1e-4, "{worst_inside}");
        // an affine field: the same everywhere, outside the lattice too, and the same inverse
        let affine = |x: f64, y: f64| [0.01 + 0.004 * x - 0.002 * y, -0.03 + 0.001 * x + 0.006 * y];
        let rows = lattice(&affine);
        let g = FeDisplacement::from_rows(&rows, s, o).unwrap();
        let n = FeDisplacement::Nodal(NodalField::from_rows(&rows, s, o).unwrap());
        for (x, y) in [(-1.93, 0.17), (0.31, 1.2), (1.99, 1.59), (0.3, 0.7)] {
            let (a, b) = px(x, y);
            let [u, v] = affine(x, y);
            for f in [&g, &n] {
                let d = f.displacement(a, b);
                assert!(
                    (d[0] - s * u).abs() < 1e-12 && (d[1] - s * v).abs() < 1e-12,
                    "{d:?}"
                );
                let gr = f.gradient(a, b);
                assert!((gr.ux - 0.004).abs() < 1e-13 && (gr.vy - 0.006).abs() < 1e-13);
                let back = f.inverse(a + d[0], b + d[1]).unwrap();
                assert!((back[0] - a).abs() < 1e-8 && (back[1] - b).abs() < 1e-8);
            }
        }
        // beyond the lattice both clamp to the border's value
        for (a, b) in [(30.0, 60.0), (200.0, 30.0), (150.0, 200.0)] {
            let (dg, dn) = (g.displacement(a, b), n.displacement(a, b));
            assert!((dg[0] - dn[0]).abs() < 1e-12 && (dg[1] - dn[1]).abs() < 1e-12);
        }
        // a lattice with one node gone is no lattice: nodal
        let f = FeDisplacement::from_rows(&rows[1..], s, o).unwrap();
        assert_eq!(f.kind(), "nodal");
    }
}
