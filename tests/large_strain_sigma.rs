//! An uncertainty that stays honest at large strain: pairs stretched along y by λ = 1.2, 1.4
//! and 1.6 against the undeformed frame (what the `fixed` reference mode correlates), dense
//! speckle and sparse dots, 0.5 % noise, 14-bit. At such strain the warped subset no longer
//! matches its reference by noise alone (the pixel footprint and the pre-filter act in the
//! deformed frame's pixels), and the residual says so: the predicted σ is widened by it
//! (`correlate::uncertainty`, residual-aware σ). Measured per case: the RMS of (error /
//! predicted σ) of u and of v over the ok points (the truth is exact), over 4 seeds.
//!
//! Target (issue 34): 0.85–1.15 for u and v at every λ. Met since session 19, when σ was
//! taken through the warp's gradient (`correlate::uncertainty`, "Through the warp"): dense
//! 1.00–1.12 (u) and 0.99–1.08 (v), dots 1.00–1.10 and 1.02–1.12 at λ 1.0 / 1.2 / 1.4 / 1.6;
//! before it v read 1.30 / 1.45 / 1.58 (dense) and 1.25 / 1.53 / 1.78 (dots) at λ 1.2 / 1.4 / 1.6.
//! Since session 20 the deformed frame's pre-filter is matched through the warp (from a first
//! pass: these pairs have no initial field), and the deformed frame's noise is taken through
//! its own kernel: dense 1.00–1.03 (u) and 1.02–1.06 (v), dots 1.00–1.03 and 1.02–1.04.

mod common;

use common::coverage::{dense, dots, evaluate, quantise14, Pattern};
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

const W: usize = 320;
const H: usize = 256;

/// RMS of error/σ for u and v, and the ok share, of one case over `seeds`.
fn case(p: &Pattern, stretch: f64, seeds: &[u64]) -> (f64, f64, f64) {
    let centre = [0.5 * (W as f64 - 1.0), 0.5 * (H as f64 - 1.0)];
    let d = Deformation::uniform_strain(0.0, stretch, [0.3, -0.2], centre);
    let opts = CorrelateOptions::default();
    let (mut su, mut sv, mut n, mut ok, mut inview) = (0.0, 0.0, 0usize, 0usize, 0usize);
    for &seed in seeds {
        let mut case = SpeckleCase::new(W, H, d.clone());
        case.supersample = 2;
        case.speckle = SpeckleParams {
            seed,
            ..p.speckle.clone()
        };
        case.noise = 0.005;
        let (mut r, mut def) = case.render().expect("render");
        quantise14(&mut r);
        quantise14(&mut def);
        let c = correlate(&r, &def, &opts, None, None).expect("correlate");
        let g = c.field.grid;
        let o = evaluate(c.clone(), &d, W, H, &opts);
        inview += o.interior;
        ok += o.ok;
        for (k, pt) in c.field.points.iter().enumerate() {
            if !pt.is_ok() {
                continue;
            }
            let (x, y) = g.position_of(k);
            let [u, v] = d.displacement(x as f64, y as f64);
            su += ((pt.warp.u - u) / pt.sigma_u).powi(2);
            sv += ((pt.warp.v - v) / pt.sigma_v).powi(2);
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    (
        (su / n).sqrt(),
        (sv / n).sqrt(),
        ok as f64 / inview.max(1) as f64,
    )
}

#[test]
fn sigma_follows_the_residual_at_large_strain() {
    let seeds = [11, 12, 13, 14];
    for p in [dense(), dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5)] {
        for stretch in [0.0, 0.2, 0.4, 0.6] {
            let (zu, zv, share) = case(&p, stretch, &seeds);
            println!(
                "{:<18} λ {:.1}: RMS error/σ u {zu:.3}, v {zv:.3}, ok {:.2} % of the points in view",
                p.name,
                1.0 + stretch,
                100.0 * share
            );
            assert!(
                (0.85..=1.15).contains(&zu),
                "{} λ {}: u {zu}",
                p.name,
                1.0 + stretch
            );
            assert!(
                (0.85..=1.15).contains(&zv),
                "{} λ {}: v {zv}",
                p.name,
                1.0 + stretch
            );
        }
    }
}
