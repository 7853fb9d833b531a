//! Integration tests of the foundation: exact synthetic rendering, exact decoding of 8/14/16-bit
//! frames in both 14-bit storages, saturation, bad files (library and CLI) and `dicurve synth`.
//!
//! The bad-file fixtures in `fixtures/` are written by [`regenerate_fixtures`]
//! (`cargo test --release --test foundation -- --ignored regenerate_fixtures`) and committed.

mod common;

use common::cli::dicurve as run_cli;
use common::scratch::scratch;
use common::threads::in_pool;
use dicurve::image::{
    codes, decode, encode, quantise, Container, DepthOverride, DepthSource, Frame, Image,
    OutputFormat, Storage, StoredFrame,
};
use dicurve::synth::{render, Deformation, SpeckleCase};
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// helpers

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

fn max_abs_diff(a: &Image, b: &Image) -> f64 {
    assert_eq!((a.width(), a.height()), (b.width(), b.height()));
    a.data()
        .iter()
        .zip(b.data())
        .map(|(&p, &q)| (f64::from(p) - f64::from(q)).abs())
        .fold(0.0, f64::max)
}

/// The undeformed speckle reference image of the default case.
fn speckle_image(width: usize, height: usize) -> Image {
    let case = SpeckleCase::new(width, height, Deformation::translation(0.0, 0.0));
    case.render().unwrap().0
}

/// Asserts two pixel slices are bit-identical, reporting the first difference (not all pixels).
#[track_caller]
fn assert_same(got: &[f32], want: &[f32], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: pixel count");
    if let Some(k) = (0..got.len()).find(|&k| got[k].to_bits() != want[k].to_bits()) {
        let n = (0..got.len()).filter(|&k| got[k] != want[k]).count();
        panic!(
            "{what}: {n} pixels differ, first at index {k}: {} vs {}",
            got[k], want[k]
        );
    }
}

fn dec(name: &str, bytes: &[u8]) -> Frame {
    decode(name, bytes, DepthOverride::Auto).unwrap_or_else(|e| panic!("{name} should decode: {e}"))
}

/// The storage words of a 16-bit grey TIFF or PNG as written, read with the `image` crate
/// (independently of dicurve's decoder).
fn raw_words16(bytes: &[u8]) -> Vec<u16> {
    match image::load_from_memory(bytes).unwrap() {
        image::DynamicImage::ImageLuma16(b) => b.into_raw(),
        other => panic!("expected 16-bit grey, got {:?}", other.color()),
    }
}

