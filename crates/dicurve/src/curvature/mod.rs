//! Side-view curvature: the bent strip (the actuator seen edge-on) measured from one image.
//!
//! Conventions: image coordinates in px, pixel (i, j) centred at (i, j), y down; intensities
//! are fractions of full scale. **Positive curvature = the strip bows toward the top of the
//! image** (the dome lies above the chord) when it leaves its clamp horizontally toward +x, as in
//! [`crate::synth::side`]. The sign is read from the **turning sense**, which stays meaningful
//! past a half circle: followed from the root to the tip, a strip whose root tangent points
//! toward +x has κ > 0 when it turns clockwise on screen; one whose root tangent points toward −x
//! (a clamp on the right), when it turns counter-clockwise ([`leaving_sense`]: a root tangent
//! within 5° of vertical counts as +x). The turning is measured on the used centre line and
//! carried over the end margins at its mean curvature. The dome height carries the same sign.
//! A strip region that encloses a patch of background (the strip touches itself or its clamp,
//! or overlaps itself past a full turn) is refused, and so are a traced strip that turns
//! through more than a full circle and a measurement whose curvature would wind the traced
//! strip through more than a full turn.
//!
//! Steps (each in its own file):
//! 1. [`segment`]: Otsu threshold (or the user's), connected bright regions; exactly one strip
//!    must remain, or the image is refused with [`Error::Measurement`] saying why.
//! 2. [`centreline`]: a coarse centre line from geodesic distances inside the region, then
//!    intensity profiles normal to it; the half-level crossings of the two edges (sub-pixel) and
//!    their mid-points, the centre line. A second pass repeats the profiles along the smoothed
//!    mid-points.
//! 3. Ends (`ends.rs`): the clamp (or electrode block) at the root is where the profile width
//!    exceeds [`THICK_RATIO`] times the strip's median thickness; the root side can be forced
//!    ([`RootSide`], a root region). The centre line near each end is extended by a local
//!    quadratic fit; the free end is the half-level crossing along it, the root is the clamp
//!    face, found as the half-level crossing along lines parallel to the strip just outside it
//!    (the clamp is wider than the strip there). Centre-line points closer than the end margin
//!    `max(8, 0.6 t)` px (t the strip thickness) to either end are not used for the fits.
//! 4. Chord and dome: `c = |tip − root|`; the dome `h` is the largest distance of the centre line
//!    from the chord line, signed by the turning sense (above); it is read from a quadratic fit
//!    of the distance
//!    against arc length over ±[`DOME_WINDOW`] px (capped at a quarter of the centre line's
//!    length, at least 3 px) around the farthest point, so noise does not bias the maximum.
//!    Then `R = c²/(8h) + h/2` (signed like h; it holds for major arcs too, where h > c/2) and
//!    `κ = 1/R = 8h/(c² + 4h²)`, which is exactly 0 for a flat strip (R reported as infinite).
//! 5. [`circle`]: least-squares circle (algebraic, then geometric Levenberg–Marquardt) through
//!    the centre line, with its rms residual; `non_circular` flags a residual above
//!    [`CurvatureOptions::max_circle_rms_px`] (default [`DEFAULT_MAX_CIRCLE_RMS_PX`]: the
//!    mid-point noise of a well-focused strip is a few hundredths of a px, so an rms of half a
//!    pixel means the strip is not bent uniformly).
//!
//! 6. [`profile`]: the curvature along the arc κ(s), a local parabola over a window of
//!    [`CurvatureOptions::kappa_window_px`] at every centre-line point, and the mean curvature
//!    of stated segments ([`segment_means`]: stiffeners and the strip between them).
//!
//! A strip touching the image border is refused; the clamp block may touch it.

pub(crate) mod centreline;
pub(crate) mod circle;
mod ends;
pub mod overlay;
pub(crate) mod profile;
pub(crate) mod segment;
pub mod uncertainty;

pub use profile::{
    check_stiffeners, segment_means, SegmentCurvature, SegmentKind, DEFAULT_KAPPA_WINDOW_PX,
};

use crate::error::{Error, Result};
use crate::image::Image;
use serde::Serialize;

/// A background patch enclosed by the strip region of at least this share of the region's
/// area (and [`MIN_HOLE_PX`]) means the strip closes a loop: it touches itself or its clamp. A
/// dark speck inside a strip is far smaller.
pub(crate) const MIN_HOLE_SHARE: f64 = 0.05;
/// See [`MIN_HOLE_SHARE`] (px).
pub(crate) const MIN_HOLE_PX: f64 = 50.0;

