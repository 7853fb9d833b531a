//! Replays the committed fuzz corpora (`fuzz/corpus/<target>/`) and kept crash inputs
//! (`fuzz/artifacts/<target>/`) through the library functions the fuzz targets call, in a normal
//! `cargo test` (no nightly, no libFuzzer): every input decodes or parses, or returns an error
//! with a message; none panics.
//!
//! The seed inputs the corpora started from are written by [`write_seed_corpora`]
//! (`cargo test --release --test fuzz_corpus -- --ignored write_seed_corpora`).

mod common;

use common::frames::uniform_frame;
use dicurve::image::{decode, encode, quantise, DepthOverride, OutputFormat, Storage};
use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// The files of `fuzz/corpus/<target>` and `fuzz/artifacts/<target>` (hidden files skipped).
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v = Vec::new();
    for sub in ["corpus", "artifacts"] {
        let Ok(rd) = std::fs::read_dir(fuzz_dir().join(sub).join(target)) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_file() && !e.file_name().to_string_lossy().starts_with('.') {
                let b = std::fs::read(&p).unwrap();
                v.push((p, b));
            }
        }
    }
    v.sort();
    v
}

/// What `fuzz/fuzz_targets/decode_frame.rs` checks, for one input. Returns whether it decoded.
fn check_decode(name: &str, data: &[u8]) -> bool {
    let frame = match decode(name, data, DepthOverride::Auto) {
        Ok(f) => f,
        Err(e) => {
            let m = e.to_string();
            assert!(m.starts_with(name) && m.len() > name.len() + 2, "{m}");
            return false;
        }
    };
    let (img, info) = (&frame.image, &frame.info);
    assert_eq!(
        (img.width(), img.height()),
        (info.width, info.height),
        "{name}"
    );
    assert!(img.width() > 0 && img.height() > 0, "{name}");
    assert_eq!(img.data().len(), img.width() * img.height(), "{name}");
    assert!(
        img.data().iter().all(|p| (0.0..=1.0).contains(p)),
        "{name}: pixel outside [0, 1]"
    );
    let depth = match info.storage {
        Storage::AsIs => DepthOverride::AsIs(info.bit_depth),
        Storage::MsbAligned => DepthOverride::MsbAligned(info.bit_depth),
    };
    let again = decode(name, data, depth)
        .unwrap_or_else(|e| panic!("{name}: the detected depth is refused: {e}"));
    assert!(again.image == frame.image, "{name}: explicit depth differs");
    true
}

/// What `fuzz/fuzz_targets/parse_manifest.rs` checks. Returns whether it parsed.
fn check_manifest(name: &str, data: &[u8]) -> bool {
    let text = String::from_utf8_lossy(data);
    match dicurve::process::capture::parse_manifest(&text) {
        Ok(_) => true,
        Err(e) => {
            assert!(!e.to_string().trim().is_empty(), "{name}: empty message");
            false
        }
    }
}

/// What `fuzz/fuzz_targets/parse_field_csv.rs` checks. Returns whether it parsed (with the
/// step inferred).
fn check_field_csv(name: &str, data: &[u8]) -> bool {
    let text = String::from_utf8_lossy(data);
    let mut parsed = false;
    for (k, step) in [None, Some(data.len() % 9)].into_iter().enumerate() {
        match dicurve::output::fieldio::parse_field_table(&text, step) {
            Ok(t) => {
                let n = t.field.grid.len();
                assert!(n > 0 && t.field.grid.step > 0, "{name}: empty grid");
                assert_eq!(t.field.points.len(), n, "{name}");
                assert_eq!(t.strain.len(), n, "{name}");
                assert_eq!(t.strain_sigma.len(), n, "{name}");
                for p in &t.field.points {
                    if p.status == dicurve::field::Status::Ok {
                        assert!(p.warp.u.is_finite() && p.warp.v.is_finite(), "{name}");
                    }
                }
                parsed |= k == 0;
            }
            Err(e) => assert!(!e.to_string().trim().is_empty(), "{name}: empty message"),
        }
    }
    parsed
}

