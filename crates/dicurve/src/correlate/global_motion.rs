//! The global motion of a frame pair, for seeding when the local FFT seeds cannot reach it:
//! a similarity `x = s·R(θ)·X + t` (rotation θ, scale s, translation t; X a reference pixel,
//! x its deformed position, image axes: x rightwards, y downwards) found by Fourier–Mellin
//! registration (Reddy & Chatterji 1996).
//!
//! 1. **Windows.** Both frames are binned `f x f` (f the smallest integer that brings the
//!    smaller side to at most [`MAX_WINDOW`] px), and a centred `N x N` window (N the largest
//!    product of 2, 3 and 5 that fits: nearly the whole smaller side, so translations up to
//!    about half of it are found) is cut from each, its mean removed and a Hann taper applied.
//! 2. **Rotation and scale.** If `d(x) = r(M⁻¹(x − t))` with `M = s·R(θ)`, the magnitude
//!    spectra obey `|D|(ρ, φ) = s²·|R|(s·ρ, φ − θ)`: translation drops out, and in log-polar
//!    coordinates `(log ρ, φ)` rotation and scale are a shift by `(−log s, θ)`. The log
//!    magnitudes are sampled on a log-polar grid (φ over [0, π), the spectrum of a real image
//!    being point-symmetric), each radius row has its mean over φ removed (the isotropic
//!    spectrum of a speckle carries no rotation), and the shift is the peak of their phase
//!    correlation (normalised cross-power spectrum), refined by a parabola through the peak.
//!    θ is known modulo π.
//! 3. **Translation.** For each candidate (the best [`CANDIDATES`] log-polar peaks, each at θ
//!    and θ + π), the reference window is resampled through M about its centre and phase
//!    correlated with the deformed window; the candidate with the highest translation peak
//!    gives t.
//! 4. **Full resolution.** The binned similarity is carried to the frames' pixels
//!    (`X_full = f·X_binned + (f − 1)/2`).
//!
//! The estimate serves as a seed only: each tile's seed is then found by a local FFT search
//! around the predicted position with the reference window warped by M
//! ([`super::fftcc::FftCc::estimate_warped`]) and refined by IC-GN, so errors of a few pixels
//! and about a degree are harmless. Whether it is right is judged there, point by point, by the
//! same acceptance as any point.

use crate::field::Warp;
use crate::image::Image;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::Arc;

/// Largest window side (px, after binning).
pub(crate) const MAX_WINDOW: usize = 512;
/// Log-polar peaks tried, each at θ and θ + π.
pub(crate) const CANDIDATES: usize = 3;
/// Angular samples of the log-polar grid over [0, π).
const N_ANGLE: usize = 360;
/// Radial samples of the log-polar grid.
const N_RADIUS: usize = 256;
/// Smallest radius (frequency samples) of the log-polar grid: lower frequencies are too few
/// samples to resolve an angle.
const MIN_RADIUS: f64 = 3.0;
/// Largest scale change searched (either way).
pub(crate) const MAX_SCALE: f64 = 2.0;

/// A similarity map `x = s·R(θ)·X + t` of reference pixels X to deformed positions x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// θ (radians), from the x axis towards the y axis (clockwise on screen, y being down).
    pub angle: f64,
    /// s (deformed length over reference length).
    pub scale: f64,
    /// t along x (px).
    pub tx: f64,
    /// t along y (px).
    pub ty: f64,
}

impl Similarity {
    /// No motion.
    pub const IDENTITY: Similarity = Similarity {
        angle: 0.0,
        scale: 1.0,
        tx: 0.0,
        ty: 0.0,
    };

    /// The linear part `M = s·R(θ)` as `[[m00, m01], [m10, m11]]`.
    pub fn matrix(&self) -> [[f64; 2]; 2] {
        let (s, c) = self.angle.sin_cos();
        [
            [self.scale * c, -self.scale * s],
            [self.scale * s, self.scale * c],
        ]
    }

    /// The deformed position of reference point (x, y).
    pub fn map(&self, x: f64, y: f64) -> (f64, f64) {
        let m = self.matrix();
        (
            m[0][0] * x + m[0][1] * y + self.tx,
            m[1][0] * x + m[1][1] * y + self.ty,
        )
    }

    /// The first-order warp of the map at reference point (x, y): u = x' − x, gradient M − I.
    pub fn warp_at(&self, x: f64, y: f64) -> Warp {
        let m = self.matrix();
        let (px, py) = self.map(x, y);
        Warp {
            u: px - x,
            ux: m[0][0] - 1.0,
            uy: m[0][1],
            v: py - y,
            vx: m[1][0],
            vy: m[1][1] - 1.0,
        }
    }
}

