//! Synthetic side views: a bright strip (the actuator seen edge-on) whose centre line has a known
//! curvature, held in a clamp block at its root, on a dark background.
//!
//! Centre line, arc length `s ∈ [0, L]` from the root: tangent angle (counter-clockwise on
//! screen) `φ(s) = φ₀ − ∫₀ˢ κ(σ) dσ` and position `p(s) = p₀ + ∫ (cos φ, −sin φ) ds` in image
//! coordinates (y down). So κ > 0 turns the strip clockwise on screen and makes it **bow toward
//! the top of the image** (the dome lies above the chord): dicurve's sign convention. The
//! curvature is `κ(s) = κ₀ + κ₁ s` (`κ₁ = 0` a circular arc, `κ₀ = 0` too a flat strip, `κ₁ ≠ 0`
//! a clothoid), or piecewise linear over [`KappaPiece`]s (straight stiffener segments joined by
//! arcs, clothoid pieces), with `∫κ` in closed form.
//!
//! Intensity: `g(x, y)·(bg + max((strip − bg)·c_s, (clamp − bg)·c_c) + wire)` with
//! smooth coverages `c_s = Φ((t/2 − |n|)/σ_e)·Φ(s/σ_e)·Φ((L − s)/σ_e)` in the strip's own (s, n)
//! coordinates (the strip ends are cut square), likewise for the clamp rectangle behind the root,
//! plus an optional straight wire behind both, `(wire − bg)·c_w·(1 − max(c_s, c_c))` with
//! `c_w = Φ((w/2 − d)/σ_e)` (d the distance from its segment), Φ the
//! normal CDF and σ_e the optical edge blur. `g = 1 + γ·((p − c)·e)/D` is an illumination
//! gradient: a change of γ (a fraction) from one side of the frame to the other along the unit
//! direction `e`, c the frame centre and D the frame's extent along `e`. Each pixel is the mean
//! of `n x n` samples. The edges are symmetric about the centre line, so the centre line is
//! exactly the truth.

use crate::error::{Error, Result};
use crate::image::Image;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of a synthetic side view.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideViewParams {
    /// Image width (px).
    pub width: usize,
    /// Image height (px).
    pub height: usize,
    /// Strip thickness (px).
    pub thickness: f64,
    /// Arc length of the free strip from the clamp face to the free end (px).
    pub arc_length: f64,
    /// Curvature at the root (1/px), positive bowing toward the top of the image.
    pub curvature: f64,
    /// Curvature rate dκ/ds (1/px²); 0 for a circular arc.
    pub curvature_rate: f64,
    /// Root position (px); `None` places the strip (and clamp) centred in the image.
    pub root: Option<[f64; 2]>,
    /// Tangent angle at the root (degrees, counter-clockwise on screen); `None` makes the chord
    /// horizontal with the root on the left.
    pub root_angle_deg: Option<f64>,
    /// Clamp block behind the root: length along the root tangent and height across it (px);
    /// a length of 0 draws no clamp.
    pub clamp_length: f64,
    /// The clamp block's height across the root tangent (px).
    pub clamp_height: f64,
    /// Intensity of the background (fraction of full scale).
    pub background: f64,
    /// Intensity of the strip.
    pub strip_level: f64,
    /// Intensity of the clamp block.
    pub clamp_level: f64,
    /// Optical edge blur σ (px).
    pub edge_blur: f64,
    /// Samples per pixel side (each pixel is the mean of `supersample²` samples, 1..=16).
    pub supersample: usize,
    /// Piecewise-linear curvature from the root; when not empty it replaces `curvature` and
    /// `curvature_rate`, and the pieces' lengths must add up to `arc_length`.
    #[serde(default)]
    pub kappa_pieces: Vec<KappaPiece>,
    /// Illumination gradient γ: the brightness changes by this fraction across the frame
    /// (0 = even lighting; 0.3 = 30 %), along `illumination_angle_deg`.
    #[serde(default)]
    pub illumination_gradient: f64,
    /// Direction of the illumination gradient (degrees from +x, counter-clockwise on screen).
    #[serde(default)]
    pub illumination_angle_deg: f64,
    /// A straight wire drawn on the background (under the strip and the clamp).
    #[serde(default)]
    pub wire: Option<Wire>,
}

