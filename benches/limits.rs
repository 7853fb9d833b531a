//! Size and memory limits of the correlation (issue 8): a step-1 dense grid on a full
//! 1624 x 1224 pair (about 1.9 million points), an 8000 x 8000 pair at the default step, and a
//! 500-frame sequence of 400 x 300 frames correlated one by one against the reference through
//! the library, each seeded with the previous field (as `process` does), printing the resident
//! memory at frames 1, 100, 250 and 500.
//!
//! `cargo bench --bench limits` prints one table. Each case runs in its own child process (this
//! binary with `DICURVE_LIMITS_CASE` set), so its peak resident memory (`VmHWM` in
//! /proc/self/status) is its own; "inputs" is the peak after rendering the frames and before
//! correlating, "per point" the rest divided by the number of grid points.
//! `DICURVE_LIMITS_FRAMES` shortens the sequence (default 500).

#[path = "common/memory.rs"]
mod memory;

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::field::Field;
use dicurve::image::Image;
use dicurve::strain::{compute_strain, StrainOptions};
use dicurve::synth::{render, Deformation, SpeckleParams, SpecklePattern};
use memory::status_kb;
use std::process::Command;
use std::time::Instant;

const CASE_VAR: &str = "DICURVE_LIMITS_CASE";

fn peak_mb() -> f64 {
    status_kb("VmHWM:").map_or(f64::NAN, |k| k as f64 / 1024.0)
}

fn rss_mb() -> f64 {
    status_kb("VmRSS:").map_or(f64::NAN, |k| k as f64 / 1024.0)
}

/// The default speckle covering a `w x h` frame and 20 px beyond the largest displacement of
/// `d`, and its undeformed frame rendered with `supersample`² samples per pixel.
fn speckle(w: usize, h: usize, d: &Deformation, supersample: usize) -> (SpecklePattern, Image) {
    let m = d.max_displacement(w as f64, h as f64) + 20.0;
    let p = SpecklePattern::random(
        &SpeckleParams::default(),
        [-m, -m, w as f64 + m, h as f64 + m],
    )
    .expect("pattern");
    let r = render(&p, &Deformation::translation(0.0, 0.0), w, h, supersample).expect("render");
    (p, r)
}

/// Reference and deformed frame of `w x h` px: default speckle, 1 %/0.5 % strain plus a
/// sub-pixel shift, `supersample`² samples per pixel.
fn frames(w: usize, h: usize, supersample: usize) -> (Image, Image, Deformation) {
    let c = [0.5 * w as f64, 0.5 * h as f64];
    let d = Deformation::uniform_strain(0.01, 0.005, [0.37, -0.21], c);
    let (p, r) = speckle(w, h, &d, supersample);
    let def = render(&p, &d, w, h, supersample).expect("render");
    (r, def, d)
}

/// Largest |error| and RMS (px) of the valid points against the truth, and the valid share.
fn accuracy(f: &Field, d: &Deformation) -> (f64, f64, f64) {
    let (mut n, mut sq, mut max) = (0usize, 0.0f64, 0.0f64);
    for (k, p) in f.points.iter().enumerate() {
        if !p.is_ok() {
            continue;
        }
        let (x, y) = f.grid.position_of(k);
        let [u, v] = d.displacement(x as f64, y as f64);
        let (du, dv) = (p.warp.u - u, p.warp.v - v);
        n += 1;
        sq += du * du + dv * dv;
        max = max.max(du.abs()).max(dv.abs());
    }
    (
        n as f64 / f.points.len().max(1) as f64,
        (sq / n.max(1) as f64).sqrt(),
        max,
    )
}

/// One frame pair; prints a `RESULT` line for the parent.
fn pair_case(label: &str, w: usize, h: usize, step: usize, supersample: usize) {
    let t0 = Instant::now();
    let (r, d, truth) = frames(w, h, supersample);
    let render_s = t0.elapsed().as_secs_f64();
    let inputs = peak_mb();
    let opts = CorrelateOptions {
        step,
        ..Default::default()
    };
    let t1 = Instant::now();
    let c = correlate(&r, &d, &opts, None, None).expect("correlate");
    let corr_s = t1.elapsed().as_secs_f64();
    let peak = peak_mb();
    let n = c.field.points.len();
    let (valid, rms, max) = accuracy(&c.field, &truth);
    println!(
        "RESULT\t{label}\t{w} x {h}, step {step}, {supersample}x{supersample} render\t{n}\t{:.1}\t{render_s:.1}\t{corr_s:.1}\t{inputs:.0}\t{peak:.0}\t{:.0}\t{:.2}\t{rms:.5}\t{max:.4}",
        n as f64 / corr_s / 1e3,
        (peak - inputs) * 1024.0 * 1024.0 / n as f64,
        100.0 * valid,
    );
}