/// The estimate and its translation peak (the phase correlation's height, 0–1: the share of
/// the windows' whitened spectrum that agrees; unrelated frames give about 4/N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlobalMotion {
    /// The similarity found.
    pub motion: Similarity,
    /// Its translation peak.
    pub peak: f64,
}

/// The FFT plans of a square window.
struct Plan {
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
}

impl Plan {
    fn new(n: usize) -> Plan {
        let mut p = FftPlanner::new();
        Plan {
            fwd: p.plan_fft_forward(n),
            inv: p.plan_fft_inverse(n),
        }
    }
}

/// 2-D FFT of a row-major `rows x cols` buffer (forward or inverse, unnormalised).
fn fft2(
    buf: &mut [Complex<f64>],
    cols: usize,
    rows: usize,
    row: &dyn Fft<f64>,
    col: &dyn Fft<f64>,
) {
    for r in buf.chunks_exact_mut(cols) {
        row.process(r);
    }
    let mut t = vec![Complex::default(); rows];
    for c in 0..cols {
        for (r, v) in t.iter_mut().enumerate() {
            *v = buf[r * cols + c];
        }
        col.process(&mut t);
        for (r, v) in t.iter().enumerate() {
            buf[r * cols + c] = *v;
        }
    }
}

/// The frame binned `f x f` (mean of each block; a partial last block is dropped).
fn binned(img: &Image, f: usize) -> (Vec<f64>, usize, usize) {
    let (w, h) = (img.width() / f, img.height() / f);
    let d = img.data();
    let mut out = vec![0.0; w * h];
    for (j, row) in out.chunks_exact_mut(w).enumerate() {
        for dy in 0..f {
            let src = &d[(j * f + dy) * img.width()..];
            for (i, o) in row.iter_mut().enumerate() {
                *o += src[i * f..i * f + f]
                    .iter()
                    .map(|&v| f64::from(v))
                    .sum::<f64>();
            }
        }
    }
    let k = 1.0 / (f * f) as f64;
    out.iter_mut().for_each(|v| *v *= k);
    (out, w, h)
}

/// The Hann taper of length n.
fn hann(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * (i as f64 + 0.5) / n as f64).cos())
        .collect()
}

/// Bilinear sample of a `w x h` image at (x, y); None outside.
fn bilinear(d: &[f64], w: usize, h: usize, x: f64, y: f64) -> Option<f64> {
    if !(x >= 0.0 && y >= 0.0 && x <= (w - 1) as f64 && y <= (h - 1) as f64) {
        return None;
    }
    let (i, j) = ((x as usize).min(w - 2), (y as usize).min(h - 2));
    let (a, b) = (x - i as f64, y - j as f64);
    let p = |i: usize, j: usize| d[j * w + i];
    Some(
        (1.0 - b) * ((1.0 - a) * p(i, j) + a * p(i + 1, j))
            + b * ((1.0 - a) * p(i, j + 1) + a * p(i + 1, j + 1)),
    )
}

/// The tapered, zero-mean window of side n whose sample (i, j) is `sample(i, j)` (None: the
/// window's mean).
fn window(
    n: usize,
    taper: &[f64],
    sample: impl Fn(usize, usize) -> Option<f64>,
) -> Vec<Complex<f64>> {
    let raw: Vec<Option<f64>> = (0..n * n).map(|k| sample(k % n, k / n)).collect();
    let (sum, count) = raw
        .iter()
        .flatten()
        .fold((0.0, 0usize), |(s, c), v| (s + v, c + 1));
    let mean = if count > 0 { sum / count as f64 } else { 0.0 };
    raw.iter()
        .enumerate()
        .map(|(k, v)| {
            Complex::new(
                (v.unwrap_or(mean) - mean) * taper[k % n] * taper[k / n],
                0.0,
            )
        })
        .collect()
}

/// The phase correlation surface of `a` and `b` (spectra, `rows x cols`): the inverse FFT of
/// `conj(A)·B / |conj(A)·B|`, real part, normalised so a perfect match peaks at 1. Its peak at
/// shift τ means `b(x) ≈ a(x − τ)`.
fn phase_correlation(
    a: &[Complex<f64>],
    b: &[Complex<f64>],
    cols: usize,
    rows: usize,
    inv_row: &dyn Fft<f64>,
    inv_col: &dyn Fft<f64>,
) -> Vec<f64> {
    let mut c: Vec<Complex<f64>> = a
        .iter()
        .zip(b)
        .map(|(x, y)| {
            let p = x.conj() * y;
            let m = p.norm();
            if m > 1e-300 {
                p / m
            } else {
                Complex::default()
            }
        })
        .collect();
    fft2(&mut c, cols, rows, inv_row, inv_col);
    let k = 1.0 / (rows * cols) as f64;
    c.iter().map(|v| v.re * k).collect()
}