/// One piece of a piecewise-linear curvature: `length` px of arc over which κ goes linearly
/// from `kappa_start` to `kappa_end` (1/px).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KappaPiece {
    /// Arc length of the piece (px).
    pub length: f64,
    /// Curvature at the piece's start (1/px).
    pub kappa_start: f64,
    /// Curvature at the piece's end (1/px).
    pub kappa_end: f64,
}

impl KappaPiece {
    /// A piece of constant curvature `kappa` (1/px) over `length` px (0: straight).
    pub fn constant(length: f64, kappa: f64) -> KappaPiece {
        KappaPiece {
            length,
            kappa_start: kappa,
            kappa_end: kappa,
        }
    }
}

/// A straight wire on the background: the segment from `from` to `to` (px; put an end outside
/// the frame for a wire that leaves it), `width` px wide with round ends, at intensity `level`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wire {
    /// A point of the wire (px).
    pub from: [f64; 2],
    /// A second point of the wire (px).
    pub to: [f64; 2],
    /// Width (px).
    pub width: f64,
    /// Intensity (fraction of full scale).
    pub level: f64,
}

impl Default for SideViewParams {
    fn default() -> Self {
        SideViewParams {
            width: 1624,
            height: 1224,
            thickness: 22.0,
            arc_length: 1375.0,
            curvature: 1.0 / 2000.0,
            curvature_rate: 0.0,
            root: None,
            root_angle_deg: None,
            clamp_length: 110.0,
            clamp_height: 90.0,
            background: 0.08,
            strip_level: 0.8,
            clamp_level: 0.6,
            edge_blur: 1.0,
            supersample: 4,
            kappa_pieces: Vec::new(),
            illumination_gradient: 0.0,
            illumination_angle_deg: 0.0,
            wire: None,
        }
    }
}

/// The exact geometry of a rendered side view.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SideViewTruth {
    /// Root (clamp face) centre-line point (px).
    pub root: [f64; 2],
    /// Free-end centre-line point (px).
    pub tip: [f64; 2],
    /// Tangent angle at the root (radians, counter-clockwise on screen).
    pub root_angle: f64,
    /// Chord length |tip − root| (px).
    pub chord: f64,
    /// Largest distance of the centre line from the chord line (px), signed by the turning sense
    /// as [`crate::curvature`] signs it: positive toward the top of the image for a strip leaving
    /// its clamp toward +x.
    pub dome: f64,
    /// Curvature at the root (1/px; the arc's curvature when the rate is 0).
    pub curvature: f64,
    /// Curvature rate dκ/ds (1/px²).
    pub curvature_rate: f64,
    /// `R = c²/(8h) + h/2` from the true chord and dome (infinite when flat).
    pub chord_dome_radius: f64,
    /// Centre-line points every 1 px of arc length.
    pub centre_line: Vec<[f64; 2]>,
}

/// Step of the dense centre-line polyline (px of arc length).
const STEP: f64 = 0.25;

impl SideViewParams {
    /// The curvature κ(s) at arc length `s` from the root (1/px).
    pub fn kappa_at(&self, s: f64) -> f64 {
        if self.kappa_pieces.is_empty() {
            return self.curvature + self.curvature_rate * s;
        }
        let mut start = 0.0;
        for (i, q) in self.kappa_pieces.iter().enumerate() {
            let last = i + 1 == self.kappa_pieces.len();
            if s < start + q.length || last {
                let t = ((s - start) / q.length).clamp(0.0, 1.0);
                return q.kappa_start + (q.kappa_end - q.kappa_start) * t;
            }
            start += q.length;
        }
        0.0
    }

    /// The turning `∫₀ˢ κ` (rad, clockwise on screen positive) from the root to arc length `s`.
    pub fn turning_at(&self, s: f64) -> f64 {
        if self.kappa_pieces.is_empty() {
            return self.curvature * s + 0.5 * self.curvature_rate * s * s;
        }
        let (mut start, mut acc) = (0.0, 0.0);
        for (i, q) in self.kappa_pieces.iter().enumerate() {
            let last = i + 1 == self.kappa_pieces.len();
            let rate = (q.kappa_end - q.kappa_start) / q.length;
            if s < start + q.length || last {
                let t = s - start;
                return acc + q.kappa_start * t + 0.5 * rate * t * t;
            }
            acc += 0.5 * (q.kappa_start + q.kappa_end) * q.length;
            start += q.length;
        }
        acc
    }
}

