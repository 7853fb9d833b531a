//! Sequences: the displacement of every point of the original reference grid through a series
//! of frames, with a fixed, an incremental (updated) or an automatically moved reference.
//!
//! Each frame k is correlated against the current reference frame r (the first frame for
//! `fixed`; the previous frame for `incremental`; for `auto` the first frame until the share of
//! ok points or the median ZNCC of a correlation falls below the [`AutoLimits`], when the frame
//! is correlated again against the previous frame and that becomes the reference). The result is
//! always given at the original grid points X (Lagrangian): with `U_r(X)` the accumulated
//! displacement of the reference frame and Δ the increment field on frame r's grid,
//!
//! ```text
//! U_k(X) = U_r(X) + Δ(p),   F_k(X) = (I + ∇Δ(p)) · F_r(X),   p = X + U_r(X)
//! ```
//!
//! where `Δ(p)` is the bilinear blend, over the four grid points around p, of each point's own
//! first-order warp evaluated at p (`Δ_g + ∇Δ_g · (p − x_g)`): exact for an affine increment,
//! continuous across cells, with no smoothing beyond a cell (a corner that is not ok is left
//! out and the weights renormalised when the ok corners hold at least half the weight; else the
//! point is lost with the status of the nearest corner, or `leaves-image` when p is off the
//! grid). `∇Δ(p)` is blended the same way. The predicted σ adds up as a random walk:
//! `σ_k² = σ_r² + σ_Δ(p)²` (the increments' noises are independent). A point lost once stays
//! lost. With `fixed`, `U_r = 0` and p = X: the field is the direct correlation's, bit for bit.
//!
//! The first frame's [`PreparedReference`] is kept; in `incremental` and `auto` each new
//! reference is prepared when it is adopted (one pre-filter, spline and gradient pass per
//! frame), and the previous increment seeds the next correlation (same grid, nearly the same
//! motion in a steady ramp).

use super::{correlate_prepared, CorrelateOptions, Correlation, Mask, PreparedReference};
use crate::error::{Error, Result};
use crate::field::{Field, Grid, Point, Status, Warp};
use crate::image::Image;
use serde::{Deserialize, Serialize};

/// How the reference moves through a sequence (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReferenceMode {
    /// Every frame against the first.
    #[default]
    Fixed,
    /// Every frame against the previous one.
    Incremental,
    /// Against the first until the correlation degrades ([`AutoLimits`]), then against the
    /// previous frame, which becomes the reference.
    Auto,
}

impl std::str::FromStr for ReferenceMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "fixed" => Ok(ReferenceMode::Fixed),
            "incremental" => Ok(ReferenceMode::Incremental),
            "auto" => Ok(ReferenceMode::Auto),
            _ => Err(Error::setting(
                "reference",
                format!("reference mode '{s}': expected fixed, incremental or auto"),
            )),
        }
    }
}

/// When `auto` moves the reference: a correlation against the current reference with fewer ok
/// points than `min_ok_share` of the original grid's tracked points, or a median ZNCC below
/// `min_median_zncc`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AutoLimits {
    /// Least share of the still-tracked points that must be ok.
    pub min_ok_share: f64,
    /// Least median ZNCC of the ok points.
    pub min_median_zncc: f64,
}

impl Default for AutoLimits {
    fn default() -> Self {
        AutoLimits {
            min_ok_share: 0.95,
            min_median_zncc: 0.9,
        }
    }
}

/// One frame of a tracked sequence.
#[derive(Clone, Debug)]
pub struct Tracked {
    /// The accumulated field at the original grid points.
    pub field: Field,
    /// Index (0-based, in the order frames were given) of the frame this one was correlated
    /// against.
    pub reference_index: usize,
    /// The correlation against that frame (on its grid).
    pub increment: Correlation,
}

/// The state of a sequence being tracked (module docs).
pub struct Tracker {
    mode: ReferenceMode,
    limits: AutoLimits,
    opts: CorrelateOptions,
    /// The reference the next frame is correlated against, its index and accumulated field.
    reference: PreparedReference,
    reference_index: usize,
    reference_field: Field,
    /// The last frame (for `auto`), its index and accumulated field.
    last: Option<(Image, usize, Field)>,
    /// The last increment, the next correlation's starting field.
    guess: Option<Field>,
    frames_seen: usize,
}

