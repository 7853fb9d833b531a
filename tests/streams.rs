//! What `process` prints and what happens when nobody reads it: a closed stderr or a full
//! stdout never stops a run (it writes every file and exits as it would have), every warning
//! of `summary.json` is also a `warning: ` line on stderr, and `--quiet` silences progress but
//! never a failed frame's `error: FILE: problem` line.

mod common;

use common::cli::dicurve_command as bin;
use common::scratch::temp_scratch;
use dicurve::demo::{synthesise, DemoOptions};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::Stdio;

fn small_capture(name: &str) -> PathBuf {
    let d = temp_scratch("streams", name);
    synthesise(&d, &DemoOptions::small()).unwrap();
    d
}

fn append_manifest(cap: &Path, text: &str) {
    let p = cap.join("capture.toml");
    let mut m = std::fs::read_to_string(&p).unwrap();
    m.push_str(text);
    std::fs::write(&p, m).unwrap();
}

fn summary_warnings(out: &Path) -> Vec<String> {
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    serde_json::from_value(j["warnings"].clone()).unwrap()
}

#[test]
fn a_closed_stderr_does_not_stop_process() {
    let cap = small_capture("closed-stderr");
    let out = cap.join("out");
    // `dicurve process CAP 2>&1 | head -1`: the reader leaves after the first line
    let mut child = bin()
        .arg("process")
        .arg(&cap)
        .arg("-o")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    {
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let first = lines.next().unwrap().unwrap();
        assert!(!first.is_empty());
    } // the pipe's read end is closed here
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(0), "exit code of a run whose stderr closed");
    assert!(out.join("summary.json").is_file());
    assert!(out.join("report.html").is_file());
    // (front.vtk.series is written with `formats = ["all"]` only; every frame's success is
    // checked through summary.json below)
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["failed"].as_u64(), Some(0));
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_stdout_does_not_stop_process() {
    let cap = small_capture("full-stdout");
    let out = cap.join("out");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = bin()
        .arg("process")
        .arg(&cap)
        .arg("-o")
        .arg(&out)
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("summary.json").is_file() && out.join("report.html").is_file());
}

#[test]
fn every_summary_warning_is_a_stderr_line_also_with_quiet() {
    let cap = small_capture("warnings");
    // a side view listed as a front frame: no point of it is measured
    std::fs::copy(
        cap.join("side/side_2.24kV.tif"),
        cap.join("front/side_as_front.tif"),
    )
    .unwrap();
    append_manifest(
        &cap,
        "[[frames]]\nfile = \"front/side_as_front.tif\"\nview = \"front\"\nvoltage_kv = 2.5\n",
    );
    let out = cap.join("out");
    let o = bin()
        .arg("process")
        .arg(&cap)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let warnings = summary_warnings(&out);
    assert!(
        warnings
            .iter()
            .any(|w| w.starts_with("front/side_as_front.tif: ")),
        "{warnings:?}"
    );
    for w in &warnings {
        let line = format!("warning: {w}");
        assert_eq!(
            err.lines().filter(|l| *l == line).count(),
            1,
            "not once on stderr: {line}\n{err}"
        );
    }
    // nothing but the warnings: --quiet silences progress
    assert_eq!(err.lines().count(), warnings.len(), "{err}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains(&format!("0 failed, {} warnings)", warnings.len())),
        "{stdout}"
    );
}

#[test]
fn a_failed_frame_is_an_error_line_also_with_quiet() {
    let cap = small_capture("failed");
    append_manifest(
        &cap,
        "[[frames]]\nfile = \"front/missing.tif\"\nview = \"front\"\nvoltage_kv = 2.5\n",
    );
    let out = cap.join("out");
    let o = bin()
        .arg("process")
        .arg(&cap)
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(
        errors,
        ["error: front/missing.tif: file not found"],
        "{err}"
    );
    assert!(out.join("summary.json").is_file());
}

#[test]
fn merge_names_the_frames_no_shard_processed() {
    let cap = small_capture("merge");
    let out = cap.join("sharded");
    let o = bin()
        .arg("process")
        .arg(&cap)
        .arg("-o")
        .arg(&out)
        .args(["--quiet", "--shard", "1/2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin().arg("merge").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let missing: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("error: ") && l.ends_with(": not processed by any shard"))
        .collect();
    // 7 frames, shard 1 of 2 has 4 of them
    assert_eq!(missing.len(), 3, "{err}");
}
