//! Bounded inputs and settings: a frame over the pixel limit is refused from its header (PNG,
//! TIFF, PGM), at once and naming its size, the limit and `--max-megapixels`; `--threads`,
//! `synth` sizes and lengths have upper bounds checked before any work.

mod common;

use common::cli::{dicurve, os};
use common::scratch::temp_scratch;
use image::ImageEncoder;
use std::path::Path;
use std::process::Output;
use std::time::Instant;

/// CRC-32 (IEEE) of `bytes`, as PNG chunks carry it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A small valid PNG whose header claims `w x h` px (a decompression bomb's header).
fn bomb_png(path: &Path, w: u32, h: u32) {
    let mut b = Vec::new();
    image::GrayImage::from_pixel(16, 16, image::Luma([0u8]))
        .write_to(&mut std::io::Cursor::new(&mut b), image::ImageFormat::Png)
        .unwrap();
    // IHDR: length (4) 'IHDR' (4) width height ... crc, right after the 8-byte signature
    assert_eq!(&b[12..16], b"IHDR");
    b[16..20].copy_from_slice(&w.to_be_bytes());
    b[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&b[12..29]);
    b[29..33].copy_from_slice(&crc.to_be_bytes());
    std::fs::write(path, b).unwrap();
}

/// A small 16-bit TIFF whose header claims `w x h` px.
fn big_tiff(path: &Path, w: u32, h: u32) {
    let mut b = Vec::new();
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_pixel(16, 16, image::Luma([100]))
        .write_to(&mut std::io::Cursor::new(&mut b), image::ImageFormat::Tiff)
        .unwrap();
    assert_eq!(&b[..2], b"II");
    let ifd = u32::from_le_bytes(b[4..8].try_into().unwrap()) as usize;
    let n = u16::from_le_bytes(b[ifd..ifd + 2].try_into().unwrap()) as usize;
    let mut patched = 0;
    for k in 0..n {
        let e = ifd + 2 + 12 * k;
        let tag = u16::from_le_bytes(b[e..e + 2].try_into().unwrap());
        let typ = u16::from_le_bytes(b[e + 2..e + 4].try_into().unwrap());
        let v = match tag {
            256 => w,
            257 => h,
            _ => continue,
        };
        // the value sits in the entry: SHORT (3) or LONG (4)
        match typ {
            3 => b[e + 8..e + 10].copy_from_slice(&(v as u16).to_le_bytes()),
            4 => b[e + 8..e + 12].copy_from_slice(&v.to_le_bytes()),
            t => panic!("width/height of TIFF type {t}"),
        }
        patched += 1;
    }
    assert_eq!(patched, 2);
    std::fs::write(path, b).unwrap();
}

#[track_caller]
fn one_error_line(o: &Output, code: i32) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(code), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(lines.len(), 1, "{err}");
    lines[0].to_string()
}

#[test]
fn frames_over_the_pixel_limit_are_refused_from_the_header() {
    let d = temp_scratch("limits", "frames");
    let png = d.join("bomb.png");
    bomb_png(&png, 15000, 15000);
    assert!(std::fs::metadata(&png).unwrap().len() < 2_000_000);
    let tif = d.join("big.tif");
    big_tiff(&tif, 12000, 12000);
    let pgm = d.join("big.pgm");
    let mut b = b"P5\n20000 10000\n65535\n".to_vec();
    b.extend([0u8; 64]);
    std::fs::write(&pgm, b).unwrap();
    for (p, size) in [
        (&png, "15000 x 15000 px (225.0 megapixels)"),
        (&tif, "12000 x 12000 px (144.0 megapixels)"),
        (&pgm, "20000 x 10000 px (200.0 megapixels)"),
    ] {
        let t = Instant::now();
        let o = dicurve(&[os("info"), p.as_os_str()]);
        let took = t.elapsed().as_secs_f64();
        let line = one_error_line(&o, 1);
        assert!(
            line.contains(&p.display().to_string())
                && line.contains(size)
                && line.contains("over the limit of 50 megapixels")
                && line.contains("--max-megapixels"),
            "{line}"
        );
        assert!(took < 1.0, "{}: refused after {took:.2} s", p.display());
        // correlate stops (exit 2) before making its output folder
        let out = d.join("out");
        let o = dicurve(&[
            os("correlate"),
            p.as_os_str(),
            p.as_os_str(),
            os("-o"),
            out.as_os_str(),
        ]);
        let line = one_error_line(&o, 2);
        assert!(line.contains(size), "{line}");
        assert!(!out.exists());
    }
    // a raised limit lets the header through to the decoder (which then finds no pixels)
    let o = dicurve(&[
        os("info"),
        png.as_os_str(),
        os("--max-megapixels"),
        os("300"),
    ]);
    let line = one_error_line(&o, 1);
    assert!(!line.contains("over the limit"), "{line}");
    // and a limit that is no number of pixels is a usage error
    for bad in ["0", "-1", "nan", "1e12"] {
        let flag = format!("--max-megapixels={bad}");
        let o = dicurve(&[os("info"), png.as_os_str(), os(&flag)]);
        let line = one_error_line(&o, 2);
        assert!(line.contains("--max-megapixels"), "{bad}: {line}");
    }
}

