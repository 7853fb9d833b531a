//! A long incremental sequence in bounded memory: 200 frames of 400 x 300 px (a rotation ramp of
//! 0.2° per frame to 40°, so the tracked area stays the same; 0.5 % noise; each frame rendered
//! when it is needed and dropped after)
//! through `correlate::tracking::Tracker` in `incremental` mode. Prints the median time per
//! frame (new reference prepared, correlation, composition) against a single pair's
//! `correlate` (reference prepared, correlation) of the same size, the resident memory
//! (`VmRSS`) after frame 20 and after frame 200, and the last frame's error against the truth.
//! Exits non-zero when the memory grew by more than 10 % between frames 20 and 200 or the time
//! per frame is more than 10 % above the pair's (frames 0 and 1: one increment's motion).

#[path = "../tests/common/frames.rs"]
mod frames;
#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::tracking::{AutoLimits, ReferenceMode, Tracker};
use dicurve::correlate::{correlate, CorrelateOptions, Roi};
use dicurve::synth::{add_noise, Deformation};
use frames::{blobs, draw, identity, pattern};
use std::time::Instant;
use timing::median;

/// Resident memory (kB) from /proc/self/status; 0 where there is none.
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn main() {
    let (w, h, n) = (400usize, 300usize, 200usize);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let d = |k: usize| Deformation::rotation(0.2 * k as f64, [0.0, 0.0], c);
    let p = pattern(w, h, &blobs(2.0, 3), 0.0);
    let frame = |k: usize| {
        let mut img = if k == 0 {
            draw(&p, &identity(), w, h)
        } else {
            draw(&p, &d(k), w, h)
        };
        add_noise(&mut img, 0.005, 1000 + k as u64).expect("noise");
        img
    };
    // a square that stays in view through the turn (corner radius 120 px)
    let opts = CorrelateOptions {
        roi: Some(Roi {
            x0: w / 2 - 85,
            y0: h / 2 - 85,
            x1: w / 2 + 85,
            y1: h / 2 + 85,
        }),
        ..CorrelateOptions::DEFAULT
    };
    let first = frame(0);
    // a single pair of the same size and settings, one increment apart
    let second = frame(1);
    let pair: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            correlate(&first, &second, &opts, None, None).expect("pair");
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    drop(second);
    let mut t = Tracker::new(
        &first,
        &opts,
        None,
        ReferenceMode::Incremental,
        AutoLimits::default(),
    )
    .expect("tracker");
    let mut ms = Vec::with_capacity(n);
    let (mut rss20, mut rss100, mut field) = (0, 0, None);
    for k in 1..=n {
        let img = frame(k);
        let t0 = Instant::now();
        let r = t.next(&img).expect("frame");
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        if k == 20 {
            rss20 = rss_kb();
        }
        if k == 100 {
            rss100 = rss_kb();
        }
        if k == n {
            field = Some(r.field);
        }
    }
    let rss200 = rss_kb();
    let field = field.expect("last frame");
    let (mut e2, mut m, mut lost) = (0.0, 0usize, 0usize);
    let g = field.grid;
    for (q, pt) in field.points.iter().enumerate() {
        let (i, j) = (q % g.nx, q / g.nx);
        if i == 0 || j == 0 || i + 1 == g.nx || j + 1 == g.ny {
            continue;
        }
        if !pt.is_ok() {
            lost += 1;
            continue;
        }
        let (x, y) = g.position_of(q);
        let [u, v] = d(n).displacement(x as f64, y as f64);
        e2 += (pt.warp.u - u).powi(2) + (pt.warp.v - v).powi(2);
        m += 1;
    }
    let (per, one) = (median(&ms), median(&pair));
    println!(
        "incremental sequence, {n} frames of {w} x {h} px, {} threads",
        rayon::current_num_threads()
    );
    println!(
        "  time per frame: median {per:.2} ms (single pair {one:.2} ms, ratio {:.3})",
        per / one
    );
    println!(
        "  resident memory: {rss20} kB after frame 20, {rss100} kB after 100, {rss200} kB after {n}"
    );
    println!(
        "  last frame (rotation {:.0}°): {lost} interior points lost, rms error {:.4} px over {m}",
        0.2 * n as f64,
        (e2 / (2 * m.max(1)) as f64).sqrt()
    );
    let mut fail = false;
    if rss200 as f64 > 1.1 * rss20 as f64 {
        eprintln!("FAIL: memory grew from {rss20} to {rss200} kB");
        fail = true;
    }
    if per > 1.1 * one {
        eprintln!("FAIL: {per:.2} ms per frame against {one:.2} ms per pair");
        fail = true;
    }
    if fail {
        std::process::exit(1);
    }
}
