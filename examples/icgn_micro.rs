//! Per-point cost of the reference-subset load and of IC-GN, one thread, min over repeats
//! (robust to a busy machine): `cargo run --release --example icgn_micro`.
use dicurve::correlate::icgn::{solve, Stopping};
use dicurve::correlate::subset::{Reference, Subset};
use dicurve::field::Warp;
use dicurve::interp::{BSpline, Kernel};
use dicurve::smooth::gaussian;
use dicurve::synth::{Deformation, SpeckleCase};
use std::time::Instant;

fn main() {
    let mut case = SpeckleCase::new(
        600,
        400,
        Deformation::uniform_strain(0.004, 0.012, [0.3, -0.2], [300.0, 200.0]),
    );
    case.noise = 0.005;
    case.supersample = 2;
    let (r, d) = case.render().unwrap();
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
    for _ in 0..9 {
        let t = Instant::now();
        for &(x, y, _) in &pts {
            s.load(&refs, x, y, 1e-5).unwrap();
        }
        best_load = best_load.min(t.elapsed().as_secs_f64());
        let t = Instant::now();
        iters = 0;
        for &(x, y, p0) in &pts {
            s.load(&refs, x, y, 1e-5).unwrap();
            iters += solve(&s, &ds, p0, &stop).iterations;
        }
        best_all = best_all.min(t.elapsed().as_secs_f64());
    }
    let n = pts.len() as f64;
    println!(
        "{} points, {:.2} iterations/point: load {:.2} us/point, load + IC-GN {:.2} us/point, IC-GN {:.1} ns/pixel/iteration",
        pts.len(),
        iters as f64 / n,
        best_load / n * 1e6,
        best_all / n * 1e6,
        (best_all - best_load) / (iters as f64 * 225.0) * 1e9
    );
}
