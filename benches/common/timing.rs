//! Wall-clock timing of the report-style benches: a closure run once to warm up and then a
//! given number of times, its times in ms sorted; the median of sorted times.

#![allow(dead_code)]

use std::hint::black_box;
use std::time::Instant;

/// Times `f` once for warm-up and then `runs` times; returns the times in ms, sorted.
pub fn time_runs<T>(runs: usize, mut f: impl FnMut() -> T) -> Vec<f64> {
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

/// The median of sorted values (the mean of the middle two for an even count).
pub fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}
