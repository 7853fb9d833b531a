//! Image noise estimated from the frame itself.
//!
//! The high-pass residual is the separable fourth difference in x and in y,
//! `r = f ⊛ (kᵀ k)`, `k = [1, −4, 6, −4, 1]` (the second difference of Immerkær 1996 applied
//! twice), which annihilates every polynomial of degree 3 in x or y and responds to independent
//! Gaussian noise of σ with a residual of standard deviation `70σ` (the kernel's squared weights
//! sum to 70² in 2-D); its power response grows as `ω⁸` per axis from low frequencies, so
//! smooth speckle leaks into it far less than into a second difference. To keep the rest out,
//! the frame is cut into blocks of [`BLOCK`] x [`BLOCK`] px (at most [`MAX_BLOCKS`] of them,
//! evenly spaced, are used), each block's mean `r²` is taken,
//! and the noise is read off the blocks with the least residual: σ² = (mean `r²` of the lowest
//! [`LOW_SHARE`] of blocks) / 70² / `κ`, where `κ` (< 1) is the expected ratio of that low mean
//! to the overall mean for pure noise (the blocks' means are scaled χ² variables,
//! `low_share_ratio`). Measured: within +2 % on speckle of blob σ 1.5–3 px at 0.25–2 % noise;
//! finer speckle (σ 0.8 px) leaks and is over-estimated (σ 0.013 of full scale without noise). Pixels whose 5 x 5 neighbourhood touches the top code (saturated) or
//! is exactly zero are left out (clipping removes noise there), and so are blocks with fewer
//! than half their pixels left. Values are fractions of full scale. The estimate is linear in
//! the frame: `a·I + b` gives `|a|·σ`.

use crate::image::Image;
use rayon::prelude::*;
use serde::Serialize;

/// The fourth difference `[1, −4, 6, −4, 1]`, applied along x and along y; its squared weights
/// sum to [`K2`].
const K: [f64; 5] = [1.0, -4.0, 6.0, -4.0, 1.0];
const K2: f64 = 70.0;
/// Half-width of the kernel.
const R: usize = 2;

/// Block side (px) for the low-residual selection.
pub(crate) const BLOCK: usize = 16;

/// Most blocks examined (evenly spaced over the frame).
pub(crate) const MAX_BLOCKS: usize = 512;

/// Share of blocks (lowest mean residual) from which the noise is read.
pub(crate) const LOW_SHARE: f64 = 0.25;

/// A frame's noise estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseEstimate {
    /// Standard deviation of the pixel noise (fraction of full scale).
    pub sigma: f64,
    /// Blocks the estimate was read from, out of the blocks with enough usable pixels.
    pub blocks_used: usize,
    /// Examined blocks (at most [`MAX_BLOCKS`]) with at least half their pixels usable.
    pub blocks: usize,
}

/// Estimates the noise of `img` ([module docs](self)). A frame too small for one block, or with
/// no usable block, gets σ = 0 and zero blocks.
pub fn estimate(img: &Image) -> NoiseEstimate {
    let (w, h) = (img.width(), img.height());
    if w < BLOCK + 2 * R || h < BLOCK + 2 * R {
        return NoiseEstimate {
            sigma: 0.0,
            blocks_used: 0,
            blocks: 0,
        };
    }
    let d = img.data();
    let (bx, by) = ((w - 2 * R) / BLOCK, (h - 2 * R) / BLOCK);
    // at most MAX_BLOCKS blocks, evenly spaced in block order
    let stride = (bx * by).div_ceil(MAX_BLOCKS).max(1);
    // per block: (Σ r², usable pixels); blocks in parallel, results in block order
    let blocks: Vec<(f64, usize)> = (0..bx * by)
        .into_par_iter()
        .step_by(stride)
        .map(|b| {
            let (i, j) = (b % bx, b / bx);
            {
                let (mut s, mut n) = (0.0f64, 0usize);
                let (x0, y0) = (i * BLOCK, j * BLOCK);
                // the x pass over the block's rows and the 2R rows around it, then the y pass
                let mut rows = [[0.0f64; BLOCK]; BLOCK + 2 * R];
                let mut clipped = [[false; BLOCK]; BLOCK + 2 * R];
                for (t, (row, clip)) in rows.iter_mut().zip(clipped.iter_mut()).enumerate() {
                    let src = &d[(y0 + t) * w + x0..][..BLOCK + 2 * R];
                    for (c, (o, k)) in row.iter_mut().zip(clip.iter_mut()).enumerate() {
                        let win = &src[c..c + 2 * R + 1];
                        // clipped at the top code or at zero
                        *k = win.iter().any(|&v| v >= 1.0 || v == 0.0);
                        *o = K.iter().zip(win).map(|(kx, &v)| kx * f64::from(v)).sum();
                    }
                }
                for y in 0..BLOCK {
                    for x in 0..BLOCK {
                        if (y..y + 2 * R + 1).any(|t| clipped[t][x]) {
                            continue;
                        }
                        let r: f64 = K
                            .iter()
                            .enumerate()
                            .map(|(t, ky)| ky * rows[y + t][x])
                            .sum();
                        s += r * r;
                        n += 1;
                    }
                }
                (s, n)
            }
        })
        .collect();
    let mut means: Vec<f64> = blocks
        .iter()
        .filter(|&&(_, n)| 2 * n >= BLOCK * BLOCK)
        .map(|&(s, n)| s / n as f64)
        .collect();
    if means.is_empty() {
        return NoiseEstimate {
            sigma: 0.0,
            blocks_used: 0,
            blocks: 0,
        };
    }
    means.sort_by(f64::total_cmp);
    let k = ((means.len() as f64 * LOW_SHARE).ceil() as usize).clamp(1, means.len());
    let low = means[..k].iter().sum::<f64>() / k as f64;
    NoiseEstimate {
        sigma: (low / (K2 * K2) / low_share_ratio(BLOCK * BLOCK)).sqrt(),
        blocks_used: k,
        blocks: means.len(),
    }
}

