//! A Delaunay triangulation of scattered 2-D points (Bowyer–Watson), with point location and
//! the nearest point of its border, for interpolating FE nodal results
//! ([`super::nodal_field`]).
//!
//! **Construction.** The points are inserted one by one (in a snake order over a coarse grid,
//! so that each is found by a short walk from the previous one) into a triangle ten thousand
//! times the points' extent. A new point `p` is located by a visibility walk (cross the edge
//! `(a, b)` of the current triangle with `orient(a, b, p) < 0`); its cavity is the connected set
//! of triangles whose circumcircle holds `p` strictly (`incircle > 0`, both predicates computed
//! on coordinates relative to `p` and scaled to the extent), widened by each triangle beyond a
//! cavity edge `(a, b)` with `orient(a, b, p) ≤ 0`, so that the cavity stays star-shaped from
//! `p` even when rounding decides a near-tie (four cocircular nodes of a lattice cell) one way
//! for one triangle and the other way for its neighbour. The cavity is replaced by the fan of
//! `p` with its border edges. The triangles that touch the enclosing triangle's corners are
//! dropped at the end. Triangles are counter-clockwise in the (x, y) frame.
//!
//! **The region.** The union of the triangles is the convex hull of the points, up to slivers
//! along a border that is straight to within about 1e-8 of the extent (a finite enclosing
//! triangle sees such a border as slightly concave); every point is a vertex.
//!
//! **Location.** A bucket grid over the points' bounding box lists, per bucket, the triangles
//! whose bounding box meets it; a point is in a triangle when its barycentric coordinates
//! are all ≥ −1e-12 (on a shared edge the first such triangle listed).
//!
//! **Border.** The edges that belong to one triangle only; [`Triangulation::nearest_on_border`]
//! gives the nearest point of the border to a point outside: the border edges are listed in
//! the same buckets, searched in square rings around the bucket nearest the point until the
//! unvisited buckets are farther than the best edge found (for `p` outside the grid, `q` its
//! clamp to the grid: `|p − z|² ≥ |p − q|² + |q − z|²` for every z in the grid).
//!
//! Errors: fewer than 3 points, non-finite coordinates, two points closer than 1e-9 of the
//! extent, all points on one line (within 1e-9 of the extent).

use crate::error::{Error, Result};

/// Barycentric tolerance of [`Triangulation::locate`].
const INSIDE: f64 = -1e-12;

/// A Delaunay triangulation of a point set (module docs).
#[derive(Clone, Debug)]
pub struct Triangulation {
    points: Vec<[f64; 2]>,
    /// Vertex indices per triangle, counter-clockwise.
    triangles: Vec<[usize; 3]>,
    /// Border edges `(a, b)` (the region on their left).
    border: Vec<[usize; 2]>,
    /// The bucket grid: lower corner, bucket size, buckets per row and column.
    lo: [f64; 2],
    cell: f64,
    nb: [usize; 2],
    /// Triangles per bucket (row-major), as offsets into `bucket_tris`.
    bucket_start: Vec<usize>,
    bucket_tris: Vec<usize>,
    /// Border edges per bucket, likewise.
    border_start: Vec<usize>,
    border_edges: Vec<usize>,
}

/// A point of the border: the edge `(a, b)` and the fraction `t` from a to b.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BorderPoint {
    /// The edge's first vertex.
    pub a: usize,
    /// Its second vertex.
    pub b: usize,
    /// Where along it (0 at a, 1 at b).
    pub t: f64,
}

/// Twice the signed area of (a, b, c): > 0 counter-clockwise.
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// > 0 when `p` is strictly inside the circumcircle of the counter-clockwise (a, b, c).
fn incircle(a: [f64; 2], b: [f64; 2], c: [f64; 2], p: [f64; 2]) -> f64 {
    let (adx, ady) = (a[0] - p[0], a[1] - p[1]);
    let (bdx, bdy) = (b[0] - p[0], b[1] - p[1]);
    let (cdx, cdy) = (c[0] - p[0], c[1] - p[1]);
    let (al, bl, cl) = (
        adx * adx + ady * ady,
        bdx * bdx + bdy * bdy,
        cdx * cdx + cdy * cdy,
    );
    adx * (bdy * cl - bl * cdy) - ady * (bdx * cl - bl * cdx) + al * (bdx * cdy - bdy * cdx)
}

