//! A sequence of frames through one `Correlator`: the reference is prepared once and every
//! frame's buffers are reused, so a long sequence costs the correlations and nothing more.
//!
//! Without arguments it synthesises a 12-frame uniaxial stretch (E_yy up to 1.2 %, 0.5 % noise)
//! and prints, per frame, the measured mean E_yy against the exact one; with arguments
//! `REF FRAME...` it correlates image files and prints each frame's mean displacement.
//!
//! `cargo run --release --example sequence [-- REF FRAME...]`

use dicurve::synth::{add_noise, render, Deformation, SpeckleParams, SpecklePattern};
use dicurve::{compute_strain, CorrelateOptions, Correlator, Frame, Image, StrainOptions};

fn main() -> dicurve::Result<()> {
    let files: Vec<String> = std::env::args().skip(1).collect();
    let opts = CorrelateOptions::default();
    if let Some((reference, frames)) = files.split_first() {
        let correlator = Correlator::new(&Frame::open(reference)?.image, &opts)?;
        for f in frames {
            let c = correlator.correlate(&Frame::open(f)?.image)?;
            let n = c.field.valid_count().max(1) as f64;
            let (u, v) = c
                .field
                .ok_points()
                .fold((0.0, 0.0), |(a, b), (_, _, p)| (a + p.warp.u, b + p.warp.v));
            println!(
                "{f}: {} of {} points, mean u {:.4} px, v {:.4} px",
                c.field.valid_count(),
                c.field.points.len(),
                u / n,
                v / n
            );
        }
        return Ok(());
    }
    let (w, h) = (400, 300);
    let pattern = SpecklePattern::random(&SpeckleParams::default(), [-30.0, -30.0, 430.0, 330.0])?;
    let stretch = |s: f64| Deformation::uniform_strain(0.0, s, [0.0, 0.0], [200.0, 150.0]);
    let frame = |s: f64, seed: u64| -> dicurve::Result<Image> {
        let mut img = render(&pattern, &stretch(s), w, h, 2)?;
        add_noise(&mut img, 0.005, seed)?;
        Ok(img)
    };
    let correlator = Correlator::new(&frame(0.0, 1)?, &opts)?;
    println!("frame  exact E_yy  measured mean E_yy  ok points");
    for k in 1..=12u64 {
        let s_yy = 0.001 * k as f64;
        let c = correlator.correlate(&frame(s_yy, 1 + k)?)?;
        let s = compute_strain(&c.field, &StrainOptions::default(), opts.subset)?;
        let ok: Vec<f64> = s
            .values
            .iter()
            .map(|e| e.eyy)
            .filter(|e| e.is_finite())
            .collect();
        let mean = ok.iter().sum::<f64>() / ok.len().max(1) as f64;
        let exact = stretch(s_yy).strain(200.0, 150.0).eyy;
        println!(
            "{k:5}  {exact:10.6}  {mean:18.6}  {:9}",
            c.field.valid_count()
        );
    }
    Ok(())
}
