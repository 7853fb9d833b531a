//! Integer-pixel initial guess by FFT cross-correlation (for seed points only).
//!
//! A zero-mean reference window `r` of side `n/2` centred on the seed and a deformed window `d`
//! of side `n` centred on the same pixel are correlated through the FFT,
//! `c(τ) = Σ_x r(x) d(x + τ) = F⁻¹[ conj(F r) · F d ]`, for shifts `|τ| ≤ n/4` in each axis
//! (no wrap-around). Each shift is normalised by the deformed window's local energy
//! `√Σ (d − d̄_τ)²` (integral images), so the score is the ZNCC at that integer shift and bright
//! regions are not favoured. The best shift is returned with its score.

use crate::image::Image;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A reusable FFT cross-correlator of a fixed window size (power of two).
pub struct FftCc {
    n: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    a: Vec<Complex<f64>>,
    b: Vec<Complex<f64>>,
    t: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
    /// Integral images of the deformed window's `d` and `d²`, `(n + 1)²`; their first row and
    /// column stay 0 (only the others are written), so they are reused without clearing.
    s1: Vec<f64>,
    s2: Vec<f64>,
}

/// The best integer shift found and its normalised score.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shift {
    /// Shift in x (px) of the deformed window's content against the reference's.
    pub u: i64,
    /// Shift in y (px).
    pub v: i64,
    /// Normalised correlation score of the peak.
    pub score: f64,
}

/// The forward and inverse plans of length `n`, planned once per process and shared (a plan
/// costs more than the seeds of a small frame; every tile of every frame uses the same).
fn plans(n: usize) -> (Arc<dyn Fft<f64>>, Arc<dyn Fft<f64>>) {
    type Plans = std::collections::HashMap<usize, (Arc<dyn Fft<f64>>, Arc<dyn Fft<f64>>)>;
    static PLANS: std::sync::Mutex<Option<Plans>> = std::sync::Mutex::new(None);
    // (a poisoned lock only means a panic elsewhere while planning: the map is still sound)
    let mut guard = PLANS.lock().unwrap_or_else(|e| e.into_inner());
    let map = guard.get_or_insert_with(Plans::new);
    map.entry(n)
        .or_insert_with(|| {
            let mut planner = FftPlanner::new();
            (planner.plan_fft_forward(n), planner.plan_fft_inverse(n))
        })
        .clone()
}

impl FftCc {
    /// The window side a correlator made for `n` uses: `n` rounded up to a power of two, at
    /// least 16.
    pub fn window_for(n: usize) -> usize {
        n.max(16).next_power_of_two()
    }

    /// `n` is the deformed window side (rounded up by [`FftCc::window_for`]).
    pub fn new(n: usize) -> Self {
        let n = Self::window_for(n);
        let (fwd, inv) = plans(n);
        let s = fwd
            .get_inplace_scratch_len()
            .max(inv.get_inplace_scratch_len());
        FftCc {
            n,
            fwd,
            inv,
            a: vec![Complex::default(); n * n],
            b: vec![Complex::default(); n * n],
            t: vec![Complex::default(); n * n],
            scratch: vec![Complex::default(); s],
            s1: vec![0.0; (n + 1) * (n + 1)],
            s2: vec![0.0; (n + 1) * (n + 1)],
        }
    }

    /// The deformed window side (px).
    pub fn window(&self) -> usize {
        self.n
    }

    fn fft2(&mut self, which: bool, inverse: bool) {
        let n = self.n;
        let plan = if inverse { &self.inv } else { &self.fwd };
        let buf = if which { &mut self.a } else { &mut self.b };
        plan.process_with_scratch(buf, &mut self.scratch);
        transpose(buf, &mut self.t, n);
        plan.process_with_scratch(&mut self.t, &mut self.scratch);
        transpose(&self.t, buf, n);
    }

