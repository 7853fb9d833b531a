//! Resume verifies, never trusts: a finished frame whose outputs were emptied, truncated or
//! changed after the run (its `guess.bin`, the next frame's seed, among them) is recomputed on
//! the next run with a note naming the file, and the outputs end as those of an untouched run.

mod common;

use common::cli::dicurve_command as bin;
use common::scratch::{assert_same_files, files, temp_scratch};
use dicurve::demo::{synthesise, DemoOptions};
use std::collections::BTreeMap;
use std::path::Path;

/// Outputs without wall-clock timings (timings.json files, summary.json).
fn comparable(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = files(out);
    m.retain(|k, _| !k.ends_with("timings.json") && k != "summary.json");
    m
}

fn process(cap: &Path, out: &Path) -> std::process::Output {
    let o = bin()
        .arg("process")
        .arg(cap)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

#[test]
fn damaged_outputs_are_recomputed_with_a_note() {
    let root = temp_scratch("resume-checks", "damage");
    let cap = root.join("capture");
    synthesise(&cap, &DemoOptions::small()).unwrap();
    let want_dir = root.join("want");
    process(&cap, &want_dir);
    let want = comparable(&want_dir);
    let out = root.join("out");
    process(&cap, &out);
    let front = out.join("front");
    // a 0-byte field table
    std::fs::write(front.join("front_0.80kV/field.csv"), b"").unwrap();
    // a corrupt guess.bin of the same size: one displacement changed by 0.01 px
    let g = front.join("front_1.60kV/guess.bin");
    let mut b = std::fs::read(&g).unwrap();
    let np = (b.len() - 48) / 16;
    let k = (np / 2..np)
        .map(|p| 48 + 16 * p)
        .find(|&k| f64::from_le_bytes(b[k..k + 8].try_into().unwrap()).is_finite())
        .expect("a valid point in guess.bin");
    let u = f64::from_le_bytes(b[k..k + 8].try_into().unwrap());
    b[k..k + 8].copy_from_slice(&(u + 0.01).to_le_bytes());
    std::fs::write(&g, &b).unwrap();
    // a truncated PNG map (a preview: the full-size maps are written on request)
    let png = front.join("front_2.24kV/eyy_preview.png");
    let b = std::fs::read(&png).unwrap();
    std::fs::write(&png, &b[..b.len() / 2]).unwrap();
    // a side view's overlay with one byte changed
    let ov = out.join("side/side_1.60kV/overlay.png");
    let mut b = std::fs::read(&ov).unwrap();
    let n = b.len();
    b[n / 2] ^= 0x40;
    std::fs::write(&ov, &b).unwrap();
    let o = process(&cap, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    for (file, why) in [
        ("front/front_0.80kV.tif", "field.csv is 0 bytes"),
        (
            "front/front_1.60kV.tif",
            "guess.bin changed since it was written",
        ),
        ("front/front_2.24kV.tif", "eyy_preview.png is "),
        (
            "side/side_1.60kV.tif",
            "overlay.png changed since it was written",
        ),
    ] {
        assert!(
            err.lines().any(|l| l.contains(file)
                && l.contains("recompute")
                && l.contains(why)
                && l.ends_with("recomputing the frame")),
            "no note for {file} ({why}):\n{err}"
        );
    }
    assert_eq!(
        err.lines().filter(|l| l.contains("recomputing")).count(),
        4,
        "{err}"
    );
    assert_same_files(&comparable(&out), &want, "after the damaged frames' rerun");
    // and a further run trusts them again
    let o = process(&cap, &out);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("recomputing"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed"));
}
