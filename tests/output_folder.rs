//! The rules of an output folder: no output is, or replaces, an input (the input files' bytes
//! are compared before and after), a non-empty folder without the `.dicurve-output` marker is
//! refused unless `--force`, `demo` never overwrites a capture, one run at a time holds a
//! folder (a second exits 2 at once naming the first's process id, the first completes to the
//! bytes of a lone run; also when both start together), and temporaries of dead runs are
//! removed.

mod common;

use common::cli::dicurve_command as bin;
use common::scratch::{assert_same_files, files, temp_scratch};
use dicurve::demo::{synthesise, DemoOptions};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

fn small_capture(name: &str) -> PathBuf {
    let d = temp_scratch("output-folder", name);
    let cap = d.join("capture");
    synthesise(&cap, &DemoOptions::small()).unwrap();
    cap
}

fn process(cap: &Path, out: &Path, extra: &[&str]) -> Output {
    bin()
        .arg("process")
        .arg(cap)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap()
}

/// The single `error: ` line of a run that exited 2.
#[track_caller]
fn refused(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    lines[0].to_string()
}

/// Outputs without wall-clock timings (timings.json files, summary.json).
fn comparable(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = files(out);
    m.retain(|k, _| !k.ends_with("timings.json") && k != "summary.json");
    m
}

#[test]
fn process_into_its_own_capture_is_refused_and_changes_nothing() {
    let cap = small_capture("self");
    // the FE curvature table at the capture's top level, named like an output
    std::fs::copy(cap.join("fe/curvature.csv"), cap.join("curvature.csv")).unwrap();
    let m = std::fs::read_to_string(cap.join("capture.toml"))
        .unwrap()
        .replace(
            "curvature = \"fe/curvature.csv\"",
            "curvature = \"curvature.csv\"",
        );
    std::fs::write(cap.join("capture.toml"), m).unwrap();
    let before = files(&cap);
    for extra in [&[][..], &["--force"][..]] {
        let line = refused(&process(&cap, &cap, extra));
        assert!(
            line.contains(&cap.display().to_string())
                && line.contains("a folder of images `process` reads"),
            "{line}"
        );
        // and through a path that only names the same folder
        let odd = cap.join("front").join("..");
        let line = refused(&process(&cap, &odd, extra));
        assert!(line.contains("a folder of images"), "{line}");
    }
    // a view folder is refused too
    let line = refused(&process(&cap, &cap.join("front"), &["--force"]));
    assert!(line.contains("a folder of images"), "{line}");
    assert_same_files(&files(&cap), &before, "the capture after refused runs");
}

#[test]
fn an_output_that_would_replace_an_input_is_refused_naming_both() {
    let cap = small_capture("replace");
    // the FE table in another folder, which is then given as the output folder
    let elsewhere = cap.parent().unwrap().join("tables");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::copy(
        cap.join("fe/curvature.csv"),
        elsewhere.join("curvature.csv"),
    )
    .unwrap();
    let m = std::fs::read_to_string(cap.join("capture.toml"))
        .unwrap()
        .replace(
            "curvature = \"fe/curvature.csv\"",
            "curvature = \"../tables/curvature.csv\"",
        );
    std::fs::write(cap.join("capture.toml"), m).unwrap();
    let before = files(&elsewhere);
    let line = refused(&process(&cap, &elsewhere, &["--force"]));
    assert!(
        line.contains("would replace the input file")
            && line.contains("tables/curvature.csv")
            && line.contains("../tables/curvature.csv"),
        "{line}"
    );
    assert_same_files(&files(&elsewhere), &before, "the FE table's folder");
    // correlate: a mask named like one of its PNG maps (written with `--formats png`), in the
    // output folder
    let d = temp_scratch("output-folder", "correlate-mask");
    let o = bin()
        .args(["synth", "--width", "64", "--height", "48", "-o"])
        .arg(&d)
        .output()
        .unwrap();
    assert!(o.status.success());
    let mask = d.join("status.png");
    image::GrayImage::from_pixel(64, 48, image::Luma([255u8]))
        .save(&mask)
        .unwrap();
    let before = files(&d);
    let o = bin()
        .arg("correlate")
        .arg(d.join("ref.tif"))
        .arg(d.join("def.tif"))
        .arg("-o")
        .arg(&d)
        .arg("--mask")
        .arg(&mask)
        .args(["--formats", "csv,png"])
        .arg("--force")
        .output()
        .unwrap();
    let line = refused(&o);
    assert!(
        line.contains("would replace the input file") && line.contains("status.png"),
        "{line}"
    );
    assert_same_files(&files(&d), &before, "correlate's inputs");
}

