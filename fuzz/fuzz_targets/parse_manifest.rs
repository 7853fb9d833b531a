//! Fuzz target: arbitrary bytes (as lossy UTF-8) through `dicurve::process::capture::parse_manifest`.
//! It must return a manifest or an error with a message, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = dicurve::process::capture::parse_manifest(&text) {
        assert!(!e.to_string().is_empty());
    }
});