/// The storage words of a binary 16-bit PGM written by `encode` (header `P5\nW H\nMAX\n`).
fn raw_words_pgm16(bytes: &[u8]) -> Vec<u16> {
    let mut newlines = 0;
    let start = bytes
        .iter()
        .position(|&b| {
            newlines += usize::from(b == b'\n');
            newlines == 3
        })
        .unwrap()
        + 1;
    bytes[start..]
        .chunks_exact(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect()
}

fn stored(words: Vec<u16>, like: &StoredFrame) -> StoredFrame {
    StoredFrame {
        width: like.width,
        height: like.height,
        words,
        word_bits: like.word_bits,
    }
}

// ---------------------------------------------------------------------------------------------
// synthetic rendering

#[test]
fn translation_render_equals_render_of_translated_pattern() {
    let (w, h) = (128, 96);
    let zero = Deformation::translation(0.0, 0.0);
    for (u, v) in [(0.37, -1.21), (-2.6, 0.05)] {
        let shift = Deformation::translation(u, v);
        let pattern = SpeckleCase::new(w, h, shift.clone()).pattern().unwrap();
        let deformed = render(&pattern, &shift, w, h, 4).unwrap();
        let moved = render(&pattern.translated(u, v).unwrap(), &zero, w, h, 4).unwrap();
        let d = max_abs_diff(&deformed, &moved);
        eprintln!("translation ({u}, {v}): max difference {d:e}");
        assert!(
            d < 1e-6,
            "shift ({u}, {v}): max difference {d:e} of full scale"
        );
        // The comparison is not vacuous: the shift changes the image by far more than 1e-6.
        let reference = render(&pattern, &zero, w, h, 4).unwrap();
        assert!(max_abs_diff(&deformed, &reference) > 0.05);
    }
}

#[test]
fn integer_translation_moves_pixels_exactly() {
    let (w, h) = (128, 96);
    let (du, dv) = (3usize, 2usize);
    let shift = Deformation::translation(du as f64, -(dv as f64));
    let pattern = SpeckleCase::new(w, h, shift.clone()).pattern().unwrap();
    let reference = render(&pattern, &Deformation::translation(0.0, 0.0), w, h, 4).unwrap();
    let deformed = render(&pattern, &shift, w, h, 4).unwrap();
    // deformed(x, y) shows the reference point (x − 3, y + 2)
    let mut worst: f64 = 0.0;
    for y in 0..h - dv {
        for x in du..w {
            let a = deformed.get(x, y).unwrap();
            let b = reference.get(x - du, y + dv).unwrap();
            worst = worst.max((f64::from(a) - f64::from(b)).abs());
        }
    }
    eprintln!("integer translation: max difference {worst:e}");
    assert!(worst < 1e-6, "max difference {worst:e}");
}

/// Independent evaluation of a deformed affine speckle image: every blob is moved and sheared
/// into the deformed image (centre `c + t + F(b − c)`, covariance `σ² F Fᵀ`) and the sum of the
/// transformed Gaussians is evaluated directly at each sample, brute force over all blobs.
fn affine_by_transformed_blobs(
    case: &SpeckleCase,
    f: [[f64; 2]; 2],
    t: [f64; 2],
    c: [f64; 2],
) -> Vec<f64> {
    let pattern = case.pattern().unwrap();
    let (lo, hi) = (case.speckle.low, case.speckle.high);
    // per blob: deformed centre, inverse covariance (symmetric: m00, m01, m11), amplitude
    let blobs: Vec<([f64; 2], [f64; 3], f64)> = pattern
        .blobs()
        .iter()
        .map(|b| {
            let (dx, dy) = (b.x - c[0], b.y - c[1]);
            let centre = [
                c[0] + t[0] + f[0][0] * dx + f[0][1] * dy,
                c[1] + t[1] + f[1][0] * dx + f[1][1] * dy,
            ];
            let s2 = b.sigma * b.sigma;
            // M = σ² F Fᵀ
            let m00 = s2 * (f[0][0] * f[0][0] + f[0][1] * f[0][1]);
            let m01 = s2 * (f[0][0] * f[1][0] + f[0][1] * f[1][1]);
            let m11 = s2 * (f[1][0] * f[1][0] + f[1][1] * f[1][1]);
            let det = m00 * m11 - m01 * m01;
            (centre, [m11 / det, -m01 / det, m00 / det], b.amplitude)
        })
        .collect();
    let n = case.supersample;
    let mut out = Vec::with_capacity(case.width * case.height);
    for j in 0..case.height {
        for i in 0..case.width {
            let mut acc = 0.0;
            for q in 0..n {
                for p in 0..n {
                    let x = i as f64 - 0.5 + (p as f64 + 0.5) / n as f64;
                    let y = j as f64 - 0.5 + (q as f64 + 0.5) / n as f64;
                    let mut s = 0.0;
                    for (bc, mi, a) in &blobs {
                        let (ex, ey) = (x - bc[0], y - bc[1]);
                        // (x − b')ᵀ M⁻¹ (x − b') = |X − b|² / σ² (reference-space distance)
                        let quad = mi[0] * ex * ex + 2.0 * mi[1] * ex * ey + mi[2] * ey * ey;
                        if quad < 32.0 {
                            s += a * (-0.5 * quad).exp();
                        }
                    }
                    acc += lo + (hi - lo) * (1.0 - (-s).exp());
                }
            }
            out.push(acc / (n * n) as f64);
        }
    }
    out
}

#[test]
fn affine_render_equals_sum_of_transformed_blobs() {
    let (w, h) = (48, 40);
    let c = [23.5, 19.5];
    let t = [0.83, -1.37];
    let (s, co) = 5f64.to_radians().sin_cos();
    // F = R · U: 2 % stretch in x, −1 % in y, a shear, then a 5° rotation
    let u = [[1.02, 0.015], [0.0, 0.99]];
    let r = [[co, -s], [s, co]];
    let rot_stretch = [
        [
            r[0][0] * u[0][0] + r[0][1] * u[1][0],
            r[0][0] * u[0][1] + r[0][1] * u[1][1],
        ],
        [
            r[1][0] * u[0][0] + r[1][1] * u[1][0],
            r[1][0] * u[0][1] + r[1][1] * u[1][1],
        ],
    ];
    // and a separable one (pure stretch, exercises the renderer's per-row/column inverse)
    let stretch = [[1.02, 0.0], [0.0, 0.985]];
    for f in [rot_stretch, stretch] {
        let a = [[f[0][0] - 1.0, f[0][1]], [f[1][0], f[1][1] - 1.0]];
        let field = Deformation::affine(t, a, c);
        let case = SpeckleCase::new(w, h, field.clone());
        let pattern = case.pattern().unwrap();
        let img = render(&pattern, &field, w, h, case.supersample).unwrap();
        let expected = affine_by_transformed_blobs(&case, f, t, c);
        let worst = img
            .data()
            .iter()
            .zip(&expected)
            .map(|(&p, &e)| (f64::from(p) - e).abs())
            .fold(0.0, f64::max);
        eprintln!("affine F = {f:?}: max difference {worst:e}");
        assert!(worst < 1e-6, "F = {f:?}: max difference {worst:e}");
        // The evaluation is sensitive: the transposed deformation gradient gives another image.
        let ft = [[f[0][0], f[1][0]], [f[0][1], f[1][1]]];
        if ft != f {
            let wrong = affine_by_transformed_blobs(&case, ft, t, c);
            let off = img
                .data()
                .iter()
                .zip(&wrong)
                .map(|(&p, &e)| (f64::from(p) - e).abs())
                .fold(0.0, f64::max);
            eprintln!("  with Fᵀ instead of F: max difference {off:e}");
            assert!(off > 1e-3, "transposed F agrees too well ({off:e})");
        }
    }
}

#[test]
fn render_does_not_depend_on_the_thread_count() {
    let (w, h) = (96, 64);
    let field = Deformation::rotation(3.0, [0.4, -0.3], [47.5, 31.5]);
    let case = SpeckleCase::new(w, h, field.clone());
    let pattern = case.pattern().unwrap();
    let with = |threads: usize| in_pool(threads, || render(&pattern, &field, w, h, 4).unwrap());
    let one = with(1);
    let two = with(2);
    assert_same(one.data(), two.data(), "1 vs 2 threads");
}

// ---------------------------------------------------------------------------------------------
// decoding: 14-bit in both storages, 8/16-bit, colour, saturation

#[test]
fn fourteen_bit_round_trip_is_exact_in_both_storages() {
    let img = speckle_image(128, 96);
    let as_is = quantise(&img, 14, false).unwrap();
    let msb = quantise(&img, 14, true).unwrap();
    assert_eq!(as_is.word_bits, 16);
    assert!(as_is.words.iter().all(|&w| w <= 16383));
    assert!(as_is.words.iter().any(|&w| w % 4 != 0));
    assert!(as_is
        .words
        .iter()
        .zip(&msb.words)
        .all(|(&a, &m)| m == a << 2));
    assert!(*msb.words.iter().max().unwrap() > 16383);

    // the image every variant must load to, bit for bit
    let expected: Vec<f32> = as_is.words.iter().map(|&c| c as f32 / 16383.0).collect();

    use OutputFormat::{Pgm, Png, Tiff};
    // (format, storage, metadata written, expected depth source)
    let cases = [
        (Tiff, Storage::AsIs, Some(16383), DepthSource::Metadata),
        (Tiff, Storage::AsIs, None, DepthSource::Values),
        (
            Tiff,
            Storage::MsbAligned,
            Some(16383),
            DepthSource::Metadata,
        ),
        (Tiff, Storage::MsbAligned, None, DepthSource::Values),
        (Png, Storage::AsIs, None, DepthSource::Values),
        (Png, Storage::MsbAligned, None, DepthSource::Values),
        (Pgm, Storage::AsIs, Some(16383), DepthSource::Metadata),
        (Pgm, Storage::AsIs, None, DepthSource::Values),
        (Pgm, Storage::MsbAligned, None, DepthSource::Values),
    ];
    for (format, storage, max_sample, source) in cases {
        let what = format!("{format:?} {storage:?} max_sample {max_sample:?}");
        let written = if storage == Storage::AsIs {
            &as_is
        } else {
            &msb
        };
        let bytes = encode(written, format, max_sample).unwrap();
        let frame = dec(&what, &bytes);
        let i = &frame.info;
        assert_eq!(i.bit_depth, 14, "{what}");
        assert_eq!(i.storage, storage, "{what}");
        assert_eq!(i.depth_source, source, "{what}");
        assert_eq!((i.word_bits, i.max_code), (16, 16383), "{what}");
        assert_eq!((i.width, i.height), (128, 96), "{what}");
        assert!(!i.colour_converted, "{what}");
        // the words in the file are the ones written, and their codes are the 14-bit codes
        let words = match format {
            Pgm => raw_words_pgm16(&bytes),
            _ => raw_words16(&bytes),
        };
        assert_eq!(words, written.words, "{what}: words in the file");
        assert_eq!(
            codes(&stored(words, written), i),
            as_is.words,
            "{what}: codes"
        );
        // both storages load to the same f32 image, bit for bit
        assert_same(frame.image.data(), &expected, &format!("{what}: image"));
        assert_eq!(quantise(&frame.image, 14, false).unwrap(), as_is, "{what}");
    }
}

#[test]
fn msb_aligned_and_as_is_tiff_files_load_identically() {
    // the headline guarantee, stated directly: same data, two storages, one image
    let img = speckle_image(128, 96);
    for max_sample in [Some(16383), None] {
        let a = encode(
            &quantise(&img, 14, false).unwrap(),
            OutputFormat::Tiff,
            max_sample,
        );
        let m = encode(
            &quantise(&img, 14, true).unwrap(),
            OutputFormat::Tiff,
            max_sample,
        );
        let a = dec("as-is.tif", &a.unwrap());
        let m = dec("msb.tif", &m.unwrap());
        assert_eq!(a.info.storage, Storage::AsIs);
        assert_eq!(m.info.storage, Storage::MsbAligned);
        assert_same(a.image.data(), m.image.data(), "as-is vs MSB-aligned");
        assert!(a.image == m.image);
    }
}

#[test]
fn tiff_metadata_that_contradicts_the_values_is_overruled_with_a_note() {
    // MaxSampleValue says 12-bit, but the 14-bit as-is values exceed 4095 and are not aligned
    let img = speckle_image(64, 48);
    let st = quantise(&img, 14, false).unwrap();
    let f = dec(
        "liar.tif",
        &encode(&st, OutputFormat::Tiff, Some(4095)).unwrap(),
    );
    assert_eq!(
        (f.info.bit_depth, f.info.storage, f.info.depth_source),
        (14, Storage::AsIs, DepthSource::Values)
    );
    assert!(
        f.info
            .notes
            .iter()
            .any(|n| n.contains("metadata claims 12-bit")),
        "{:?}",
        f.info.notes
    );
    assert_eq!(quantise(&f.image, 14, false).unwrap(), st);
}

#[test]
fn depth_override_reinterprets_the_words() {
    let img = speckle_image(64, 48);
    let msb = quantise(&img, 14, true).unwrap();
    let bytes = encode(&msb, OutputFormat::Tiff, None).unwrap();
    // told "16-bit": the words are taken as 16-bit codes
    let f16 = decode("x.tif", &bytes, "16".parse().unwrap()).unwrap();
    assert_eq!(
        (f16.info.bit_depth, f16.info.depth_source),
        (16, DepthSource::User)
    );
    for (p, &w) in f16.image.data().iter().zip(&msb.words) {
        assert_eq!(*p, w as f32 / 65535.0);
    }
    // told "14msb": same as detection
    let f14 = decode("x.tif", &bytes, "14msb".parse().unwrap()).unwrap();
    assert_eq!(f14.info.storage, Storage::MsbAligned);
    assert_eq!(f14.image, dec("x.tif", &bytes).image);
    // told "14" (as-is) while words exceed 16383: an error, not a silent wrong image
    let e = decode("x.tif", &bytes, "14".parse().unwrap()).unwrap_err();
    assert!(e.to_string().contains("bit depth 14"), "{e}");
}

#[test]
fn eight_and_sixteen_bit_grey_load_exactly() {
    let img = speckle_image(128, 96);
    for format in [OutputFormat::Tiff, OutputFormat::Png, OutputFormat::Pgm] {
        let st8 = quantise(&img, 8, false).unwrap();
        assert_eq!(st8.word_bits, 8);
        let f = dec("8-bit", &encode(&st8, format, None).unwrap());
        assert_eq!(
            (f.info.bit_depth, f.info.word_bits, f.info.max_code),
            (8, 8, 255),
            "{format:?}"
        );
        assert_eq!(f.info.depth_source, DepthSource::WordSize, "{format:?}");
        let want: Vec<f32> = st8.words.iter().map(|&c| f32::from(c) / 255.0).collect();
        assert_same(f.image.data(), &want, &format!("{format:?} 8-bit"));

        let st16 = quantise(&img, 16, false).unwrap();
        assert!(*st16.words.iter().max().unwrap() > 16383);
        let f = dec("16-bit", &encode(&st16, format, None).unwrap());
        assert_eq!(
            (f.info.bit_depth, f.info.word_bits, f.info.max_code),
            (16, 16, 65535),
            "{format:?}"
        );
        assert_eq!(f.info.storage, Storage::AsIs);
        let want: Vec<f32> = st16.words.iter().map(|&c| c as f32 / 65535.0).collect();
        assert_same(f.image.data(), &want, &format!("{format:?} 16-bit"));
    }
}

/// Rec. 709 luma rounded to the nearest code, as documented in `dicurve::image`.
fn luma709(p: [u16; 3]) -> u16 {
    (0.2126 * f64::from(p[0]) + 0.7152 * f64::from(p[1]) + 0.0722 * f64::from(p[2])).round() as u16
}

#[test]
fn colour_files_load_as_grey_with_a_note() {
    use image::ImageEncoder;
    let (w, h) = (16u32, 8u32);
    // a grey ramp in the top half, saturated colours and mixtures in the bottom half
    let px = |x: u32, y: u32| -> [u8; 3] {
        if y < 4 {
            let v = (x * 16 + y * 3) as u8;
            [v, v, v]
        } else {
            [(x * 15) as u8, (255 - x * 13) as u8, (y * 40 + x) as u8]
        }
    };
    let rgb: Vec<u8> = (0..h)
        .flat_map(|y| (0..w).flat_map(move |x| px(x, y)))
        .collect();
    let want8: Vec<f32> = rgb
        .chunks_exact(3)
        .map(|p| f32::from(luma709([p[0].into(), p[1].into(), p[2].into()])) / 255.0)
        .collect();

    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    let mut tif = std::io::Cursor::new(Vec::new());
    image::codecs::tiff::TiffEncoder::new(&mut tif)
        .write_image(&rgb, w, h, image::ExtendedColorType::Rgb8)
        .unwrap();
    let mut ppm = format!("P6\n{w} {h}\n255\n").into_bytes();
    ppm.extend_from_slice(&rgb);
    // 16-bit colour TIFF: each channel ×257 (so the luma is the 8-bit luma ×257, ± rounding)
    let rgb16: Vec<u16> = rgb.iter().map(|&c| u16::from(c) * 257).collect();
    let mut tif16 = std::io::Cursor::new(Vec::new());
    tiff::encoder::TiffEncoder::new(&mut tif16)
        .unwrap()
        .write_image::<tiff::encoder::colortype::RGB16>(w, h, &rgb16)
        .unwrap();

    let files: [(&str, Vec<u8>, Container); 3] = [
        ("rgb.png", png, Container::Png),
        ("rgb.tif", tif.into_inner(), Container::Tiff),
        ("rgb.ppm", ppm, Container::Pnm),
    ];
    for (name, bytes, container) in files {
        let f = dec(name, &bytes);
        assert_eq!(f.info.container, container, "{name}");
        assert!(f.info.colour_converted, "{name}");
        assert!(
            f.info.notes.iter().any(|n| n.contains("colour")),
            "{name}: {:?}",
            f.info.notes
        );
        assert_eq!(f.info.bit_depth, 8, "{name}");
        assert_same(f.image.data(), &want8, name);
        // grey pixels are unchanged by the conversion
        assert_eq!(
            f.image.get(5, 2),
            Some(f32::from(5 * 16 + 2 * 3_u8) / 255.0)
        );
    }
    let f = dec("rgb16.tif", &tif16.into_inner());
    assert!(f.info.colour_converted);
    assert_eq!((f.info.word_bits, f.info.bit_depth), (16, 16));
    let want16: Vec<f32> = rgb16
        .chunks_exact(3)
        .map(|p| f32::from(luma709([p[0], p[1], p[2]])) / 65535.0)
        .collect();
    assert_same(f.image.data(), &want16, "rgb16.tif");
    // grey input stays grey and is not flagged
    let grey = dec(
        "grey.png",
        &encode(
            &quantise(&speckle_image(16, 8), 8, false).unwrap(),
            OutputFormat::Png,
            None,
        )
        .unwrap(),
    );
    assert!(!grey.info.colour_converted);
    assert!(grey.info.notes.iter().all(|n| !n.contains("colour")));
}

#[test]
fn top_code_normalises_to_one_and_is_counted_as_saturated() {
    let (w, h) = (64, 48);
    let mut img = speckle_image(w, h);
    // a 10 x 4 block at full scale and a row of over-range values (clipped to the top code)
    let mut hot = Vec::new();
    for y in 10..14 {
        for x in 20..30 {
            hot.push((x, y, 1.0f32));
        }
    }
    for x in 0..8 {
        hot.push((x, 40, 1.3));
    }
    for &(x, y, v) in &hot {
        img.data_mut()[y * w + x] = v;
    }
    let n_hot = hot.len();
    for (bits, msb, format) in [
        (14, false, OutputFormat::Tiff),
        (14, true, OutputFormat::Tiff),
        (14, true, OutputFormat::Png),
        (8, false, OutputFormat::Png),
        (16, false, OutputFormat::Tiff),
        (14, false, OutputFormat::Pgm),
    ] {
        let what = format!("{bits}-bit msb={msb} {format:?}");
        // one code below the top: must not count
        let top = f64::from((1u32 << bits) - 1);
        let mut img = img.clone();
        img.data_mut()[5] = ((top - 1.0) / top) as f32;
        let st = quantise(&img, bits, msb).unwrap();
        let max_sample = (bits == 14 && !msb).then_some(16383);
        let f = dec(&what, &encode(&st, format, max_sample).unwrap());
        assert_eq!(f.info.bit_depth, bits, "{what}");
        for &(x, y, _) in &hot {
            assert_eq!(f.image.get(x, y), Some(1.0), "{what} at ({x}, {y})");
        }
        let at_one = f.image.data().iter().filter(|&&p| p == 1.0).count();
        assert_eq!(at_one, n_hot, "{what}: only the hot pixels are at 1.0");
        assert!(f.image.data().iter().all(|&p| p <= 1.0), "{what}");
        assert!(f.image.data()[5] < 1.0, "{what}");
        let stats = dicurve::image::inspect::frame_stats(&f.image, 15);
        assert_eq!(
            stats.saturated_fraction,
            n_hot as f64 / (w * h) as f64,
            "{what}"
        );
        assert_eq!(stats.max, 1.0);
    }
}

// ---------------------------------------------------------------------------------------------
// bad files

/// A minimal baseline 16-bit grey TIFF with its IFD *before* the pixel data (offset 8), so that
/// cutting the file cuts the pixels, not the header.
fn tiff_ifd_first(width: u16, height: u16, words: &[u16]) -> Vec<u8> {
    let n_entries: u16 = 8;
    let data_offset = 8 + 2 + 12 * u32::from(n_entries) + 4;
    let byte_count = u32::from(width) * u32::from(height) * 2;
    let mut out = b"II*\0".to_vec();
    out.extend_from_slice(&8u32.to_le_bytes());
    out.extend_from_slice(&n_entries.to_le_bytes());
    let mut entry = |tag: u16, typ: u16, value: u32| {
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&typ.to_le_bytes());
        out.extend_from_slice(&1u32.to_le_bytes());
        if typ == 3 {
            out.extend_from_slice(&(value as u16).to_le_bytes());
            out.extend_from_slice(&[0, 0]);
        } else {
            out.extend_from_slice(&value.to_le_bytes());
        }
    };
    const SHORT: u16 = 3;
    const LONG: u16 = 4;
    entry(256, SHORT, u32::from(width)); // ImageWidth
    entry(257, SHORT, u32::from(height)); // ImageLength
    entry(258, SHORT, 16); // BitsPerSample
    entry(259, SHORT, 1); // Compression: none
    entry(262, SHORT, 1); // PhotometricInterpretation: BlackIsZero
    entry(273, LONG, data_offset); // StripOffsets
    entry(278, SHORT, u32::from(height)); // RowsPerStrip
    entry(279, LONG, byte_count); // StripByteCounts
    out.extend_from_slice(&0u32.to_le_bytes()); // no next IFD
    assert_eq!(out.len() as u32, data_offset);
    out.extend(words.iter().flat_map(|w| w.to_le_bytes()));
    out
}

