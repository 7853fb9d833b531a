//! Which engine's sub-pixel bias shows in the dicurve − OpenCorr difference on the real CFRP pair?
//!
//! Shifts the real reference `oht_cfrp_0.bmp` by exact sub-pixel amounts (Fourier shift of the
//! mirror-extended image, so the periodic extension has no seam), correlates it with dicurve's
//! settings of the real-image test (subset 33, step 2, same ROI) and prints dicurve's median
//! error per fractional shift, in v (the loading direction) and in u. Compare with the median
//! difference per fractional displacement printed by `real_diff_map`.
//!
//! `cargo run --release --example real_bias [REAL_DIR]`

#[path = "../tests/common/real.rs"]
mod real;

use dicurve::correlate::correlate;
use dicurve::image::{DepthOverride, Image};
use dicurve::io::read_frame;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::path::PathBuf;

/// `img` moved by (dx, dy) px: out(x, y) = img(x − dx, y − dy), band-limited.
fn fourier_shift(img: &Image, dx: f64, dy: f64) -> Image {
    let (w, h) = (img.width(), img.height());
    let (w2, h2) = (2 * w, 2 * h);
    let mirror = |i: usize, n: usize| if i < n { i } else { 2 * n - 1 - i };
    let mut a: Vec<Complex<f64>> = (0..w2 * h2)
        .map(|k| {
            let (x, y) = (mirror(k % w2, w), mirror(k / w2, h));
            Complex::new(f64::from(img.data()[y * w + x]), 0.0)
        })
        .collect();
    let mut planner = FftPlanner::<f64>::new();
    let (fr, fc) = (planner.plan_fft_forward(w2), planner.plan_fft_forward(h2));
    let (ir, ic) = (planner.plan_fft_inverse(w2), planner.plan_fft_inverse(h2));
    let columns = |a: &mut Vec<Complex<f64>>, plan: &dyn rustfft::Fft<f64>| {
        let mut col = vec![Complex::new(0.0, 0.0); h2];
        for x in 0..w2 {
            for y in 0..h2 {
                col[y] = a[y * w2 + x];
            }
            plan.process(&mut col);
            for y in 0..h2 {
                a[y * w2 + x] = col[y];
            }
        }
    };
    for row in a.chunks_mut(w2) {
        fr.process(row);
    }
    columns(&mut a, fc.as_ref());
    let freq = |k: usize, n: usize| {
        if k <= n / 2 {
            k as f64
        } else {
            k as f64 - n as f64
        }
    };
    for ky in 0..h2 {
        for kx in 0..w2 {
            let ph = -std::f64::consts::TAU
                * (freq(kx, w2) * dx / w2 as f64 + freq(ky, h2) * dy / h2 as f64);
            a[ky * w2 + kx] *= Complex::from_polar(1.0, ph);
        }
    }
    columns(&mut a, ic.as_ref());
    for row in a.chunks_mut(w2) {
        ir.process(row);
    }
    let n = (w2 * h2) as f64;
    let data = (0..w * h)
        .map(|k| (a[(k / w) * w2 + k % w].re / n) as f32)
        .collect();
    Image::new(w, h, data).unwrap()
}

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| real::REAL_DIR.into()),
    );
    let r = read_frame(&dir.join(real::REFERENCE_FRAME), DepthOverride::Auto)
        .unwrap()
        .image;
    let opts = real::options();
    for (name, ax, ay) in [("v", 0.0, 1.0), ("u", 1.0, 0.0)] {
        let mut row = Vec::new();
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let d = fourier_shift(&r, ax * s, ay * s);
            let c = correlate(&r, &d, &opts, None, None).unwrap();
            let mut e: Vec<f64> = c
                .field
                .points
                .iter()
                .filter(|p| p.is_ok())
                .map(|p| if ay > 0.0 { p.warp.v } else { p.warp.u } - s)
                .collect();
            e.sort_by(f64::total_cmp);
            let med = e[e.len() / 2];
            let p95 = {
                let mut a: Vec<f64> = e.iter().map(|v| (v - med).abs()).collect();
                a.sort_by(f64::total_cmp);
                a[a.len() * 95 / 100]
            };
            row.push(format!("{s:.1}: {med:+.4} (±{p95:.4}, {})", e.len()));
        }
        println!(
            "dicurve median error in {name} by Fourier shift of the real reference: {}",
            row.join(", ")
        );
    }
}
