//! Issue 34's sequence targets, measured: 12-frame analytic sequences at 0.5 % noise (each
//! frame rendered from the continuous speckle function with its own noise) on dense speckle
//! (blobs σ 2 px) and on sparse dots (40 % cover, σ 2 px, contrast 0.25–0.5), through
//! `correlate::tracking::Tracker` in the `fixed`, `incremental` and `auto` reference modes,
//! default settings:
//!
//! - a uniaxial stretch to λ = 1.6 (5 % a frame),
//! - a rotation to 90° (7.5° a frame),
//! - a stretch to 40 % along y with a rotation to 45° and a drift of 100 px along the diagonal.
//!
//! Per frame, over the interior points of the original grid inside the ROI (whose material
//! stays in view): the per-component RMS displacement error against the exact field, the RMS
//! of error/σ for u and v, and for E_yy (5 x 5 window, Green–Lagrange in reference
//! coordinates) the RMS error over the points whose whole window is ok and the RMS of error/σ
//! over every point with strain. Prints one row per sequence, pattern and mode: the first and
//! last frame's errors and their ratios (target ≤ 2 in `incremental` and `auto`), the range of
//! RMS z over the frames (target 0.85–1.15), and the points lost at the last frame. Exits 0;
//! the verdict is printed per row.

#[path = "../tests/common/frames.rs"]
mod frames;

use dicurve::correlate::tracking::{AutoLimits, ReferenceMode, Tracker};
use dicurve::correlate::{CorrelateOptions, Roi};
use dicurve::field::Field;
use dicurve::strain::{compute_strain, StrainOptions, StrainStatus};
use dicurve::synth::{add_noise, Deformation, SpeckleParams};
use frames::{blobs, draw, identity, pattern, sparse_dots};

const FRAMES: usize = 12;
const NOISE: f64 = 0.005;

struct Sequence {
    name: &'static str,
    w: usize,
    h: usize,
    roi: Roi,
    /// The deformation of frame k (k = 0: none).
    at: Box<dyn Fn(usize) -> Deformation>,
    /// `F − I` of frame k (a uniform gradient).
    gradient: Box<dyn Fn(usize) -> [[f64; 2]; 2]>,
}

fn stretch() -> Sequence {
    let (w, h) = (240, 480);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let half = ((0.5 * h as f64 - 20.0) / 1.6) as usize;
    Sequence {
        name: "stretch to λ 1.6",
        w,
        h,
        roi: Roi {
            x0: 20,
            y0: h / 2 - half,
            x1: w - 20,
            y1: h / 2 + half,
        },
        at: Box::new(move |k| Deformation::uniform_strain(0.0, 0.05 * k as f64, [0.0, 0.0], c)),
        gradient: Box::new(|k| [[0.0, 0.0], [0.0, 0.05 * k as f64]]),
    }
}

fn rotation() -> Sequence {
    let (w, h) = (400, 400);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let turn = |k: usize| {
        let (s, co) = (7.5 * k as f64).to_radians().sin_cos();
        [[co - 1.0, -s], [s, co - 1.0]]
    };
    Sequence {
        name: "rotation to 90°",
        w,
        h,
        roi: Roi {
            x0: 95,
            y0: 95,
            x1: 305,
            y1: 305,
        },
        at: Box::new(move |k| Deformation::rotation(7.5 * k as f64, [0.0, 0.0], c)),
        gradient: Box::new(turn),
    }
}

/// `F − I = R(45° t) diag(1, 1 + 0.4 t) − I`, t = k/12.
fn combined_gradient(k: usize) -> [[f64; 2]; 2] {
    let t = k as f64 / FRAMES as f64;
    let (s, c) = (45.0 * t).to_radians().sin_cos();
    let l = 1.0 + 0.4 * t;
    [[c - 1.0, -s * l], [s, c * l - 1.0]]
}

fn combined() -> Sequence {
    let (w, h) = (480, 480);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let drift = 100.0 / 2f64.sqrt();
    Sequence {
        name: "40 % + 45° + 100 px",
        w,
        h,
        roi: Roi {
            x0: 150,
            y0: 150,
            x1: 290,
            y1: 290,
        },
        at: Box::new(move |k| {
            let t = k as f64 / FRAMES as f64;
            Deformation::affine([drift * t, drift * t], combined_gradient(k), c)
        }),
        gradient: Box::new(combined_gradient),
    }
}

/// One frame's figures: RMS displacement error (px, per component), RMS z of u and v, E_yy
/// RMS error over full windows, E_yy RMS z, points lost.
#[derive(Clone, Copy)]
struct FrameFigures {
    rms: f64,
    z_u: f64,
    z_v: f64,
    eyy: f64,
    z_eyy: f64,
    lost: usize,
}