/// Signed shift of index i on a periodic axis of length n.
fn signed(i: usize, n: usize) -> f64 {
    if i > n / 2 {
        i as f64 - n as f64
    } else {
        i as f64
    }
}

/// Sub-sample offset of a peak from its two neighbours (parabola through three samples).
fn parabola(l: f64, c: f64, r: f64) -> f64 {
    let d = l - 2.0 * c + r;
    if d < 0.0 {
        (0.5 * (l - r) / d).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// The `count` highest local maxima of a periodic `rows x cols` surface among the indices
/// `allowed` accepts, highest first: (row, col, value).
fn peaks(
    s: &[f64],
    cols: usize,
    rows: usize,
    count: usize,
    allowed: impl Fn(usize, usize) -> bool,
) -> Vec<(usize, usize, f64)> {
    let at = |r: i64, c: i64| {
        s[(r.rem_euclid(rows as i64) as usize) * cols + c.rem_euclid(cols as i64) as usize]
    };
    let mut out: Vec<(usize, usize, f64)> = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            if !allowed(r, c) {
                continue;
            }
            let v = s[r * cols + c];
            let (ri, ci) = (r as i64, c as i64);
            let local = (-1..=1)
                .flat_map(|dr| (-1..=1).map(move |dc| (dr, dc)))
                .filter(|&d| d != (0, 0))
                .all(|(dr, dc)| at(ri + dr, ci + dc) <= v);
            if local {
                out.push((r, c, v));
            }
        }
    }
    out.sort_by(|a, b| b.2.total_cmp(&a.2).then((a.0, a.1).cmp(&(b.0, b.1))));
    out.truncate(count);
    out
}

/// The log-polar resampling of a spectrum's log magnitude (`n x n`, unshifted), each radius
/// row's mean over φ removed: rows φ (N_ANGLE over [0, π)), columns log ρ (N_RADIUS from
/// MIN_RADIUS to n/2). Returns it and the log-radius step.
fn log_polar(spec: &[Complex<f64>], n: usize) -> (Vec<f64>, f64) {
    let mag: Vec<f64> = spec.iter().map(|v| (1.0 + v.norm()).ln()).collect();
    let lmin = MIN_RADIUS.ln();
    let lmax = (n as f64 / 2.0 - 1.0).ln();
    let dl = (lmax - lmin) / (N_RADIUS - 1) as f64;
    let at = |x: i64, y: i64| {
        mag[(y.rem_euclid(n as i64) as usize) * n + x.rem_euclid(n as i64) as usize]
    };
    let mut out = vec![0.0; N_ANGLE * N_RADIUS];
    for a in 0..N_ANGLE {
        let phi = PI * a as f64 / N_ANGLE as f64;
        let (s, c) = phi.sin_cos();
        for r in 0..N_RADIUS {
            let rho = (lmin + dl * r as f64).exp();
            let (x, y) = (rho * c, rho * s);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let (i, j) = (x0 as i64, y0 as i64);
            out[a * N_RADIUS + r] = (1.0 - fy) * ((1.0 - fx) * at(i, j) + fx * at(i + 1, j))
                + fy * ((1.0 - fx) * at(i, j + 1) + fx * at(i + 1, j + 1));
        }
    }
    for r in 0..N_RADIUS {
        let mean = (0..N_ANGLE).map(|a| out[a * N_RADIUS + r]).sum::<f64>() / N_ANGLE as f64;
        for a in 0..N_ANGLE {
            out[a * N_RADIUS + r] -= mean;
        }
    }
    // taper along log ρ (the axis is not periodic)
    let t = hann(N_RADIUS);
    for a in 0..N_ANGLE {
        for r in 0..N_RADIUS {
            out[a * N_RADIUS + r] *= t[r];
        }
    }
    (out, dl)
}