/// Width over median strip thickness above which a profile is taken to cross the clamp.
pub(crate) const THICK_RATIO: f64 = 1.5;
/// Half-width of the quadratic fit at the dome (px of arc length).
pub(crate) const DOME_WINDOW: f64 = 50.0;
/// Default rms circle residual (px) above which the strip is flagged non-circular.
pub(crate) const DEFAULT_MAX_CIRCLE_RMS_PX: f64 = 0.5;

/// Which side of the image the clamped end (root) is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RootSide {
    /// The strip end with the smaller x (left in the image).
    Left,
    /// The strip end with the larger x (right in the image).
    Right,
    /// The strip end with the smaller y (top of the image).
    Top,
    /// The strip end with the larger y (bottom of the image).
    Bottom,
}

impl std::str::FromStr for RootSide {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "left" => Ok(RootSide::Left),
            "right" => Ok(RootSide::Right),
            "top" => Ok(RootSide::Top),
            "bottom" => Ok(RootSide::Bottom),
            _ => Err(Error::param(format!(
                "root side '{s}': expected left, right, top or bottom"
            ))),
        }
    }
}

/// Options of [`measure_side_view`] (deserialised with the field names as keys, absent ones at
/// their defaults, unknown ones an error).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurvatureOptions {
    /// Segmentation threshold (fraction of full scale); `None` = Otsu.
    pub threshold: Option<f64>,
    /// Force the root to the strip end on this side.
    pub root_side: Option<RootSide>,
    /// Force the root to the strip end nearest this rectangle `[x0, y0, x1, y1]` (px).
    pub root_region: Option<[f64; 4]>,
    /// RMS circle-fit residual (px) above which `non_circular` is set.
    pub max_circle_rms_px: f64,
    /// Least area (px) of a bright region to count as a strip.
    pub min_strip_area_px: usize,
    /// Smoothing length of the curvature along the arc, κ(s) (px of arc length).
    pub kappa_window_px: f64,
}

impl Default for CurvatureOptions {
    fn default() -> Self {
        CurvatureOptions {
            threshold: None,
            root_side: None,
            root_region: None,
            max_circle_rms_px: DEFAULT_MAX_CIRCLE_RMS_PX,
            min_strip_area_px: 200,
            kappa_window_px: DEFAULT_KAPPA_WINDOW_PX,
        }
    }
}

/// Least-squares circle through the centre line.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CircleFit {
    /// Centre (px); `None` when the best fit is a straight line.
    pub centre: Option<[f64; 2]>,
    /// Signed radius (px), infinite for a straight line.
    pub radius_px: f64,
    /// Signed curvature (1/px), positive bowing toward the top.
    pub curvature_per_px: f64,
    /// RMS geometric distance of the centre-line points from the circle (px).
    pub rms_residual_px: f64,
    /// Levenberg–Marquardt iterations of the geometric fit (at most 50).
    pub iterations: usize,
}

/// The measured geometry of one side view.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Curvature {
    /// Chord between root and free end (px).
    pub chord_px: f64,
    /// Dome height, signed positive toward the top of the image (px).
    pub dome_px: f64,
    /// `c²/(8h) + h/2`, signed like the dome; infinite when flat.
    pub radius_px: f64,
    /// `1/R` (1/px); 0 when flat.
    pub curvature_per_px: f64,
    /// The angle the centre line turns through from root to tip (degrees), signed like the
    /// curvature.
    pub turning_deg: f64,
    /// The least-squares circle through the centre line, signed the same way.
    pub circle: CircleFit,
    /// The circle fit's residual exceeds [`CurvatureOptions::max_circle_rms_px`].
    pub non_circular: bool,
    /// Centre-line point at the clamp face (px).
    pub root: [f64; 2],
    /// Unit tangent of the centre line at the root, pointing along the strip (image
    /// coordinates): its x sign says which way the strip leaves the clamp ([`leaving_sense`]).
    pub root_tangent: [f64; 2],
    /// Centre-line point at the free end (px).
    pub tip: [f64; 2],
    /// Centre-line point at the dome: the one nearest in arc length to the vertex of the dome
    /// fit (px).
    pub dome_point: [f64; 2],
    /// A clamp block was found at the root (else the root is just the chosen strip end).
    pub clamp_found: bool,
    /// Median strip thickness (px).
    pub thickness_px: f64,
    /// Threshold used (fraction of full scale).
    pub threshold: f64,
    /// Arc length of the strip from the clamp face to the free end along the centre line (px).
    pub length_px: f64,
    /// Centre-line points used for the fits, root to tip.
    pub centre_line: Vec<[f64; 2]>,
    /// Arc length of each centre-line point from the clamp face (px).
    pub arc_px: Vec<f64>,
    /// The curvature along the arc, κ(s), at each centre-line point (1/px, signed like
    /// `curvature_per_px`; NaN where its window holds too few points), smoothed over
    /// `kappa_window_px` ([`profile`]).
    pub kappa_profile_per_px: Vec<f64>,
    /// Smoothing length of `kappa_profile_per_px` (px of arc length).
    pub kappa_window_px: f64,
    /// The two edges at the same stations (one side, other side).
    pub edges: [Vec<[f64; 2]>; 2],
}

