//! Curvature along the arc, κ(s), and the mean curvature of stated segments of the strip.
//!
//! κ(s): at every centre-line point, a parabola is fitted by least squares to the centre-line
//! points within a window of `w` px of arc length centred on the point. The fit is done in the
//! window's own frame: `X` along the chord of the window's first and last points (origin at its
//! middle), `Y` across it (`e₂` = `e₁` turned a quarter turn clockwise on screen),
//! `Y = a + bX + cX²`, and κ is the parabola's curvature at the middle, `2c/(1 + b²)^{3/2}`,
//! clockwise on screen positive, then signed like the whole strip's ([`super::leaving_sense`]).
//! Within `w/2` of either end the window cannot be centred: it is slid to stay inside the traced
//! line, and κ(s) there holds the value of the first (last) full window (evaluating the fit at
//! the window's edge instead would be about seven times noisier). A curvature that changes
//! linearly across a centred window (a clothoid) is not biased (the cubic part is odd); on a
//! circular arc of curvature κ the bias is of order `(κw/2)²` relatively (0.1 % for w = 100 px
//! at R = 1500 px); a step in κ is spread over about `w`.
//!
//! Segment means: for a segment `[a, b]` of arc length from the root, the least-squares circle
//! ([`super::circle`]) through the centre-line points with `a + m ≤ s ≤ b − m`, `m` =
//! [`SEGMENT_TRIM_THICKNESS`] times the strip thickness (the points nearest a joint are left out,
//! so a root or joint found a pixel off does not mix the neighbours in), signed like the κ(s)
//! of those points. On a segment of constant curvature that is its curvature; on one whose
//! curvature varies, a mean over it.

use super::{circle, Curvature};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Default smoothing length of κ(s) (px of arc length).
pub const DEFAULT_KAPPA_WINDOW_PX: f64 = 100.0;
/// Least number of centre-line points in a κ(s) window or a segment.
pub(crate) const MIN_POINTS: usize = 6;
/// Points within this many strip thicknesses of a segment's ends are left out of its mean.
pub(crate) const SEGMENT_TRIM_THICKNESS: f64 = 0.5;

/// κ at every point of `pts` (arc lengths `s`, increasing), smoothed over `window` px, clockwise
/// on screen positive times `sense`. NaN where a window holds fewer than [`MIN_POINTS`] points.
pub(crate) fn kappa_along(pts: &[[f64; 2]], s: &[f64], window: f64, sense: f64) -> Vec<f64> {
    let n = pts.len().min(s.len());
    if n == 0 {
        return Vec::new();
    }
    let (first, last) = (s[0], s[n - 1]);
    let half = 0.5 * window;
    let (mut lo, mut hi) = (0usize, 0usize);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        // the window [s_k − w/2, s_k + w/2], slid to stay inside [first, last]
        let mut a = s[k] - half;
        let mut b = s[k] + half;
        if a < first {
            b = (b + first - a).min(last);
            a = first;
        }
        if b > last {
            a = (a - (b - last)).max(first);
            b = last;
        }
        while lo < n && s[lo] < a {
            lo += 1;
        }
        hi = hi.max(lo);
        while hi < n && s[hi] <= b {
            hi += 1;
        }
        out.push(window_kappa(&pts[lo..hi]).map_or(f64::NAN, |c| c * sense));
    }
    out
}

/// Curvature at the middle of `win` (clockwise on screen positive) of the parabola fitted to
/// it.
fn window_kappa(win: &[[f64; 2]]) -> Option<f64> {
    if win.len() < MIN_POINTS {
        return None;
    }
    let (p0, p1) = (win[0], win[win.len() - 1]);
    let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
    let len = (dx * dx + dy * dy).sqrt();
    if !(len > 0.0) {
        return None;
    }
    let e1 = [dx / len, dy / len];
    // a quarter turn clockwise on screen (y down): cross(e1, e2) = +1
    let e2 = [-e1[1], e1[0]];
    let c = [0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1])];
    let scale = 0.5 * len; // X/scale in [−1, 1]
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for &q in win {
        let (rx, ry) = (q[0] - c[0], q[1] - c[1]);
        let x = (rx * e1[0] + ry * e1[1]) / scale;
        let y = rx * e2[0] + ry * e2[1];
        let basis = [1.0, x, x * x];
        for i in 0..3 {
            r[i] += basis[i] * y;
            for j in 0..3 {
                m[i][j] += basis[i] * basis[j];
            }
        }
    }
    let [_, b, cc] = super::circle::solve3(m, r)?;
    // at X = 0: Y' = b/scale, Y'' = 2 cc/scale²
    let slope = b / scale;
    let k = 2.0 * cc / (scale * scale) / (1.0 + slope * slope).powf(1.5);
    k.is_finite().then_some(k)
}

