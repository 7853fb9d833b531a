//! Sequences: the displacement of every point of the original reference grid through a series
//! of frames, with a fixed, an incremental (updated) or an automatically moved reference.
//!
//! Each frame k is correlated against the current reference frame r (the first frame for
//! `fixed`; the previous frame for `incremental`; for `auto` the first frame until the share of
//! ok points or the median ZNCC of a correlation falls below the [`AutoLimits`], when the frame
//! is correlated again against the previous frame and that becomes the reference, starting
//! from the increment the degraded correlation implies, [`increment_guess`]). The result is
//! always given at the original grid points X (Lagrangian). Against a later reference r the
//! points are measured where the material points are in frame r: point k's subset is centred
//! at `c = round(p)`, `p = X + U_r(X)` ([`Placement`]; the original grid's rows and columns still
//! say which points are neighbours), so every frame solves the same points, whatever the
//! material has done, and nothing is interpolated. With Δ the increment at c (its first-order
//! warp, `Δ(p) = Δ_c + ∇Δ_c · (p − c)`, exact for an affine increment over the subset),
//!
//! ```text
//! U_k(X) = U_r(X) + Δ(p),   F_k(X) = (I + ∇Δ) · F_r(X)
//! ```
//!
//! and the predicted σ adds up as a random walk, `σ_k² = σ_r² + σ_Δ²` (the increments' noises
//! are independent). With `fixed`, `U_r = 0` and p = X: the field is the direct correlation's,
//! bit for bit.
//!
//! A point lost on the way stays lost unless it is **re-found** against the original reference
//! ([`refind`], every frame of `incremental` and `auto` whose reference is not the original):
//! the lost points are solved directly from frame 0 to frame k, together with the ok points
//! next to them; those start from their accumulated warps, a lost point next to one from the
//! best-correlated ok neighbour's accumulated warp moved to it, and the propagation carries
//! the motion on into a lost patch (with no ok point left, FFT seeds start it, as in any
//! correlation). A lost point is kept when it comes out ok: the
//! correlation's consistency passes have then judged it against neighbours measured the same
//! way (the ok neighbours keep their accumulated values). A re-found
//! point carries the direct correlation's values and σ, and its accumulation starts anew there.
//!
//! Each correlation's deformed-frame pre-filter is matched through the warp its starting
//! field implies ([`super::matched_prefilter`]): against the original the accumulated
//! gradient (in `fixed` mode, and when re-finding), against a later reference the increment's
//! (rarely beyond the 5 % that calls for it); a frame that becomes the next reference is
//! filtered as the original was.
//!
//! The first frame's [`PreparedReference`] is kept; in `incremental` and `auto` each new
//! reference is prepared whole when it is adopted (one pre-filter, spline and gradient pass per
//! frame, no mask: the placed points are the material), and the previous increment seeds the
//! next correlation (the same points, nearly the same motion in a steady ramp). Memory does not
//! grow with the sequence: two prepared frames and three fields of the original grid's size.

use super::{
    correlate_matched, CorrelateOptions, Correlation, Deformed, Mask, Placement, PreparedReference,
};
use crate::error::{Error, Result};
use crate::field::{Field, Grid, Point, Status, Warp};
use crate::image::Image;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// How the reference moves through a sequence (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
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
    /// The correlation against that frame, on the original grid's topology (point k measured
    /// where the material point was in the reference frame, module docs).
    pub increment: Correlation,
    /// Points lost earlier and re-found against the original reference in this frame.
    pub refound: usize,
}

/// The state of a sequence being tracked (module docs).
pub struct Tracker {
    mode: ReferenceMode,
    limits: AutoLimits,
    /// The original reference (frame 0, with the mask).
    original: PreparedReference,
    /// The reference the next frame is correlated against when it is not the original, its
    /// index and accumulated field.
    reference: Option<PreparedReference>,
    reference_index: usize,
    reference_field: Field,
    /// The last frame (for `auto`), its index and accumulated field.
    last: Option<(Image, usize, Field)>,
    /// The last increment, the next correlation's starting field.
    guess: Option<Field>,
    frames_seen: usize,
    /// The last frame's buffers as a deformed frame, refilled by the next (unless the last
    /// frame became the reference).
    spare: Option<Deformed>,
}

