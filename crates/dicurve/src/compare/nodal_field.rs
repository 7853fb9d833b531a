//! An FE displacement field at scattered nodes (an unstructured mesh, e.g. refined near a
//! stiffener), as the virtual DIC renders it ([`super::fe_displacement`]).
//!
//! The table gives `x, y, u, v` in mm at each node, in the image's directions (x right, y
//! down) with the FE origin at image pixel `origin_px`; in px `X = origin + x·s`,
//! `u_px = u·s` (s px/mm), as for the lattice ([`super::fe_field`]). The nodes are triangulated
//! (Delaunay, [`super::triangulation`]) and the displacement is **linear in each triangle**
//! (barycentric weights of its three nodes; its gradient constant per triangle), so an affine
//! field is reproduced exactly and the value at a node is the node's.
//!
//! **Outside the triangulated region** (the nodes' convex hull) a point takes the value at the
//! nearest point of the region's border: along an edge the edge's linear value, beyond a
//! corner the corner node's. The value is continuous across the border; the gradient there is
//! the border edge's derivative along the edge and 0 across it (0 beyond a corner). On a
//! rectangular hull this is the lattice's clamping to its border.
//!
//! Errors: a scale that is not finite and > 0, a non-finite value, fewer than 3 nodes, all
//! nodes on one line, two nodes closer than 1e-9 of the extent (named by their row, from 0).

use super::triangulation::Triangulation;
use crate::error::{Error, Result};
use crate::strain::kinematics::Gradient;

/// A nodal FE displacement field in px (module docs).
#[derive(Clone, Debug)]
pub struct NodalField {
    tri: Triangulation,
    /// (u, v) px per node.
    uv: Vec<[f64; 2]>,
    /// Per triangle `[u_x, u_y, v_x, v_y]`.
    grad: Vec<[f64; 4]>,
}

