//! Bad input through the command line: each class of bad file or unwritable output gives one
//! error line on stderr naming the file and the problem, and the documented exit code (README,
//! "Exit codes"): 1 when a multi-input command reports the failure and goes on, 2 when the
//! command stops. The bad-file fixtures themselves live in `fixtures/` (see tests/foundation.rs);
//! the files made here are the classes a fixture cannot hold (permissions, sizes, folders).

mod common;

use common::cli::{dicurve as run, os};
use common::frames::uniform_frame;
use common::scratch::{fresh, temp_path};
use dicurve::image::{encode, quantise, OutputFormat};
use std::path::{Path, PathBuf};
use std::process::Output;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    // under the system temporary folder (TMPDIR), so that the test can also be run by an
    // unprivileged user where permissions apply
    let d = temp_path("bad-input", name);
    if d.exists() {
        make_writable(&d);
    }
    fresh(d)
}

#[cfg(unix)]
fn set_mode(p: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode)).unwrap();
}

fn make_writable(d: &Path) {
    #[cfg(unix)]
    for e in walk(d) {
        set_mode(&e, if e.is_dir() { 0o755 } else { 0o644 });
    }
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut v = vec![d.to_path_buf()];
    if let Ok(rd) = std::fs::read_dir(d) {
        for e in rd.flatten() {
            v.extend(walk(&e.path()));
        }
    }
    v
}

/// `dicurve correlate reference deformed -o out`.
fn correlate_into(reference: &Path, deformed: &Path, out: &Path) -> Output {
    run(&[
        os("correlate"),
        reference.as_os_str(),
        deformed.as_os_str(),
        os("-o"),
        out.as_os_str(),
    ])
}

/// A deterministic speckle-like 14-bit TIFF of `w` x `h` px.
fn frame(path: &Path, w: usize, h: usize, seed: u64) {
    let st = quantise(&uniform_frame(w, h, seed), 14, false).unwrap();
    std::fs::write(path, encode(&st, OutputFormat::Tiff, Some(16383)).unwrap()).unwrap();
}

/// Asserts stderr is exactly one `error: ` line that names `path` once and holds every word once.
#[track_caller]
fn one_error(out: &Output, path: &Path, words: &[&str]) -> String {
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "expected one error line, got:\n{err}");
    let line = lines[0];
    assert!(line.starts_with("error: "), "{line}");
    let p = path.display().to_string();
    assert_eq!(line.matches(&p).count(), 1, "{p} not named once: {line}");
    // each word once outside the file name: a cause repeated after the message is noise
    let rest = line.replacen(&p, "", 1);
    for w in words {
        assert_eq!(rest.matches(w).count(), 1, "'{w}' not once: {line}");
    }
    line.to_string()
}

