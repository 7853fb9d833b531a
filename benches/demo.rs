//! The full-size demo (1624 x 1224, 14-bit) against its truth, timed.
//!
//! `cargo bench --bench demo` synthesises the capture (not timed), runs `process` on it and
//! checks: the fitted α within 2 % of 0.55; every side-frame κ within 1 % of the truth; the E_yy
//! peak-to-far ratio at 2.24 kV within 10 % of the truth smoothed by a box of the VSG width
//! (same stations, same metric); the processing time under 20 s; a rerun recomputing nothing in
//! under 1 s; `force` recomputing all; `report.html` within its 6 MB budget. Exits non-zero when
//! a check fails.

#[path = "../tests/common/fields.rs"]
mod fields;
#[path = "../tests/common/truth.rs"]
mod truth;

use dicurve::compare::metrics;
use dicurve::demo::{layer, synthesise, DemoOptions, DEMO_ALPHA};
use dicurve::model::Actuator;
use dicurve::process::capture::resolve;
use dicurve::process::{process, ProcessOptions};
use fields::{field_from, ok_point};
use std::time::Instant;
use truth::{box_mean, row_mean_displacement};

/// The size the full demo's report must stay within: 3.5 MB for the static page (maps, charts,
/// thumbnails) and 2.5 MB for its interactive section (at most 20 bytes per grid point and
/// front frame, the reference frame's JPEG and the script: 2.32 MB measured).
const REPORT_BUDGET_BYTES: u64 = 6_000_000;

