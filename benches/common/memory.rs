//! The memory of the running bench process as Linux reports it in `/proc/self/status`
//! (`VmRSS` resident now, `VmHWM` peak resident), in kB; `None` where the file or the field is
//! missing (another OS).

#![allow(dead_code)]

/// The field `key` (with its colon, e.g. `"VmHWM:"`) of /proc/self/status in kB.
pub fn status_kb(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