impl Tracker {
    /// Starts a sequence at `first` (the reference of the original grid). The mask applies to
    /// the original reference only; later references are the deformed material and are not
    /// masked (the points placed on them are the material, module docs).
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
        let original = PreparedReference::new(first, opts, mask)?;
        let grid = super::make_grid(first.width(), first.height(), opts)?;
        Ok(Tracker {
            mode,
            limits,
            original,
            reference: None,
            reference_index: 0,
            reference_field: zero_field(grid),
            last: None,
            guess: None,
            frames_seen: 1,
            spare: None,
        })
    }

    /// The next frame of the sequence: its accumulated field at the original grid points.
    pub fn next(&mut self, frame: &Image) -> Result<Tracked> {
        let index = self.frames_seen;
        self.frames_seen += 1;
        let (w, h) = self.original.size();
        super::check_sizes(w, h, frame)?;
        let mut def = self
            .spare
            .take()
            .unwrap_or_else(|| Deformed::empty(&self.original.opts));
        def.refill(frame, &self.original.opts, None)?;
        let guess = self.guess.take();
        let mut inc = self.against_reference(&mut def, frame, guess.as_ref())?;
        if self.mode == ReferenceMode::Auto && degraded(&self.reference_field, &inc, &self.limits) {
            if let Some((img, li, lf)) = self.last.take() {
                if li != self.reference_index {
                    // move the reference to the last good frame and correlate again, starting
                    // where the degraded correlation put the points it kept
                    let old = self.accumulated(&inc)?;
                    let guess = increment_guess(&old, &lf)?;
                    self.adopt(&img, li, lf)?;
                    inc = self.against_reference(&mut def, frame, Some(&guess))?;
                }
            }
        }
        let mut field = self.accumulated(&inc)?;
        let refound = if self.reference.is_some() {
            refind_with(&self.original, &mut def, frame, &mut field)?
        } else {
            0
        };
        self.guess = Some(inc.field.clone());
        let reference_index = self.reference_index;
        match self.mode {
            ReferenceMode::Fixed => self.spare = Some(def),
            ReferenceMode::Incremental => {
                // this frame's preparation as a deformed frame is most of its preparation as
                // the next reference
                check_tracked(index, &field)?;
                // the next reference is filtered as the original was, not through a warp
                if def.matched.is_some() {
                    def.rematch(frame, &self.original.opts, None);
                }
                self.reference = Some(PreparedReference::from_deformed(
                    frame,
                    def,
                    &self.original.opts,
                    self.original.prefilter,
                ));
                self.reference_index = index;
                self.reference_field = field.clone();
            }
            ReferenceMode::Auto => {
                self.last = Some((frame.clone(), index, field.clone()));
                self.spare = Some(def);
            }
        }
        Ok(Tracked {
            field,
            reference_index,
            increment: inc,
            refound,
        })
    }

    /// The correlation of `def` against the current reference: on the original grid against
    /// the original, else at the tracked points' places in the current reference.
    fn against_reference(
        &self,
        def: &mut Deformed,
        frame: &Image,
        guess: Option<&Field>,
    ) -> Result<Correlation> {
        let t0 = Instant::now();
        match &self.reference {
            None => correlate_matched(&self.original, def, frame, None, guess, t0),
            Some(r) => {
                let at = placement(&self.reference_field);
                correlate_matched(r, def, frame, Some(&at), guess, t0)
            }
        }
    }

    /// The accumulated field of a correlation `inc` against the current reference.
    fn accumulated(&self, inc: &Correlation) -> Result<Field> {
        match &self.reference {
            None => Ok(inc.field.clone()),
            Some(_) => compose(
                &self.reference_field,
                &inc.field,
                &placement(&self.reference_field),
            ),
        }
    }

    /// Makes `img` (frame `index`, accumulated field `field`) the reference.
    fn adopt(&mut self, img: &Image, index: usize, field: Field) -> Result<()> {
        check_tracked(index, &field)?;
        self.reference = Some(PreparedReference::new(img, &self.original.opts, None)?);
        self.reference_index = index;
        self.reference_field = field;
        Ok(())
    }
}

/// An error when frame `index`'s accumulated field has no ok point left to track.
fn check_tracked(index: usize, field: &Field) -> Result<()> {
    if field.valid_count() == 0 {
        return Err(Error::Measurement(format!(
            "frame {index}: no point of the sequence is tracked any more"
        )));
    }
    Ok(())
}

/// Where the points of `field` (accumulated displacements at the original grid points) are in
/// its frame, rounded to pixels ([`Placement::rounded`]); a point that is not ok is not placed.
pub(crate) fn placement(field: &Field) -> Placement {
    Placement::rounded(field.grid, |k| {
        let p = &field.points[k];
        p.is_ok().then(|| {
            let (x, y) = field.grid.position_of(k);
            [x as f64 + p.warp.u, y as f64 + p.warp.v]
        })
    })
}

