//! 10- and 12-bit camera frames stored as-is in 16-bit words (no metadata): detected from the
//! clump of saturated pixels at their top code, so the saturated share is right and those pixels
//! are left out of the subsets, as they are for the same frames MSB-aligned.

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::field::Status;
use dicurve::image::{decode, encode, DepthOverride, Image, OutputFormat, Storage, StoredFrame};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

/// A speckle pair with bright saturated spots, rendered analytically.
fn pair() -> (Image, Image) {
    SpeckleCase {
        width: 240,
        height: 180,
        supersample: 2,
        speckle: SpeckleParams {
            spots: 0.03,
            spot_peak: 2.0,
            seed: 17,
            ..Default::default()
        },
        deformation: Deformation::translation(0.4, -0.3),
        noise: 0.005,
    }
    .render()
    .unwrap()
}

/// The frame as a `bits`-bit camera writes it into 16-bit words: codes clipped at `2^b − 1`,
/// as-is or shifted to the top of the word.
fn camera_words(img: &Image, bits: u8, msb: bool) -> StoredFrame {
    let top = ((1u32 << bits) - 1) as f32;
    let shift = if msb { 16 - bits } else { 0 };
    StoredFrame {
        width: img.width(),
        height: img.height(),
        words: img
            .data()
            .iter()
            .map(|&v| ((v * top).round().clamp(0.0, top) as u16) << shift)
            .collect(),
        word_bits: 16,
    }
}

#[test]
fn ten_and_twelve_bit_frames_as_is_and_msb_aligned() {
    let (r, d) = pair();
    let opts = CorrelateOptions::default();
    for bits in [10u8, 12] {
        let top = ((1u32 << bits) - 1) as u16;
        let mut excluded = Vec::new();
        for msb in [false, true] {
            let (sr, sd) = (camera_words(&r, bits, msb), camera_words(&d, bits, msb));
            let saturated = sr
                .words
                .iter()
                .filter(|&&w| w >> (if msb { 16 - bits } else { 0 }) == top)
                .count();
            assert!(
                saturated > 500,
                "{bits}-bit: only {saturated} saturated pixels"
            );
            // through a TIFF without any depth metadata
            let read = |s: &StoredFrame| {
                let bytes = encode(s, OutputFormat::Tiff, None).unwrap();
                decode("camera.tif", &bytes, DepthOverride::Auto).unwrap()
            };
            let (fr, fd) = (read(&sr), read(&sd));
            let storage = if msb {
                Storage::MsbAligned
            } else {
                Storage::AsIs
            };
            assert_eq!(
                (fr.info.bit_depth, fr.info.storage),
                (bits, storage),
                "{bits}-bit, msb {msb}: {:?}",
                fr.info.notes
            );
            // the saturated share is exactly the share of pixels at the top code
            let at_one = fr.image.data().iter().filter(|&&v| v >= 1.0).count();
            assert_eq!(at_one, saturated, "{bits}-bit, msb {msb}");
            let c = correlate(&fr.image, &fd.image, &opts, None, None).unwrap();
            // every saturated pixel (and its 1 px ring) is excluded from the subsets
            let share = saturated as f64 / sr.words.len() as f64;
            assert!(
                c.frames.excluded_share >= share,
                "{bits}-bit, msb {msb}: excluded {} < saturated {share}",
                c.frames.excluded_share
            );
            assert!(c.field.points.iter().any(|p| p.status == Status::Ok));
            excluded.push(c.frames.excluded_share);
        }
        // as-is and MSB-aligned frames are the same frames
        assert_eq!(excluded[0], excluded[1], "{bits}-bit");
        // read as 14-bit (what happened before), the saturated pixels were texture
        let s = camera_words(&r, bits, false);
        let bytes = encode(&s, OutputFormat::Tiff, None).unwrap();
        let f = decode("camera.tif", &bytes, DepthOverride::AsIs(14)).unwrap();
        assert!(
            f.image.data().iter().all(|&v| v < 1.0),
            "{bits}-bit read as 14-bit"
        );
    }
}
