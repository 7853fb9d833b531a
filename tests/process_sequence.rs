//! `process` with `[dic] reference = "incremental"` and `"auto"`: a 10-frame rigid rotation to
//! 60° (0.5 % noise) as a capture; every frame's field is given at the reference's grid points
//! and matches the truth, each frame records what it was correlated against, a rerun recomputes
//! nothing, `--shard` is refused for such a chain, and the ParaView series lists one step per
//! frame whose legacy VTK file reads back (`common::vtk`) to that frame's field. A listed
//! load–unload cycle is tracked in its listed (time) order.

mod common;

use common::frames::{blobs, draw, identity, pattern};
use common::scratch::temp_scratch;
use dicurve::image::{encode, quantise, OutputFormat};
use dicurve::process::capture::resolve;
use dicurve::process::{process, ProcessOptions};
use dicurve::synth::{add_noise, Deformation};
use std::path::Path;

const N: usize = 10;
const STEP_DEG: f64 = 6.0;
const SIZE: usize = 300;

fn rotation(k: usize) -> Deformation {
    let c = 0.5 * (SIZE as f64 - 1.0);
    Deformation::rotation(STEP_DEG * k as f64, [0.0, 0.0], [c, c])
}

/// A capture of the rotation with frame k at voltage `volt(k)` kV; frame `occluded` (if any)
/// with a flat grey square over the middle of the ROI.
fn write_capture(dir: &Path, mode: &str, volt: &dyn Fn(usize) -> f64, occluded: Option<usize>) {
    std::fs::create_dir_all(dir.join("front")).unwrap();
    let p = pattern(SIZE, SIZE, &blobs(2.0, 5), 0.0);
    let mut manifest = format!(
        "scale_px_per_mm = 10\n\n[dic]\nreference = \"{mode}\"\nroi = [100, 100, 200, 200]\n\
         formats = [\"csv\", \"vtk\"]\n"
    );
    for k in 0..=N {
        let mut img = if k == 0 {
            draw(&p, &identity(), SIZE, SIZE)
        } else {
            draw(&p, &rotation(k), SIZE, SIZE)
        };
        if occluded == Some(k) {
            let mut data = img.data().to_vec();
            for y in 130..170 {
                for x in 130..170 {
                    data[y * SIZE + x] = 0.4;
                }
            }
            img = dicurve::image::Image::new(SIZE, SIZE, data).unwrap();
        }
        add_noise(&mut img, 0.005, 300 + k as u64).unwrap();
        let tif = encode(
            &quantise(&img, 14, false).unwrap(),
            OutputFormat::Tiff,
            Some(16383),
        );
        std::fs::write(dir.join(format!("front/f{k:02}.tif")), tif.unwrap()).unwrap();
        manifest.push_str(&format!(
            "\n[[frames]]\nfile = \"front/f{k:02}.tif\"\nview = \"front\"\nvoltage_kv = {:.2}\n{}",
            volt(k),
            if k == 0 { "reference = true\n" } else { "" }
        ));
    }
    std::fs::write(dir.join("capture.toml"), manifest).unwrap();
}

/// (points lost among the grid's interior, RMS displacement error px) of a frame's field.csv.
fn check_field(csv: &Path, k: usize) -> (usize, f64) {
    let text = std::fs::read_to_string(csv).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .take(4)
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let (xs, ys): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (r[0], r[1])).unzip();
    let (x0, x1) = (
        xs.iter().cloned().fold(f64::MAX, f64::min),
        xs.iter().cloned().fold(f64::MIN, f64::max),
    );
    let (y0, y1) = (
        ys.iter().cloned().fold(f64::MAX, f64::min),
        ys.iter().cloned().fold(f64::MIN, f64::max),
    );
    let (mut lost, mut e2, mut n) = (0, 0.0, 0usize);
    for r in &rows {
        if r[0] == x0 || r[0] == x1 || r[1] == y0 || r[1] == y1 {
            continue;
        }
        if !r[2].is_finite() {
            lost += 1;
            continue;
        }
        let [u, v] = rotation(k).displacement(r[0], r[1]);
        e2 += (r[2] - u).powi(2) + (r[3] - v).powi(2);
        n += 1;
    }
    (lost, (e2 / (2 * n.max(1)) as f64).sqrt())
}

