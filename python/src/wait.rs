//! Running library work off the GIL and interruptibly: the work runs on a thread of its own
//! (in a rayon pool of `threads` workers when given), while the calling thread, with the GIL
//! released, waits in slices of [`POLL`] and checks for signals between them, so that Ctrl-C
//! raises `KeyboardInterrupt` within about 50 ms. An interrupted `process` is told to stop
//! ([`run_cancellable`]: the library's `ProcessOptions::cancel`) and does so before its next
//! frame, releasing the output folder; other interrupted calls (one correlation, a curvature,
//! a render: a few seconds at most) finish on their thread and their result is dropped.

use crate::errors::{raise, Kind};
use pyo3::prelude::*;
use std::sync::mpsc;
use std::time::Duration;

/// How often signals are checked while waiting.
const POLL: Duration = Duration::from_millis(50);

/// `work()` on its own thread (with `threads` rayon workers, or the global pool), the GIL
/// released while waiting.
pub(crate) fn run<T, F>(py: Python<'_>, threads: Option<usize>, work: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> PyResult<T> + Send + 'static,
{
    run_cancellable(py, threads, None, work)
}

/// [`run`], setting `cancel` when the wait is interrupted, so that work which watches it stops.
pub(crate) fn run_cancellable<T, F>(
    py: Python<'_>,
    threads: Option<usize>,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    work: F,
) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> PyResult<T> + Send + 'static,
{
    let pool = match threads {
        Some(0) => return Err(crate::errors::value("threads 0: expected at least 1")),
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| raise(Kind::Base, format!("thread pool: {e}")))?,
        ),
        None => None,
    };
    let (tx, rx) = mpsc::channel();
    // (a Receiver is not Sync; the wait borrows it from another thread's view)
    let rx = std::sync::Mutex::new(rx);
    std::thread::Builder::new()
        .name("dicurve".into())
        .spawn(move || {
            let out = match pool {
                Some(p) => p.install(work),
                None => work(),
            };
            let _ = tx.send(out);
        })
        .map_err(|e| raise(Kind::Base, format!("starting a thread: {e}")))?;
    loop {
        match py.detach(|| match rx.lock() {
            Ok(r) => r.recv_timeout(POLL),
            Err(_) => Err(mpsc::RecvTimeoutError::Disconnected),
        }) {
            Ok(out) => return out,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    if let Some(c) = &cancel {
                        c.store(true, std::sync::atomic::Ordering::Relaxed);
                    }
                    return Err(e);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(raise(
                    Kind::Base,
                    "the computation stopped without a result (a panic)".into(),
                ))
            }
        }
    }
}
