//! Gaussian blobs ([`Blob`]), where their terms are cut off, and the cell index that sums them
//! fast.
//!
//! A blob's term `a·exp(−|X − b|²/2σ²)` is dropped where it falls below a truncation level.
//! Dropping δS changes the intensity by `|hi − lo|·e^{−S}(1 − e^{−δS}) ≤ δS` and dropping δT
//! changes it by `(1 − I_speckle)·δT ≤ δT` ([`super::speckle`]), so the error per blob is at
//! most its term at the cut-off radius. Blobs with `|a| ≤ 1.5` (the dense mode's amplitudes)
//! keep the historic cut-off `|X − b|² < 32σ²` (term `≤ a·e^{−16} ≤ 1.7e-7` of full scale; kept
//! so existing images stay bit-identical). Larger amplitudes, and every spot, are cut where
//! `a·exp(−r²/2σ²) = 1e-7`: `r² = 2σ² ln(a / 1e-7)` (35.0σ² for a dot, 33.6σ² for a spot of
//! peak 2), at least 32σ².
//!
//! The index sorts the blobs into square cells at least as large as the largest cut-off radius,
//! so the blobs that can reach a point lie in its cell and the eight around it.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Historic cut-off of a blob, in units of its σ²: |X − b|² < CUTOFF_SIGMA2 · σ².
pub(super) const CUTOFF_SIGMA2: f64 = 32.0;
/// Largest |amplitude| that keeps the historic cut-off (the dense mode's random amplitudes).
const HISTORIC_MAX_AMPLITUDE: f64 = 1.5;
/// Truncation level (fraction of full scale) of a blob's term for larger amplitudes and spots.
pub(crate) const TRUNCATION: f64 = 1e-7;

/// Cut-off radius² of a blob of amplitude `a`, in units of its σ² (module docs).
/// `historic`: |a| ≤ 1.5 keeps 32σ²; otherwise `max(32, 2 ln(|a| / 1e-7))`.
pub(crate) fn cutoff_sigma2(amplitude: f64, historic: bool) -> f64 {
    let a = amplitude.abs();
    if historic && a <= HISTORIC_MAX_AMPLITUDE {
        CUTOFF_SIGMA2
    } else {
        (2.0 * (a / TRUNCATION).ln()).max(CUTOFF_SIGMA2)
    }
}

/// One Gaussian blob (a speckle blob, a dot or a spot; a spot's amplitude is its peak P).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blob {
    /// Centre, x (reference px).
    pub x: f64,
    /// Centre, y (reference px).
    pub y: f64,
    /// Standard deviation σ (px).
    pub sigma: f64,
    /// Peak `a` of its term (optical density; a spot's peak P in fractions of full scale).
    pub amplitude: f64,
}

/// Blob data laid out for evaluation: sorted into square cells.
#[derive(Clone, Debug)]
struct Packed {
    x: f64,
    y: f64,
    /// 1 / (2σ²)
    k: f64,
    amp: f64,
    /// cut-off radius²
    r2: f64,
}

/// Blobs sorted into square cells at least as large as the largest cut-off radius.
#[derive(Clone, Debug)]
pub(super) struct BlobIndex {
    origin: [f64; 2],
    cell: f64,
    ncx: usize,
    ncy: usize,
    /// `cell_start[c]..cell_start[c + 1]` indexes `packed` for cell c.
    cell_start: Vec<u32>,
    packed: Vec<Packed>,
}