impl CurvatureOptions {
    /// Checks the options: a finite threshold, a positive circle-RMS limit and κ(s) window, an
    /// ordered root region. [`measure_side_view`] checks them too; a caller checks them once
    /// before any work.
    pub fn validate(&self) -> Result<()> {
        if let Some(t) = self.threshold {
            if !t.is_finite() {
                return Err(Error::param(format!("threshold {t}: expected a number")));
            }
        }
        if !(self.max_circle_rms_px > 0.0 && self.max_circle_rms_px.is_finite()) {
            return Err(Error::param(format!(
                "circle rms limit {}: expected a positive number of px",
                self.max_circle_rms_px
            )));
        }
        if !(self.kappa_window_px > 0.0 && self.kappa_window_px.is_finite()) {
            return Err(Error::param(format!(
                "curvature window {}: expected a positive length in px",
                self.kappa_window_px
            )));
        }
        if let Some(r) = self.root_region {
            if !r.iter().all(|v| v.is_finite()) || r[2] < r[0] || r[3] < r[1] {
                return Err(Error::param(format!(
                    "root region {r:?}: expected x0,y0,x1,y1 with x0 <= x1, y0 <= y1"
                )));
            }
        }
        Ok(())
    }
}

/// Measures chord, dome height, curvature and a circle fit of the one strip in a side view.
pub fn measure_side_view(img: &Image, opts: &CurvatureOptions) -> Result<Curvature> {
    opts.validate()?;
    let th = segment::threshold(img, opts.threshold)?;
    let region = segment::strip_region(img, th.value, opts.min_strip_area_px.max(1))?;
    let hole = region.largest_hole();
    if hole as f64 >= (MIN_HOLE_SHARE * region.area as f64).max(MIN_HOLE_PX) {
        return Err(Error::Measurement(format!(
            "the strip's outline encloses a {hole} px patch of background: the strip touches \
             itself or its clamp (or turns past a full circle), and chord and dome would be \
             wrong"
        )));
    }
    let line = ends::trace(img, &region, &th, opts).map_err(|e| {
        // a strip cut by the border confuses the tracing; say so rather than what broke
        match region.border_pixels.first() {
            Some(p) if !matches!(&e, Error::Measurement(m) if m.contains("border")) => {
                Error::Measurement(format!(
                    "the strip touches the image border (near x = {}, y = {}): the whole strip \
                     must be in view ({e})",
                    p[0], p[1]
                ))
            }
            _ => e,
        }
    })?;
    let (root, tip) = (line.root, line.tip);
    let pts = &line.centre;
    let (cx, cy) = (tip[0] - root[0], tip[1] - root[1]);
    let chord = (cx * cx + cy * cy).sqrt();
    if !(chord > 0.0 && chord.is_finite()) {
        return Err(Error::Measurement(
            "the strip's root and free end coincide: no chord".into(),
        ));
    }
    let (ux, uy) = (cx / chord, cy / chord);
    // the distance from the chord line, positive on its left side; its sign is set below
    let dist = |q: &[f64; 2]| (q[0] - root[0]) * uy - (q[1] - root[1]) * ux;
    let (h, dome_idx) = dome_height(pts, &line.s, &dist)?;
    // the turning between the first and last tangents, carried over the rest of the strip (the
    // end margins and half a tangent at each end) at its mean rate; the root tangent turned back
    // the same way from the first tangent
    let tr = turning(pts, line.thickness);
    let to_root = tr.first_mid + dist_px(root, pts[0]);
    let whole = line.s.last().copied().unwrap_or(0.0) - line.s.first().copied().unwrap_or(0.0)
        + dist_px(root, pts[0])
        + dist_px(tip, pts[pts.len() - 1]);
    let rate = if tr.covered > 0.0 {
        tr.angle / tr.covered
    } else {
        0.0
    };
    let turn = rate * whole;
    let back = -rate * to_root; // clockwise positive, so turning back is counter-clockwise
    let (sb, cb) = back.sin_cos();
    let root_dir = [
        tr.first[0] * cb - tr.first[1] * sb,
        tr.first[0] * sb + tr.first[1] * cb,
    ];
    if turn.abs() > std::f64::consts::TAU {
        return Err(Error::Measurement(format!(
            "the strip turns through {:.0}°, past a full circle: chord and dome do not \
             describe it",
            turn.abs().to_degrees()
        )));
    }
    // the sign convention (module docs): the turning sense, read for a strip leaving its clamp
    // toward +x, mirrored for one leaving toward −x
    let mirror = leaving_sense(root_dir);
    let sense = turn.signum() * mirror;
    let dome = h.abs() * sense;
    let radius = if dome == 0.0 {
        f64::INFINITY
    } else {
        (chord * chord / (8.0 * dome.abs()) + 0.5 * dome.abs()) * dome.signum()
    };
    let kappa = 8.0 * dome / (chord * chord + 4.0 * dome * dome);
    let dome_point = pts[dome_idx];
    let fit = circle::fit(pts).ok_or_else(|| {
        Error::Measurement("circle fit failed on the centre line (degenerate points)".into())
    })?;
    let ck = fit.curvature_abs() * sense;
    let circle = CircleFit {
        centre: fit.centre(),
        radius_px: if ck == 0.0 { f64::INFINITY } else { 1.0 / ck },
        curvature_per_px: ck,
        rms_residual_px: fit.rms,
        iterations: fit.iterations,
    };
    // a strip that does not overlap itself turns through at most a full circle: a curvature that
    // would wind its traced length around more than that means the tracing went wrong (the
    // strip touches itself or its clamp) or the strip is past a full turn
    let winding = kappa.abs().max(ck.abs()) * whole;
    if winding > 1.02 * std::f64::consts::TAU {
        return Err(Error::Measurement(format!(
            "the curvature ({kappa:.3e} /px chord/dome, {ck:.3e} /px circle) would wind the \
             traced {whole:.0} px of strip through {:.0}°, more than a full turn: the strip \
             touches itself or its clamp, or turns past a full circle",
            winding.to_degrees()
        )));
    }
    let finite = [chord, dome, kappa, ck, fit.rms, line.thickness]
        .iter()
        .all(|v| v.is_finite());
    if !finite {
        return Err(Error::Measurement(
            "the measurement produced a non-finite number".into(),
        ));
    }
    // arc lengths from the clamp face: the gap to the first used point, then the stations'
    let s0 = line.s.first().copied().unwrap_or(0.0);
    let arc_px: Vec<f64> = line
        .s
        .iter()
        .map(|s| s - s0 + dist_px(root, pts[0]))
        .collect();
    let kappa_profile = profile::kappa_along(pts, &arc_px, opts.kappa_window_px, mirror);
    Ok(Curvature {
        length_px: whole,
        arc_px,
        kappa_profile_per_px: kappa_profile,
        kappa_window_px: opts.kappa_window_px,
        chord_px: chord,
        dome_px: dome,
        radius_px: radius,
        curvature_per_px: kappa,
        turning_deg: turn.abs().to_degrees() * sense,
        non_circular: circle.rms_residual_px > opts.max_circle_rms_px,
        circle,
        root,
        tip,
        dome_point,
        root_tangent: {
            let l = (root_dir[0] * root_dir[0] + root_dir[1] * root_dir[1]).sqrt();
            if l > 0.0 {
                [root_dir[0] / l, root_dir[1] / l]
            } else {
                [1.0, 0.0]
            }
        },
        clamp_found: line.clamp_found,
        thickness_px: line.thickness,
        threshold: th.value,
        centre_line: line.centre,
        edges: line.edges,
    })
}

