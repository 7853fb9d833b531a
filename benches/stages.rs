//! Stage timings on full camera-size frames (1624 x 1224): decoding and synthetic rendering.
//!
//! `cargo bench --bench stages` prints, per stage, the median, min and max wall time over
//! repeated runs (after one warm-up run), and the ratio of dicurve's decode to plain
//! `image::load_from_memory` on the same 16-bit TIFF.

use dicurve::image::{decode, encode, quantise, DepthOverride, OutputFormat};
use dicurve::synth::{render, Deformation, SpeckleCase};
use std::hint::black_box;
use std::time::Instant;

const WIDTH: usize = 1624;
const HEIGHT: usize = 1224;

/// Times `f` once for warm-up and then `runs` times; returns the times in ms, sorted.
fn time_runs<T>(runs: usize, mut f: impl FnMut() -> T) -> Vec<f64> {
    black_box(f());
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = Instant::now();
            black_box(f());
            t0.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

fn row(name: &str, t: &[f64]) {
    println!(
        "{name:<52} {:>5} {:>10.2} {:>10.2} {:>10.2}",
        t.len(),
        median(t),
        t[0],
        t[t.len() - 1]
    );
}

fn main() {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "dicurve stage timings, {WIDTH} x {HEIGHT} px; machine threads: {threads}, rayon threads: {}",
        rayon::current_num_threads()
    );
    println!(
        "{:<52} {:>5} {:>10} {:>10} {:>10}",
        "stage", "runs", "median ms", "min ms", "max ms"
    );

    // Rendering: 2 % strain in x, 1 % in y, plus a sub-pixel shift, 4 x 4 supersampling.
    let (cx, cy) = (0.5 * (WIDTH as f64 - 1.0), 0.5 * (HEIGHT as f64 - 1.0));
    let field = Deformation::uniform_strain(0.02, 0.01, [0.37, -0.21], [cx, cy]);
    let case = SpeckleCase::new(WIDTH, HEIGHT, field.clone());
    let t0 = Instant::now();
    let pattern = case.pattern().expect("pattern");
    let pattern_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut last = None;
    let t_render = time_runs(3, || {
        last = Some(render(&pattern, &field, WIDTH, HEIGHT, 4).expect("render"));
    });
    row(
        "render deformed speckle (2 % strain + shift, 4x4)",
        &t_render,
    );
    let rot = Deformation::rotation(2.0, [0.37, -0.21], [cx, cy]);
    let rot_pattern = SpeckleCase::new(WIDTH, HEIGHT, rot.clone())
        .pattern()
        .expect("pattern");
    let t_render_rot = time_runs(3, || {
        render(&rot_pattern, &rot, WIDTH, HEIGHT, 4).expect("render")
    });
    row("render rotated speckle (2 deg + shift, 4x4)", &t_render_rot);

    // Decoding the rendered frame stored as a 16-bit TIFF.
    let img = last.expect("rendered image");
    let tif16 = encode(
        &quantise(&img, 16, false).expect("quantise"),
        OutputFormat::Tiff,
        None,
    )
    .expect("encode");
    let t_image = time_runs(21, || {
        image::load_from_memory(&tif16).expect("image crate decode")
    });
    row("decode 16-bit TIFF: image::load_from_memory", &t_image);
    let t_dicurve = time_runs(21, || {
        decode("bench.tif", &tif16, DepthOverride::Auto).expect("dicurve decode")
    });
    row(
        "decode 16-bit TIFF: dicurve::image::decode (f32)",
        &t_dicurve,
    );
    // The same data as 14-bit codes, as-is (with MaxSampleValue) and MSB-aligned (values).
    let tif14 = encode(
        &quantise(&img, 14, false).expect("quantise"),
        OutputFormat::Tiff,
        Some(16383),
    )
    .expect("encode");
    let t14 = time_runs(21, || {
        decode("bench14.tif", &tif14, DepthOverride::Auto).expect("dicurve decode")
    });
    row("decode 14-bit as-is TIFF: dicurve::image::decode", &t14);
    let tif14m = encode(
        &quantise(&img, 14, true).expect("quantise"),
        OutputFormat::Tiff,
        None,
    )
    .expect("encode");
    let t14m = time_runs(21, || {
        decode("bench14m.tif", &tif14m, DepthOverride::Auto).expect("dicurve decode")
    });
    row("decode 14-bit MSB TIFF: dicurve::image::decode", &t14m);

    println!();
    println!(
        "decode ratio dicurve / image::load_from_memory (medians): {:.2}",
        median(&t_dicurve) / median(&t_image)
    );
    println!(
        "(pattern of {} blobs built in {pattern_ms:.1} ms; TIFF {} bytes)",
        pattern.blobs().len(),
        tif16.len()
    );
}