impl BlobIndex {
    /// `historic`: blobs with |a| ≤ 1.5 keep the 32σ² cut-off ([`cutoff_sigma2`]).
    pub(super) fn new(blobs: &[Blob], historic: bool) -> Self {
        let cut = |b: &Blob| cutoff_sigma2(b.amplitude, historic);
        // max over blobs of √cut·σ (√32·0.5 at least); with cut = 32 for every blob this is
        // exactly √32 · max(0.5, max σ).
        let reach = blobs
            .iter()
            .map(|b| cut(b).sqrt() * b.sigma)
            .fold(CUTOFF_SIGMA2.sqrt() * 0.5, f64::max);
        let cell = reach.max(1.0);
        let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, 1.0f64, 1.0f64);
        if let Some(b) = blobs.first() {
            (x0, y0, x1, y1) = (b.x, b.y, b.x, b.y);
        }
        for b in blobs {
            x0 = x0.min(b.x);
            y0 = y0.min(b.y);
            x1 = x1.max(b.x);
            y1 = y1.max(b.y);
        }
        let ncx = ((x1 - x0) / cell).floor() as usize + 1;
        let ncy = ((y1 - y0) / cell).floor() as usize + 1;
        let cell_of = |b: &Blob| {
            let cx = (((b.x - x0) / cell) as usize).min(ncx - 1);
            let cy = (((b.y - y0) / cell) as usize).min(ncy - 1);
            cy * ncx + cx
        };
        let mut counts = vec![0u32; ncx * ncy + 1];
        for b in blobs {
            counts[cell_of(b) + 1] += 1;
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let cell_start = counts.clone();
        let mut fill = counts;
        let mut packed = vec![
            Packed {
                x: 0.0,
                y: 0.0,
                k: 0.0,
                amp: 0.0,
                r2: 0.0
            };
            blobs.len()
        ];
        for b in blobs {
            let c = cell_of(b);
            packed[fill[c] as usize] = Packed {
                x: b.x,
                y: b.y,
                k: 0.5 / (b.sigma * b.sigma),
                amp: b.amplitude,
                r2: cut(b) * b.sigma * b.sigma,
            };
            fill[c] += 1;
        }
        BlobIndex {
            origin: [x0, y0],
            cell,
            ncx,
            ncy,
            cell_start,
            packed,
        }
    }

    /// `Σ a·exp(−|X − b|²/2σ²)` at (x, y) over the blobs in range (brute force over nearby cells).
    pub(super) fn sum_at(&self, x: f64, y: f64) -> f64 {
        let mut cand = Vec::new();
        self.gather(x, y, 0.0, &mut cand);
        cand.iter()
            .map(|&i| {
                let b = &self.packed[i as usize];
                let r2 = (x - b.x).powi(2) + (y - b.y).powi(2);
                if r2 < b.r2 {
                    b.amp * (-b.k * r2).exp()
                } else {
                    0.0
                }
            })
            .sum()
    }

    /// `Σ a·exp(−|X − b|²/2σ²)` at `pt` over the candidates `cand` (from [`Self::gather`]).
    #[inline]
    pub(super) fn sum_over(&self, cand: &[u32], pt: [f64; 2]) -> f64 {
        let mut s = 0.0;
        for &c in cand {
            let b = &self.packed[c as usize];
            let dx = pt[0] - b.x;
            let dy = pt[1] - b.y;
            let r2 = dx * dx + dy * dy;
            if r2 < b.r2 {
                s += b.amp * (-b.k * r2).exp();
            }
        }
        s
    }

    /// Indices of blobs whose cut-off disk may reach within `radius` of (x, y).
    pub(super) fn gather(&self, x: f64, y: f64, radius: f64, out: &mut Vec<u32>) {
        out.clear();
        let reach = self.cell + radius;
        let fx0 = ((x - reach - self.origin[0]) / self.cell).floor();
        let fx1 = ((x + reach - self.origin[0]) / self.cell).floor();
        let fy0 = ((y - reach - self.origin[1]) / self.cell).floor();
        let fy1 = ((y + reach - self.origin[1]) / self.cell).floor();
        if fx1 < 0.0 || fy1 < 0.0 || fx0 >= self.ncx as f64 || fy0 >= self.ncy as f64 {
            return;
        }
        let cx0 = fx0.max(0.0) as usize;
        let cy0 = fy0.max(0.0) as usize;
        let cx1 = (fx1 as usize).min(self.ncx - 1);
        let cy1 = (fy1 as usize).min(self.ncy - 1);
        for cy in cy0..=cy1 {
            let row = cy * self.ncx;
            let s = self.cell_start[row + cx0] as usize;
            let e = self.cell_start[row + cx1 + 1] as usize;
            for i in s..e {
                let b = &self.packed[i];
                let d = ((x - b.x).powi(2) + (y - b.y).powi(2)).sqrt();
                if d < b.r2.sqrt() + radius {
                    out.push(i as u32);
                }
            }
        }
    }
}

/// An error naming `what` (blob or spot) when a blob has a non-finite position or amplitude,
/// or σ <= 0.
pub(super) fn check_blobs(blobs: &[Blob], what: &str) -> Result<()> {
    if blobs
        .iter()
        .any(|b| !(b.x.is_finite() && b.y.is_finite() && b.sigma > 0.0 && b.amplitude.is_finite()))
    {
        return Err(Error::param(format!(
            "speckle: {what} with non-finite position or sigma <= 0"
        )));
    }
    Ok(())
}
