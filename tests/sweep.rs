//! The settings sweep: the quick grid through the CLI (CSV columns and rows, valid PNG charts,
//! sane trends), the Pareto front on hand-made points, and the `--like` speckle fit on frames
//! rendered with known parameters.

use dicurve::image::Image;
use dicurve::sweep::{
    expected_rows, fit_speckle, front_gap, pareto_front, SweepGrid, CSV_COLUMNS, METRICS,
};
use dicurve::synth::{add_noise, render, Deformation, SpeckleParams, SpecklePattern};
use std::path::PathBuf;
use std::process::Command;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dicurve-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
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
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
