//! Overlay picture of a side-view measurement: the image in grey (8-bit, `round(255 · p)`
//! clipped), the two detected edges (red, green), the centre line (yellow), the chord (cyan),
//! the dome height as a segment from the chord to the dome point
//! ([`crate::curvature::Curvature::dome_point`], magenta) and crosses at the root (blue) and free
//! end (white). Lines are drawn by stepping every 0.5 px.

use super::Curvature;
use crate::error::{Error, Result};
use crate::image::Image;

const RED: [u8; 3] = [255, 40, 40];
const GREEN: [u8; 3] = [40, 220, 40];
const YELLOW: [u8; 3] = [255, 230, 0];
const CYAN: [u8; 3] = [0, 220, 255];
const MAGENTA: [u8; 3] = [255, 0, 255];
const BLUE: [u8; 3] = [60, 90, 255];
const WHITE: [u8; 3] = [255, 255, 255];

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn dot(&mut self, p: [f64; 2], c: [u8; 3]) {
        let (x, y) = (p[0].round(), p[1].round());
        if x >= 0.0 && y >= 0.0 && (x as usize) < self.w && (y as usize) < self.h {
            let k = 3 * (y as usize * self.w + x as usize);
            self.rgb[k..k + 3].copy_from_slice(&c);
        }
    }
    fn line(&mut self, a: [f64; 2], b: [f64; 2], c: [u8; 3]) {
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        if !l.is_finite() {
            return;
        }
        let n = (2.0 * l).ceil().min(1e6) as usize;
        for k in 0..=n {
            let t = if n == 0 { 0.0 } else { k as f64 / n as f64 };
            self.dot([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], c);
        }
    }
    fn polyline(&mut self, pts: &[[f64; 2]], c: [u8; 3]) {
        for s in pts.windows(2) {
            self.line(s[0], s[1], c);
        }
    }
    fn cross(&mut self, p: [f64; 2], r: f64, c: [u8; 3]) {
        self.line([p[0] - r, p[1]], [p[0] + r, p[1]], c);
        self.line([p[0], p[1] - r], [p[0], p[1] + r], c);
    }
}

/// Renders the overlay as RGB bytes (`3 · width · height`, row-major).
pub fn overlay_rgb(img: &Image, m: &Curvature) -> Vec<u8> {
    let (w, h) = (img.width(), img.height());
    let mut rgb = Vec::with_capacity(3 * w * h);
    for &p in img.data() {
        let g = (f64::from(p) * 255.0).round().clamp(0.0, 255.0) as u8;
        rgb.extend_from_slice(&[g, g, g]);
    }
    let mut cv = Canvas { w, h, rgb };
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
    cv.rgb
}

/// The overlay encoded as an 8-bit RGB PNG.
pub fn overlay_png(img: &Image, m: &Curvature) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let rgb = overlay_rgb(img, m);
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &rgb,
            img.width() as u32,
            img.height() as u32,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| Error::Encode {
            what: "overlay PNG".into(),
            reason: e.to_string(),
        })?;
    Ok(out)
}