/// The bad files, their names in `fixtures/` and their bytes.
fn bad_fixture_bytes() -> Vec<(&'static str, Vec<u8>)> {
    let img = speckle_image(64, 48);
    let st14 = quantise(&img, 14, false).unwrap();
    let tif = encode(&st14, OutputFormat::Tiff, Some(16383)).unwrap();
    let png = encode(&st14, OutputFormat::Png, None).unwrap();
    let pgm = encode(&st14, OutputFormat::Pgm, Some(16383)).unwrap();
    let body_cut = tiff_ifd_first(64, 48, &st14.words);
    let mut float = std::io::Cursor::new(Vec::new());
    let fdata: Vec<f32> = img.data().to_vec();
    tiff::encoder::TiffEncoder::new(&mut float)
        .unwrap()
        .write_image::<tiff::encoder::colortype::Gray32Float>(64, 48, &fdata)
        .unwrap();
    let mut pam =
        b"P7\nWIDTH 4\nHEIGHT 2\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n".to_vec();
    pam.extend_from_slice(&[0, 40, 80, 120, 160, 200, 240, 255]);
    let mut pbm = b"P4\n8 2\n".to_vec();
    pbm.extend_from_slice(&[0b1010_1010, 0b0101_0101]);
    vec![
        ("empty.tif", Vec::new()),
        ("truncated.tif", tif[..tif.len() / 2].to_vec()),
        (
            "truncated_body.tif",
            body_cut[..body_cut.len() / 2].to_vec(),
        ),
        ("header_only.tif", tif[..8].to_vec()),
        ("truncated.png", png[..png.len() / 2].to_vec()),
        (
            "not_an_image.tif",
            b"This is a text file with a .tif name, not an image.\n".to_vec(),
        ),
        ("float32.tif", float.into_inner()),
        ("grey.pam", pam),
        ("bitmap.pbm", pbm),
        ("truncated.pgm", pgm[..pgm.len() / 2].to_vec()),
    ]
}