/// Expected ratio of the mean of the lowest [`LOW_SHARE`] of block means to the overall mean,
/// for pure noise in blocks of `n` pixels. The residuals of neighbouring pixels are correlated
/// (the 5 x 5 kernels overlap), so a block's mean `r²` behaves as a χ² variable with
/// `ν = n / 6.9` degrees of freedom (the kernel's effective correlation area: Σρ² over lags,
/// ρ the residual's autocorrelation `(70, −56, 28, −8, 1)/70` per axis, is 2.626² ≈ 6.9). For a
/// χ²_ν variable below its q-quantile `x_q`, `E[X; X < x_q] = ν P(χ²_{ν+2} < x_q)`, so the ratio
/// is `P(χ²_{ν+2} < x_q) / q`; quantile and distribution function by the Wilson–Hilferty
/// normal approximation.
fn low_share_ratio(n: usize) -> f64 {
    let nu = n as f64 / 6.9;
    // Wilson–Hilferty: (X/ν)^(1/3) ≈ normal with mean 1 − 2/(9ν), variance 2/(9ν)
    let wh = |k: f64| (1.0 - 2.0 / (9.0 * k), (2.0 / (9.0 * k)).sqrt());
    let (m, s) = wh(nu);
    // z_0.25 = −0.6745
    let xq = nu * (m - 0.674_489_75 * s).powi(3);
    let (m2, s2) = wh(nu + 2.0);
    let z = ((xq / (nu + 2.0)).cbrt() - m2) / s2;
    normal_cdf(z) / LOW_SHARE
}

/// Φ(z), from the complementary error function of Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7).
fn normal_cdf(z: f64) -> f64 {
    let x = z.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erfc = poly * (-x * x).exp();
    if z >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::add_noise;

    #[test]
    fn flat_frame_noise_is_recovered() {
        for sigma in [0.002, 0.01, 0.03] {
            let mut img = Image::filled(320, 240, 0.5).unwrap();
            add_noise(&mut img, sigma, 3).unwrap();
            let e = estimate(&img);
            assert!(
                (e.sigma / sigma - 1.0).abs() < 0.05,
                "σ {sigma}: estimated {}",
                e.sigma
            );
        }
        assert_eq!(estimate(&Image::filled(320, 240, 0.5).unwrap()).sigma, 0.0);
    }

    #[test]
    fn normal_cdf_matches_known_values() {
        for (z, p) in [
            (0.0, 0.5),
            (-0.674_489_75, 0.25),
            (1.959_964, 0.975),
            (-3.0, 0.001_349_9),
        ] {
            assert!(
                (normal_cdf(z) - p).abs() < 1e-6,
                "Φ({z}) = {}",
                normal_cdf(z)
            );
        }
    }

    #[test]
    fn saturated_and_tiny_frames() {
        let e = estimate(&Image::filled(100, 100, 1.0).unwrap());
        assert_eq!((e.sigma, e.blocks), (0.0, 0));
        let e = estimate(&Image::filled(10, 10, 0.5).unwrap());
        assert_eq!((e.sigma, e.blocks), (0.0, 0));
    }
}