/// `frame` correlated against `against` (an earlier frame of the sequence, prepared whole with
/// the sequence's options and no mask) at the places of `base`'s points in it, composed onto
/// `base` (its accumulated field): the increment (on `base`'s grid) and the frame's accumulated
/// field. `guess` (on `base`'s grid) supplies starting warps.
pub fn step(
    against: &PreparedReference,
    base: &Field,
    frame: &Image,
    guess: Option<&Field>,
) -> Result<(Correlation, Field)> {
    let at = placement(base);
    let inc = super::correlate_at(against, frame, &at, guess)?;
    let field = compose(base, &inc.field, &at)?;
    Ok((inc, field))
}

/// A starting field for the increment out of frame k−1, from the accumulated fields of frames
/// k−1 (`last`) and k−2 (`before`, the zero field when k−2 is the original reference), both on
/// the original grid: the increment into k−1 again, `U_{k−1} − U_{k−2}` with the gradient
/// `F_{k−1}·F_{k−2}⁻¹ − I` (a steady ramp moves about as much each frame). A point not ok in
/// both is left without a guess.
pub(crate) fn increment_guess(last: &Field, before: &Field) -> Result<Field> {
    if last.grid != before.grid || last.points.len() != before.points.len() {
        return Err(Error::Mismatch(
            "the two frames' fields are on different grids".into(),
        ));
    }
    let points = last
        .points
        .iter()
        .zip(&before.points)
        .map(|(a, b)| {
            if !(a.is_ok() && b.is_ok()) {
                return Point::invalid(Status::Unreached);
            }
            let (a11, a12, a21, a22) = (1.0 + a.warp.ux, a.warp.uy, a.warp.vx, 1.0 + a.warp.vy);
            let (b11, b12, b21, b22) = (1.0 + b.warp.ux, b.warp.uy, b.warp.vx, 1.0 + b.warp.vy);
            let det = b11 * b22 - b12 * b21;
            if !(det.is_finite() && det.abs() > 1e-9) {
                return Point::invalid(Status::Unreached);
            }
            // F_b⁻¹ = [b22, −b12; −b21, b11] / det
            let (i11, i12, i21, i22) = (b22 / det, -b12 / det, -b21 / det, b11 / det);
            Point::from_warp(Warp {
                u: a.warp.u - b.warp.u,
                v: a.warp.v - b.warp.v,
                ux: a11 * i11 + a12 * i21 - 1.0,
                uy: a11 * i12 + a12 * i22,
                vx: a21 * i11 + a22 * i21,
                vy: a21 * i12 + a22 * i22 - 1.0,
            })
        })
        .collect();
    Ok(Field {
        grid: last.grid,
        points,
    })
}

/// Re-finds the lost points of `field` (frame `frame`'s accumulated field) against the
/// original reference `original` (module docs); returns how many it re-found.
pub(crate) fn refind(
    original: &PreparedReference,
    frame: &Image,
    field: &mut Field,
) -> Result<usize> {
    let (w, h) = original.size();
    super::check_sizes(w, h, frame)?;
    let mut def = Deformed::new(frame, &original.opts, None)?;
    refind_with(original, &mut def, frame, field)
}