impl Tracker {
    /// Starts a sequence at `first` (the reference of the original grid). The mask applies to
    /// the original reference only; later references are the deformed material and are not
    /// masked (their grid points outside the material are simply not used).
    pub fn new(
        first: &Image,
        opts: &CorrelateOptions,
        mask: Option<&Mask>,
        mode: ReferenceMode,
        limits: AutoLimits,
    ) -> Result<Tracker> {
        if !(limits.min_ok_share.is_finite()
            && (0.0..=1.0).contains(&limits.min_ok_share)
            && limits.min_median_zncc.is_finite()
            && (-1.0..=1.0).contains(&limits.min_median_zncc))
        {
            return Err(Error::param(format!(
                "auto reference limits {limits:?}: expected shares and ZNCC in 0..1"
            )));
        }
        let reference = PreparedReference::new(first, opts, mask)?;
        let grid = super::make_grid(first.width(), first.height(), opts)?;
        let zero = zero_field(grid);
        Ok(Tracker {
            mode,
            limits,
            opts: opts.clone(),
            reference,
            reference_index: 0,
            reference_field: zero,
            last: None,
            guess: None,
            frames_seen: 1,
        })
    }

    /// The next frame of the sequence: its accumulated field at the original grid points.
    pub fn next(&mut self, frame: &Image) -> Result<Tracked> {
        let index = self.frames_seen;
        self.frames_seen += 1;
        // the last increment seeds this one when it is on this reference's grid
        let grid = super::make_grid(frame.width(), frame.height(), &self.reference.opts)?;
        let guess = self.guess.as_ref().filter(|g| g.grid == grid);
        let inc = correlate_prepared(&self.reference, frame, guess)?;
        let mut result = (inc, self.reference_index);
        if self.mode == ReferenceMode::Auto
            && degraded(&self.reference_field, &result.0, &self.limits)
        {
            if let Some((img, li, lf)) = self.last.take() {
                if li != self.reference_index {
                    // move the reference to the last good frame and correlate again
                    self.adopt(&img, li, lf)?;
                    self.guess = None;
                    result = (
                        correlate_prepared(&self.reference, frame, None)?,
                        self.reference_index,
                    );
                }
            }
        }
        let (inc, reference_index) = result;
        let field = compose(&self.reference_field, &inc.field, self.reference_index == 0)?;
        self.guess = Some(inc.field.clone());
        match self.mode {
            ReferenceMode::Fixed => {}
            ReferenceMode::Incremental => self.adopt(frame, index, field.clone())?,
            ReferenceMode::Auto => self.last = Some((frame.clone(), index, field.clone())),
        }
        Ok(Tracked {
            field,
            reference_index,
            increment: inc,
        })
    }

    /// Makes `img` (frame `index`, accumulated field `field`) the reference ([`prepare_at`]).
    fn adopt(&mut self, img: &Image, index: usize, field: Field) -> Result<()> {
        self.reference = prepare_at(img, &field, &self.opts).map_err(|e| match e {
            Error::Measurement(m) => Error::Measurement(format!("frame {index}: {m}")),
            e => e,
        })?;
        self.reference_index = index;
        self.reference_field = field;
        Ok(())
    }
}

/// `img` prepared as the reference of the points of `field` (its accumulated displacements at
/// the original grid points): the grid covers where the tracked points are now (their bounding
/// box, a grid step and half a subset to spare, within the frame), with the options' step, so it
/// follows the material wherever it has moved; no mask (the material itself is the region).
pub fn prepare_at(
    img: &Image,
    field: &Field,
    opts: &CorrelateOptions,
) -> Result<PreparedReference> {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (k, p) in field.points.iter().enumerate().filter(|(_, p)| p.is_ok()) {
        let (x, y) = field.grid.position_of(k);
        let (px, py) = (x as f64 + p.warp.u, y as f64 + p.warp.v);
        (x0, y0, x1, y1) = (x0.min(px), y0.min(py), x1.max(px), y1.max(py));
    }
    if x0 > x1 {
        return Err(Error::Measurement(
            "no point of the sequence is tracked any more".into(),
        ));
    }
    let pad = (opts.step + opts.subset / 2 + 1) as f64;
    let clip = |v: f64, n: usize| v.clamp(0.0, n as f64) as usize;
    let (w, h) = (img.width(), img.height());
    let mut o = opts.clone();
    o.roi = Some(super::Roi {
        x0: clip((x0 - pad).floor(), w),
        y0: clip((y0 - pad).floor(), h),
        x1: clip((x1 + pad).ceil() + 1.0, w),
        y1: clip((y1 + pad).ceil() + 1.0, h),
    });
    PreparedReference::new(img, &o, None)
}

/// Whether correlation `c` falls below `limits` over the points `base` still tracks.
pub fn degraded(base: &Field, c: &Correlation, limits: &AutoLimits) -> bool {
    let tracked = base.valid_count().max(1);
    let mut z: Vec<f64> = c
        .field
        .points
        .iter()
        .filter(|p| p.is_ok())
        .map(|p| p.zncc)
        .collect();
    let ok_share = z.len() as f64 / tracked as f64;
    z.sort_by(f64::total_cmp);
    let median = z.get(z.len() / 2).copied().unwrap_or(f64::NAN);
    !(ok_share >= limits.min_ok_share && median >= limits.min_median_zncc)
}

