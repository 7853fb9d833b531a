//! `--subset auto` and `--strain-window auto` as a user meets them (issue 39): on the command
//! line of `correlate` (with `--target-sigma`, `--target-strain-noise`), in `capture.toml`
//! (`subset = "auto"`, `target_sigma`, `strain_window = "auto"`, `target_strain_noise`) through
//! `process`, what `field.json` and `field.csv` record, and the errors of nonsense values.

mod common;

use common::cli::{assert_success, dicurve, os};
use common::scratch::scratch;
use serde_json::Value;
use std::path::Path;

fn json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

/// The ok points' (σ_u, σ_v, subset side) of a field.csv.
fn ok_points(csv: &Path) -> Vec<(f64, f64, u32)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (st, su, sv, side) = (
        col("status"),
        col("sigma_u_px"),
        col("sigma_v_px"),
        col("subset_px"),
    );
    lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[st] == "ok")
        .map(|f| {
            (
                f[su].parse().unwrap(),
                f[sv].parse().unwrap(),
                f[side].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn correlate_records_the_subsets_and_the_window_it_chose() {
    let dir = scratch("auto_settings_cli", "correlate");
    let pair = dir.join("pair");
    assert_success(&dicurve(&[
        os("synth"),
        os("--case"),
        os("strain"),
        os("--width"),
        os("400"),
        os("--height"),
        os("300"),
        os("--noise"),
        os("0.01"),
        os("-o"),
        pair.as_os_str(),
    ]));
    let out = dir.join("out");
    let o = dicurve(&[
        os("correlate"),
        pair.join("ref.tif").as_os_str(),
        pair.join("def.tif").as_os_str(),
        os("-o"),
        out.as_os_str(),
        os("--subset"),
        os("auto"),
        os("--target-sigma"),
        os("0.02"),
        os("--strain-window"),
        os("auto"),
        os("--target-strain-noise"),
        os("0.002"),
    ]);
    assert_success(&o);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("subsets chosen per point for σ ≤ 0.02 px"),
        "{said}"
    );
    let f = json(&out.join("field.json"));
    assert_eq!(f["settings"]["auto_subset"], Value::Bool(true));
    assert_eq!(f["settings"]["max_sigma"].as_f64(), Some(0.02));
    let pts = ok_points(&out.join("field.csv"));
    assert!(pts.len() > 1000, "{} ok points", pts.len());
    assert!(
        pts.iter().all(|p| p.0 <= 0.02 && p.1 <= 0.02),
        "a point beyond its target"
    );
    assert!(pts.iter().all(|p| p.2 % 2 == 1 && (9..=81).contains(&p.2)));
    let mut sides: Vec<u32> = pts.iter().map(|p| p.2).collect();
    sides.sort_unstable();
    sides.dedup();
    assert!(
        sides.len() > 1,
        "one side for every point at 1 % noise: {sides:?}"
    );
    let median = f["subsets"]["median_px"].as_u64().unwrap();
    let choice = &f["strain"]["window_choice"];
    assert_eq!(choice["target"].as_f64(), Some(0.002));
    assert_eq!(choice["window"], f["strain"]["window"]);
    assert_eq!(choice["met"], Value::Bool(true));
    let window = choice["window"].as_u64().unwrap();
    // the median predicted strain σ of the chosen window meets the target
    let u = &f["uncertainty"];
    for k in ["median_sigma_exx", "median_sigma_eyy", "median_sigma_exy"] {
        assert!(u[k].as_f64().unwrap() <= 0.002, "{k}: {u}");
    }
    // the specification table states both, and the VSG of what was used
    let spec = f["specification"].as_array().unwrap();
    let item = |name: &str| {
        spec.iter()
            .find(|e| e["item"] == name)
            .unwrap_or_else(|| panic!("no {name}"))
    };
    let subset = item("subset")["value"].as_str().unwrap().to_string();
    assert!(subset.contains(&format!("median {median} px")), "{subset}");
    let w = item("strain window")["value"].as_str().unwrap().to_string();
    assert!(
        w.starts_with(&format!("{window} x {window}")) && w.contains("0.002"),
        "{w}"
    );
    let vsg = item("virtual strain gauge")["value"].as_f64().unwrap();
    assert_eq!(vsg, ((window - 1) * 7 + median) as f64);
}

#[test]
fn nonsense_automatic_settings_are_refused_before_any_work() {
    let dir = scratch("auto_settings_cli", "refused");
    let none = dir.join("missing.tif");
    let cases: [(&[&str], &str); 4] = [
        (&["--subset", "big"], "--subset"),
        (&["--subset", "auto", "--target-sigma=-1"], "max sigma"),
        (
            &["--strain-window", "auto", "--target-strain-noise", "0"],
            "--target-strain-noise",
        ),
        (&["--strain-window", "wide"], "--strain-window"),
    ];
    for (args, word) in cases {
        let mut a = vec![
            os("correlate"),
            none.as_os_str(),
            none.as_os_str(),
            os("-o"),
            dir.as_os_str(),
        ];
        a.extend(args.iter().map(os));
        let o = dicurve(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(word) && !err.contains("missing.tif"),
            "{args:?}: {err}"
        );
    }
    let o = dicurve(&[
        os("noise"),
        none.as_os_str(),
        none.as_os_str(),
        os("-o"),
        dir.as_os_str(),
        os("--strain-window"),
        os("auto"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("noise takes a fixed window"), "{err}");
}

#[test]
fn process_takes_automatic_settings_from_capture_toml() {
    let dir = scratch("auto_settings_cli", "process");
    let demo = dir.join("demo");
    assert_success(&dicurve(&[os("demo"), demo.as_os_str(), os("--small")]));
    let toml = demo.join("capture.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    assert!(text.contains("subset = 15\n") && text.contains("strain_window = 5\n"));
    let text = text
        .replace("subset = 15\n", "subset = \"auto\"\ntarget_sigma = 0.03\n")
        .replace(
            "strain_window = 5\n",
            "strain_window = \"auto\"\ntarget_strain_noise = 0.003\n",
        );
    std::fs::write(&toml, text).unwrap();
    let out = dir.join("out");
    assert_success(&dicurve(&[
        os("process"),
        demo.as_os_str(),
        os("-o"),
        out.as_os_str(),
    ]));
    let frames: Vec<_> = std::fs::read_dir(out.join("front"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("field.json").exists())
        .collect();
    assert!(!frames.is_empty());
    for fr in frames {
        let f = json(&fr.join("field.json"));
        assert_eq!(
            f["settings"]["auto_subset"],
            Value::Bool(true),
            "{}",
            fr.display()
        );
        assert_eq!(f["settings"]["max_sigma"].as_f64(), Some(0.03));
        assert_eq!(f["strain"]["window_choice"]["target"].as_f64(), Some(0.003));
        let pts = ok_points(&fr.join("field.csv"));
        assert!(pts.iter().all(|p| p.0 <= 0.03 && p.1 <= 0.03));
    }
    // a nonsense value names its key and line
    std::fs::write(
        &toml,
        std::fs::read_to_string(&toml)
            .unwrap()
            .replace("subset = \"auto\"", "subset = \"huge\""),
    )
    .unwrap();
    let o = dicurve(&[
        os("process"),
        demo.as_os_str(),
        os("-o"),
        dir.join("out2").as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("dic.subset") && err.contains("huge"),
        "{err}"
    );
}