#[track_caller]
fn code(out: &Output, want: i32) {
    assert_eq!(
        out.status.code(),
        Some(want),
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// True when the OS lets this process read a file with mode 000 (root, CAP_DAC_OVERRIDE):
/// then permission classes cannot be tested and are skipped with a printed reason.
#[cfg(unix)]
fn permissions_are_bypassed(dir: &Path) -> bool {
    let p = dir.join("probe");
    std::fs::write(&p, b"x").unwrap();
    set_mode(&p, 0o000);
    let bypassed = std::fs::read(&p).is_ok();
    set_mode(&p, 0o644);
    std::fs::remove_file(&p).unwrap();
    bypassed
}

/// Each bad input file: `info` (reports it, exit 1), `curvature` (reports it in its row and on
/// stderr, exit 1) and `correlate` with a good reference (stops, exit 2, writes nothing).
#[test]
fn bad_input_files_give_one_message_naming_the_file_and_the_problem() {
    let dir = scratch("files");
    let good = dir.join("good.tif");
    frame(&good, 64, 48, 1);
    let decode = "cannot decode image";
    // (class, fixture file, words of the message)
    let fixtures: [(&str, &str, &[&str]); 5] = [
        ("0-byte", "empty.tif", &[decode, "empty (0 bytes)"]),
        ("truncated TIFF", "truncated.tif", &[decode, "truncated"]),
        ("truncated PNG", "truncated.png", &[decode, "truncated"]),
        (
            "wrong magic",
            "not_an_image.tif",
            &[decode, "unrecognised file signature"],
        ),
        (
            "32-bit float TIFF",
            "float32.tif",
            &["unsupported image format", "floating-point"],
        ),
    ];
    let mut cases: Vec<(&str, PathBuf, Vec<&str>)> = fixtures
        .iter()
        .map(|&(class, file, words)| (class, fixture(file), words.to_vec()))
        .collect();
    cases.push((
        "missing",
        dir.join("no_such_frame.tif"),
        vec!["No such file or directory"],
    ));
    cases.push(("a folder", dir.clone(), vec!["Is a directory"]));
    #[cfg(unix)]
    {
        let locked = dir.join("locked.tif");
        frame(&locked, 64, 48, 2);
        set_mode(&locked, 0o000);
        if permissions_are_bypassed(&dir) {
            eprintln!(
                "skipped the unreadable-file class: this process reads files of mode 000 \
                 (running as root), so chmod cannot make a file unreadable"
            );
        } else {
            cases.push(("unreadable", locked, vec!["Permission denied"]));
        }
    }
    for (class, path, words) in &cases {
        let o = run(&[os("info"), path.as_os_str()]);
        code(&o, 1);
        let line = one_error(&o, path, words);
        assert!(o.stdout.is_empty(), "{class}: info printed a report");
        eprintln!("{class}: info exit 1: {line}");

        let o = run(&[os("curvature"), path.as_os_str()]);
        code(&o, 1);
        one_error(&o, path, words);

        let out = dir.join(format!("out-{}", class.replace(' ', "_")));
        let o = correlate_into(&good, path, &out);
        code(&o, 2);
        let line = one_error(&o, path, words);
        assert!(!out.exists(), "{class}: correlate wrote {}", out.display());
        eprintln!("{class}: correlate exit 2: {line}");
    }
    make_writable(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn colour_frames_are_accepted_with_a_note() {
    let dir = scratch("colour");
    let p = dir.join("colour.png");
    image::RgbImage::from_fn(40, 30, |x, y| {
        image::Rgb([(x * 6) as u8, (y * 8) as u8, 200])
    })
    .save(&p)
    .unwrap();
    let o = run(&[os("info"), p.as_os_str()]);
    code(&o, 0);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("note            colour frame converted to grey (Rec. 709 luma)"),
        "{stdout}"
    );
    assert!(o.stderr.is_empty());
}

#[test]
fn mismatched_reference_and_deformed_sizes_stop_correlate() {
    let dir = scratch("sizes");
    let (r, d) = (dir.join("ref.tif"), dir.join("def.tif"));
    frame(&r, 64, 48, 1);
    frame(&d, 60, 48, 2);
    let out = dir.join("out");
    let o = correlate_into(&r, &d, &out);
    code(&o, 2);
    let line = one_error(&o, &d, &["mismatched inputs", "64 x 48", "60 x 48"]);
    assert!(line.contains(&r.display().to_string()), "{line}");
    assert!(!out.exists());
    eprintln!("mismatched sizes: exit 2: {line}");
}

#[test]
fn unwritable_output_folders_stop_the_command_naming_the_folder() {
    let dir = scratch("output");
    let (r, d) = (dir.join("ref.tif"), dir.join("def.tif"));
    frame(&r, 64, 48, 1);
    frame(&d, 64, 48, 1);
    let cap = dir.join("capture");
    let o = run(&[
        os("demo"),
        cap.as_os_str(),
        os("--small"),
        os("--no-process"),
        os("--quiet"),
    ]);
    code(&o, 0);
    // a path under a regular file: ENOTDIR, whoever runs the test
    let file = dir.join("a_file");
    std::fs::write(&file, b"not a folder").unwrap();
    let mut targets = vec![(file.join("out"), "Not a directory")];
    #[cfg(unix)]
    {
        let ro = dir.join("read_only");
        std::fs::create_dir(&ro).unwrap();
        set_mode(&ro, 0o555);
        if std::fs::write(ro.join("probe"), b"x").is_ok() {
            eprintln!(
                "skipped the read-only-folder class: this process writes into a folder of \
                 mode 555 (running as root)"
            );
        } else {
            targets.push((ro.join("out"), "Permission denied"));
        }
    }
    for (out, why) in &targets {
        let o = correlate_into(&r, &d, out);
        code(&o, 2);
        let line = one_error(&o, out, &[why]);
        eprintln!("correlate -o {}: exit 2: {line}", out.display());
        let o = run(&[
            os("process"),
            cap.as_os_str(),
            os("-o"),
            out.as_os_str(),
            os("--quiet"),
        ]);
        code(&o, 2);
        let line = one_error(&o, out, &[why]);
        eprintln!("process -o {}: exit 2: {line}", out.display());
        let o = run(&[
            os("synth"),
            os("--width"),
            os("32"),
            os("--height"),
            os("32"),
            os("-o"),
            out.as_os_str(),
        ]);
        code(&o, 2);
        one_error(&o, out, &[why]);
    }
    make_writable(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn exit_codes_follow_the_readme() {
    let dir = scratch("codes");
    let good = dir.join("good.tif");
    frame(&good, 64, 48, 1);
    // 0: success
    let o = run(&[os("info"), good.as_os_str()]);
    code(&o, 0);
    assert!(o.stderr.is_empty());
    let o = run(&[os("--help")]);
    code(&o, 0);
    // 1: the command ran and reported the good file, but one input failed
    let o = run(&[
        os("info"),
        good.as_os_str(),
        fixture("empty.tif").as_os_str(),
    ]);
    code(&o, 1);
    assert!(String::from_utf8_lossy(&o.stdout).contains(&good.display().to_string()));
    one_error(&o, &fixture("empty.tif"), &["empty"]);
    // 2: usage errors (clap) and bad options
    for args in [
        vec!["frobnicate"],
        vec!["correlate"],
        vec!["info"],
        vec!["info", "--no-such-flag", "x.tif"],
        vec!["process"],
    ] {
        let o = run(&args.iter().map(os).collect::<Vec<_>>());
        code(&o, 2);
        assert!(!o.stderr.is_empty(), "{args:?}");
    }
    let o = run(&[os("info"), os("--bit-depth"), os("99"), good.as_os_str()]);
    code(&o, 2);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.starts_with("error: ") && e.contains("bit depth '99'"),
        "{e}"
    );
    // 2: the capture cannot be processed at all
    let empty = dir.join("empty_capture");
    std::fs::create_dir(&empty).unwrap();
    let o = run(&[os("process"), empty.as_os_str()]);
    code(&o, 2);
    one_error(&o, &empty, &["no frames found"]);
}

#[test]
fn a_closed_stdout_neither_panics_nor_stops_the_outputs() {
    // `dicurve ... | head -1`: the reader is gone before the command prints its first line
    let dir = scratch("closed-stdout");
    let mut child = common::cli::dicurve_command()
        .args([
            os("synth"),
            os("--case"),
            os("star"),
            os("--width"),
            os("400"),
            os("--height"),
            os("61"),
            os("--output"),
            os(&dir),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run dicurve");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for dicurve");
    assert!(
        out.status.success(),
        "{}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["ref.tif", "def.tif", "truth.json"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn a_pair_no_seed_can_match_is_a_warning_not_a_silent_empty_field() {
    // no point can be measured; the command says why
    let dir = scratch("no-seed");
    // two frames of different speckle patterns (a rotation, however large, is now seeded from
    // the pair's global motion): nothing to match
    let render = |name: &str, seed: &str| {
        let pair = dir.join(name);
        let synth = run(&[
            os("synth"),
            os("--seed"),
            os(seed),
            os("--width"),
            os("320"),
            os("--height"),
            os("240"),
            os("--output"),
            os(&pair),
        ]);
        assert!(
            synth.status.success(),
            "{}",
            String::from_utf8_lossy(&synth.stderr)
        );
        pair.join("ref.tif")
    };
    let (a, b) = (render("a", "1"), render("b", "2"));
    let out = run(&[
        os("correlate"),
        os(&a),
        os(&b),
        os("--formats"),
        os("csv"),
        os("--output"),
        os(&dir.join("out")),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning: no point was measured") && stderr.contains("seed"),
        "{stderr}"
    );
    assert!(dir.join("out").join("field.csv").is_file());
}

#[test]
fn curvature_options_and_unwritable_overlays_are_exit_2() {
    let dir = scratch("curvature-options");
    let o = run(&[
        os("synth"),
        os("--case"),
        os("side"),
        os("-o"),
        dir.as_os_str(),
    ]);
    code(&o, 0);
    let img = dir.join("side.tif");
    // bad options: usage errors before any image is read
    for (flag, value, words) in [
        ("--threshold", "nan", "--threshold NaN"),
        ("--kappa-window", "0", "--kappa-window"),
    ] {
        let o = run(&[os("curvature"), img.as_os_str(), os(flag), os(value)]);
        code(&o, 2);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.starts_with("error: ") && err.contains(words), "{err}");
        assert!(
            o.stdout.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
    // an overlay that cannot be written (a folder is in its place) stops the command; the CSV
    // is not written with a blanked row
    let overlays = dir.join("overlays");
    std::fs::create_dir_all(overlays.join("side.overlay.png")).unwrap();
    let csv = dir.join("k.csv");
    let o = run(&[
        os("curvature"),
        img.as_os_str(),
        os("--overlay"),
        overlays.as_os_str(),
        os("--force"),
        os("-o"),
        csv.as_os_str(),
    ]);
    code(&o, 2);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("side.overlay.png"), "{err}");
    assert!(!csv.exists());
}

/// The one `error: ` line of a run that exited 2.
#[track_caller]
fn refused(o: &Output) -> String {
    code(o, 2);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("error: "), "{err}");
    lines[0].to_string()
}

/// Options and files that would size an allocation past reason are refused before any work,
/// with the value, the limit and why: a profile band of 1e15 px, a sweep frame over the
/// pixel limit, a `field.csv` whose few rows span a grid of millions of points.
#[test]
fn options_and_files_that_size_an_allocation_are_bounded() {
    let dir = scratch("allocation-bounds");
    let frames = dir.join("frames");
    code(
        &run(&[
            os("synth"),
            os("--width"),
            os("64"),
            os("--height"),
            os("48"),
            os("-o"),
            frames.as_os_str(),
        ]),
        0,
    );
    let c = dir.join("c");
    code(
        &run(&[
            os("correlate"),
            frames.join("ref.tif").as_os_str(),
            frames.join("def.tif").as_os_str(),
            os("-o"),
            c.as_os_str(),
            os("--formats"),
            os("csv"),
        ]),
        0,
    );
    let field = c.join("field.csv");
    let t = std::time::Instant::now();
    let line = refused(&run(&[
        os("profile"),
        field.as_os_str(),
        os("--from"),
        os("0,0"),
        os("--to"),
        os("40,30"),
        os("--width"),
        os("1e15"),
    ]));
    assert!(
        line.contains("band 1000000000000000 px wide")
            && line.contains("over the limit of 10000000"),
        "{line}"
    );
    assert!(
        t.elapsed().as_secs_f64() < 5.0,
        "the profile ran before refusing"
    );
    let line = refused(&run(&[
        os("sweep"),
        os("--quick"),
        os("--size"),
        os("10000x10000"),
        os("-o"),
        dir.join("sweep").as_os_str(),
    ]));
    assert!(
        line.contains("10000x10000")
            && line.contains("100.0 megapixels is over the limit of 50 megapixels")
            && line.contains("--max-megapixels"),
        "{line}"
    );
    assert!(!dir.join("sweep").exists());
    // three rows whose common step is 1 px, spanning 20001 x 20001 grid points
    let header = std::fs::read_to_string(&field)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    let sparse = dir.join("sparse.csv");
    let row = |x: u32, y: u32| format!("{x},{y},0,0,0,0,0,1,1,ok,0.01,0.01,1e-4,1e-4,1e-4,15\n");
    std::fs::write(
        &sparse,
        format!("{header}\n{}{}{}", row(0, 0), row(1, 0), row(20000, 20000)),
    )
    .unwrap();
    let out = dir.join("strain");
    let t = std::time::Instant::now();
    let o = run(&[os("strain"), sparse.as_os_str(), os("-o"), out.as_os_str()]);
    let line = refused(&o);
    assert!(
        line.contains("sparse.csv")
            && line.contains("20001 x 20001 points for 3 rows")
            && line.contains("at most 16 grid points per row"),
        "{line}"
    );
    assert!(t.elapsed().as_secs_f64() < 5.0);
    assert!(!out.exists());
}
