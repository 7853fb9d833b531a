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
        }
    }

    /// The deformed window side (px).
    pub fn window(&self) -> usize {
        self.n
    }

    /// Largest shift this window can find (px).
    pub fn reach(&self) -> usize {
        self.n / 4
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
        // reference, zero-mean, in the top-left m x m corner
        let mut mean = 0.0;
        for j in 0..m {
            for i in 0..m {
                mean += f64::from(reference.data()[(ry0 + j) * w + rx0 + i]);
            }
        }
        mean /= (m * m) as f64;
        let mut rnorm = 0.0;
        self.a.fill(Complex::default());
        for j in 0..m {
            for i in 0..m {
                let v = f64::from(reference.data()[(ry0 + j) * w + rx0 + i]) - mean;
                rnorm += v * v;
                self.a[j * n + i] = Complex::new(v, 0.0);
            }
        }
        if rnorm < 1e-12 {
            return None;
        }
        // deformed window, and its integral images of d and d²
        let mut s1 = vec![0.0f64; (n + 1) * (n + 1)];
        let mut s2 = vec![0.0f64; (n + 1) * (n + 1)];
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
                let sum = area(&s1, tx, ty);
                let e = area(&s2, tx, ty) - sum * sum / (m * m) as f64;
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
