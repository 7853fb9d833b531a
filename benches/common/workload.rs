//! The fixed correlation workload of `benches/floor.rs` and `examples/work.rs`: a 600 x 400
//! speckle pair under 0.4 % / 1.2 % uniform strain about (300, 200) plus a (0.3, −0.2) px
//! shift, 0.5 % noise, 2 x 2 supersampling.

#![allow(dead_code)]

use dicurve::synth::{Deformation, SpeckleCase};

/// The workload's case (render it with [`SpeckleCase::render`]).
pub fn workload() -> SpeckleCase {
    let mut case = SpeckleCase::new(
        600,
        400,
        Deformation::uniform_strain(0.004, 0.012, [0.3, -0.2], [300.0, 200.0]),
    );
    case.noise = 0.005;
    case.supersample = 2;
    case
}