/// The sequence: frame i shows u_x = 2 %·i/N, v_y = 1 %·i/N plus a drift, against one reference.
fn sequence_case(frames_n: usize) {
    let (w, h) = (400, 300);
    let c = [0.5 * w as f64, 0.5 * h as f64];
    let last = Deformation::uniform_strain(0.02, 0.01, [3.0, -2.0], c);
    let ss = 2;
    let (p, r) = speckle(w, h, &last, ss);
    let opts = CorrelateOptions::default();
    let sopts = StrainOptions::default();
    let mut prev: Option<Field> = None;
    let t0 = Instant::now();
    let mut worst = (1.0f64, 0.0f64, 0.0f64);
    let checkpoints = [1, 100, 250, 500, frames_n];
    let mut rows = Vec::new();
    for i in 1..=frames_n {
        let s = i as f64 / frames_n as f64;
        let d = Deformation::uniform_strain(0.02 * s, 0.01 * s, [3.0 * s, -2.0 * s], c);
        let def = render(&p, &d, w, h, ss).expect("render");
        let cor = correlate(&r, &def, &opts, None, prev.as_ref()).expect("correlate");
        let strain = compute_strain(&cor.field, &sopts, opts.subset).expect("strain");
        std::hint::black_box(&strain);
        let (valid, rms, max) = accuracy(&cor.field, &d);
        worst = (worst.0.min(valid), worst.1.max(rms), worst.2.max(max));
        prev = Some(cor.field);
        if checkpoints.contains(&i) && !rows.iter().any(|&(j, _, _, _)| j == i) {
            rows.push((i, rss_mb(), peak_mb(), t0.elapsed().as_secs_f64()));
        }
    }
    let total = t0.elapsed().as_secs_f64();
    let rss: Vec<String> = rows
        .iter()
        .map(|(i, rss, peak, t)| format!("{i}:{rss:.1}:{peak:.1}:{t:.1}"))
        .collect();
    println!(
        "SEQUENCE\t{frames_n}\t{total:.1}\t{:.2}\t{:.5}\t{:.4}\t{}",
        100.0 * worst.0,
        worst.1,
        worst.2,
        rss.join(" ")
    );
}

fn child(case: &str) {
    match case {
        "dense" => pair_case("step 1, full frame", 1624, 1224, 1, 4),
        "default" => pair_case("step 7, full frame", 1624, 1224, 7, 4),
        "huge" => pair_case("8000 x 8000", 8000, 8000, 7, 1),
        "sequence" => {
            let n = std::env::var("DICURVE_LIMITS_FRAMES")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(500);
            sequence_case(n)
        }
        other => panic!("unknown case {other}"),
    }
}

fn run_child(case: &str) -> String {
    let exe = std::env::current_exe().expect("current exe");
    let out = Command::new(exe)
        .env(CASE_VAR, case)
        .output()
        .expect("spawn child");
    if !out.status.success() {
        panic!(
            "case {case} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn main() {
    if let Ok(case) = std::env::var(CASE_VAR) {
        child(&case);
        return;
    }
    println!(
        "dicurve limits: machine threads {}, rayon threads {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        rayon::current_num_threads()
    );
    println!(
        "{:<20} {:<34} {:>9} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>8} {:>7} {:>8}",
        "case",
        "frames",
        "points",
        "kpts/s",
        "render s",
        "corr s",
        "inputs MB",
        "peak MB",
        "B/point",
        "valid %",
        "rms px",
        "max px",
    );
    for case in ["default", "dense", "huge"] {
        let out = run_child(case);
        for line in out.lines().filter(|l| l.starts_with("RESULT")) {
            let f: Vec<&str> = line.split('\t').collect();
            println!(
                "{:<20} {:<34} {:>9} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>8} {:>7} {:>8}",
                f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[10], f[11], f[12]
            );
        }
    }
    println!();
    let out = run_child("sequence");
    for line in out.lines().filter(|l| l.starts_with("SEQUENCE")) {
        let f: Vec<&str> = line.split('\t').collect();
        println!(
            "sequence: {} frames of 400 x 300 (2x2 render), each correlated (seeded with the previous field) and its strain computed: {} s; worst frame: valid {} %, rms {} px, max {} px",
            f[1], f[2], f[3], f[4], f[5]
        );
        println!(
            "{:>6} {:>10} {:>10} {:>9}",
            "frame", "VmRSS MB", "VmHWM MB", "elapsed s"
        );
        for row in f[6].split(' ') {
            let r: Vec<&str> = row.split(':').collect();
            println!("{:>6} {:>10} {:>10} {:>9}", r[0], r[1], r[2], r[3]);
        }
    }
}
