//! One writer per output folder: an exclusive advisory lock ([`std::fs::File::try_lock`]) on
//! the folder's lock file [`LOCK`], held for a whole run ([`OutputLock`]); a second run is
//! refused at once, naming the process that holds it (its id is the lock file's content while
//! it runs; the file is emptied when the run ends, so a finished folder's bytes do not depend
//! on who wrote it). The shards of `process --shard K/N` write disjoint frame folders and may
//! run side by side: each holds [`LOCK`] shared and its own `.dicurve-lock-K-of-N`
//! exclusively ([`OutputLock::take_shard`]), so a shard excludes a whole run and a second run
//! of the same shard, not the other shards. Under the lock, [`remove_stale_temps`] removes the
//! temporaries (`.name.tmp-PID`) of runs that no longer exist.

use crate::error::{Error, Result};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// The lock file of an output folder.
pub(crate) const LOCK: &str = ".dicurve-lock";

/// The held lock of an output folder; released (and the file emptied) on drop.
#[derive(Debug)]
pub struct OutputLock {
    file: File,
    path: PathBuf,
    /// A shard's own lock, beside the shared folder lock in `file`.
    shard: Option<Box<OutputLock>>,
}

/// `DIR is in use by another dicurve run (pid N)`, the id read from the lock file.
fn in_use(dir: &Path, file: &mut File) -> Error {
    // the holder writes its id right after it takes the lock: a run started at the same moment
    // may look before that, so it waits for the id a little (at most 0.2 s)
    let mut s = String::new();
    for _ in 0..40 {
        s.clear();
        let _ = file.seek(std::io::SeekFrom::Start(0));
        let _ = file.read_to_string(&mut s);
        if !s.trim().is_empty() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let pid = s.trim();
    let who = if pid.is_empty() {
        String::new()
    } else {
        format!(" (pid {pid})")
    };
    Error::Output(format!(
        "{} is in use by another dicurve run{who}; wait for it to end or choose another \
         output folder",
        dir.display()
    ))
}

fn open_lock(path: &Path) -> Result<File> {
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| Error::io(path, e))
}

impl OutputLock {
    /// Takes the lock of the folder `dir` (which exists), or fails at once with
    /// `DIR is in use by another dicurve run (pid N)`.
    pub fn take(dir: &Path) -> Result<OutputLock> {
        Self::take_named(dir, LOCK)
    }

    /// The locks of shard `k` of `n` in the folder `dir`: [`LOCK`] shared and
    /// `.dicurve-lock-K-of-N` exclusive.
    pub fn take_shard(dir: &Path, k: usize, n: usize) -> Result<OutputLock> {
        let path = dir.join(LOCK);
        let mut file = open_lock(&path)?;
        match file.try_lock_shared() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(in_use(dir, &mut file)),
            Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        let own = Self::take_named(dir, &format!("{LOCK}-{k}-of-{n}"))?;
        Ok(OutputLock {
            file,
            path,
            shard: Some(Box::new(own)),
        })
    }

    fn take_named(dir: &Path, name: &str) -> Result<OutputLock> {
        let path = dir.join(name);
        let mut file = open_lock(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(in_use(dir, &mut file)),
            Err(TryLockError::Error(e)) => return Err(Error::io(&path, e)),
        }
        let mine = (|| -> std::io::Result<()> {
            file.set_len(0)?;
            file.seek(SeekFrom::Start(0))?;
            file.write_all(format!("{}\n", std::process::id()).as_bytes())?;
            file.flush()
        })();
        mine.map_err(|e| Error::io(&path, e))?;
        Ok(OutputLock {
            file,
            path,
            shard: None,
        })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // the process id goes with the run (a shard's is in its own file); closing the file
        // releases the lock
        if self.shard.is_none() {
            let _ = self.file.set_len(0);
        }
        self.shard = None;
        let _ = self.file.unlock();
    }
}

/// Whether the process `pid` still exists (on Linux: `/proc/PID`; elsewhere it is taken as
/// gone, as the caller holds the folder's lock and no other dicurve run can write there).
fn process_exists(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if cfg!(target_os = "linux") {
        Path::new("/proc").join(pid.to_string()).exists()
    } else {
        false
    }
}

/// The process id of a temporary file's name `.name.tmp-PID`, if it is one.
pub(crate) fn temp_pid(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    let (_, pid) = name.rsplit_once(".tmp-")?;
    pid.parse().ok()
}

/// Removes the temporaries (`.name.tmp-PID`) in `dir` whose process no longer exists; those of
/// live processes are left alone.
pub(crate) fn remove_stale_temps(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if temp_pid(&n).is_some_and(|pid| !process_exists(pid)) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_give_their_process() {
        assert_eq!(temp_pid(".field.csv.tmp-1234"), Some(1234));
        assert_eq!(temp_pid("field.csv.tmp-1234"), None);
        assert_eq!(temp_pid(".field.csv"), None);
        assert_eq!(temp_pid(".a.tmp-x"), None);
    }

    #[test]
    fn a_second_lock_is_refused_naming_the_holder() {
        let d = std::env::temp_dir().join(format!("dicurve-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let held = OutputLock::take(&d).unwrap();
        let e = OutputLock::take(&d).unwrap_err().to_string();
        assert!(
            e.contains("is in use by another dicurve run")
                && e.contains(&format!("(pid {})", std::process::id())),
            "{e}"
        );
        drop(held);
        assert_eq!(std::fs::read(d.join(LOCK)).unwrap(), b"");
        let again = OutputLock::take(&d).unwrap();
        drop(again);
        // shards: side by side, but not beside a whole run nor twice the same
        let s1 = OutputLock::take_shard(&d, 1, 2).unwrap();
        let s2 = OutputLock::take_shard(&d, 2, 2).unwrap();
        assert!(OutputLock::take_shard(&d, 1, 2).is_err());
        assert!(OutputLock::take(&d).is_err());
        drop((s1, s2));
        drop(OutputLock::take(&d).unwrap());
        // temporaries: a live process's stay, a dead one's go
        let live = d.join(format!(".a.tmp-{}", std::process::id()));
        let dead = d.join(".b.tmp-4000000000");
        std::fs::write(&live, b"x").unwrap();
        std::fs::write(&dead, b"x").unwrap();
        remove_stale_temps(&d);
        assert!(live.exists());
        assert!(!dead.exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
