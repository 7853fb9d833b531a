//! The deformed frame's pre-filter matched through the warp (`correlate::matched_prefilter`,
//! issue 39): pairs rendered from the continuous speckle function, 14-bit, deformed by a
//! uniform F against the undeformed frame (what `reference = "fixed"` correlates), correlated
//! with the default settings and no initial field (so the match comes from a first pass).
//! Measured: the RMS error of the Green–Lagrange strain (5 x 5 window) against the exact
//! `E = ½(FᵀF − I)` over the points whose whole strain window is ok (a uniform strain: the fit
//! has no bias), and the RMS of (strain error / predicted σ) over every point with strain.
//!
//! Cases: a 60 % stretch along y (the matched covariance is diagonal), a 30 % stretch along the
//! diagonal turned by 20° (it is not), compressions by 30 % and 15 % along x, on dense speckle
//! and on sparse dots; a 3 % stretch and a turn, which are not matched; no pre-filter.
//! Without the match (measured in session 20 with it disabled) the noise-free worst RMS
//! strain error was, dense / dots: 60 % stretch 2.73e-3 / 6.36e-3, diagonal 7.39e-4 /
//! 2.01e-3, 30 % compression 1.54e-3 / 2.23e-3, 15 % compression 5.81e-4 / 1.34e-3; with it
//! 1.12e-4 / 2.66e-4, 4.13e-5 / 1.07e-4, 4.04e-4 / 7.08e-4, 6.5e-5 / 1.67e-4. The bounds
//! (3e-4 for stretches, 1e-3 for compressions, which also squeeze the pattern toward the
//! deformed frame's Nyquist frequency) fail without the match for every stretch and for the
//! 30 % compressions.

mod common;

use common::coverage::{dense, dots, quantise14, Pattern};
use dicurve::correlate::matched_prefilter::MatchSource;
use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::strain::{compute_strain, StrainOptions, StrainStatus};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

const W: usize = 400;
const H: usize = 320;

/// `F − I` of a stretch by `1 + e` along the unit vector at `axis_deg`, turned by `turn_deg`.
fn gradient(e: f64, axis_deg: f64, turn_deg: f64) -> [[f64; 2]; 2] {
    let (s, c) = axis_deg.to_radians().sin_cos();
    let u = [[1.0 + e * c * c, e * c * s], [e * c * s, 1.0 + e * s * s]];
    let (rs, rc) = turn_deg.to_radians().sin_cos();
    let r = [[rc, -rs], [rs, rc]];
    let mut f = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            f[i][j] = r[i][0] * u[0][j] + r[i][1] * u[1][j] - if i == j { 1.0 } else { 0.0 };
        }
    }
    f
}

struct Outcome {
    correlation: Correlation,
    /// RMS error of E_xx, E_yy, E_xy over the full windows.
    rms: [f64; 3],
    /// RMS of error/σ over all three components and every point with strain.
    z: f64,
}

fn case(p: &Pattern, a: [[f64; 2]; 2], noise: f64, seed: u64) -> Outcome {
    let centre = [0.5 * (W as f64 - 1.0), 0.5 * (H as f64 - 1.0)];
    let d = Deformation::affine([0.3, -0.2], a, centre);
    let mut case = SpeckleCase::new(W, H, d);
    case.supersample = 2;
    case.speckle = SpeckleParams {
        seed,
        ..p.speckle.clone()
    };
    case.noise = noise;
    let (mut r, mut def) = case.render().expect("render");
    quantise14(&mut r);
    quantise14(&mut def);
    let opts = CorrelateOptions::default();
    let c = correlate(&r, &def, &opts, None, None).expect("correlate");
    let s = compute_strain(&c.field, &StrainOptions::DEFAULT, opts.subset).expect("strain");
    let f = [[1.0 + a[0][0], a[0][1]], [a[1][0], 1.0 + a[1][1]]];
    let e = |i: usize, j: usize| {
        0.5 * (f[0][i] * f[0][j] + f[1][i] * f[1][j] - if i == j { 1.0 } else { 0.0 })
    };
    let truth = [e(0, 0), e(1, 1), e(0, 1)];
    let (g, h) = (s.grid, s.window / 2);
    let (mut sq, mut n) = ([0.0; 3], 0usize);
    let (mut zz, mut nz) = (0.0, 0usize);
    for k in 0..g.len() {
        if s.status[k] != StrainStatus::Ok {
            continue;
        }
        let (v, sg) = (&s.values[k], &s.sigma[k]);
        let err = [v.exx - truth[0], v.eyy - truth[1], v.exy - truth[2]];
        for (q, sgm) in err.iter().zip([sg.exx, sg.eyy, sg.exy]) {
            zz += (q / sgm).powi(2);
            nz += 1;
        }
        let (i, j) = (k % g.nx, k / g.nx);
        let inside = i >= h && j >= h && i + h < g.nx && j + h < g.ny;
        let full = inside
            && (j - h..=j + h)
                .all(|b| (i - h..=i + h).all(|a| c.field.points[b * g.nx + a].is_ok()));
        if full {
            for (t, q) in sq.iter_mut().zip(err) {
                *t += q * q;
            }
            n += 1;
        }
    }
    assert!(n > 100, "{n} full windows; {:?}", c.field.status_counts());
    let rms = sq.map(|t| (t / n as f64).sqrt());
    let z = (zz / nz.max(1) as f64).sqrt();
    println!(
        "{:<18} noise {noise}: F − I {a:.3?}: ok {} of {}, match {:?}, strain RMS error \
         E_xx {:.2e} E_yy {:.2e} E_xy {:.2e} over {n} full windows, RMS z {z:.2}; \
         correlation {:.3} s, of which first pass and second filter {:.3} s",
        p.name,
        c.field.valid_count(),
        g.len(),
        c.frames.prefilter_match.map(|m| m.source),
        rms[0],
        rms[1],
        rms[2],
        c.timings.total_s,
        c.timings.rematch_s,
    );
    Outcome {
        correlation: c,
        rms,
        z,
    }
}

