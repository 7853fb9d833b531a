//! A long incremental sequence in bounded memory: 200 frames of 400 x 300 px (a rotation ramp of
//! 0.2° per frame to 40°, so the tracked area stays the same; 0.5 % noise; each frame rendered
//! when it is needed and dropped after)
//! through `correlate::tracking::Tracker` in `incremental` mode. Prints the median time per
//! frame (new reference prepared, correlation, composition, re-finding) against a single
//! pair's `correlate` (reference prepared, correlation) of the same size: the frame before and
//! this one, timed beside every frame of the sequence (before it on even frames, after it on odd
//! ones, so that the shared machine's load and the caches treat both alike), the resident
//! memory
//! (`VmRSS`) and the heap in use (counted by a wrapping allocator) after frames 20, 100 and
//! 200 (and after which frames it grew at all), and the last frame's error against the truth.
//! Exits non-zero when the heap in use after any frame from 100 to 200 is more than 1 % above
//! its size after frame 100 (the resident size is printed only: it also holds what the
//! allocator keeps for later) or the median time per frame is more than 10 % above the
//! pair's.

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

/// The heap in use, counted at every allocation and release (exact, unlike the resident size,
/// which also holds what the allocator keeps for later).
struct Counting;

static LIVE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

// SAFETY: every call is passed on to the system allocator unchanged; only a counter is kept.
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        let p = unsafe { std::alloc::System.alloc(l) };
        if !p.is_null() {
            LIVE.fetch_add(l.size(), std::sync::atomic::Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), std::sync::atomic::Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: std::alloc::Layout, new: usize) -> *mut u8 {
        let q = unsafe { std::alloc::System.realloc(p, l, new) };
        if !q.is_null() {
            LIVE.fetch_add(new, std::sync::atomic::Ordering::Relaxed);
            LIVE.fetch_sub(l.size(), std::sync::atomic::Ordering::Relaxed);
        }
        q
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The heap in use (kB).
fn live_kb() -> u64 {
    (LIVE.load(std::sync::atomic::Ordering::Relaxed) / 1024) as u64
}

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
    // TRACKING_FRAMES shortens the run (at least 100 frames for the memory check), e.g. under
    // an instruction counter
    let n = std::env::var("TRACKING_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200usize)
        .max(100);
    let (w, h) = (400usize, 300usize);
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
    // a single pair of the same size and settings: the frame before and this one (one
    // increment apart), timed beside every frame of the sequence, before it on even frames and
    // after it on odd ones, so that the shared machine's load and the caches treat both alike
    let time_pair = |a: &dicurve::image::Image, b: &dicurve::image::Image| {
        let t = Instant::now();
        correlate(a, b, &opts, None, None).expect("pair");
        t.elapsed().as_secs_f64() * 1e3
    };
    let mut pair: Vec<f64> = Vec::with_capacity(n);
    let mut prev = first.clone();
    let mut t = Tracker::new(
        &first,
        &opts,
        None,
        ReferenceMode::Incremental,
        AutoLimits::default(),
    )
    .expect("tracker");
    let mut ms = Vec::with_capacity(n);
    let mut live = Vec::with_capacity(n);
    let (mut rss20, mut rss100, mut field) = (0, 0, None);
    for k in 1..=n {
        let img = frame(k);
        if k % 2 == 0 {
            pair.push(time_pair(&prev, &img));
        }
        let t0 = Instant::now();
        let r = t.next(&img).expect("frame");
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        live.push(live_kb());
        if k % 2 == 1 {
            pair.push(time_pair(&prev, &img));
        }
        prev = img;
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
    // the frames after which the heap in use was larger than after the frame before
    let grew: Vec<usize> = (1..n)
        .filter(|&k| live[k] > live[k - 1])
        .map(|k| k + 1)
        .collect();
    let peak = live[99..].iter().copied().max().unwrap_or(0);
    println!(
        "  heap in use: {} kB after frame 20, {} kB after 100, {} kB after {n}, at most {peak} kB from frame 100 on; larger than after the frame before after frames {grew:?}",
        live[19], live[99], live[n - 1]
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
    if peak as f64 > 1.01 * live[99] as f64 {
        eprintln!(
            "FAIL: the heap grew from {} kB after frame 100 to {peak} kB",
            live[99]
        );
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
