//! Synthetic sequences (issue 33, item 5): the speckle depends only on the seed and the pattern
//! options, so every `synth` case at one seed has the same reference, byte for byte; and a
//! `synth --frames` capture processes to its exact strain.

mod common;

use common::cli::{assert_success, dicurve_command as bin};
use common::scratch::scratch;
use std::path::Path;

/// The size every case is rendered at (the star's default size is another one).
const SIZE: [&str; 6] = ["--width", "240", "--height", "180", "--supersample", "2"];

/// `synth` with `args` into `dir`; its ref.tif and def.tif.
fn synth(dir: &Path, args: &[&str]) -> (Vec<u8>, Vec<u8>) {
    let o = bin()
        .arg("synth")
        .args(args)
        .args(SIZE)
        .args(["--seed", "5", "--noise", "0.005", "-o"])
        .arg(dir)
        .output()
        .unwrap();
    assert_success(&o);
    (
        std::fs::read(dir.join("ref.tif")).unwrap(),
        std::fs::read(dir.join("def.tif")).unwrap(),
    )
}

#[test]
fn every_case_at_one_seed_has_the_same_reference() {
    let cases: [&[&str]; 9] = [
        &["--case", "translation"],
        &["--case", "translation", "--shift", "12.5,-30"],
        // the pair: the same seed gave two references
        &["--case", "strain", "--strain", "0.01,0.02"],
        &["--case", "strain", "--strain", "0.02,0.04"],
        &["--case", "rotation", "--rotation", "10"],
        &["--case", "layer"],
        &["--case", "sine"],
        &["--case", "star"],
        &["--case", "star", "--star-strain", "0.05"],
    ];
    let mut refs = Vec::new();
    let mut defs = Vec::new();
    for (k, args) in cases.iter().enumerate() {
        let dir = scratch("synth_sequence", &format!("case-{k}"));
        let (r, d) = synth(&dir, args);
        refs.push(r);
        defs.push(d);
        let _ = std::fs::remove_dir_all(&dir);
    }
    for (k, r) in refs.iter().enumerate() {
        assert!(r == &refs[0], "the reference of {:?} differs", cases[k]);
    }
    // the deformed frames do differ: the comparison can fail
    for k in 1..defs.len() {
        assert!(defs[k] != defs[k - 1], "{:?}", cases[k]);
    }
    // another seed is another pattern
    let dir = scratch("synth_sequence", "seed-6");
    let o = bin()
        .args(["synth", "--case", "translation"])
        .args(SIZE)
        .args(["--seed", "6", "--noise", "0.005", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_success(&o);
    assert!(std::fs::read(dir.join("ref.tif")).unwrap() != refs[0]);
    // and the sequence's reference is the same frame again
    let seq = scratch("synth_sequence", "seq-ref");
    let o = bin()
        .args(["synth", "--case", "strain", "--frames", "3"])
        .args(SIZE)
        .args(["--seed", "5", "--noise", "0.005", "-o"])
        .arg(&seq)
        .output()
        .unwrap();
    assert_success(&o);
    assert!(std::fs::read(seq.join("front/front_0.00kV.tif")).unwrap() == refs[0]);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&seq);
}

/// `synth --frames 6` at 0.5 % noise, processed: every loaded frame's median E_yy within 2e-4
/// of its exact value (uniform strain, so the truth at the centre is the truth everywhere).
#[test]
fn a_six_frame_sequence_processes_to_its_truth() {
    let dir = scratch("synth_sequence", "six");
    let o = bin()
        .args([
            "synth",
            "--case",
            "strain",
            "--strain",
            "0.004,0.012",
            "--frames",
            "6",
        ])
        .args(["--width", "400", "--height", "300", "--supersample", "2"])
        .args(["--seed", "11", "--noise", "0.005", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_success(&o);
    let names: Vec<String> = std::fs::read_dir(dir.join("front"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(names.len(), 6, "{names:?}");
    let toml = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    assert_eq!(toml.matches("[[frames]]").count(), 6);
    // a second run into the same folder is refused by the guard unless it is a synth capture;
    // a folder with a foreign file is refused
    let foreign = scratch("synth_sequence", "foreign");
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let o = bin()
        .args(["synth", "--case", "strain", "--frames", "2"])
        .args(SIZE)
        .arg("-o")
        .arg(&foreign)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ") && err.contains("not empty"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );
    let o = bin()
        .arg("process")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_success(&o);
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out/summary.json")).unwrap()).unwrap();
    let mut worst: f64 = 0.0;
    let mut loaded = 0;
    for t in truth["frames"].as_array().unwrap() {
        let file = t["file"].as_str().unwrap();
        let want = t["truth"]["at_centre"]["strain"]["eyy"].as_f64().unwrap();
        // exactly v_y + v_y²/2 at v_y = 0.012 (V/V_max)²
        let v = t["voltage_kv"].as_f64().unwrap();
        let vy = 0.012 * (v / 2.24).powi(2);
        assert!(
            (want - (vy + 0.5 * vy * vy)).abs() < 1e-15,
            "{file}: {want}"
        );
        let rec = summary["frames"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["record"]["file"] == file)
            .unwrap_or_else(|| panic!("{file} not processed"));
        if v == 0.0 {
            continue;
        }
        loaded += 1;
        let got = rec["record"]["front"]["median_eyy"].as_f64().unwrap();
        let err = (got - want).abs();
        eprintln!("{file}: median E_yy {got:.6}, truth {want:.6}, error {err:.2e}");
        worst = worst.max(err);
    }
    assert_eq!(loaded, 5);
    eprintln!("largest |median E_yy − truth| over the 5 loaded frames: {worst:.2e}");
    assert!(worst < 2e-4, "{worst}");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&foreign);
}
