//! The physical floor of IC-GN on this machine: the flops of one iteration per subset pixel,
//! counted from the code (`correlate::simd::first_order::FLOPS_PER_PIXEL`), against the machine's measured
//! single-core flop rate (a loop of independent fused multiply-adds in the variant's vectors),
//! and the ratio of the measured IC-GN time to that floor, for every instruction set the CPU
//! runs.
//!
//! `cargo bench --bench floor` prints the table. Times are minima over repeats (robust to a busy
//! machine), one thread.

#[path = "common/workload.rs"]
mod workload;

use dicurve::correlate::icgn::first_order::{solve, Stopping};
use dicurve::correlate::simd::first_order::FLOPS_PER_PIXEL;
use dicurve::correlate::subset::{Reference, Subset};
use dicurve::field::Warp;
use dicurve::image::interp::{BSpline, Kernel};
use dicurve::image::smooth::gaussian;
use dicurve::simd::{Isa, Lanes, WithLanes};
use std::hint::black_box;
use std::time::Instant;

/// Independent FMA chains (12 of them) over `n` rounds in the variant's vectors, written once
/// over [`Lanes`]: (flops, seconds).
struct FmaLoop(usize);

impl WithLanes for FmaLoop {
    type Output = (f64, f64);
    #[inline(always)]
    fn run<L: Lanes>(self, l: L) -> (f64, f64) {
        let (m, c) = (l.splat(0.999_999), l.splat(1e-7));
        let mut acc = [l.splat(1.0); 12];
        let t = Instant::now();
        for _ in 0..self.0 {
            for a in acc.iter_mut() {
                *a = l.fma(*a, m, c);
            }
        }
        let secs = t.elapsed().as_secs_f64();
        let mut out = [0f32; 16];
        for a in acc {
            // SAFETY: `out` holds 16 >= W floats.
            unsafe { l.store(out.as_mut_ptr(), a) };
            black_box(out);
        }
        ((self.0 * 12 * L::W * 2) as f64, secs)
    }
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
    println!(
        "IC-GN floor, one thread: {} points of a 600 x 400 frame (subset 15, 0.4 %/1.2 % strain, 0.5 % noise); flops per subset pixel and iteration, counted from the code: {}",
        pts.len(),
        FLOPS_PER_PIXEL
    );
    println!("| simd | FMA loop GFLOP/s | floor ns/pixel-iteration | measured ns | measured / floor | achieved GFLOP/s (% of loop) | iterations/point | load us/point | load + IC-GN us/point |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for isa in Isa::available() {
        let mut s = Subset::with_isa(7, isa);
        // (as `correlate` on the cubic spline: no f64 copies)
        s.f64_copies = false;
        let (mut best_load, mut best_all) = (f64::INFINITY, f64::INFINITY);
        let mut iters = 0;
        // (the scalar variant runs fused multiply-adds in software on x86-64: fewer repeats)
        let repeats = if isa == Isa::Scalar { 2 } else { 15 };
        for _ in 0..repeats {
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
        let rounds = if isa == Isa::Scalar {
            2_000_000
        } else {
            20_000_000
        };
        let mut rate = 0.0f64;
        for _ in 0..7 {
            let (f, t) = isa.run(FmaLoop(rounds));
            rate = rate.max(f / t);
        }
        let n = pts.len() as f64;
        let pixels = (iters as f64) * 225.0;
        let per_px = (best_all - best_load) / pixels;
        let floor = FLOPS_PER_PIXEL as f64 / rate;
        println!(
            "| {} ({} lanes) | {:.1} | {:.3} | {:.3} | {:.1} | {:.1} ({:.0} %) | {:.2} | {:.2} | {:.2} |",
            isa,
            isa.lanes(),
            rate * 1e-9,
            floor * 1e9,
            per_px * 1e9,
            per_px / floor,
            FLOPS_PER_PIXEL as f64 / per_px * 1e-9,
            100.0 * floor / per_px,
            iters as f64 / n,
            best_load / n * 1e6,
            best_all / n * 1e6
        );
    }
}