/// [`refind`] on a deformed frame prepared from `frame`.
fn refind_with(
    original: &PreparedReference,
    def: &mut Deformed,
    frame: &Image,
    field: &mut Field,
) -> Result<usize> {
    let g = field.grid;
    if field.points.len() != g.len() {
        return Err(Error::Mismatch(
            "a field whose points do not fill its grid".into(),
        ));
    }
    // each lost point with an ok 8-neighbour: the best-correlated one's warp moved to it
    let pitch = g.step as f64;
    let neighbours = |k: usize| {
        let (i, j) = ((k % g.nx) as i64, (k / g.nx) as i64);
        (-1..=1i64)
            .flat_map(move |dj| (-1..=1i64).map(move |di| (di, dj)))
            .filter_map(move |(di, dj)| {
                let (a, b) = (i + di, j + dj);
                ((di, dj) != (0, 0) && a >= 0 && b >= 0 && a < g.nx as i64 && b < g.ny as i64)
                    .then(|| (b as usize * g.nx + a as usize, di as f64, dj as f64))
            })
    };
    if field.points.iter().all(Point::is_ok) {
        return Ok(0);
    }
    let mut guesses: Vec<Option<Warp>> = vec![None; g.len()];
    for (k, p) in field.points.iter().enumerate() {
        if p.is_ok() {
            continue;
        }
        let best = neighbours(k)
            .filter(|&(n, _, _)| field.points[n].is_ok())
            .max_by(|a, b| field.points[a.0].zncc.total_cmp(&field.points[b.0].zncc));
        if let Some((n, di, dj)) = best {
            // the neighbour is at X_k − (di, dj)·pitch
            guesses[k] = Some(field.points[n].warp.shifted(-di * pitch, -dj * pitch));
        }
    }
    // every lost point and the ok 8-neighbours of those with a guess (from their own
    // accumulated warps) are solved the same way: the propagation carries the motion from the
    // edge of a lost patch into it, and the consistency passes judge each lost point against
    // neighbours measured like it
    let mut solve = field.points.iter().map(|p| !p.is_ok()).collect::<Vec<_>>();
    for (k, _) in guesses.iter().enumerate().filter(|(_, w)| w.is_some()) {
        for (n, _, _) in neighbours(k) {
            if field.points[n].is_ok() {
                solve[n] = true;
            }
        }
    }
    let at = Placement {
        grid: g,
        centres: (0..g.len())
            .map(|k| solve[k].then(|| g.position_of(k)))
            .collect(),
    };
    let initial = Field {
        grid: g,
        points: (0..g.len())
            .map(|k| match guesses[k] {
                Some(w) => Point::from_warp(w),
                None if solve[k] => Point::from_warp(field.points[k].warp),
                None => Point::invalid(Status::Unreached),
            })
            .collect(),
    };
    let direct = correlate_matched(
        original,
        def,
        frame,
        Some(&at),
        Some(&initial),
        Instant::now(),
    )?;
    let mut refound = 0;
    for (k, q) in direct.field.points.iter().enumerate() {
        if !field.points[k].is_ok() && q.is_ok() {
            field.points[k] = *q;
            refound += 1;
        }
    }
    Ok(refound)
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
pub(crate) fn zero_field(grid: Grid) -> Field {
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

/// `U_k = U_r + Δ(p)` at every point of `base` (module docs): `inc` is the increment measured
/// at the places `at` of the points of `base` (both on `base`'s grid). A point lost in the
/// increment is lost with its status; one already lost stays as it is.
pub(crate) fn compose(base: &Field, inc: &Field, at: &Placement) -> Result<Field> {
    let g = base.grid;
    if inc.grid != g || at.grid != g || inc.points.len() != g.len() || at.centres.len() != g.len() {
        return Err(Error::Mismatch(
            "the increment is not on the sequence's grid".into(),
        ));
    }
    let points = base
        .points
        .iter()
        .enumerate()
        .map(|(k, b)| {
            if !b.is_ok() {
                return *b;
            }
            let q = &inc.points[k];
            let Some((cx, cy)) = at.centres[k].filter(|_| q.is_ok()) else {
                return Point::invalid(if q.is_ok() {
                    Status::LeavesImage
                } else {
                    q.status
                });
            };
            let (x, y) = g.position_of(k);
            let p = [x as f64 + b.warp.u, y as f64 + b.warp.v];
            let d = q.warp.shifted(p[0] - cx as f64, p[1] - cy as f64);
            // F_k = (I + ∇Δ) F_r
            let (a11, a12, a21, a22) = (1.0 + d.ux, d.uy, d.vx, 1.0 + d.vy);
            let (b11, b12, b21, b22) = (1.0 + b.warp.ux, b.warp.uy, b.warp.vx, 1.0 + b.warp.vy);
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
                zncc: q.zncc,
                iterations: q.iterations,
                status: Status::Ok,
                sigma_u: b.sigma_u.hypot(q.sigma_u),
                sigma_v: b.sigma_v.hypot(q.sigma_v),
                subset_px: q.subset_px,
            }
        })
        .collect();
    Ok(Field { grid: g, points })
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
            u: 0.1 * (x - 100.0) + 0.3,
            ux: 0.1,
            uy: 0.0,
            v: 0.02 * (y - 80.0) - 0.4,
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
        let at = placement(&base);
        // the increment measured at the rounded places
        let inc = Field {
            grid: g,
            points: (0..g.len())
                .map(|k| {
                    let (cx, cy) = at.centres[k].unwrap();
                    Point {
                        sigma_u: 0.01,
                        sigma_v: 0.02,
                        ..Point::from_warp(b(cx as f64, cy as f64))
                    }
                })
                .collect(),
        };
        let out = compose(&base, &inc, &at).unwrap();
        for (k, p) in out.points.iter().enumerate() {
            let (x, y) = g.position_of(k);
            let (x, y) = (x as f64, y as f64);
            let ua = a(x, y);
            let (px, py) = (x + ua.u, y + ua.v);
            // the place is the position rounded, not the position
            let (cx, cy) = at.centres[k].unwrap();
            assert!((cx as f64 - px).abs() <= 0.5 && (cy as f64 - py).abs() <= 0.5);
            let ub = b(px, py);
            assert!(p.is_ok());
            assert!((p.warp.u - (ua.u + ub.u)).abs() < 1e-9);
            assert!((p.warp.v - (ua.v + ub.v)).abs() < 1e-9);
            // F = (I + B)(I + A)
            assert!((p.warp.ux - ((1.03 * 1.1) - 1.0)).abs() < 1e-12);
            assert!((p.warp.uy - (-0.05 * 1.02)).abs() < 1e-12);
            assert!((p.warp.vx - (0.05 * 1.1)).abs() < 1e-12);
            assert!((p.warp.vy - (1.01 * 1.02 - 1.0)).abs() < 1e-12);
            // σ adds as a random walk
            assert!((p.sigma_u - (2.0f64 * 1e-4).sqrt()).abs() < 1e-12);
            assert!((p.sigma_v - (2.0f64 * 4e-4).sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn the_increment_guess_undoes_the_earlier_frame() {
        let g = Grid {
            x0: 0,
            y0: 0,
            step: 10,
            nx: 3,
            ny: 2,
        };
        // U_{k−2}: a 10 % stretch in x; U_{k−1}: that followed by a small rotation-like map
        let b = field(g, |x, _| Warp {
            u: 0.1 * x,
            ux: 0.1,
            ..Warp::ZERO
        });
        let a = field(g, |x, _| Warp {
            u: 0.1 * x + 0.5,
            ux: 1.1 * 1.02 - 1.0,
            uy: -0.03,
            v: 0.2,
            vx: 0.04 * 1.1,
            vy: 0.01,
        });
        let mut before = b.clone();
        before.points[5] = Point::invalid(Status::Diverged);
        let guess = increment_guess(&a, &before).unwrap();
        let p = guess.points[0].warp;
        // F_a F_b⁻¹ = [[1.02, −0.03], [0.04, 1.01]]
        assert!((p.ux - 0.02).abs() < 1e-12 && (p.uy + 0.03).abs() < 1e-12);
        assert!((p.vx - 0.04).abs() < 1e-12 && (p.vy - 0.01).abs() < 1e-12);
        assert!((p.u - 0.5).abs() < 1e-12 && (p.v - 0.2).abs() < 1e-12);
        assert!(!guess.points[5].is_ok());
        let other = field(Grid { nx: 2, ..g }, |_, _| Warp::ZERO);
        assert!(increment_guess(&a, &other).is_err());
    }

    #[test]
    fn a_point_lost_in_the_increment_or_not_placed_is_lost_with_its_status() {
        let g = Grid {
            x0: 0,
            y0: 0,
            step: 10,
            nx: 3,
            ny: 3,
        };
        let mut base = field(g, |_, _| Warp::translation(1.0, 2.0));
        base.points[8] = Point::invalid(Status::NoTexture);
        let mut at = placement(&base);
        assert_eq!(at.centres[8], None);
        assert_eq!(at.centres[4], Some((11, 12)));
        at.centres[5] = None;
        let mut inc = field(g, |_, _| Warp::translation(0.5, 0.5));
        inc.points[4] = Point::invalid(Status::Diverged);
        let out = compose(&base, &inc, &at).unwrap();
        assert_eq!(out.points[4].status, Status::Diverged);
        assert_eq!(out.points[5].status, Status::LeavesImage);
        // a point lost before stays as it was
        assert_eq!(out.points[8].status, Status::NoTexture);
        assert!(out.points[8].warp.u.is_nan());
        assert!(out.points[4].warp.u.is_nan() && out.points[5].warp.v.is_nan());
        assert!((out.points[0].warp.u - 1.5).abs() < 1e-12);
        // an increment on another grid is refused
        let other = field(Grid { nx: 2, ..g }, |_, _| Warp::ZERO);
        assert!(compose(&base, &other, &at).is_err());
    }
}