impl NodalField {
    /// The field of `rows` = `[x, y, u, v]` mm at scale `px_per_mm` with the FE origin at image
    /// pixel `origin_px` (module docs).
    pub fn from_rows(rows: &[[f64; 4]], px_per_mm: f64, origin_px: [f64; 2]) -> Result<Self> {
        if !(px_per_mm.is_finite() && px_per_mm > 0.0) {
            return Err(Error::param("FE field: the scale must be finite and > 0"));
        }
        if let Some(k) = rows.iter().position(|r| r.iter().any(|v| !v.is_finite())) {
            return Err(Error::param(format!(
                "FE field: row {k} has a value that is not finite"
            )));
        }
        let pts: Vec<[f64; 2]> = rows
            .iter()
            .map(|r| {
                [
                    origin_px[0] + r[0] * px_per_mm,
                    origin_px[1] + r[1] * px_per_mm,
                ]
            })
            .collect();
        let tri = Triangulation::named(&pts, "FE field", "row")?;
        let uv: Vec<[f64; 2]> = rows
            .iter()
            .map(|r| [r[2] * px_per_mm, r[3] * px_per_mm])
            .collect();
        let grad = tri
            .triangles()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| pts[k]);
                let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
                let det = e1[0] * e2[1] - e1[1] * e2[0];
                let d = |k: usize| {
                    let (d1, d2) = (uv[t[1]][k] - uv[t[0]][k], uv[t[2]][k] - uv[t[0]][k]);
                    // [e1; e2] · ∇f = [d1; d2]
                    [
                        (d1 * e2[1] - d2 * e1[1]) / det,
                        (e1[0] * d2 - e2[0] * d1) / det,
                    ]
                };
                let (gu, gv) = (d(0), d(1));
                [gu[0], gu[1], gv[0], gv[1]]
            })
            .collect();
        Ok(NodalField { tri, uv, grad })
    }

    /// Nodes in the field.
    pub fn nodes(&self) -> usize {
        self.uv.len()
    }

    /// Triangles of its triangulation.
    pub fn triangles(&self) -> usize {
        self.tri.triangles().len()
    }

    /// Displacement (u, v) px at reference point (x, y) px.
    pub fn displacement(&self, x: f64, y: f64) -> [f64; 2] {
        match self.tri.locate([x, y]) {
            Some((t, l)) => {
                let v = self.tri.triangles()[t];
                std::array::from_fn(|k| {
                    l[0] * self.uv[v[0]][k] + l[1] * self.uv[v[1]][k] + l[2] * self.uv[v[2]][k]
                })
            }
            None => {
                let b = self.tri.nearest_on_border([x, y]);
                let (a, c) = (self.uv[b.a], self.uv[b.b]);
                std::array::from_fn(|k| (1.0 - b.t) * a[k] + b.t * c[k])
            }
        }
    }

    /// The displacement gradient at (x, y) px (of its triangle; outside, module docs).
    pub fn gradient(&self, x: f64, y: f64) -> Gradient {
        let [ux, uy, vx, vy] = match self.tri.locate([x, y]) {
            Some((t, _)) => self.grad[t],
            None => {
                let b = self.tri.nearest_on_border([x, y]);
                if b.t <= 0.0 || b.t >= 1.0 {
                    [0.0; 4]
                } else {
                    let p = self.tri.points();
                    let (pa, pb) = (p[b.a], p[b.b]);
                    let e = [pb[0] - pa[0], pb[1] - pa[1]];
                    let l2 = e[0] * e[0] + e[1] * e[1];
                    // the derivative along the edge, as a gradient along it
                    let along = |k: usize| (self.uv[b.b][k] - self.uv[b.a][k]) / l2;
                    let (du, dv) = (along(0), along(1));
                    [du * e[0], du * e[1], dv * e[0], dv * e[1]]
                }
            }
        };
        Gradient { ux, uy, vx, vy }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn an_affine_field_at_scattered_nodes_is_reproduced_exactly() {
        let f = |x: f64, y: f64| [0.01 + 0.004 * x - 0.002 * y, -0.03 + 0.001 * x + 0.006 * y];
        let mut r = Rng::new(19);
        let rows: Vec<[f64; 4]> = (0..300)
            .map(|_| {
                let (x, y) = (3.0 * r.uniform() - 1.0, 2.0 * r.uniform());
                let [u, v] = f(x, y);
                [x, y, u, v]
            })
            .collect();
        let s = 40.0;
        let n = NodalField::from_rows(&rows, s, [10.0, 20.0]).unwrap();
        assert_eq!(n.nodes(), 300);
        for _ in 0..200 {
            let (x, y) = (3.0 * r.uniform() - 1.0, 2.0 * r.uniform());
            let (px, py) = (10.0 + s * x, 20.0 + s * y);
            if n.tri.locate([px, py]).is_none() {
                continue;
            }
            let [u, v] = n.displacement(px, py);
            let [eu, ev] = f(x, y);
            assert!(
                (u - s * eu).abs() < 1e-12 && (v - s * ev).abs() < 1e-12,
                "{u} {v}"
            );
            let g = n.gradient(px, py);
            assert!((g.ux - 0.004).abs() < 1e-13 && (g.uy + 0.002).abs() < 1e-13);
            assert!((g.vx - 0.001).abs() < 1e-13 && (g.vy - 0.006).abs() < 1e-13);
        }
        // at a node, the node's value
        let [u, v] = n.displacement(10.0 + s * rows[7][0], 20.0 + s * rows[7][1]);
        assert!((u - s * rows[7][2]).abs() < 1e-12 && (v - s * rows[7][3]).abs() < 1e-12);
    }

    #[test]
    fn outside_the_hull_the_nearest_border_point() {
        // a unit square of nodes with one inside; u = x, v = 2y (mm)
        let rows = [
            [0.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 1.0, 0.0],
            [1.0, 1.0, 1.0, 2.0],
            [0.0, 1.0, 0.0, 2.0],
            [0.4, 0.6, 0.4, 1.2],
        ];
        let n = NodalField::from_rows(&rows, 1.0, [0.0, 0.0]).unwrap();
        // beyond the bottom edge: the edge's value, its along-edge gradient only
        assert_eq!(n.displacement(0.25, -3.0), [0.25, 0.0]);
        let g = n.gradient(0.25, -3.0);
        assert_eq!((g.ux, g.uy, g.vx, g.vy), (1.0, 0.0, 0.0, 0.0));
        // beyond a corner: the corner's value, no gradient
        assert_eq!(n.displacement(2.0, 3.0), [1.0, 2.0]);
        let g = n.gradient(2.0, 3.0);
        assert_eq!((g.ux, g.uy, g.vx, g.vy), (0.0, 0.0, 0.0, 0.0));
        // continuous across the border
        let [a, b] = [
            n.displacement(1.0 - 1e-9, 0.3),
            n.displacement(1.0 + 1e-9, 0.3),
        ];
        assert!((a[0] - b[0]).abs() < 1e-8 && (a[1] - b[1]).abs() < 1e-8);
    }

    #[test]
    fn bad_node_sets_are_refused_by_row() {
        let e = |rows: &[[f64; 4]]| {
            NodalField::from_rows(rows, 1.0, [0.0, 0.0])
                .unwrap_err()
                .to_string()
        };
        let sq = [
            [0.0, 0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [1.0, 0.0, 0.1, 0.0],
        ];
        let msg = e(&sq);
        assert!(msg.contains("FE field: rows 1 and 3 coincide"), "{msg}");
        assert!(e(&sq[..2]).contains("at least 3"));
        let line = [
            [0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0],
            [2.0, 2.0, 0.0, 0.0],
        ];
        assert!(e(&line).contains("one line"));
        let mut nan = sq;
        nan[3] = [1.0, 1.0, f64::NAN, 0.0];
        assert!(e(&nan).contains("row 3"));
        assert!(NodalField::from_rows(&sq[..3], 0.0, [0.0, 0.0]).is_err());
    }
}