/// The zero field on `grid`: every point ok, no displacement, σ 0 (the first frame's own
/// accumulated field).
pub fn zero_field(grid: Grid) -> Field {
    Field {
        grid,
        points: vec![
            Point {
                sigma_u: 0.0,
                sigma_v: 0.0,
                ..Point::from_warp(Warp::ZERO)
            };
            grid.len()
        ],
    }
}

/// `U_k = U_r + Δ(X + U_r)` at every point of `base` (module docs); `direct` (the reference is
/// the original frame, `U_r = 0`) takes the increment's points as they are.
pub fn compose(base: &Field, inc: &Field, direct: bool) -> Result<Field> {
    if direct {
        if inc.grid != base.grid {
            return Err(Error::Mismatch(
                "the increment is not on the original grid".into(),
            ));
        }
        return Ok(inc.clone());
    }
    let g = inc.grid;
    let points = base
        .points
        .iter()
        .enumerate()
        .map(|(k, b)| {
            if !b.is_ok() {
                return *b;
            }
            let (x, y) = base.grid.position_of(k);
            let p = [x as f64 + b.warp.u, y as f64 + b.warp.v];
            match sample(&g, &inc.points, p) {
                Err(status) => Point::invalid(status),
                Ok((d, var_u, var_v, zncc)) => {
                    // F_k = (I + ∇Δ) F_r
                    let (a11, a12, a21, a22) = (1.0 + d.ux, d.uy, d.vx, 1.0 + d.vy);
                    let (b11, b12, b21, b22) =
                        (1.0 + b.warp.ux, b.warp.uy, b.warp.vx, 1.0 + b.warp.vy);
                    let warp = Warp {
                        u: b.warp.u + d.u,
                        v: b.warp.v + d.v,
                        ux: a11 * b11 + a12 * b21 - 1.0,
                        uy: a11 * b12 + a12 * b22,
                        vx: a21 * b11 + a22 * b21,
                        vy: a21 * b12 + a22 * b22 - 1.0,
                    };
                    Point {
                        warp,
                        zncc,
                        iterations: 0,
                        status: Status::Ok,
                        sigma_u: (b.sigma_u * b.sigma_u + var_u).sqrt(),
                        sigma_v: (b.sigma_v * b.sigma_v + var_v).sqrt(),
                        subset_px: b.subset_px,
                    }
                }
            }
        })
        .collect();
    Ok(Field {
        grid: base.grid,
        points,
    })
}