/// Frames `ks` of the capture in `dir` each keep every interior point within 0.05 px RMS.
fn assert_tracked(dir: &Path, ks: std::ops::RangeInclusive<usize>) {
    for k in ks {
        let (lost, rms) = check_field(&dir.join(format!("out/front/f{k:02}/field.csv")), k);
        println!("frame {k}: {lost} interior points lost, rms error {rms:.4} px");
        assert_eq!(lost, 0, "frame {k}");
        assert!(rms <= 0.05, "frame {k}: {rms}");
    }
}

fn run(mode: &str) -> (std::path::PathBuf, serde_json::Value) {
    run_with(mode, mode, &|k| 0.1 * k as f64, None)
}

fn run_with(
    mode: &str,
    name: &str,
    volt: &dyn Fn(usize) -> f64,
    occluded: Option<usize>,
) -> (std::path::PathBuf, serde_json::Value) {
    let dir = temp_scratch("process_sequence", name);
    write_capture(&dir, mode, volt, occluded);
    let c = resolve(&dir).unwrap();
    let o = ProcessOptions {
        out: dir.join("out"),
        ..Default::default()
    };
    let s = process(&c, &o, &mut |_| {}).unwrap();
    assert_eq!(s.failed, 0);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out/summary.json")).unwrap()).unwrap();
    (dir, summary)
}

