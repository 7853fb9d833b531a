//! The physical floor of IC-GN on this machine: the flops of one iteration per subset pixel,
//! counted from the code (`correlate::simd::first_order::FLOPS_PER_PIXEL`), against the machine's measured
//! single-core flop rate (a loop of independent fused multiply-adds in the widest vectors the
//! CPU runs), and the ratio of the measured IC-GN time to that floor.
//!
//! `cargo bench --bench floor` prints the table. Times are minima over repeats (robust to a busy
//! machine), one thread.

#[path = "common/workload.rs"]
mod workload;

use dicurve::correlate::icgn::first_order::{solve, Stopping};
use dicurve::correlate::subset::{Reference, Subset};
use dicurve::field::Warp;
use dicurve::image::interp::{BSpline, Kernel};
use dicurve::image::smooth::gaussian;
use std::hint::black_box;
use std::time::Instant;

/// Independent FMA chains over `n` rounds; returns (flops, seconds, vector width in f32 lanes).
fn fma_rate(n: usize) -> (f64, f64, usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F is available.
            let (f, t) = unsafe { fma512(n) };
            return (f, t, 16);
        }
        if std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: FMA (and AVX) are available.
            let (f, t) = unsafe { fma256(n) };
            return (f, t, 8);
        }
    }
    let mut acc = [1.0f32; 8];
    let t = Instant::now();
    for _ in 0..n {
        for a in acc.iter_mut() {
            *a = a.mul_add(0.999_999, 1e-7);
        }
    }
    black_box(acc);
    ((n * 8 * 2) as f64, t.elapsed().as_secs_f64(), 1)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fma512(n: usize) -> (f64, f64) {
    use std::arch::x86_64::*;
    let (m, c) = (_mm512_set1_ps(0.999_999), _mm512_set1_ps(1e-7));
    let mut acc = [_mm512_set1_ps(1.0); 12];
    let t = Instant::now();
    for _ in 0..n {
        for a in acc.iter_mut() {
            *a = _mm512_fmadd_ps(*a, m, c);
        }
    }
    let s = acc.iter().fold(0.0, |s, &a| s + _mm512_reduce_add_ps(a));
    black_box(s);
    ((n * 12 * 16 * 2) as f64, t.elapsed().as_secs_f64())
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fma256(n: usize) -> (f64, f64) {
    use std::arch::x86_64::*;
    let (m, c) = (_mm256_set1_ps(0.999_999), _mm256_set1_ps(1e-7));
    let mut acc = [_mm256_set1_ps(1.0); 12];
    let t = Instant::now();
    for _ in 0..n {
        for a in acc.iter_mut() {
            *a = _mm256_fmadd_ps(*a, m, c);
        }
    }
    let mut out = [0f32; 8];
    for a in acc {
        // SAFETY: `out` holds 8 floats.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), a) };
        black_box(out);
    }
    ((n * 12 * 8 * 2) as f64, t.elapsed().as_secs_f64())
}

fn main() {
    let case = workload::workload();
    let (r, d) = case.render().expect("render");
    let (r, d) = (gaussian(&r, 0.7), gaussian(&d, 0.7));
    let rs = BSpline::new(&r, Kernel::CubicBSpline);
    let (fx, fy) = rs.gradients_at_pixels();
    let ds = BSpline::new(&d, Kernel::CubicBSpline);
    let refs = Reference {
        width: r.width(),
        height: r.height(),
        f: r.data(),
        fx: &fx,
        fy: &fy,
    };
    let stop = Stopping {
        tolerance: 1e-3,
        max_iterations: 30,
        min_zncc: 0.9,
    };
    let pts: Vec<(usize, usize, Warp)> = (20..380)
        .step_by(7)
        .flat_map(|y| (20..580).step_by(7).map(move |x| (x, y)))
        .map(|(x, y)| {
            let [u, v] = case.deformation.displacement(x as f64, y as f64);
            // a guess 0.05 px off, as propagation from a neighbour gives
            (x, y, Warp::translation(u + 0.05, v - 0.05))
        })
        .collect();
    let mut s = Subset::new(7);
    let (mut best_load, mut best_all) = (f64::INFINITY, f64::INFINITY);
    let mut iters = 0;
    for _ in 0..15 {
        let t = Instant::now();
        for &(x, y, _) in &pts {
            s.load(&refs, x, y, 1e-5).expect("textured");
        }
        best_load = best_load.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        iters = 0;
        for &(x, y, p0) in &pts {
            s.load(&refs, x, y, 1e-5).expect("textured");
            iters += solve(&s, &ds, p0, &stop).iterations;
        }
        best_all = best_all.min(t.elapsed().as_secs_f64());
    }
    let (mut rate, mut lanes) = (0.0f64, 1);
    for _ in 0..7 {
        let (f, t, l) = fma_rate(20_000_000);
        rate = rate.max(f / t);
        lanes = l;
    }
    let n = pts.len() as f64;
    let pixels = (iters as f64) * 225.0;
    let per_px = (best_all - best_load) / pixels;
    let (flops, simd) = (
        dicurve::correlate::simd::first_order::FLOPS_PER_PIXEL as f64,
        dicurve::simd::Isa::best() != dicurve::simd::Isa::Scalar,
    );
    let floor = flops / rate;
    println!(
        "IC-GN floor, one thread: {} points of a 600 x 400 frame (subset 15, 0.4 %/1.2 % strain, 0.5 % noise), {:.2} iterations/point",
        pts.len(),
        iters as f64 / n
    );
    println!("| quantity | value |");
    println!("|---|---|");
    println!(
        "| FMA loop ({lanes} f32 lanes, 12 chains) | {:.1} GFLOP/s |",
        rate * 1e-9
    );
    println!(
        "| flops per subset pixel per iteration (counted{}) | {flops:.0} |",
        if simd {
            ", AVX-512 pass"
        } else {
            "; this CPU runs the scalar pass"
        }
    );
    println!("| floor per pixel-iteration | {:.2} ns |", floor * 1e9);
    println!(
        "| measured IC-GN per pixel-iteration | {:.2} ns |",
        per_px * 1e9
    );
    println!("| ratio measured / floor | {:.1} |", per_px / floor);
    println!(
        "| achieved | {:.1} GFLOP/s ({:.0} % of the FMA loop) |",
        flops / per_px * 1e-9,
        100.0 * floor / per_px
    );
    println!(
        "| reference-subset load | {:.2} us/point |",
        best_load / n * 1e6
    );
    println!("| load + IC-GN | {:.2} us/point |", best_all / n * 1e6);
}
