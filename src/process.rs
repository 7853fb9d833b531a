//! `process`, `demo` and `merge`: a capture folder end to end, with progress on stderr.

use crate::args::*;
use anyhow::Result;
use std::path::PathBuf;

/// The progress printer of `process`: one line per event on stderr (one JSON object with
/// `--json`). `--quiet` silences progress, never problems: a failed frame is always an
/// `error: FILE: problem` line and a warning a `warning: ` line (JSON events with `--json`).
/// The warnings it printed are collected in `printed`.
pub(crate) fn progress_printer<'a>(
    p: &'a ProgressArgs,
    printed: &'a mut Vec<String>,
) -> impl FnMut(&dicurve::process::Progress) + 'a {
    move |e| {
        if e.stage == "warning" {
            if let Some(m) = &e.message {
                printed.push(m.clone());
            }
        }
        if p.json {
            if let Ok(s) = serde_json::to_string(e) {
                tell!("{s}");
            }
            return;
        }
        let m = e.message.as_deref().unwrap_or("");
        if e.stage == "warning" {
            tell!("warning: {m}");
            return;
        }
        if e.state == "failed" {
            // the message names the file when it comes from reading it
            if m.contains(&e.file) {
                tell!("error: {m}");
            } else {
                tell!("error: {}: {m}", e.file);
            }
            return;
        }
        if p.quiet {
            return;
        }
        if e.stage == "finalise" {
            tell!("summary, curvature table and report ...");
            return;
        }
        let t = e
            .seconds
            .map(|s| format!(" ({s:.2} s)"))
            .unwrap_or_default();
        let m = e
            .message
            .as_deref()
            .map(|m| format!(": {m}"))
            .unwrap_or_default();
        tell!(
            "[{}/{}] {} {} {} {}{t}{m}",
            e.index,
            e.total,
            e.view.name(),
            e.file,
            e.stage,
            e.state
        );
    }
}

pub(crate) fn run_process(
    dir: &std::path::Path,
    reference: Option<&std::path::Path>,
    px_per_mm: Option<f64>,
    o: &dicurve::process::ProcessOptions,
    p: &ProgressArgs,
) -> Result<bool> {
    let capture = dicurve::process::capture::resolve_with_scale(dir, reference, px_per_mm)?;
    let mut printed: Vec<String> = capture.warnings.clone();
    if !p.json {
        for w in &capture.warnings {
            tell!("warning: {w}");
        }
    }
    let s = {
        let mut printer = progress_printer(p, &mut printed);
        dicurve::process::process(&capture, o, &mut printer)?
    };
    // the warnings of the summary that no event carried (model fit, FE, out-of-plane, ...)
    if !p.json {
        for w in s.warnings.iter().filter(|w| !printed.contains(w)) {
            tell!("warning: {w}");
        }
    }
    say!(
        "{} frames ({} computed, {} failed, {} warnings) in {:.2} s; {}",
        s.frames,
        s.recomputed,
        s.failed,
        s.warnings.len(),
        s.total_s,
        where_written(&s)
    );
    Ok(s.failed == 0)
}

pub(crate) fn cmd_process(a: &ProcessArgs) -> Result<bool> {
    let o = dicurve::process::ProcessOptions {
        out: a.output.clone().unwrap_or_else(|| a.dir.join("out")),
        force: a.force,
        shard: a.shard,
        cancel: None,
    };
    run_process(&a.dir, a.reference.as_deref(), a.px_per_mm, &o, &a.progress)
}

pub(crate) fn cmd_demo(
    dir: &std::path::Path,
    small: bool,
    no_process: bool,
    p: &ProgressArgs,
) -> Result<bool> {
    let opts = if small {
        dicurve::demo::DemoOptions::small()
    } else {
        dicurve::demo::DemoOptions::full()
    };
    let t0 = std::time::Instant::now();
    if !p.quiet {
        tell!(
            "synthesising a {} x {} capture into {} ...",
            opts.width,
            opts.height,
            dir.display()
        );
    }
    let progress = |f: &dicurve::demo::SynthProgress| {
        if p.json {
            tell!(
                "{}",
                serde_json::json!({ "stage": "synthesise", "file": f.file, "done": f.done,
                                    "total": f.total, "seconds": t0.elapsed().as_secs_f64() })
            );
        } else if !p.quiet {
            tell!(
                "  [{}/{}] {} ({:.1} s)",
                f.done,
                f.total,
                f.file,
                t0.elapsed().as_secs_f64()
            );
        }
    };
    dicurve::demo::synthesise_with(dir, &opts, &progress)?;
    say!(
        "synthesised {} in {:.1} s",
        dir.display(),
        t0.elapsed().as_secs_f64()
    );
    if no_process {
        return Ok(true);
    }
    let o = dicurve::process::ProcessOptions {
        out: dir.join("out"),
        force: false,
        shard: None,
        cancel: None,
    };
    let ok = run_process(dir, None, None, &o, p)?;
    say!(
        "open {} in a browser",
        dir.join("out").join("report.html").display()
    );
    Ok(ok)
}

/// "summary PATH[, report PATH]" for a run's closing line.
pub(crate) fn where_written(s: &dicurve::process::RunSummary) -> String {
    let report = s
        .report
        .as_ref()
        .map(|r| format!(", report {}", r.display()))
        .unwrap_or_default();
    format!("summary {}{report}", s.summary.display())
}

pub(crate) fn cmd_merge(outputs: &[PathBuf]) -> Result<bool> {
    let s = dicurve::process::merge(&outputs[0], &outputs[1..])?;
    for f in &s.failures {
        tell!("error: {f}");
    }
    for w in &s.warnings {
        tell!("warning: {w}");
    }
    say!(
        "{} frames ({} failed); {}",
        s.frames,
        s.failed,
        where_written(&s)
    );
    Ok(s.failed == 0)
}