/// The `front` part of each front frame's record, in frame order.
fn fronts(summary: &serde_json::Value) -> Vec<&serde_json::Value> {
    summary["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| &f["record"]["front"])
        .filter(|f| !f.is_null())
        .collect()
}

/// Each front frame's count of re-found points.
fn refound(summary: &serde_json::Value) -> Vec<u64> {
    fronts(summary)
        .iter()
        .map(|f| f["refound"].as_u64().unwrap())
        .collect()
}

/// What each front frame was correlated against (`None`: the reference).
fn against(summary: &serde_json::Value) -> Vec<Option<String>> {
    fronts(summary)
        .iter()
        .map(|f| f["correlated_against"].as_str().map(String::from))
        .collect()
}

#[test]
fn incremental_capture_tracks_a_60_degree_turn() {
    let (dir, summary) = run("incremental");
    let mut worst: f64 = 0.0;
    for k in 1..=N {
        let (lost, rms) = check_field(&dir.join(format!("out/front/f{k:02}/field.csv")), k);
        println!("frame {k}: {lost} interior points lost, rms error {rms:.4} px");
        assert_eq!(lost, 0, "frame {k}");
        worst = worst.max(rms);
    }
    assert!(worst <= 0.05, "{worst}");
    assert!(refound(&summary).iter().all(|&n| n == 0));
    // the report says how the reference moved and what each frame was against
    let html = std::fs::read_to_string(dir.join("out/report.html")).unwrap();
    assert!(html.contains("incremental: each front frame against the one before"));
    assert!(html.contains("correlated against front/f01.tif"));
    assert!(html.contains("<td>reference</td><td>incremental: each frame against the one before"));
    // the first deformed frame against the reference, each later one against its predecessor
    let a = against(&summary);
    assert_eq!(a[0], None);
    for k in 2..=N {
        assert_eq!(
            a[k - 1].as_deref(),
            Some(format!("front/f{:02}.tif", k - 1).as_str())
        );
    }
    // the ParaView series: one step per deformed frame, time = voltage, each a legacy VTK file
    let series: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out/front.vtk.series")).unwrap()).unwrap();
    let files = series["files"].as_array().unwrap();
    assert_eq!(files.len(), N);
    for (k, f) in files.iter().enumerate() {
        let name = f["name"].as_str().unwrap();
        assert_eq!(name, format!("front/f{:02}/field.vtk", k + 1));
        assert!((f["time"].as_f64().unwrap() - 0.1 * (k + 1) as f64).abs() < 1e-12);
        // each step reads back as a structured grid whose displacements are that frame's
        let vtk =
            common::vtk::read_structured_grid(&std::fs::read(dir.join("out").join(name)).unwrap());
        let (mut e2, mut m) = (0.0, 0usize);
        for (p, d) in vtk.points.iter().zip(&vtk.vectors["displacement"]) {
            if d[0].is_finite() {
                let [u, v] = rotation(k + 1).displacement(p[0], p[1]);
                e2 += (d[0] - u).powi(2) + (d[1] - v).powi(2);
                m += 1;
            }
        }
        assert!(
            m >= vtk.points.len() / 2,
            "{name}: {m} of {}",
            vtk.points.len()
        );
        let rms = (e2 / (2 * m) as f64).sqrt();
        assert!(rms <= 0.05, "{name}: {rms}");
    }
    assert_eq!(summary["vtk_series"]["time"], "voltage");
    // a rerun recomputes nothing
    let c = resolve(&dir).unwrap();
    let o = ProcessOptions {
        out: dir.join("out"),
        ..Default::default()
    };
    let again = process(&c, &o, &mut |_| {}).unwrap();
    assert_eq!(again.recomputed, 0);
    // a shard would cut the chain
    let o = ProcessOptions {
        out: dir.join("out_shard"),
        shard: Some((1, 2)),
        ..Default::default()
    };
    let e = process(&c, &o, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("--shard") && e.contains("incremental"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_listed_load_unload_cycle_is_tracked_in_its_listed_order() {
    // the voltage rises to 0.5 kV and falls again while the turn goes on: the chain follows
    // the listing (time), not the voltage
    let volt = |k: usize| {
        if k <= 5 {
            0.1 * k as f64
        } else {
            1.05 - 0.1 * k as f64
        }
    };
    let (dir, summary) = run_with("incremental", "cycle", &volt, None);
    let a = against(&summary);
    assert_eq!(a.len(), N);
    assert_eq!(a[0], None);
    for k in 2..=N {
        assert_eq!(
            a[k - 1].as_deref(),
            Some(format!("front/f{:02}.tif", k - 1).as_str()),
            "frame {k}"
        );
    }
    assert_tracked(&dir, 2..=N);
    // the series' time is the frame's position when the voltages do not rise throughout
    assert_eq!(summary["vtk_series"]["time"], "index");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn points_lost_under_an_occluder_come_back_in_the_capture() {
    // frame 4 has a flat patch over the middle of the ROI: the points it covers are lost there
    // and re-found against the reference in frame 5
    let (dir, summary) = run_with("incremental", "occluded", &|k| 0.1 * k as f64, Some(4));
    let r = refound(&summary);
    println!("re-found per frame: {r:?}");
    let html = std::fs::read_to_string(dir.join("out/report.html")).unwrap();
    assert!(html.contains("lost point(s) re-found against the reference"));
    let (lost4, _) = check_field(&dir.join("out/front/f04/field.csv"), 4);
    // only the points the patch covers: the rest of the frame is tracked from the increment
    // into the frame before (an FFT seed in the patch would find nothing)
    assert!((10..=100).contains(&lost4), "{lost4}");
    assert!(r[4] as usize >= lost4, "{r:?} against {lost4} lost");
    assert_tracked(&dir, 5..=N);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn auto_moves_its_reference_when_an_occluder_costs_points() {
    // the patch on frame 4 costs more than 5 % of the points against the reference: auto moves
    // its reference to frame 3 there, and every later frame is correlated against frame 3
    // (starting from the frame before) with the lost points re-found against the reference
    let (dir, summary) = run_with("auto", "auto_occluded", &|k| 0.1 * k as f64, Some(4));
    let a = against(&summary);
    println!(
        "correlated against: {a:?}, re-found {:?}",
        refound(&summary)
    );
    for (k, aa) in a.iter().enumerate().take(3) {
        assert_eq!(aa, &None, "frame {}", k + 1);
    }
    for aa in &a[3..] {
        assert_eq!(aa.as_deref(), Some("front/f03.tif"));
    }
    assert_tracked(&dir, 5..=N);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn auto_capture_keeps_the_reference_while_it_holds() {
    let (dir, summary) = run("auto");
    assert_tracked(&dir, 1..=N);
    println!("correlated against: {:?}", against(&summary));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn probes_and_extensometers_follow_a_stretch() {
    let dir = temp_scratch("process_sequence", "probes");
    std::fs::create_dir_all(dir.join("front")).unwrap();
    let (n, size) = (5, 300usize);
    let c = 0.5 * (size as f64 - 1.0);
    let d = |k: usize| Deformation::uniform_strain(0.0, 0.02 * k as f64, [0.0, 0.0], [c, c]);
    let p = pattern(size, size, &blobs(2.0, 9), 0.2 * c);
    let mut manifest = String::from(
        "scale_px_per_mm = 10\n\n[dic]\nroi = [60, 60, 240, 240]\nformats = [\"csv\"]\n\n\
         [[probes]]\nname = \"centre\"\nat = [150, 150]\n\n\
         [[probes]]\nname = \"off centre\"\nunit = \"mm\"\nat = [12.0, 18.5]\n\n\
         [[probes]]\nname = \"gauge\"\nfrom = [150, 100]\nto = [150, 200]\n",
    );
    for k in 0..=n {
        let mut img = if k == 0 {
            draw(&p, &identity(), size, size)
        } else {
            draw(&p, &d(k), size, size)
        };
        add_noise(&mut img, 0.005, 700 + k as u64).unwrap();
        let tif = encode(
            &quantise(&img, 14, false).unwrap(),
            OutputFormat::Tiff,
            Some(16383),
        );
        std::fs::write(dir.join(format!("front/s{k}.tif")), tif.unwrap()).unwrap();
        manifest.push_str(&format!(
            "\n[[frames]]\nfile = \"front/s{k}.tif\"\nview = \"front\"\nvoltage_kv = {:.1}\n{}",
            0.2 * k as f64,
            if k == 0 { "reference = true\n" } else { "" }
        ));
    }
    std::fs::write(dir.join("capture.toml"), &manifest).unwrap();
    let cap = resolve(&dir).unwrap();
    assert_eq!(cap.probes.len(), 3);
    let o = ProcessOptions {
        out: dir.join("out"),
        ..Default::default()
    };
    process(&cap, &o, &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(dir.join("out/probes.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 3 * n);
    let num = |r: &Vec<String>, n: &str| r[col(n)].parse::<f64>().unwrap();
    for (i, r) in rows.iter().enumerate() {
        let k = i / 3 + 1;
        let eps = 0.02 * k as f64;
        let (x, y) = match r[col("probe")].as_str() {
            "centre" => (150.0, 150.0),
            "off centre" => (120.0, 185.0),
            "gauge" => {
                let g = num(r, "gauge_strain");
                println!("frame {k}: gauge strain {g:.5} against {eps}");
                assert_eq!(r[col("kind")], "extensometer");
                assert!(
                    (g - eps).abs() <= 1e-3,
                    "frame {k}: gauge {g} against {eps}"
                );
                assert!(r[col("eyy")].is_empty());
                continue;
            }
            other => panic!("probe {other}"),
        };
        let [u, v] = d(k).displacement(x, y);
        let (pu, pv, eyy) = (num(r, "u_px"), num(r, "v_px"), num(r, "eyy"));
        println!(
            "frame {k} {}: u {pu:.4} ({u:.4}), v {pv:.4} ({v:.4}), E_yy {eyy:.5}",
            r[col("probe")]
        );
        assert!(
            (pu - u).abs() <= 0.05 && (pv - v).abs() <= 0.05,
            "frame {k}"
        );
        assert!(
            (eyy - (eps + 0.5 * eps * eps)).abs() <= 3e-3,
            "frame {k}: E_yy {eyy}"
        );
        assert!((num(r, "v_mm") - pv / 10.0).abs() < 1e-9);
    }
    let html = std::fs::read_to_string(dir.join("out/report.html")).unwrap();
    assert!(
        html.contains("<h2 id=\"probes\">Probes</h2>")
            && html.contains("gauge: extensometer strain")
    );
    // probe errors in the manifest name line and key
    for (bad, key) in [
        ("[[probes]]\nname = \"a\"\n", "probes[0].from"),
        (
            "[[probes]]\nname = \"a\"\nat = [1, 2]\nfrom = [1, 2]\nto = [3, 4]\n",
            "probes[0].at",
        ),
        (
            "[[probes]]\nname = \"a\"\nfrom = [1, 2]\nto = [1, 2]\n",
            "probes[0].to",
        ),
        (
            "[[probes]]\nname = \"a\"\nunit = \"mm\"\nat = [1, 2]\n",
            "probes[0].unit",
        ),
        (
            "[[probes]]\nname = \"a\"\nat = [1, 2]\n\n[[probes]]\nname = \"a\"\nat = [3, 4]\n",
            "probes[1].name",
        ),
    ] {
        let e = dicurve::process::capture::parse_manifest(bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains(key) && e.contains("line"), "{bad:?}: {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