/// The increment at position `p`: the blend of the four surrounding points' own warps at p
/// (module docs), with the blended σ² of u and v and the lowest corner ZNCC; the status of the
/// point lost otherwise.
fn sample(
    g: &Grid,
    pts: &[Point],
    p: [f64; 2],
) -> std::result::Result<(Warp, f64, f64, f64), Status> {
    let step = g.step as f64;
    let fx = (p[0] - g.x0 as f64) / step;
    let fy = (p[1] - g.y0 as f64) / step;
    if !(fx.is_finite() && fy.is_finite())
        || fx < 0.0
        || fy < 0.0
        || fx > (g.nx - 1) as f64
        || fy > (g.ny - 1) as f64
    {
        return Err(Status::LeavesImage);
    }
    let (i0, j0) = (
        (fx.floor() as usize).min(g.nx.saturating_sub(2)),
        (fy.floor() as usize).min(g.ny.saturating_sub(2)),
    );
    let (tx, ty) = (fx - i0 as f64, fy - j0 as f64);
    let mut acc = Warp::ZERO;
    let (mut wsum, mut vu, mut vv, mut zmin) = (0.0, 0.0, 0.0, f64::INFINITY);
    let mut nearest = (f64::INFINITY, Status::Unreached);
    for (di, dj, w) in [
        (0, 0, (1.0 - tx) * (1.0 - ty)),
        (1, 0, tx * (1.0 - ty)),
        (0, 1, (1.0 - tx) * ty),
        (1, 1, tx * ty),
    ] {
        let (i, j) = ((i0 + di).min(g.nx - 1), (j0 + dj).min(g.ny - 1));
        let q = &pts[j * g.nx + i];
        let d = (tx - di as f64).powi(2) + (ty - dj as f64).powi(2);
        if d < nearest.0 {
            nearest = (d, q.status);
        }
        if !q.is_ok() || w == 0.0 {
            continue;
        }
        let (gx, gy) = g.position(i, j);
        let at = q.warp.shifted(p[0] - gx as f64, p[1] - gy as f64);
        acc.u += w * at.u;
        acc.v += w * at.v;
        acc.ux += w * at.ux;
        acc.uy += w * at.uy;
        acc.vx += w * at.vx;
        acc.vy += w * at.vy;
        vu += w * q.sigma_u * q.sigma_u;
        vv += w * q.sigma_v * q.sigma_v;
        zmin = zmin.min(q.zncc);
        wsum += w;
    }
    if wsum < 0.5 {
        return Err(if nearest.1 == Status::Ok {
            Status::Unreached
        } else {
            nearest.1
        });
    }
    let s = 1.0 / wsum;
    Ok((
        Warp {
            u: acc.u * s,
            v: acc.v * s,
            ux: acc.ux * s,
            uy: acc.uy * s,
            vx: acc.vx * s,
            vy: acc.vy * s,
        },
        vu * s,
        vv * s,
        zmin,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(g: Grid, f: impl Fn(f64, f64) -> Warp) -> Field {
        Field {
            grid: g,
            points: (0..g.len())
                .map(|k| {
                    let (x, y) = g.position_of(k);
                    Point {
                        sigma_u: 0.01,
                        sigma_v: 0.02,
                        ..Point::from_warp(f(x as f64, y as f64))
                    }
                })
                .collect(),
        }
    }

    #[test]
    fn affine_increments_compose_exactly() {
        let g = Grid {
            x0: 10,
            y0: 10,
            step: 7,
            nx: 30,
            ny: 20,
        };
        // U_r: a stretch of 10 % in x about (100, 80); Δ: a rotation-like affine map
        let a = |x: f64, y: f64| Warp {
            u: 0.1 * (x - 100.0),
            ux: 0.1,
            uy: 0.0,
            v: 0.02 * (y - 80.0),
            vx: 0.0,
            vy: 0.02,
        };
        let b = |x: f64, y: f64| Warp {
            u: 0.5 + 0.03 * x - 0.05 * y,
            ux: 0.03,
            uy: -0.05,
            v: -1.0 + 0.05 * x + 0.01 * y,
            vx: 0.05,
            vy: 0.01,
        };
        let base = field(g, a);
        let inc = field(g, b);
        let out = compose(&base, &inc, false).unwrap();
        let mut checked = 0;
        for (k, p) in out.points.iter().enumerate() {
            let (x, y) = g.position_of(k);
            let (x, y) = (x as f64, y as f64);
            let ua = a(x, y);
            let (px, py) = (x + ua.u, y + ua.v);
            if !p.is_ok() {
                // only where the moved point left the increment's grid
                assert_eq!(p.status, Status::LeavesImage);
                continue;
            }
            let ub = b(px, py);
            assert!((p.warp.u - (ua.u + ub.u)).abs() < 1e-9);
            assert!((p.warp.v - (ua.v + ub.v)).abs() < 1e-9);
            // F = (I + B)(I + A)
            assert!((p.warp.ux - ((1.03 * 1.1) - 1.0)).abs() < 1e-12);
            assert!((p.warp.uy - (-0.05 * 1.02)).abs() < 1e-12);
            assert!((p.warp.vx - (0.05 * 1.1)).abs() < 1e-12);
            assert!((p.warp.vy - (1.01 * 1.02 - 1.0)).abs() < 1e-12);
            // σ adds as a random walk
            assert!((p.sigma_u - (2.0f64 * 1e-4).sqrt()).abs() < 1e-12);
            checked += 1;
        }
        assert!(checked > 400, "{checked}");
        // a direct composition is the increment itself
        assert_eq!(
            compose(&field(g, |_, _| Warp::ZERO), &inc, true).unwrap(),
            inc
        );
    }

    #[test]
    fn a_lost_corner_is_left_out_or_loses_the_point() {
        let g = Grid {
            x0: 0,
            y0: 0,
            step: 10,
            nx: 3,
            ny: 3,
        };
        let mut inc = field(g, |_, _| Warp::translation(1.0, 2.0));
        inc.points[4] = Point::invalid(Status::Diverged); // the centre (10, 10)
                                                          // near (0, 0): the centre's weight is small, the others carry it
        let s = sample(&g, &inc.points, [2.0, 2.0]).unwrap();
        assert!((s.0.u - 1.0).abs() < 1e-12 && (s.0.v - 2.0).abs() < 1e-12);
        // at the centre: the point is lost with the centre's status
        assert_eq!(
            sample(&g, &inc.points, [10.0, 10.0]).unwrap_err(),
            Status::Diverged
        );
        assert_eq!(
            sample(&g, &inc.points, [25.0, 1.0]).unwrap_err(),
            Status::LeavesImage
        );
    }
}