/// Centre line sampled every `STEP` from `p0` with tangent `phi0`.
fn centre_line(p: &SideViewParams, p0: [f64; 2], phi0: f64) -> Vec<[f64; 2]> {
    let n = (p.arc_length / STEP).ceil() as usize;
    let h = p.arc_length / n as f64;
    let phi = |s: f64| phi0 - p.turning_at(s);
    let mut pts = Vec::with_capacity(n + 1);
    let mut cur = p0;
    pts.push(cur);
    for k in 0..n {
        // Simpson's rule over one step for ∫(cos φ, −sin φ) ds.
        let (s0, sm, s1) = (k as f64 * h, (k as f64 + 0.5) * h, (k as f64 + 1.0) * h);
        let dx = h / 6.0 * (phi(s0).cos() + 4.0 * phi(sm).cos() + phi(s1).cos());
        let dy = -h / 6.0 * (phi(s0).sin() + 4.0 * phi(sm).sin() + phi(s1).sin());
        cur = [cur[0] + dx, cur[1] + dy];
        pts.push(cur);
    }
    pts
}

/// Beyond ±this the formula of [`phi_cdf`] gives exactly 0 or 1 (its exp term is below 1e-30
/// there, far under half an ulp of 1), so it is returned without evaluating it: the same bits,
/// and no exp for the samples far from an edge (most of a side view).
const PHI_SATURATED: f64 = 12.0;

/// Normal CDF via erf (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7).
fn phi_cdf(z: f64) -> f64 {
    if z < -PHI_SATURATED {
        return 0.0;
    }
    if z > PHI_SATURATED {
        return 1.0;
    }
    let x = z / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
            + 0.254829592)
            * t
            * (-x * x).exp();
    let erf = if x >= 0.0 { y } else { -y };
    0.5 * (1.0 + erf)
}

impl SideViewParams {
    /// Checks the parameters for sense: finite lengths, thickness > 0.5 px and at most the
    /// larger image side, arc length above the thickness and at most 10 x (width + height) (a
    /// longer strip leaves the frame many times over, and sizes the rendering's arrays), blur
    /// and clamp sizes >= 0, image sides 8..=20000 px, supersample 1..=16.
    pub fn validate(&self) -> Result<()> {
        let finite = [
            self.thickness,
            self.arc_length,
            self.curvature,
            self.curvature_rate,
            self.clamp_length,
            self.clamp_height,
            self.edge_blur,
        ]
        .iter()
        .all(|v| v.is_finite());
        if !finite
            || self.thickness <= 0.5
            || self.arc_length <= self.thickness
            || self.arc_length > 10.0 * (self.width + self.height) as f64
            || self.thickness > self.width.max(self.height) as f64
            || self.edge_blur < 0.0
            || self.clamp_length < 0.0
            || self.clamp_height < 0.0
            || self.width < 8
            || self.height < 8
            || self.width > 20_000
            || self.height > 20_000
            || !(1..=16).contains(&self.supersample)
            || !(self.illumination_gradient.is_finite()
                && self.illumination_gradient.abs() < 2.0
                && self.illumination_angle_deg.is_finite())
        {
            return Err(Error::param(format!(
                "side view: thickness 0.5..(the larger image side), arc length above the \
                 thickness and at most 10 x (width + height), blur >= 0, sizes 8..20000, \
                 supersample 1..16, illumination gradient within ±2 (got {self:?})"
            )));
        }
        if !self.kappa_pieces.is_empty() {
            let ok = self.kappa_pieces.iter().all(|q| {
                q.length > 0.0
                    && q.length.is_finite()
                    && q.kappa_start.is_finite()
                    && q.kappa_end.is_finite()
            });
            let total: f64 = self.kappa_pieces.iter().map(|q| q.length).sum();
            if !ok || (total - self.arc_length).abs() > 1e-6 * self.arc_length {
                return Err(Error::param(format!(
                    "side view: curvature pieces need positive finite lengths adding up to the \
                     arc length {} px (they add up to {total} px) and finite curvatures",
                    self.arc_length
                )));
            }
        }
        if let Some(w) = self.wire {
            let finite = w.from.iter().chain(&w.to).all(|v| v.is_finite());
            let len = ((w.to[0] - w.from[0]).powi(2) + (w.to[1] - w.from[1]).powi(2)).sqrt();
            if !finite || len <= 0.0 || !(w.width > 0.0) || !w.level.is_finite() {
                return Err(Error::param(format!(
                    "side view: the wire needs two distinct finite points, a positive width and \
                     a finite level (got {w:?})"
                )));
            }
        }
        Ok(())
    }

