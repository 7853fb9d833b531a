//! Strain cost against correlation cost on a full camera frame (1624 x 1224 px, step 7 px:
//! about 40,000 grid points).
//!
//! `cargo bench --bench strain` builds a synthetic 40,600-point displacement field (smooth
//! field, a masked disc and 0.2 % scattered invalid points, so partial windows are exercised),
//! times the 5 x 5 cubic strain computation (median of 20 runs, all threads and one thread), and
//! times one full-frame correlation of a rendered speckle pair for the ratio.

#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::field::{Field, Grid, Point, Status, Warp};
use dicurve::rng::Rng;
use dicurve::strain::{compute_strain, StrainOptions};
use dicurve::synth::{Deformation, SpeckleCase};
use std::hint::black_box;
use std::time::Instant;

const WIDTH: usize = 1624;
const HEIGHT: usize = 1224;

/// (middle, min, max) of `runs` timed runs of `f` (ms) after a warm-up run.
fn median_ms(runs: usize, f: impl FnMut()) -> (f64, f64, f64) {
    let t = timing::time_runs(runs, f);
    (t[runs / 2], t[0], t[runs - 1])
}

fn synthetic_field() -> Field {
    let grid = Grid {
        x0: 9,
        y0: 9,
        step: 7,
        nx: 232,
        ny: 175,
    };
    let mut rng = Rng::new(7);
    let points = (0..grid.len())
        .map(|k| {
            let (x, y) = grid.position_of(k);
            let (x, y) = (x as f64, y as f64);
            let in_hole = (x - 500.0).powi(2) + (y - 600.0).powi(2) < 60.0f64.powi(2);
            if in_hole || rng.uniform() < 0.002 {
                return Point::invalid(Status::LowCorrelation);
            }
            Point {
                warp: Warp::translation(
                    0.5 + 0.004 * x + 1e-3 * (y / 80.0).sin(),
                    0.25 + 0.012 * y + 2e-3 * (x / 120.0).cos() + 0.01 * rng.normal(),
                ),
                zncc: 0.99,
                iterations: 3,
                status: Status::Ok,
                sigma_u: 0.01,
                sigma_v: 0.01,
                subset_px: 15,
            }
        })
        .collect();
    Field { grid, points }
}

fn main() {
    let threads = rayon::current_num_threads();
    let field = synthetic_field();
    let opts = StrainOptions::default();
    let s = compute_strain(&field, &opts, 15).expect("strain");
    let counts = s.status_counts();
    println!(
        "synthetic field: {} points ({} x {}), strain status {:?}",
        field.points.len(),
        field.grid.nx,
        field.grid.ny,
        counts
    );
    let (m, lo, hi) = median_ms(20, || {
        black_box(compute_strain(&field, &opts, 15).expect("strain"));
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let (m1, lo1, hi1) = one.install(|| {
        median_ms(20, || {
            black_box(compute_strain(&field, &opts, 15).expect("strain"));
        })
    });

    let (cx, cy) = (0.5 * (WIDTH as f64 - 1.0), 0.5 * (HEIGHT as f64 - 1.0));
    let mut case = SpeckleCase::new(
        WIDTH,
        HEIGHT,
        Deformation::uniform_strain(0.004, 0.012, [0.5, 0.25], [cx, cy]),
    );
    case.noise = 0.005;
    let (r, d) = case.render().expect("render");
    let copts = CorrelateOptions::default();
    let t0 = Instant::now();
    let c = correlate(&r, &d, &copts, None, None).expect("correlate");
    let corr_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t0 = Instant::now();
    let sc = compute_strain(&c.field, &opts, 15).expect("strain");
    let strain_real_ms = t0.elapsed().as_secs_f64() * 1e3;
    black_box(sc);

    println!("machine threads: {threads} (rayon)");
    println!(
        "{:<58} {:>10} {:>8} {:>8}",
        "stage", "median ms", "min ms", "max ms"
    );
    println!(
        "{:<58} {m:>10.2} {lo:>8.2} {hi:>8.2}",
        format!(
            "strain 5x5 cubic, {} points, {threads} threads (20 runs)",
            field.points.len()
        )
    );
    println!(
        "{:<58} {m1:>10.2} {lo1:>8.2} {hi1:>8.2}",
        format!(
            "strain 5x5 cubic, {} points, 1 thread (20 runs)",
            field.points.len()
        )
    );
    println!(
        "{:<58} {corr_ms:>10.1}",
        format!(
            "correlation {WIDTH}x{HEIGHT}, {} points (1 run)",
            c.field.points.len()
        )
    );
    println!(
        "{:<58} {strain_real_ms:>10.2}",
        "strain of that correlated field (1 run)"
    );
    println!(
        "strain / correlation: {:.2} % ({threads} threads), {:.2} % (strain on 1 thread); target < 5 %",
        100.0 * m / corr_ms,
        100.0 * m1 / corr_ms
    );
}