/// The working mesh of the construction.
struct Mesh {
    pts: Vec<[f64; 2]>,
    tri: Vec<[usize; 3]>,
    /// Neighbour across the edge opposite vertex k (`usize::MAX`: none).
    nbr: Vec<[usize; 3]>,
    alive: Vec<bool>,
    /// Cavity stamp per triangle.
    mark: Vec<usize>,
}

const NONE: usize = usize::MAX;

impl Mesh {
    /// The edge of triangle `t` opposite its vertex k.
    fn edge(&self, t: usize, k: usize) -> (usize, usize) {
        let v = self.tri[t];
        (v[(k + 1) % 3], v[(k + 2) % 3])
    }

    /// A live triangle that holds point `p` (walk from `start`, a scan if the walk strays).
    fn locate(&self, start: usize, p: [f64; 2]) -> Option<usize> {
        let mut t = start;
        let limit = 4 * self.tri.len() + 16;
        'walk: for step in 0..limit {
            for kk in 0..3 {
                let k = (kk + step) % 3;
                let (a, b) = self.edge(t, k);
                if orient(self.pts[a], self.pts[b], p) < 0.0 {
                    let n = self.nbr[t][k];
                    if n == NONE {
                        break 'walk;
                    }
                    t = n;
                    continue 'walk;
                }
            }
            return Some(t);
        }
        (0..self.tri.len()).find(|&t| {
            self.alive[t]
                && (0..3).all(|k| {
                    let (a, b) = self.edge(t, k);
                    orient(self.pts[a], self.pts[b], p) >= 0.0
                })
        })
    }

    /// Inserts point `i`, starting the search at triangle `start`; returns a new triangle.
    fn insert(&mut self, i: usize, start: usize, stamp: usize) -> Option<usize> {
        let p = self.pts[i];
        let t0 = self.locate(start, p)?;
        let mut cavity = vec![t0];
        self.mark[t0] = stamp;
        let mut k = 0;
        while k < cavity.len() {
            let t = cavity[k];
            k += 1;
            for e in 0..3 {
                let n = self.nbr[t][e];
                if n != NONE && self.mark[n] != stamp {
                    let [a, b, c] = self.tri[n];
                    if incircle(self.pts[a], self.pts[b], self.pts[c], p) > 0.0 {
                        self.mark[n] = stamp;
                        cavity.push(n);
                    }
                }
            }
        }
        // widen until every border edge sees p on its left (star-shaped cavity)
        let border = loop {
            let mut border = Vec::new();
            let mut widened = false;
            for &t in &cavity.clone() {
                for e in 0..3 {
                    let n = self.nbr[t][e];
                    if n != NONE && self.mark[n] == stamp {
                        continue;
                    }
                    let (a, b) = self.edge(t, e);
                    if orient(self.pts[a], self.pts[b], p) <= 0.0 {
                        if n == NONE {
                            return None;
                        }
                        self.mark[n] = stamp;
                        cavity.push(n);
                        widened = true;
                    } else {
                        border.push((a, b, n, t));
                    }
                }
            }
            if !widened {
                break border;
            }
        };
        // a disk: as many border edges as cavity triangles + 2, each vertex starting one
        if border.len() != cavity.len() + 2 {
            return None;
        }
        for &t in &cavity {
            self.alive[t] = false;
        }
        let first = self.tri.len();
        let mut by_start = std::collections::HashMap::with_capacity(border.len());
        let mut by_end = std::collections::HashMap::with_capacity(border.len());
        for (k, &(a, b, n, old)) in border.iter().enumerate() {
            let t = first + k;
            if by_start.insert(a, t).is_some() || by_end.insert(b, t).is_some() {
                return None;
            }
            self.tri.push([a, b, i]);
            self.nbr.push([NONE, NONE, n]);
            self.alive.push(true);
            self.mark.push(0);
            if n != NONE {
                if let Some(s) = self.nbr[n].iter_mut().find(|s| **s == old) {
                    *s = t;
                }
            }
        }
        for (k, &(a, b, _, _)) in border.iter().enumerate() {
            let t = first + k;
            // opposite a: edge (b, p), shared with the triangle starting at b
            self.nbr[t][0] = *by_start.get(&b)?;
            // opposite b: edge (p, a), shared with the triangle ending at a
            self.nbr[t][1] = *by_end.get(&a)?;
        }
        Some(first)
    }
}