/// The global similarity of `deformed` against `reference` (same size); None when a frame is
/// smaller than 32 px or flat.
pub fn estimate(reference: &Image, deformed: &Image) -> Option<GlobalMotion> {
    let side = reference.width().min(reference.height());
    if side < 32 || deformed.width() != reference.width() || deformed.height() != reference.height()
    {
        return None;
    }
    let f = side.div_ceil(MAX_WINDOW).max(1);
    let (r, w, h) = binned(reference, f);
    let (d, _, _) = binned(deformed, f);
    let n = smooth_at_most(w.min(h));
    let plan = Plan::new(n);
    let taper = hann(n);
    // window centres (binned px)
    let (ox, oy) = (w / 2 - n / 2, h / 2 - n / 2);
    let centre = ((ox + n / 2) as f64, (oy + n / 2) as f64);
    let cut = |img: &[f64]| window(n, &taper, |i, j| Some(img[(oy + j) * w + ox + i]));
    let mut ra = cut(&r);
    let mut da = cut(&d);
    if ra.iter().all(|v| v.re == 0.0) || da.iter().all(|v| v.re == 0.0) {
        return None;
    }
    fft2(&mut ra, n, n, &*plan.fwd, &*plan.fwd);
    fft2(&mut da, n, n, &*plan.fwd, &*plan.fwd);
    // rotation and scale
    let (lr, dl) = log_polar(&ra, n);
    let (ld, _) = log_polar(&da, n);
    let mut p = FftPlanner::new();
    let (fr, ir) = (p.plan_fft_forward(N_RADIUS), p.plan_fft_inverse(N_RADIUS));
    let (fa, ia) = (p.plan_fft_forward(N_ANGLE), p.plan_fft_inverse(N_ANGLE));
    let spectrum = |v: &[f64]| {
        let mut c: Vec<Complex<f64>> = v.iter().map(|&x| Complex::new(x, 0.0)).collect();
        fft2(&mut c, N_RADIUS, N_ANGLE, &*fr, &*fa);
        c
    };
    let surf = phase_correlation(
        &spectrum(&lr),
        &spectrum(&ld),
        N_RADIUS,
        N_ANGLE,
        &*ir,
        &*ia,
    );
    let max_shift = MAX_SCALE.ln() / dl;
    let lp_peaks = peaks(&surf, N_RADIUS, N_ANGLE, CANDIDATES, |_, c| {
        signed(c, N_RADIUS).abs() <= max_shift
    });
    let at = |r: i64, c: i64| {
        surf[(r.rem_euclid(N_ANGLE as i64) as usize) * N_RADIUS
            + c.rem_euclid(N_RADIUS as i64) as usize]
    };
    let mut best: Option<GlobalMotion> = None;
    for &(ra_i, rc, v) in &lp_peaks {
        let (ri, ci) = (ra_i as i64, rc as i64);
        let da_ = parabola(at(ri - 1, ci), v, at(ri + 1, ci));
        let dc = parabola(at(ri, ci - 1), v, at(ri, ci + 1));
        let theta = PI * (signed(ra_i, N_ANGLE) + da_) / N_ANGLE as f64;
        let scale = (-(signed(rc, N_RADIUS) + dc) * dl).exp();
        for theta in [theta, theta + PI] {
            let m = Similarity {
                angle: theta,
                scale,
                tx: 0.0,
                ty: 0.0,
            };
            let inv = invert(m.matrix());
            // the reference window as the deformed frame would show it: sample (i, j) at
            // centre + M⁻¹((i, j) − centre)
            let hn = (n / 2) as f64;
            let mut warped = window(n, &taper, |i, j| {
                let (x, y) = (i as f64 - hn, j as f64 - hn);
                let sx = centre.0 + inv[0][0] * x + inv[0][1] * y;
                let sy = centre.1 + inv[1][0] * x + inv[1][1] * y;
                bilinear(&r, w, h, sx, sy)
            });
            fft2(&mut warped, n, n, &*plan.fwd, &*plan.fwd);
            let s = phase_correlation(&warped, &da, n, n, &*plan.inv, &*plan.inv);
            let Some(&(ty, tx, pv)) = peaks(&s, n, n, 1, |_, _| true).first() else {
                continue;
            };
            let at2 = |r: i64, c: i64| {
                s[(r.rem_euclid(n as i64) as usize) * n + c.rem_euclid(n as i64) as usize]
            };
            let (yi, xi) = (ty as i64, tx as i64);
            let fx = parabola(at2(yi, xi - 1), pv, at2(yi, xi + 1));
            let fy = parabola(at2(yi - 1, xi), pv, at2(yi + 1, xi));
            let tau = (signed(tx, n) + fx, signed(ty, n) + fy);
            if best.is_some_and(|b| b.peak >= pv) {
                continue;
            }
            // binned: x = centre + τ + M (X − centre)
            let mm = m.matrix();
            let tb = (
                centre.0 + tau.0 - (mm[0][0] * centre.0 + mm[0][1] * centre.1),
                centre.1 + tau.1 - (mm[1][0] * centre.0 + mm[1][1] * centre.1),
            );
            // full resolution: X_f = f·X_b + c0 with c0 = (f − 1)/2
            let (ff, c0) = (f as f64, (f as f64 - 1.0) / 2.0);
            let motion = Similarity {
                angle: wrap_angle(theta),
                scale,
                tx: ff * tb.0 + c0 * (1.0 - mm[0][0] - mm[0][1]),
                ty: ff * tb.1 + c0 * (1.0 - mm[1][0] - mm[1][1]),
            };
            best = Some(GlobalMotion { motion, peak: pv });
        }
    }
    best
}

