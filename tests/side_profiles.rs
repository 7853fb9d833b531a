//! κ(s) and stiffener segment means through `dicurve curvature` and `dicurve process`: the
//! files (`kappa_profile.csv`, `segments.csv`), their units, the report's side-view section and
//! the `[side]` table's checks, on side views of known piecewise-constant curvature.

mod common;

use common::cli::{assert_success, dicurve_command as bin};
use common::scratch::temp_scratch;
use dicurve::image::{encode, quantise, OutputFormat};
use dicurve::process::capture::{parse_manifest, resolve};
use dicurve::process::{process, ProcessOptions};
use dicurve::synth::{add_noise, render_side_view, KappaPiece, SideViewParams};
use std::path::Path;

const SCALE: f64 = 20.0; // px/mm

/// A 700 px strip: arcs of `a`, `b`, `a` joined by straight stiffeners at 150–300 and 500–600 px.
fn view(a: f64, b: f64) -> SideViewParams {
    SideViewParams {
        width: 900,
        height: 600,
        thickness: 16.0,
        arc_length: 700.0,
        clamp_length: 60.0,
        clamp_height: 60.0,
        kappa_pieces: vec![
            KappaPiece::constant(150.0, a),
            KappaPiece::constant(150.0, 0.0),
            KappaPiece::constant(200.0, b),
            KappaPiece::constant(100.0, 0.0),
            KappaPiece::constant(100.0, a),
        ],
        ..Default::default()
    }
}

/// (file name, arc curvature a, b) of the capture's side frames.
const FRAMES: [(&str, f64, f64); 3] = [
    ("side_1.0kV.tif", 1.0 / 900.0, 1.0 / 600.0),
    ("side_2.0kV.tif", 1.0 / 450.0, 1.0 / 300.0),
    ("side_3.0kV.tif", 1.0 / 300.0, 1.0 / 200.0),
];

fn write_frames(dir: &Path) {
    std::fs::create_dir_all(dir.join("side")).unwrap();
    for (i, (name, a, b)) in FRAMES.iter().enumerate() {
        let mut img = render_side_view(&view(*a, *b)).unwrap();
        add_noise(&mut img, 0.01, 70 + i as u64).unwrap();
        let tif = encode(
            &quantise(&img, 14, false).unwrap(),
            OutputFormat::Tiff,
            Some(16383),
        );
        std::fs::write(dir.join("side").join(name), tif.unwrap()).unwrap();
    }
}

fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

/// Checks one frame's segments (rows of segments.csv for `file`) against the truth, in 1/mm.
fn check_segments(head: &[String], rows: &[Vec<String>], file: &str, a: f64, b: f64) {
    let mine: Vec<&Vec<String>> = rows.iter().filter(|r| r[0].ends_with(file)).collect();
    assert_eq!(mine.len(), 5, "{file}: {mine:?}");
    let (kind, k) = (col(head, "kind"), col(head, "kappa_per_mm"));
    let expect = [
        ("between", a),
        ("stiffener", 0.0),
        ("between", b),
        ("stiffener", 0.0),
        ("between", a),
    ];
    for (r, (want_kind, want)) in mine.iter().zip(expect) {
        assert_eq!(r[kind], want_kind);
        let got: f64 = r[k].parse().unwrap();
        let want = want * SCALE;
        let tol = 0.02 * if want == 0.0 { a * SCALE } else { want };
        assert!(
            (got - want).abs() <= tol,
            "{file} {want_kind}: {got} 1/mm against {want}"
        );
    }
}

