//! Nothing lost: `dicurve process` killed (SIGKILL) at random moments, once or several times in
//! a row, and `dicurve correlate` of a full frame killed at random moments, then run again,
//! always end with the same files as an uninterrupted run (byte for byte, wall-clock timings
//! aside), no temporary or half-written file, and the input files unchanged. The number of
//! kills is `DICURVE_KILL_TRIALS` (small by default; 30 by hand). The kill delays come from a
//! seeded generator, so a failing trial can be replayed; they are drawn over the duration of an
//! uninterrupted run measured first (only to spread the kills, nothing is asserted about time).

mod common;

use common::cli::dicurve_command;
use common::scratch::{assert_same_files, files, scratch};
use dicurve::demo::{synthesise, DemoOptions};
use dicurve::process::Fnv;
use dicurve::rng::Rng;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

fn hashes(root: &Path) -> BTreeMap<String, String> {
    files(root)
        .into_iter()
        .map(|(k, v)| {
            let mut h = Fnv::default();
            h.write(&v);
            (k, h.hex())
        })
        .collect()
}

/// The outputs with wall-clock timings removed: `timings.json` files are dropped, and
/// `summary.json` loses its `timings` and each frame's `timings` and `recomputed` (whether this
/// run or an earlier one computed it).
fn comparable(out: &Path) -> BTreeMap<String, Vec<u8>> {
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

fn process(cap: &Path, out: &Path) -> Command {
    let mut c = dicurve_command();
    c.arg("process")
        .arg(cap)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    c
}

/// What a kill left behind: (frames with `done.json`, summary written). A kill that came
/// before the output folder was created left nothing.
fn state(out: &Path) -> (usize, bool) {
    if !out.exists() {
        return (0, false);
    }
    let done = files(out)
        .keys()
        .filter(|k| k.ends_with("done.json"))
        .count();
    (done, out.join("summary.json").is_file())
}

/// The number of kills of a test: `DICURVE_KILL_TRIALS`, or `default` (30 by hand, e.g.
/// `DICURVE_KILL_TRIALS=30 cargo test --release --test interrupt -- --nocapture`).
fn kill_trials(default: usize) -> usize {
    std::env::var("DICURVE_KILL_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The temporaries (`.name.tmp-PID`) below `root`.
fn temporaries(root: &Path) -> Vec<String> {
    files(root)
        .into_keys()
        .filter(|k| k.contains(".tmp-"))
        .collect()
}

#[test]
fn killed_runs_resume_to_the_outputs_of_an_uninterrupted_run() {
    let root = scratch("interrupt", "loop");
    let cap = root.join("capture");
    synthesise(&cap, &DemoOptions::small()).unwrap();
    let inputs_before = hashes(&cap);

    let want_dir = root.join("uninterrupted");
    let t0 = Instant::now();
    assert!(process(&cap, &want_dir).status().unwrap().success());
    let full = t0.elapsed();
    let want = comparable(&want_dir);
    let frames = want.keys().filter(|k| k.ends_with("done.json")).count();
    assert!(frames >= 5 && want.contains_key("report.html"), "{want:?}");

    let mut rng = Rng::new(0x5EED_0008);
    let (mut trials, mut kills, mut mid_run, mut partial) = (0, 0, 0, 0);
    // at least n trials, and on until n kills have hit a running process
    let n = kill_trials(10);
    while trials < n || (mid_run < n && trials < 3 * n) {
        trials += 1;
        let out = root.join(format!("trial{trials}"));
        let interruptions = 1 + (rng.next_u64() % 3) as usize;
        let mut log = Vec::new();
        for k in 0..interruptions {
            // a resumed run has less left to do: kill it sooner
            let span = if k == 0 { 0.9 } else { 0.5 };
            let delay = full.mul_f64(rng.uniform() * span);
            let mut child = process(&cap, &out).spawn().unwrap();
            std::thread::sleep(delay);
            kills += 1;
            let running = child.try_wait().unwrap().is_none();
            let _ = child.kill(); // SIGKILL
            let _ = child.wait();
            let (done, summary) = state(&out);
            if running {
                mid_run += 1;
                if done > 0 && done < frames && !summary {
                    partial += 1;
                }
            }
            log.push(format!(
                "kill after {:.0} ms ({}), {done}/{frames} frames done{}",
                delay.as_secs_f64() * 1e3,
                if running { "running" } else { "had finished" },
                if summary { ", summary written" } else { "" }
            ));
        }
        let st = process(&cap, &out).status().unwrap();
        assert!(st.success(), "trial {trials} ({log:?}): rerun failed");
        let left = temporaries(&out);
        assert!(left.is_empty(), "trial {trials} ({log:?}): {left:?} left");
        assert_same_files(
            &comparable(&out),
            &want,
            &format!("trial {trials} ({log:?})"),
        );
        eprintln!("trial {trials}: {}; rerun identical", log.join("; "));
        let _ = std::fs::remove_dir_all(&out);
    }
    eprintln!(
        "{trials} trials, {kills} kills, {mid_run} while running ({partial} with some frames \
         done and others not), uninterrupted run {:.2} s",
        full.as_secs_f64()
    );
    assert!(mid_run >= n, "only {mid_run} kills hit a running process");
    assert!(partial >= 1, "no kill left a partly processed capture");
    assert_eq!(hashes(&cap), inputs_before, "the capture's files changed");
    let _ = std::fs::remove_dir_all(&root);
}

/// `correlate`'s outputs with wall-clock timings removed (`field.json`'s `timings` and the
/// solver's CPU seconds).
fn correlate_comparable(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = files(out);
    if let Some(b) = m.get_mut("field.json") {
        let mut j: serde_json::Value = serde_json::from_slice(b).expect("field.json parses");
        j.as_object_mut().unwrap().remove("timings");
        let solver = j["solver"].as_object_mut().expect("field.json has solver");
        let cpu: Vec<String> = solver
            .keys()
            .filter(|k| k.ends_with("_cpu_s"))
            .cloned()
            .collect();
        assert!(!cpu.is_empty(), "{solver:?}");
        for k in cpu {
            solver.remove(&k);
        }
        *b = serde_json::to_vec_pretty(&j).unwrap();
    }
    m
}

/// `correlate` of a full camera frame (1624 x 1224 px, every export) killed (SIGKILL) at as
/// many random moments as `DICURVE_KILL_TRIALS` says (default 6; every other one in the
/// run's second half), each then run again: the same files as an uninterrupted run, byte for
/// byte (timings aside), no temporary left.
#[test]
fn killed_correlate_reruns_to_the_outputs_of_an_uninterrupted_run() {
    let root = scratch("interrupt", "correlate");
    let frames = root.join("frames");
    let st = dicurve_command()
        .args(["synth", "--case", "strain", "-o"])
        .arg(&frames)
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(st.success());
    let inputs_before = hashes(&frames);
    let correlate = |out: &Path| {
        let mut c = dicurve_command();
        c.arg("correlate")
            .arg(frames.join("ref.tif"))
            .arg(frames.join("def.tif"))
            .arg("-o")
            .arg(out)
            .args(["--formats", "all"])
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        c
    };
    let want_dir = root.join("uninterrupted");
    let t0 = Instant::now();
    assert!(correlate(&want_dir).status().unwrap().success());
    let full = t0.elapsed();
    let want = correlate_comparable(&want_dir);
    assert!(
        want.contains_key("field.csv") && want.contains_key("eyy.png"),
        "{:?}",
        want.keys()
    );
    let n = kill_trials(6);
    let mut rng = Rng::new(0x5EED_0032);
    let (mut mid_run, mut with_outputs) = (0, 0);
    for trial in 1..=n {
        let out = root.join(format!("trial{trial}"));
        // every other kill in the later part of the run, where the exports are written
        let u = rng.uniform();
        let delay = full.mul_f64(if trial % 2 == 0 { 0.5 + 0.5 * u } else { u });
        let mut child = correlate(&out).spawn().unwrap();
        std::thread::sleep(delay);
        let running = child.try_wait().unwrap().is_none();
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let left = if out.exists() { files(&out).len() } else { 0 };
        if running {
            mid_run += 1;
            with_outputs += usize::from(left > 2);
        }
        let st = correlate(&out).status().unwrap();
        let what = format!(
            "trial {trial} (kill after {:.0} ms, {}, {left} files left)",
            delay.as_secs_f64() * 1e3,
            if running { "running" } else { "had finished" }
        );
        assert!(st.success(), "{what}: rerun failed");
        let temps = temporaries(&out);
        assert!(temps.is_empty(), "{what}: {temps:?} left");
        assert_same_files(&correlate_comparable(&out), &want, &what);
        eprintln!("{what}; rerun identical");
        let _ = std::fs::remove_dir_all(&out);
    }
    eprintln!(
        "{n} kills of correlate ({mid_run} while running, {with_outputs} of them after some \
         outputs were written), uninterrupted run {:.2} s",
        full.as_secs_f64()
    );
    assert!(
        mid_run * 2 >= n,
        "only {mid_run} of {n} kills hit a running process"
    );
    assert_eq!(hashes(&frames), inputs_before, "the frames changed");
    let _ = std::fs::remove_dir_all(&root);
}

/// A temporary file left by a killed run next to an output that is not recomputed (the
/// reference's record, a finished frame) is removed by the next run; one of a process that
/// still exists is left alone (it may be writing it).
#[test]
fn stale_temporary_files_are_removed_on_rerun() {
    let root = scratch("interrupt", "stale");
    let cap = root.join("capture");
    synthesise(&cap, &DemoOptions::small()).unwrap();
    let want_dir = root.join("want");
    assert!(process(&cap, &want_dir).status().unwrap().success());
    let want = comparable(&want_dir);
    let out = root.join("out");
    assert!(process(&cap, &out).status().unwrap().success());
    // as if killed while writing: the reference's done.json (rewritten without recomputing)
    // and a finished frame's field.csv under the id of a process that cannot exist (above
    // Linux's largest process id, 2^22)
    let dead = 4_200_000;
    let reference = out.join("front").join("front_0.00kV");
    assert!(reference.join("done.json").is_file(), "{reference:?}");
    std::fs::remove_file(reference.join("done.json")).unwrap();
    std::fs::write(reference.join(format!(".done.json.tmp-{dead}")), b"{\"fi").unwrap();
    let finished = out.join("front").join("front_2.24kV");
    assert!(finished.join("done.json").is_file(), "{finished:?}");
    std::fs::write(finished.join(format!(".field.csv.tmp-{dead}")), b"x_px,y").unwrap();
    std::fs::write(out.join(format!(".summary.json.tmp-{dead}")), b"{").unwrap();
    // a live process's temporary (this test's): kept
    let live = finished.join(format!(".u.npy.tmp-{}", std::process::id()));
    if cfg!(target_os = "linux") {
        std::fs::write(&live, b"x").unwrap();
    }
    assert!(process(&cap, &out).status().unwrap().success());
    if cfg!(target_os = "linux") {
        assert!(live.is_file(), "a live process's temporary was removed");
        std::fs::remove_file(&live).unwrap();
    }
    let got = comparable(&out);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );
    let _ = std::fs::remove_dir_all(&root);
}