    /// Places the strip and returns (root, root angle, centre line).
    fn placement(&self) -> ([f64; 2], f64, Vec<[f64; 2]>) {
        let phi0 = match self.root_angle_deg {
            Some(d) => d.to_radians(),
            None => {
                // Make the chord horizontal: rotate so the tip is level with the root.
                let line = centre_line(self, [0.0, 0.0], 0.0);
                let tip = line[line.len() - 1];
                -(-tip[1]).atan2(tip[0])
            }
        };
        let root = match self.root {
            Some(r) => r,
            None => {
                let line = centre_line(self, [0.0, 0.0], phi0);
                let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
                for q in &line {
                    x0 = x0.min(q[0]);
                    y0 = y0.min(q[1]);
                    x1 = x1.max(q[0]);
                    y1 = y1.max(q[1]);
                }
                // include the clamp block behind the root
                let (c, s) = (phi0.cos(), -phi0.sin());
                let back = [-c * self.clamp_length, -s * self.clamp_length];
                x0 = x0.min(back[0]);
                x1 = x1.max(back[0]);
                y0 = y0.min(back[1]);
                y1 = y1.max(back[1]);
                [
                    0.5 * (self.width as f64 - 1.0) - 0.5 * (x0 + x1),
                    0.5 * (self.height as f64 - 1.0) - 0.5 * (y0 + y1),
                ]
            }
        };
        let line = centre_line(self, root, phi0);
        (root, phi0, line)
    }

    /// The exact geometry this view renders.
    pub fn truth(&self) -> Result<SideViewTruth> {
        self.validate()?;
        let (root, phi0, line) = self.placement();
        let tip = line[line.len() - 1];
        let (cx, cy) = (tip[0] - root[0], tip[1] - root[1]);
        let chord = (cx * cx + cy * cy).sqrt();
        // the largest distance from the chord, signed by the turning sense as the measurement
        // signs it (crate::curvature): clockwise on screen positive for a root tangent toward
        // +x, mirrored toward −x; the tangent angle falls by κs + ½κ's² along the strip
        let (ux, uy) = (cx / chord, cy / chord);
        let turn = self.turning_at(self.arc_length);
        let sense = turn.signum() * crate::curvature::leaving_sense([phi0.cos(), -phi0.sin()]);
        let mut dome: f64 = 0.0;
        for q in &line {
            let d = (q[0] - root[0]) * uy - (q[1] - root[1]) * ux;
            dome = dome.max(d.abs());
        }
        let dome = if turn == 0.0 { 0.0 } else { dome * sense };
        let r = if dome.abs() < 1e-12 {
            f64::INFINITY
        } else {
            (chord * chord / (8.0 * dome.abs()) + dome.abs() / 2.0) * dome.signum()
        };
        let every = (1.0 / STEP).round() as usize;
        Ok(SideViewTruth {
            root,
            tip,
            root_angle: phi0,
            chord,
            dome,
            curvature: self.curvature,
            curvature_rate: self.curvature_rate,
            chord_dome_radius: r,
            centre_line: line.iter().step_by(every).copied().collect(),
        })
    }
}

