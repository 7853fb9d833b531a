//! Drawing on RGB bytes (`3 · w · h`, row-major): dots at rounded positions (clipped to the
//! picture), lines stepped every 0.5 px, polylines and crosses; a pen of width `2r + 1` px
//! draws a `(2r + 1)²` square at each step.

/// RGB bytes with their size, and the pen's half-width (px).
pub struct Canvas {
    /// Width (px).
    pub w: usize,
    /// Height (px).
    pub h: usize,
    /// The bytes.
    pub rgb: Vec<u8>,
    /// Half-width of the pen (0: 1 px lines).
    pub pen: usize,
}

impl Canvas {
    /// A canvas over `rgb` with a 1 px pen.
    pub fn new(w: usize, h: usize, rgb: Vec<u8>) -> Canvas {
        Canvas { w, h, rgb, pen: 0 }
    }

    /// One pen mark at `p`.
    pub fn dot(&mut self, p: [f64; 2], c: [u8; 3]) {
        let (x, y) = (p[0].round(), p[1].round());
        let r = self.pen as f64;
        if !(x + r >= 0.0 && y + r >= 0.0) {
            return;
        }
        let (x, y) = (x as i64, y as i64);
        let r = self.pen as i64;
        for yy in (y - r).max(0)..=(y + r) {
            for xx in (x - r).max(0)..=(x + r) {
                if (xx as usize) < self.w && (yy as usize) < self.h {
                    let k = 3 * (yy as usize * self.w + xx as usize);
                    self.rgb[k..k + 3].copy_from_slice(&c);
                }
            }
        }
    }

    /// A line from `a` to `b`.
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], c: [u8; 3]) {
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

    /// Lines through consecutive points.
    pub fn polyline(&mut self, pts: &[[f64; 2]], c: [u8; 3]) {
        for s in pts.windows(2) {
            self.line(s[0], s[1], c);
        }
    }

    /// A cross of arm `r` px at `p`.
    pub fn cross(&mut self, p: [f64; 2], r: f64, c: [u8; 3]) {
        self.line([p[0] - r, p[1]], [p[0] + r, p[1]], c);
        self.line([p[0], p[1] - r], [p[0], p[1] + r], c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pen_width_and_clipping() {
        let mut c = Canvas::new(10, 10, vec![0; 300]);
        c.pen = 1;
        c.dot([0.0, 0.0], [255, 0, 0]);
        // the 3 x 3 square clipped to the corner: 4 pixels
        assert_eq!(c.rgb.chunks(3).filter(|p| p[0] == 255).count(), 4);
        c.dot([-5.0, 20.0], [0, 255, 0]); // outside: nothing
        assert_eq!(c.rgb.chunks(3).filter(|p| p[1] == 255).count(), 0);
        c.pen = 0;
        c.line([2.0, 5.0], [7.0, 5.0], [0, 0, 255]);
        assert_eq!(c.rgb.chunks(3).filter(|p| p[2] == 255).count(), 6);
    }
}
