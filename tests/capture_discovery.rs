//! Discovery and the manifest together, and refusals that teach (issue 33, items 1 and 2): a
//! lab capture whose reference name is refused stops with an error naming the file, the reason
//! and the fix; the one suggested `[[frames]]` entry then processes every frame, discovered and
//! listed, each with where its voltage and role came from.

mod common;

use common::cli::dicurve_command as bin;
use common::lab_capture::{lab_capture, LOADED_KV, SIDE_KV};
use common::scratch::scratch;
use dicurve::process::capture::{resolve, View};

/// The fix the error gives for the reference, as the issue words it.
const FIX: &str = "act1_0kV.tif: '0' follows digits joined by '_' (act1_0): rename to \
                   act1_0.0kV.tif or add [[frames]] file = \"front/act1_0kV.tif\" voltage_kv = 0";

#[test]
fn the_refused_reference_names_its_fix_and_the_fix_processes_every_frame() {
    let dir = scratch("capture_discovery", "lab");
    lab_capture(&dir);
    let o = bin()
        .arg("process")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(
        err.starts_with("error: no front frame at 0 V in ") && err.contains(FIX),
        "{err}"
    );
    // every loaded candidate is listed with what its name reads as
    for kv in LOADED_KV {
        assert!(
            err.contains(&format!("act1_{kv:.2}kV.tif ({kv} kV)")),
            "{err}"
        );
    }
    assert!(err.contains("--reference FILE"), "{err}");
    // the suggested entry, taken from the message, written as TOML lines
    let entry = err
        .split("or add ")
        .nth(1)
        .and_then(|s| s.split(" to capture.toml").next())
        .unwrap()
        .to_string();
    assert_eq!(
        entry,
        "[[frames]] file = \"front/act1_0kV.tif\" voltage_kv = 0"
    );
    let toml = entry
        .replace("]] ", "]]\n")
        .replace("\" ", "\"\n")
        .to_string()
        + "\n";
    std::fs::write(dir.join("capture.toml"), &toml).unwrap();
    let o = bin()
        .arg("process")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(0), "{err}");
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        stdout.starts_with("10 frames (9 computed, 0 failed"),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("out/summary.json")).unwrap()).unwrap();
    let frames = j["frames"].as_array().unwrap();
    let of = |view: &str| {
        frames
            .iter()
            .filter(|f| f["record"]["view"] == view)
            .collect::<Vec<_>>()
    };
    let (front, side) = (of("front"), of("side"));
    assert_eq!((front.len(), side.len()), (7, 3));
    assert_eq!(j["failed"].as_u64(), Some(0));
    assert_eq!(j["reference"], "front/act1_0kV.tif");
    // the reference: voltage and role from capture.toml line 3 (voltage_kv = 0)
    let r = front
        .iter()
        .find(|f| f["record"]["file"] == "front/act1_0kV.tif")
        .unwrap();
    assert_eq!(r["record"]["status"], "reference");
    assert_eq!(r["sources"]["voltage"], "capture.toml line 3");
    assert_eq!(r["sources"]["role"], "reference");
    assert_eq!(r["sources"]["role_source"], "at 0 V (capture.toml line 3)");
    assert_eq!(r["sources"]["view"], "front/ folder");
    // the discovered frames: voltages exactly as named, from the file name, all measured
    for kv in LOADED_KV {
        let file = format!("front/act1_{kv:.2}kV.tif");
        let f = front.iter().find(|f| f["record"]["file"] == file).unwrap();
        assert_eq!(f["record"]["status"], "ok", "{file}");
        assert_eq!(f["record"]["voltage_kv"].as_f64(), Some(kv), "{file}");
        assert_eq!(f["sources"]["voltage"], "file name", "{file}");
        assert_eq!(f["sources"]["role"], "loaded", "{file}");
    }
    for kv in SIDE_KV {
        let file = format!("side/side_{kv:.2}kV.tif");
        let f = side.iter().find(|f| f["record"]["file"] == file).unwrap();
        assert_eq!(f["record"]["status"], "ok", "{file}");
        assert_eq!(f["record"]["voltage_kv"].as_f64(), Some(kv), "{file}");
        assert_eq!(f["sources"]["role"], "side", "{file}");
        assert_eq!(f["sources"]["view"], "side/ folder", "{file}");
    }
    // the report's frame table says it too
    let html = std::fs::read_to_string(dir.join("out/report.html")).unwrap();
    assert!(
        html.contains("capture.toml line 3; reference: at 0 V (capture.toml line 3)"),
        "frame table"
    );

    // the other fix: the suggested name reads, without a manifest
    std::fs::remove_file(dir.join("capture.toml")).unwrap();
    std::fs::rename(
        dir.join("front/act1_0kV.tif"),
        dir.join("front/act1_0.0kV.tif"),
    )
    .unwrap();
    let c = resolve(&dir).unwrap();
    assert_eq!(c.frames.len(), 10);
    assert_eq!(c.frames[c.reference.unwrap()].file, "front/act1_0.0kV.tif");
    assert_eq!(
        c.frames[c.reference.unwrap()].role_source,
        "at 0 V (file name)"
    );
    std::fs::rename(
        dir.join("front/act1_0.0kV.tif"),
        dir.join("front/act1_0kV.tif"),
    )
    .unwrap();

    // discover = false: the listed frame alone, every unlisted image named once in one warning
    std::fs::write(
        dir.join("capture.toml"),
        format!("discover = false\n{toml}"),
    )
    .unwrap();
    let c = resolve(&dir).unwrap();
    assert_eq!(c.frames.len(), 1);
    let w: Vec<&String> = c
        .warnings
        .iter()
        .filter(|w| w.starts_with("discover = false"))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", c.warnings);
    assert!(w[0].contains("9 images"), "{}", w[0]);
    for kv in LOADED_KV {
        assert_eq!(
            w[0].matches(&format!("front/act1_{kv:.2}kV.tif")).count(),
            1
        );
    }
    for kv in SIDE_KV {
        assert_eq!(w[0].matches(&format!("side/side_{kv:.2}kV.tif")).count(), 1);
    }

    // entries annotate discovered frames: skip one, give another's voltage, mark a still
    std::fs::write(
        dir.join("capture.toml"),
        format!(
            "{toml}\n[[frames]]\nfile = \"side/side_0.75kV.tif\"\nskip = true\n\n\
             [[frames]]\nfile = \"front/act1_1.12kV.tif\"\nvoltage_kv = 1.1\n"
        ),
    )
    .unwrap();
    let c = resolve(&dir).unwrap();
    let sides: Vec<&str> = c
        .frames
        .iter()
        .filter(|f| f.view == View::Side)
        .map(|f| f.file.as_str())
        .collect();
    assert_eq!(sides, ["side/side_1.49kV.tif", "side/side_2.24kV.tif"]);
    let f = c
        .frames
        .iter()
        .find(|f| f.file == "front/act1_1.12kV.tif")
        .unwrap();
    assert_eq!(
        (f.voltage_kv, f.field_source.as_str()),
        (Some(1.1), "capture.toml line 11")
    );
    // partly listed: the front frames in order of field
    let fields: Vec<f64> = c
        .frames
        .iter()
        .filter(|f| f.view == View::Front)
        .map(|f| f.voltage_kv.unwrap())
        .collect();
    assert_eq!(fields, [0.0, 0.37, 0.75, 1.1, 1.49, 1.87, 2.24]);
    let _ = std::fs::remove_dir_all(&dir);
}
