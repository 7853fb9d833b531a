use dicurve::interp::{BSpline, Kernel};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};
fn main() {
    for &sigma in &[0.8, 1.5, 2.0, 2.5, 3.5] {
        for &ss in &[1usize, 4] {
            let mut case = SpeckleCase::new(200, 200, Deformation::translation(0.5, 0.5));
            case.supersample = ss;
            case.speckle = SpeckleParams {
                sigma,
                ..Default::default()
            };
            let (r, d) = case.render().unwrap();
            for k in [Kernel::CubicBSpline, Kernel::QuinticBSpline] {
                let s = BSpline::new(&d, k);
                let (mut e2, mut g2, mut n) = (0.0, 0.0, 0.0);
                for j in 20..180 {
                    for i in 20..180 {
                        let v = s.value(i as f64 + 0.5, j as f64 + 0.5).unwrap();
                        let f = r.get(i, j).unwrap() as f64;
                        e2 += (v - f).powi(2);
                        let gx = (r.get(i + 1, j).unwrap() - r.get(i - 1, j).unwrap()) as f64 * 0.5;
                        g2 += gx * gx;
                        n += 1.0;
                    }
                }
                println!("sigma {sigma} ss {ss} {k:?}: rms interp err {:.2e}  rms grad {:.3e} ratio {:.3e}", (e2/n).sqrt(), (g2/n).sqrt(), (e2/g2).sqrt());
            }
        }
    }
}
