//! The rules of an output folder, checked before a command writes anything ([`claim`]):
//! no output is, or would replace, an input file, and the folder is not a folder of images the
//! command reads; a folder that is not empty must carry the marker [`MARKER`] of an earlier
//! dicurve run (a JSON line with the command and the version) unless `force`; then the folder's
//! lock ([`crate::output::lock`]) is taken for the whole run and temporaries of dead runs are
//! removed. Paths are compared resolved ([`resolve_path`]): links followed, `.` and `..` gone.

use crate::error::{Error, Result};
use crate::output::lock::{remove_stale_temps, temp_pid, OutputLock, LOCK};
use std::path::{Component, Path, PathBuf};

/// The marker file of an output folder.
pub(crate) const MARKER: &str = ".dicurve-output";

/// What a command is about to write and what it reads.
#[derive(Clone, Debug)]
pub struct Claim<'a> {
    /// The command (`process`, `correlate`, ...), written into the marker.
    pub command: &'a str,
    /// The output folder.
    pub out: &'a Path,
    /// Every file the command reads.
    pub inputs: Vec<PathBuf>,
    /// Folders whose images the command lists (a capture and its view folders): the output
    /// folder may not be one of them.
    pub scanned: Vec<PathBuf>,
    /// The names the command writes at the top of the output folder (files or folders).
    pub names: Vec<String>,
    /// Write into a non-empty folder without the marker.
    pub force: bool,
    /// (k, n): shard k of n of `process`, which runs beside the other shards
    /// ([`OutputLock::take_shard`]).
    pub shard: Option<(usize, usize)>,
}

/// `p` absolute and normalised: its longest existing ancestor canonicalised (links resolved),
/// the rest appended with `.` dropped and `..` taken lexically.
pub fn resolve_path(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    };
    let comps: Vec<Component> = abs.components().collect();
    for k in (1..=comps.len()).rev() {
        let head: PathBuf = comps[..k].iter().collect();
        if let Ok(mut base) = head.canonicalize() {
            for c in &comps[k..] {
                match c {
                    Component::CurDir => {}
                    Component::ParentDir => {
                        base.pop();
                    }
                    other => base.push(other.as_os_str()),
                }
            }
            return base;
        }
    }
    abs
}

/// A folder's entries other than the marker, the lock and temporaries (`.name.tmp-PID`): a
/// run that has just taken a new folder holds only its lock and its marker's temporary, and a
/// second run started at the same moment must meet the lock (and be told the folder is in
/// use), not be refused as if the folder were a stranger's.
fn has_entries(dir: &Path) -> Result<bool> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    Ok(rd.flatten().any(|e| {
        let n = e.file_name();
        n != MARKER && n != LOCK && temp_pid(&n.to_string_lossy()).is_none()
    }))
}

/// Checks the rules of the output folder (see the module) without writing anything; [`claim`]
/// checks them again and takes the folder.
pub fn check(c: &Claim) -> Result<()> {
    let out = resolve_path(c.out);
    let shown = c.out.display();
    for s in &c.scanned {
        if resolve_path(s) == out {
            let same = if s.as_path() == c.out {
                String::new()
            } else {
                format!(" ({})", s.display())
            };
            return Err(Error::Output(format!(
                "{shown}: the output folder is a folder of images `{}` reads{same}; choose \
                 another output folder",
                c.command
            )));
        }
    }
    for input in &c.inputs {
        let r = resolve_path(input);
        if r == out {
            return Err(Error::Output(format!(
                "{shown}: the output folder is the input file {}",
                input.display()
            )));
        }
        if let Ok(rest) = r.strip_prefix(&out) {
            let first = rest
                .components()
                .next()
                .map(|x| x.as_os_str().to_string_lossy().to_string())
                .unwrap_or_default();
            if c.names.contains(&first) {
                return Err(Error::Output(format!(
                    "{}: an output of `{}` would replace the input file {}; choose another \
                     output folder",
                    out.join(&first).display(),
                    c.command,
                    input.display()
                )));
            }
        }
    }
    if c.out.exists() {
        if !c.out.is_dir() {
            return Err(Error::Output(format!(
                "{shown}: exists and is not a folder"
            )));
        }
        if !c.force && !c.out.join(MARKER).is_file() && has_entries(c.out)? {
            return Err(Error::Output(format!(
                "{shown}: the folder is not empty and is not a dicurve output folder (it has no \
                 {MARKER}); choose an empty or new folder, or give --force to write into it"
            )));
        }
    }
    Ok(())
}

