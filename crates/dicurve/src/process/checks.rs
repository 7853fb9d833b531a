//! What a frame's `done.json` records about each output besides its name, and the check on a
//! rerun: the size and a fast content hash ([`content_hash`]) of every file the frame wrote,
//! except `timings.json` (wall-clock times, never read back for a result). A frame whose files
//! do not match (missing, 0-byte, truncated, changed) is not up to date and is recomputed, with
//! the first mismatch as its note.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// One output file as it was written.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutputCheck {
    /// The file's name in the frame's folder.
    pub name: String,
    /// Its size (bytes).
    pub size: u64,
    /// [`content_hash`] of its bytes.
    pub hash: String,
}

/// A 64-bit hash of `bytes` (16 hex digits): FNV-1a over 8-byte little-endian words (the tail
/// zero-padded) with the length mixed in last, about eight times as fast as byte-wise FNV-1a.
/// Not cryptographic: it finds truncation and corruption, not tampering.
pub(crate) fn content_hash(bytes: &[u8]) -> String {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut chunks = bytes.chunks_exact(8);
    for c in &mut chunks {
        let mut w = [0u8; 8];
        w.copy_from_slice(c);
        h = (h ^ u64::from_le_bytes(w)).wrapping_mul(PRIME);
        h ^= h >> 29;
    }
    let rest = chunks.remainder();
    if !rest.is_empty() {
        let mut w = [0u8; 8];
        w[..rest.len()].copy_from_slice(rest);
        h = (h ^ u64::from_le_bytes(w)).wrapping_mul(PRIME);
        h ^= h >> 29;
    }
    h = (h ^ bytes.len() as u64).wrapping_mul(PRIME);
    h ^= h >> 32;
    format!("{h:016x}")
}

/// Whether an output is checked (every one but `timings.json`).
fn checked(name: &str) -> bool {
    name != "timings.json"
}

/// The checks of the outputs `names` of the folder `dir`, read back from the disk; `None` when
/// one cannot be read.
pub(super) fn record_checks(dir: &Path, names: &[String]) -> Option<Vec<OutputCheck>> {
    names
        .iter()
        .filter(|n| checked(n))
        .map(|n| {
            let b = std::fs::read(dir.join(n)).ok()?;
            Some(OutputCheck {
                name: n.clone(),
                size: b.len() as u64,
                hash: content_hash(&b),
            })
        })
        .collect()
}

/// The first output of `dir` that does not match its check, in words; `None` when all match.
/// `names` are the outputs the record lists: each must be present, each checked one must have
/// a check.
pub(super) fn mismatch(dir: &Path, names: &[String], checks: &[OutputCheck]) -> Option<String> {
    for n in names {
        let p = dir.join(n);
        let Ok(meta) = std::fs::metadata(&p) else {
            return Some(format!("{n} is missing"));
        };
        if !meta.is_file() {
            return Some(format!("{n} is not a file"));
        }
        if !checked(n) {
            continue;
        }
        let Some(c) = checks.iter().find(|c| c.name == *n) else {
            return Some(format!("{n} has no recorded size and hash"));
        };
        if meta.len() != c.size {
            return Some(format!(
                "{n} is {} bytes, {} were written",
                meta.len(),
                c.size
            ));
        }
        match std::fs::read(&p) {
            Ok(b) if content_hash(&b) == c.hash => {}
            Ok(_) => return Some(format!("{n} changed since it was written")),
            Err(e) => return Some(format!("{n}: {e}")),
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_sees_every_byte_and_the_length() {
        let a: Vec<u8> = (0..1000u32).map(|k| (k * 7 % 251) as u8).collect();
        let h = content_hash(&a);
        for k in [0, 7, 8, 500, 999] {
            let mut b = a.clone();
            b[k] ^= 1;
            assert_ne!(content_hash(&b), h, "byte {k}");
        }
        assert_ne!(content_hash(&a[..999]), h);
        // zero padding of the tail does not make a shorter file look the same
        assert_ne!(content_hash(&[1, 0]), content_hash(&[1]));
        assert_ne!(content_hash(b""), content_hash(&[0]));
        assert_eq!(content_hash(&a), h);
    }
}
