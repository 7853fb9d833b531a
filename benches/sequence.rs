//! A 20-frame sequence through `process`: the per-frame correlation time (the reference is
//! prepared once per capture, `correlate::PreparedReference`) against a single pair's.
//!
//! `cargo bench --bench sequence` synthesises a 1624 x 1224 capture with a reference and 20
//! front frames (a voltage ramp, 2 x 2 supersampled, not timed) and no side frames, runs
//! `process` on it, and prints, from every front frame's `timings.json`, the median
//! correlation time and the median whole-frame time (decode, correlation, strain, exports),
//! beside the median of 5 single-pair `correlate` calls on the same reference and last frame.

#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::demo::{synthesise, DemoOptions};
use dicurve::process::capture::resolve;
use dicurve::process::{process, ProcessOptions};
use std::time::Instant;
use timing::median;

fn main() {
    let dir = std::env::temp_dir().join(format!("dicurve-seq-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut o = DemoOptions::full();
    o.front_kv = std::iter::once(0.0)
        .chain((1..=20).map(|k| 2.24 * k as f64 / 20.0))
        .collect();
    o.side_kv = Vec::new();
    o.supersample = 2;
    let t = Instant::now();
    synthesise(&dir, &o).expect("synthesis");
    println!(
        "synthesis of a {} x {} capture, {} front frames: {:.1} s (not counted)",
        o.width,
        o.height,
        o.front_kv.len(),
        t.elapsed().as_secs_f64()
    );
    let capture = resolve(&dir).expect("capture");
    let out = dir.join("out");
    let popts = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    let t = Instant::now();
    process(&capture, &popts, &mut |_| {}).expect("process");
    let process_s = t.elapsed().as_secs_f64();
    // every front frame's timings.json
    let mut corr = Vec::new();
    let mut whole = Vec::new();
    let mut stack = vec![out.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().is_some_and(|n| n == "timings.json") {
                let v: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(&p).expect("read")).expect("json");
                if let Some(c) = v["correlation"]["total_s"].as_f64() {
                    corr.push(c);
                    whole.push(v["total_s"].as_f64().unwrap_or(f64::NAN));
                }
            }
        }
    }
    corr.sort_by(f64::total_cmp);
    whole.sort_by(f64::total_cmp);
    assert_eq!(corr.len(), 20, "front frames with timings");
    // the single pair: the reference and the last frame, decoded as process decodes them
    let frame = |i: usize| {
        let f = &capture.frames[i];
        let bytes = std::fs::read(dir.join(&f.file)).expect("frame");
        dicurve::image::decode(&f.file, &bytes, f.depth())
            .expect("decode")
            .image
    };
    let r = frame(capture.reference.expect("reference"));
    let last = capture
        .frames
        .iter()
        .rposition(|f| f.view == dicurve::process::capture::View::Front)
        .expect("front frame");
    let d = frame(last);
    let opts = CorrelateOptions::default();
    let mut single = Vec::new();
    for _ in 0..6 {
        single.push(
            correlate(&r, &d, &opts, None, None)
                .expect("correlate")
                .timings
                .total_s,
        );
    }
    single.remove(0);
    single.sort_by(f64::total_cmp);
    println!("| quantity | median s | min s | max s |");
    println!("|---|---|---|---|");
    for (name, v) in [
        ("single pair `correlate` (5 runs)", &single),
        ("`process`, correlation per front frame (20)", &corr),
        (
            "`process`, whole front frame: decode, correlation, strain, exports (20)",
            &whole,
        ),
    ] {
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} |",
            median(v),
            v[0],
            v[v.len() - 1]
        );
    }
    println!(
        "per-frame correlation / single pair: {:.2}; whole process run {:.1} s ({} threads)",
        median(&corr) / median(&single),
        process_s,
        rayon::current_num_threads()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
