//! Image noise estimated from the frame itself.
//!
//! The high-pass residual is the separable second difference in x and in y,
//! `r = f ⊛ ([1, −2, 1]ᵀ [1, −2, 1])` (Immerkær 1996), which annihilates every polynomial of
//! degree 1 in x or y and responds to independent Gaussian noise of σ with a residual of standard
//! deviation `6σ` (the kernel's squared weights sum to 36). Smooth speckle leaks into `r` through
//! its fourth mixed derivative; to keep that out, the frame is cut into blocks of
//! [`BLOCK`] x [`BLOCK`] px, each block's mean `r²` is taken, and the noise is read off the
//! blocks with the least residual: σ² = (mean `r²` of the lowest [`LOW_SHARE`] of blocks) / 36 /
//! `κ`, where `κ` (< 1) is the expected ratio of that low mean to the overall mean for pure noise
//! (the blocks' `r²` means are scaled χ² variables; `κ` follows from their spread, computed here
//! for the block size). Pixels whose 3 x 3 neighbourhood touches the top code (saturated) or
//! is exactly zero are left out (clipping removes noise there), and so are blocks with fewer
//! than half their pixels left. Values are fractions of full scale. The estimate is linear in
//! the frame: `a·I + b` gives `|a|·σ`.

use crate::image::Image;
use rayon::prelude::*;
use serde::Serialize;

/// Block side (px) for the low-residual selection.
pub const BLOCK: usize = 16;

/// Share of blocks (lowest mean residual) from which the noise is read.
pub const LOW_SHARE: f64 = 0.25;

/// A frame's noise estimate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseEstimate {
    /// Standard deviation of the pixel noise (fraction of full scale).
    pub sigma: f64,
    /// Blocks the estimate was read from, out of the blocks with enough usable pixels.
    pub blocks_used: usize,
    pub blocks: usize,
}

/// Estimates the noise of `img` ([module docs](self)). A frame too small for one block, or with
/// no usable block, gets σ = 0 and zero blocks.
pub fn estimate(img: &Image) -> NoiseEstimate {
    let (w, h) = (img.width(), img.height());
    if w < BLOCK + 2 || h < BLOCK + 2 {
        return NoiseEstimate {
            sigma: 0.0,
            blocks_used: 0,
            blocks: 0,
        };
    }
    let d = img.data();
    let (bx, by) = ((w - 2) / BLOCK, (h - 2) / BLOCK);
    // per block: (Σ r², usable pixels); block rows in parallel, results in block order
    let blocks: Vec<(f64, usize)> = (0..by)
        .into_par_iter()
        .flat_map_iter(|j| {
            (0..bx).map(move |i| {
                let (mut s, mut n) = (0.0f64, 0usize);
                for y in 1 + j * BLOCK..1 + (j + 1) * BLOCK {
                    let (a, b, c) = (
                        &d[(y - 1) * w..y * w],
                        &d[y * w..(y + 1) * w],
                        &d[(y + 1) * w..(y + 2) * w],
                    );
                    for x in 1 + i * BLOCK..1 + (i + 1) * BLOCK {
                        let win = [
                            a[x - 1],
                            a[x],
                            a[x + 1],
                            b[x - 1],
                            b[x],
                            b[x + 1],
                            c[x - 1],
                            c[x],
                            c[x + 1],
                        ];
                        // clipped at the top code or at zero
                        if win.iter().any(|&v| v >= 1.0 || v == 0.0) {
                            continue;
                        }
                        let row = |r: &[f32]| {
                            f64::from(r[x - 1]) - 2.0 * f64::from(r[x]) + f64::from(r[x + 1])
                        };
                        let r = row(a) - 2.0 * row(b) + row(c);
                        s += r * r;
                        n += 1;
                    }
                }
                (s, n)
            })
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
        sigma: (low / 36.0 / low_share_ratio(BLOCK * BLOCK)).sqrt(),
        blocks_used: k,
        blocks: means.len(),
    }
}

/// Expected ratio of the mean of the lowest [`LOW_SHARE`] of block means to the overall mean,
/// for pure noise in blocks of `n` pixels. The residuals of neighbouring pixels are correlated
/// (the 3 x 3 kernels overlap), so a block's mean `r²` behaves as a χ² variable with
/// `ν = n / 3.78` degrees of freedom (the kernel's effective correlation area: Σρ² over lags,
/// ρ the residual's autocorrelation, is (1 + 2(4/6)² + 2(1/6)²)² ≈ 3.78). In the
/// normal approximation the lowest share `q` of a variable of relative spread `s = √(2/ν)` has
/// mean `1 − s·φ(z_q)/q` with `z_q` the q-quantile of the standard normal.
fn low_share_ratio(n: usize) -> f64 {
    let nu = n as f64 / 3.78;
    let s = (2.0 / nu).sqrt();
    // z_0.25 = −0.6745; φ(z) = exp(−z²/2)/√(2π)
    let z = 0.674_489_75f64;
    let phi = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
    1.0 - s * phi / LOW_SHARE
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
    fn saturated_and_tiny_frames() {
        let e = estimate(&Image::filled(100, 100, 1.0).unwrap());
        assert_eq!((e.sigma, e.blocks), (0.0, 0));
        let e = estimate(&Image::filled(10, 10, 0.5).unwrap());
        assert_eq!((e.sigma, e.blocks), (0.0, 0));
    }
}
