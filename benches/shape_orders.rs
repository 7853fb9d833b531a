//! Correlation time by shape-function order (issue 37): the 2000 x 501 DIC Challenge 2.0
//! displacement star (`Deformation::challenge_star`, dense speckle, 1 % noise, the centre-line
//! grid of `metrology::resolution::star_options`) at the defaults and at 41 px with orders 2–4
//! (no pre-filter, fixed subsets: the best-resolution settings), and a full 1624 x 1224 frame
//! (0.4 %/1.2 % strain + shift, 0.5 % noise, as `benches/stages.rs`) at 15 px first order and
//! 31 px orders 2–4 (fixed subsets), with the ratio of each to the first order.
//!
//! `cargo bench --bench shape_orders` prints one row per setting: the median, min and max of
//! the correlation time (`Timings::total_s`) over runs taken in alternation with the other
//! settings of the same frame (so that a drift of a shared machine's speed spreads over all of
//! them), after one warm-up run each. Kernel: the fastest this CPU runs (or `DICURVE_SIMD`,
//! e.g. `scalar`); `DICURVE_BENCH_RUNS` sets the runs (default 5); `DICURVE_BENCH_ONLY=star`
//! or `frame` runs one of the two frames, `DICURVE_BENCH_SETTING=order 4` only the settings
//! whose name contains it (for a profile).

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::image::Image;
use dicurve::metrology::resolution::star_options;
use dicurve::simd::Isa;
use dicurve::synth::{add_noise, Deformation, SpeckleCase};
use std::hint::black_box;

/// One row of the table.
struct Setting {
    name: &'static str,
    subset: usize,
    order: u8,
    /// Fixed subset (no growth), or the default growth.
    fixed: bool,
    /// The pre-filter σ (px), or the default (chosen from the frame).
    prefilter: Option<f64>,
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn options(s: &Setting, isa: Isa) -> CorrelateOptions {
    CorrelateOptions {
        subset: s.subset,
        max_subset: s.fixed.then_some(s.subset),
        shape_order: s.order,
        prefilter_sigma: s.prefilter.or(CorrelateOptions::DEFAULT.prefilter_sigma),
        simd: Some(isa),
        ..CorrelateOptions::DEFAULT
    }
}

/// Times every setting on the pair `runs` times in alternation and prints the table; the
/// first setting is the reference of the ratio column.
fn table(
    title: &str,
    pair: &(Image, Image),
    settings: &[Setting],
    star: Option<&Deformation>,
    isa: Isa,
    runs: usize,
) {
    let (r, d) = pair;
    let filter = std::env::var("DICURVE_BENCH_SETTING").unwrap_or_default();
    let settings: Vec<&Setting> = settings
        .iter()
        .filter(|s| s.name.contains(&filter))
        .collect();
    let opts: Vec<CorrelateOptions> = settings
        .iter()
        .map(|s| {
            let o = options(s, isa);
            match star {
                Some(st) => star_options(&o, st, r.width(), r.height(), usize::MAX).expect("star"),
                None => o,
            }
        })
        .collect();
    let mut times = vec![Vec::new(); settings.len()];
    let mut info = vec![(0usize, 0.0f64, 0.0f64); settings.len()];
    for (k, o) in opts.iter().enumerate() {
        let c = correlate(r, d, o, None, None).expect("correlate");
        let n = c.field.points.len();
        info[k] = (
            n,
            c.stats.iterations as f64 / n as f64,
            100.0 * c.field.valid_count() as f64 / n as f64,
        );
        black_box(c);
        eprintln!("  warm-up {}: {} points", settings[k].name, n);
    }
    for run in 0..runs {
        // (which setting goes first rotates too)
        for i in 0..settings.len() {
            let k = (i + run) % settings.len();
            let c = correlate(r, d, &opts[k], None, None).expect("correlate");
            times[k].push(c.timings.total_s);
        }
        eprintln!("  run {}/{runs}", run + 1);
    }
    println!();
    println!("{title}; kernel {isa}, {runs} alternating runs");
    println!("| setting | points | iters/pt | valid % | median s | min s | max s | / first row |");
    println!("|---|---|---|---|---|---|---|---|");
    let m0 = median(&times[0]);
    for (k, s) in settings.iter().enumerate() {
        let t = &times[k];
        let (n, it, valid) = info[k];
        println!(
            "| {} | {n} | {it:.2} | {valid:.2} | {:.3} | {:.3} | {:.3} | {:.2} |",
            s.name,
            median(t),
            t.iter().copied().fold(f64::INFINITY, f64::min),
            t.iter().copied().fold(0.0, f64::max),
            median(t) / m0
        );
    }
}

fn main() {
    let isa: Isa = std::env::var("DICURVE_SIMD")
        .ok()
        .map_or_else(Isa::best, |s| s.parse().expect("DICURVE_SIMD"));
    let runs: usize = std::env::var("DICURVE_BENCH_RUNS")
        .ok()
        .map_or(5, |s| s.parse().expect("DICURVE_BENCH_RUNS"));
    let only = std::env::var("DICURVE_BENCH_ONLY").unwrap_or_default();
    println!(
        "dicurve correlation time by shape order; rayon threads: {}",
        rayon::current_num_threads()
    );
    if only.is_empty() || only == "star" {
        let star = Deformation::challenge_star(false);
        let mut case = SpeckleCase::new(2000, 501, star.clone());
        case.speckle.seed = 1;
        let (mut r, mut d) = case.render().expect("render");
        add_noise(&mut r, 0.01, 101).expect("noise");
        add_noise(&mut d, 0.01, 201).expect("noise");
        let settings = [
            Setting {
                name: "defaults (15 px, order 1, growth)",
                subset: 15,
                order: 1,
                fixed: false,
                prefilter: None,
            },
            Setting {
                name: "41 px, order 2, no pre-filter",
                subset: 41,
                order: 2,
                fixed: true,
                prefilter: Some(0.0),
            },
            Setting {
                name: "41 px, order 3, no pre-filter",
                subset: 41,
                order: 3,
                fixed: true,
                prefilter: Some(0.0),
            },
            Setting {
                name: "41 px, order 4, no pre-filter",
                subset: 41,
                order: 4,
                fixed: true,
                prefilter: Some(0.0),
            },
        ];
        table(
            "2000 x 501 displacement star, dense speckle, 1 % noise, centre-line grid",
            &(r, d),
            &settings,
            Some(&star),
            isa,
            runs,
        );
    }
    if only.is_empty() || only == "frame" {
        let (w, h) = (1624usize, 1224usize);
        let (cx, cy) = (0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0));
        let mut case = SpeckleCase::new(
            w,
            h,
            Deformation::uniform_strain(0.004, 0.012, [0.37, -0.21], [cx, cy]),
        );
        case.noise = 0.005;
        let pair = case.render().expect("render");
        let settings = [
            Setting {
                name: "15 px, order 1",
                subset: 15,
                order: 1,
                fixed: true,
                prefilter: None,
            },
            Setting {
                name: "31 px, order 2",
                subset: 31,
                order: 2,
                fixed: true,
                prefilter: None,
            },
            Setting {
                name: "31 px, order 3",
                subset: 31,
                order: 3,
                fixed: true,
                prefilter: None,
            },
            Setting {
                name: "31 px, order 4",
                subset: 31,
                order: 4,
                fixed: true,
                prefilter: None,
            },
        ];
        table(
            "1624 x 1224 frame, 0.4 %/1.2 % strain + shift, 0.5 % noise, step 7",
            &pair,
            &settings,
            None,
            isa,
            runs,
        );
    }
}
