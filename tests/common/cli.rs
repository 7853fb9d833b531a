//! The `dicurve` binary Cargo builds for the integration tests, run as a user would run it.

#![allow(dead_code)]

use std::ffi::OsStr;
use std::process::{Command, Output};

/// A command running the `dicurve` binary (no arguments yet).
pub fn dicurve_command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dicurve"))
}

/// Runs `dicurve` with `args` and waits for its output.
pub fn dicurve(args: &[&OsStr]) -> Output {
    dicurve_command().args(args).output().expect("run dicurve")
}

/// An argument as an `OsStr`, so that paths and words mix in one argument list.
pub fn os<P: AsRef<OsStr> + ?Sized>(p: &P) -> &OsStr {
    p.as_ref()
}

/// Asserts that a run of `dicurve` succeeded, showing its stderr when it did not.
#[track_caller]
pub fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "dicurve failed ({}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}