/// The largest even number at most `n` whose only prime factors are 2, 3 and 5 (a fast FFT
/// length).
fn smooth_at_most(n: usize) -> usize {
    let smooth = |mut k: usize| {
        for p in [2, 3, 5] {
            while k.is_multiple_of(p) {
                k /= p;
            }
        }
        k == 1
    };
    (2..=n.max(2))
        .rev()
        .find(|&k| k.is_multiple_of(2) && smooth(k))
        .unwrap_or(2)
}

/// The inverse of a 2 x 2 matrix (identity when singular).
pub(super) fn invert(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if det.abs() < 1e-300 {
        return [[1.0, 0.0], [0.0, 1.0]];
    }
    [
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ]
}

/// θ in (−π, π].
fn wrap_angle(t: f64) -> f64 {
    let mut t = t % (2.0 * PI);
    if t > PI {
        t -= 2.0 * PI;
    } else if t <= -PI {
        t += 2.0 * PI;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{render, Deformation, SpeckleParams, SpecklePattern};

    fn pair(w: usize, h: usize, sim: Similarity, params: &SpeckleParams) -> (Image, Image) {
        let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
        let m = sim.matrix();
        // u = t + A (X − c) about the frame centre, with the similarity's own translation
        let (px, py) = sim.map(c[0], c[1]);
        let d = Deformation::Affine {
            u0: px - c[0],
            v0: py - c[1],
            ux: m[0][0] - 1.0,
            uy: m[0][1],
            vx: m[1][0],
            vy: m[1][1] - 1.0,
            cx: c[0],
            cy: c[1],
        };
        let reach = d.max_displacement(w as f64, h as f64) / sim.scale.min(1.0) + 20.0;
        let m = reach + 8.0 * params.sigma + 4.0;
        let p = SpecklePattern::random(params, [-m, -m, w as f64 + m, h as f64 + m]).unwrap();
        (
            render(&p, &Deformation::translation(0.0, 0.0), w, h, 2).unwrap(),
            render(&p, &d, w, h, 2).unwrap(),
        )
    }

    #[test]
    fn finds_rotation_scale_translation() {
        let (w, h) = (400, 300);
        let params = SpeckleParams::default();
        for (deg, s, t) in [
            (0.0, 1.0, (40.0, -40.0)),
            (30.0, 1.0, (5.0, 3.0)),
            (90.0, 1.0, (0.0, 0.0)),
            (180.0, 1.0, (10.0, -7.0)),
            (-135.0, 1.2, (20.0, 10.0)),
            (45.0, 0.8, (-30.0, 15.0)),
        ] {
            // rotation about the frame centre, then t
            let th = f64::to_radians(deg);
            let c = (0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0));
            let mut sim = Similarity {
                angle: th,
                scale: s,
                tx: 0.0,
                ty: 0.0,
            };
            let (mx, my) = sim.map(c.0, c.1);
            sim.tx = c.0 - mx + t.0;
            sim.ty = c.1 - my + t.1;
            let (r, d) = pair(w, h, sim, &params);
            let g = estimate(&r, &d).unwrap();
            let e = g.motion;
            let (ex, ey) = e.map(c.0, c.1);
            let (tx, ty) = sim.map(c.0, c.1);
            println!(
                "{deg}° x{s} {t:?}: θ {:.2}° s {:.4} centre off ({:.2}, {:.2}) peak {:.3}",
                e.angle.to_degrees(),
                e.scale,
                ex - tx,
                ey - ty,
                g.peak
            );
            let dth = wrap_angle(e.angle - th).to_degrees();
            assert!(dth.abs() < 1.0, "{deg}°: θ off by {dth}°");
            assert!(
                (e.scale / s - 1.0).abs() < 0.02,
                "{deg}°: scale {}",
                e.scale
            );
            assert!((ex - tx).hypot(ey - ty) < 3.0, "{deg}°: centre off");
        }
    }
}
