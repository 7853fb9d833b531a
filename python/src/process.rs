//! `process(capture_dir, out_dir, ...) -> dict` and `merge(dest, others) -> dict`: a capture
//! folder end to end as `dicurve process` runs it, the run's summary as a dict; `progress`, when
//! given, is called with each progress event (a dict) from the worker thread.

use crate::errors::OrRaise;
use pyo3::prelude::*;
use std::path::PathBuf;

/// `process(capture_dir, out_dir, *, reference=None, px_per_mm=None, force=False, shard=None,
/// progress=None, threads=None) -> dict` (the run summary: frames, recomputed, failed, total_s,
/// report, summary, warnings, failures). `shard=(k, n)` processes every n-th frame from the
/// k-th (1-based); `merge` joins the shards.
#[pyfunction]
#[pyo3(signature = (capture_dir, out_dir, *, reference = None, px_per_mm = None, force = false, shard = None, progress = None, threads = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn process(
    py: Python<'_>,
    capture_dir: PathBuf,
    out_dir: PathBuf,
    reference: Option<PathBuf>,
    px_per_mm: Option<f64>,
    force: bool,
    shard: Option<(usize, usize)>,
    progress: Option<Py<PyAny>>,
    threads: Option<usize>,
) -> PyResult<Py<PyAny>> {
    let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let o = dicurve::ProcessOptions {
        out: out_dir,
        force,
        shard,
        cancel: Some(cancel.clone()),
    };
    let s = crate::wait::run_cancellable(py, threads, Some(cancel), move || {
        let c = dicurve::process::capture::resolve_with_scale(
            &capture_dir,
            reference.as_deref(),
            px_per_mm,
        )
        .or_raise()?;
        let mut report = |e: &dicurve::process::Progress| {
            if let Some(cb) = &progress {
                Python::attach(|py| {
                    if let Ok(v) = crate::json::to_py(py, e) {
                        if let Err(err) = cb.call1(py, (v,)) {
                            err.print(py);
                        }
                    }
                });
            }
        };
        dicurve::process(&c, &o, &mut report).or_raise()
    })?;
    crate::json::to_py(py, &s)
}

/// `merge(dest, others) -> dict`: the shards' output folders `others` merged into `dest` (a
/// shard's output folder), the summary and report written there.
#[pyfunction]
pub(crate) fn merge(py: Python<'_>, dest: PathBuf, others: Vec<PathBuf>) -> PyResult<Py<PyAny>> {
    let s = crate::wait::run(py, None, move || {
        dicurve::process::merge(&dest, &others).or_raise()
    })?;
    crate::json::to_py(py, &s)
}
