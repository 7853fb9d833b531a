//! The one size limit of every decoder: a frame of more than [`max_pixels`] pixels is refused
//! from its header, before any pixel is decoded (a 2 MB PNG can claim 15000 x 15000 px), with
//! an error giving its size, the limit and the flag that raises it. The decoders' own memory
//! limits (the image crate's `Limits`, the TIFF decoder's buffer limit) are set from it, so
//! that a file whose header understates its data is stopped too. The limit is the process's
//! (the command line sets it once, `--max-megapixels`); it defaults to
//! [`DEFAULT_MAX_MEGAPIXELS`], 25 times the 1624 x 1224 camera frame. Correlating a frame
//! takes about 60 bytes per pixel, so the default allows about 3 GB.

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicU64, Ordering};

/// The default limit, in megapixels (10^6 pixels).
pub const DEFAULT_MAX_MEGAPIXELS: f64 = 50.0;

/// The largest limit that can be set, in megapixels (a 2^32-pixel frame's words alone take
/// 8 GB).
pub(crate) const MAX_MEGAPIXELS: f64 = 4294.0;

static MAX_PIXELS: AtomicU64 = AtomicU64::new((DEFAULT_MAX_MEGAPIXELS * 1e6) as u64);

/// The largest frame (pixels) any decoder accepts.
pub(crate) fn max_pixels() -> u64 {
    MAX_PIXELS.load(Ordering::Relaxed)
}

/// Sets the limit ([`max_pixels`]) to `megapixels`, which must be in (0, [`MAX_MEGAPIXELS`]].
pub fn set_max_megapixels(megapixels: f64) -> Result<()> {
    if !(megapixels > 0.0 && megapixels <= MAX_MEGAPIXELS) {
        return Err(Error::param(format!(
            "--max-megapixels {megapixels}: expected a number above 0 and at most \
             {MAX_MEGAPIXELS}"
        )));
    }
    MAX_PIXELS.store(
        (megapixels * 1e6).round().max(1.0) as u64,
        Ordering::Relaxed,
    );
    Ok(())
}

/// The most bytes a decoder may allocate for one frame: 8 bytes (16-bit RGBA) per allowed
/// pixel and 16 MB for headers and tables.
pub(crate) fn max_alloc_bytes() -> u64 {
    max_pixels().saturating_mul(8).saturating_add(16 << 20)
}

/// An error unless a `width x height` frame is within the limit; `name` is the file.
pub fn check_size(name: &str, width: u64, height: u64) -> Result<()> {
    let n = width.saturating_mul(height);
    let max = max_pixels();
    if n > max {
        return Err(Error::TooLarge(format!(
            "{name}: {width} x {height} px ({:.1} megapixels) is over the limit of {} \
             megapixels; raise it with --max-megapixels (memory: about 60 bytes per pixel to \
             correlate)",
            n as f64 / 1e6,
            max as f64 / 1e6
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_over_the_limit_are_refused_naming_both() {
        assert!(check_size("a.png", 1624, 1224).is_ok());
        let e = check_size("a.png", 15000, 15000).unwrap_err().to_string();
        assert!(
            e.starts_with("a.png: 15000 x 15000 px (225.0 megapixels)")
                && e.contains("limit of 50 megapixels")
                && e.contains("--max-megapixels"),
            "{e}"
        );
        assert!(set_max_megapixels(0.0).is_err());
        assert!(set_max_megapixels(f64::NAN).is_err());
        assert!(set_max_megapixels(1e9).is_err());
    }
}