fn replay(target: &str, check: fn(&str, &[u8]) -> bool) -> (usize, usize) {
    let files = inputs(target);
    assert!(
        files.len() >= 20,
        "fuzz/corpus/{target}: only {} inputs (corpus missing?)",
        files.len()
    );
    let mut ok = 0;
    let mut panicked = Vec::new();
    for (path, bytes) in &files {
        let name = path.display().to_string();
        match std::panic::catch_unwind(|| check(&name, bytes)) {
            Ok(true) => ok += 1,
            Ok(false) => {}
            Err(_) => panicked.push(name),
        }
    }
    assert!(panicked.is_empty(), "panicked on: {panicked:#?}");
    eprintln!("{target}: {} inputs, {ok} accepted", files.len());
    (files.len(), ok)
}

#[test]
fn decode_frame_corpus_replays_without_panic() {
    let (n, ok) = replay("decode_frame", check_decode);
    // the corpus holds valid frames and bad ones
    assert!(ok > 0 && ok < n, "{ok} of {n} decoded");
}

#[test]
fn parse_manifest_corpus_replays_without_panic() {
    let (n, ok) = replay("parse_manifest", check_manifest);
    assert!(ok > 0 && ok < n, "{ok} of {n} parsed");
}

#[test]
fn parse_field_csv_corpus_replays_without_panic() {
    let (n, ok) = replay("parse_field_csv", check_field_csv);
    assert!(ok > 0 && ok < n, "{ok} of {n} parsed");
}

