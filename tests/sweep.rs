//! The settings sweep: the quick grid through the CLI (CSV columns and rows, valid PNG charts,
//! sane trends), the Pareto front on hand-made points, the `--like` speckle fit on frames
//! rendered with known parameters, and the level and case options on tiny grids (bad lists
//! rejected, cases not run left unmeasured and uncharted, the rows an override gives).

mod common;

use dicurve::image::interp::Kernel;
use dicurve::image::Image;
use dicurve::stats::{front_gap, pareto_front};
use dicurve::sweep::{expected_rows, CaseKind, SweepGrid, CSV_COLUMNS, METRICS};
use dicurve::synth::fit::fit_speckle;
use dicurve::synth::{add_noise, render, Deformation, SpeckleParams, SpecklePattern};
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dicurve-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The marker an earlier `dicurve sweep` left in `dir`, which makes it a dicurve output folder.
fn earlier_run_marker(dir: &Path) {
    std::fs::write(
        dir.join(".dicurve-output"),
        "{\"command\":\"sweep\",\"version\":\"0\"}\n",
    )
    .unwrap();
}

fn col(header: &[&str], name: &str) -> usize {
    header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("column {name} missing"))
}

#[test]
fn quick_sweep_writes_the_csv_and_valid_charts() {
    let dir = tmp_dir("quick");
    let t = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_dicurve"))
        .args(["sweep", "--quick", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    let secs = t.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    println!("quick sweep took {secs:.1} s");
    assert!(secs < 60.0, "quick sweep took {secs:.1} s");

    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, CSV_COLUMNS.to_vec());
    // units are in the names
    for h in [
        "subset_px",
        "time_per_frame_s",
        "disp_noise_05pct_px",
        "min_period_strain_px",
    ] {
        assert!(header.contains(&h), "{h}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // quick grid: default + 2 subsets + 1 step + 2 subset x step + bilinear + quintic
    // + 1 pre-filter + 1 tolerance + shape order 2 = 11 correlations; strain 3 windows x 2
    // orders minus the default and the invalid 3 x 3 cubic = 4
    assert_eq!(rows.len(), 15);
    assert_eq!(rows.len(), expected_rows(&SweepGrid::quick()));
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let num = |r: &Vec<&str>, c: &str| -> f64 { r[col(&header, c)].parse().unwrap() };
    let defaults: Vec<&Vec<&str>> = rows
        .iter()
        .filter(|r| num(r, "is_default") == 1.0)
        .collect();
    assert_eq!(defaults.len(), 1);
    let d = defaults[0];
    for c in [
        "time_per_frame_s",
        "points_per_s",
        "disp_bias_px",
        "disp_noise_05pct_px",
        "disp_noise_2pct_px",
        "strain_noise_1e-6",
        "layer_peak_err_pct",
        "min_period_strain_px",
    ] {
        assert!(
            num(d, c).is_finite(),
            "default {c} = {}",
            d[col(&header, c)]
        );
    }
    assert!(num(d, "time_per_frame_s") > 0.0 && num(d, "valid_fraction") > 0.95);
    assert_eq!(num(d, "vsg_px"), 43.0);
    // trends the physics demands: noise falls with subset size, grows with image noise; the
    // quintic kernel has no more bias than the cubic
    let find = |f: &dyn Fn(&Vec<&str>) -> bool| rows.iter().find(|r| f(r)).unwrap();
    let s11 = find(&|r| num(r, "subset_px") == 11.0 && num(r, "step_px") == 7.0);
    let s21 = find(&|r| num(r, "subset_px") == 21.0 && num(r, "step_px") == 7.0);
    assert!(num(s21, "disp_noise_05pct_px") < 0.8 * num(s11, "disp_noise_05pct_px"));
    assert!(num(d, "disp_noise_2pct_px") > 3.0 * num(d, "disp_noise_05pct_px"));
    let quintic = find(&|r| r[col(&header, "interp")] == "quintic");
    assert!(num(quintic, "disp_bias_px") <= num(d, "disp_bias_px"));
    let bilinear = find(&|r| r[col(&header, "interp")] == "bilinear");
    assert!(num(bilinear, "disp_bias_px") > 2.0 * num(d, "disp_bias_px"));
    // a wider strain window averages noise away and resolves less
    let w7 = find(&|r| num(r, "strain_window_points") == 7.0 && num(r, "strain_order") == 3.0);
    assert!(num(w7, "strain_noise_1e-6") < num(d, "strain_noise_1e-6"));
    assert!(num(w7, "min_period_strain_px") > num(d, "min_period_strain_px"));
    // the stopping rule leaves the result a fraction of the tolerance from the fixed point
    // (measured 6.6e-4 px at 1e-3), and a 10x looser tolerance leaves it much further (4.0e-3)
    let loose = find(&|r| num(r, "tolerance_px") == 1e-2);
    let conv = |r: &Vec<&str>| num(r, "disp_converge_p99_px");
    assert!(conv(d) > 0.0 && conv(d) < 1e-3, "default {}", conv(d));
    assert!(
        conv(loose) > 3.0 * conv(d),
        "{} vs {}",
        conv(loose),
        conv(d)
    );

    for m in METRICS {
        let path = dir.join(format!("time_vs_{}.png", m.key));
        let img = image::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!((img.width(), img.height()), (960, 600));
        let rgb = img.to_rgb8();
        // not blank: some red (the defaults' ring) and some black (axes) pixels
        assert!(rgb.pixels().any(|p| p.0 == [214, 39, 40]));
        assert!(rgb.pixels().any(|p| p.0 == [0, 0, 0]));
    }
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("| **default** | 15 | 7 | 5 | 3 | cubic |"));
    assert!(summary.contains("| all errors at once (disp_bias_px, "));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn pareto_front_on_hand_made_points() {
    let pts = [
        (1.0, 5.0),      // 0 front: fastest
        (2.0, 3.0),      // 1 front
        (2.0, 3.0),      // 2 front: a tie with 1 (neither dominates)
        (3.0, 3.0),      // 3 dominated by 1 (equal error, slower)
        (2.0, 4.0),      // 4 dominated by 1 (equal time, worse)
        (4.0, 1.0),      // 5 front
        (5.0, 1.0),      // 6 dominated by 5
        (0.5, f64::NAN), // 7 not finite: never on the front
        (6.0, 0.5),      // 8 front: most accurate
        (7.0, 6.0),      // 9 dominated by everything
    ];
    let f = pareto_front(&pts);
    assert_eq!(
        f,
        vec![true, true, true, false, false, true, false, false, true, false]
    );
    // gap: time over the fastest front point with error <= its error
    assert_eq!(front_gap(&pts, 3).map(|g| g.0), Some(1.5));
    assert_eq!(front_gap(&pts, 4).map(|g| g.0), Some(1.0));
    assert_eq!(front_gap(&pts, 6).map(|g| g.0), Some(1.25));
    assert_eq!(front_gap(&pts, 9).map(|g| g.0), Some(7.0));
    assert_eq!(front_gap(&pts, 1).map(|g| g.0), Some(1.0));
    assert!(front_gap(&pts, 7).is_none());
    // all identical: all on the front
    assert_eq!(pareto_front(&[(1.0, 1.0); 3]), vec![true; 3]);
    assert!(pareto_front(&[]).is_empty());
}

fn frame(p: &SpeckleParams, w: usize, h: usize, noise: f64) -> Image {
    let m = 8.0 * p.sigma + 4.0;
    let pat = SpecklePattern::random(p, [-m, -m, w as f64 + m, h as f64 + m]).unwrap();
    let mut img = render(&pat, &Deformation::translation(0.0, 0.0), w, h, 4).unwrap();
    add_noise(&mut img, noise, 99).unwrap();
    img
}

/// Tolerances stated before measuring: blob σ within 10 %, contrast (high − low) within 10 %,
/// low within 0.03 of full scale, coverage within 25 %.
#[test]
fn like_fit_recovers_sigma_and_contrast() {
    let cases = [
        SpeckleParams {
            sigma: 3.0,
            coverage: 1.2,
            low: 0.15,
            high: 0.75,
            seed: 7,
            ..Default::default()
        },
        SpeckleParams {
            sigma: 1.5,
            coverage: 0.6,
            low: 0.2,
            high: 0.9,
            seed: 8,
            ..Default::default()
        },
    ];
    for truth in cases {
        let img = frame(&truth, 640, 480, 0.005);
        let fit = fit_speckle(&img).unwrap();
        let p = &fit.params;
        println!(
            "truth sigma {} coverage {} low {} high {}: fitted sigma {:.3} coverage {:.3} low {:.3} high {:.3}",
            truth.sigma, truth.coverage, truth.low, truth.high, p.sigma, p.coverage, p.low, p.high
        );
        assert!(
            (p.sigma / truth.sigma - 1.0).abs() <= 0.10,
            "sigma {}",
            p.sigma
        );
        let (c, ct) = (p.high - p.low, truth.high - truth.low);
        assert!((c / ct - 1.0).abs() <= 0.10, "contrast {c} vs {ct}");
        assert!((p.low - truth.low).abs() <= 0.03, "low {}", p.low);
        assert!(
            (p.coverage / truth.coverage - 1.0).abs() <= 0.25,
            "coverage {}",
            p.coverage
        );
    }
}

#[test]
fn like_fit_rejects_a_blank_frame() {
    let img = Image::filled(200, 200, 0.4).unwrap();
    assert!(fit_speckle(&img).is_err());
    let tiny = Image::filled(8, 8, 0.4).unwrap();
    assert!(fit_speckle(&tiny).is_err());
}

#[test]
fn cli_like_fits_a_frame_and_runs_the_quick_sweep_on_it() {
    let dir = tmp_dir("like");
    std::fs::create_dir_all(&dir).unwrap();
    let truth = SpeckleParams {
        sigma: 2.5,
        coverage: 1.0,
        low: 0.2,
        high: 0.7,
        seed: 11,
        ..Default::default()
    };
    let img = frame(&truth, 400, 300, 0.005);
    let buf = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(400, 300, |x, y| {
        let v = f64::from(img.get(x as usize, y as usize).unwrap());
        image::Luma([(v.clamp(0.0, 1.0) * 65535.0).round() as u16])
    });
    let path = dir.join("frame.png");
    buf.save(&path).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dicurve"))
        .args(["sweep", "--quick", "--like"])
        .arg(&path)
        .arg("-o")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    common::cli::assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("speckle fitted to"))
        .unwrap();
    // "... blob sigma S px, coverage C, low L, high H"
    let sigma: f64 = line
        .split("blob sigma ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    assert!((sigma / truth.sigma - 1.0).abs() <= 0.10, "{line}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out/sweep.json")).unwrap()).unwrap();
    let fitted = json["grid"]["speckle"]["sigma"].as_f64().unwrap();
    assert!(
        (fitted - sigma).abs() < 0.01,
        "the sweep used the fitted pattern"
    );
    assert!(dir.join("out/sweep.csv").exists());
    // a missing frame is an error, not a panic
    let bad = Command::new(env!("CARGO_BIN_EXE_dicurve"))
        .args(["sweep", "--quick", "--like"])
        .arg(dir.join("missing.png"))
        .arg("-o")
        .arg(dir.join("out2"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `dicurve sweep` with `args` and one thread.
fn sweep(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dicurve"))
        .arg("sweep")
        .args(args)
        .args(["--threads", "1", "-o"])
        .arg(dir)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .unwrap()
}

/// A tiny grid: 200 x 150 px frames, one timing round, only the default correlation levels.
const TINY: [&str; 18] = [
    "--size",
    "200x150",
    "--rounds",
    "1",
    "--subsets",
    "15",
    "--steps",
    "7",
    "--kernels",
    "cubic",
    "--prefilters",
    "0.7",
    "--tolerances",
    "1e-3",
    "--shape-orders",
    "1",
    "--shifts",
    "0.25",
];

fn read_csv(dir: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert!(rows.iter().all(|r| r.len() == header.len()));
    (header, rows)
}

fn cell(header: &[String], row: &[String], name: &str) -> f64 {
    let k = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("column {name} missing"));
    row[k]
        .parse()
        .unwrap_or_else(|_| panic!("{name} = '{}' is not a number", row[k]))
}

/// What a run of the [`TINY`] grid that leaves only the defaults row must show: the CSV
/// columns that are NaN (not measured) and those finite and positive, and the metrics (by key)
/// that get a readable chart (the others none).
struct Expect {
    unmeasured: &'static [&'static str],
    measured: &'static [&'static str],
    charted: &'static [&'static str],
}

impl Expect {
    /// Runs `dicurve sweep` on the [`TINY`] grid with `extra` options into `dir` and checks.
    fn check(&self, extra: &[&str], dir: &std::path::Path) {
        let mut args = TINY.to_vec();
        args.extend_from_slice(extra);
        let out = sweep(&args, dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (h, rows) = read_csv(dir);
        assert_eq!(rows.len(), 1);
        for c in self.unmeasured {
            let v = cell(&h, &rows[0], c);
            assert!(v.is_nan(), "{c} = {v}");
        }
        for c in self.measured {
            let v = cell(&h, &rows[0], c);
            assert!(v.is_finite() && v > 0.0, "{c} = {v}");
        }
        for m in METRICS {
            let path = dir.join(m.chart_file());
            let want = self.charted.contains(&m.key);
            assert_eq!(path.exists(), want, "{}", path.display());
            if want {
                image::open(&path).unwrap();
            }
        }
    }
}

#[test]
fn cli_rejects_bad_levels_naming_the_option() {
    let bad: [(&[&str], &str); 21] = [
        (&["--subsets", "12"], "--subsets"),
        (&["--subsets", "5"], "--subsets"),
        (&["--subsets", "11,11"], "--subsets"),
        (&["--subsets", "eleven"], "--subsets"),
        (&["--steps", "0"], "--steps"),
        (&["--windows", "4"], "--windows"),
        (&["--windows", "1"], "--windows"),
        (&["--orders", "4"], "--orders"),
        (&["--kernels", "cubic,lanczos"], "--kernels"),
        (&["--prefilters", "-1"], "--prefilters"),
        (&["--tolerances", "0"], "--tolerances"),
        (&["--tolerances", "1e-3,0.001"], "--tolerances"),
        (&["--tolerances", "NaN"], "--tolerances"),
        (&["--shape-orders", "5"], "--shape-orders"),
        (&["--shifts", "2.5"], "--shifts"),
        (&["--periods", "2"], "--periods"),
        (&["--band-width", "0"], "--band-width"),
        (&["--size", "50x50"], "--size"),
        (&["--size", "800"], "--size"),
        (&["--rounds", "0"], "--rounds"),
        (&["--cases", "bias,foo"], "--cases"),
    ];
    for (k, (args, option)) in bad.iter().enumerate() {
        let dir = tmp_dir(&format!("bad{k}"));
        let mut all = vec!["--quick"];
        all.extend_from_slice(args);
        let out = sweep(&all, &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        let first = err.lines().next().unwrap_or("");
        assert!(
            first.starts_with("error: ") && first.contains(option),
            "{args:?}: the first line does not name {option}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        // checked before anything is rendered or written
        assert!(!dir.exists(), "{args:?} created {}", dir.display());
    }
    // the library's own error: keyed by the grid field, its one-line message names the field
    // and no command-line option
    let g = SweepGrid {
        windows: vec![5, 6],
        ..SweepGrid::quick()
    };
    let e = g.validate().unwrap_err();
    let m = e.to_string();
    assert_eq!(e.key(), Some("windows"));
    assert!(
        m.contains("windows: ") && m.contains('6') && !m.contains("--") && !m.contains('\n'),
        "{m}"
    );
    let g = SweepGrid {
        cases: vec![],
        ..SweepGrid::quick()
    };
    let e = g.validate().unwrap_err();
    assert_eq!(e.key(), Some("cases"));
    assert_eq!(
        e.to_string(),
        "invalid parameter: cases: needs at least one level"
    );
    let g = SweepGrid {
        timing_rounds: 0,
        shape_orders: vec![1, 1],
        ..SweepGrid::quick()
    };
    assert_eq!(g.validate().unwrap_err().key(), Some("timing_rounds"));
    let g = SweepGrid {
        shape_orders: vec![1, 1],
        ..SweepGrid::quick()
    };
    assert_eq!(g.validate().unwrap_err().key(), Some("shape_orders"));
    assert!(SweepGrid::quick().validate().is_ok() && SweepGrid::full().validate().is_ok());
}

#[test]
fn cases_not_run_are_not_measured_and_not_charted() {
    let dir = tmp_dir("cases");
    std::fs::create_dir_all(&dir).unwrap();
    // a chart left by an earlier run of a metric this run does not measure (and that run's
    // marker of a dicurve output folder)
    let stale = dir.join("time_vs_strain_noise_ustrain.png");
    std::fs::write(&stale, b"stale").unwrap();
    earlier_run_marker(&dir);
    // no strain case: the strain levels are not swept, only the defaults row is left
    let no_strain = Expect {
        unmeasured: &[
            "strain_bias_1e-6",
            "strain_noise_1e-6",
            "layer_peak_err_pct",
            "min_period_strain_px",
            "min_period_disp_px",
            "time_strain_s",
            "time_per_frame_s",
        ],
        measured: &[
            "disp_bias_px",
            "disp_noise_05pct_px",
            "disp_noise_2pct_px",
            "disp_converge_p99_px",
            "time_correlate_s",
            "points_per_s",
        ],
        charted: &[
            "disp_bias_px",
            "disp_noise_05_px",
            "disp_noise_2_px",
            "disp_converge_px",
        ],
    };
    let args = ["--cases", "bias,noise", "--windows", "3,7", "--orders", "1"];
    no_strain.check(&args, &dir);
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("noise 2 % px |") && !summary.contains("strain noise 1e-6"));
    assert!(summary.contains("ms/frame (correlation only)"));
    assert!(summary
        .contains("not measured: strain_noise_ustrain, layer_peak_err_pct, min_period_strain_px"));
    assert!(!summary.contains("| strain_noise_ustrain |"));
    assert!(summary.contains("| disp_noise_2_px |"));

    // the other way round: only the uniform-strain case; the timing frame is still timed and its
    // valid points counted
    let strain_only = Expect {
        unmeasured: &[
            "disp_bias_px",
            "disp_noise_05pct_px",
            "disp_noise_2pct_px",
            "disp_converge_p99_px",
        ],
        measured: &[
            "strain_noise_1e-6",
            "time_strain_s",
            "time_per_frame_s",
            "points_per_s",
        ],
        charted: &["strain_noise_ustrain"],
    };
    strain_only.check(
        &["--cases", "strain", "--windows", "5", "--orders", "3"],
        &dir,
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_stale_chart_that_cannot_be_removed_is_an_error_naming_it() {
    let dir = tmp_dir("stale");
    // a folder where the chart of a metric this run does not measure would be
    let stale = dir.join("time_vs_strain_noise_ustrain.png");
    std::fs::create_dir_all(stale.join("x")).unwrap();
    earlier_run_marker(&dir);
    let mut args = TINY.to_vec();
    args.extend(["--cases", "bias"]);
    let out = sweep(&args, &dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    let last = err.lines().last().unwrap_or("");
    let want = format!("error: removing {}: ", stale.display());
    assert!(last.starts_with(&want), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn overridden_levels_give_exactly_the_expected_rows() {
    let dir = tmp_dir("levels");
    let out = sweep(
        &[
            "--quick",
            "--size",
            "200x150",
            "--rounds",
            "1",
            "--cases",
            "noise,strain",
            "--subsets",
            "11,21",
            "--steps",
            "15",
            "--windows",
            "7",
            "--orders",
            "1",
            "--kernels",
            "quintic",
            "--prefilters",
            "0.7",
            "--tolerances",
            "1e-2",
            "--shape-orders",
            "1",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (h, rows) = read_csv(&dir);
    // the setting columns: the first nine
    assert_eq!(CSV_COLUMNS[8], "shape_order");
    let key = |r: &Vec<String>| -> String {
        CSV_COLUMNS[..9]
            .iter()
            .map(|c| r[h.iter().position(|x| x == c).unwrap()].clone())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut got: Vec<String> = rows.iter().map(key).collect();
    got.sort();
    // the defaults row is always there; the default levels (pre-filter 0.7, shape order 1, and
    // the unlisted cubic kernel, step 7, window 5, order 3) add no row of their own
    let mut want = vec![
        "default 15 7 5 3 cubic 0.7 0.001 1",
        "subset 11 7 5 3 cubic 0.7 0.001 1",
        "subset 21 7 5 3 cubic 0.7 0.001 1",
        "step 15 15 5 3 cubic 0.7 0.001 1",
        "subset x step 11 15 5 3 cubic 0.7 0.001 1",
        "subset x step 21 15 5 3 cubic 0.7 0.001 1",
        "interp 15 7 5 3 quintic 0.7 0.001 1",
        "tolerance 15 7 5 3 cubic 0.7 0.01 1",
        "strain order 15 7 5 1 cubic 0.7 0.001 1",
        "strain window 15 7 7 3 cubic 0.7 0.001 1",
        "window x order 15 7 7 1 cubic 0.7 0.001 1",
    ];
    want.sort();
    assert_eq!(got, want);
    let defaults = rows
        .iter()
        .filter(|r| cell(&h, r, "is_default") == 1.0)
        .count();
    assert_eq!(defaults, 1);
    // the library counts the same
    let g = SweepGrid {
        width: 200,
        height: 150,
        timing_rounds: 1,
        cases: vec![CaseKind::Noise, CaseKind::Strain],
        subsets: vec![11, 21],
        steps: vec![15],
        windows: vec![7],
        orders: vec![1],
        kernels: vec![Kernel::QuinticBSpline],
        prefilters: vec![0.7],
        tolerances: vec![1e-2],
        shape_orders: vec![1],
        ..SweepGrid::quick()
    };
    assert_eq!(expected_rows(&g), 11);
    // without a strain case the three strain rows go
    let g = SweepGrid {
        cases: vec![CaseKind::Noise],
        ..g
    };
    assert_eq!(expected_rows(&g), 8);
    let _ = std::fs::remove_dir_all(&dir);
}
