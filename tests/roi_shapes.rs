//! ROI shapes (rectangles, polygons, circles; added or cut; px or mm) select exactly the grid
//! points whose centres they cover, through `dicurve correlate --roi-file` and `process` with
//! `[[dic.shapes]]`; bad shapes get errors naming the line and key.

mod common;

use common::cli::{assert_success, dicurve_command as bin};
use common::scratch::temp_scratch;
use dicurve::process::capture::{parse_manifest, resolve};
use dicurve::process::{process, ProcessOptions};
use std::collections::BTreeSet;
use std::path::Path;

/// (x, y, status) of every row of a field.csv.
fn statuses(p: &Path) -> Vec<(f64, f64, String)> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (x, y, s) = (col("x_px"), col("y_px"), col("status"));
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (
                v[x].parse().unwrap(),
                v[y].parse().unwrap(),
                v[s].to_string(),
            )
        })
        .collect()
}

/// The region the test's shapes describe, written out independently: a circle centred
/// (140, 150) of radius 90 and the triangle (220, 40), (380, 60), (300, 260), less the
/// rectangle 120 ≤ x < 170, 130 ≤ y < 175.
fn inside(x: f64, y: f64) -> bool {
    let circle = (x - 140.0).powi(2) + (y - 150.0).powi(2) <= 90.0 * 90.0;
    // the triangle by the signs of the three edge functions
    let (a, b, c) = ([220.0, 40.0], [380.0, 60.0], [300.0, 260.0]);
    let edge = |p: [f64; 2], q: [f64; 2]| (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]);
    let (e1, e2, e3) = (edge(a, b), edge(b, c), edge(c, a));
    let triangle = (e1 > 0.0 && e2 > 0.0 && e3 > 0.0) || (e1 < 0.0 && e2 < 0.0 && e3 < 0.0);
    let cut = (120.0..170.0).contains(&x) && (130.0..175.0).contains(&y);
    (circle || triangle) && !cut
}

const SHAPES: &str = "[[shapes]]\nshape = \"circle\"\ncentre = [140, 150]\nradius = 90\n\n\
    [[shapes]]\nshape = \"polygon\"\npoints = [[220, 40], [380, 60], [300, 260]]\n\n\
    [[shapes]]\nshape = \"rectangle\"\nmode = \"cut\"\nrect = [120, 130, 170, 175]\n";

/// Every grid point whose centre the region covers is measured (ok: a plain translation of a
/// dense speckle), every other one is outside-mask; returns the number of points inside.
fn check_selection(rows: &[(f64, f64, String)], inside: impl Fn(f64, f64) -> bool) -> usize {
    let mut n_in = 0;
    for (x, y, s) in rows {
        if inside(*x, *y) {
            n_in += 1;
            assert_eq!(s, "ok", "({x}, {y}) is inside the ROI");
        } else {
            assert_eq!(s, "outside-mask", "({x}, {y}) is outside the ROI");
        }
    }
    n_in
}

