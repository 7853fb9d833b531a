//! No silent assumptions (issue 33, item 3): every parameter carries its source into
//! `summary.json`; a model fit with default actuator values warns once, naming each assumed
//! value, and is marked "assumed" in the summary and the report; `--px-per-mm` gives the scale.

mod common;

use common::cli::dicurve_command as bin;
use common::lab_capture::lab_capture;
use common::scratch::scratch;
use dicurve::model::Actuator;

/// The manifest of the issue: the reference's voltage and only three actuator values.
const MANIFEST: &str = "[actuator]\ncells = 3\ncell_thickness_mm = 0.1\nwidth_mm = 25\n\n\
                        [[frames]]\nfile = \"front/act1_0kV.tif\"\nvoltage_kv = 0\n";

/// `process DIR --px-per-mm 10 --quiet -o OUT`: (exit code, stderr, summary.json, report.html).
fn run(dir: &std::path::Path, out: &str) -> (i32, String, serde_json::Value, String) {
    let o = bin()
        .arg("process")
        .arg(dir)
        .args(["--px-per-mm", "10", "--quiet", "--force", "-o"])
        .arg(dir.join(out))
        .output()
        .unwrap();
    let j = serde_json::from_slice(&std::fs::read(dir.join(out).join("summary.json")).unwrap())
        .unwrap();
    let html = std::fs::read_to_string(dir.join(out).join("report.html")).unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).to_string(),
        j,
        html,
    )
}

#[test]
fn a_fit_with_default_actuator_values_warns_once_and_is_marked_assumed() {
    let dir = scratch("assumed_parameters", "three-values");
    lab_capture(&dir);
    std::fs::write(dir.join("capture.toml"), MANIFEST).unwrap();
    let (code, err, j, html) = run(&dir, "out");
    assert_eq!(code, 0, "{err}");
    assert!(!j["model"]["fits"].as_array().unwrap().is_empty(), "a fit");
    // every default the fit used, with its exact value
    let d = Actuator::default();
    let want = [
        ("cover_thickness_mm", format!("{} mm", d.cover_thickness_mm)),
        (
            "elastomer_modulus_mpa",
            format!("{} MPa", d.elastomer_modulus_mpa),
        ),
        ("permittivity", format!("{}", d.permittivity)),
        (
            "stiffener_thickness_mm",
            format!("{} mm", d.stiffener_thickness_mm),
        ),
        ("stiffener_width_mm", format!("{} mm", d.stiffener_width_mm)),
        (
            "stiffener_modulus_mpa",
            format!("{} MPa", d.stiffener_modulus_mpa),
        ),
        ("stiffener_segments", format!("{}", d.stiffener_segments)),
        ("sealing_width_mm", format!("{} mm", d.sealing_width_mm)),
        (
            "localisation_width_mm",
            format!("{} mm", d.localisation_width_mm),
        ),
    ];
    let warned: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("assumed default values"))
        .collect();
    assert_eq!(warned.len(), 1, "{err}");
    let w = warned[0];
    assert!(w.starts_with("warning: the model fit"), "{w}");
    for (k, v) in &want {
        assert!(w.contains(&format!("actuator.{k} = {v}")), "{k}: {w}");
    }
    // the three stated values are not assumed
    for k in ["cells", "cell_thickness_mm", "width_mm"] {
        assert!(!w.contains(&format!("actuator.{k} =")), "{k}: {w}");
    }
    let summary_warnings: Vec<&str> = j["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w.as_str())
        .filter(|w| w.contains("assumed default values"))
        .collect();
    assert_eq!(summary_warnings.len(), 1);
    let assumed: Vec<&str> = j["model"]["assumed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let names: Vec<String> = want.iter().map(|(k, _)| format!("actuator.{k}")).collect();
    assert_eq!(assumed, names);
    // the parameter table: each with its source
    let params = j["parameters"].as_array().unwrap();
    let source = |n: &str| {
        params
            .iter()
            .find(|p| p["name"] == n)
            .map(|p| {
                (
                    p["value"].as_f64(),
                    p["source"].as_str().unwrap().to_string(),
                )
            })
            .unwrap_or_else(|| panic!("{n} missing"))
    };
    assert_eq!(
        source("scale_px_per_mm"),
        (Some(10.0), "--px-per-mm".into())
    );
    assert_eq!(
        source("actuator.cells"),
        (Some(3.0), "capture.toml line 2".into())
    );
    assert_eq!(
        source("actuator.width_mm"),
        (Some(25.0), "capture.toml line 4".into())
    );
    assert_eq!(
        source("actuator.permittivity"),
        (Some(d.permittivity), "default".into())
    );
    assert_eq!(source("setup.front_standoff_mm").1, "not given");
    // the report marks the fit
    assert!(
        html.contains(&format!("<b>assumed</b>: {}", names.join(", "))),
        "report"
    );

    // every value stated: nothing assumed, no warning, no mark
    let full = format!(
        "[actuator]\ncells = 3\ncell_thickness_mm = 0.1\nwidth_mm = 25\ncover_thickness_mm = \
         0.05\nelastomer_modulus_mpa = 0.1\npermittivity = 3.21\nstiffener_thickness_mm = \
         0.046\nstiffener_width_mm = 3\nstiffener_modulus_mpa = 1800\nstiffener_segments = 1\n\
         sealing_width_mm = 3\nlocalisation_width_mm = 2.5\n\n{}",
        &MANIFEST[MANIFEST.find("[[frames]]").unwrap()..]
    );
    std::fs::write(dir.join("capture.toml"), full).unwrap();
    let (code, err, j, html) = run(&dir, "out-full");
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("assumed"), "{err}");
    assert_eq!(j["model"]["assumed"].as_array().unwrap().len(), 0);
    assert!(!html.contains("<b>assumed</b>"));

    // no capture.toml at all (the reference renamed to read as 0 kV) and no scale: no fit, but
    // every nominal field rests on the default cell thickness, which one warning says
    std::fs::remove_file(dir.join("capture.toml")).unwrap();
    std::fs::rename(
        dir.join("front/act1_0kV.tif"),
        dir.join("front/act1_0.0kV.tif"),
    )
    .unwrap();
    let o = bin()
        .arg("process")
        .arg(&dir)
        .args(["--quiet", "--force", "-o"])
        .arg(dir.join("out-none"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(0), "{err}");
    let warned: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("assumed default values"))
        .collect();
    assert_eq!(warned.len(), 1, "{err}");
    assert!(
        warned[0].contains("nominal fields")
            && warned[0].contains(&format!(
                "actuator.cell_thickness_mm = {} mm",
                d.cell_thickness_mm
            )),
        "{}",
        warned[0]
    );
    // and the no-scale warning names both ways to give the scale
    assert!(
        err.lines().any(|l| l.starts_with("warning: no scale")
            && l.contains("scale_px_per_mm")
            && l.contains("--px-per-mm")),
        "{err}"
    );
    // a bad scale is a one-line error, no panic
    let o = bin()
        .arg("process")
        .arg(&dir)
        .args(["--px-per-mm", "0", "-o"])
        .arg(dir.join("out-bad"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("error: ") && err.contains("--px-per-mm 0:"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
