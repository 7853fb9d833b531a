//! Fixed correlation workload for instruction counting (valgrind --tool=callgrind).

#[path = "../benches/common/workload.rs"]
mod workload;

use dicurve::correlate::{correlate, CorrelateOptions};

fn main() {
    let (r, d) = workload::workload().render().unwrap();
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
