//! The mean speckle size of a frame, from the width of its autocorrelation.
//!
//! Along x, `C(d) = Σ (f(x, y) − m)(f(x + d, y) − m) / N_d` over the pixel pairs `d` apart in
//! each row (`m` the frame's mean), likewise along y. White noise of σ adds σ² to `C(0)` only,
//! so the pattern's own normalised autocorrelation is `R(d) = C(d) / (C(0) − σ²)`; the half
//! width is where `R` falls to ½ (linear between the integer `d`), twice that is the FWHM of
//! the autocorrelation, and the **speckle size** is that FWHM over √2, averaged over x and y:
//! the FWHM of the speckle itself when the speckles are Gaussian blobs (for blobs of σ_b,
//! `R(d) = exp(−d²/4σ_b²)`, an autocorrelation FWHM of `4 √(ln 2) σ_b`, and a speckle size of
//! `2 √(2 ln 2) σ_b ≈ 2.35 σ_b`; on dense overlapping blobs the estimate reads 6–10 % above
//! that). Good practice asks for about three speckles across a subset and speckles of at least
//! 3 px (finer ones alias); [`speckle_advice`] warns below [`MIN_ACROSS`] speckles across
//! (three, less the estimate's margin) and below 3 px.

use crate::image::Image;
use serde::Serialize;

/// Fewest speckles across a subset before [`speckle_advice`] calls the speckle coarse.
pub(crate) const MIN_ACROSS: f64 = 2.5;

/// Largest lag (px) examined; a larger speckle reports `None`.
pub(crate) const MAX_LAG: usize = 64;

/// A frame's mean speckle size (px).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpeckleSize {
    /// Speckle size along x and along y (px: autocorrelation FWHM / √2).
    pub x_px: f64,
    /// See `x_px`.
    pub y_px: f64,
    /// Their mean (px).
    pub mean_px: f64,
}

/// The autocovariance `C(lag)` along x (`along_x`) or y, about `mean`.
fn autocovariance(img: &Image, mean: f64, along_x: bool, lag: usize) -> f64 {
    let (w, h) = (img.width(), img.height());
    let d = img.data();
    let mut s = 0.0f64;
    let mut n = 0usize;
    if along_x {
        for y in 0..h {
            let r = &d[y * w..(y + 1) * w];
            for x in 0..w - lag {
                s += (f64::from(r[x]) - mean) * (f64::from(r[x + lag]) - mean);
            }
            n += w - lag;
        }
    } else {
        for y in 0..h - lag {
            let (a, b) = (&d[y * w..(y + 1) * w], &d[(y + lag) * w..(y + lag + 1) * w]);
            for x in 0..w {
                s += (f64::from(a[x]) - mean) * (f64::from(b[x]) - mean);
            }
            n += w;
        }
    }
    s / n.max(1) as f64
}

/// Twice the lag where `C(d) / (C(0) − noise²)` falls to ½ (linearly interpolated), the lags
/// computed one at a time until it does; `None` when it does not by [`MAX_LAG`] (or the frame
/// has no texture above the noise).
fn fwhm(img: &Image, mean: f64, along_x: bool, noise: f64) -> Option<f64> {
    let lags = MAX_LAG.min(if along_x { img.width() } else { img.height() }.saturating_sub(1));
    let signal = autocovariance(img, mean, along_x, 0) - noise * noise;
    if !(signal > 0.0) {
        return None;
    }
    let mut before = 1.0;
    for d in 1..=lags {
        let r = autocovariance(img, mean, along_x, d) / signal;
        if r <= 0.5 {
            return Some(2.0 * ((d - 1) as f64 + (before - 0.5) / (before - r)));
        }
        before = r;
    }
    None
}

/// Side (px) of the central square a larger frame is measured on.
pub(crate) const WINDOW: usize = 512;

