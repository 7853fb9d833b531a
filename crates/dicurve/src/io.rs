//! File access: reading frames and writing outputs atomically.
//!
//! Stages work on plain data; this module and the CLI are the only places that touch files.
//! Every output is written to a temporary sibling (`.name.tmp-PID`) and renamed into place, so an
//! interrupted run never leaves a half-written file under the final name.

use crate::error::{Error, Result};
use crate::image::{decode, DepthOverride, Frame};
use std::fs::File;
use std::io::Write;
use std::path::Path;

/// Reads and decodes a frame file.
pub fn read_frame(path: &Path, depth: DepthOverride) -> Result<Frame> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    decode(&path.display().to_string(), &bytes, depth)
}

impl Frame {
    /// Reads and decodes the frame file at `path` (TIFF, PNG, PGM/PPM, BMP, JPEG), its bit
    /// depth detected from the codes ([`read_frame`] with [`DepthOverride::Auto`]).
    ///
    /// ```no_run
    /// let frame = dicurve::Frame::open("ref.tif")?;
    /// println!("{} x {} px, {}-bit", frame.image.width(), frame.image.height(), frame.info.bit_depth);
    /// # Ok::<(), dicurve::Error>(())
    /// ```
    pub fn open(path: impl AsRef<Path>) -> Result<Frame> {
        read_frame(path.as_ref(), DepthOverride::Auto)
    }
}

/// Writes `bytes` to `path` atomically (temporary file, flush, rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes through `fill` into a temporary sibling of `path`, then renames it into place. On any
/// error the temporary file is removed and `path` is left as it was.
pub(crate) fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    write_atomic_via(path, |f| f, fill)
}

/// What the temporary file is written through: the file itself, or in tests a wrapper that
/// fails part way (a full disk).
trait Sink: Write {
    fn into_file(self) -> std::io::Result<File>;
}

impl Sink for File {
    fn into_file(self) -> std::io::Result<File> {
        Ok(self)
    }
}

/// [`write_atomic_with`] with the temporary file wrapped by `wrap` before writing.
fn write_atomic_via<S: Sink>(
    path: &Path,
    wrap: impl FnOnce(File) -> S,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| Error::param(format!("{}: not a file path", path.display())))?;
    let tmp = path.with_file_name(format!(
        ".{}.tmp-{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| -> std::io::Result<()> {
        let f = wrap(File::create(&tmp)?);
        let mut w = std::io::BufWriter::new(f);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?.into_file()?;
        f.sync_data()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Creates a directory (and parents), with the path in the error.
pub fn create_dir(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file on a disk that fills up after `left` more bytes: writes go through to the file
    /// until then (so a partial temporary file exists), then fail like `write(2)` with ENOSPC.
    struct FullDisk {
        file: File,
        left: usize,
    }

    impl Write for FullDisk {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.left == 0 {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "No space left on device",
                ));
            }
            let n = self.file.write(&buf[..buf.len().min(self.left)])?;
            self.left -= n;
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            self.file.flush()
        }
    }

    impl Sink for FullDisk {
        fn into_file(self) -> std::io::Result<File> {
            Ok(self.file)
        }
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("dicurve-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_full_disk_leaves_no_half_file_and_names_the_file() {
        let dir = scratch("full");
        // payloads larger and smaller than the BufWriter's buffer fail in `fill` and in the final
        // flush respectively; the disk fills at the start, mid-way and one byte before the end
        for size in [100usize, 20_000] {
            let payload: Vec<u8> = (0..size).map(|k| (k % 251) as u8).collect();
            for left in [0, size / 2, size - 1] {
                let path = dir.join(format!("out-{size}-{left}.bin"));
                let e = write_atomic_via(
                    &path,
                    |file| FullDisk { file, left },
                    |w| w.write_all(&payload),
                )
                .unwrap_err()
                .to_string();
                assert!(
                    e.starts_with(&path.display().to_string()) && e.contains("No space left"),
                    "{size}/{left}: {e}"
                );
                assert!(!path.exists(), "{size}/{left}: a half file was left");
                // an existing file stays as it was
                std::fs::write(&path, b"previous").unwrap();
                assert!(write_atomic_via(
                    &path,
                    |file| FullDisk { file, left },
                    |w| w.write_all(&payload)
                )
                .is_err());
                assert_eq!(std::fs::read(&path).unwrap(), b"previous");
                std::fs::remove_file(&path).unwrap();
            }
        }
        // no temporary file is left behind either
        assert!(names(&dir).is_empty(), "{:?}", names(&dir));
        // with room to spare the same path writes the whole payload
        let path = dir.join("ok.bin");
        let payload = vec![7u8; 20_000];
        write_atomic_via(
            &path,
            |file| FullDisk { file, left: 20_000 },
            |w| w.write_all(&payload),
        )
        .unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), payload);
        assert_eq!(names(&dir), ["ok.bin"]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
