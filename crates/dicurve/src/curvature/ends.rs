//! From the strip region to an ordered centre line with its root (clamp face) and free end.
//!
//! Pass 1 profiles along the coarse line give widths; their median is the strip thickness `t`.
//! Stations wider than `THICK_RATIO · t` (or with no edge within reach) cross the clamp block;
//! the end with such a run of stations is the root, unless the options force the side. Pass 2
//! re-profiles along the smoothed mid-points of the strip part. Near each end the centre line is
//! fitted in a local frame `(u` outward along the end chord, `v` across`)` by `v = a + b u + c u²`
//! over [`END_FIT`] px and followed outward:
//! - free end: half-level crossing of the intensity along the fitted centre line;
//! - root: half-level crossing along lines offset to each side of the centre line, half way
//!   between the strip edge and the clamp edge, where the intensity rises from background to the
//!   clamp; the sides where the clamp stands out are averaged. Without a clamp the root is found
//!   like the free end.
//!
//! Each crossing is found twice: first with the level half way between the start value and the
//! extreme of the walk, then with the level from the means of the samples 3–8 px either side of
//! the first estimate.

use super::centreline::{self as profile, Cut, Edge};
use super::segment::{Region, Threshold};
use super::{CurvatureOptions, RootSide, THICK_RATIO};
use crate::error::{Error, Result};
use crate::image::Image;

pub(crate) use super::circle::solve3;

/// Length of the centre line fitted at each end (px).
pub(crate) const END_FIT: f64 = 60.0;
/// Step of the walks along and beside the centre line (px).
const WALK_STEP: f64 = 0.25;

