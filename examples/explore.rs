use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let w: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(400);
    let h: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(300);
    let sigma: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(2.0);
    for &(u, v) in &[
        (0.0, 0.0),
        (0.1, 0.0),
        (0.2, 0.1),
        (0.3, 0.3),
        (0.5, 0.5),
        (0.7, 0.2),
        (0.9, 0.9),
    ] {
        let mut case = SpeckleCase::new(w, h, Deformation::translation(u, v));
        case.speckle = SpeckleParams {
            sigma,
            ..Default::default()
        };
        let noise: f64 = std::env::var("NOISE")
            .map(|m| m.parse().unwrap())
            .unwrap_or(0.0);
        let (clean, _) = case.render().unwrap();
        case.noise = noise;
        let t = Instant::now();
        let (r, d) = case.render().unwrap();
        let tr = t.elapsed().as_secs_f64();
        let mut o = CorrelateOptions::default();
        if let Ok(t) = std::env::var("TOL") {
            o.tolerance = t.parse().unwrap();
        }
        if std::env::var("QUINTIC").is_ok() {
            o.kernel = dicurve::interp::Kernel::QuinticBSpline;
        }
        if let Ok(t) = std::env::var("PRE") {
            o.prefilter_sigma = t.parse().unwrap();
        }
        if let Ok(t) = std::env::var("SUBSET") {
            o.subset = t.parse().unwrap();
        }
        let c = correlate(&r, &d, &o, None, None).unwrap();
        let margin: usize = std::env::var("MARGIN")
            .map(|m| m.parse().unwrap())
            .unwrap_or(0);
        let g = c.field.grid;
        let ok: Vec<_> = c
            .field
            .points
            .iter()
            .enumerate()
            .filter(|(k, p)| {
                let (x, y) = g.position_of(*k);
                p.is_ok() && x >= margin && y >= margin && x + margin < w && y + margin < h
            })
            .map(|(_, p)| p)
            .collect();
        let n = ok.len() as f64;
        let mu = ok.iter().map(|p| p.warp.u - u).sum::<f64>() / n;
        let mv = ok.iter().map(|p| p.warp.v - v).sum::<f64>() / n;
        let su = (ok.iter().map(|p| (p.warp.u - u - mu).powi(2)).sum::<f64>() / n).sqrt();
        let sv = (ok.iter().map(|p| (p.warp.v - v - mv).powi(2)).sum::<f64>() / n).sqrt();
        if noise > 0.0 {
            let sp = dicurve::interp::BSpline::new(&clean, dicurve::interp::Kernel::CubicBSpline);
            let (gx, gy) = sp.gradients_at_pixels();
            let hs = 7usize;
            let mut ratios = vec![];
            for (k, p) in c.field.points.iter().enumerate() {
                if !p.is_ok() {
                    continue;
                }
                let (x, y) = g.position_of(k);
                let (mut ex, mut ey) = (0.0, 0.0);
                for yy in y - hs..=y + hs {
                    for xx in x - hs..=x + hs {
                        ex += (gx[yy * w + xx] as f64).powi(2);
                        ey += (gy[yy * w + xx] as f64).powi(2);
                    }
                }
                ratios.push((
                    (p.warp.u - u) / (2f64.sqrt() * noise / ex.sqrt()),
                    (p.warp.v - v) / (2f64.sqrt() * noise / ey.sqrt()),
                ));
            }
            let n = ratios.len() as f64;
            let rs = (ratios.iter().map(|r| r.0 * r.0).sum::<f64>() / n).sqrt();
            let rv = (ratios.iter().map(|r| r.1 * r.1).sum::<f64>() / n).sqrt();
            println!("noise ratio rms u {rs:.3} v {rv:.3}");
        }
        let it = ok.iter().map(|p| p.iterations as f64).sum::<f64>() / n;
        println!("{}", counts(&c));
        println!("shift ({u},{v}) valid {}/{} bias ({mu:.5},{mv:.5}) std ({su:.5},{sv:.5}) iters {it:.2} render {tr:.2}s corr {:.3}s pre {:.3} solve {:.3} guess_cpu {:.3} icgn_cpu {:.3} seeds {}",
            ok.len(), c.field.points.len(), c.timings.total_s, c.timings.prefilter_s, c.timings.solve_s, c.timings.guess_cpu_s, c.timings.icgn_cpu_s, c.stats.seeds_tried);
    }
}
#[allow(dead_code)]
fn counts(c: &dicurve::correlate::Correlation) -> String {
    c.field
        .status_counts()
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(s, n)| format!("{}:{n}", s.name()))
        .collect::<Vec<_>>()
        .join(" ")
}
