//! Side-view curvature against the synthetic renderer's exact geometry: 22 px strip, 1375 px
//! arc, clamp block at the root, 4 x 4 supersampling, 1 % noise, 14-bit quantisation.

mod common;

use common::cli::dicurve_command;
use common::frames::to_14_bit;
use common::scratch::fresh;
use dicurve::curvature::{measure_side_view, Curvature, CurvatureOptions, RootSide};
use dicurve::image::{quantise, Image};
use dicurve::synth::{add_noise, render_side_view, SideViewParams, SideViewTruth};
use dicurve::Error;

fn noisy(p: &SideViewParams, seed: u64) -> Image {
    let mut img = render_side_view(p).unwrap();
    add_noise(&mut img, 0.01, seed).unwrap();
    to_14_bit(&img)
}

fn full(curvature: f64) -> SideViewParams {
    SideViewParams {
        curvature,
        ..Default::default()
    }
}

/// A smaller view where the size does not matter.
fn small() -> SideViewParams {
    SideViewParams {
        width: 640,
        height: 400,
        arc_length: 450.0,
        curvature: 1.0 / 900.0,
        clamp_length: 60.0,
        clamp_height: 60.0,
        ..Default::default()
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

fn measure(img: &Image) -> Curvature {
    measure_side_view(img, &CurvatureOptions::default()).unwrap()
}

fn check_geometry(m: &Curvature, t: &SideViewTruth, what: &str) {
    assert!(
        (m.chord_px - t.chord).abs() <= 0.5,
        "{what}: chord {} vs {}",
        m.chord_px,
        t.chord
    );
    assert!(
        (m.dome_px - t.dome).abs() <= 0.5,
        "{what}: dome {} vs {}",
        m.dome_px,
        t.dome
    );
    assert!(
        dist(m.root, t.root) <= 0.5,
        "{what}: root {:?} vs {:?}",
        m.root,
        t.root
    );
    assert!(
        dist(m.tip, t.tip) <= 0.5,
        "{what}: tip {:?} vs {:?}",
        m.tip,
        t.tip
    );
}

#[test]
fn curvature_within_half_percent_for_radii_400_to_10000_both_ways() {
    let mut worst = (0.0f64, 0.0f64);
    for (i, &r) in [400.0, -400.0, 800.0, -2000.0, 5000.0, -10000.0, 10000.0]
        .iter()
        .enumerate()
    {
        let p = full(1.0 / r);
        let t = p.truth().unwrap();
        let m = measure(&noisy(&p, 11 + i as u64));
        let k = 1.0 / r;
        let e_cd = (m.curvature_per_px - k).abs() / k.abs();
        let e_c = (m.circle.curvature_per_px - k).abs() / k.abs();
        println!(
            "R {r:>7}: chord/dome κ err {:.4} %, circle κ err {:.4} %, chord err {:+.3} px, dome err {:+.3} px, rms {:.4} px",
            100.0 * e_cd,
            100.0 * e_c,
            m.chord_px - t.chord,
            m.dome_px - t.dome,
            m.circle.rms_residual_px
        );
        assert!(
            e_cd <= 0.005,
            "R {r}: chord/dome κ {} (err {e_cd})",
            m.curvature_per_px
        );
        assert!(
            e_c <= 0.005,
            "R {r}: circle κ {} (err {e_c})",
            m.circle.curvature_per_px
        );
        assert!(m.clamp_found, "R {r}: clamp not found");
        assert!(!m.non_circular, "R {r}: flagged non-circular");
        check_geometry(&m, &t, &format!("R {r}"));
        worst = (worst.0.max(e_cd), worst.1.max(e_c));
    }
    println!(
        "worst relative κ error: chord/dome {:.4} %, circle {:.4} %",
        100.0 * worst.0,
        100.0 * worst.1
    );
}

#[test]
fn flat_strip_has_zero_curvature() {
    let p = full(0.0);
    let t = p.truth().unwrap();
    let m = measure(&noisy(&p, 3));
    println!(
        "flat: κ {:.3e}, circle κ {:.3e}, dome {:.4} px",
        m.curvature_per_px, m.circle.curvature_per_px, m.dome_px
    );
    assert!(m.curvature_per_px.abs() < 1e-5);
    assert!(m.circle.curvature_per_px.abs() < 1e-5);
    assert!(m.radius_px.abs() > 1e5 && m.circle.radius_px.abs() > 1e5);
    check_geometry(&m, &t, "flat");
}

#[test]
fn clothoid_is_flagged_by_the_circle_residual() {
    // κ from 1/2000 at the root to about 1/650 at the free end
    let p = SideViewParams {
        curvature_rate: 1.0e-6,
        ..full(1.0 / 2000.0)
    };
    let t = p.truth().unwrap();
    let m = measure(&noisy(&p, 5));
    let k_cd = 1.0 / t.chord_dome_radius;
    println!(
        "clothoid: circle rms {:.3} px, chord/dome κ {:.4e} (truth chord/dome {:.4e})",
        m.circle.rms_residual_px, m.curvature_per_px, k_cd
    );
    assert!(m.non_circular, "rms {}", m.circle.rms_residual_px);
    assert!(m.circle.rms_residual_px > 1.0);
    assert!(m.curvature_per_px.is_finite() && m.curvature_per_px > 0.0);
    assert!((m.curvature_per_px - k_cd).abs() / k_cd <= 0.005);
    check_geometry(&m, &t, "clothoid");
}

#[test]
fn rotated_and_reversed_strips_match_the_truth() {
    // hanging down from a clamp at the top, bending to the right; and a strip pointing left
    let cases = [
        SideViewParams {
            width: 400,
            height: 640,
            root: Some([170.0, 90.0]),
            root_angle_deg: Some(-90.0),
            ..small()
        },
        SideViewParams {
            root: Some([560.0, 200.0]),
            root_angle_deg: Some(170.0),
            curvature: -1.0 / 700.0,
            ..small()
        },
    ];
    for (i, p) in cases.iter().enumerate() {
        let t = p.truth().unwrap();
        let m = measure(&noisy(p, 20 + i as u64));
        let k = 1.0 / t.chord_dome_radius;
        println!(
            "case {i}: κ {:.5e} vs {k:.5e}, circle {:.5e} vs |{:.5e}|",
            m.curvature_per_px, m.circle.curvature_per_px, p.curvature
        );
        assert!((m.curvature_per_px - k).abs() / k.abs() <= 0.005);
        // the truth's sign: the dome's side of the chord (chord oriented left to right)
        let kc = p.curvature.abs() * t.dome.signum();
        assert!((m.circle.curvature_per_px - kc).abs() / kc.abs() <= 0.005);
        check_geometry(&m, &t, &format!("case {i}"));
    }
}

#[test]
fn root_side_option_picks_the_root_without_a_clamp() {
    let p = SideViewParams {
        clamp_length: 0.0,
        root: Some([560.0, 200.0]),
        root_angle_deg: Some(180.0),
        ..small()
    };
    let t = p.truth().unwrap();
    let img = noisy(&p, 8);
    let opts = CurvatureOptions {
        root_side: Some(RootSide::Right),
        ..Default::default()
    };
    let m = measure_side_view(&img, &opts).unwrap();
    assert!(!m.clamp_found);
    check_geometry(&m, &t, "no clamp, root right");
    let left = CurvatureOptions {
        root_side: Some(RootSide::Left),
        ..Default::default()
    };
    let m2 = measure_side_view(&img, &left).unwrap();
    assert!(dist(m2.root, t.tip) <= 0.5 && dist(m2.tip, t.root) <= 0.5);
    assert!((m2.curvature_per_px - m.curvature_per_px).abs() / m.curvature_per_px.abs() < 1e-3);
}

fn measurement_error(img: &Image) -> String {
    match measure_side_view(img, &CurvatureOptions::default()) {
        Err(Error::Measurement(msg)) => msg,
        other => panic!("expected a measurement error, got {other:?}"),
    }
}

#[test]
fn image_without_strip_is_refused() {
    let mut img = Image::filled(400, 300, 0.08).unwrap();
    add_noise(&mut img, 0.01, 1).unwrap();
    let msg = measurement_error(&to_14_bit(&img));
    assert!(msg.contains("no strip"), "{msg}");
    let msg = measurement_error(&Image::filled(100, 80, 0.3).unwrap());
    assert!(msg.contains("no strip"), "{msg}");
}

fn two_strips() -> Image {
    let a = SideViewParams {
        root: Some([110.0, 120.0]),
        root_angle_deg: Some(0.0),
        ..small()
    };
    let b = SideViewParams {
        root: Some([110.0, 330.0]),
        root_angle_deg: Some(0.0),
        ..small()
    };
    let (ia, ib) = (noisy(&a, 1), noisy(&b, 2));
    let data = ia
        .data()
        .iter()
        .zip(ib.data())
        .map(|(x, y)| x.max(*y))
        .collect();
    Image::new(ia.width(), ia.height(), data).unwrap()
}

#[test]
fn two_strips_are_refused() {
    let msg = measurement_error(&two_strips());
    assert!(msg.contains("2 strips"), "{msg}");
}

fn touching_border() -> Image {
    // free end runs off the right edge
    let p = SideViewParams {
        root: Some([260.0, 200.0]),
        root_angle_deg: Some(0.0),
        curvature: 1.0 / 3000.0,
        ..small()
    };
    noisy(&p, 4)
}

#[test]
fn strip_touching_the_border_is_refused() {
    let msg = measurement_error(&touching_border());
    assert!(msg.contains("border"), "{msg}");
    // the strip's side touching the top edge
    let p = SideViewParams {
        root: Some([100.0, 10.0]),
        root_angle_deg: Some(0.0),
        curvature: -1.0 / 3000.0,
        ..small()
    };
    let msg = measurement_error(&noisy(&p, 6));
    assert!(msg.contains("border"), "{msg}");
}

#[test]
fn cli_measures_the_good_images_and_reports_the_bad_ones() {
    use dicurve::image::{encode, OutputFormat};
    let dir = fresh(std::env::temp_dir().join(format!("dicurve-curv-cli-{}", std::process::id())));
    let save = |name: &str, img: &Image| {
        let st = quantise(img, 14, false).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, encode(&st, OutputFormat::Tiff, Some(16383)).unwrap()).unwrap();
        path
    };
    let good_p = small();
    let good = save("good.tif", &noisy(&good_p, 9));
    let mut blank = Image::filled(300, 200, 0.08).unwrap();
    add_noise(&mut blank, 0.01, 2).unwrap();
    let blank = save("blank.tif", &blank);
    let two = save("two.tif", &two_strips());
    let border = save("border.tif", &touching_border());
    let csv = dir.join("out.csv");
    let ov = dir.join("overlays");
    let out = dicurve_command()
        .arg("curvature")
        .args([&blank, &good, &two, &border])
        .args(["--px-per-mm", "40", "-o"])
        .arg(&csv)
        .arg("--overlay")
        .arg(&ov)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with(
        "file,chord_px,dome_px,radius_px,curvature_per_px,chord_mm,dome_mm,curvature_per_mm,circle_"
    ));
    assert!(lines[0].ends_with(",error"));
    assert_eq!(lines.len(), 5, "{text}");
    let ncol = lines[0].split(',').count();
    let fields = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
    let g = fields(lines[2]);
    assert_eq!(g.len(), ncol);
    let t = good_p.truth().unwrap();
    let chord: f64 = g[1].parse().unwrap();
    let k: f64 = g[4].parse().unwrap();
    let k_mm: f64 = g[7].parse().unwrap();
    assert!((chord - t.chord).abs() < 0.5);
    assert!((k - good_p.curvature).abs() / good_p.curvature < 0.005);
    assert!((k_mm - 40.0 * k).abs() < 1e-9);
    assert!(g[ncol - 1].is_empty());
    for (l, word) in [
        (lines[1], "no strip"),
        (lines[3], "2 strips"),
        (lines[4], "border"),
    ] {
        assert!(l.contains(word), "{l}");
        assert!(l.split(',').nth(1).is_some_and(str::is_empty), "{l}");
    }
    assert!(ov.join("good.overlay.png").is_file());
    // stdout without -o
    let out = dicurve_command()
        .arg("curvature")
        .arg(&good)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let s = String::from_utf8_lossy(&out.stdout);
    assert_eq!(s.lines().count(), 2);
    let row = fields(s.lines().nth(1).unwrap());
    assert!(row[5].is_empty() && row[6].is_empty() && row[7].is_empty());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn clamp_block_may_run_off_the_image() {
    let p = SideViewParams {
        root: Some([35.0, 200.0]),
        root_angle_deg: Some(0.0),
        ..small()
    };
    let t = p.truth().unwrap();
    let m = measure(&noisy(&p, 12));
    assert!(m.clamp_found);
    let k = 1.0 / t.chord_dome_radius;
    assert!((m.curvature_per_px - k).abs() / k <= 0.005);
    check_geometry(&m, &t, "clamp cut by the border");
}