/// Distance between two points (px).
fn dist_px(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Root tangents within this angle (degrees) of vertical count as pointing toward +x.
pub(crate) const VERTICAL_ROOT_DEG: f64 = 5.0;

/// +1 for a root tangent `dir` pointing toward +x (or within [`VERTICAL_ROOT_DEG`] of
/// vertical), −1 toward −x: the mirror that maps a strip onto one leaving its clamp toward +x.
pub fn leaving_sense(dir: [f64; 2]) -> f64 {
    let len = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
    if dir[0] >= -len * VERTICAL_ROOT_DEG.to_radians().sin() {
        1.0
    } else {
        -1.0
    }
}

/// How the centre line turns: the angle (rad, clockwise on screen positive: the image's y
/// points down) between its first and last tangents, the arc length (px) between their
/// mid-points, and the first tangent with its mid-point's arc length from the first point.
/// Tangents are chords over `max(3, thickness)` px of arc (a few points each, so the pixel
/// noise of the mid-points does not add up); the turning is the sum of the signed angles
/// between consecutive tangents.
struct Turning {
    angle: f64,
    covered: f64,
    first: [f64; 2],
    first_mid: f64,
}

fn turning(pts: &[[f64; 2]], thickness: f64) -> Turning {
    let flat = Turning {
        angle: 0.0,
        covered: 0.0,
        first: [1.0, 0.0],
        first_mid: 0.0,
    };
    if pts.len() < 3 {
        return flat;
    }
    // stations about `span` px apart along the polyline, with their arc lengths
    let span = thickness.max(3.0);
    let (mut stations, mut at) = (vec![pts[0]], vec![0.0]);
    let (mut total, mut since) = (0.0, 0.0);
    for w in pts.windows(2) {
        let d = dist_px(w[0], w[1]);
        total += d;
        since += d;
        if since >= span {
            stations.push(w[1]);
            at.push(total);
            since = 0.0;
        }
    }
    if since > 0.0 {
        stations.push(pts[pts.len() - 1]);
        at.push(total);
    }
    if stations.len() < 3 {
        return flat;
    }
    let tangent = |k: usize| {
        let (a, b) = (stations[k], stations[k + 1]);
        [b[0] - a[0], b[1] - a[1]]
    };
    let n = stations.len() - 1; // tangents
    let mut angle = 0.0;
    for k in 0..n - 1 {
        let (a, b) = (tangent(k), tangent(k + 1));
        // y down: a positive cross product turns clockwise on screen
        angle += (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]);
    }
    let mid = |k: usize| 0.5 * (at[k] + at[k + 1]);
    Turning {
        angle,
        covered: mid(n - 1) - mid(0),
        first: tangent(0),
        first_mid: mid(0),
    }
}