#[test]
fn a_foreign_non_empty_folder_needs_force() {
    let cap = small_capture("foreign");
    let out = cap.parent().unwrap().join("mine");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), b"my notes").unwrap();
    let line = refused(&process(&cap, &out, &[]));
    assert!(
        line.contains(&out.display().to_string())
            && line.contains("not a dicurve output folder")
            && line.contains("--force"),
        "{line}"
    );
    assert_eq!(files(&out).len(), 1, "the refused run wrote something");
    // correlate too
    let pair = temp_scratch("output-folder", "foreign-pair");
    assert!(bin()
        .args(["synth", "--width", "64", "--height", "48", "-o"])
        .arg(&pair)
        .status()
        .unwrap()
        .success());
    let correlate = |extra: &[&str]| {
        bin()
            .arg("correlate")
            .arg(pair.join("ref.tif"))
            .arg(pair.join("def.tif"))
            .arg("-o")
            .arg(&out)
            .args(["--formats", "csv"])
            .args(extra)
            .output()
            .unwrap()
    };
    let line = refused(&correlate(&[]));
    assert!(line.contains("not a dicurve output folder"), "{line}");
    // with --force it is written, and marked, and a rerun needs no --force
    let o = process(&cap, &out, &["--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("notes.txt")).unwrap(),
        b"my notes".to_vec()
    );
    let marker = std::fs::read_to_string(out.join(".dicurve-output")).unwrap();
    assert!(marker.contains("\"command\":\"process\""), "{marker}");
    assert!(process(&cap, &out, &[]).status.success());
    // a marked folder takes another command's outputs
    let o = correlate(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("field.csv").is_file());
}

