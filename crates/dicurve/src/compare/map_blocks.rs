//! Block means of a z map against the null χ²: a smooth difference that hides in point noise.
//!
//! A z map (`(E_dic − E_levelled)/σ` per grid point, [`super::virtual_dic`]) of a right model is
//! noise of unit variance, **correlated** from point to point: the E_yy noise of a point is the
//! strain window's derivative kernel `k` (∂/∂y, [`full_window_kernels`]) applied to the points'
//! v noise, and the v noise of subsets of side L at grid step s correlates by their overlap,
//! `ρ(Δi, Δj) = max(0, 1 − |Δi|·s/L)·max(0, 1 − |Δj|·s/L)` ([`crate::strain`]). So the
//! correlation of z at grid offset Δ is
//!
//! ```text
//! R(Δ) = C(Δ) / C(0),   C(Δ) = Σ_a Σ_b k_a k_b ρ(a − b − Δ)      (a, b over the window)
//! ```
//!
//! zero beyond `w − 1 + L/s` grid points. The map is cut into square blocks of
//! `B = ⌈VSG / step⌉` grid points (one strain gauge: neighbouring blocks' means are nearly
//! independent), from the grid's first point; a block with at least half of its `B²` points
//! compared counts. Its mean `m = Σ z / n` has, for a right model, the variance
//! `V = Σ_p Σ_q R(p − q) / n²` over its points, and
//!
//! ```text
//! Q = Σ_blocks m² / V     ~ χ² with N_blocks degrees of freedom
//! ```
//!
//! A systematic difference keeps its mean in every block while the noise shrinks (about as
//! `1/√(n / correlation area)`), so Q grows where the points' RMS barely moves. The map
//! **differs** when Q exceeds the χ² quantile at 1 − [`FALSE_ALARM`] (Wilson–Hilferty:
//! `χ²_p(k) ≈ k·(1 − 2/(9k) + z_p·√(2/(9k)))³`: at p = 0.999 above the exact quantile by
//! 0.6 % at k = 10, 0.21 % at k = 26 and below 0.1 % from k = 48, on the safe side).
//! Reported per block: `Q / N` against `χ²_p(N) / N`. The pattern part of the variance
//! ([`super::virtual_dic`]) is taken to share R. Measured on the analytic boundary layer
//! (`tests/virtual_dic.rs`, seeds 3 and 11, 15 px subsets at step 7 px, 5 x 5 cubic window):
//! R is 0.85, 0.54, 0.27, 0.11 at lags 1–4 along x and 0.27, −0.46, −0.26, −0.04 along y; the
//! noise-only map's autocorrelation reads 0.80–0.87, 0.51–0.60, 0.24–0.36 along x and
//! 0.16–0.23, −0.46 to −0.50 along y; the difference of two virtual speckles' maps 0.81–0.92,
//! 0.43–0.70, 0.12–0.45 along x and −0.06–0.07, −0.47 to −0.48 along y. The block test's null
//! over the five seeds of that test: Q/N 0.38–1.47 over 26 blocks, mean 0.96.

use crate::error::Result;
use crate::strain::{full_window_kernels, StrainField, StrainOptions};

/// False-alarm probability of the block test for a right model.
pub(crate) const FALSE_ALARM: f64 = 0.001;
/// The standard normal quantile at 1 − [`FALSE_ALARM`].
const Z_FALSE_ALARM: f64 = 3.090_232;

/// The block test's figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockTest {
    /// Blocks counted.
    pub blocks: usize,
    /// Block side (grid points).
    pub side: usize,
    /// `Q / N`: the mean squared standardised block mean (NaN without blocks).
    pub chi2_per_block: f64,
    /// `χ²(N)` at 1 − [`FALSE_ALARM`], over N (NaN without blocks).
    pub limit_per_block: f64,
}

/// The χ² quantile of `k` degrees of freedom at the normal quantile `z` (Wilson–Hilferty).
pub fn chi2_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The block test of the z map `z` (row-major over `strain`'s grid, NaN where not compared) of
/// a strain map measured like `strain` (module docs).
pub(crate) fn block_test(z: &[f64], strain: &StrainField) -> Result<BlockTest> {
    let g = strain.grid;
    let w = strain.window;
    let (_, ky) = full_window_kernels(&StrainOptions {
        window: w,
        order: strain.order,
        measure: strain.measure,
    })?;
    let step = g.step.max(1) as f64;
    let subset = (strain.vsg_px - ((w - 1) as f64) * step).max(0.0);
    let side = ((strain.vsg_px / step).ceil() as usize).max(1);
    // R on the lags of a block, −(B−1)..=(B−1) each way
    let rho = |d: i64| {
        if subset <= 0.0 {
            f64::from(u8::from(d == 0))
        } else {
            (1.0 - d.unsigned_abs() as f64 * step / subset).max(0.0)
        }
    };
    let c = |dx: i64, dy: i64| {
        let mut s = 0.0;
        for a in 0..w * w {
            for b in 0..w * w {
                let (ax, ay) = ((a % w) as i64, (a / w) as i64);
                let (bx, by) = ((b % w) as i64 + dx, (b / w) as i64 + dy);
                s += ky[a] * ky[b] * rho(ax - bx) * rho(ay - by);
            }
        }
        s
    };
    let span = 2 * side - 1;
    let lag = side as i64 - 1;
    let c0 = c(0, 0);
    let mut r = vec![0.0; span * span];
    for dy in -lag..=lag {
        for dx in -lag..=lag {
            r[(dy + lag) as usize * span + (dx + lag) as usize] = c(dx, dy) / c0;
        }
    }
    let (mut q, mut blocks) = (0.0, 0usize);
    for bj in 0..g.ny.div_ceil(side) {
        for bi in 0..g.nx.div_ceil(side) {
            let mut pts = Vec::new();
            for j in bj * side..((bj + 1) * side).min(g.ny) {
                for i in bi * side..((bi + 1) * side).min(g.nx) {
                    let v = z[j * g.nx + i];
                    if v.is_finite() {
                        pts.push((i as i64, j as i64, v));
                    }
                }
            }
            if pts.is_empty() || 2 * pts.len() < side * side {
                continue;
            }
            let n = pts.len() as f64;
            let mean = pts.iter().map(|p| p.2).sum::<f64>() / n;
            let mut var = 0.0;
            for p in &pts {
                for o in &pts {
                    let (dx, dy) = (p.0 - o.0 + lag, p.1 - o.1 + lag);
                    var += r[dy as usize * span + dx as usize];
                }
            }
            var /= n * n;
            if var > 0.0 {
                q += mean * mean / var;
                blocks += 1;
            }
        }
    }
    let (chi2_per_block, limit_per_block) = if blocks == 0 {
        (f64::NAN, f64::NAN)
    } else {
        let k = blocks as f64;
        (q / k, chi2_quantile(k, Z_FALSE_ALARM) / k)
    };
    Ok(BlockTest {
        blocks,
        side,
        chi2_per_block,
        limit_per_block,
    })
}
