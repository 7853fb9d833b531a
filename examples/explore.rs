use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let w: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(400);
    let h: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(300);
    let sigma: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(2.0);
    for &(u, v) in &[(0.0, 0.0), (0.1, 0.0), (0.2, 0.1), (0.3, 0.3), (0.5, 0.5), (0.7, 0.2), (0.9, 0.9)] {
        let mut case = SpeckleCase::new(w, h, Deformation::translation(u, v));
        case.speckle = SpeckleParams { sigma, ..Default::default() };
        let t = Instant::now();
        let (r, d) = case.render().unwrap();
        let tr = t.elapsed().as_secs_f64();
        let mut o = CorrelateOptions::default();
        if let Ok(t) = std::env::var("TOL") { o.tolerance = t.parse().unwrap(); }
        if std::env::var("QUINTIC").is_ok() { o.kernel = dicurve::interp::Kernel::QuinticBSpline; }
        if let Ok(t) = std::env::var("SUBSET") { o.subset = t.parse().unwrap(); }
        let c = correlate(&r, &d, &o, None, None).unwrap();
        let ok: Vec<_> = c.field.points.iter().filter(|p| p.is_ok()).collect();
        let n = ok.len() as f64;
        let mu = ok.iter().map(|p| p.warp.u - u).sum::<f64>() / n;
        let mv = ok.iter().map(|p| p.warp.v - v).sum::<f64>() / n;
        let su = (ok.iter().map(|p| (p.warp.u - u - mu).powi(2)).sum::<f64>() / n).sqrt();
        let sv = (ok.iter().map(|p| (p.warp.v - v - mv).powi(2)).sum::<f64>() / n).sqrt();
        let it = ok.iter().map(|p| p.iterations as f64).sum::<f64>() / n;
        println!("{}", counts(&c));
        println!("shift ({u},{v}) valid {}/{} bias ({mu:.5},{mv:.5}) std ({su:.5},{sv:.5}) iters {it:.2} render {tr:.2}s corr {:.3}s pre {:.3} solve {:.3} guess_cpu {:.3} icgn_cpu {:.3} seeds {}",
            ok.len(), c.field.points.len(), c.timings.total_s, c.timings.prefilter_s, c.timings.solve_s, c.timings.guess_cpu_s, c.timings.icgn_cpu_s, c.seeds_tried);
    }
}
#[allow(dead_code)]
fn counts(c: &dicurve::correlate::Correlation) -> String {
    c.field.status_counts().iter().filter(|(_, n)| *n > 0).map(|(s, n)| format!("{}:{n}", s.name())).collect::<Vec<_>>().join(" ")
}
