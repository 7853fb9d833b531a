//! A sequence through the library's `Correlator` against what the command line did before it
//! (issue 35): 200 frames of 1624 x 1224 px (four rendered frames, 0.5 % noise, translated by
//! 0.3–1.2 px, cycled) correlated against one reference, in three child processes of this
//! bench so that the allocator's settings of one do not leak into another:
//!
//! - `mallopt + prepared`: glibc's `M_TOP_PAD` set to 64 MB as the binary did, and
//!   `correlate_prepared` per frame (the deformed frame's buffers allocated afresh each time);
//! - `prepared`: the same without `mallopt` (what a library caller got);
//! - `Correlator`: no `mallopt`, one `Correlator` (the buffers reused frame after frame).
//!
//! Per mode: the median and quartiles of the per-frame wall time over the frames after the
//! first ten, the minor page faults per frame (`/proc/self/stat`), the bytes allocated per frame (after the first ten; a counting allocator around
//! the system one), the largest single allocation of a frame, the live heap after frames
//! 10, 100 and the last, and the resident memory (VmRSS) there. `CORRELATOR_FRAMES` sets the
//! frame count (default 200), `CORRELATOR_SIZE` the size as `WxH`.
//!
//! `cargo bench --bench correlator`

#[path = "common/memory.rs"]
mod memory;
#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::{correlate_prepared, CorrelateOptions, Correlator, PreparedReference};
use dicurve::image::Image;
use dicurve::synth::{add_noise, render, Deformation, SpeckleParams, SpecklePattern};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::Instant;

/// The system allocator, counting live bytes, bytes allocated and the largest allocation.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static ALLOCATED: AtomicUsize = AtomicUsize::new(0);
static LARGEST: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded to `System` unchanged; the counters only observe sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE.fetch_sub(l.size(), Relaxed);
        note(new);
        unsafe { System.realloc(p, l, new) }
    }
}

fn note(size: usize) {
    LIVE.fetch_add(size, Relaxed);
    ALLOCATED.fetch_add(size, Relaxed);
    LARGEST.fetch_max(size, Relaxed);
}

#[global_allocator]
static ALLOC: Counting = Counting;

const MODES: [&str; 3] = ["mallopt + prepared", "prepared", "Correlator"];
const WARM: usize = 10;

fn size() -> (usize, usize) {
    std::env::var("CORRELATOR_SIZE")
        .ok()
        .and_then(|s| {
            let (w, h) = s.split_once('x')?;
            Some((w.parse().ok()?, h.parse().ok()?))
        })
        .unwrap_or((1624, 1224))
}

fn frames() -> usize {
    std::env::var("CORRELATOR_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200)
}

fn main() {
    match std::env::var("CORRELATOR_MODE") {
        Ok(m) => child(m.parse().expect("mode index")),
        Err(_) => parent(),
    }
}

fn parent() {
    let (w, h) = size();
    let n = frames();
    println!("# Correlator: {n} frames of {w} x {h} px, default options");
    println!(
        "| mode | per frame ms (median, q1–q3) | page faults per frame | allocated per frame | largest allocation | live heap at {WARM} / 100 / {n} | VmRSS at {WARM} / 100 / {n} |"
    );
    println!("|---|---|---|---|---|---|---|");
    let exe = std::env::current_exe().expect("bench path");
    for (m, name) in MODES.iter().enumerate() {
        let out = std::process::Command::new(&exe)
            .env("CORRELATOR_MODE", m.to_string())
            .output()
            .expect("run child");
        assert!(
            out.status.success(),
            "mode {name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        print!("{}", String::from_utf8_lossy(&out.stdout));
    }
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_heap_slack() {
    // SAFETY: sets an allocator parameter before any other thread exists (as the binary did).
    unsafe {
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_heap_slack() {}

/// Minor page faults of this process so far (`/proc/self/stat`, field 10); 0 elsewhere.
fn minor_faults() -> u64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = &s[s.rfind(')')? + 2..];
            rest.split_whitespace().nth(7)?.parse().ok()
        })
        .unwrap_or(0)
}

fn mb(b: usize) -> String {
    format!("{:.1} MB", b as f64 / 1e6)
}

fn child(mode: usize) {
    if mode == 0 {
        keep_heap_slack();
    }
    let (w, h) = size();
    let n = frames();
    let params = SpeckleParams::default();
    let pattern = SpecklePattern::random(&params, [-20.0, -20.0, w as f64 + 20.0, h as f64 + 20.0])
        .expect("pattern");
    let frame = |k: usize, shift: f64| -> Image {
        let mut img = render(
            &pattern,
            &Deformation::translation(shift, -0.5 * shift),
            w,
            h,
            1,
        )
        .expect("render");
        add_noise(&mut img, 0.005, 100 + k as u64).expect("noise");
        img
    };
    let reference = frame(0, 0.0);
    let moved: Vec<Image> = (1..=4).map(|k| frame(k, 0.3 * k as f64)).collect();
    let opts = CorrelateOptions::default();
    let prepared = PreparedReference::new(&reference, &opts, None).expect("prepare");
    let correlator = Correlator::from_prepared(prepared.clone());
    let (mut times, mut live, mut rss) = (Vec::new(), Vec::new(), Vec::new());
    let (mut allocated_after_warm, mut largest_after_warm) = (0usize, 0usize);
    let (mut faults0, mut faults) = (0, 0);
    for k in 0..n {
        let img = &moved[k % moved.len()];
        if k == WARM {
            faults0 = minor_faults();
            ALLOCATED.store(0, Relaxed);
            LARGEST.store(0, Relaxed);
        }
        let t0 = Instant::now();
        let c = match mode {
            2 => correlator.correlate(img),
            _ => correlate_prepared(&prepared, img, None),
        }
        .expect("correlate");
        let dt = t0.elapsed().as_secs_f64() * 1e3;
        assert!(c.field.valid_count() > 0, "frame {k}: nothing measured");
        drop(c);
        if k >= WARM {
            times.push(dt);
        }
        if k + 1 == WARM || k + 1 == 100 || k + 1 == n {
            live.push(LIVE.load(Relaxed));
            rss.push(memory::status_kb("VmRSS:").unwrap_or(0));
        }
    }
    if n > WARM {
        allocated_after_warm = ALLOCATED.load(Relaxed) / (n - WARM);
        faults = (minor_faults() - faults0) / (n - WARM) as u64;
        largest_after_warm = LARGEST.load(Relaxed);
    }
    times.sort_by(f64::total_cmp);
    let q = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    println!(
        "| {} | {:.1} ({:.1}–{:.1}) | {faults} | {} | {} | {} | {} |",
        MODES[mode],
        timing::median(&times),
        q(0.25),
        q(0.75),
        mb(allocated_after_warm),
        mb(largest_after_warm),
        live.iter().map(|&b| mb(b)).collect::<Vec<_>>().join(" / "),
        rss.iter()
            .map(|&k| format!("{:.0} MB", k as f64 / 1e3))
            .collect::<Vec<_>>()
            .join(" / "),
    );
}