/// The mean speckle size of `img` (of its central [`WINDOW`] x [`WINDOW`] px when it is
/// larger), whose pixel noise is `noise` (fraction of full scale, [`crate::image::noise`]);
/// `None` for a frame without texture or with speckles larger than `√2 · MAX_LAG` px.
pub fn speckle_size(img: &Image, noise: f64) -> Option<SpeckleSize> {
    if img.width() < 3 || img.height() < 3 {
        return None;
    }
    let (w, h) = (img.width().min(WINDOW), img.height().min(WINDOW));
    let (x0, y0) = ((img.width() - w) / 2, (img.height() - h) / 2);
    let crop: Vec<f32> = (y0..y0 + h)
        .flat_map(|y| img.data()[y * img.width() + x0..][..w].iter().copied())
        .collect();
    let img = &Image::new(w, h, crop).ok()?;
    let n = img.data().len();
    let mean = img.data().iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
    let (fx, fy) = rayon::join(
        || fwhm(img, mean, true, noise),
        || fwhm(img, mean, false, noise),
    );
    let (x, y) = (
        fx? / std::f64::consts::SQRT_2,
        fy? / std::f64::consts::SQRT_2,
    );
    Some(SpeckleSize {
        x_px: x,
        y_px: y,
        mean_px: 0.5 * (x + y),
    })
}

/// Advice when the speckle does not suit subsets of `subset` px: fewer than [`MIN_ACROSS`]
/// speckles across the subset (too coarse) or speckles under 3 px (too fine: they alias);
/// `None` when it suits.
pub fn speckle_advice(size: &SpeckleSize, subset: usize) -> Option<String> {
    let s = size.mean_px;
    if s * MIN_ACROSS > subset as f64 {
        Some(format!(
            "speckle {s:.1} px is coarse for {subset} px subsets ({:.1} speckles across, about 3 \
             recommended): use subsets of at least {} px",
            subset as f64 / s,
            ((3.0 * s).ceil() as usize) | 1
        ))
    } else if s < 3.0 {
        Some(format!(
            "speckle {s:.1} px is fine (under 3 px): its texture aliases; defocus slightly or use \
             a coarser pattern"
        ))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{render, Deformation, SpeckleCase, SpeckleParams};

    fn frame(sigma: f64, dots: bool) -> Image {
        let mut case = SpeckleCase::new(400, 300, Deformation::translation(0.0, 0.0));
        case.speckle = SpeckleParams {
            sigma,
            dots,
            ..Default::default()
        };
        let p = case.pattern().unwrap();
        render(&p, &case.deformation, 400, 300, 4).unwrap()
    }

    #[test]
    fn the_size_follows_the_blob_sigma() {
        let sizes: Vec<f64> = [1.5, 2.0, 3.0]
            .iter()
            .map(|&s| speckle_size(&frame(s, false), 0.0).unwrap().mean_px)
            .collect();
        println!("speckle sizes for blob σ 1.5, 2, 3: {sizes:?} (2.35 σ: 3.5, 4.7, 7.1)");
        for (s, sigma) in sizes.iter().zip([1.5, 2.0, 3.0]) {
            let theory = 2.0 * (2.0 * std::f64::consts::LN_2).sqrt() * sigma;
            assert!((s / theory - 1.0).abs() < 0.15, "{s} vs {theory}");
        }
        assert!((sizes[2] / sizes[0] - 2.0).abs() < 0.2, "{sizes:?}");
    }

    #[test]
    fn noise_does_not_shrink_the_size() {
        let clean = frame(2.0, false);
        let mut noisy = clean.clone();
        crate::synth::add_noise(&mut noisy, 0.02, 5).unwrap();
        let sigma = crate::image::noise::estimate(&noisy).sigma;
        let (a, b) = (
            speckle_size(&clean, 0.0).unwrap().mean_px,
            speckle_size(&noisy, sigma).unwrap().mean_px,
        );
        assert!((b / a - 1.0).abs() < 0.05, "{a} {b}");
        // without the correction the noise spike at lag 0 shrinks it
        assert!(speckle_size(&noisy, 0.0).unwrap().mean_px < b);
    }

    #[test]
    fn advice_for_coarse_fine_and_plain() {
        let s = |m: f64| SpeckleSize {
            x_px: m,
            y_px: m,
            mean_px: m,
        };
        assert!(speckle_advice(&s(4.7), 15).is_none());
        assert!(speckle_advice(&s(5.5), 15).is_none());
        assert!(speckle_advice(&s(7.1), 15)
            .unwrap()
            .contains("at least 23 px"));
        assert!(speckle_advice(&s(2.0), 15).unwrap().contains("fine"));
        let flat = Image::new(50, 40, vec![0.5; 2000]).unwrap();
        assert!(speckle_size(&flat, 0.0).is_none());
    }
}