impl Triangulation {
    /// The Delaunay triangulation of `points` (module docs).
    #[cfg(test)]
    pub fn new(points: &[[f64; 2]]) -> Result<Triangulation> {
        Triangulation::named(points, "triangulation", "point")
    }

    /// [`Triangulation::new`], its errors starting with `what` and calling a point `item`
    /// (by its index).
    pub fn named(points: &[[f64; 2]], what: &str, item: &str) -> Result<Triangulation> {
        let n = points.len();
        if n < 3 {
            return Err(Error::param(format!(
                "{what}: {n} {item}s; at least 3 not on one line are needed"
            )));
        }
        if points
            .iter()
            .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::param(format!(
                "{what}: a {item} has a coordinate that is not finite"
            )));
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        // coincident points
        let tol = 1e-9 * extent;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| {
            points[a][0]
                .total_cmp(&points[b][0])
                .then(points[a][1].total_cmp(&points[b][1]))
        });
        for (k, &a) in order.iter().enumerate() {
            for &b in &order[k + 1..] {
                if points[b][0] - points[a][0] > tol {
                    break;
                }
                if (points[b][1] - points[a][1]).abs() <= tol {
                    let (a, b) = (a.min(b), a.max(b));
                    return Err(Error::param(format!(
                        "{what}: {item}s {a} and {b} coincide at ({}, {})",
                        points[a][0], points[a][1]
                    )));
                }
            }
        }
        // all on one line: no point off the line through the two farthest apart in x or y
        let axis = usize::from(hi[1] - lo[1] > hi[0] - lo[0]);
        let by = |f: fn(f64, f64) -> bool| {
            (0..n).fold(0, |m, k| {
                if f(points[k][axis], points[m][axis]) {
                    k
                } else {
                    m
                }
            })
        };
        let (pa, pb) = (points[by(|a, b| a < b)], points[by(|a, b| a > b)]);
        let len = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
        let off = points
            .iter()
            .map(|&p| orient(pa, pb, p).abs() / len.max(f64::MIN_POSITIVE))
            .fold(0.0, f64::max);
        if !(extent > 0.0) || off <= 1e-9 * extent {
            return Err(Error::param(format!(
                "{what}: all {item}s lie on one line; a 2-D field needs {item}s off it"
            )));
        }
        // scaled coordinates about the centre, the enclosing triangle's corners last
        let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let mut pts: Vec<[f64; 2]> = points
            .iter()
            .map(|p| [(p[0] - c[0]) / extent, (p[1] - c[1]) / extent])
            .collect();
        let big = 1e4;
        pts.extend([
            [-3.0 * big, -3.0 * big],
            [3.0 * big, -3.0 * big],
            [0.0, 3.0 * big],
        ]);
        let mut mesh = Mesh {
            pts,
            tri: vec![[n, n + 1, n + 2]],
            nbr: vec![[NONE; 3]],
            alive: vec![true],
            mark: vec![0],
        };
        // snake order over a coarse grid
        let g = ((n as f64).sqrt() / 2.0).ceil().max(1.0) as usize;
        let key = |k: usize| {
            let p = mesh.pts[k];
            let gy = (((p[1] + 0.5) * g as f64) as usize).min(g - 1);
            let x = if gy.is_multiple_of(2) { p[0] } else { -p[0] };
            (gy, x)
        };
        let mut ins: Vec<usize> = (0..n).collect();
        ins.sort_by(|&a, &b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
        });
        let mut last = 0;
        for (s, &i) in ins.iter().enumerate() {
            last = mesh.insert(i, last, s + 1).ok_or_else(|| {
                Error::param(format!(
                    "{what}: {item} {i} at ({}, {}) could not be inserted (degenerate \
                     set)",
                    points[i][0], points[i][1]
                ))
            })?;
        }
        let mut triangles = Vec::new();
        let mut index = vec![NONE; mesh.tri.len()];
        for (t, v) in mesh.tri.iter().enumerate() {
            if mesh.alive[t] && v.iter().all(|&k| k < n) {
                index[t] = triangles.len();
                triangles.push(*v);
            }
        }
        if triangles.is_empty() {
            return Err(Error::param(format!("{what}: no triangle was formed")));
        }
        let mut border = Vec::new();
        for (t, v) in mesh.tri.iter().enumerate() {
            if index[t] == NONE {
                continue;
            }
            for k in 0..3 {
                let nb = mesh.nbr[t][k];
                if nb == NONE || index[nb] == NONE {
                    border.push([v[(k + 1) % 3], v[(k + 2) % 3]]);
                }
            }
        }
        let mut tr = Triangulation {
            points: points.to_vec(),
            triangles,
            border,
            lo,
            cell: 1.0,
            nb: [1, 1],
            bucket_start: Vec::new(),
            bucket_tris: Vec::new(),
            border_start: Vec::new(),
            border_edges: Vec::new(),
        };
        tr.build_buckets(hi);
        Ok(tr)
    }

    /// The bucket grid of about one triangle per bucket (module docs).
    fn build_buckets(&mut self, hi: [f64; 2]) {
        let (w, h) = (hi[0] - self.lo[0], hi[1] - self.lo[1]);
        let cell = ((w.max(h * 1e-3) * h.max(w * 1e-3)) / self.triangles.len() as f64).sqrt();
        let nb = [
            ((w / cell).ceil() as usize).clamp(1, 4096),
            ((h / cell).ceil() as usize).clamp(1, 4096),
        ];
        self.cell = (w / nb[0] as f64).max(h / nb[1] as f64);
        self.nb = nb;
        let tris: Vec<Vec<usize>> = self.triangles.iter().map(|t| t.to_vec()).collect();
        (self.bucket_start, self.bucket_tris) = self.bucket(&tris);
        let edges: Vec<Vec<usize>> = self.border.iter().map(|e| e.to_vec()).collect();
        (self.border_start, self.border_edges) = self.bucket(&edges);
    }

    /// The buckets each item (a list of vertices) meets by its bounding box: per bucket
    /// (row-major) offsets into the list of item indices.
    fn bucket(&self, items: &[Vec<usize>]) -> (Vec<usize>, Vec<usize>) {
        let nb = self.nb;
        let range = |t: &[usize], a: usize| {
            let (mn, mx) = t
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(m, x), &k| {
                    (m.min(self.points[k][a]), x.max(self.points[k][a]))
                });
            let to =
                |v: f64| (((v - self.lo[a]) / self.cell).floor().max(0.0) as usize).min(nb[a] - 1);
            (to(mn), to(mx))
        };
        let spans: Vec<_> = items.iter().map(|t| (range(t, 0), range(t, 1))).collect();
        let mut count = vec![0usize; nb[0] * nb[1] + 1];
        for &((x0, x1), (y0, y1)) in &spans {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    count[y * nb[0] + x + 1] += 1;
                }
            }
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut list = vec![0; count[count.len() - 1]];
        for (t, &((x0, x1), (y0, y1))) in spans.iter().enumerate() {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let b = y * nb[0] + x;
                    list[fill[b]] = t;
                    fill[b] += 1;
                }
            }
        }
        (count, list)
    }

    /// The points.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// The triangles (vertex indices, counter-clockwise).
    pub fn triangles(&self) -> &[[usize; 3]] {
        &self.triangles
    }

    /// The border edges (the region on their left).
    #[cfg(test)]
    pub fn border(&self) -> &[[usize; 2]] {
        &self.border
    }

    /// Barycentric coordinates of `p` in triangle `t`.
    pub fn barycentric(&self, t: usize, p: [f64; 2]) -> [f64; 3] {
        let [a, b, c] = self.triangles[t].map(|k| self.points[k]);
        let d = orient(a, b, c);
        let l1 = orient(a, p, c) / d;
        let l2 = orient(a, b, p) / d;
        [1.0 - l1 - l2, l1, l2]
    }

    /// The triangle holding `p` and its barycentric coordinates, or None outside the region.
    pub fn locate(&self, p: [f64; 2]) -> Option<(usize, [f64; 3])> {
        let gx = (p[0] - self.lo[0]) / self.cell;
        let gy = (p[1] - self.lo[1]) / self.cell;
        let slack = 1e-9;
        if !(gx >= -slack && gy >= -slack)
            || gx > self.nb[0] as f64 + slack
            || gy > self.nb[1] as f64 + slack
        {
            return None;
        }
        let x = (gx.max(0.0) as usize).min(self.nb[0] - 1);
        let y = (gy.max(0.0) as usize).min(self.nb[1] - 1);
        let b = y * self.nb[0] + x;
        self.bucket_tris[self.bucket_start[b]..self.bucket_start[b + 1]]
            .iter()
            .map(|&t| (t, self.barycentric(t, p)))
            .find(|(_, l)| l.iter().all(|&v| v >= INSIDE))
    }

    /// The nearest point of border edge `e` to `p` and its squared distance.
    fn on_edge(&self, e: usize, p: [f64; 2]) -> (f64, BorderPoint) {
        let [a, b] = self.border[e];
        let (pa, pb) = (self.points[a], self.points[b]);
        let (ex, ey) = (pb[0] - pa[0], pb[1] - pa[1]);
        let t = (((p[0] - pa[0]) * ex + (p[1] - pa[1]) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
        let (qx, qy) = (pa[0] + t * ex - p[0], pa[1] + t * ey - p[1]);
        (qx * qx + qy * qy, BorderPoint { a, b, t })
    }

    /// The nearest point of the border to `p` (module docs): the border edges of the buckets
    /// in rings around the bucket nearest `p`, until no unvisited bucket can be nearer.
    pub fn nearest_on_border(&self, p: [f64; 2]) -> BorderPoint {
        let nb = self.nb;
        let hi = [
            self.lo[0] + self.cell * nb[0] as f64,
            self.lo[1] + self.cell * nb[1] as f64,
        ];
        // q: p clamped to the grid; every grid point z has |p − z|² ≥ |p − q|² + |q − z|²
        let q = [p[0].clamp(self.lo[0], hi[0]), p[1].clamp(self.lo[1], hi[1])];
        let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
        let at = |v: f64, a: usize| {
            (((v - self.lo[a]) / self.cell).floor().max(0.0) as usize).min(nb[a] - 1)
        };
        let (cx, cy) = (at(q[0], 0) as isize, at(q[1], 1) as isize);
        let mut best = (f64::INFINITY, BorderPoint { a: 0, b: 0, t: 0.0 });
        for r in 0..=(nb[0].max(nb[1]) as isize) {
            for y in (cy - r).max(0)..=(cy + r).min(nb[1] as isize - 1) {
                let ring = (y - cy).abs() == r;
                let mut x = (cx - r).max(0);
                while x <= (cx + r).min(nb[0] as isize - 1) {
                    let b = y as usize * nb[0] + x as usize;
                    for &e in &self.border_edges[self.border_start[b]..self.border_start[b + 1]] {
                        let c = self.on_edge(e, p);
                        if c.0 < best.0 {
                            best = c;
                        }
                    }
                    // inside the ring's rows only its two ends
                    x = if ring || x == cx + r { x + 1 } else { cx + r };
                }
            }
            // the buckets not yet seen are at least r bucket widths from q
            let bound = d2 + (r as f64 * self.cell).powi(2);
            if best.0 <= bound {
                break;
            }
        }
        best.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Every triangle counter-clockwise and empty of other points' circumcircles (up to
    /// rounding), the areas summing to the hull's, and every point a vertex.
    fn check(t: &Triangulation, hull_area: f64, cocircular: bool) {
        let p = t.points();
        let mut area = 0.0;
        let mut used = vec![false; p.len()];
        for tri in t.triangles() {
            let [a, b, c] = tri.map(|k| p[k]);
            let o = orient(a, b, c);
            assert!(o > 0.0, "{tri:?}");
            area += 0.5 * o;
            for &k in tri {
                used[k] = true;
            }
            for (k, &q) in p.iter().enumerate() {
                if !tri.contains(&k) {
                    let s = incircle(a, b, c, q);
                    assert!(
                        s <= if cocircular { 1e-9 } else { 0.0 },
                        "{k} in circle of {tri:?}: {s}"
                    );
                }
            }
        }
        assert!(used.iter().all(|u| *u));
        assert!(
            (area - hull_area).abs() < 1e-9 * hull_area,
            "{area} {hull_area}"
        );
    }

    #[test]
    fn random_points_and_a_lattice_are_delaunay_and_fill_the_hull() {
        // random points in the unit square with its four corners: the hull is the square
        let mut r = Rng::new(7);
        let mut pts = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        pts.extend((0..500).map(|_| [r.uniform(), r.uniform()]));
        let t = Triangulation::new(&pts).unwrap();
        check(&t, 1.0, false);
        assert_eq!(t.triangles().len(), 2 * pts.len() - 2 - 4);
        // a 13 x 9 lattice: every cell's four corners cocircular
        let lat: Vec<[f64; 2]> = (0..9)
            .flat_map(|j| (0..13).map(move |i| [0.3 * i as f64 - 1.0, 0.7 * j as f64]))
            .collect();
        let t = Triangulation::new(&lat).unwrap();
        check(&t, 3.6 * 5.6, true);
        assert_eq!(t.triangles().len(), 2 * 12 * 8);
        assert_eq!(t.border().len(), 2 * (12 + 8));
        // the lattice moved by 1e-13 at random: near-ties that rounding decides, still a
        // valid triangulation of the (almost) same hull
        let jit: Vec<[f64; 2]> = lat
            .iter()
            .map(|p| [p[0] + 1e-13 * r.normal(), p[1] + 1e-13 * r.normal()])
            .collect();
        let tj = Triangulation::new(&jit).unwrap();
        check(&tj, 3.6 * 5.6, true);
        assert_eq!(tj.triangles().len(), 2 * 12 * 8);
        // location: inside, on an edge, outside; the border point of an outside point
        let (k, l) = t.locate([0.05, 2.0]).unwrap();
        let q = t.triangles()[k].map(|v| lat[v]);
        let back = [0, 1].map(|a| l[0] * q[0][a] + l[1] * q[1][a] + l[2] * q[2][a]);
        assert!((back[0] - 0.05).abs() < 1e-12 && (back[1] - 2.0).abs() < 1e-12);
        assert!(t.locate([-0.7, 2.1]).is_some());
        assert!(t.locate([-1.01, 2.0]).is_none() && t.locate([0.0, 5.61]).is_none());
        // the ring search gives the nearest border point a scan over all border edges gives
        for _ in 0..2000 {
            let p = [8.0 * r.uniform() - 5.0, 12.0 * r.uniform() - 3.0];
            let (fast, slow) = (
                {
                    let b = tj.nearest_on_border(p);
                    let (pa, pb) = (jit[b.a], jit[b.b]);
                    let z = [pa[0] + b.t * (pb[0] - pa[0]), pa[1] + b.t * (pb[1] - pa[1])];
                    (z[0] - p[0]).powi(2) + (z[1] - p[1]).powi(2)
                },
                (0..tj.border().len())
                    .map(|e| tj.on_edge(e, p).0)
                    .fold(f64::INFINITY, f64::min),
            );
            assert!(
                (fast - slow).abs() <= 1e-12 * (1.0 + slow),
                "{p:?}: {fast} {slow}"
            );
        }
        let bp = t.nearest_on_border([0.05, -1.0]);
        let (a, b) = (lat[bp.a], lat[bp.b]);
        assert!(a[1] == 0.0 && b[1] == 0.0);
        assert!((a[0] + bp.t * (b[0] - a[0]) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn degenerate_sets_are_refused() {
        let e = |p: &[[f64; 2]]| Triangulation::new(p).unwrap_err().to_string();
        assert!(e(&[[0.0, 0.0], [1.0, 0.0]]).contains("at least 3"));
        assert!(e(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]).contains("one line"));
        assert!(e(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]).contains("points 1 and 3"));
        assert!(e(&[[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]]).contains("not finite"));
    }
}
