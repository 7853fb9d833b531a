//! Scratch folders of the tests: a fresh, empty folder per test (under Cargo's per-target
//! temporary folder, or under the system one where an unprivileged user's permissions must
//! apply), every file below a folder read back by its relative path, and two such readings
//! compared byte for byte.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `dir` emptied: removed with everything in it (if it exists) and created again.
pub fn fresh(dir: PathBuf) -> PathBuf {
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A fresh folder `<CARGO_TARGET_TMPDIR>/<binary>-<name>`.
pub fn scratch(binary: &str, name: &str) -> PathBuf {
    fresh(Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{binary}-{name}")))
}

/// The path `<system temporary folder>/dicurve-<binary>-<process id>-<name>` (not created).
pub fn temp_path(binary: &str, name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("dicurve-{binary}-{}-{name}", std::process::id()))
}

/// A fresh folder at [`temp_path`].
pub fn temp_scratch(binary: &str, name: &str) -> PathBuf {
    fresh(temp_path(binary, name))
}

/// Every file below `root` (hidden temporary files included) by its path relative to `root`.
pub fn files(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().to_string();
                m.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

/// Asserts that `got` holds the same files as `want`, byte for byte; `what` names the case.
#[track_caller]
pub fn assert_same_files(
    got: &BTreeMap<String, Vec<u8>>,
    want: &BTreeMap<String, Vec<u8>>,
    what: &str,
) {
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "{what}: different files"
    );
    for (name, bytes) in want {
        assert!(got[name] == *bytes, "{what}: {name} differs");
    }
}