fn main() {
    let dir = std::env::temp_dir().join(format!("dicurve-demo-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = DemoOptions::full();
    let t = Instant::now();
    let truth = synthesise(&dir, &o).expect("synthesis");
    println!(
        "synthesis of {} x {} capture: {:.1} s (not counted)",
        o.width,
        o.height,
        t.elapsed().as_secs_f64()
    );
    let out = dir.join("out");
    let popts = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    let t = Instant::now();
    let c = resolve(&dir).expect("resolve");
    let s = process(&c, &popts, &mut |_| {}).expect("process");
    let run_s = t.elapsed().as_secs_f64();
    let mut failures = Vec::new();
    let mut check = |ok: bool, what: String| {
        println!("{} {what}", if ok { "ok  " } else { "FAIL" });
        if !ok {
            failures.push(what);
        }
    };
    check(
        run_s < 20.0 && s.failed == 0,
        format!(
            "process (resolve + {} frames, {} threads): {run_s:.2} s (target < 20 s)",
            s.frames,
            rayon::current_num_threads()
        ),
    );
    let report_bytes = std::fs::metadata(out.join("report.html")).map_or(0, |m| m.len());
    check(
        report_bytes > 0 && report_bytes <= REPORT_BUDGET_BYTES,
        format!(
            "report.html {:.2} MB (budget {:.1} MB: 3 front frames x 4 maps, 6 side thumbnails, the \
             interactive maps' data)",
            report_bytes as f64 / 1e6,
            REPORT_BUDGET_BYTES as f64 / 1e6
        ),
    );
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let fit = &j["model"]["fits"][0];
    let alpha = fit["alpha"].as_f64().unwrap_or(f64::NAN);
    check(
        (alpha / DEMO_ALPHA - 1.0).abs() < 0.02,
        format!(
            "fitted α = {alpha:.5} ± {:.5} vs {DEMO_ALPHA} ({:+.3} %)",
            fit["alpha_sigma"].as_f64().unwrap_or(f64::NAN),
            100.0 * (alpha / DEMO_ALPHA - 1.0)
        ),
    );
    let rows = j["curvature"].as_array().cloned().unwrap_or_default();
    let mut worst: f64 = 0.0;
    for (r, &(kv, _, kt)) in rows.iter().zip(&truth.side) {
        let k = r["kappa_per_mm"].as_f64().unwrap_or(f64::NAN);
        let kc = r["kappa_circle_per_mm"].as_f64().unwrap_or(f64::NAN);
        let e = k / kt - 1.0;
        worst = worst.max(e.abs()).max(if e.is_nan() { 1.0 } else { 0.0 });
        println!(
            "     {kv:.2} kV: κ chord/dome {k:.6} ({:+.3} %), circle {kc:.6} ({:+.3} %), truth {kt:.6} 1/mm",
            100.0 * e,
            100.0 * (kc / kt - 1.0)
        );
    }
    check(
        rows.len() == truth.side.len() && worst < 0.01,
        format!(
            "side κ (chord/dome): worst error {:.3} % of {} frames (target < 1 %)",
            100.0 * worst,
            rows.len()
        ),
    );
    // peak-to-far ratio at 2.24 kV versus the VSG-box-smoothed truth on the same stations
    let act = Actuator::default();
    let def = layer(&o, &act, 2.24);
    let frame = j["frames"]
        .as_array()
        .and_then(|f| {
            f.iter()
                .find(|r| r["record"]["file"] == "front/front_2.24kV.tif")
                .cloned()
        })
        .unwrap_or_default();
    let vsg = frame["record"]["front"]["vsg_px"].as_f64().unwrap_or(43.0);
    let prof = &frame["record"]["front"]["profiles"][0];
    let pts: Vec<(f64, f64)> = prof["points"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|p| {
                    (
                        p[0].as_f64().unwrap_or(f64::NAN),
                        p[1].as_f64().unwrap_or(f64::NAN),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    let line = &c.stiffener_lines[0];
    let sc = o.scale_px_per_mm;
    let len_mm = (line.to[1] - line.from[1]).abs() / sc;
    let far_from = 0.6 * len_mm;
    let smooth: Vec<(f64, f64)> = pts
        .iter()
        .map(|&(d, _)| {
            let y = line.from[1] + d * sc;
            let v = box_mean(|y| def.layer_eyy(y).unwrap_or(f64::NAN), y, vsg, 430);
            (d, v)
        })
        .collect();
    let exact: Vec<(f64, f64)> = pts
        .iter()
        .map(|&(d, _)| {
            (
                d,
                def.layer_eyy(line.from[1] + d * sc + 1e-9)
                    .unwrap_or(f64::NAN),
            )
        })
        .collect();
    let (md, ms, me) = (
        metrics(&pts, far_from),
        metrics(&smooth, far_from),
        metrics(&exact, far_from),
    );
    // the exact equivalent filter: the true displacement averaged over the subset's 15 px
    // along y, then the same strain fit and the same profile
    let filtered = {
        let opts = dicurve::process::correlate_options(&c);
        let grid = dicurve::correlate::make_grid(o.width, o.height, &opts).expect("grid");
        let half = (opts.subset / 2) as i64;
        let f = field_from(grid, |x, y| {
            let (u, v) = row_mean_displacement(&def, x, y, half);
            ok_point(dicurve::field::Warp::translation(u, v))
        });
        let st =
            dicurve::strain::compute_strain(&f, &Default::default(), opts.subset).expect("strain");
        let eyy = dicurve::strain::profile::ProfileComponent::Eyy.values_from_strain(&f, &st);
        let p = dicurve::strain::profile::line_profile(
            &grid,
            &eyy,
            (line.from[0], line.from[1]),
            (line.to[0], line.to[1]),
            line.width_px,
        )
        .expect("profile");
        let pts: Vec<(f64, f64)> = p.iter().map(|&(d, v)| (d / sc, v)).collect();
        metrics(&pts, far_from)
    };
    println!(
        "     E_yy peak-to-far: DIC {:.3} vs subset+fit filtered truth {:.3} ({:+.1} %)",
        md.peak_to_far,
        filtered.peak_to_far,
        100.0 * (md.peak_to_far / filtered.peak_to_far - 1.0)
    );
    let e = md.peak_to_far / ms.peak_to_far - 1.0;
    check(
        e.abs() < 0.10,
        format!(
            "E_yy peak-to-far at 2.24 kV ('{}'): DIC {:.3}, VSG-smoothed truth {:.3} ({:+.1} %), \
             unsmoothed truth {:.3}; decay DIC {:.3} mm, truth {:.3} mm",
            prof["line"].as_str().unwrap_or("?"),
            md.peak_to_far,
            ms.peak_to_far,
            100.0 * e,
            me.peak_to_far,
            md.decay_length,
            me.decay_length
        ),
    );
    // rerun and force
    let t = Instant::now();
    let c2 = resolve(&dir).expect("resolve");
    let s2 = process(&c2, &popts, &mut |_| {}).expect("rerun");
    let rerun_s = t.elapsed().as_secs_f64();
    check(
        s2.recomputed == 0 && rerun_s < 1.0,
        format!(
            "rerun without changes: {} recomputed, {rerun_s:.3} s (target 0, < 1 s)",
            s2.recomputed
        ),
    );
    let t = Instant::now();
    let s3 = process(
        &c2,
        &ProcessOptions {
            force: true,
            ..popts.clone()
        },
        &mut |_| {},
    )
    .expect("force");
    check(
        s3.recomputed == s.recomputed,
        format!(
            "--force: {} of {} frames recomputed in {:.2} s",
            s3.recomputed,
            s.recomputed,
            t.elapsed().as_secs_f64()
        ),
    );
    let _ = std::fs::remove_dir_all(&dir);
    if !failures.is_empty() {
        eprintln!("{} check(s) failed", failures.len());
        std::process::exit(1);
    }
}
