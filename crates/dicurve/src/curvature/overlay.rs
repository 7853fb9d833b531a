//! Overlay picture of a side-view measurement: the image in grey (8-bit, `round(255 · p)`
//! clipped), the two detected edges (red, green), the centre line (yellow), the chord (cyan),
//! the dome height as a segment from the chord to the dome point
//! ([`crate::curvature::Curvature::dome_point`], magenta) and crosses at the root (blue) and free
//! end (white). The curvature along the arc κ(s) is drawn as a curvature comb (orange): every
//! [`COMB_STEP_PX`] px of arc a tooth along the normal, on the convex side, of length
//! `|κ(s)| · 3t / κ_ref` (t the strip thickness, `κ_ref = max(max |κ(s)|, 1/(2L))`, L the strip's
//! length, so the longest tooth is three thicknesses and a nearly flat strip's noise stays
//! short), and the line through the tooth tips (broken where the comb changes sides). Stated segment joints (arc lengths from the
//! clamp face) are white ticks across the strip. Lines are drawn by stepping every 0.5 px.

use super::Curvature;
use crate::error::Result;
use crate::image::Image;
use crate::render::canvas::Canvas;

const RED: [u8; 3] = [255, 40, 40];
const GREEN: [u8; 3] = [40, 220, 40];
const YELLOW: [u8; 3] = [255, 230, 0];
const CYAN: [u8; 3] = [0, 220, 255];
const MAGENTA: [u8; 3] = [255, 0, 255];
const BLUE: [u8; 3] = [60, 90, 255];
const WHITE: [u8; 3] = [255, 255, 255];
const ORANGE: [u8; 3] = [255, 140, 0];

/// Arc length between the teeth of the curvature comb (px).
pub(crate) const COMB_STEP_PX: f64 = 10.0;

/// The centre-line index nearest arc length `s`, and the unit tangent there.
fn station(m: &Curvature, s: f64) -> Option<(usize, [f64; 2])> {
    let n = m.centre_line.len().min(m.arc_px.len());
    if n < 2 {
        return None;
    }
    let k = m.arc_px[..n].partition_point(|&a| a < s).min(n - 1);
    let (a, b) = (k.saturating_sub(3), (k + 3).min(n - 1));
    let (p, q) = (m.centre_line[a], m.centre_line[b]);
    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
    let l = (dx * dx + dy * dy).sqrt();
    (l > 0.0).then_some((k, [dx / l, dy / l]))
}

/// The curvature comb: teeth along the convex-side normal and the line through their tips.
fn comb(cv: &mut Canvas, m: &Curvature) {
    let kmax = m
        .kappa_profile_per_px
        .iter()
        .filter(|k| k.is_finite())
        .fold(0.0f64, |a, k| a.max(k.abs()));
    let k_ref = kmax.max(0.5 / m.length_px.max(1.0));
    let gain = 3.0 * m.thickness_px / k_ref;
    let mirror = super::leaving_sense(m.root_tangent);
    // the tip line, broken where the comb changes sides
    let mut last_tip: Option<([f64; 2], f64)> = None;
    let last = m.arc_px.last().copied().unwrap_or(0.0);
    let mut s = m.arc_px.first().copied().unwrap_or(0.0);
    while s <= last {
        if let Some((k, t)) = station(m, s) {
            let kappa = m.kappa_profile_per_px.get(k).copied().unwrap_or(f64::NAN);
            if kappa.is_finite() {
                // clockwise on screen positive; its centre lies toward e2 = (−t_y, t_x)
                let cw = kappa * mirror;
                let out = [t[1] * cw.signum(), -t[0] * cw.signum()];
                let p = m.centre_line[k];
                let off = 0.5 * m.thickness_px + cw.abs() * gain;
                let base = [
                    p[0] + out[0] * 0.5 * m.thickness_px,
                    p[1] + out[1] * 0.5 * m.thickness_px,
                ];
                let tip = [p[0] + out[0] * off, p[1] + out[1] * off];
                cv.line(base, tip, ORANGE);
                if let Some((q, side)) = last_tip {
                    if side == cw.signum() {
                        cv.line(q, tip, ORANGE);
                    }
                }
                last_tip = Some((tip, cw.signum()));
            } else {
                last_tip = None;
            }
        }
        s += COMB_STEP_PX;
    }
}

/// Renders the overlay as RGB bytes (`3 · width · height`, row-major); `joints_px` are segment
/// joints as arc lengths from the clamp face (px), drawn as ticks.
pub(crate) fn overlay_rgb(img: &Image, m: &Curvature, joints_px: &[f64]) -> Vec<u8> {
    let (w, h) = (img.width(), img.height());
    let mut rgb = Vec::with_capacity(3 * w * h);
    for &p in img.data() {
        let g = (f64::from(p) * 255.0).round().clamp(0.0, 255.0) as u8;
        rgb.extend_from_slice(&[g, g, g]);
    }
    let mut cv = Canvas::new(w, h, rgb);
    comb(&mut cv, m);
    cv.polyline(&m.edges[0], RED);
    cv.polyline(&m.edges[1], GREEN);
    cv.polyline(&m.centre_line, YELLOW);
    cv.line(m.root, m.tip, CYAN);
    let (cx, cy) = (m.tip[0] - m.root[0], m.tip[1] - m.root[1]);
    let c2 = cx * cx + cy * cy;
    if c2 > 0.0 {
        let q = m.dome_point;
        let t = ((q[0] - m.root[0]) * cx + (q[1] - m.root[1]) * cy) / c2;
        let foot = [m.root[0] + t * cx, m.root[1] + t * cy];
        cv.line(foot, q, MAGENTA);
    }
    cv.cross(m.root, 8.0, BLUE);
    cv.cross(m.tip, 8.0, WHITE);
    for &s in joints_px {
        if let Some((k, t)) = station(m, s) {
            let (p, r) = (m.centre_line[k], m.thickness_px);
            cv.line(
                [p[0] - t[1] * r, p[1] + t[0] * r],
                [p[0] + t[1] * r, p[1] - t[0] * r],
                WHITE,
            );
        }
    }
    cv.rgb
}

/// The overlay encoded as an 8-bit RGB PNG.
pub fn overlay_png(img: &Image, m: &Curvature, joints_px: &[f64]) -> Result<Vec<u8>> {
    let rgb = overlay_rgb(img, m, joints_px);
    crate::image::encode::encode_rgb_png(img.width(), img.height(), &rgb, "overlay PNG")
}