    /// Best integer shift of the deformed image relative to the reference at pixel (cx, cy).
    /// `None` when the windows leave the images or either window is flat.
    pub fn estimate(
        &mut self,
        reference: &Image,
        deformed: &Image,
        cx: usize,
        cy: usize,
    ) -> Option<Shift> {
        let n = self.n;
        let m = n / 2;
        let (w, h) = (reference.width(), reference.height());
        // deformed window: [cx − n/2, cx + n/2), reference window: [cx − m/2, cx + m/2)
        let dx0 = cx as i64 - (n / 2) as i64;
        let dy0 = cy as i64 - (n / 2) as i64;
        let rx0 = cx as i64 - (m / 2) as i64;
        let ry0 = cy as i64 - (m / 2) as i64;
        if dx0 < 0 || dy0 < 0 || dx0 + n as i64 > w as i64 || dy0 + n as i64 > h as i64 {
            return None;
        }
        let (dx0, dy0, rx0, ry0) = (dx0 as usize, dy0 as usize, rx0 as usize, ry0 as usize);
        let rnorm =
            self.fill_reference(|i, j| f64::from(reference.data()[(ry0 + j) * w + rx0 + i]))?;
        self.correlate_filled(deformed, dx0, dy0, rnorm)
    }

    /// Best integer shift at reference pixel (cx, cy) when the deformed frame is known to map
    /// the reference about that point by the linear map `m` (rotation, scale, strain) and to put
    /// the point near `at` (deformed px): the reference window is resampled through `m`
    /// (bilinear; the reference's mean outside it), so that it shows the patch as the deformed
    /// frame would, and searched for around `at` as [`FftCc::estimate`] does. Returns the
    /// displacement (u, v) of the point (px) and the score; `None` when the deformed window
    /// cannot be placed or a window is flat.
    pub fn estimate_warped(
        &mut self,
        reference: &Image,
        deformed: &Image,
        (cx, cy): (f64, f64),
        m: [[f64; 2]; 2],
        at: (f64, f64),
    ) -> Option<(f64, f64, f64)> {
        let n = self.n;
        let half = (n / 2) as i64;
        let (w, h) = (deformed.width() as i64, deformed.height() as i64);
        if w < n as i64 || h < n as i64 || !at.0.is_finite() || !at.1.is_finite() {
            return None;
        }
        // the deformed window's centre: the predicted position, moved inward until it fits
        let qx = (at.0.round() as i64).clamp(half, w - half);
        let qy = (at.1.round() as i64).clamp(half, h - half);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if !(det.abs() > 1e-6) {
            return None;
        }
        let inv = super::global_motion::invert(m);
        let q = (n / 4) as i64;
        let (rw, rh) = (reference.width(), reference.height());
        let data = reference.data();
        // reference pixel (i, j) of the window sits at deformed (qx − n/4 + i, qy − n/4 + j)
        let sample = |i: usize, j: usize| {
            let yx = (qx - q + i as i64) as f64 - at.0;
            let yy = (qy - q + j as i64) as f64 - at.1;
            let x = cx + inv[0][0] * yx + inv[0][1] * yy;
            let y = cy + inv[1][0] * yx + inv[1][1] * yy;
            if !(x >= 0.0 && y >= 0.0 && x < (rw - 1) as f64 && y < (rh - 1) as f64) {
                return None;
            }
            let (i0, j0) = (x as usize, y as usize);
            let (a, b) = (x - i0 as f64, y - j0 as f64);
            let p = |i: usize, j: usize| f64::from(data[j * rw + i]);
            Some(
                (1.0 - b) * ((1.0 - a) * p(i0, j0) + a * p(i0 + 1, j0))
                    + b * ((1.0 - a) * p(i0, j0 + 1) + a * p(i0 + 1, j0 + 1)),
            )
        };
        let m_side = n / 2;
        let vals: Vec<Option<f64>> = (0..m_side * m_side)
            .map(|k| sample(k % m_side, k / m_side))
            .collect();
        let known: Vec<f64> = vals.iter().flatten().copied().collect();
        // most of the patch must lie in the reference
        if known.len() * 2 < vals.len() {
            return None;
        }
        let mean = known.iter().sum::<f64>() / known.len() as f64;
        let rnorm = self.fill_reference(|i, j| vals[j * m_side + i].unwrap_or(mean))?;
        let s =
            self.correlate_filled(deformed, (qx - half) as usize, (qy - half) as usize, rnorm)?;
        // the point (cx, cy) is shown at `at` in the window, found moved by the shift
        Some((at.0 + s.u as f64 - cx, at.1 + s.v as f64 - cy, s.score))
    }