/// Renders a side view (noise-free).
pub fn render_side_view(p: &SideViewParams) -> Result<Image> {
    p.validate()?;
    let (root, phi0, line) = p.placement();
    let (w, h) = (p.width, p.height);
    let sigma = p.edge_blur.max(1e-6);
    let reach = 0.5 * p.thickness + 6.0 * sigma + 1.5;
    // Nearest centre-line vertex for every pixel within `reach` of the line.
    let mut nearest = vec![(f32::MAX, u32::MAX); w * h];
    let r = reach.ceil() as i64;
    for (k, q) in line.iter().enumerate() {
        let (qx, qy) = (q[0].round() as i64, q[1].round() as i64);
        for y in (qy - r).max(0)..=(qy + r).min(h as i64 - 1) {
            for x in (qx - r).max(0)..=(qx + r).min(w as i64 - 1) {
                let d2 = ((x as f64 - q[0]).powi(2) + (y as f64 - q[1]).powi(2)) as f32;
                let slot = &mut nearest[y as usize * w + x as usize];
                if d2 < slot.0 {
                    *slot = (d2, k as u32);
                }
            }
        }
    }
    let n = p.supersample;
    let offsets: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64 - 0.5).collect();
    let len_total = p.arc_length;
    let seg_len = len_total / (line.len() - 1) as f64;
    let (tc, ts) = (phi0.cos(), -phi0.sin()); // root tangent in image coordinates
                                              // illumination: g = 1 + γ (p − c)·e / D
    let (ec, es) = {
        let a = p.illumination_angle_deg.to_radians();
        (a.cos(), -a.sin())
    };
    let extent = (w as f64 * ec.abs() + h as f64 * es.abs()).max(1.0);
    let centre = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let gain = |x: f64, y: f64| {
        1.0 + p.illumination_gradient * ((x - centre[0]) * ec + (y - centre[1]) * es) / extent
    };
    // the wire: its segment's direction over its squared length
    let wire = p.wire.map(|wr| {
        let (dx, dy) = (wr.to[0] - wr.from[0], wr.to[1] - wr.from[1]);
        let l2 = dx * dx + dy * dy;
        (wr, [dx / l2, dy / l2])
    });
    let mut data = vec![0f32; w * h];
    data.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        for (i, out) in row.iter_mut().enumerate() {
            let (_, k0) = nearest[j * w + i];
            let mut acc = 0.0;
            for oy in &offsets {
                for ox in &offsets {
                    let (x, y) = (i as f64 + ox, j as f64 + oy);
                    // strip coverage
                    let mut cs = 0.0;
                    if k0 != u32::MAX {
                        let (s, nrm) = project(&line, k0 as usize, x, y, seg_len);
                        if nrm.abs() < reach {
                            cs = phi_cdf((0.5 * p.thickness - nrm.abs()) / sigma)
                                * phi_cdf(s / sigma)
                                * phi_cdf((len_total - s) / sigma);
                        }
                    }
                    // clamp coverage, in the root frame
                    let mut cc = 0.0;
                    if p.clamp_length > 0.0 {
                        let (dx, dy) = (x - root[0], y - root[1]);
                        let a = dx * tc + dy * ts;
                        let b = -dx * ts + dy * tc;
                        // a factor of 0 makes the product 0 whatever the others are
                        let first = phi_cdf(-a / sigma);
                        if first != 0.0 {
                            cc = first
                                * phi_cdf((a + p.clamp_length) / sigma)
                                * phi_cdf((0.5 * p.clamp_height - b.abs()) / sigma);
                        }
                    }
                    let mut cover = ((p.strip_level - p.background) * cs)
                        .max((p.clamp_level - p.background) * cc);
                    if let Some((wr, dir)) = wire {
                        // distance from the segment
                        let (rx, ry) = (x - wr.from[0], y - wr.from[1]);
                        let t = (rx * dir[0] + ry * dir[1]).clamp(0.0, 1.0);
                        let (ex, ey) = (wr.to[0] - wr.from[0], wr.to[1] - wr.from[1]);
                        let d = ((rx - t * ex).powi(2) + (ry - t * ey).powi(2)).sqrt();
                        let cw = phi_cdf((0.5 * wr.width - d.abs()) / sigma);
                        // under the strip and the clamp
                        cover += (wr.level - p.background) * cw * (1.0 - cs.max(cc));
                    }
                    acc += gain(x, y) * (p.background + cover);
                }
            }
            *out = (acc / (n * n) as f64) as f32;
        }
    });
    Image::new(w, h, data)
}