/// Which part of the strip a segment is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SegmentKind {
    /// A stated stiffener.
    Stiffener,
    /// The strip between two stiffeners, or between the clamp or the free end and a stiffener.
    Between,
}

impl SegmentKind {
    /// `stiffener` or `between`, as the outputs write it.
    pub fn name(self) -> &'static str {
        match self {
            SegmentKind::Stiffener => "stiffener",
            SegmentKind::Between => "between",
        }
    }
}

/// The mean curvature of one segment of the strip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentCurvature {
    /// A stiffener or the strip between.
    pub kind: SegmentKind,
    /// Start of the segment, arc length from the clamp face (px).
    pub s_start_px: f64,
    /// End of the segment (px).
    pub s_end_px: f64,
    /// Mean curvature (1/px), signed like the strip's; `None` when too few centre-line points
    /// lie in the segment (see `note`).
    pub kappa_per_px: Option<f64>,
    /// Centre-line points used.
    pub points: usize,
    /// RMS distance of those points from their circle (px).
    pub rms_residual_px: Option<f64>,
    /// Why there is no number, when there is none.
    pub note: Option<String>,
}

/// Checks stiffener spans `[start, end]` (arc lengths from the clamp face): finite, start <
/// end, the first at or past 0, each at or past the previous one's end.
pub fn check_stiffeners(stiffeners: &[[f64; 2]]) -> Result<()> {
    let mut prev = 0.0;
    for (i, st) in stiffeners.iter().enumerate() {
        if !(st[0].is_finite() && st[1].is_finite() && st[0] >= prev && st[1] > st[0]) {
            return Err(Error::param(format!(
                "stiffener {} at {}..{}: expected start < end, at or past the clamp face (0) \
                 and at or past the previous stiffener's end ({prev})",
                i + 1,
                st[0],
                st[1]
            )));
        }
        prev = st[1];
    }
    Ok(())
}

/// Mean curvature of each stiffener (`[start, end]` arc lengths from the clamp face, px,
/// ordered and not overlapping) and of the strip between them, the clamp and the free end.
pub fn segment_means(m: &Curvature, stiffeners_px: &[[f64; 2]]) -> Result<Vec<SegmentCurvature>> {
    check_stiffeners(stiffeners_px)?;
    let length = m.length_px;
    let mut spans: Vec<(SegmentKind, f64, f64)> = Vec::new();
    let mut at = 0.0;
    for st in stiffeners_px {
        if st[0] > at {
            spans.push((SegmentKind::Between, at, st[0]));
        }
        spans.push((SegmentKind::Stiffener, st[0], st[1]));
        at = st[1];
    }
    if length > at {
        spans.push((SegmentKind::Between, at, length));
    }
    let trim = SEGMENT_TRIM_THICKNESS * m.thickness_px;
    Ok(spans
        .into_iter()
        .map(|(kind, a, b)| {
            let inside = |s: f64| s >= a + trim && s <= b - trim;
            let pts: Vec<[f64; 2]> = m
                .centre_line
                .iter()
                .zip(&m.arc_px)
                .filter(|(_, &s)| inside(s))
                .map(|(p, _)| *p)
                .collect();
            // the segment's sense: that of its κ(s), which is signed like the strip's
            let along: f64 = m
                .kappa_profile_per_px
                .iter()
                .zip(&m.arc_px)
                .filter(|(k, &s)| inside(s) && k.is_finite())
                .map(|(k, _)| *k)
                .sum();
            let mut seg = SegmentCurvature {
                kind,
                s_start_px: a,
                s_end_px: b,
                kappa_per_px: None,
                points: pts.len(),
                rms_residual_px: None,
                note: None,
            };
            if a >= length {
                seg.note = Some(format!(
                    "starts past the measured strip's free end ({length:.0} px from the clamp)"
                ));
            } else if pts.len() < MIN_POINTS {
                seg.note = Some(format!(
                    "{} centre-line point(s) inside it (at least {MIN_POINTS} needed; the \
                     centre line is not used within a strip thickness or so of the clamp and \
                     the free end)",
                    pts.len()
                ));
            } else if let Some(fit) = circle::fit(&pts) {
                let sign = if along < 0.0 { -1.0 } else { 1.0 };
                seg.kappa_per_px = Some(fit.curvature_abs() * sign);
                seg.rms_residual_px = Some(fit.rms);
            } else {
                seg.note = Some("the circle fit failed (degenerate points)".into());
            }
            seg
        })
        .collect())
}