fn figures(seq: &Sequence, k: usize, field: &Field, subset: usize) -> FrameFigures {
    let g = field.grid;
    let d = (seq.at)(k);
    let (mut e2, mut zu, mut zv, mut n, mut lost) = (0.0, 0.0, 0.0, 0usize, 0usize);
    for (q, p) in field.points.iter().enumerate() {
        let (i, j) = (q % g.nx, q / g.nx);
        if i == 0 || j == 0 || i + 1 == g.nx || j + 1 == g.ny {
            continue;
        }
        if !p.is_ok() {
            lost += 1;
            continue;
        }
        let (x, y) = g.position_of(q);
        let [u, v] = d.displacement(x as f64, y as f64);
        let (du, dv) = (p.warp.u - u, p.warp.v - v);
        e2 += du * du + dv * dv;
        zu += (du / p.sigma_u).powi(2);
        zv += (dv / p.sigma_v).powi(2);
        n += 1;
    }
    let m = n.max(1) as f64;
    let a = (seq.gradient)(k);
    let f = [[1.0 + a[0][0], a[0][1]], [a[1][0], 1.0 + a[1][1]]];
    let eyy = 0.5 * (f[0][1] * f[0][1] + f[1][1] * f[1][1] - 1.0);
    let s = compute_strain(field, &StrainOptions::DEFAULT, subset).expect("strain");
    let h = s.window / 2;
    let (mut s2, mut ns, mut z2, mut nz) = (0.0, 0usize, 0.0, 0usize);
    for q in 0..g.len() {
        if s.status[q] != StrainStatus::Ok {
            continue;
        }
        let err = s.values[q].eyy - eyy;
        z2 += (err / s.sigma[q].eyy).powi(2);
        nz += 1;
        let (i, j) = (q % g.nx, q / g.nx);
        let full = i >= h
            && j >= h
            && i + h < g.nx
            && j + h < g.ny
            && (j - h..=j + h).all(|b| (i - h..=i + h).all(|a| field.points[b * g.nx + a].is_ok()));
        if full {
            s2 += err * err;
            ns += 1;
        }
    }
    FrameFigures {
        rms: (e2 / (2.0 * m)).sqrt(),
        z_u: (zu / m).sqrt(),
        z_v: (zv / m).sqrt(),
        eyy: (s2 / ns.max(1) as f64).sqrt(),
        z_eyy: (z2 / nz.max(1) as f64).sqrt(),
        lost,
    }
}

fn main() {
    let patterns: [(&str, SpeckleParams); 2] =
        [("dense", blobs(2.0, 17)), ("dots", sparse_dots(7))];
    println!(
        "| sequence | pattern | mode | RMS error first → last (px) | ratio | E_yy error first → last | ratio | RMS z u / v / E_yy over the frames | lost at the end | ≤ 2x |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for seq in [stretch(), rotation(), combined()] {
        for (pname, params) in &patterns {
            let reach = (0..=FRAMES)
                .map(|k| (seq.at)(k).max_displacement(seq.w as f64, seq.h as f64))
                .fold(0.0, f64::max);
            let p = pattern(seq.w, seq.h, params, reach);
            let frames: Vec<_> = (0..=FRAMES)
                .map(|k| {
                    let d = if k == 0 { identity() } else { (seq.at)(k) };
                    let mut img = draw(&p, &d, seq.w, seq.h);
                    add_noise(&mut img, NOISE, 100 + k as u64).expect("noise");
                    img
                })
                .collect();
            let opts = CorrelateOptions {
                roi: Some(seq.roi),
                ..CorrelateOptions::DEFAULT
            };
            for mode in [
                ReferenceMode::Fixed,
                ReferenceMode::Incremental,
                ReferenceMode::Auto,
            ] {
                let mut t = Tracker::new(&frames[0], &opts, None, mode, AutoLimits::default())
                    .expect("tracker");
                let mut all = Vec::new();
                let mut last_ref = 0;
                for (k, f) in frames.iter().enumerate().skip(1) {
                    match t.next(f) {
                        Ok(r) => {
                            last_ref = r.reference_index;
                            all.push(figures(&seq, k, &r.field, opts.subset));
                        }
                        Err(e) => {
                            println!("{} {pname} {mode:?}: frame {k}: {e}", seq.name);
                            break;
                        }
                    }
                }
                let (Some(first), Some(last)) = (all.first(), all.last()) else {
                    continue;
                };
                let range = |f: fn(&FrameFigures) -> f64| {
                    let (lo, hi) = all
                        .iter()
                        .map(f)
                        .fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
                    format!("{lo:.2}–{hi:.2}")
                };
                let (r1, r2) = (last.rms / first.rms, last.eyy / first.eyy);
                println!(
                    "| {} | {pname} | {mode:?} (last reference {last_ref}) | {:.4} → {:.4} | {r1:.2} | {:.2e} → {:.2e} | {r2:.2} | {} / {} / {} | {} | {} |",
                    seq.name,
                    first.rms,
                    last.rms,
                    first.eyy,
                    last.eyy,
                    range(|f| f.z_u),
                    range(|f| f.z_v),
                    range(|f| f.z_eyy),
                    last.lost,
                    if r1 <= 2.0 && r2 <= 2.0 { "met" } else { "not met" },
                );
            }
        }
    }
}
