//! The frames' noise read back from the converged residuals (`correlate::residual_noise`,
//! issue 34): pairs rendered from the continuous speckle function (4 x 4 supersampled, 14-bit,
//! independent noise in both frames) translated by (0.3, −0.2) px, default settings. On speckle
//! finer than 1.5 px the single-frame noise estimate reads texture as noise (σ 0.8 px at
//! 0.25 % noise: 0.0133 estimated), and the points' σ was up to 5x too large (RMS of error/σ
//! 0.21–0.9 before this, session 20); the residuals put it right. On coarser speckle, whose
//! noise is estimated right, nothing changes.
//!
//! Measured (session 20), RMS error/σ of u / v: dense σ 0.8 px at 0.25 / 0.5 / 1 / 2 % noise
//! 0.93–0.98 (before 0.32–0.85), dense σ 1 px 0.93–1.01 (before 0.50–1.01), dots σ 1 px
//! 0.86–0.97; dense and dots σ 2 px unchanged (factor 1), 0.95–1.09. Left conservative: at a
//! half-pixel shift, where the interpolation error of such fine speckle is largest and the
//! residual cannot tell it from noise, dense σ 0.6–1 px reads 0.36–0.95.

mod common;

use common::coverage::quantise14;
use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

/// The correlation of one pair and the RMS of error/σ of u and of v over its ok points.
fn case(speckle: &SpeckleParams, noise: f64, shift: (f64, f64)) -> (Correlation, f64, f64) {
    let d = Deformation::translation(shift.0, shift.1);
    let mut case = SpeckleCase::new(320, 256, d.clone());
    case.supersample = 4;
    case.speckle = speckle.clone();
    case.noise = noise;
    let (mut r, mut def) = case.render().expect("render");
    quantise14(&mut r);
    quantise14(&mut def);
    let c = correlate(&r, &def, &CorrelateOptions::default(), None, None).expect("correlate");
    let g = c.field.grid;
    let (mut zu, mut zv, mut n) = (0.0, 0.0, 0usize);
    for (k, p) in c.field.points.iter().enumerate() {
        if !p.is_ok() {
            continue;
        }
        let (x, y) = g.position_of(k);
        let [u, v] = d.displacement(x as f64, y as f64);
        zu += ((p.warp.u - u) / p.sigma_u).powi(2);
        zv += ((p.warp.v - v) / p.sigma_v).powi(2);
        n += 1;
    }
    assert!(n > 1000, "{:?}", c.field.status_counts());
    let n = n as f64;
    let (zu, zv) = ((zu / n).sqrt(), (zv / n).sqrt());
    let rn = c.frames.residual_noise.expect("calibrated");
    println!(
        "speckle σ {} px{}, noise {noise}, shift {shift:?}: noise estimated {:.4}, residual ratio \
         {:.3}, variance factor {:.3}: RMS error/σ u {zu:.2} v {zv:.2}",
        speckle.sigma,
        if speckle.dots { " dots" } else { "" },
        c.frames.noise_reference.sigma,
        rn.ratio,
        rn.variance_factor
    );
    (c, zu, zv)
}

fn dense(sigma: f64) -> SpeckleParams {
    SpeckleParams {
        sigma,
        seed: 3,
        ..Default::default()
    }
}

fn dots(sigma: f64) -> SpeckleParams {
    SpeckleParams {
        dots: true,
        coverage: 0.4,
        sigma,
        low: 0.25,
        high: 0.5,
        seed: 3,
        ..Default::default()
    }
}

#[test]
fn fine_speckle_gets_an_honest_sigma() {
    for (speckle, noises) in [
        (dense(0.8), [0.0025, 0.005, 0.01, 0.02]),
        (dense(1.0), [0.0025, 0.005, 0.01, 0.02]),
        (dots(1.0), [0.0025, 0.005, 0.01, 0.02]),
    ] {
        for noise in noises {
            let (_, zu, zv) = case(&speckle, noise, (0.3, -0.2));
            for z in [zu, zv] {
                assert!((0.85..=1.15).contains(&z), "σ {}: {z}", speckle.sigma);
            }
        }
    }
}

#[test]
fn coarse_speckle_is_left_as_it_was() {
    for speckle in [dense(2.0), dots(2.0)] {
        for noise in [0.0025, 0.02] {
            let (c, zu, zv) = case(&speckle, noise, (0.3, -0.2));
            let rn = c.frames.residual_noise.unwrap();
            assert_eq!(rn.variance_factor, 1.0, "{rn:?}");
            assert!(rn.ratio > 0.76 && rn.ratio < 0.9, "{rn:?}");
            for z in [zu, zv] {
                assert!((0.9..=1.12).contains(&z), "{z}");
            }
        }
    }
    // without noise the residual is interpolation error, never read as a noise shortfall
    let (c, _, _) = case(&dense(2.0), 0.0, (0.3, -0.2));
    assert_eq!(c.frames.residual_noise.unwrap().variance_factor, 1.0);
}

/// At a half-pixel shift the recalibrated σ stays on the safe side.
#[test]
fn at_a_half_pixel_shift_it_is_never_too_small() {
    for speckle in [dense(0.6), dense(0.8), dense(1.0)] {
        for noise in [0.0025, 0.02] {
            let (_, zu, zv) = case(&speckle, noise, (0.5, 0.5));
            assert!(zu <= 1.15 && zv <= 1.15, "{zu} {zv}");
        }
    }
}
