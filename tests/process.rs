//! `dicurve process` / `demo` / `merge` end to end on small synthetic captures.

mod common;

use common::cli::dicurve_command as bin;
use common::scratch::{assert_same_files, temp_scratch};
use dicurve::demo::{synthesise, DemoOptions, DEMO_ALPHA};
use dicurve::process::capture::{parse_manifest, resolve, View};
use dicurve::process::{process, ProcessOptions};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Instant;

fn small_capture(name: &str) -> PathBuf {
    let d = temp_scratch("process", name);
    synthesise(&d, &DemoOptions::small()).unwrap();
    d
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

/// Every file under `root` except timings (summary.json, timings.json), by relative path.
fn files(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = common::scratch::files(root);
    m.retain(|rel, _| {
        let n = Path::new(rel).file_name().unwrap().to_string_lossy();
        n != "summary.json" && n != "timings.json"
    });
    m
}

#[test]
fn small_demo_fits_alpha_and_curvature_and_reruns_nothing() {
    let dir = small_capture("demo");
    let c = resolve(&dir).unwrap();
    assert_eq!(c.frames.len(), 7);
    assert_eq!(
        c.reference.map(|r| c.frames[r].file.as_str()),
        Some("front/front_0.00kV.tif")
    );
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    let s = process(&c, &o, &mut |_| {}).unwrap();
    assert_eq!((s.frames, s.failed, s.recomputed), (7, 0, 6));
    let j = summary(&out);
    let fit = &j["model"]["fits"][0];
    let alpha = fit["alpha"].as_f64().unwrap();
    println!(
        "small demo: fitted alpha {alpha:.5} ± {:.5}",
        fit["alpha_sigma"]
    );
    assert!((alpha / DEMO_ALPHA - 1.0).abs() < 0.02, "alpha {alpha}");
    // every side κ within 1 % of the truth
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
    let side = truth["truth"]["side"].as_array().unwrap();
    let rows = j["curvature"].as_array().unwrap();
    assert_eq!(rows.len(), side.len());
    for (r, t) in rows.iter().zip(side) {
        let k = r["kappa_per_mm"].as_f64().unwrap();
        let kt = t[2].as_f64().unwrap();
        println!(
            "  {}: κ {k:.6} vs {kt:.6} 1/mm ({:+.3} %)",
            r["file"],
            100.0 * (k / kt - 1.0)
        );
        assert!((k / kt - 1.0).abs() < 0.01, "{r}");
        // both curvatures within 3σ of the truth (the σ from the frame's own noise), and the
        // model residual consistent with its σ
        for (key, sk) in [
            ("kappa_per_mm", "sigma_kappa_per_mm"),
            ("kappa_circle_per_mm", "sigma_kappa_circle_per_mm"),
        ] {
            let (k, s) = (r[key].as_f64().unwrap(), r[sk].as_f64().unwrap());
            println!("    {key} − truth = {:+.2} σ (σ {s:.2e})", (k - kt) / s);
            assert!(s > 0.0 && (k - kt).abs() < 3.0 * s, "{key}: {r}");
        }
        assert!(r["sigma_residual_per_mm"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["model"]["k"].as_f64().unwrap() < 3.0, "{r}");
    }
    // curvature.csv has the model and residual columns
    let csv = std::fs::read_to_string(out.join("curvature.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("kappa_model_per_mm,residual_per_mm"));
    assert_eq!(csv.lines().count(), 1 + side.len());
    // the guess chain: each deformed front frame seeded by the previous one
    let frames = j["frames"].as_array().unwrap();
    assert_eq!(
        frames[2]["record"]["front"]["guess_from"].as_str(),
        Some("front_0.80kV")
    );
    // each front record has the medians of the predicted σ (px for u, v; strains dimensionless)
    let unc = &frames[2]["record"]["front"]["uncertainty"];
    for key in ["median_sigma_u_px", "median_sigma_v_px"] {
        let v = unc[key].as_f64().unwrap_or(f64::NAN);
        assert!(v > 0.0 && v < 0.5, "{key}: {unc}");
    }
    for key in ["median_sigma_exx", "median_sigma_eyy", "median_sigma_exy"] {
        let v = unc[key].as_f64().unwrap_or(f64::NAN);
        assert!(v > 0.0 && v < 0.05, "{key}: {unc}");
    }
    // FE comparison present
    assert_eq!(j["comparisons"].as_array().unwrap().len(), 1);
    // report: well formed, self-contained
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    check_report(&html);
    check_status_maps(&out, frames, &html);
    // rerun: nothing recomputed, fast, identical files
    let before = files(&out);
    let t = Instant::now();
    let c2 = resolve(&dir).unwrap();
    let s2 = process(&c2, &o, &mut |_| {}).unwrap();
    let rerun = t.elapsed().as_secs_f64();
    println!("rerun without changes: {rerun:.3} s");
    // (how long it takes is the bench's business, not a test's: `cargo bench --bench outputs`)
    assert_eq!(s2.recomputed, 0);
    assert_eq!(before, files(&out));
    // force recomputes all, same results
    let s3 = process(
        &c2,
        &ProcessOptions {
            force: true,
            ..o.clone()
        },
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(s3.recomputed, 6);
    assert_eq!(before, files(&out));
    // changing a setting recomputes the front frames only
    let m = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    std::fs::write(dir.join("capture.toml"), m.replace("step = 7", "step = 8")).unwrap();
    let s4 = process(&resolve(&dir).unwrap(), &o, &mut |_| {}).unwrap();
    assert_eq!(s4.recomputed, 3);
    // a changed front frame recomputes it and, through the guess chain, the frames after it
    std::fs::copy(
        dir.join("front/front_2.24kV.tif"),
        dir.join("front/front_1.60kV.tif"),
    )
    .unwrap();
    let s5 = process(&resolve(&dir).unwrap(), &o, &mut |_| {}).unwrap();
    assert_eq!(s5.recomputed, 2);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every front frame has the report's previews (`status_preview.png` among them), decodable
/// and listed in its record, and not the full-size maps (`status.png`: written on request,
/// not by default); the report shows one status map per
/// front frame and its point-status counts in the frame table.
fn check_status_maps(out: &Path, frames: &[serde_json::Value], html: &str) {
    let fronts: Vec<&serde_json::Value> = frames
        .iter()
        .map(|f| &f["record"])
        .filter(|r| !r["front"].is_null())
        .collect();
    assert_eq!(fronts.len(), 3, "deformed front frames");
    let counts = |r: &serde_json::Value| -> Vec<(String, u64)> {
        r["front"]["status_counts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c[0].as_str().unwrap().to_string(), c[1].as_u64().unwrap()))
            .collect()
    };
    // the statuses that occur in any frame, in the order of the records (Status::ALL)
    let mut occurring: Vec<String> = Vec::new();
    for r in &fronts {
        for (n, k) in counts(r) {
            if k > 0 && !occurring.contains(&n) {
                occurring.push(n);
            }
        }
    }
    assert_eq!(occurring.first().map(String::as_str), Some("ok"));
    assert!(html.contains("grid points by status"));
    for n in &occurring {
        assert!(html.contains(&format!("</span>{n}</th>")), "column {n}");
    }
    for r in &fronts {
        let dir = out.join("front").join(r["id"].as_str().unwrap());
        let outputs: Vec<&str> = r["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|o| o.as_str())
            .collect();
        // the default outputs: field.csv, not the NPY arrays, field.vtk or the full-size maps
        assert!(outputs.contains(&"field.csv"), "{outputs:?}");
        for name in ["status.png", "exx.png", "u.npy", "field.vtk"] {
            assert!(!outputs.contains(&name), "{name} in {outputs:?}");
            assert!(!dir.join(name).exists(), "{name} written");
        }
        // the report's previews are the map alone (the report draws their legends)
        for (name, size) in [
            ("status_preview.png", (400, 300)),
            ("eyy_preview.png", (400, 300)),
            ("u_preview.png", (400, 300)),
            ("v_preview.png", (400, 300)),
        ] {
            assert!(outputs.contains(&name), "{name} not in {outputs:?}");
            let img = image::open(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!((img.width(), img.height()), size, "{name}");
        }
        // the record lists the previews with their colour ranges
        let maps = r["front"]["maps"].as_array().unwrap();
        // the 2.24 kV frame also has its map against the demo's exact FE field (virtual DIC)
        let fe = r["front"]["fe_maps"].as_array().unwrap();
        assert_eq!(fe.len(), usize::from(r["voltage_kv"] == 2.24));
        for x in fe {
            let c = &x["comparison"];
            assert_eq!(c["verdict"], "consistent", "{c}");
            assert!((0.85..=1.15).contains(&c["rms_z"].as_f64().unwrap()), "{c}");
            assert_eq!(c["beyond_5"], 0, "{c}");
        }
        assert_eq!(maps.len(), 4 + fe.len());
        for m in maps {
            let range = &m["range"];
            if m["kind"] == "status" {
                assert!(range.is_null());
            } else {
                assert!(
                    range[0].as_f64().unwrap() < range[1].as_f64().unwrap(),
                    "{m}"
                );
            }
        }
        let c = counts(r);
        assert_eq!(
            c.iter().map(|x| x.1).sum::<u64>(),
            r["front"]["points"].as_u64().unwrap()
        );
        // the frame's row: one count cell per occurring status, in the header's order
        let file = r["file"].as_str().unwrap();
        let start = html
            .find(&format!("<tr><td>{file}</td>"))
            .unwrap_or_else(|| panic!("no row for {file}"));
        let row = &html[start..start + html[start..].find("</tr>").unwrap()];
        let cells: Vec<&str> = row
            .match_indices("<td class=\"n")
            .map(|(k, _)| {
                let cell = &row[k..];
                &cell[cell.find('>').unwrap() + 1..cell.find("</td>").unwrap()]
            })
            .collect();
        let want: Vec<String> = occurring
            .iter()
            .map(|n| {
                let k = c.iter().find(|x| &x.0 == n).map_or(0, |x| x.1);
                k.to_string()
            })
            .collect();
        assert_eq!(cells, want, "status counts of {file}");
        // the status map's caption lists the same counts
        let caption: Vec<String> = c
            .iter()
            .filter(|x| x.1 > 0)
            .map(|(n, k)| format!("{n} {k}"))
            .collect();
        let at = html
            .find(&format!("<h3>{file} ("))
            .unwrap_or_else(|| panic!("no maps heading for {file}"));
        let section = &html[at..at + html[at..].find("</div>\n").unwrap()];
        assert!(
            section.contains(&format!(
                "point status: {}</figcaption>",
                caption.join(", ")
            )),
            "status map caption of {file}"
        );
        // the legends are text: the statuses with their counts, and four colour bars' worth
        // of SVG labels (E_yy, u, v)
        for (n, k) in c.iter().filter(|x| x.1 > 0) {
            assert!(
                section.contains(&format!("</span>{n} {k} (")),
                "legend {n} of {file}"
            );
        }
        // (and the z map's against the FE field, on the frame that has one)
        let bars = 3 + usize::from(file.ends_with("2.24kV.tif"));
        assert_eq!(
            section.matches("<svg class=\"bar\"").count(),
            bars,
            "{file}"
        );
        assert!(section.contains(">E_yy</text>") && section.contains(">u (px)</text>"));
    }
    assert_eq!(
        html.matches("<div class=\"maps\">").count(),
        fronts.len(),
        "one row of maps per front frame"
    );
}

fn check_report(html: &str) {
    // the interactive section's scripts are inline (no src) and fetch nothing; the rest of the
    // page is checked with them cut out (their code has `//` comments)
    let mut page = String::new();
    let mut rest = html;
    let mut scripts = 0;
    while let Some(k) = rest.find("<script") {
        page.push_str(&rest[..k]);
        let open_end = k + rest[k..].find('>').unwrap();
        let open = &rest[k..=open_end];
        assert!(!open.contains("src"), "an external script: {open}");
        let close = open_end + rest[open_end..].find("</script>").unwrap();
        let code = &rest[open_end + 1..close];
        for bad in [
            "http:",
            "https:",
            "fetch(",
            "XMLHttpRequest",
            "import(",
            "WebSocket",
        ] {
            assert!(!code.contains(bad), "a script contains {bad}");
        }
        scripts += 1;
        rest = &rest[close + "</script>".len()..];
    }
    page.push_str(rest);
    assert_eq!(
        scripts, 3,
        "the interactive section's data, colours and code"
    );
    let html = page.as_str();
    // base64 payloads may contain "//": check the page with them cut out
    let mut text = String::new();
    let mut rest = html;
    while let Some(k) = rest.find("base64,") {
        text.push_str(&rest[..k + 7]);
        rest = &rest[k + 7..];
        let end = rest.find('"').unwrap();
        rest = &rest[end..];
    }
    text.push_str(rest);
    let html = text.as_str();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    for bad in [
        "http:", "https:", "//", "<script", "<link", "@import", "url(",
    ] {
        assert!(!html.contains(bad), "report contains {bad}");
    }
    // every src= is an inline data URI
    for (k, _) in html.match_indices("src=") {
        assert!(
            html[k..].starts_with("src=\"data:image/png;base64,"),
            "{}",
            &html[k..k + 40]
        );
    }
    // balanced tags for the containers used
    for t in ["html", "body", "table", "svg", "figure", "h2", "ul"] {
        let open =
            html.matches(&format!("<{t}>")).count() + html.matches(&format!("<{t} ")).count();
        let close = html.matches(&format!("</{t}>")).count();
        assert_eq!(open, close, "<{t}> {open} opened, {close} closed");
    }
    assert!(html.contains("<svg") && html.contains("fitted α"));
    assert!(
        html.matches("data:image/png;base64,").count() >= 3,
        "E_yy maps"
    );
}

#[test]
fn killed_run_then_rerun_matches_an_uninterrupted_run() {
    let dir = small_capture("kill");
    let full = dir.join("full");
    let st = bin()
        .args(["process", "--quiet"])
        .arg(&dir)
        .arg("-o")
        .arg(&full)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let want = files(&full);
    // kill after the n-th progress event (mid-frame, between frames, in the side frames)
    for n in [1usize, 2, 4, 6, 9, 12] {
        let out = dir.join(format!("killed{n}"));
        let mut child = bin()
            .args(["process", "--json"])
            .arg(&dir)
            .arg("-o")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        for _ in 0..n {
            lines.next();
        }
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        assert!(
            !out.join("summary.json").exists(),
            "the run after {n} events was not interrupted"
        );
        let st = bin()
            .args(["process", "--quiet"])
            .arg(&dir)
            .arg("-o")
            .arg(&out)
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success());
        assert_same_files(&files(&out), &want, &format!("kill after {n} events"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_and_mismatched_frames_are_reported_and_the_rest_processed() {
    let dir = small_capture("bad");
    // an unreadable front frame and a front frame of another size
    std::fs::write(dir.join("front/front_1.20kV.tif"), b"not a tiff").unwrap();
    let img = dicurve::image::Image::filled(200, 100, 0.5).unwrap();
    let st = dicurve::image::quantise(&img, 14, false).unwrap();
    std::fs::write(
        dir.join("front/front_1.80kV.tif"),
        dicurve::image::encode(&st, dicurve::image::OutputFormat::Tiff, Some(16383)).unwrap(),
    )
    .unwrap();
    // use discovery (no frames list) so the new files are found
    let m = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    let cut = m.find("[[frames]]").unwrap();
    std::fs::write(dir.join("capture.toml"), &m[..cut]).unwrap();
    let out = dir.join("out");
    let o = bin()
        .arg("process")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j = summary(&out);
    assert_eq!(j["failed"].as_u64(), Some(2));
    let frames = j["frames"].as_array().unwrap();
    let err = |f: &str| {
        frames
            .iter()
            .find(|r| r["record"]["file"] == f)
            .and_then(|r| r["record"]["error"].as_str())
            .unwrap_or("")
            .to_string()
    };
    assert!(
        err("front/front_1.20kV.tif").contains("cannot decode"),
        "{}",
        err("front/front_1.20kV.tif")
    );
    let e = err("front/front_1.80kV.tif");
    assert!(
        e.contains("200 x 100 px but the reference front/front_0.00kV.tif is 400 x 300 px"),
        "{e}"
    );
    let ok = frames
        .iter()
        .filter(|r| r["record"]["status"] == "ok")
        .count();
    assert_eq!(ok, 6);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn discovery_from_folders_names_and_content() {
    let dir = small_capture("discover");
    std::fs::remove_file(dir.join("capture.toml")).unwrap();
    let c = resolve(&dir).unwrap();
    assert_eq!(c.frames.len(), 7);
    assert!(c.frames.iter().all(|f| f.field_source == "file name"));
    assert_eq!(
        c.frames[c.reference.unwrap()].file,
        "front/front_0.00kV.tif"
    );
    assert_eq!(c.frames[3].field_mv_per_m, Some(22.400000000000002));
    // flat folder: views from content, names in other patterns
    let flat = temp_scratch("process", "flat");
    for (from, to) in [
        ("front/front_0.00kV.tif", "a_V0.tif"),
        ("front/front_0.80kV.tif", "a_800V.tif"),
        ("side/side_1.60kV.tif", "b_E16.0.tif"),
    ] {
        std::fs::copy(dir.join(from), flat.join(to)).unwrap();
    }
    let c = resolve(&flat).unwrap();
    let v: Vec<(&str, View, Option<f64>)> = c
        .frames
        .iter()
        .map(|f| (f.file.as_str(), f.view, f.field_mv_per_m))
        .collect();
    assert_eq!(
        v,
        vec![
            ("a_V0.tif", View::Front, Some(0.0)),
            ("a_800V.tif", View::Front, Some(8.0)),
            ("b_E16.0.tif", View::Side, Some(16.0)),
        ]
    );
    assert_eq!(c.reference, Some(0));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&flat);
}

#[test]
fn clear_messages_for_manifest_errors_missing_reference_and_empty_folder() {
    // manifest errors: line and key
    let e = parse_manifest("scale_px_per_mm = 55\n\n[dic]\nsubset = 15\nstpe = 7\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 5") && e.contains("dic.stpe") && e.contains("unknown field"),
        "{e}"
    );
    let e = parse_manifest("[actuator]\ncells = 3\nstiffener_modulus_mpa = -5\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 3") && e.contains("actuator.stiffener_modulus_mpa"),
        "{e}"
    );
    let e = parse_manifest("[[frames]]\nfile = \"a.tif\"\nview = \"top\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 3") && e.contains("frames[0].view"), "{e}");
    let e = parse_manifest("scale_px_per_mm = 0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("line 1") && e.contains("scale_px_per_mm"), "{e}");
    // through the CLI: exit code 2 and one line
    let dir = temp_scratch("process", "errors");
    std::fs::write(dir.join("capture.toml"), "[dic]\nsubset = 16\n").unwrap();
    let o = bin().arg("process").arg(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("capture.toml line 2, key `dic.subset`: subset 16"),
        "{err}"
    );
    // missing reference
    std::fs::write(
        dir.join("capture.toml"),
        "[[frames]]\nfile = \"front/ref.tif\"\nreference = true\n",
    )
    .unwrap();
    let err = resolve(&dir).unwrap_err().to_string();
    assert!(
        err.contains("reference frame front/ref.tif") && err.contains("does not exist"),
        "{err}"
    );
    // empty folder
    std::fs::remove_file(dir.join("capture.toml")).unwrap();
    let err = resolve(&dir).unwrap_err().to_string();
    assert!(err.starts_with("no frames found in"), "{err}");
    let o = bin().arg("process").arg(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shards_merge_into_one_summary_and_json_progress_parses() {
    let dir = small_capture("shard");
    let out = dir.join("sharded");
    for k in 1..=2 {
        let o = bin()
            .arg("process")
            .arg(&dir)
            .arg("-o")
            .arg(&out)
            .args(["--json", "--shard", &format!("{k}/2")])
            .output()
            .unwrap();
        assert!(o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        let lines: Vec<&str> = err.lines().collect();
        assert!(!lines.is_empty());
        for l in lines {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            assert!(v["stage"].is_string() && v["state"].is_string());
        }
        assert!(out.join(format!("shard-{k}-of-2.json")).is_file());
    }
    assert!(!out.join("summary.json").exists());
    let o = bin().arg("merge").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = summary(&out);
    assert_eq!(j["frames"].as_array().unwrap().len(), 7);
    assert_eq!(j["failed"].as_u64(), Some(0));
    // side results do not depend on the sharding
    let single = dir.join("single");
    let st = bin()
        .args(["process", "--quiet"])
        .arg(&dir)
        .arg("-o")
        .arg(&single)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(
        std::fs::read(out.join("curvature.csv")).unwrap(),
        std::fs::read(single.join("curvature.csv")).unwrap()
    );
    check_report(&std::fs::read_to_string(out.join("report.html")).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn readme_manifest_example_parses() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/capture.md")).unwrap();
    let start = readme
        .find("```toml\n")
        .expect("a toml block in docs/capture.md")
        + 8;
    let end = start + readme[start..].find("```").unwrap();
    let m = parse_manifest(&readme[start..end]).unwrap();
    assert_eq!(m.frames.len(), 3);
    assert_eq!(m.stiffener_lines[0].far_from_mm, Some(5.0));
    assert_eq!(m.fe.profiles.len(), 1);
}

/// File names as labs write them, in folders of any letter case: decimal commas, `p`, spaces,
/// `V=`, and a name that cannot be read unambiguously (a warning naming it, no voltage).
#[test]
fn capitalised_folders_and_lab_file_names() {
    let dir = small_capture("lab-names");
    std::fs::remove_file(dir.join("capture.toml")).unwrap();
    std::fs::rename(dir.join("front"), dir.join("Front")).unwrap();
    std::fs::rename(dir.join("side"), dir.join("SIDE")).unwrap();
    let renames = [
        ("Front/front_0.00kV.tif", "Front/ref 0 kV.tif"),
        ("Front/front_0.80kV.tif", "Front/act_0,80kV.tif"),
        ("Front/front_1.60kV.tif", "Front/act_V=1600.tif"),
        ("Front/front_2.24kV.tif", "Front/act_2p24kV.tif"),
        ("SIDE/side_0.80kV.tif", "SIDE/b_800 V.tif"),
        ("SIDE/side_1.60kV.tif", "SIDE/s_1.6 kV.tif"),
        ("SIDE/side_2.24kV.tif", "SIDE/e_2-24kV.tif"),
    ];
    for (a, b) in renames {
        std::fs::rename(dir.join(a), dir.join(b)).unwrap();
    }
    let c = resolve(&dir).unwrap();
    let got: BTreeMap<String, (View, Option<f64>, String)> = c
        .frames
        .iter()
        .map(|f| {
            (
                f.file.clone(),
                (f.view, f.voltage_kv, f.field_source.clone()),
            )
        })
        .collect();
    let want = [
        ("Front/ref 0 kV.tif", View::Front, Some(0.0)),
        ("Front/act_0,80kV.tif", View::Front, Some(0.8)),
        ("Front/act_V=1600.tif", View::Front, Some(1.6)),
        ("Front/act_2p24kV.tif", View::Front, Some(2.24)),
        ("SIDE/b_800 V.tif", View::Side, Some(0.8)),
        ("SIDE/s_1.6 kV.tif", View::Side, Some(1.6)),
        ("SIDE/e_2-24kV.tif", View::Side, None),
    ];
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (file, view, kv) in want {
        let (v, k, source) = &got[file];
        assert_eq!((*v, *k), (view, kv), "{file}");
        let expected = if kv.is_some() { "file name" } else { "none" };
        assert_eq!(source, expected, "{file}");
    }
    // the reference is the 0 V front frame, read from "ref 0 kV"
    let r = c.reference.expect("a reference");
    assert_eq!(c.frames[r].file, "Front/ref 0 kV.tif");
    let refused: Vec<&String> = c
        .warnings
        .iter()
        .filter(|w| w.starts_with("SIDE/e_2-24kV.tif: no voltage read from the file name"))
        .collect();
    assert_eq!(refused.len(), 1, "{:?}", c.warnings);
    assert!(
        refused[0].contains("joined by '-' (2-24)"),
        "{}",
        refused[0]
    );
    // and only that name is refused
    let all_refused = c
        .warnings
        .iter()
        .filter(|w| w.contains("no voltage read"))
        .count();
    assert_eq!(all_refused, 1, "{:?}", c.warnings);
}

/// `bit_depth` in `capture.toml`: for the capture in `[dic]`, overridden per frame; a bad value
/// is an error naming its line and key.
#[test]
fn bit_depth_from_the_manifest() {
    use dicurve::image::DepthOverride;
    use dicurve::Error;
    let dir = small_capture("bit-depth");
    let m = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    let m = m.replace("[dic]\n", "[dic]\nbit_depth = \"16\"\n");
    std::fs::write(dir.join("capture.toml"), &m).unwrap();
    let c = resolve(&dir).unwrap();
    assert!(!c.frames.is_empty());
    assert!(c
        .frames
        .iter()
        .all(|f| f.depth() == DepthOverride::AsIs(16)));
    // the demo frames are 14-bit: read as 16-bit they are darker, and still processed
    let frame = c.frames.iter().find(|f| f.view == View::Front).unwrap();
    let bytes = std::fs::read(dir.join(&frame.file)).unwrap();
    let read = dicurve::image::decode(&frame.file, &bytes, frame.depth()).unwrap();
    assert_eq!(read.info.bit_depth, 16);
    for (text, key) in [
        ("[dic]\nbit_depth = \"13x\"\n", "dic.bit_depth"),
        (
            "[[frames]]\nfile = \"a.tif\"\nbit_depth = \"99\"\n",
            "frames[0].bit_depth",
        ),
    ] {
        match parse_manifest(text) {
            Err(Error::Manifest { key: k, line, .. }) => {
                assert_eq!(k, key, "{text}");
                assert!(line > 0, "{text}");
            }
            other => panic!("{text}: {other:?}"),
        }
    }
    let ok = parse_manifest("[[frames]]\nfile = \"a.tif\"\nbit_depth = \"12msb\"\n").unwrap();
    assert_eq!(ok.frames[0].bit_depth.as_deref(), Some("12msb"));
}

/// Without a manifest and without a front frame at 0 V no loaded frame becomes the reference:
/// the capture is refused (exit 2) with a message saying how to name one, and `--reference`
/// names it.
#[test]
fn the_reference_is_never_a_guess_without_a_manifest() {
    use dicurve::process::capture::resolve_with;
    let dir = small_capture("no-reference");
    std::fs::remove_file(dir.join("capture.toml")).unwrap();
    std::fs::rename(
        dir.join("front/front_0.00kV.tif"),
        dir.join("front/unloaded.tif"),
    )
    .unwrap();
    let e = resolve(&dir).unwrap_err().to_string();
    assert!(
        e.contains("no front frame at 0 V") && e.contains("reference = true"),
        "{e}"
    );
    let out = bin()
        .arg("process")
        .arg(&dir)
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--reference FILE"), "{err}");
    // named: that frame is the reference
    let c = resolve_with(&dir, Some(Path::new("front/unloaded.tif"))).unwrap();
    let r = c.reference.unwrap();
    assert_eq!(c.frames[r].file, "front/unloaded.tif");
    // also with the capture folder in the path
    let c = resolve_with(&dir, Some(&dir.join("front/unloaded.tif"))).unwrap();
    assert_eq!(c.frames[c.reference.unwrap()].file, "front/unloaded.tif");
    // a file that is not a front frame of the capture is an error
    assert!(resolve_with(&dir, Some(Path::new("side/side_0.80kV.tif"))).is_err());
    let out = bin()
        .arg("process")
        .arg(&dir)
        .args(["--quiet", "--reference", "front/unloaded.tif", "-o"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    common::cli::assert_success(&out);
}

/// The small demo capture named `name` with its manifest's frame list dropped (the voltages
/// then come from the file names) and the side frame `from` renamed to `to` (both under
/// `side/`); returns the folder and the full manifest text.
fn named_capture(name: &str, from: &str, to: &str) -> (PathBuf, String) {
    let dir = small_capture(name);
    let full = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    let settings = &full[..full.find("[[frames]]").unwrap()];
    std::fs::write(dir.join("capture.toml"), settings).unwrap();
    std::fs::rename(dir.join("side").join(from), dir.join("side").join(to)).unwrap();
    (dir, full)
}

/// How many of the capture's warnings start with `file` and contain `text`.
fn warnings_about(c: &dicurve::process::capture::Capture, file: &str, text: &str) -> usize {
    c.warnings
        .iter()
        .filter(|w| w.starts_with(file) && w.contains(text))
        .count()
}

/// Whether a warning of the processed capture's `summary.json` contains `text`.
fn summary_warns(out: &Path, text: &str) -> bool {
    summary(out)["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains(text))
}

/// The number of points of each model fit of a processed capture (at least one fit).
fn fit_points(out: &Path) -> Vec<u64> {
    let j = summary(out);
    let fits = j["model"]["fits"].as_array().unwrap().clone();
    assert!(!fits.is_empty(), "{}", j["model"]);
    fits.iter().map(|f| f["points"].as_u64().unwrap()).collect()
}

/// A file name that reads as a field beyond dielectric breakdown (`60kV` over a 0.1 mm cell:
/// 600 MV/m) is a warning in `summary.json` and stays out of the model fit.
#[test]
fn an_implausible_field_from_a_file_name_is_left_out_of_the_fit() {
    let (dir, _) = named_capture("implausible", "side_2.24kV.tif", "side_60kV.tif");
    let c = resolve(&dir).unwrap();
    let warned = warnings_about(&c, "side/side_60kV.tif", "200 MV/m");
    assert_eq!(warned, 1, "{:?}", c.warnings);
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        force: false,
        shard: None,
        cancel: None,
    };
    process(&c, &o, &mut |_| {}).unwrap();
    assert!(fit_points(&out).iter().all(|&n| n == 2));
    assert!(summary_warns(&out, "side/side_60kV.tif"));
}

/// A file-name voltage that stands out of its view's frame order (`side_16.0kV` after 0.8 and
/// 2.24 kV: 160 MV/m, below the breakdown check) is a warning, is marked in the report's frame
/// table and stays out of the model fit; the same frame confirmed by the manifest is fitted.
#[test]
fn a_voltage_out_of_frame_order_is_left_out_of_the_fit_unless_confirmed() {
    let (dir, full) = named_capture("sequence", "side_1.60kV.tif", "side_16.0kV.tif");
    let c = resolve(&dir).unwrap();
    let flagged: Vec<&str> = c
        .frames
        .iter()
        .filter(|f| f.out_of_sequence)
        .map(|f| f.file.as_str())
        .collect();
    assert_eq!(flagged, ["side/side_16.0kV.tif"]);
    let warned: Vec<&String> = c
        .warnings
        .iter()
        .filter(|w| w.starts_with("side/side_16.0kV.tif") && w.contains("out of line"))
        .collect();
    assert_eq!(warned.len(), 1, "{:?}", c.warnings);
    assert!(
        warned[0].contains("side/side_2.24kV.tif at 2.2400 kV"),
        "{}",
        warned[0]
    );
    assert!(
        !c.warnings.iter().any(|w| w.contains("200 MV/m")),
        "{:?}",
        c.warnings
    );
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    process(&c, &o, &mut |_| {}).unwrap();
    assert!(fit_points(&out).iter().all(|&n| n == 2));
    assert!(summary_warns(&out, "out of line"));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("in doubt, not fitted"));

    // confirmed: the manifest lists the frames and gives this one's voltage
    let confirmed = full.replace(
        "file = \"side/side_1.60kV.tif\"\nview = \"side\"\nvoltage_kv = 1.6\n",
        "file = \"side/side_16.0kV.tif\"\nview = \"side\"\nvoltage_kv = 16.0\n",
    );
    assert_ne!(confirmed, full);
    std::fs::write(dir.join("capture.toml"), &confirmed).unwrap();
    let c = resolve(&dir).unwrap();
    assert!(c.frames.iter().all(|f| !f.out_of_sequence));
    assert!(!c.warnings.iter().any(|w| w.contains("out of line")));
    process(
        &c,
        &ProcessOptions {
            out: out.clone(),
            force: true,
            ..Default::default()
        },
        &mut |_| {},
    )
    .unwrap();
    assert!(fit_points(&out).iter().all(|&n| n == 3));
}

/// The small demo states `[setup]` (camera, lens, a 300 mm stand-off): `summary.json` carries the
/// specification table with them and the out-of-plane bound of every measured front frame, exactly
/// |dome| / scale / 300 mm of the side frame at its voltage, each over a tenth of the strain and
/// so a warning; the report shows both. Without the stand-off there is no bound and the table
/// says "not given".
#[test]
fn specification_table_and_out_of_plane_bound() {
    let dir = small_capture("spec");
    let out = dir.join("out");
    let c = resolve(&dir).unwrap();
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    process(&c, &o, &mut |_| {}).unwrap();
    let s = summary(&out);
    let spec = s["specification"].as_array().unwrap();
    let item = |name: &str| {
        spec.iter()
            .find(|e| e["item"] == name)
            .unwrap_or_else(|| panic!("no {name}"))
            .clone()
    };
    assert_eq!(item("camera")["value"], "synthetic (dicurve demo renderer)");
    assert_eq!(item("stand-off distance (front camera)")["value"], 300.0);
    assert_eq!(item("scale")["value"], 13.75);
    let speckle = item("pattern feature size")["value"].as_f64().unwrap();
    assert!((3.0..8.0).contains(&speckle), "{speckle}");
    assert!(item("spatial resolution ℓ10 %")["source"]
        .as_str()
        .unwrap()
        .starts_with("predicted"));
    let frames = s["frames"].as_array().unwrap();
    let dome = |voltage: f64| {
        frames
            .iter()
            .map(|f| &f["record"])
            .find(|r| r["view"] == "side" && r["voltage_kv"].as_f64() == Some(voltage))
            .map(|r| r["side"]["dome_px"].as_f64().unwrap())
            .unwrap()
    };
    let bounds = s["out_of_plane"].as_array().unwrap();
    assert_eq!(bounds.len(), 3, "{bounds:?}");
    for b in bounds {
        let front = b["front_frame"].as_str().unwrap();
        let v = frames
            .iter()
            .map(|f| &f["record"])
            .find(|r| r["file"] == front)
            .unwrap()["voltage_kv"]
            .as_f64()
            .unwrap();
        let expected = dome(v).abs() / 13.75 / 300.0;
        let got = b["pseudo_strain"].as_f64().unwrap();
        assert!(
            (got - expected).abs() < 1e-15,
            "{front}: {got} against {expected}"
        );
        assert!(b["share_of_eyy"].as_f64().unwrap() > 0.1);
    }
    let warned = s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w.as_str().unwrap().contains("out-of-plane motion"))
        .count();
    assert_eq!(warned, 3);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Measurement specification"));
    assert!(html.contains("out-of-plane pseudo-strain ≤"));

    // without the stand-off: no bound, "not given"
    let manifest = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    let without: String = manifest
        .lines()
        .filter(|l| !l.starts_with("front_standoff_mm"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(without, manifest);
    std::fs::write(dir.join("capture.toml"), without).unwrap();
    let c = resolve(&dir).unwrap();
    process(&c, &o, &mut |_| {}).unwrap();
    let s = summary(&out);
    assert!(s["out_of_plane"].as_array().unwrap().is_empty());
    let standoff = s["specification"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["item"] == "stand-off distance (front camera)")
        .unwrap()
        .clone();
    assert_eq!(standoff["value"], "not given");
}

/// Without any scale the κ chart shows κ in 1/px against the voltage (not an empty chart), and
/// the warning names both ways to give the scale.
#[test]
fn without_a_scale_the_kappa_chart_is_in_px_against_voltage() {
    let dir = small_capture("no-scale");
    let toml = std::fs::read_to_string(dir.join("capture.toml")).unwrap();
    let kept: Vec<&str> = toml
        .lines()
        .filter(|l| !l.starts_with("scale_px_per_mm"))
        .collect();
    assert!(kept.len() < toml.lines().count(), "the demo states a scale");
    std::fs::write(dir.join("capture.toml"), kept.join("\n") + "\n").unwrap();
    let c = resolve(&dir).unwrap();
    assert!(c.scale_px_per_mm.is_none());
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    process(&c, &o, &mut |_| {}).unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let start = html.find("id=\"curvature\"").unwrap();
    let section = &html[start..start + html[start..].find("<h2").unwrap_or(html.len() - start)];
    assert!(section.contains("applied voltage (kV)"), "x axis");
    assert!(section.contains("1/px: no scale_px_per_mm or --px-per-mm given"));
    assert!(!section.contains(">no data<"), "an empty κ chart");
    // one marker per side frame and series (hollow circles and dots)
    let side = c.frames.iter().filter(|f| f.view == View::Side).count();
    assert_eq!(
        section.matches("r=\"5\"").count(),
        side + 1,
        "chord/dome markers + legend"
    );
    let j = summary(&out);
    let warned = j["warnings"].as_array().unwrap().iter().any(|w| {
        let w = w.as_str().unwrap();
        w.contains("scale_px_per_mm") && w.contains("--px-per-mm")
    });
    assert!(warned, "{}", j["warnings"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The demo's FE displacement field rewritten as an ABAQUS-style field report (banner, a
/// `Node Label` column, `COORD-COOR1 … U-U2` in another order than x, y, u, v, the footer)
/// reads as the same rows; a report without its U2 column, or with a short row, is refused
/// naming the file and the line.
#[test]
fn fe_fields_read_from_an_abaqus_style_report() {
    let dir = small_capture("fe_report");
    let csv = resolve(&dir).unwrap().fe_fields[0].rows.clone();
    assert!(csv.len() > 100);
    let mut rpt = String::from(
        "Field Output Report, written by hand for this test\n\n   Step: Step-1\n\n\
         Field Output reported at nodes for part: DEA-1\n\n\
         \x20 Node Label   U-U2   COORD-COOR1   COORD-COOR2   U-U1\n\
         \x20            @Loc 1        @Loc 1        @Loc 1  @Loc 1\n\
         -------------------------------------------------------\n",
    );
    for (k, r) in csv.iter().enumerate() {
        rpt.push_str(&format!(
            "{:>8} {:>14e} {:>12} {:>12} {:>14e}\n",
            k + 1,
            r[3],
            r[0],
            r[1],
            r[2]
        ));
    }
    rpt.push_str("\n  Minimum   -1.0E-03\n  At Node   3\n  Total     0.5\n");
    std::fs::write(dir.join("fe/disp_2.24kV.csv"), &rpt).unwrap();
    let c = resolve(&dir).unwrap();
    assert_eq!(c.fe_fields[0].rows, csv);
    // the header's U2 missing; a row short of one number
    std::fs::write(dir.join("fe/disp_2.24kV.csv"), rpt.replace("U-U2", "U-MAG")).unwrap();
    let e = resolve(&dir).unwrap_err().to_string();
    assert!(
        e.contains("disp_2.24kV.csv: line 7: the header has no U2 column"),
        "{e}"
    );
    let mut lines: Vec<&str> = rpt.lines().collect();
    let short = lines[12].rsplit_once(' ').unwrap().0.to_string();
    lines[12] = &short;
    std::fs::write(dir.join("fe/disp_2.24kV.csv"), lines.join("\n")).unwrap();
    let e = resolve(&dir).unwrap_err().to_string();
    assert!(
        e.contains("disp_2.24kV.csv: line 13: 4 values where the rows above have 5"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
