//! Centre-line tracing: a coarse line through the strip region, then sub-pixel edges from
//! intensity profiles normal to it.
//!
//! Coarse line: breadth-first (8-connected) geodesic distance inside the region from a far end
//! `A` (the pixel farthest from an arbitrary seed). Pixels are binned by their distance from `A`
//! ([`BIN`] steps per bin); the bin centroids, in order, follow the strip from one end to the
//! other whatever its shape (an arc beyond a half circle included). The centroids are smoothed
//! and resampled every [`STATION_STEP`] px of length into *stations* with a unit normal.
//!
//! Edges: at each station `c` with normal `n` the image is sampled (bilinear) along `c ± t n`
//! every [`PROFILE_STEP`] px; the edge on each side is the first crossing of the half level
//! `(I(c) + background)/2`, located by linear interpolation between the two samples around it.
//! The mid-point of the two crossings is a centre-line point: for a locally straight strip it
//! lies on the centre line even when `n` is not exactly normal, so the coarse line's own errors
//! do not enter. The width `e₊ + e₋` finds the clamp block (a thickness jump).

use crate::image::Image;

/// Geodesic distance steps per coarse bin.
pub(crate) const BIN: u32 = 2;
/// Station spacing along the line (px).
pub(crate) const STATION_STEP: f64 = 1.0;
/// Sampling step of the normal profiles (px).
pub(crate) const PROFILE_STEP: f64 = 0.5;

/// Bilinear sample at (x, y); `None` outside the pixel-centre hull of the image.
#[inline]
pub(crate) fn sample(img: &Image, x: f64, y: f64) -> Option<f64> {
    let (w, h) = (img.width(), img.height());
    if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
        return None;
    }
    let (i, j) = (x.floor() as usize, y.floor() as usize);
    let (i1, j1) = ((i + 1).min(w - 1), (j + 1).min(h - 1));
    let (fx, fy) = (x - i as f64, y - j as f64);
    let d = img.data();
    let p = |a: usize, b: usize| f64::from(d[b * w + a]);
    let top = p(i, j) + fx * (p(i1, j) - p(i, j));
    let bot = p(i, j1) + fx * (p(i1, j1) - p(i, j1));
    Some(top + fy * (bot - top))
}

/// Ordered coarse centre line of the region, in image coordinates, from one end to the other.
pub(crate) fn coarse_line(region: &super::segment::Region) -> Vec<[f64; 2]> {
    let (w, h) = (region.w, region.h);
    let Some(seed) = region.mask.iter().position(|&m| m) else {
        return Vec::new();
    };
    let mut dist = vec![u32::MAX; w * h];
    let mut queue = Vec::with_capacity(region.area);
    let a = bfs(&region.mask, w, h, seed, &mut dist, &mut queue);
    let _ = bfs(&region.mask, w, h, a, &mut dist, &mut queue);
    let far = queue.iter().map(|&q| dist[q as usize]).max().unwrap_or(0);
    let nb = (far / BIN + 1) as usize;
    let mut acc = vec![[0f64; 3]; nb];
    for &q in &queue {
        let q = q as usize;
        let b = (dist[q] / BIN) as usize;
        acc[b][0] += (q % w) as f64;
        acc[b][1] += (q / w) as f64;
        acc[b][2] += 1.0;
    }
    let pts: Vec<[f64; 2]> = acc
        .iter()
        .filter(|a| a[2] > 0.0)
        .map(|a| {
            [
                region.x0 as f64 + a[0] / a[2],
                region.y0 as f64 + a[1] / a[2],
            ]
        })
        .collect();
    smooth(&pts, 2)
}

/// Breadth-first distances from `start`; returns the farthest pixel. `queue` ends holding every
/// reached pixel.
fn bfs(
    mask: &[bool],
    w: usize,
    h: usize,
    start: usize,
    dist: &mut [u32],
    queue: &mut Vec<u32>,
) -> usize {
    dist.iter_mut().for_each(|d| *d = u32::MAX);
    queue.clear();
    dist[start] = 0;
    queue.push(start as u32);
    let mut head = 0;
    let mut last = start;
    while head < queue.len() {
        let q = queue[head] as usize;
        head += 1;
        last = q;
        let (x, y) = (q % w, q / w);
        let d = dist[q] + 1;
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let n = ny as usize * w + nx as usize;
                if mask[n] && dist[n] == u32::MAX {
                    dist[n] = d;
                    queue.push(n as u32);
                }
            }
        }
    }
    last
}

/// Moving average over `±k` points (the window shrinks symmetrically at the ends).
pub(crate) fn smooth(pts: &[[f64; 2]], k: usize) -> Vec<[f64; 2]> {
    let n = pts.len();
    (0..n)
        .map(|i| {
            let r = k.min(i).min(n - 1 - i);
            let (mut sx, mut sy) = (0.0, 0.0);
            for p in &pts[i - r..=i + r] {
                sx += p[0];
                sy += p[1];
            }
            let m = (2 * r + 1) as f64;
            [sx / m, sy / m]
        })
        .collect()
}