#[test]
fn roi_file_selects_exactly_the_covered_grid_points() {
    let dir = temp_scratch("roi_shapes", "cli");
    let o = bin()
        .args([
            "synth",
            "--case",
            "translation",
            "--width",
            "400",
            "--height",
            "300",
            "-o",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert_success(&o);
    std::fs::write(dir.join("shapes.toml"), SHAPES).unwrap();
    let o = bin()
        .arg("correlate")
        .arg(dir.join("ref.tif"))
        .arg(dir.join("def.tif"))
        .arg("-o")
        .arg(dir.join("out"))
        .arg("--roi-file")
        .arg(dir.join("shapes.toml"))
        .args(["--formats", "csv"])
        .output()
        .unwrap();
    assert_success(&o);
    let rows = statuses(&dir.join("out").join("field.csv"));
    let n = check_selection(&rows, inside);
    println!("{n} of {} grid points inside the ROI", rows.len());
    assert!(n > 500 && n < rows.len() - 500, "{n}");
    // the same region in mm (scale 10 px/mm) selects the same points
    let mm = SHAPES
        .replace(
            "centre = [140, 150]\nradius = 90",
            "unit = \"mm\"\ncentre = [14, 15]\nradius = 9",
        )
        .replace(
            "points = [[220, 40], [380, 60], [300, 260]]",
            "unit = \"mm\"\npoints = [[22, 4], [38, 6], [30, 26]]",
        );
    std::fs::write(dir.join("shapes_mm.toml"), mm).unwrap();
    let run = |file: &str, scale: Option<&str>| {
        let mut c = bin();
        c.arg("correlate")
            .arg(dir.join("ref.tif"))
            .arg(dir.join("def.tif"))
            .arg("-o")
            .arg(dir.join("out_mm"))
            .arg("--roi-file")
            .arg(dir.join(file))
            .args(["--formats", "csv"]);
        if let Some(s) = scale {
            c.args(["--px-per-mm", s]);
        }
        c.output().unwrap()
    };
    assert_success(&run("shapes_mm.toml", Some("10")));
    let rows_mm = statuses(&dir.join("out_mm").join("field.csv"));
    assert_eq!(rows, rows_mm);
    // mm without a scale, a bad shape and a missing file are clear errors
    let o = run("shapes_mm.toml", None);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("[[shapes]] 1, key `unit`") && err.contains("scale"),
        "{err}"
    );
    std::fs::write(
        dir.join("bad.toml"),
        "[[shapes]]\nshape = \"circle\"\ncentre = [1, 2]\n",
    )
    .unwrap();
    let err = String::from_utf8_lossy(&run("bad.toml", None).stderr).to_string();
    assert!(err.contains("key `radius`"), "{err}");
    std::fs::write(
        dir.join("typo.toml"),
        "[[shapes]]\nshape = \"circle\"\nradios = 3\n",
    )
    .unwrap();
    let err = String::from_utf8_lossy(&run("typo.toml", None).stderr).to_string();
    assert!(err.contains("radios"), "{err}");
    let err = String::from_utf8_lossy(&run("missing.toml", None).stderr).to_string();
    assert!(err.contains("missing.toml"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn capture_shapes_select_the_same_points_and_are_drawn() {
    let dir = temp_scratch("roi_shapes", "process");
    dicurve::demo::synthesise(&dir, &dicurve::demo::DemoOptions::small()).unwrap();
    let manifest = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    // a circle, less a polygon (a square turned 45°), over the 400 x 300 frames
    let shapes = "\n[[dic.shapes]]\nshape = \"circle\"\ncentre = [200, 150]\nradius = 110\n\n\
        [[dic.shapes]]\nshape = \"polygon\"\nmode = \"cut\"\npoints = [[200, 110], [240, 150], [200, 190], [160, 150]]\n";
    std::fs::write(dir.join("capture.toml"), format!("{manifest}{shapes}")).unwrap();
    let c = resolve(&dir).unwrap();
    assert_eq!(c.dic.shapes.len(), 2);
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    process(&c, &o, &mut |_| {}).unwrap();
    let expect = |x: f64, y: f64| {
        let circle = (x - 200.0).powi(2) + (y - 150.0).powi(2) <= 110.0 * 110.0;
        let diamond = (x - 200.0).abs() + (y - 150.0).abs() < 40.0;
        circle && !diamond
    };
    let front = out.join("front");
    let mut seen = BTreeSet::new();
    for e in std::fs::read_dir(&front).unwrap().flatten() {
        let csv = e.path().join("field.csv");
        if !csv.is_file() {
            continue; // the reference frame
        }
        let rows = statuses(&csv);
        // points on the diamond's edges are where the two rules may differ: leave them out
        let rows: Vec<_> = rows
            .into_iter()
            .filter(|(x, y, _)| ((x - 200.0).abs() + (y - 150.0).abs() - 40.0).abs() > 0.5)
            .collect();
        for (x, y, s) in &rows {
            let want_in = expect(*x, *y);
            assert_eq!(s == "outside-mask", !want_in, "({x}, {y}): {s}");
        }
        assert!(e.path().join("eyy_preview.png").is_file());
        seen.insert(e.file_name());
    }
    assert!(seen.len() >= 2, "{seen:?}");
    // the shapes enter the frames' hash: removing them recomputes the front frames
    std::fs::write(dir.join("capture.toml"), &manifest).unwrap();
    let c = resolve(&dir).unwrap();
    let mut redone = 0;
    process(&c, &o, &mut |p| {
        if p.stage == "correlate" && p.state == "start" {
            redone += 1;
        }
    })
    .unwrap();
    assert!(redone >= 2, "{redone}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shape_errors_in_the_manifest_name_line_and_key() {
    for (text, key, line) in [
        (
            "[[dic.shapes]]\nshape = \"circle\"\ncentre = [10, 10]\nradius = 0\n",
            "dic.shapes[0].radius",
            4,
        ),
        (
            "[[dic.shapes]]\nshape = \"rectangle\"\nrect = [0, 0, 5, 5]\n\n[[dic.shapes]]\nshape = \"polygon\"\npoints = [[0, 0], [1, 1]]\n",
            "dic.shapes[1].points",
            7,
        ),
        (
            "[[dic.shapes]]\nshape = \"circle\"\nunit = \"mm\"\ncentre = [1, 1]\nradius = 1\n",
            "dic.shapes[0].unit",
            3,
        ),
        ("[[dic.shapes]]\nshape = \"oval\"\n", "dic.shapes[0].shape", 2),
    ] {
        let e = parse_manifest(text).unwrap_err().to_string();
        assert!(
            e.contains(&format!("line {line}")) && e.contains(key),
            "{text:?}: {e}"
        );
    }
    // mm shapes with a scale are fine
    parse_manifest(
        "scale_px_per_mm = 20\n[[dic.shapes]]\nshape = \"circle\"\nunit = \"mm\"\ncentre = [1, 1]\nradius = 1\n",
    )
    .unwrap();
}