/// A real decompression bomb: a complete 15000 x 15000 px 8-bit PNG (every row's pixel data
/// present, all zero) that compresses to well under 2 MB. `info` and `correlate` refuse it
/// from its header (the decoder never inflates it), naming its size and the limit; a raised
/// limit lets it through to the decoder's own allocation limit, which refuses it too.
#[test]
fn a_decompression_bomb_png_is_refused_before_it_is_inflated() {
    let d = temp_scratch("limits", "bomb");
    let png = d.join("bomb.png");
    {
        let img = image::GrayImage::new(15000, 15000);
        let f = std::io::BufWriter::new(std::fs::File::create(&png).unwrap());
        image::codecs::png::PngEncoder::new_with_quality(
            f,
            image::codecs::png::CompressionType::Best,
            image::codecs::png::FilterType::NoFilter,
        )
        .write_image(img.as_raw(), 15000, 15000, image::ExtendedColorType::L8)
        .unwrap();
    }
    let size = std::fs::metadata(&png).unwrap().len();
    assert!(size < 2_000_000, "the bomb is {size} bytes");
    let o = dicurve(&[os("info"), png.as_os_str()]);
    let line = one_error_line(&o, 1);
    assert!(
        line.contains("15000 x 15000 px (225.0 megapixels)")
            && line.contains("over the limit of 50 megapixels"),
        "{line}"
    );
    let out = d.join("out");
    let o = dicurve(&[
        os("correlate"),
        png.as_os_str(),
        png.as_os_str(),
        os("-o"),
        out.as_os_str(),
    ]);
    let line = one_error_line(&o, 2);
    assert!(line.contains("225.0 megapixels"), "{line}");
    assert!(!out.exists(), "correlate made its output folder");
}

#[test]
fn threads_and_synth_sizes_have_upper_bounds_checked_first() {
    let d = temp_scratch("limits", "settings");
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (r, f) = (d.join("pair/ref.tif"), d.join("pair/def.tif"));
    let o = dicurve(&[
        os("synth"),
        os("--width"),
        os("64"),
        os("--height"),
        os("48"),
        os("-o"),
        d.join("pair").as_os_str(),
    ]);
    assert!(o.status.success());
    for n in [4 * cpus + 1, 5000, 100000] {
        let out = d.join("out");
        let t = Instant::now();
        let o = dicurve(&[
            os("correlate"),
            r.as_os_str(),
            f.as_os_str(),
            os("-o"),
            out.as_os_str(),
            os("--threads"),
            os(&n.to_string()),
        ]);
        let line = one_error_line(&o, 2);
        assert!(
            line.contains(&format!("--threads {n}: at most {}", 4 * cpus)),
            "{line}"
        );
        assert!(t.elapsed().as_secs_f64() < 1.0);
        assert!(!out.exists());
    }
    // the most threads allowed still run
    let o = dicurve(&[
        os("correlate"),
        r.as_os_str(),
        f.as_os_str(),
        os("-o"),
        d.join("out4").as_os_str(),
        os("--threads"),
        os(&(4 * cpus).to_string()),
        os("--formats"),
        os("csv"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let synth = |args: &[&str]| {
        let out = d.join("synth");
        let mut a: Vec<&std::ffi::OsStr> = vec![os("synth"), os("-o"), out.as_os_str()];
        a.extend(args.iter().map(os));
        let t = Instant::now();
        let o = dicurve(&a);
        let took = t.elapsed().as_secs_f64();
        assert!(took < 1.0, "{args:?} took {took:.2} s to be refused");
        assert!(!out.exists(), "{args:?} wrote something");
        one_error_line(&o, 2)
    };
    let line = synth(&["--width", "30000", "--height", "30000"]);
    assert!(
        line.contains("900.0 megapixels") && line.contains("--max-megapixels"),
        "{line}"
    );
    let line = synth(&["--case", "side", "--arc-length", "1e9"]);
    assert!(line.contains("arc length"), "{line}");
    let line = synth(&["--noise", "2"]);
    assert!(line.contains("--noise 2"), "{line}");
    let line = synth(&["--noise", "nan"]);
    assert!(line.contains("--noise NaN"), "{line}");
}