/// A point of a resampled line with its unit normal and arc-length coordinate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Station {
    pub c: [f64; 2],
    pub n: [f64; 2],
    pub s: f64,
}

/// Resamples a polyline every `step` px of length; normals from the chord over `±k` stations.
pub(crate) fn stations(pts: &[[f64; 2]], step: f64, k: usize) -> Vec<Station> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    if pts.len() < 2 {
        return Vec::new();
    }
    let mut s_next = 0.0;
    let mut s0 = 0.0;
    for seg in pts.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        while l > 0.0 && s_next <= s0 + l {
            let t = (s_next - s0) / l;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            s_next += step;
        }
        s0 += l;
    }
    let n = out.len();
    (0..n)
        .filter_map(|i| {
            let (lo, hi) = (i.saturating_sub(k), (i + k).min(n - 1));
            let (tx, ty) = (out[hi][0] - out[lo][0], out[hi][1] - out[lo][1]);
            let l = (tx * tx + ty * ty).sqrt();
            (l > 0.0).then(|| Station {
                c: out[i],
                n: [-ty / l, tx / l],
                s: i as f64 * step,
            })
        })
        .collect()
}

/// Where an outward walk along a profile ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Edge {
    /// Half-level crossing at this distance from the station (px).
    At(f64),
    /// No crossing within the walk's reach.
    Beyond,
    /// The walk left the image first.
    Border,
}

impl Edge {
    pub fn dist(self) -> Option<f64> {
        match self {
            Edge::At(t) => Some(t),
            _ => None,
        }
    }
}

/// The two edges seen from one station.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cut {
    pub st: Station,
    /// Intensity at the station.
    pub level_in: f64,
    /// Edge along `+n` and along `−n`.
    pub plus: Edge,
    pub minus: Edge,
}

impl Cut {
    /// Width `e₊ + e₋` when both edges were found.
    pub fn width(&self) -> Option<f64> {
        Some(self.plus.dist()? + self.minus.dist()?)
    }
    /// Mid-point of the two edges.
    pub fn mid(&self) -> Option<[f64; 2]> {
        let off = 0.5 * (self.plus.dist()? - self.minus.dist()?);
        Some([
            self.st.c[0] + off * self.st.n[0],
            self.st.c[1] + off * self.st.n[1],
        ])
    }
    /// Edge points (+n side, −n side).
    pub fn edge_points(&self) -> Option<([f64; 2], [f64; 2])> {
        let (p, m) = (self.plus.dist()?, self.minus.dist()?);
        let (c, n) = (self.st.c, self.st.n);
        Some((
            [c[0] + p * n[0], c[1] + p * n[1]],
            [c[0] - m * n[0], c[1] - m * n[1]],
        ))
    }
}

/// First crossing of `level` walking from `c` along `d` up to `reach` px.
pub(crate) fn crossing(
    img: &Image,
    c: [f64; 2],
    d: [f64; 2],
    level: f64,
    reach: f64,
    falling: bool,
) -> Edge {
    let Some(mut prev) = sample(img, c[0], c[1]) else {
        return Edge::Border;
    };
    let steps = (reach / PROFILE_STEP).ceil() as usize;
    for k in 1..=steps {
        let t = k as f64 * PROFILE_STEP;
        let Some(v) = sample(img, c[0] + t * d[0], c[1] + t * d[1]) else {
            return Edge::Border;
        };
        let crossed = if falling { v < level } else { v >= level };
        if crossed {
            let denom = prev - v;
            let f = if denom != 0.0 {
                ((prev - level) / denom).clamp(0.0, 1.0)
            } else {
                0.5
            };
            return Edge::At(t - PROFILE_STEP + f * PROFILE_STEP);
        }
        prev = v;
    }
    Edge::Beyond
}

/// Profiles across every station; `background` sets the half level.
pub(crate) fn cuts(img: &Image, sts: &[Station], background: f64, reach: f64) -> Vec<Cut> {
    sts.iter()
        .map(|st| {
            let (c, n) = (st.c, st.n);
            let inside = [-1.0, 0.0, 1.0]
                .iter()
                .filter_map(|&t| sample(img, c[0] + t * n[0], c[1] + t * n[1]))
                .fold((0.0, 0.0), |a, v| (a.0 + v, a.1 + 1.0));
            let level_in = if inside.1 > 0.0 {
                inside.0 / inside.1
            } else {
                background
            };
            let half = 0.5 * (level_in + background);
            let (plus, minus) = if inside.1 < 3.0 {
                (Edge::Border, Edge::Border)
            } else {
                (
                    crossing(img, c, n, half, reach, true),
                    crossing(img, c, [-n[0], -n[1]], half, reach, true),
                )
            };
            Cut {
                st: *st,
                level_in,
                plus,
                minus,
            }
        })
        .collect()
}