fn patterns() -> [Pattern; 2] {
    [dense(), dots("dots 40 % σ2 c25", 0.4, 2.0, 0.1, 0.35)]
}

#[test]
fn large_stretches_are_matched_from_a_first_pass() {
    for p in patterns() {
        for a in [
            gradient(0.6, 90.0, 0.0),
            gradient(0.3, 45.0, 20.0),
            gradient(-0.3, 0.0, 0.0),
            gradient(-0.15, 0.0, 0.0),
        ] {
            let o = case(&p, a, 0.0, 5);
            let m = o.correlation.frames.prefilter_match.expect("matched");
            assert_eq!(m.source, MatchSource::FirstPass);
            assert!(o.correlation.timings.rematch_s > 0.0);
            for (got, want) in
                m.gradient
                    .iter()
                    .zip([a[0][0] + 1.0, a[0][1], a[1][0], a[1][1] + 1.0])
            {
                // the first pass's median, biased by the unmatched filter (by up to its
                // strain error, 2.7e-3)
                assert!((got - want).abs() < 5e-3, "{m:?}");
            }
            assert!(o
                .correlation
                .warnings(&CorrelateOptions::default())
                .is_empty());
            // a compression squeezes the pattern toward the deformed frame's Nyquist
            // frequency, where the camera's sampling aliases it (which no filter undoes)
            let bound = if a[0][0] < 0.0 { 1e-3 } else { 3e-4 };
            let worst = o.rms.iter().fold(0.0f64, |a, &b| a.max(b));
            assert!(worst < bound, "{}: {:?}", p.name, o.rms);
        }
    }
}

/// With noise the strain σ stays honest through the match (the deformed frame's noise is
/// filtered by its own kernel, `PrefilterMatch::noise_ratio`).
#[test]
fn with_noise_the_strain_sigma_stays_honest() {
    for p in patterns() {
        for a in [gradient(0.6, 90.0, 0.0), gradient(0.3, 45.0, 10.0)] {
            for seed in [7, 8] {
                let o = case(&p, a, 0.005, seed);
                assert!(o.correlation.frames.prefilter_match.is_some());
                assert!((0.8..=1.2).contains(&o.z), "{}: RMS z {}", p.name, o.z);
            }
        }
    }
}

/// A small strain keeps the reference's filter and one pass; so does a correlation without a
/// pre-filter.
#[test]
fn small_strain_and_no_prefilter_are_not_matched() {
    let o = case(&dense(), gradient(0.03, 90.0, 0.0), 0.005, 9);
    assert!(o.correlation.frames.prefilter_match.is_none());
    assert_eq!(o.correlation.timings.rematch_s, 0.0);
    // a turn alone changes no filter
    let o = case(&dense(), gradient(0.0, 0.0, 20.0), 0.005, 9);
    assert!(o.correlation.frames.prefilter_match.is_none());
    // no pre-filter: nothing to match, at 60 % too
    let centre = [0.5 * (W as f64 - 1.0), 0.5 * (H as f64 - 1.0)];
    let d = Deformation::affine([0.3, -0.2], gradient(0.6, 90.0, 0.0), centre);
    let mut c = SpeckleCase::new(W, H, d);
    c.noise = 0.005;
    let (r, def) = c.render().expect("render");
    let opts = CorrelateOptions {
        prefilter_sigma: Some(0.0),
        ..CorrelateOptions::default()
    };
    let out = correlate(&r, &def, &opts, None, None).expect("correlate");
    assert!(out.field.valid_count() > 100);
    assert!(out.frames.prefilter_match.is_none());
    assert_eq!(out.timings.rematch_s, 0.0);
}
