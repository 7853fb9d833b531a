//! Fixed correlation workload for instruction counting (valgrind --tool=callgrind).
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::synth::{Deformation, SpeckleCase};
fn main() {
    let mut case = SpeckleCase::new(
        600,
        400,
        Deformation::uniform_strain(0.004, 0.012, [0.3, -0.2], [300.0, 200.0]),
    );
    case.noise = 0.005;
    case.supersample = 2;
    let (r, d) = case.render().unwrap();
    let c = correlate(&r, &d, &CorrelateOptions::default(), None, None).unwrap();
    let it: u32 = c.field.points.iter().map(|p| p.iterations).sum();
    println!(
        "valid {} of {} iterations {} stats {:?}",
        c.field.valid_count(),
        c.field.points.len(),
        it,
        c.stats
    );
}