/// Arc-length coordinate and signed normal distance of (x, y) from the polyline, searching
/// segments around vertex `k0`. Beyond the ends the line is extended straight.
fn project(line: &[[f64; 2]], k0: usize, x: f64, y: f64, seg_len: f64) -> (f64, f64) {
    let last = line.len() - 1;
    let lo = k0.saturating_sub(8);
    let hi = (k0 + 8).min(last);
    let mut best = (f64::MAX, 0.0, 0.0);
    for k in lo..hi {
        let (a, b) = (line[k], line[k + 1]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let l2 = ex * ex + ey * ey;
        let mut t = ((x - a[0]) * ex + (y - a[1]) * ey) / l2;
        // extend straight past the ends; clamp in the interior
        if !(k == 0 && t < 0.0 || k + 1 == last && t > 1.0) {
            t = t.clamp(0.0, 1.0);
        }
        let (px, py) = (a[0] + t * ex, a[1] + t * ey);
        let d2 = (x - px).powi(2) + (y - py).powi(2);
        if d2 < best.0 {
            let cross = ex * (y - a[1]) - ey * (x - a[0]);
            let n = d2.sqrt() * cross.signum();
            best = (d2, (k as f64 + t) * seg_len, n);
        }
    }
    (best.1, best.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`phi_cdf`]'s formula itself, without the saturated shortcut.
    fn phi_formula(z: f64) -> f64 {
        let x = z / std::f64::consts::SQRT_2;
        let t = 1.0 / (1.0 + 0.3275911 * x.abs());
        let y = 1.0
            - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t
                + 0.254829592)
                * t
                * (-x * x).exp();
        0.5 * (1.0 + if x >= 0.0 { y } else { -y })
    }

    #[test]
    fn the_saturated_shortcut_gives_the_formulas_bits() {
        // the formula is already exactly 0 and 1 well inside the shortcut's bound
        for i in 0..=4000 {
            let z = 9.0 + 30.0 * f64::from(i) / 4000.0;
            assert_eq!(phi_formula(-z).to_bits(), 0.0f64.to_bits(), "{z}");
            assert_eq!(phi_formula(z).to_bits(), 1.0f64.to_bits(), "{z}");
            assert_eq!(phi_cdf(-z).to_bits(), phi_formula(-z).to_bits(), "{z}");
            assert_eq!(phi_cdf(z).to_bits(), phi_formula(z).to_bits(), "{z}");
        }
        for i in 0..=4000 {
            let z = -14.0 + 28.0 * f64::from(i) / 4000.0;
            assert_eq!(phi_cdf(z).to_bits(), phi_formula(z).to_bits(), "{z}");
        }
    }

    #[test]
    fn arc_truth_matches_circle_geometry() {
        for &k in &[1.0 / 400.0, -1.0 / 1200.0, 1.0 / 10000.0] {
            let p = SideViewParams {
                curvature: k,
                ..Default::default()
            };
            let t = p.truth().unwrap();
            let r = 1.0 / k;
            let half = 0.5 * p.arc_length / r.abs();
            let chord = 2.0 * r.abs() * half.sin();
            // signed by the turning sense: at R 400 the 197° arc, placed with its chord
            // horizontal, leaves its root toward −x and so reads mirrored (crate::curvature)
            let sign = k.signum()
                * crate::curvature::leaving_sense([t.root_angle.cos(), -t.root_angle.sin()]);
            assert_eq!(sign < 0.0, k == 1.0 / 400.0 || k < 0.0);
            let dome = r.abs() * (1.0 - half.cos()) * sign;
            assert!(
                (t.chord - chord).abs() < 1e-6,
                "chord {} vs {chord}",
                t.chord
            );
            assert!((t.dome - dome).abs() < 1e-3, "dome {} vs {dome}", t.dome);
            assert!((t.chord_dome_radius - r.abs() * sign).abs() / r.abs() < 1e-5);
        }
    }

    #[test]
    fn renders_strip_brightness_on_the_centre_line() {
        let p = SideViewParams {
            width: 400,
            height: 200,
            arc_length: 300.0,
            curvature: 1.0 / 500.0,
            clamp_length: 40.0,
            clamp_height: 50.0,
            ..Default::default()
        };
        let img = render_side_view(&p).unwrap();
        let t = p.truth().unwrap();
        let mid = t.centre_line[150];
        let v = img
            .get(mid[0].round() as usize, mid[1].round() as usize)
            .unwrap();
        assert!((f64::from(v) - p.strip_level).abs() < 0.01, "centre {v}");
        assert!((f64::from(img.get(2, 2).unwrap()) - p.background).abs() < 1e-6);
        // the clamp sits behind the root
        let back = img
            .get((t.root[0] - 20.0) as usize, (t.root[1] + 20.0) as usize)
            .unwrap();
        assert!(
            (f64::from(back) - p.clamp_level).abs() < 0.01,
            "clamp {back}"
        );
    }
}