/// Each fixture and words its error message must contain.
const BAD_FIXTURES: [(&str, &[&str]); 10] = [
    ("empty.tif", &["empty"]),
    ("truncated.tif", &["truncated"]),
    ("truncated_body.tif", &["truncated"]),
    ("header_only.tif", &["truncated"]),
    ("truncated.png", &["truncated"]),
    ("not_an_image.tif", &["unrecognised"]),
    ("float32.tif", &["unsupported", "floating-point"]),
    ("grey.pam", &["unsupported", "P7"]),
    ("bitmap.pbm", &["unsupported", "P4"]),
    ("truncated.pgm", &["truncated"]),
];

/// Writes the bad-file fixtures. Run once and commit the files:
/// `cargo test --release --test foundation -- --ignored regenerate_fixtures`.
#[test]
#[ignore]
fn regenerate_fixtures() {
    let dir = fixtures();
    std::fs::create_dir_all(&dir).unwrap();
    for (name, bytes) in bad_fixture_bytes() {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
}

#[test]
fn fixture_generator_and_expectations_agree() {
    let names: Vec<&str> = bad_fixture_bytes().iter().map(|(n, _)| *n).collect();
    let expected: Vec<&str> = BAD_FIXTURES.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, expected);
    // the in-memory versions fail the same way as the committed files
    for (name, bytes) in bad_fixture_bytes() {
        assert!(decode(name, &bytes, DepthOverride::Auto).is_err(), "{name}");
    }
}

