//! What a front frame's outputs cost on the full-size demo (1624 x 1224) and what `process` and
//! `correlate` take end to end with the default outputs and with every output.
//!
//! `cargo bench --bench outputs` synthesises the full-size demo (or uses the capture in
//! `DICURVE_DEMO_DIR`, e.g. one made by `dicurve demo DIR --no-process`) and prints, as medians
//! of `RUNS` (default 5) runs:
//!
//! 1. per kind of file of the 2.24 kV front frame: bytes, the time to make them and the time to
//!    write them atomically (each file flushed to the disk, [`dicurve::io::write_atomic`]);
//! 2. the PNG encoder's filter settings on a full-size strain map (time and size; the decoded
//!    pixels are the same whatever the setting);
//! 3. `process` on the demo with the default outputs, alternating with `formats = ["all"]`
//!    (`OUTPUTS_ALL=1`) and with an earlier build (`DICURVE_BEFORE=path/to/dicurve`, run on the
//!    capture as it is): the front frames' total over their correlation time (`timings.json`)
//!    and the whole run;
//! 4. the `dicurve correlate` command on the 2.24 kV pair, alternating the default outputs,
//!    `--formats all` and the earlier build's default: wall time minus the correlation time in
//!    its `field.json`.
//!
//! It exits non-zero when a target of issue 37 is missed with the default outputs: front frame
//! total ≤ 1.5 x its correlation, `correlate` wall ≤ correlation + 0.05 s.

