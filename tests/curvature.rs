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
        // the chord is horizontal here, so at R 400 the root tangent leans past vertical (the
        // strip turns 197°) and the sign is that of the mirrored strip (the truth's)
        let k = t.dome.signum() / r.abs();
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

/// Strongly curled strips (issue 18): arc lengths 1375 and 700 px, from nearly flat to 315–320°
/// of turning, both bending senses, leaving a clamp on the left (root tangent +x) and on the right
/// (−x), at 1 % noise. The sign follows the turning sense (`crate::curvature` docs), so the
/// renderer's curvature k (clockwise on screen positive) is measured as k for a clamp on the left
/// and −k for one on the right; |κ| within 0.2 % for chord/dome and the circle fit (0.5 % for
/// the one case whose dome is under 10 px: 700 px at R 10000). Strips that close on themselves
/// are in `nearly_closed_strips_are_refused_or_right`.
#[test]
fn curled_strips_keep_their_sign_and_curvature_past_a_half_circle() {
    let mut worst = (0.0f64, 0.0f64);
    let mut n = 0;
    for (arc, radii) in [
        (1375.0, &[10000.0, 2000.0, 800.0, 400.0, 300.0, 250.0][..]),
        (700.0, &[10000.0, 1000.0, 300.0, 200.0, 150.0][..]),
    ] {
        for &r in radii {
            for sense in [1.0, -1.0] {
                for angle in [0.0, 180.0] {
                    let k = sense / r;
                    let p = SideViewParams {
                        arc_length: arc,
                        curvature: k,
                        root_angle_deg: Some(angle),
                        ..Default::default()
                    };
                    let m = measure(&noisy(&p, 40 + n));
                    n += 1;
                    let expected = if angle == 0.0 { k } else { -k };
                    assert_eq!(
                        p.truth().unwrap().dome.signum(),
                        expected.signum(),
                        "the truth's sign"
                    );
                    let e_cd = (m.curvature_per_px - expected).abs() / k.abs();
                    let e_c = (m.circle.curvature_per_px - expected).abs() / k.abs();
                    let what = format!(
                        "arc {arc}, R {r}, sense {sense}, clamp {}: turning {:.0}°",
                        if angle == 0.0 { "left" } else { "right" },
                        m.turning_deg
                    );
                    // a 700 px strip at R 10000 domes by only 6 px: there 0.2 % is 0.012 px of
                    // dome, below what 1 % noise allows (measured 0.43 %); held to 0.5 %
                    let allowed = if arc * arc / (8.0 * r) < 10.0 {
                        0.005
                    } else {
                        0.002
                    };
                    println!(
                        "{what}: κ error {:.3} %, circle {:.3} %",
                        100.0 * e_cd,
                        100.0 * e_c
                    );
                    assert!(
                        e_cd <= allowed,
                        "{what}: κ {} against {expected}",
                        m.curvature_per_px
                    );
                    assert!(
                        e_c <= allowed,
                        "{what}: circle κ {} against {expected}",
                        m.circle.curvature_per_px
                    );
                    let turn = (arc / r).to_degrees() * expected.signum();
                    // the reported turning angle: the used centre line's, carried over the end
                    // margins at its mean rate
                    assert!(
                        (m.turning_deg - turn).abs() <= (0.02 * turn.abs()).max(3.0),
                        "{what} against {turn:.0}°"
                    );
                    assert_eq!(m.dome_px.signum(), expected.signum(), "{what}");
                    if allowed < 0.005 {
                        worst = (worst.0.max(e_cd), worst.1.max(e_c));
                    }
                }
            }
        }
    }
    println!(
        "{n} curled strips: worst κ error (domes of 10 px and more) chord/dome {:.4} %, circle {:.4} %",
        100.0 * worst.0,
        100.0 * worst.1
    );
}

/// Nearly closed strips: the tip comes within reach of the clamp block (700 px at R 125: 321°;
/// 1375 px at R 230 and 220: 342° and 358°) and a strip past a full turn (1375 px at R 200:
/// 394°), clamp on either side. The result must be an error or right, never a wrong number. Where
/// the tip touches the clamp or the strip overlaps itself, the region encloses a patch of
/// background and is refused. (Before that check, session 8 measured 6 of these 8 wrong, e.g.
/// κ 0.0237 /px against −0.008.) A dark speck inside a strip encloses a small patch and is not
/// refused.
#[test]
fn nearly_closed_strips_are_refused_or_right() {
    let mut wrong: Vec<String> = Vec::new();
    // nearly closed: the tip comes within reach of the clamp block (700 px at R 125: 321°,
    // 1375 px at R 230: 342°); the tracing may be confused there, but the result is either an
    // error or right, never a wrong number
    // and past a full turn (1375 px at R 200: 394°)
    for (arc, r) in [
        (700.0, 125.0),
        (1375.0, 230.0),
        (1375.0, 220.0),
        (1375.0, 200.0),
    ] {
        for angle in [0.0, 180.0] {
            let p = SideViewParams {
                arc_length: arc,
                curvature: 1.0 / r,
                root_angle_deg: Some(angle),
                ..Default::default()
            };
            let expected = if angle == 0.0 { 1.0 / r } else { -1.0 / r };
            match measure_side_view(&noisy(&p, 90), &CurvatureOptions::default()) {
                Ok(m) => {
                    let e = (m.curvature_per_px - expected).abs() / expected.abs();
                    println!(
                        "arc {arc}, R {r}, angle {angle}: κ error {:.3} %",
                        100.0 * e
                    );
                    if e > 0.002 {
                        wrong.push(format!(
                            "arc {arc}, R {r}, angle {angle}: {} against {expected}",
                            m.curvature_per_px
                        ));
                    }
                }
                Err(e) => println!("arc {arc}, R {r}, angle {angle}: refused: {e}"),
            }
        }
    }
    assert!(wrong.is_empty(), "wrong numbers: {wrong:?}");
    // a 5 x 5 px dark speck inside an ordinary strip: measured as usual
    let p = full(1.0 / 800.0);
    let t = p.truth().unwrap();
    let mut img = noisy(&p, 91);
    let mid = t.centre_line[t.centre_line.len() / 2];
    let (w, data) = (img.width(), img.data_mut());
    for dy in -2..=2i64 {
        for dx in -2..=2i64 {
            let (x, y) = (mid[0].round() as i64 + dx, mid[1].round() as i64 + dy);
            data[y as usize * w + x as usize] = 0.05;
        }
    }
    let m = measure_side_view(&img, &CurvatureOptions::default()).unwrap();
    assert!(
        (m.curvature_per_px - 1.0 / 800.0).abs() * 800.0 < 0.005,
        "{}",
        m.curvature_per_px
    );
}
