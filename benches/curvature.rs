//! Side-view curvature timing: full-size (1624 x 1224) synthetic views, 1 % noise, 14-bit, each
//! measured 20 times (chord, dome, circle fit and κ(s) along the arc, as `measure_side_view`
//! returns them); prints median, min and max in ms per view.
//!
//! Views: the default arc (R 2000 px); a stiffened strip (arcs joined by straight segments) with
//! a bright lead from the clamp out of the frame (the thin-part opening has work to do); a 30 %
//! lighting gradient with blur σ 2 px.

#[path = "../tests/common/frames.rs"]
mod frames;

use dicurve::curvature::{measure_side_view, CurvatureOptions};
use dicurve::synth::{add_noise, render_side_view, KappaPiece, SideViewParams, Wire};
use frames::to_14_bit;
use std::time::Instant;

fn main() {
    let arc = SideViewParams::default();
    let mut stiffened = SideViewParams {
        kappa_pieces: vec![
            KappaPiece::constant(250.0, 1.0 / 500.0),
            KappaPiece::constant(200.0, 0.0),
            KappaPiece::constant(300.0, 1.0 / 350.0),
            KappaPiece::constant(200.0, 0.0),
            KappaPiece::constant(425.0, 1.0 / 500.0),
        ],
        ..Default::default()
    };
    let root = stiffened.truth().expect("truth").root;
    stiffened.wire = Some(Wire {
        from: [root[0] - 60.0, root[1]],
        to: [root[0] - 200.0, 1300.0],
        width: 3.0,
        level: 0.6,
    });
    let uneven = SideViewParams {
        illumination_gradient: 0.3,
        illumination_angle_deg: 45.0,
        edge_blur: 2.0,
        ..Default::default()
    };
    let opts = CurvatureOptions::default();
    let runs = 20;
    println!(
        "measure_side_view (with κ(s), window {} px), {} x {} px, {runs} runs each",
        opts.kappa_window_px, arc.width, arc.height
    );
    println!(
        "  {:<34} {:>9} {:>9} {:>9} {:>8}",
        "view", "median ms", "min ms", "max ms", "κ(s) pts"
    );
    for (name, p) in [
        ("arc R 2000 px", &arc),
        ("stiffened strip + lead from clamp", &stiffened),
        ("30 % gradient + blur σ 2 px", &uneven),
    ] {
        let mut img = render_side_view(p).expect("render");
        add_noise(&mut img, 0.01, 1).expect("noise");
        let img = to_14_bit(&img);
        let mut ms = Vec::with_capacity(runs);
        let mut points = 0;
        for _ in 0..runs {
            let t0 = Instant::now();
            let m = measure_side_view(&img, &opts).expect("measure");
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
            points = m.kappa_profile_per_px.len();
        }
        ms.sort_by(|a, b| a.total_cmp(b));
        println!(
            "  {name:<34} {:>9.2} {:>9.2} {:>9.2} {points:>8}",
            ms[runs / 2],
            ms[0],
            ms[runs - 1]
        );
    }
}
