//! The initial guess handed from one front frame to the next (`guess.bin`).
//!
//! Each front frame is correlated with the displacement of the previous successful front frame
//! as its initial guess, scaled by [`guess_ratio`] `(Φ0/Φ0_prev)²` since strain grows with
//! ε_el ∝ Φ0². The guess is read back from that frame's `guess.bin`, so it is the same whether
//! that frame was computed in this run or an earlier one.
//!
//! `guess.bin`: the magic `DCGUESS1`, then x0, y0, step, nx, ny (u64 LE), then u, v (f64 LE)
//! per point in grid order, NaN where the point is not ok. Read back ([`load_guess`]) scaled,
//! with the displacement gradient of each point from differences of its grid neighbours (central
//! where both exist, else one-sided, else 0); points without a displacement are `unreached`.

use crate::field::{Field, Grid, Point, Status, Warp};

/// `guess.bin` of a field: magic, x0, y0, step, nx, ny (u64 LE), then u, v (f64 LE) per point,
/// NaN where invalid. Read back ([`load_guess`]) scaled, with the displacement gradient of each
/// point from differences of its grid neighbours.
pub(super) fn guess_bytes(f: &Field) -> Vec<u8> {
    let g = f.grid;
    let mut b = b"DCGUESS1".to_vec();
    for v in [g.x0, g.y0, g.step, g.nx, g.ny] {
        b.extend((v as u64).to_le_bytes());
    }
    for p in &f.points {
        let (u, v) = if p.is_ok() {
            (p.warp.u, p.warp.v)
        } else {
            (f64::NAN, f64::NAN)
        };
        b.extend(u.to_le_bytes());
        b.extend(v.to_le_bytes());
    }
    b
}

/// The field of a `guess.bin` with its displacements times `scale`; `None` when the bytes are
/// not a guess file.
pub(super) fn load_guess(b: &[u8], scale: f64) -> Option<Field> {
    if b.len() < 48 || &b[..8] != b"DCGUESS1" {
        return None;
    }
    let rd = |k: usize| -> Option<[u8; 8]> { b.get(k..k + 8)?.try_into().ok() };
    let mut h = [0usize; 5];
    for (i, v) in h.iter_mut().enumerate() {
        *v = u64::from_le_bytes(rd(8 + 8 * i)?) as usize;
    }
    let grid = Grid {
        x0: h[0],
        y0: h[1],
        step: h[2],
        nx: h[3],
        ny: h[4],
    };
    if b.len() != 48 + 16 * grid.len() {
        return None;
    }
    let uv: Vec<(f64, f64)> = (0..grid.len())
        .map(|k| {
            let u = f64::from_le_bytes(rd(48 + 16 * k).unwrap_or([0; 8]));
            let v = f64::from_le_bytes(rd(56 + 16 * k).unwrap_or([0; 8]));
            (u * scale, v * scale)
        })
        .collect();
    let (nx, ny, st) = (grid.nx, grid.ny, grid.step as f64);
    // gradient by differences of the neighbours (central where both exist, else one-sided)
    let diff = |k: usize, lo: Option<usize>, hi: Option<usize>, comp: fn(&(f64, f64)) -> f64| {
        let c = comp(&uv[k]);
        let l = lo.map(|i| comp(&uv[i])).filter(|x| x.is_finite());
        let h = hi.map(|i| comp(&uv[i])).filter(|x| x.is_finite());
        match (l, h) {
            (Some(l), Some(h)) => (h - l) / (2.0 * st),
            (Some(l), None) => (c - l) / st,
            (None, Some(h)) => (h - c) / st,
            (None, None) => 0.0,
        }
    };
    let points = (0..grid.len())
        .map(|k| {
            let (u, v) = uv[k];
            if !(u.is_finite() && v.is_finite()) {
                return Point::invalid(Status::Unreached);
            }
            let (i, j) = (k % nx, k / nx);
            let xl = (i > 0).then(|| k - 1);
            let xh = (i + 1 < nx).then(|| k + 1);
            let yl = (j > 0).then(|| k - nx);
            let yh = (j + 1 < ny).then(|| k + nx);
            Point::from_warp(Warp {
                u,
                ux: diff(k, xl, xh, |p| p.0),
                uy: diff(k, yl, yh, |p| p.0),
                v,
                vx: diff(k, xl, xh, |p| p.1),
                vy: diff(k, yl, yh, |p| p.1),
            })
        })
        .collect();
    Some(Field { grid, points })
}

/// The initial guess of the next front frame from `previous` (the last front frame's field)
/// scaled by `scale` ([`guess_ratio`]): what `process` reads back from `guess.bin`, for a
/// program that follows a sequence in memory (the Python package's `Correlator`).
pub fn next_guess(previous: &Field, scale: f64) -> Option<Field> {
    load_guess(&guess_bytes(previous), scale)
}

/// The factor the previous frame's displacement is scaled by as this frame's guess: strains
/// grow with ε_el ∝ Φ0², so `(Φ0 / Φ0_prev)²` when both fields are known and positive, else 1.
pub fn guess_ratio(prev: Option<f64>, this: Option<f64>) -> f64 {
    match (prev, this) {
        (Some(p), Some(t)) if p > 0.0 && t >= 0.0 && p.is_finite() && t.is_finite() => {
            (t / p).powi(2).clamp(0.0, 100.0)
        }
        _ => 1.0,
    }
}