/// Writes the seed inputs into `fuzz/corpus/<target>/seed-*` (then `cargo fuzz cmin` them).
#[test]
#[ignore]
fn write_seed_corpora() {
    let dec = fuzz_dir().join("corpus").join("decode_frame");
    std::fs::create_dir_all(&dec).unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    for e in std::fs::read_dir(&fixtures).unwrap().flatten() {
        let name = format!("seed-fixture-{}", e.file_name().to_string_lossy());
        std::fs::copy(e.path(), dec.join(name)).unwrap();
    }
    let img = uniform_frame(12, 9, 11);
    let put = |name: &str, b: &[u8]| std::fs::write(dec.join(format!("seed-{name}")), b).unwrap();
    for (bits, msb) in [(8u8, false), (14, false), (14, true), (16, false)] {
        let st = quantise(&img, bits, msb).unwrap();
        let max = (bits == 14 && !msb).then_some(16383);
        let tag = format!("{bits}{}", if msb { "msb" } else { "" });
        for f in [OutputFormat::Tiff, OutputFormat::Png, OutputFormat::Pgm] {
            put(
                &format!("{tag}.{}", f.extension()),
                &encode(&st, f, max).unwrap(),
            );
        }
    }
    // colour, BMP, JPEG and ASCII PNM through the `image` crate and by hand
    let rgb = image::RgbImage::from_fn(8, 6, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 40) as u8, 99])
    });
    for (ext, fmt) in [
        ("png", image::ImageFormat::Png),
        ("bmp", image::ImageFormat::Bmp),
        ("jpg", image::ImageFormat::Jpeg),
        ("tif", image::ImageFormat::Tiff),
        ("ppm", image::ImageFormat::Pnm),
    ] {
        let mut c = std::io::Cursor::new(Vec::new());
        rgb.write_to(&mut c, fmt).unwrap();
        put(&format!("rgb8.{ext}"), &c.into_inner());
    }
    put(
        "ascii.pgm",
        b"P2\n# comment\n3 2\n16383\n0 1 2\n16383 8000 3\n",
    );
    put("ascii.ppm", b"P3\n2 1\n255\n255 0 0 0 255 0\n");

    let man = fuzz_dir().join("corpus").join("parse_manifest");
    std::fs::create_dir_all(&man).unwrap();
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/capture.md"))
            .unwrap();
    let start = readme.find("```toml\n").unwrap() + 8;
    let end = start + readme[start..].find("```").unwrap();
    std::fs::write(man.join("seed-readme.toml"), &readme[start..end]).unwrap();
    let demo = std::env::temp_dir().join(format!("dicurve-seed-demo-{}", std::process::id()));
    dicurve::demo::synthesise(&demo, &dicurve::demo::DemoOptions::small()).unwrap();
    std::fs::copy(demo.join("capture.toml"), man.join("seed-demo.toml")).unwrap();
    let _ = std::fs::remove_dir_all(&demo);
    for (k, text) in [
        "scale_px_per_mm = 55\n[dic]\nsubset = 14\n",
        "[dic]\nstep = \"seven\"\n",
        "[[frames]]\nfile = \"a.tif\"\nreference = true\n[[frames]]\nfile = \"b.tif\"\nreference = true\n",
        "[[stiffener_lines]]\nname = \"a\"\nfrom = [0, 0]\nto = [0, 0]\n",
        "[[fe.profiles]]\nline = \"x\"\nfile = \"f.csv\"\n",
        "[actuator]\ncells = 0\n",
        "[dic]\nroi = [10, 10, 5, 50]\nformats = [\"csv\", \"gif\"]\n",
        "",
    ]
    .iter()
    .enumerate()
    {
        std::fs::write(man.join(format!("seed-case{k}.toml")), text).unwrap();
    }

    // field.csv as correlate (standard and all columns, a step-3 ROI) and strain write it, the
    // earlier headers, and bad files
    let fc = fuzz_dir().join("corpus").join("parse_field_csv");
    std::fs::create_dir_all(&fc).unwrap();
    let tmp = std::env::temp_dir().join(format!("dicurve-seed-field-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let run = |args: &[&std::ffi::OsStr]| {
        let o = common::cli::dicurve(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    use common::cli::os;
    let frames = tmp.join("frames");
    run(&[
        os("synth"),
        os("--width"),
        os("64"),
        os("--height"),
        os("48"),
        os("-o"),
        frames.as_os_str(),
    ]);
    let (r, d) = (frames.join("ref.tif"), frames.join("def.tif"));
    for (name, extra) in [
        ("correlate", &[][..]),
        ("fields-all", &["--fields", "all", "--px-per-mm", "20"][..]),
        ("step3-roi", &["--step", "3", "--roi", "10,10,40,40"][..]),
    ] {
        let out = tmp.join(name);
        let mut a = vec![
            os("correlate"),
            r.as_os_str(),
            d.as_os_str(),
            os("-o"),
            out.as_os_str(),
        ];
        a.extend([os("--formats"), os("csv")]);
        a.extend(extra.iter().map(os));
        run(&a);
        std::fs::copy(out.join("field.csv"), fc.join(format!("seed-{name}.csv"))).unwrap();
    }
    let st = tmp.join("strain");
    let field = tmp.join("correlate").join("field.csv");
    run(&[
        os("strain"),
        field.as_os_str(),
        os("-o"),
        st.as_os_str(),
        os("--formats"),
        os("csv"),
    ]);
    std::fs::copy(st.join("field.csv"), fc.join("seed-strain.csv")).unwrap();
    let text = std::fs::read_to_string(&field).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    let cut = |n: usize| {
        let v: Vec<String> = rows[..12]
            .iter()
            .map(|r| r.split(',').take(n).collect::<Vec<_>>().join(","))
            .collect();
        v.join("\n") + "\n"
    };
    let h = rows[0];
    let zero = "0,0,0,0,0,1,1,ok,0,0,0,0,0,15";
    for (name, body) in [
        ("v2", cut(15)),
        ("v1", cut(9)),
        ("crlf", rows[..5].join("\r\n") + "\r\n"),
        ("unordered", format!("{h}\n{}\n", rows[2..6].iter().rev().cloned().collect::<Vec<_>>().join("\n"))),
        ("invalid-points", format!("{h}\n1,2,NaN,NaN,NaN,NaN,NaN,NaN,0,no-texture,NaN,NaN,NaN,NaN,NaN,NaN\n8,2,0.5,0.2,0.01,0.02,0,0.99,1,ok,0.01,0.01,1e-4,1e-4,1e-4,21\n")),
        ("bad-status", format!("{h}\n1,2,0,0,0,0,0,1,1,fine,1,1,1,1,1,15\n")),
        ("duplicate", format!("{h}\n{}\n{}\n", rows[1], rows[1])),
        ("header-only", format!("{h}\n")),
        ("sparse", format!("{h}\n0,0,{zero}\n1,0,{zero}\n900,900,{zero}\n")),
        ("off-grid", format!("{h}\n0,0,{zero}\n4,0,{zero}\n6,0,{zero}\n")),
        ("empty", String::new()),
    ] {
        std::fs::write(fc.join(format!("seed-{name}.csv")), body).unwrap();
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
