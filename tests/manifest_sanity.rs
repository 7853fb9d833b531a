//! Manifest and capture sanity: a frame listed twice (also through `./` and `../`) is an error
//! naming both lines; a `capture.toml` that is a folder, a dangling link among the frames and
//! FE rows that are not finite numbers each give one `warning: ` line; a multipage TIFF says
//! which page is read.

mod common;

use common::cli::{dicurve, dicurve_command as bin, os};
use common::scratch::temp_scratch;
use dicurve::demo::{synthesise, DemoOptions};
use std::path::{Path, PathBuf};

fn small_capture(name: &str) -> PathBuf {
    let d = temp_scratch("manifest-sanity", name);
    synthesise(&d, &DemoOptions::small()).unwrap();
    d
}

fn append(p: &Path, text: &str) {
    let mut m = std::fs::read_to_string(p).unwrap();
    m.push_str(text);
    std::fs::write(p, m).unwrap();
}

/// The 1-based line of the first line `entry` in `text`.
fn line_of(text: &str, entry: &str) -> usize {
    text.lines().position(|l| l.trim() == entry).unwrap() + 1
}

/// The 1-based line of the last line `entry` in `text`.
fn last_line_of(text: &str, entry: &str) -> usize {
    let lines: Vec<&str> = text.lines().collect();
    lines.iter().rposition(|l| l.trim() == entry).unwrap() + 1
}

fn process(cap: &Path) -> std::process::Output {
    bin()
        .arg("process")
        .arg(cap)
        .arg("--quiet")
        .output()
        .unwrap()
}

#[test]
fn a_frame_listed_twice_is_an_error_naming_both_lines() {
    let cap = small_capture("duplicates");
    let toml = cap.join("capture.toml");
    let original = std::fs::read_to_string(&toml).unwrap();
    let first = line_of(&original, "file = \"front/front_0.80kV.tif\"");
    // the entries' indices: that of the first listing, and the one appended
    let entries: Vec<&str> = original
        .lines()
        .filter(|l| {
            let t = l.trim();
            t.starts_with("file = \"front/") || t.starts_with("file = \"side/")
        })
        .collect();
    let j = entries
        .iter()
        .position(|l| l.trim() == "file = \"front/front_0.80kV.tif\"")
        .unwrap();
    let i = original.matches("[[frames]]").count();
    for (entry, words) in [
        (
            "front/front_0.80kV.tif",
            "front/front_0.80kV.tif is listed twice, first",
        ),
        (
            "./front/../front/front_0.80kV.tif",
            "./front/../front/front_0.80kV.tif is the file front/front_0.80kV.tif again, listed \
             first",
        ),
    ] {
        std::fs::write(&toml, &original).unwrap();
        append(
            &toml,
            &format!("[[frames]]\nfile = \"{entry}\"\nview = \"front\"\nvoltage_kv = 1.2\n"),
        );
        let text = std::fs::read_to_string(&toml).unwrap();
        let second = last_line_of(&text, &format!("file = \"{entry}\""));
        let o = process(&cap);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(&format!(
                "capture.toml line {second}, key `frames[{i}].file`"
            )) && err.contains(words)
                && err.contains(&format!(
                    " at line {first} (frames[{j}]): list each frame once"
                )),
            "{err}"
        );
        assert!(!cap.join("out").exists(), "a refused capture wrote outputs");
    }
}

#[test]
fn dropped_fe_rows_are_a_warning() {
    let cap = small_capture("fe-rows");
    append(&cap.join("fe/curvature.csv"), "nan,inf\n24.0,nan\n");
    let n = std::fs::read_to_string(cap.join("fe/curvature.csv"))
        .unwrap()
        .lines()
        .count();
    let o = process(&cap);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let want = format!(
        "warning: fe/curvature.csv: 2 rows with a value that is not a finite number dropped \
         (lines {}, {n})",
        n - 1
    );
    assert_eq!(err.lines().filter(|l| *l == want).count(), 1, "{err}");
}

#[cfg(unix)]
#[test]
fn a_folder_named_capture_toml_and_dangling_links_are_warnings() {
    let cap = small_capture("discovery");
    std::fs::remove_file(cap.join("capture.toml")).unwrap();
    std::fs::create_dir(cap.join("capture.toml")).unwrap();
    std::os::unix::fs::symlink(cap.join("nowhere.tif"), cap.join("front/ghost.tif")).unwrap();
    let o = process(&cap);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    for want in [
        "warning: capture.toml is not a readable file (a folder): ignored, the frames are \
         discovered",
        "warning: front/ghost.tif: a link to a file that does not exist; skipped",
    ] {
        assert_eq!(err.lines().filter(|l| *l == want).count(), 1, "{err}");
    }
}

#[test]
fn a_multipage_tiff_says_which_page_is_read() {
    let d = temp_scratch("manifest-sanity", "multipage");
    let p = d.join("pages.tif");
    {
        let f = std::fs::File::create(&p).unwrap();
        let mut enc = tiff::encoder::TiffEncoder::new(f).unwrap();
        let data: Vec<u16> = (0..64 * 48).map(|k| (k * 37 % 16000) as u16).collect();
        for _ in 0..3 {
            enc.write_image::<tiff::encoder::colortype::Gray16>(64, 48, &data)
                .unwrap();
        }
    }
    let o = dicurve(&[os("info"), p.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("multipage TIFF (3 pages): the first page is read, the others are ignored"),
        "{out}"
    );
}