/// Dome height from a quadratic fit of the distance around its extreme; returns (h, index).
fn dome_height(
    pts: &[[f64; 2]],
    s: &[f64],
    dist: &dyn Fn(&[f64; 2]) -> f64,
) -> Result<(f64, usize)> {
    let d: Vec<f64> = pts.iter().map(dist).collect();
    let Some(k) = (0..d.len()).max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs())) else {
        return Err(Error::Measurement("empty centre line".into()));
    };
    let len = s.last().copied().unwrap_or(0.0) - s.first().copied().unwrap_or(0.0);
    let w = DOME_WINDOW.min(0.25 * len).max(3.0);
    let s0 = s[k];
    // least squares d = a + b t + c t², t = s − s0
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for (i, &si) in s.iter().enumerate() {
        let t = si - s0;
        if t.abs() > w {
            continue;
        }
        let b = [1.0, t / w, (t / w) * (t / w)];
        for a in 0..3 {
            r[a] += b[a] * d[i];
            for c in 0..3 {
                m[a][c] += b[a] * b[c];
            }
        }
    }
    let q = ends::solve3(m, r);
    let (h, t_vertex) = match q {
        Some([a, b, c]) if c != 0.0 && (-b / (2.0 * c)).abs() <= 1.0 => {
            let t = -b / (2.0 * c);
            (a + b * t + c * t * t, t * w)
        }
        Some([a, _, _]) => (a, 0.0),
        None => (d[k], 0.0),
    };
    // the centre-line point nearest the vertex marks the dome
    let sv = s0 + t_vertex;
    let idx = (0..s.len())
        .min_by(|&a, &b| (s[a] - sv).abs().total_cmp(&(s[b] - sv).abs()))
        .unwrap_or(k);
    Ok((h, idx))
}
