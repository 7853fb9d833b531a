//! Fuzz target: arbitrary bytes (as lossy UTF-8) through `dicurve::output::fieldio::parse_field_table`,
//! the reader of the user `field.csv` files `strain` and `profile` take, with the grid step
//! inferred and forced. It must return a table or an error with a message, never panic nor
//! allocate past its grid limits, and a table it returns must be self-consistent.
#![no_main]

use dicurve::output::fieldio::parse_field_table;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    for step in [None, Some(data.len() % 9)] {
        match parse_field_table(&text, step) {
            Ok(t) => {
                let n = t.field.grid.len();
                assert!(n > 0 && t.field.grid.step > 0);
                assert_eq!(t.field.points.len(), n);
                assert_eq!(t.strain.len(), n);
                assert_eq!(t.strain_sigma.len(), n);
                for p in &t.field.points {
                    if p.status == dicurve::field::Status::Ok {
                        assert!(p.warp.u.is_finite() && p.warp.v.is_finite());
                    }
                }
            }
            Err(e) => assert!(!e.to_string().trim().is_empty()),
        }
    }
});