#[test]
fn demo_never_overwrites_a_capture() {
    let cap = small_capture("demo");
    // an earlier demo is redone
    let o = bin()
        .arg("demo")
        .arg(&cap)
        .args(["--small", "--no-process", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a user's capture is not
    let mine = cap.parent().unwrap().join("mine");
    std::fs::create_dir_all(mine.join("front")).unwrap();
    std::fs::write(mine.join("capture.toml"), b"scale_px_per_mm = 20\n").unwrap();
    std::fs::copy(
        cap.join("front/front_0.00kV.tif"),
        mine.join("front/front_0.00kV.tif"),
    )
    .unwrap();
    let before = files(&mine);
    let o = bin()
        .arg("demo")
        .arg(&mine)
        .args(["--small", "--quiet"])
        .output()
        .unwrap();
    let line = refused(&o);
    assert!(
        line.contains(&mine.display().to_string()) && line.contains("not a dicurve demo"),
        "{line}"
    );
    assert_same_files(&files(&mine), &before, "the capture demo was pointed at");
}

#[cfg(unix)]
fn signal(pid: u32, sig: &str) {
    let st = std::process::Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

#[cfg(unix)]
#[test]
fn a_second_run_on_a_folder_in_use_exits_at_once() {
    let cap = small_capture("lock");
    let lone = cap.parent().unwrap().join("lone");
    assert!(process(&cap, &lone, &[]).status.success());
    let want = comparable(&lone);
    for (trial, events) in [1usize, 3, 7].into_iter().enumerate() {
        let out = cap.parent().unwrap().join(format!("shared{trial}"));
        let mut first = bin()
            .arg("process")
            .arg(&cap)
            .arg("-o")
            .arg(&out)
            .arg("--json")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(first.stderr.take().unwrap()).lines();
        for _ in 0..events {
            lines.next().unwrap().unwrap();
        }
        // held still mid-run, so that the second run meets it for certain
        signal(first.id(), "-STOP");
        let t = std::time::Instant::now();
        let second = process(&cap, &out, &[]);
        let took = t.elapsed().as_secs_f64();
        signal(first.id(), "-CONT");
        let rest: Vec<String> = lines.map_while(|l| l.ok()).collect();
        let st = first.wait().unwrap();
        let line = refused(&second);
        assert!(
            line.contains(&format!(
                "{} is in use by another dicurve run (pid {})",
                out.display(),
                first.id()
            )),
            "{line}"
        );
        assert!(took < 2.0, "the second run took {took:.2} s to give up");
        assert!(st.success(), "the first run failed: {rest:?}");
        assert_same_files(&comparable(&out), &want, &format!("trial {trial}"));
        let j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(j["failed"].as_u64(), Some(0));
    }
}

/// Outputs without wall-clock timings, `summary.json` kept (its timings and `recomputed`
/// dropped): a wrong count of frames or failures shows.
fn comparable_with_summary(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = files(out);
    m.retain(|k, _| !k.ends_with("timings.json"));
    if let Some(b) = m.get_mut("summary.json") {
        let mut j: serde_json::Value = serde_json::from_slice(b).expect("summary.json parses");
        j.as_object_mut().unwrap().remove("timings");
        for f in j["frames"].as_array_mut().unwrap() {
            let f = f.as_object_mut().unwrap();
            f.remove("timings");
            f.remove("recomputed");
        }
        *b = serde_json::to_vec_pretty(&j).unwrap();
    }
    m
}

/// The number of trials of a long test: the environment variable `var`, or `default`.
fn trials(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Two `process` runs started together on one new output folder, the second after a random
/// delay of up to half a lone run (0 included: both claim the folder at the same moment), as
/// many trials as `DICURVE_CONCURRENCY_TRIALS` says (default 4; 20 by hand): one completes to
/// the bytes of a lone run (timings aside, `summary.json` included), the other exits 2 at once
/// naming the first's process id; never a failed frame.
#[cfg(unix)]
#[test]
fn two_runs_started_together_one_completes_the_other_exits() {
    use std::time::{Duration, Instant};
    let cap = small_capture("race");
    let lone = cap.parent().unwrap().join("lone");
    let t0 = Instant::now();
    assert!(process(&cap, &lone, &[]).status.success());
    let full = t0.elapsed();
    let want = comparable_with_summary(&lone);
    let n = trials("DICURVE_CONCURRENCY_TRIALS", 4);
    let mut rng = dicurve::rng::Rng::new(0x5EED_0032);
    let spawn = |out: &Path| {
        bin()
            .arg("process")
            .arg(&cap)
            .arg("-o")
            .arg(out)
            .arg("--quiet")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut slowest_refusal = Duration::ZERO;
    for trial in 0..n {
        let out = cap.parent().unwrap().join(format!("race{trial}"));
        // every third trial at the same moment, the others a random delay apart
        let delay = if trial % 3 == 0 {
            Duration::ZERO
        } else {
            full.mul_f64(0.5 * rng.uniform())
        };
        let run = |child: std::process::Child| {
            let t = Instant::now();
            std::thread::spawn(move || {
                let o = child.wait_with_output().unwrap();
                (o, t.elapsed())
            })
        };
        let a = spawn(&out);
        let ida = a.id();
        let wa = run(a);
        std::thread::sleep(delay);
        let b = spawn(&out);
        let idb = b.id();
        let wb = run(b);
        let ((oa, took_a), (ob, took_b)) = (wa.join().unwrap(), wb.join().unwrap());
        let what = format!(
            "trial {trial} (second run {:.0} ms later)",
            delay.as_secs_f64() * 1e3
        );
        let codes = (oa.status.code(), ob.status.code());
        let (winner, loser, wid, took) = match codes {
            (Some(0), Some(2)) => (&oa, &ob, ida, took_b),
            // the second run took the folder first (both started together)
            (Some(2), Some(0)) => (&ob, &oa, idb, took_a),
            _ => panic!(
                "{what}: exit codes {codes:?}, stderr {:?} / {:?}",
                String::from_utf8_lossy(&oa.stderr),
                String::from_utf8_lossy(&ob.stderr)
            ),
        };
        let line = refused(loser);
        assert!(
            line.contains(&format!(
                "{} is in use by another dicurve run (pid {wid})",
                out.display()
            )),
            "{what}: {line}"
        );
        assert!(
            took.as_secs_f64() < 2.0,
            "{what}: the refused run took {:.2} s to give up",
            took.as_secs_f64()
        );
        slowest_refusal = slowest_refusal.max(took);
        let err = String::from_utf8_lossy(&winner.stderr);
        assert!(!err.contains("error"), "{what}: {err}");
        assert_same_files(&comparable_with_summary(&out), &want, &what);
        let j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!(j["failed"].as_u64(), Some(0), "{what}");
        eprintln!("{what}: exit codes {codes:?}, identical to the lone run");
        let _ = std::fs::remove_dir_all(&out);
    }
    eprintln!(
        "{n} trials: one run completed identically, the other exited 2 (slowest refusal {:.0} \
         ms); lone run {:.2} s",
        slowest_refusal.as_secs_f64() * 1e3,
        full.as_secs_f64()
    );
}

#[test]
fn correlate_removes_the_temporaries_of_a_dead_run() {
    let d = temp_scratch("output-folder", "correlate-temps");
    assert!(bin()
        .args(["synth", "--width", "64", "--height", "48", "-o"])
        .arg(&d)
        .status()
        .unwrap()
        .success());
    let out = d.join("out");
    let run = || {
        bin()
            .arg("correlate")
            .arg(d.join("ref.tif"))
            .arg(d.join("def.tif"))
            .arg("-o")
            .arg(&out)
            .args(["--formats", "csv"])
            .output()
            .unwrap()
    };
    assert!(run().status.success());
    // as if a run had been killed while writing field.csv (a process id that cannot exist)
    let stale = out.join(".field.csv.tmp-4200000");
    std::fs::write(&stale, b"x,y,u").unwrap();
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!stale.exists(), "the dead run's temporary is still there");
    let left: Vec<String> = files(&out)
        .into_keys()
        .filter(|k| k.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// The writers of single commands follow the same rules: `strain -o` never replaces the
/// field.csv it reads (not even with `--force`) and needs `--force` for a stranger's non-empty
/// folder; `synth -o` never writes its frames over a folder of someone else's images without
/// `--force`; `curvature -o` may not be one of its images, and its `--overlay` folder follows
/// the marker rule. Every input's bytes are compared before and after.
#[test]
fn strain_synth_and_curvature_never_replace_inputs() {
    let d = temp_scratch("output-folder", "writers");
    let frames = d.join("frames");
    let side = d.join("side");
    let ok = |args: &[&std::ffi::OsStr]| {
        let o = bin().args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let synth = |out: &Path, extra: &[&str]| {
        bin()
            .arg("synth")
            .args(extra)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap()
    };
    let small = ["--width", "64", "--height", "48"];
    assert!(synth(&frames, &small).status.success());
    assert!(synth(&side, &["--case", "side"]).status.success());
    let c = d.join("c");
    ok(&[
        "correlate".as_ref(),
        frames.join("ref.tif").as_os_str(),
        frames.join("def.tif").as_os_str(),
        "-o".as_ref(),
        c.as_os_str(),
        "--formats".as_ref(),
        "csv".as_ref(),
    ]);
    let inputs = [&frames, &side, &c];
    let before: Vec<_> = inputs.iter().map(|p| files(p)).collect();
    let field = c.join("field.csv");

    // strain: into the folder of its field.csv, with and without --force
    for force in [&[][..], &["--force"][..]] {
        let o = bin()
            .arg("strain")
            .arg(&field)
            .arg("-o")
            .arg(&c)
            .args(force)
            .output()
            .unwrap();
        let line = refused(&o);
        assert!(
            line.contains("would replace the input file") && line.contains("field.csv"),
            "{line}"
        );
    }
    // a stranger's non-empty folder: refused, then written with --force (their file kept)
    let theirs = d.join("theirs");
    std::fs::create_dir_all(&theirs).unwrap();
    std::fs::write(theirs.join("notes.txt"), b"mine").unwrap();
    let strain_into = |out: &Path, force: bool| {
        bin()
            .arg("strain")
            .arg(&field)
            .arg("-o")
            .arg(out)
            .args(force.then_some("--force"))
            .output()
            .unwrap()
    };
    let line = refused(&strain_into(&theirs, false));
    assert!(line.contains("is not a dicurve output folder"), "{line}");
    assert!(!theirs.join("field.csv").exists());
    assert!(strain_into(&theirs, true).status.success());
    assert!(theirs.join("field.csv").is_file() && theirs.join(".dicurve-output").is_file());
    assert_eq!(std::fs::read(theirs.join("notes.txt")).unwrap(), b"mine");
    // and again: the marker makes it dicurve's
    assert!(strain_into(&theirs, false).status.success());

    // synth over a folder holding someone's ref.tif
    let capture = d.join("capture");
    std::fs::create_dir_all(&capture).unwrap();
    std::fs::copy(side.join("side.tif"), capture.join("ref.tif")).unwrap();
    let mine = files(&capture);
    let line = refused(&synth(&capture, &small));
    assert!(
        line.contains("is not a dicurve output folder") && line.contains("--force"),
        "{line}"
    );
    assert_same_files(&files(&capture), &mine, "synth without --force");
    assert!(synth(&capture, &[&small[..], &["--force"]].concat())
        .status
        .success());
    assert!(files(&capture)["ref.tif"] != mine["ref.tif"]);

    // curvature: -o one of its images; an overlay folder of a stranger's
    let img = side.join("side.tif");
    for csv in [img.clone(), side.join(".").join("side.tif")] {
        let o = bin()
            .arg("curvature")
            .arg(&img)
            .arg("-o")
            .arg(&csv)
            .output()
            .unwrap();
        let line = refused(&o);
        assert!(line.contains("would replace the input file"), "{line}");
    }
    let o = bin()
        .arg("curvature")
        .arg(&img)
        .arg("--overlay")
        .arg(&theirs)
        .output()
        .unwrap();
    // theirs now carries strain's marker: a dicurve folder, written into
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(theirs.join("side.overlay.png").is_file());
    for (dir_opt, name) in [
        ("--overlay", "side.overlay.png"),
        ("--profiles", "side.kappa_profile.csv"),
    ] {
        let stranger = d.join(format!("stranger{dir_opt}"));
        std::fs::create_dir_all(&stranger).unwrap();
        std::fs::write(stranger.join("notes.txt"), b"mine").unwrap();
        let run = |force: bool| {
            bin()
                .arg("curvature")
                .arg(&img)
                .arg(dir_opt)
                .arg(&stranger)
                .args(force.then_some("--force"))
                .output()
                .unwrap()
        };
        let line = refused(&run(false));
        assert!(
            line.contains("is not a dicurve output folder"),
            "{dir_opt}: {line}"
        );
        assert!(!stranger.join(name).exists());
        assert!(run(true).status.success());
        assert!(stranger.join(name).is_file());
        assert_eq!(std::fs::read(stranger.join("notes.txt")).unwrap(), b"mine");
    }
    // both folders the same: one claim, both written
    let both = d.join("both");
    let o = bin()
        .arg("curvature")
        .arg(&img)
        .arg("--overlay")
        .arg(&both)
        .arg("--profiles")
        .arg(both.join("."))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        both.join("side.overlay.png").is_file() && both.join("side.kappa_profile.csv").is_file()
    );

    for (p, b) in inputs.iter().zip(&before) {
        assert_same_files(&files(p), b, &format!("{}", p.display()));
    }
}