#[test]
fn bad_files_give_errors_naming_the_file_and_the_problem() {
    for (name, words) in BAD_FIXTURES {
        let path = fixtures().join(name);
        assert!(path.is_file(), "missing fixture {}", path.display());
        let err = match dicurve::io::read_frame(&path, DepthOverride::Auto) {
            Ok(f) => panic!("{name} decoded to {:?}", f.info),
            Err(e) => e.to_string(),
        };
        assert!(
            err.contains(&path.display().to_string()),
            "{name}: message does not name the file: {err}"
        );
        for w in words {
            assert!(err.contains(w), "{name}: message lacks '{w}': {err}");
        }
    }
    // a missing file is an I/O error naming the path
    let missing = fixtures().join("does_not_exist.tif");
    let err = dicurve::io::read_frame(&missing, DepthOverride::Auto)
        .unwrap_err()
        .to_string();
    assert!(err.contains("does_not_exist.tif"), "{err}");
}

#[test]
fn every_truncation_of_a_valid_file_is_an_error_or_the_whole_image() {
    let st = quantise(&speckle_image(12, 9), 14, false).unwrap();
    let st8 = quantise(&speckle_image(12, 9), 8, false).unwrap();
    let files = [
        ("tif", encode(&st, OutputFormat::Tiff, Some(16383)).unwrap()),
        ("tif8", encode(&st8, OutputFormat::Tiff, None).unwrap()),
        ("ifd-first tif", tiff_ifd_first(12, 9, &st.words)),
        ("png", encode(&st, OutputFormat::Png, None).unwrap()),
        ("pgm", encode(&st, OutputFormat::Pgm, Some(16383)).unwrap()),
        ("pgm8", encode(&st8, OutputFormat::Pgm, None).unwrap()),
    ];
    for (kind, bytes) in files {
        let whole = dec(kind, &bytes);
        for len in 0..bytes.len() {
            let name = format!("{kind} cut at {len} of {}", bytes.len());
            let r = std::panic::catch_unwind(|| decode(&name, &bytes[..len], DepthOverride::Auto));
            match r {
                Err(_) => panic!("{name}: decoder panicked"),
                // Only a cut after all pixel data may decode (e.g. a PNG missing its IEND
                // chunk), and then it must give the complete image: never a partial one.
                Ok(Ok(f)) => {
                    assert!(len > bytes.len() / 2, "{name}: decoded");
                    assert_eq!(f.info, whole.info, "{name}");
                    assert_same(f.image.data(), whole.image.data(), &name);
                }
                Ok(Err(e)) => assert!(e.to_string().starts_with(&name), "{name}: {e}"),
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// command line

#[test]
fn cli_info_reports_bad_files_on_stderr_and_still_prints_the_good_ones() {
    let dir = scratch("foundation", "info");
    let img = speckle_image(64, 48);
    let good14 = dir.join("good14.tif");
    let st14 = quantise(&img, 14, false).unwrap();
    std::fs::write(
        &good14,
        encode(&st14, OutputFormat::Tiff, Some(16383)).unwrap(),
    )
    .unwrap();
    let good8 = dir.join("good8.png");
    let st8 = quantise(&img, 8, false).unwrap();
    std::fs::write(&good8, encode(&st8, OutputFormat::Png, None).unwrap()).unwrap();

    let mut args: Vec<PathBuf> = vec![PathBuf::from("info"), good14.clone()];
    args.extend(BAD_FIXTURES.iter().map(|(n, _)| fixtures().join(n)));
    args.push(good8.clone());
    let os: Vec<&std::ffi::OsStr> = args.iter().map(|p| p.as_os_str()).collect();
    let out = run_cli(&os);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );
    // the good files are reported, with their detected depth
    assert!(stdout.contains(&good14.display().to_string()), "{stdout}");
    assert!(stdout.contains(&good8.display().to_string()), "{stdout}");
    assert!(
        stdout.contains("bit depth       14 (as-is, from file metadata)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("bit depth       8 (as-is, from word size)"),
        "{stdout}"
    );
    assert!(stdout.contains("64 x 48 px"), "{stdout}");
    // every bad file has one error line on stderr naming it and the problem, none on stdout
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), BAD_FIXTURES.len(), "{stderr}");
    for (name, words) in BAD_FIXTURES {
        let path = fixtures().join(name).display().to_string();
        let line = lines
            .iter()
            .find(|l| l.contains(&path))
            .unwrap_or_else(|| panic!("no error for {name}:\n{stderr}"));
        assert!(line.starts_with("error: "), "{line}");
        for w in words {
            assert!(line.contains(w), "{name}: '{w}' missing in {line}");
        }
        assert!(!stdout.contains(&path), "{name} on stdout");
    }

    // JSON mode: one parseable object per good file
    let out = run_cli(&[
        "info".as_ref(),
        "--json".as_ref(),
        good14.as_os_str(),
        fixtures().join("empty.tif").as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let objs: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(objs.len(), 1, "{stdout}");
    assert_eq!(objs[0]["frame"]["bit_depth"], 14);
    assert_eq!(objs[0]["frame"]["storage"], "as-is");
    assert_eq!(objs[0]["frame"]["depth_source"], "metadata");
    assert_eq!(objs[0]["stats"]["saturated_fraction"], 0.0);

    // all good: success
    let out = run_cli(&["info".as_ref(), good14.as_os_str(), good8.as_os_str()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stderr.is_empty());
}

fn synth(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args: Vec<&std::ffi::OsStr> = vec!["synth".as_ref(), "-o".as_ref(), dir.as_os_str()];
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let out = run_cli(&args);
    assert!(
        out.status.success(),
        "dicurve synth {extra:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("truth.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn cli_synth_writes_images_and_a_truth_file_that_match_the_request() {
    let common = [
        "--case",
        "strain",
        "--width",
        "64",
        "--height",
        "48",
        "--strain",
        "0.01,0.02",
        "--shift",
        "0.3,-0.7",
        "--seed",
        "7",
        "--noise",
        "0.002",
    ];
    let d_as_is = scratch("foundation", "synth-as-is");
    let truth = synth(&d_as_is, &common);
    let close = |v: &serde_json::Value, want: f64| {
        let got = v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
        assert!((got - want).abs() < 1e-12, "{got} != {want}");
    };
    assert_eq!(truth["case"], "strain");
    assert_eq!(truth["bits"], 14);
    assert_eq!(truth["msb_aligned"], false);
    let r = &truth["render"];
    assert_eq!(
        (r["width"].as_u64(), r["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert_eq!(r["supersample"], 4);
    assert_eq!(r["speckle"]["seed"], 7);
    close(&r["noise"], 0.002);
    let d = &r["deformation"];
    assert_eq!(d["kind"], "affine");
    for (k, want) in [
        ("u0", 0.3),
        ("v0", -0.7),
        ("ux", 0.01),
        ("vy", 0.02),
        ("uy", 0.0),
        ("vx", 0.0),
        ("cx", 31.5),
        ("cy", 23.5),
    ] {
        close(&d[k], want);
    }
    let c = &truth["at_centre"];
    close(&c["u"], 0.3);
    close(&c["v"], -0.7);
    close(&c["strain"]["exx"], 0.01 + 0.5 * 0.01 * 0.01);
    close(&c["strain"]["eyy"], 0.02 + 0.5 * 0.02 * 0.02);
    close(&c["strain"]["exy"], 0.0);

    // exactly the three outputs beside the output folder's marker and lock, no temporary
    // files left behind
    let mut names: Vec<String> = std::fs::read_dir(&d_as_is)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ".dicurve-lock",
            ".dicurve-output",
            "def.tif",
            "ref.tif",
            "truth.json"
        ]
    );

    // the truth file suffices to reproduce both images exactly
    let case = SpeckleCase {
        width: 64,
        height: 48,
        supersample: 4,
        speckle: serde_json::from_value(r["speckle"].clone()).unwrap(),
        deformation: serde_json::from_value(d.clone()).unwrap(),
        noise: 0.002,
    };
    let (reference, deformed) = case.render().unwrap();
    let read = |p: PathBuf| dicurve::io::read_frame(&p, DepthOverride::Auto).unwrap();
    for (name, img) in [("ref", &reference), ("def", &deformed)] {
        let f = read(d_as_is.join(format!("{name}.tif")));
        assert_eq!(
            (f.info.bit_depth, f.info.storage, f.info.depth_source),
            (14, Storage::AsIs, DepthSource::Metadata),
            "{name}"
        );
        assert_eq!(
            quantise(&f.image, 14, false).unwrap(),
            quantise(img, 14, false).unwrap(),
            "{name}.tif codes"
        );
    }

    // the same request MSB-aligned, and as PNG, load to the identical images
    let d_msb = scratch("foundation", "synth-msb");
    let t_msb = synth(&d_msb, &[&common[..], &["--msb"]].concat());
    assert_eq!(t_msb["msb_aligned"], true);
    let d_png = scratch("foundation", "synth-png");
    synth(&d_png, &[&common[..], &["--format", "png"]].concat());
    for name in ["ref", "def"] {
        let a = read(d_as_is.join(format!("{name}.tif")));
        let m = read(d_msb.join(format!("{name}.tif")));
        let p = read(d_png.join(format!("{name}.png")));
        assert_eq!(m.info.storage, Storage::MsbAligned);
        assert_eq!((p.info.bit_depth, p.info.storage), (14, Storage::AsIs));
        assert_same(m.image.data(), a.image.data(), &format!("{name} msb"));
        assert_same(p.image.data(), a.image.data(), &format!("{name} png"));
    }

    // an invalid request fails with a message and writes nothing
    let d_bad = scratch("foundation", "synth-bad");
    let out = run_cli(&[
        "synth".as_ref(),
        "-o".as_ref(),
        d_bad.join("out").as_os_str(),
        "--bits".as_ref(),
        "12".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--bits 12"));
    assert!(!d_bad.join("out").exists());
}

#[test]
fn other_unsupported_tiff_sample_formats_are_named() {
    use tiff::encoder::{colortype, TiffEncoder};
    let (w, h) = (8u32, 4u32);
    let n = (w * h) as usize;
    let mut files: Vec<(&str, Vec<u8>, &[&str])> = Vec::new();
    let mut c = std::io::Cursor::new(Vec::new());
    TiffEncoder::new(&mut c)
        .unwrap()
        .write_image::<colortype::RGB32Float>(w, h, &vec![0.5f32; 3 * n])
        .unwrap();
    files.push(("rgb-float.tif", c.into_inner(), &["floating-point"]));
    let mut c = std::io::Cursor::new(Vec::new());
    TiffEncoder::new(&mut c)
        .unwrap()
        .write_image::<colortype::Gray64Float>(w, h, &vec![0.5f64; n])
        .unwrap();
    files.push(("gray-f64.tif", c.into_inner(), &["floating-point"]));
    let mut c = std::io::Cursor::new(Vec::new());
    TiffEncoder::new(&mut c)
        .unwrap()
        .write_image::<colortype::GrayI16>(w, h, &vec![-3i16; n])
        .unwrap();
    files.push(("gray-i16.tif", c.into_inner(), &["signed"]));
    let mut c = std::io::Cursor::new(Vec::new());
    TiffEncoder::new(&mut c)
        .unwrap()
        .write_image::<colortype::Gray32>(w, h, &vec![7u32; n])
        .unwrap();
    files.push(("gray-u32.tif", c.into_inner(), &["32 bits per sample"]));
    for (name, bytes, words) in files {
        let e = decode(name, &bytes, DepthOverride::Auto)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(name) && e.contains("unsupported"), "{e}");
        for w in words {
            assert!(e.contains(w), "{name}: '{w}' missing: {e}");
        }
    }
}