    /// Fills the reference buffer's top-left `n/2 x n/2` corner with `value(i, j)` less its
    /// mean (the rest zero); returns its energy, `None` when flat.
    fn fill_reference(&mut self, value: impl Fn(usize, usize) -> f64) -> Option<f64> {
        let n = self.n;
        let m = n / 2;
        let mut mean = 0.0;
        for j in 0..m {
            for i in 0..m {
                mean += value(i, j);
            }
        }
        mean /= (m * m) as f64;
        let mut rnorm = 0.0;
        self.a.fill(Complex::default());
        for j in 0..m {
            for i in 0..m {
                let v = value(i, j) - mean;
                rnorm += v * v;
                self.a[j * n + i] = Complex::new(v, 0.0);
            }
        }
        (rnorm >= 1e-12).then_some(rnorm)
    }

    /// The best shift of the deformed window at (dx0, dy0) (top-left, side n) against the
    /// filled reference buffer of energy `rnorm`.
    fn correlate_filled(
        &mut self,
        deformed: &Image,
        dx0: usize,
        dy0: usize,
        rnorm: f64,
    ) -> Option<Shift> {
        let n = self.n;
        let m = n / 2;
        let w = deformed.width();
        // deformed window, and its integral images of d and d²
        let (s1, s2) = (&mut self.s1, &mut self.s2);
        for j in 0..n {
            let (mut r1, mut r2) = (0.0, 0.0);
            for i in 0..n {
                let v = f64::from(deformed.data()[(dy0 + j) * w + dx0 + i]);
                self.b[j * n + i] = Complex::new(v, 0.0);
                r1 += v;
                r2 += v * v;
                s1[(j + 1) * (n + 1) + i + 1] = s1[j * (n + 1) + i + 1] + r1;
                s2[(j + 1) * (n + 1) + i + 1] = s2[j * (n + 1) + i + 1] + r2;
            }
        }
        self.fft2(true, false);
        self.fft2(false, false);
        for (x, y) in self.a.iter_mut().zip(self.b.iter()) {
            *x = x.conj() * y;
        }
        self.fft2(true, true);
        let scale = 1.0 / (n * n) as f64;
        let area = |s: &[f64], x: usize, y: usize| {
            s[(y + m) * (n + 1) + x + m] - s[y * (n + 1) + x + m] - s[(y + m) * (n + 1) + x]
                + s[y * (n + 1) + x]
        };
        let mut best = Shift {
            u: 0,
            v: 0,
            score: f64::NEG_INFINITY,
        };
        let off = ((n - m) / 2) as i64;
        for ty in 0..=(n - m) {
            for tx in 0..=(n - m) {
                let c = self.a[ty * n + tx].re * scale;
                let sum = area(&self.s1, tx, ty);
                let e = area(&self.s2, tx, ty) - sum * sum / (m * m) as f64;
                if e <= 1e-12 {
                    continue;
                }
                let score = c / (rnorm * e).sqrt();
                if score > best.score {
                    best = Shift {
                        u: tx as i64 - off,
                        v: ty as i64 - off,
                        score,
                    };
                }
            }
        }
        best.score.is_finite().then_some(best)
    }
}

fn transpose(src: &[Complex<f64>], dst: &mut [Complex<f64>], n: usize) {
    const B: usize = 16;
    for jb in (0..n).step_by(B) {
        for ib in (0..n).step_by(B) {
            for j in jb..(jb + B).min(n) {
                for i in ib..(ib + B).min(n) {
                    dst[i * n + j] = src[j * n + i];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{Deformation, SpeckleCase};

    #[test]
    fn finds_large_integer_shifts() {
        let case = SpeckleCase::new(200, 180, Deformation::translation(17.0, -23.0));
        let (r, d) = case.render().unwrap();
        let mut cc = FftCc::new(128);
        let s = cc.estimate(&r, &d, 100, 90).unwrap();
        assert_eq!((s.u, s.v), (17, -23));
        assert!(s.score > 0.95, "score {}", s.score);
    }
}