/// An ordered centre line and its ends.
pub(crate) struct Line {
    pub root: [f64; 2],
    pub tip: [f64; 2],
    pub centre: Vec<[f64; 2]>,
    /// Arc-length coordinate of each centre point (px).
    pub s: Vec<f64>,
    pub edges: [Vec<[f64; 2]>; 2],
    pub thickness: f64,
    pub clamp_found: bool,
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

fn is_thick(c: &Cut, valid_level: f64, t: f64) -> bool {
    if c.level_in < valid_level {
        return false;
    }
    match c.width() {
        Some(w) => w > THICK_RATIO * t,
        None => true,
    }
}

/// Number of stations from the start of `order` to the end of a thick run that begins within
/// `lead` stations of it (0 when there is none).
fn thick_run(cuts: &[Cut], order: &[usize], level: f64, t: f64, lead: usize) -> usize {
    let Some(first) = order
        .iter()
        .take(lead)
        .position(|&i| is_thick(&cuts[i], level, t))
    else {
        return 0;
    };
    let (mut end, mut gap) = (first, 0);
    for (k, &i) in order.iter().enumerate().skip(first) {
        if is_thick(&cuts[i], level, t) {
            end = k;
            gap = 0;
        } else {
            gap += 1;
            if gap > 2 {
                break;
            }
        }
    }
    end + 1
}

pub(crate) fn trace(
    img: &Image,
    region: &Region,
    th: &Threshold,
    opts: &CurvatureOptions,
) -> Result<Line> {
    let coarse = profile::coarse_line(region);
    let st1 = profile::stations(&coarse, profile::STATION_STEP, 4);
    let reach = (region.w.max(region.h) as f64).max(10.0);
    let cuts1 = profile::cuts(img, &st1, th.background, reach);
    let mut widths: Vec<f64> = cuts1
        .iter()
        .filter(|c| c.level_in >= th.value)
        .filter_map(|c| c.width())
        .collect();
    let t = median(&mut widths).ok_or_else(|| {
        Error::Measurement("no strip found: no edges found across the bright region".into())
    })?;
    let length = st1.len() as f64 * profile::STATION_STEP;
    if t.is_nan() || t <= 0.5 || length < 4.0 * t {
        return Err(Error::Measurement(format!(
            "no strip found: the bright region is not a strip ({length:.0} px long, {t:.1} px thick)"
        )));
    }
    let n = cuts1.len();
    let fwd: Vec<usize> = (0..n).collect();
    let bwd: Vec<usize> = (0..n).rev().collect();
    let lead = (t.ceil() as usize).max(3);
    let run_a = thick_run(&cuts1, &fwd, th.value, t, lead);
    let run_b = thick_run(&cuts1, &bwd, th.value, t, lead);
    let (pa, pb) = (st1[0].c, st1[n - 1].c);
    let root_is_a = if let Some(side) = opts.root_side {
        match side {
            RootSide::Left => pa[0] <= pb[0],
            RootSide::Right => pa[0] >= pb[0],
            RootSide::Top => pa[1] <= pb[1],
            RootSide::Bottom => pa[1] >= pb[1],
        }
    } else if let Some(r) = opts.root_region {
        let (mx, my) = (0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3]));
        let d = |p: [f64; 2]| (p[0] - mx).powi(2) + (p[1] - my).powi(2);
        d(pa) <= d(pb)
    } else if run_a != run_b {
        run_a > run_b
    } else {
        pa[0] <= pb[0]
    };
    let (order, clamp_run) = if root_is_a {
        (fwd, run_a)
    } else {
        (bwd, run_b)
    };
    let clamp_found = clamp_run > 0;
    let cuts: Vec<Cut> = order.iter().map(|&i| cuts1[i]).collect();

    // The strip must not touch the border; the clamp may.
    if !region.border_pixels.is_empty() || cuts.iter().any(has_border) {
        check_border(region, &cuts, clamp_run)?;
    }

    // Pass 2 along the smoothed mid-points of the strip part.
    let mids: Vec<[f64; 2]> = cuts
        .iter()
        .skip(clamp_run + 2)
        .filter(|c| c.level_in >= th.value)
        .filter(|c| c.width().is_some_and(|w| (w - t).abs() < 0.3 * t))
        .filter_map(|c| c.mid())
        .collect();
    if mids.len() < 10 {
        return Err(Error::Measurement(
            "no strip found: too few cross-sections of strip thickness".into(),
        ));
    }
    let st2 = profile::stations(&profile::smooth(&mids, 5), profile::STATION_STEP, 5);
    let cuts2 = profile::cuts(img, &st2, th.background, 2.0 * t + 4.0);
    let good: Vec<&Cut> = cuts2
        .iter()
        .filter(|c| c.level_in >= th.value && c.width().is_some_and(|w| (w - t).abs() < 0.3 * t))
        .collect();
    let (s_first, s_last) = match (good.first(), good.last()) {
        (Some(a), Some(b)) => (a.st.s, b.st.s),
        _ => {
            return Err(Error::Measurement(
                "no strip found: no cross-section of strip thickness on the second pass".into(),
            ))
        }
    };
    let margin = (0.6 * t).max(8.0);
    let clean: Vec<&Cut> = good
        .iter()
        .copied()
        .filter(|c| c.st.s >= s_first + margin && c.st.s <= s_last - margin)
        .collect();
    if clean.len() < 10 {
        return Err(Error::Measurement(format!(
            "the strip is too short to measure ({:.0} px)",
            s_last - s_first
        )));
    }
    let mut tw: Vec<f64> = clean.iter().filter_map(|c| c.width()).collect();
    let thickness = median(&mut tw).unwrap_or(t);
    let centre: Vec<[f64; 2]> = clean.iter().filter_map(|c| c.mid()).collect();
    let s: Vec<f64> = clean.iter().map(|c| c.st.s).collect();
    let mut e0 = Vec::with_capacity(clean.len());
    let mut e1 = Vec::with_capacity(clean.len());
    for c in &clean {
        if let Some((p, m)) = c.edge_points() {
            e0.push(p);
            e1.push(m);
        }
    }
    let fg = {
        let mut v: Vec<f64> = clean.iter().map(|c| c.level_in).collect();
        median(&mut v).unwrap_or(th.foreground)
    };
    let reach_end = margin + 2.0 * thickness + 10.0;
    // free end
    let tip_frame = EndFrame::new(&centre, &s, false)
        .ok_or_else(|| Error::Measurement("cannot fit the centre line at the free end".into()))?;
    let tip = tip_frame
        .end_along(img, 0.0, reach_end, false)
        .map(|u| tip_frame.point(u, 0.0))
        .ok_or_else(|| {
            Error::Measurement("the free end of the strip was not found (no edge)".into())
        })?;
    // root
    let root_frame = EndFrame::new(&centre, &s, true)
        .ok_or_else(|| Error::Measurement("cannot fit the centre line at the root".into()))?;
    let mut root_u = None;
    if clamp_found {
        let thick: Vec<&Cut> = cuts[..clamp_run].iter().rev().take(40).collect();
        let mut faces = Vec::new();
        for side in [1.0, -1.0] {
            let Some(ext) = root_frame.clamp_extent(&thick, side, thickness) else {
                continue;
            };
            if ext < 0.5 * thickness + 3.0 {
                continue;
            }
            let off = side * 0.5 * (0.5 * thickness + ext);
            if let Some(u) = root_frame.end_along(img, off, reach_end, true) {
                let contrast_ok = root_frame
                    .contrast(img, off, u)
                    .is_some_and(|c| c > 0.25 * (fg - th.background));
                if contrast_ok {
                    faces.push(u);
                }
            }
        }
        if !faces.is_empty() {
            root_u = Some(faces.iter().sum::<f64>() / faces.len() as f64);
        }
    }
    let root_u = match root_u {
        Some(u) => u,
        None => root_frame
            .end_along(img, 0.0, reach_end, false)
            .ok_or_else(|| {
                Error::Measurement("the root end of the strip was not found (no edge)".into())
            })?,
    };
    let root = root_frame.point(root_u, 0.0);
    Ok(Line {
        root,
        tip,
        centre,
        s,
        edges: [e0, e1],
        thickness,
        clamp_found,
    })
}

