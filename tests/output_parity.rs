//! `dicurve correlate` and `dicurve process` write the same result set for the same frame pair
//! and settings: the same bytes of `field.csv` and of every other export, and the same
//! `field.json` apart from what only a capture knows (the file names, relative to the capture
//! folder or as given on the command line, and the timings).

mod common;

use common::cli::{assert_success, dicurve, os};
use common::scratch::scratch;
use common::sidecar::field_json_without_timings;
use std::path::Path;

/// Runs `dicurve` and insists that it succeeds.
fn run(args: &[&std::ffi::OsStr]) {
    assert_success(&dicurve(args));
}

/// `field.json` without the parts only one of the two callers can know: the timings and the
/// file names.
fn comparable(path: &Path) -> serde_json::Value {
    let mut v = field_json_without_timings(&std::fs::read(path).unwrap());
    for side in ["reference", "deformed"] {
        let s = v[side].as_object_mut().unwrap();
        assert!(
            s.remove("file").is_some(),
            "{}: no {side}.file",
            path.display()
        );
    }
    // the specification table: `process` knows the capture's [setup] and where its scale came
    // from, `correlate` does not; every other line must agree
    let spec = v["specification"].as_array_mut().unwrap();
    spec.retain(|e| !e["source"].as_str().unwrap().contains("[setup]"));
    for e in spec.iter_mut() {
        if e["item"] == "scale" {
            e["source"] = serde_json::json!("");
        }
    }
    v
}

#[test]
fn correlate_and_process_write_the_same_field_set() {
    let dir = scratch("output_parity", "capture");
    let cap = dir.join("cap");
    run(&[
        os("demo"),
        os(&cap),
        os("--small"),
        os("--no-process"),
        os("--quiet"),
    ]);
    // every format, as `correlate --formats all` below
    let manifest = std::fs::read_to_string(cap.join("capture.toml")).unwrap();
    assert!(
        !manifest.contains("formats"),
        "the demo writes the default outputs"
    );
    std::fs::write(
        cap.join("capture.toml"),
        manifest.replacen("[dic]\n", "[dic]\nformats = [\"all\"]\n", 1),
    )
    .unwrap();
    let out = dir.join("out");
    run(&[os("process"), os(&cap), os("-o"), os(&out), os("--quiet")]);
    // the first loaded frame: correlated from the reference without a starting guess, as
    // `correlate` does
    let frame = out.join("front").join("front_0.80kV");
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frame.join("done.json")).unwrap()).unwrap();
    assert!(
        record["front"]["guess_from"].is_null(),
        "the frame was seeded: {}",
        record["front"]["guess_from"]
    );
    let manifest = std::fs::read_to_string(cap.join("capture.toml")).unwrap();
    let scale = manifest
        .lines()
        .find_map(|l| l.strip_prefix("scale_px_per_mm = "))
        .expect("the demo manifest has a scale")
        .trim()
        .to_string();
    let single = dir.join("single");
    run(&[
        os("correlate"),
        os(&cap.join("front/front_0.00kV.tif")),
        os(&cap.join("front/front_0.80kV.tif")),
        os("-o"),
        os(&single),
        os("--px-per-mm"),
        os(&scale),
        os("--formats"),
        os("all"),
    ]);
    let mut compared = 0;
    for e in std::fs::read_dir(&single).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        // the output folder's marker and lock are the folder's, not the field set's
        if name.starts_with(".dicurve-") {
            continue;
        }
        let (a, b) = (single.join(&name), frame.join(&name));
        assert!(b.exists(), "process did not write {name}");
        if name == "field.json" {
            let timings = |p: &Path| {
                let v: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
                v.get("timings").is_some()
            };
            assert!(timings(&a), "correlate's field.json has no timings");
            let camera = |p: &Path| {
                let v: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
                v["specification"][0]["value"].clone()
            };
            assert_eq!(camera(&a), "not given");
            assert_eq!(camera(&b), "synthetic (dicurve demo renderer)");
            assert!(!timings(&b), "process's field.json has timings");
            assert_eq!(comparable(&a), comparable(&b), "field.json differs");
        } else {
            assert!(
                std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
                "{name} differs"
            );
        }
        compared += 1;
    }
    // field.csv, field.json, field.vtk, 16 NPY arrays, 4 PNG maps
    assert_eq!(compared, 23, "files compared");
}
