//! Side-view curvature timing: one full-size (1624 x 1224) synthetic view, 1 % noise, 14-bit,
//! measured 20 times; prints median, min and max in ms.

#[path = "../tests/common/frames.rs"]
mod frames;

use dicurve::curvature::{measure_side_view, CurvatureOptions};
use dicurve::synth::{add_noise, render_side_view, SideViewParams};
use frames::to_14_bit;
use std::time::Instant;

fn main() {
    let p = SideViewParams::default();
    let mut img = render_side_view(&p).expect("render");
    add_noise(&mut img, 0.01, 1).expect("noise");
    let img = to_14_bit(&img);
    let opts = CurvatureOptions::default();
    let runs = 20;
    let mut ms = Vec::with_capacity(runs);
    let mut kappa = 0.0;
    for _ in 0..runs {
        let t0 = Instant::now();
        let m = measure_side_view(&img, &opts).expect("measure");
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        kappa = m.curvature_per_px;
    }
    ms.sort_by(|a, b| a.total_cmp(b));
    println!(
        "measure_side_view, {} x {} px, {runs} runs",
        p.width, p.height
    );
    println!("  median {:8.2} ms", ms[runs / 2]);
    println!("  min    {:8.2} ms", ms[0]);
    println!("  max    {:8.2} ms", ms[runs - 1]);
    println!("  (κ = {kappa:.6e} /px, truth {:.6e})", p.curvature);
}