#[test]
fn process_writes_profiles_segments_and_the_report_section() {
    let dir = temp_scratch("side_profiles", "process");
    write_frames(&dir);
    std::fs::write(
        dir.join("capture.toml"),
        format!(
            "scale_px_per_mm = {SCALE}\n\n[side]\nkappa_window_mm = 4\n\
             stiffeners_mm = [[7.5, 15.0], [25.0, 30.0]]\n"
        ),
    )
    .unwrap();
    let c = resolve(&dir).unwrap();
    assert_eq!(c.side.kappa_window_px, 80.0);
    assert_eq!(c.side.stiffeners_px, vec![[150.0, 300.0], [500.0, 600.0]]);
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    process(&c, &o, &mut |_| {}).unwrap();
    // segments.csv: 5 segments per frame, in 1/mm with the scale
    let (head, rows) = read_csv(&out.join("segments.csv"));
    assert_eq!(rows.len(), 15);
    for (name, a, b) in FRAMES {
        check_segments(&head, &rows, name, a, b);
    }
    // kappa_profile.csv of each frame: mm columns are px columns over the scale
    for (name, a, _) in FRAMES {
        let id = name.trim_end_matches(".tif");
        let (head, rows) = read_csv(&out.join("side").join(id).join("kappa_profile.csv"));
        assert_eq!(
            head,
            [
                "s_px",
                "s_mm",
                "x_px",
                "y_px",
                "kappa_per_px",
                "kappa_per_mm"
            ]
        );
        assert!(rows.len() > 500, "{} rows", rows.len());
        let mut near_root = Vec::new();
        for r in &rows {
            let v: Vec<f64> = r.iter().map(|c| c.parse().unwrap()).collect();
            assert!((v[1] - v[0] / SCALE).abs() < 1e-9);
            assert!((v[5] - v[4] * SCALE).abs() < 1e-9);
            // the first arc, a window (80 px) clear of its joint at 150 px
            if v[0] > 40.0 && v[0] < 110.0 {
                near_root.push(v[4]);
            }
        }
        let mean = near_root.iter().sum::<f64>() / near_root.len() as f64;
        assert!(
            (mean - a).abs() < 0.03 * a,
            "{name}: κ near the root {mean} against {a}"
        );
    }
    // summary and report
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["settings"]["side"]["kappa_window_px"], 80.0);
    let rec = s["frames"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["record"]["view"] == "side")
        .unwrap();
    let side = &rec["record"]["side"];
    assert_eq!(side["segments"].as_array().unwrap().len(), 5);
    assert!(side["kappa_profile"].as_array().unwrap().len() > 100);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Side views: curvature along the arc"));
    assert!(html.contains("stiffener 7.5–15 mm"), "segment table heads");
    assert_eq!(
        html.matches("href=\"side/side_").count(),
        3,
        "overlay links"
    );
    for (name, _, _) in FRAMES {
        let id = name.trim_end_matches(".tif");
        assert!(out.join("side").join(id).join("overlay.png").is_file());
        assert!(html.contains(&format!("href=\"side/{id}/overlay.png\"")));
    }
    // changing the window recomputes the side frames (it enters their hash)
    std::fs::write(
        dir.join("capture.toml"),
        format!("scale_px_per_mm = {SCALE}\n\n[side]\nkappa_window_px = 60\n"),
    )
    .unwrap();
    let c = resolve(&dir).unwrap();
    let mut recomputed = 0;
    process(&c, &o, &mut |e| {
        if e.stage == "curvature" && e.state == "start" {
            recomputed += 1;
        }
    })
    .unwrap();
    assert_eq!(recomputed, 3);
    // without stiffeners no segments.csv: the first run's must not stay behind as if current
    assert!(!out.join("segments.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn curvature_command_writes_profiles_and_segments() {
    let dir = temp_scratch("side_profiles", "cli");
    write_frames(&dir);
    let (name, a, b) = FRAMES[1];
    let img = dir.join("side").join(name);
    let o = bin()
        .arg("curvature")
        .arg(&img)
        .args(["--px-per-mm", &SCALE.to_string()])
        .arg("--profiles")
        .arg(dir.join("prof"))
        .arg("--overlay")
        .arg(dir.join("ov"))
        .args(["--stiffeners-mm", "7.5:15,25:30", "--kappa-window", "80"])
        .arg("--segments")
        .arg(dir.join("segments.csv"))
        .arg("-o")
        .arg(dir.join("curvature.csv"))
        .output()
        .unwrap();
    assert_success(&o);
    let (head, rows) = read_csv(&dir.join("segments.csv"));
    check_segments(&head, &rows, name, a, b);
    let id = name.trim_end_matches(".tif");
    assert!(dir
        .join("prof")
        .join(format!("{id}.kappa_profile.csv"))
        .is_file());
    assert!(dir.join("ov").join(format!("{id}.overlay.png")).is_file());
    // px stiffeners give the same segments
    let o = bin()
        .arg("curvature")
        .arg(&img)
        .args(["--stiffeners", "150:300,500:600"])
        .arg("--segments")
        .arg(dir.join("segments_px.csv"))
        .output()
        .unwrap();
    assert_success(&o);
    let (h2, r2) = read_csv(&dir.join("segments_px.csv"));
    let k = col(&h2, "kappa_per_px");
    let k_mm = col(&head, "kappa_per_mm");
    for (p, q) in r2.iter().zip(&rows) {
        let (px, mm): (f64, f64) = (p[k].parse().unwrap(), q[k_mm].parse().unwrap());
        assert!((px * SCALE - mm).abs() < 1e-9 * mm.abs().max(1.0));
    }
    // nonsense is refused with a clear message and exit code 2
    for (args, text) in [
        (
            vec!["--stiffeners", "300:150", "--segments", "x.csv"],
            "stiffener 1",
        ),
        (
            vec!["--stiffeners", "a:b", "--segments", "x.csv"],
            "not a number",
        ),
        (
            vec!["--stiffeners-mm", "1:2", "--segments", "x.csv"],
            "px-per-mm",
        ),
        (vec!["--stiffeners", "1:2"], "segments"),
        (vec!["--kappa-window", "0"], "curvature window"),
    ] {
        let o = bin()
            .arg("curvature")
            .arg(&img)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_ne!(o.status.code(), Some(0), "{args:?} accepted");
        assert!(err.contains(text), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn side_table_errors_name_line_and_key() {
    for (text, key, line, says) in [
        (
            "[side]\nkappa_window_px = -3\n",
            "side.kappa_window_px",
            2,
            "positive",
        ),
        (
            "[side]\nkappa_window_mm = 2\nkappa_window_px = 40\n",
            "side.kappa_window_px",
            3,
            "not both",
        ),
        (
            "[side]\nkappa_window_mm = 2\n",
            "side.kappa_window_mm",
            2,
            "scale_px_per_mm",
        ),
        (
            "scale_px_per_mm = 20\n[side]\nstiffeners_mm = [[5, 9], [8, 12]]\n",
            "side.stiffeners_mm",
            3,
            "stiffener 2",
        ),
        (
            "[side]\nstiffeners_px = [[50, 20]]\n",
            "side.stiffeners_px",
            2,
            "stiffener 1",
        ),
        (
            "[side]\nstiffner_px = [[50, 20]]\n",
            "side.stiffner_px",
            2,
            "unknown field",
        ),
    ] {
        let e = parse_manifest(text).unwrap_err().to_string();
        assert!(
            e.contains(&format!("line {line}")) && e.contains(key) && e.contains(says),
            "{text:?}: {e}"
        );
    }
}