/// Checks the rules of the output folder ([`check`]), creates it and takes its lock (held until
/// the returned value is dropped), writes the marker when missing and removes the temporaries
/// of dead runs.
pub fn claim(c: &Claim) -> Result<OutputLock> {
    check(c)?;
    crate::io::create_dir(c.out)?;
    let lock = match c.shard {
        Some((k, n)) => OutputLock::take_shard(c.out, k, n)?,
        None => OutputLock::take(c.out)?,
    };
    let marker = c.out.join(MARKER);
    if !marker.is_file() {
        let text = format!(
            "{}\n",
            serde_json::json!({ "command": c.command, "version": env!("CARGO_PKG_VERSION") })
        );
        crate::io::write_atomic(&marker, text.as_bytes())?;
    }
    remove_stale_temps(c.out);
    Ok(lock)
}

/// Checks the output files `outputs` (given by their options, e.g. `("-o", path)`) of a command
/// that writes single files (not a folder): none may be, resolved, one of the `inputs` (exit 2,
/// naming both), and no two may be the same file. Nothing is written.
pub fn check_files(command: &str, outputs: &[(&str, &Path)], inputs: &[PathBuf]) -> Result<()> {
    let resolved: Vec<PathBuf> = outputs.iter().map(|(_, p)| resolve_path(p)).collect();
    for (k, ((option, path), r)) in outputs.iter().zip(&resolved).enumerate() {
        if let Some(input) = inputs.iter().find(|i| resolve_path(i) == *r) {
            return Err(Error::Output(format!(
                "{}: {command} {option} would replace the input file {}; choose another \
                 output file",
                path.display(),
                input.display()
            )));
        }
        if let Some((other, _)) = outputs[..k]
            .iter()
            .zip(&resolved)
            .find(|(_, q)| *q == r)
            .map(|(o, _)| *o)
        {
            return Err(Error::Output(format!(
                "{}: {command} {option} and {other} name the same file",
                path.display()
            )));
        }
    }
    Ok(())
}

/// The command named by the marker of `dir`, when it has one.
pub(crate) fn marker_command(dir: &Path) -> Option<String> {
    let b = std::fs::read(dir.join(MARKER)).ok()?;
    let j: serde_json::Value = serde_json::from_slice(&b).ok()?;
    j["command"].as_str().map(String::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolved_paths_lose_dots_and_follow_what_exists() {
        let d = std::env::temp_dir().join(format!("dicurve-guard-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("a")).unwrap();
        let base = d.canonicalize().unwrap();
        assert_eq!(resolve_path(&d.join("a/./../a")), base.join("a"));
        assert_eq!(resolve_path(&d.join("a/x/../y/z")), base.join("a/y/z"));
        assert_eq!(resolve_path(&d.join("new/./b")), base.join("new/b"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_new_folder_being_taken_is_not_a_strangers() {
        let d = std::env::temp_dir().join(format!("dicurve-guard-new-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        // what a run that has just taken the folder holds: its lock, its marker's temporary
        std::fs::write(d.join(LOCK), b"123\n").unwrap();
        std::fs::write(d.join(format!(".{MARKER}.tmp-123")), b"{").unwrap();
        assert!(!has_entries(&d).unwrap());
        std::fs::write(d.join("notes.txt"), b"mine").unwrap();
        assert!(has_entries(&d).unwrap());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_file_output_may_not_be_an_input() {
        let d = std::env::temp_dir().join(format!("dicurve-guard-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let input = d.join("side.png");
        std::fs::write(&input, b"x").unwrap();
        let inputs = vec![input.clone()];
        let e = check_files("curvature", &[("-o", &d.join("./side.png"))], &inputs)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("would replace the input file") && e.contains(&input.display().to_string()),
            "{e}"
        );
        let a = d.join("a.csv");
        let e = check_files("curvature", &[("-o", &a), ("--segments", &a)], &inputs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("name the same file"), "{e}");
        assert!(check_files("curvature", &[("-o", &a)], &inputs).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }
}
