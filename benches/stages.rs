//! Stage timings on full camera-size frames (1624 x 1224): decoding, synthetic rendering and
//! correlation (1 and 2 threads, with the split between pre-filter, seeds and IC-GN).
//!
//! `cargo bench --bench stages` prints, per stage, the median, min and max wall time over
//! repeated runs (after one warm-up run), and the ratio of dicurve's decode to plain
//! `image::load_from_memory` on the same 16-bit TIFF.

#[path = "common/memory.rs"]
mod memory;
#[path = "common/timing.rs"]
mod timing;

use dicurve::image::{decode, encode, quantise, DepthOverride, OutputFormat};
use dicurve::synth::{render, Deformation, SpeckleCase};
use std::hint::black_box;
use std::time::Instant;
use timing::{median, time_runs};

const WIDTH: usize = 1624;
const HEIGHT: usize = 1224;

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

    correlation_bench();
}

fn correlation_bench() {
    use dicurve::correlate::{correlate, CorrelateOptions};
    use dicurve::simd::Isa;
    println!();
    let (cx, cy) = (0.5 * (WIDTH as f64 - 1.0), 0.5 * (HEIGHT as f64 - 1.0));
    let mut case = SpeckleCase::new(
        WIDTH,
        HEIGHT,
        Deformation::uniform_strain(0.004, 0.012, [0.37, -0.21], [cx, cy]),
    );
    case.noise = 0.005;
    let (r, d) = case.render().expect("render");
    // a small frame (487 x 325 px, about 3k points) cut from the same pair
    let crop = |img: &dicurve::image::Image| {
        let (w, h) = (487, 325);
        let data: Vec<f32> = (0..h)
            .flat_map(|y| img.data()[(400 + y) * WIDTH + 500..][..w].to_vec())
            .collect();
        dicurve::image::Image::new(w, h, data).expect("crop")
    };
    let (rs, ds) = (crop(&r), crop(&d));
    let before = memory::status_kb("VmHWM:");
    let base = CorrelateOptions::default();
    println!(
        "correlation, default settings (subset {}, step {}, cubic B-spline, pre-filter σ {} px), 0.4 %/1.2 % strain + shift, 0.5 % noise; each vector kernel forced",
        base.subset,
        base.step,
        base.prefilter_sigma.map_or("auto".to_string(), |s| s.to_string())
    );
    println!(
        "{:<22} {:<7} {:>7} {:>5} {:>9} {:>9} {:>9} {:>10} {:>10} {:>10} {:>9} {:>8}",
        "frame",
        "simd",
        "threads",
        "runs",
        "median s",
        "min s",
        "max s",
        "points/s",
        "prefilt s",
        "solve s",
        "iters/pt",
        "valid %"
    );
    for isa in Isa::available() {
        if isa == Isa::Scalar {
            // (the scalar variant is the portable fallback: fused multiply-adds in software on
            // x86-64, about 10x slower; tested, not benchmarked)
            continue;
        }
        for (frame, order, threads, runs, refs, defs) in [
            ("1624 x 1224", 1u8, 1usize, 5usize, &r, &d),
            ("1624 x 1224", 1, 2, 5, &r, &d),
            ("1624 x 1224, order 2", 2, 2, 5, &r, &d),
            ("487 x 325", 1, 2, 21, &rs, &ds),
        ] {
            let opts = CorrelateOptions {
                shape_order: order,
                simd: Some(isa),
                ..base.clone()
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            let mut times = Vec::new();
            let mut last = None;
            pool.install(|| {
                black_box(correlate(refs, defs, &opts, None, None).expect("correlate"));
                for _ in 0..runs {
                    let c = correlate(refs, defs, &opts, None, None).expect("correlate");
                    times.push(c.timings.clone());
                    last = Some(c);
                }
            });
            let sorted = |f: &dyn Fn(&dicurve::correlate::Timings) -> f64| {
                let mut v: Vec<f64> = times.iter().map(f).collect();
                v.sort_by(f64::total_cmp);
                v
            };
            let tot = sorted(&|t| t.total_s);
            let c = last.expect("a run");
            let n = c.field.points.len();
            println!(
                "{:<22} {:<7} {:>7} {:>5} {:>9.4} {:>9.4} {:>9.4} {:>10.0} {:>10.4} {:>10.4} {:>9.2} {:>8.2}",
                frame,
                isa.name(),
                threads,
                tot.len(),
                median(&tot),
                tot[0],
                tot[tot.len() - 1],
                n as f64 / median(&tot),
                median(&sorted(&|t| t.prefilter_s)),
                median(&sorted(&|t| t.solve_s)),
                c.stats.iterations as f64 / n as f64,
                100.0 * c.field.valid_count() as f64 / n as f64
            );
        }
    }
    // The second order against the first, run in alternation (a drift of the machine's speed
    // between the two rows above does not enter the ratio): the median of 9 pair ratios.
    println!();
    println!(
        "second-order / first-order correlation time, 1624 x 1224, 2 threads, 9 alternating pairs:"
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    for isa in Isa::available() {
        if isa == Isa::Scalar {
            continue;
        }
        let opts = |order| CorrelateOptions {
            shape_order: order,
            simd: Some(isa),
            ..base.clone()
        };
        let (o1, o2) = (opts(1), opts(2));
        let time = |o: &CorrelateOptions| {
            let c = correlate(&r, &d, o, None, None).expect("correlate");
            c.timings.total_s
        };
        let mut ratios = pool.install(|| {
            black_box(time(&o2));
            (0..9)
                .map(|k| {
                    // (which order goes first alternates too)
                    let (a, b) = if k % 2 == 0 {
                        let a = time(&o1);
                        (a, time(&o2))
                    } else {
                        let b = time(&o2);
                        (time(&o1), b)
                    };
                    b / a
                })
                .collect::<Vec<f64>>()
        });
        ratios.sort_by(f64::total_cmp);
        println!(
            "  {:<7} median {:.3}x (min {:.3}, max {:.3})",
            isa.name(),
            median(&ratios),
            ratios[0],
            ratios[ratios.len() - 1]
        );
    }
    if let (Some(b), Some(a)) = (before, memory::status_kb("VmHWM:")) {
        println!(
            "peak resident memory: {:.0} MB before correlating (renderer, frames), {:.0} MB after",
            b as f64 / 1024.0,
            a as f64 / 1024.0
        );
    }
}
