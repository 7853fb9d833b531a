//! Fuzz target: arbitrary bytes through `dicurve::image::decode`, the decoder behind
//! `io::read_frame` (TIFF, PNG, PGM/PPM, BMP, JPEG). It must return a frame or an error, never
//! panic, and a frame it returns must be self-consistent.
#![no_main]

use dicurve::image::{decode, DepthOverride};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(frame) = decode("fuzz", data, DepthOverride::Auto) else {
        return;
    };
    let (img, info) = (&frame.image, &frame.info);
    assert_eq!((img.width(), img.height()), (info.width, info.height));
    assert!(img.width() > 0 && img.height() > 0);
    assert_eq!(img.data().len(), img.width() * img.height());
    assert!(img.data().iter().all(|p| (0.0..=1.0).contains(p)));
    // the detected depth, stated explicitly, is accepted and gives the same image
    let depth = match info.storage {
        dicurve::image::Storage::AsIs => DepthOverride::AsIs(info.bit_depth),
        dicurve::image::Storage::MsbAligned => DepthOverride::MsbAligned(info.bit_depth),
    };
    let again = decode("fuzz", data, depth).expect("the detected depth is accepted");
    assert_eq!(again.image, frame.image);
});