fn has_border(c: &Cut) -> bool {
    c.plus == Edge::Border || c.minus == Edge::Border
}

/// Refuses a strip (anything but the clamp run at the root) that touches the image border.
fn check_border(region: &Region, cuts: &[Cut], clamp_run: usize) -> Result<()> {
    let near = |p: [f64; 2]| -> usize {
        let mut best = (f64::MAX, 0);
        for (i, c) in cuts.iter().enumerate() {
            let d = (c.st.c[0] - p[0]).powi(2) + (c.st.c[1] - p[1]).powi(2);
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    };
    let bad = region
        .border_pixels
        .iter()
        .step_by(2)
        .map(|p| [p[0] as f64, p[1] as f64])
        .chain(cuts.iter().filter(|c| has_border(c)).map(|c| c.st.c))
        .find(|&p| near(p) >= clamp_run);
    match bad {
        Some(p) => Err(Error::Measurement(format!(
            "the strip touches the image border (near x = {:.0}, y = {:.0}): the whole strip must be in view",
            p[0], p[1]
        ))),
        None => Ok(()),
    }
}

/// Local frame at one end of the centre line with a quadratic fit `v = a + b u + c u²`.
struct EndFrame {
    o: [f64; 2],
    t: [f64; 2],
    n: [f64; 2],
    q: [f64; 3],
}

impl EndFrame {
    /// `at_start`: the end at the first point (root), else the last (free end).
    fn new(pts: &[[f64; 2]], s: &[f64], at_start: bool) -> Option<EndFrame> {
        let idx: Vec<usize> = if at_start {
            let s0 = *s.first()?;
            (0..pts.len())
                .take_while(|&i| s[i] - s0 <= END_FIT)
                .collect()
        } else {
            let s1 = *s.last()?;
            (0..pts.len())
                .rev()
                .take_while(|&i| s1 - s[i] <= END_FIT)
                .collect()
        };
        if idx.len() < 5 {
            return None;
        }
        let (o, far) = (pts[idx[0]], pts[idx[idx.len() - 1]]);
        let (tx, ty) = (o[0] - far[0], o[1] - far[1]);
        let l = (tx * tx + ty * ty).sqrt();
        if l <= 0.0 {
            return None;
        }
        let t = [tx / l, ty / l];
        let n = [-t[1], t[0]];
        let mut m = [[0.0f64; 3]; 3];
        let mut r = [0.0f64; 3];
        for &i in &idx {
            let (dx, dy) = (pts[i][0] - o[0], pts[i][1] - o[1]);
            let u = (dx * t[0] + dy * t[1]) / l;
            let v = dx * n[0] + dy * n[1];
            let b = [1.0, u, u * u];
            for a in 0..3 {
                r[a] += b[a] * v;
                for c in 0..3 {
                    m[a][c] += b[a] * b[c];
                }
            }
        }
        let q = solve3(m, r)?;
        Some(EndFrame {
            o,
            t,
            n,
            q: [q[0], q[1] / l, q[2] / (l * l)],
        })
    }

    fn v(&self, u: f64) -> f64 {
        self.q[0] + self.q[1] * u + self.q[2] * u * u
    }

    /// Image point at `u` along the fitted line, `off` across it.
    fn point(&self, u: f64, off: f64) -> [f64; 2] {
        let v = self.v(u) + off;
        [
            self.o[0] + u * self.t[0] + v * self.n[0],
            self.o[1] + u * self.t[1] + v * self.n[1],
        ]
    }

    fn samples(&self, img: &Image, off: f64, reach: f64) -> Vec<f64> {
        let steps = (reach / WALK_STEP).ceil() as usize;
        let mut out = Vec::with_capacity(steps + 1);
        for k in 0..=steps {
            let p = self.point(k as f64 * WALK_STEP, off);
            match profile::sample(img, p[0], p[1]) {
                Some(v) => out.push(v),
                None => break,
            }
        }
        out
    }

    /// Outward distance `u` where the intensity at offset `off` crosses half way, rising or
    /// falling from its value at `u = 0`.
    fn end_along(&self, img: &Image, off: f64, reach: f64, rising: bool) -> Option<f64> {
        let v = self.samples(img, off, reach);
        if v.len() < 8 {
            return None;
        }
        let start = v[..4].iter().sum::<f64>() / 4.0;
        let ext = if rising {
            v.iter().copied().fold(f64::MIN, f64::max)
        } else {
            v.iter().copied().fold(f64::MAX, f64::min)
        };
        let k = first_crossing(&v, 0.5 * (start + ext), rising, 0)?;
        // refine the level from the samples 3..8 px either side
        let (a, b) = (3.0 / WALK_STEP, 8.0 / WALK_STEP);
        let kc = k as f64;
        let mean = |lo: f64, hi: f64| -> Option<f64> {
            let (lo, hi) = (lo.max(0.0) as usize, (hi.max(0.0) as usize).min(v.len()));
            (hi > lo).then(|| v[lo..hi].iter().sum::<f64>() / (hi - lo) as f64)
        };
        let before = mean(kc - b, kc - a + 1.0).unwrap_or(start);
        let after = mean(kc + a, kc + b + 1.0).unwrap_or(ext);
        let from = (kc - a).max(0.0) as usize;
        let k2 = first_crossing(&v, 0.5 * (before + after), rising, from).unwrap_or(k);
        let level = 0.5 * (before + after);
        let (p, c) = (v[k2 - 1], v[k2]);
        let f = if c != p {
            ((level - p) / (c - p)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        Some((k2 as f64 - 1.0 + f) * WALK_STEP)
    }

    /// Intensity step across a crossing at `u` (mean 3–8 px outward minus inward).
    fn contrast(&self, img: &Image, off: f64, u: f64) -> Option<f64> {
        let at = |d: f64| {
            let p = self.point(u + d, off);
            profile::sample(img, p[0], p[1])
        };
        let (mut a, mut b, mut n) = (0.0, 0.0, 0.0);
        for k in 0..6 {
            let d = 3.0 + k as f64;
            a += at(d)?;
            b += at(-d).unwrap_or(0.0);
            n += 1.0;
        }
        Some((a - b) / n)
    }

    /// Median distance across the fitted line of the clamp's edge on one side (px), from the
    /// pass-1 cuts through the clamp; `None` when no such edge was seen.
    fn clamp_extent(&self, cuts: &[&Cut], side: f64, thickness: f64) -> Option<f64> {
        let mut ext = Vec::new();
        let mut open = 0usize;
        for c in cuts {
            for (e, sgn) in [(c.plus, 1.0), (c.minus, -1.0)] {
                let dir = [sgn * c.st.n[0], sgn * c.st.n[1]];
                if (dir[0] * self.n[0] + dir[1] * self.n[1]) * side <= 0.0 {
                    continue;
                }
                match e {
                    Edge::At(d) => {
                        let p = [c.st.c[0] + d * dir[0], c.st.c[1] + d * dir[1]];
                        let (dx, dy) = (p[0] - self.o[0], p[1] - self.o[1]);
                        let u = dx * self.t[0] + dy * self.t[1];
                        let v = (dx * self.n[0] + dy * self.n[1] - self.v(u)) * side;
                        if v > 0.0 {
                            ext.push(v);
                        }
                    }
                    _ => open += 1,
                }
            }
        }
        if ext.len() < 3 {
            // no edge on this side: the block reaches beyond the walk or the image
            return (open >= 3).then_some(0.5 * thickness + 20.0);
        }
        median(&mut ext)
    }
}

/// Index of the first sample at or after `from + 1` on the far side of `level`.
fn first_crossing(v: &[f64], level: f64, rising: bool, from: usize) -> Option<usize> {
    (from.max(1)..v.len()).find(|&k| if rising { v[k] >= level } else { v[k] < level })
}