#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::image::DepthOverride;
use dicurve::io::{read_frame, write_atomic};
use dicurve::output::export::{field_csv, npy_files, vtk_structured_grid, Format};
use dicurve::output::sidecar::{field_json_with, source_stats, FieldRun, Source};
use dicurve::process::capture::resolve;
use dicurve::process::{process, ProcessOptions};
use dicurve::render::preview::{status_preview_rgb, value_preview_rgb};
use dicurve::render::statusmap::status_map_png;
use dicurve::render::strainmap::{strain_map_png, strain_map_rgb, MapBase, StrainComponent};
use dicurve::render::thumbnail::shrink_png;
use dicurve::strain::{compute_strain, StrainOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;
use timing::{median, time_runs};

/// Files of one kind: (name, bytes).
type Files = Vec<(String, Vec<u8>)>;

/// A kind of file and what makes its files.
type Kind<'a> = (&'static str, Box<dyn Fn() -> Files + 'a>);

fn main() {
    let runs: usize = std::env::var("RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5)
        .max(1);
    let scratch =
        std::env::temp_dir().join(format!("dicurve-outputs-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).expect("scratch folder");
    let demo = match std::env::var_os("DICURVE_DEMO_DIR") {
        Some(d) => PathBuf::from(d),
        None => {
            let d = scratch.join("demo");
            let t = Instant::now();
            dicurve::demo::synthesise(&d, &dicurve::demo::DemoOptions::full()).expect("synthesis");
            println!(
                "synthesised the full-size demo in {:.1} s (not counted)",
                t.elapsed().as_secs_f64()
            );
            d
        }
    };
    println!(
        "{} threads, {runs} runs per line (medians)\n",
        rayon::current_num_threads()
    );
    kinds(&demo, &scratch, runs);
    let mut failures = Vec::new();
    whole_process(&demo, &scratch, runs, &mut failures);
    correlate_command(&demo, &scratch, runs, &mut failures);
    let _ = std::fs::remove_dir_all(&scratch);
    if !failures.is_empty() {
        for f in &failures {
            println!("FAIL {f}");
        }
        std::process::exit(1);
    }
}

/// Sections 1 and 2: the cost of each kind of file of one front frame, and the PNG filters.
fn kinds(demo: &Path, scratch: &Path, runs: usize) {
    let r = read_frame(&demo.join("front/front_0.00kV.tif"), DepthOverride::Auto).expect("ref");
    let d = read_frame(&demo.join("front/front_2.24kV.tif"), DepthOverride::Auto).expect("def");
    let opts = CorrelateOptions {
        subset: 15,
        step: 7,
        ..CorrelateOptions::DEFAULT
    };
    let sopts = StrainOptions {
        window: 5,
        order: 3,
        ..StrainOptions::DEFAULT
    };
    let t = Instant::now();
    let cor = correlate(&r.image, &d.image, &opts, None, None).expect("correlate");
    let cor_s = t.elapsed().as_secs_f64();
    let strain = compute_strain(&cor.field, &sopts, opts.subset).expect("strain");
    let run = FieldRun {
        reference: Source::new("front_0.00kV.tif", &r),
        deformed: Source::new("front_2.24kV.tif", &d),
        mask: None,
        settings: &opts,
        correlation: &cor,
        strain: &strain,
        px_per_mm: Some(55.0),
        formats: &Format::ALL,
        columns: None,
        maps_on: Default::default(),
        setup: None,
    };
    println!(
        "1. the 2.24 kV front frame's files ({} points; correlation {:.3} s once)",
        cor.field.points.len(),
        cor_s
    );
    println!("| kind | files | MB | make (ms) | write (ms) |");
    println!("|---|---:|---:|---:|---:|");
    let field = &cor.field;
    let img = &r.image;
    let maps = |c: StrainComponent| strain_map_png(MapBase::Reference(img), &strain, c, Some(55.0));
    let kinds: Vec<Kind> = vec![
        (
            "field.csv",
            Box::new(|| {
                vec![(
                    "field.csv".into(),
                    field_csv(field, Some(&strain)).into_bytes(),
                )]
            }),
        ),
        ("NPY arrays", Box::new(|| npy_files(field, Some(&strain)))),
        (
            "field.vtk",
            Box::new(|| {
                vec![(
                    "field.vtk".into(),
                    vtk_structured_grid(field, Some(&strain)),
                )]
            }),
        ),
        (
            "full-size strain + status maps",
            Box::new(|| {
                let mut v: Files = StrainComponent::ALL
                    .iter()
                    .map(|&c| (format!("{}.png", c.name()), maps(c).expect("map")))
                    .collect();
                v.push((
                    "status.png".into(),
                    status_map_png(img, field).expect("status"),
                ));
                v
            }),
        ),
        (
            "previews (eyy, u, v, status)",
            Box::new(|| {
                let vals: Vec<f64> = field.points.iter().map(|p| p.warp.u).collect();
                let mut v: Files = ["eyy", "u", "v"]
                    .iter()
                    .map(|n| {
                        let (w, h, rgb, _) = value_preview_rgb(img, &field.grid, &vals).unwrap();
                        let png = shrink_png(w, h, &rgb, 820, n).unwrap();
                        (format!("{n}_preview.png"), png)
                    })
                    .collect();
                let (w, h, rgb) = status_preview_rgb(img, field).unwrap();
                v.push((
                    "status_preview.png".into(),
                    shrink_png(w, h, &rgb, 820, "status").unwrap(),
                ));
                v
            }),
        ),
        (
            "field.json",
            Box::new(|| {
                let json = field_json_with(&run, None, source_stats(&run));
                let text = serde_json::to_string_pretty(&json).unwrap();
                vec![("field.json".into(), text.into_bytes())]
            }),
        ),
    ];
    let dir = scratch.join("kinds");
    std::fs::create_dir_all(&dir).unwrap();
    for (kind, make) in &kinds {
        let files = make();
        let make_ms = median(&time_runs(runs, make));
        let write_ms = median(&time_runs(runs, || {
            for (name, bytes) in &files {
                write_atomic(&dir.join(name), bytes).expect("write");
            }
        }));
        let mb = files.iter().map(|f| f.1.len()).sum::<usize>() as f64 / 1e6;
        println!(
            "| {kind} | {} | {mb:.2} | {make_ms:.1} | {write_ms:.1} |",
            files.len()
        );
    }
    // 2. the PNG filters on one full-size map
    let (w, h, rgb) = strain_map_rgb(img, &strain, StrainComponent::Eyy, Some(55.0)).unwrap();
    println!("\n2. PNG encoder settings on the full-size E_yy map ({w} x {h})");
    println!("| compression, filter | MB | encode (ms) |");
    println!("|---|---:|---:|");
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    for (cname, comp) in [
        ("fast", CompressionType::Fast),
        ("level 1", CompressionType::Level(1)),
        ("default", CompressionType::Default),
    ] {
        for (fname, filter) in [
            ("adaptive", FilterType::Adaptive),
            ("sub", FilterType::Sub),
            ("up", FilterType::Up),
            ("paeth", FilterType::Paeth),
            ("none", FilterType::NoFilter),
        ] {
            let enc = || {
                let mut out = Vec::new();
                PngEncoder::new_with_quality(&mut out, comp, filter)
                    .write_image(&rgb, w as u32, h as u32, image::ExtendedColorType::Rgb8)
                    .unwrap();
                out
            };
            let mb = enc().len() as f64 / 1e6;
            let ms = median(&time_runs(runs, enc));
            println!("| {cname}, {fname} | {mb:.2} | {ms:.1} |");
        }
    }
}

/// The front frames' (total, correlation) seconds and the whole time of one `process` run
/// with `formats` (`[dic] formats`).
fn process_once(demo: &Path, out: &Path, formats: &[&str]) -> (Vec<(f64, f64)>, f64) {
    let mut c = resolve(demo).expect("resolve");
    c.dic.formats = formats.iter().map(|s| s.to_string()).collect();
    let o = ProcessOptions {
        out: out.to_path_buf(),
        force: true,
        ..Default::default()
    };
    let t = Instant::now();
    let s = process(&c, &o, &mut |_| {}).expect("process");
    let whole = t.elapsed().as_secs_f64();
    assert_eq!(s.failed, 0, "a frame failed");
    (front_timings(out), whole)
}

/// The same as [`process_once`] through a `dicurve` binary (an earlier build, to compare with):
/// `process DEMO -o OUT --force --quiet`, its wall time.
fn process_binary(exe: &Path, demo: &Path, out: &Path) -> (Vec<(f64, f64)>, f64) {
    let t = Instant::now();
    let st = std::process::Command::new(exe)
        .arg("process")
        .arg(demo)
        .arg("-o")
        .arg(out)
        .args(["--force", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("the earlier dicurve");
    let whole = t.elapsed().as_secs_f64();
    assert!(st.success(), "the earlier dicurve's process failed");
    (front_timings(out), whole)
}

/// (total, correlation) seconds of every front frame's `timings.json` under `out`.
fn front_timings(out: &Path) -> Vec<(f64, f64)> {
    let mut frames = Vec::new();
    for e in std::fs::read_dir(out.join("front")).unwrap() {
        let p = e.unwrap().path().join("timings.json");
        if let Ok(b) = std::fs::read(&p) {
            let j: serde_json::Value = serde_json::from_slice(&b).unwrap();
            let total = j["total_s"].as_f64().unwrap();
            let cor = j["correlation"]["total_s"].as_f64().unwrap();
            frames.push((total, cor));
        }
    }
    frames
}

/// Section 3: `process` with the default outputs, alternating with `formats = ["all"]` (with
/// `OUTPUTS_ALL=1`) and with an earlier build's `process` (the binary in `DICURVE_BEFORE`).
fn whole_process(demo: &Path, scratch: &Path, runs: usize, failures: &mut Vec<String>) {
    println!("\n3. process on the full-size demo (10 frames, 3 front frames correlated)");
    let before = std::env::var_os("DICURVE_BEFORE").map(PathBuf::from);
    let all = std::env::var_os("OUTPUTS_ALL").is_some();
    type Row = (String, Vec<f64>, Vec<f64>, Vec<f64>);
    let mut rows: Vec<Row> = vec![("default outputs".into(), vec![], vec![], vec![])];
    if all {
        rows.push(("formats = [\"all\"]".into(), vec![], vec![], vec![]));
    }
    if let Some(b) = &before {
        rows.push((format!("before ({})", b.display()), vec![], vec![], vec![]));
    }
    for k in 0..runs {
        for (v, row) in rows.iter_mut().enumerate() {
            let out = scratch.join(format!("process-{v}-{k}"));
            let (frames, whole) = if row.0.starts_with("before") {
                process_binary(before.as_deref().unwrap(), demo, &out)
            } else {
                // the default outputs whatever the capture.toml says (a demo made before the
                // default changed lists every format)
                let formats: &[&str] = if v == 0 { &["default"] } else { &["all"] };
                process_once(demo, &out, formats)
            };
            for (total, cor) in frames {
                row.1.push(total / cor);
                row.2.push(total - cor);
            }
            row.3.push(whole);
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    println!(
        "| run | front frame total / correlation | total − correlation (s) | whole process (s) |"
    );
    println!("|---|---:|---:|---:|");
    for (name, ratio, extra, whole) in &mut rows {
        for v in [&mut *ratio, &mut *extra, &mut *whole] {
            v.sort_by(f64::total_cmp);
        }
        println!(
            "| {name} | {:.2} | {:.3} | {:.2} |",
            median(ratio),
            median(extra),
            median(whole)
        );
    }
    if median(&rows[0].1) > 1.5 {
        failures.push(format!(
            "process front frame total {:.2} x its correlation (target <= 1.5)",
            median(&rows[0].1)
        ));
    }
}

/// Section 4: the `correlate` command's wall time over its correlation, alternating the
/// default outputs and `--formats all`.
fn correlate_command(demo: &Path, scratch: &Path, runs: usize, failures: &mut Vec<String>) {
    println!("\n4. dicurve correlate on the 2.24 kV pair (1624 x 1224)");
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_dicurve"));
    let before = std::env::var_os("DICURVE_BEFORE").map(PathBuf::from);
    let mut rows: Vec<(String, Vec<f64>, Vec<f64>)> = vec![
        ("default outputs".into(), vec![], vec![]),
        ("--formats all".into(), vec![], vec![]),
    ];
    if let Some(b) = &before {
        rows.push((format!("before ({}; all)", b.display()), vec![], vec![]));
    }
    for k in 0..runs {
        for (v, row) in rows.iter_mut().enumerate() {
            let out = scratch.join(format!("correlate-{v}-{k}"));
            let bin = match (v, &before) {
                (2, Some(b)) => b,
                _ => &exe,
            };
            let mut cmd = std::process::Command::new(bin);
            cmd.arg("correlate")
                .arg(demo.join("front/front_0.00kV.tif"))
                .arg(demo.join("front/front_2.24kV.tif"))
                .arg("-o")
                .arg(&out)
                .args(["--subset", "15", "--step", "7", "--strain-window", "5"])
                .args(["--strain-order", "3"])
                .stdout(std::process::Stdio::null());
            if v == 1 {
                cmd.args(["--formats", "all"]);
            }
            let t = Instant::now();
            let st = cmd.status().expect("dicurve correlate");
            let wall = t.elapsed().as_secs_f64();
            assert!(st.success(), "dicurve correlate failed");
            let j: serde_json::Value =
                serde_json::from_slice(&std::fs::read(out.join("field.json")).unwrap()).unwrap();
            let cor = j["timings"]["correlation"]["total_s"].as_f64().unwrap();
            row.1.push(wall);
            row.2.push(wall - cor);
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    println!("| outputs | wall (s) | wall − correlation (s) |");
    println!("|---|---:|---:|");
    for (name, wall, extra) in &mut rows {
        wall.sort_by(f64::total_cmp);
        extra.sort_by(f64::total_cmp);
        println!("| {name} | {:.3} | {:.3} |", median(wall), median(extra));
    }
    if median(&rows[0].2) > 0.05 {
        failures.push(format!(
            "correlate wall = correlation + {:.3} s (target <= 0.05 s)",
            median(&rows[0].2)
        ));
    }
}
