//! The parts of a `field.json` that two runs of the same work share: everything but the
//! timings (the `timings` object and the solver's CPU seconds, keys ending in `_s`), which
//! `correlate` writes and `process` leaves out.

#![allow(dead_code)]

/// `field.json` (as bytes) without its timings.
pub fn field_json_without_timings(bytes: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(bytes).expect("field.json parses");
    let o = v.as_object_mut().expect("field.json is an object");
    o.remove("timings");
    let solver = o["solver"]
        .as_object_mut()
        .expect("field.json has solver statistics");
    solver.retain(|k, _| !k.ends_with("_s"));
    assert!(
        !solver.is_empty(),
        "field.json: only timings in the solver statistics"
    );
    v
}
