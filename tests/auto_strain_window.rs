//! `--strain-window auto` (issue 39): a dense speckle pair stretched along y by λ = 1.02 (1 %
//! noise) and by λ = 1.6 (0.5 % noise) against the undeformed frame (what `reference =
//! "fixed"` correlates), 14-bit, default correlation settings. Per window side: the median
//! predicted σ(E_yy) and the measured RMS error of E_yy against the exact Green–Lagrange value
//! ½(λ² − 1) over the points whose whole strain window is ok points (a uniform
//! strain: the fit has no bias, every error is noise). Asserted: the automatic window for a
//! target of 1e-3 is the smallest whose prediction meets it, the measured noise falls with the
//! window, and the measured noise meets the target at both strains (at λ = 1.6 since the
//! pre-filter is matched through the warp, session 20).

mod common;

use common::coverage::{dense, quantise14};
use dicurve::correlate::matched_prefilter::MatchSource;
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::field::{Field, Point, Warp};
use dicurve::strain::window_choice::strain_for_target;
use dicurve::strain::{compute_strain, StrainOptions, StrainStatus, UncertaintySummary};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

const W: usize = 480;
const H: usize = 320;
const STRETCH: f64 = 0.6;

/// Per window 5..15: (side, median predicted σ(E_yy), measured RMS error of E_yy); and the
/// automatic choice for `target` with its measured RMS.
fn case(
    stretch: f64,
    noise: f64,
    target: f64,
) -> (
    Vec<(usize, f64, f64)>,
    dicurve::strain::window_choice::WindowChoice,
    f64,
) {
    let centre = [0.5 * (W as f64 - 1.0), 0.5 * (H as f64 - 1.0)];
    let d = Deformation::uniform_strain(0.0, stretch, [0.3, -0.2], centre);
    let mut case = SpeckleCase::new(W, H, d);
    case.supersample = 2;
    case.speckle = SpeckleParams {
        seed: 21,
        ..dense().speckle
    };
    case.noise = noise;
    let (mut r, mut def) = case.render().expect("render");
    quantise14(&mut r);
    quantise14(&mut def);
    let opts = CorrelateOptions::default();
    // seeded from the exact field, so that the strain window alone is under test (the seeds
    // of such a stretch: tests/global_seeds.rs)
    let grid = correlate(&r, &r, &opts, None, None)
        .expect("grid")
        .field
        .grid;
    let seeds = Field {
        grid,
        points: (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                let [u, v] = case.deformation.displacement(x as f64, y as f64);
                Point::from_warp(Warp {
                    u,
                    v,
                    vy: stretch,
                    ..Warp::translation(0.0, 0.0)
                })
            })
            .collect(),
    };
    let c = correlate(&r, &def, &opts, None, Some(&seeds)).expect("correlate");
    // at large strain the deformed frame's pre-filter is matched through the warp, from the
    // initial field's median gradient (one pass), and nothing is left to warn about
    let matched = c.frames.prefilter_match;
    assert_eq!(matched.is_some(), stretch >= 0.05, "{matched:?}");
    if let Some(m) = matched {
        assert_eq!(m.source, MatchSource::InitialField);
        assert!((m.gradient[3] - (1.0 + stretch)).abs() < 1e-9, "{m:?}");
        assert_eq!(c.timings.rematch_s, 0.0);
    }
    assert!(c.warnings(&opts).is_empty(), "{:?}", c.warnings(&opts));
    assert!(
        c.field.valid_count() * 2 > grid.len(),
        "{:?}",
        c.field.status_counts()
    );
    let truth = 0.5 * ((1.0 + stretch) * (1.0 + stretch) - 1.0);
    // over the points whose window lies whole inside the grid and holds ok points only (a
    // partial window, at the grid's edge or at the edge of what stays in view at 60 %, has
    // its own, larger σ; the target is the typical point's. Session 19 required only the
    // window inside the grid, which at λ 1.6 took in partial windows at the view's edge)
    let rms = |s: &dicurve::strain::StrainField| {
        let (g, h) = (s.grid, s.window / 2);
        let e: Vec<f64> = (0..g.len())
            .filter(|&k| {
                let (i, j) = (k % g.nx, k / g.nx);
                let inside = i > h && j > h && i + h + 1 < g.nx && j + h + 1 < g.ny;
                let full = inside
                    && (j - h..=j + h)
                        .all(|b| (i - h..=i + h).all(|a| c.field.points[b * g.nx + a].is_ok()));
                full && s.status[k] == StrainStatus::Ok
            })
            .map(|k| s.values[k].eyy - truth)
            .collect();
        assert!(e.len() > 100, "{} points with strain", e.len());
        (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
    };
    let rows = (5..=15)
        .step_by(2)
        .map(|w| {
            let o = StrainOptions {
                window: w,
                ..StrainOptions::DEFAULT
            };
            let s = compute_strain(&c.field, &o, opts.subset).unwrap();
            let u = UncertaintySummary::of(&c.field, &s);
            println!(
                "λ {:.2}, noise {noise}: window {w:2}: predicted median σ(E_yy) {:.2e}, measured RMS {:.2e}",
                1.0 + stretch,
                u.median_sigma_eyy,
                rms(&s)
            );
            (w, u.median_sigma_eyy, rms(&s))
        })
        .collect();
    let s = strain_for_target(&c.field, &StrainOptions::DEFAULT, opts.subset, target).unwrap();
    let choice = s.window_choice.clone().unwrap();
    println!(
        "auto for {target}: {choice:?}, measured RMS {:.2e}",
        rms(&s)
    );
    (rows, choice, rms(&s))
}

/// The choice is the smallest window whose prediction meets the target, and the measured
/// noise falls with the window.
fn consistent(rows: &[(usize, f64, f64)], choice: &dicurve::strain::window_choice::WindowChoice) {
    assert!(rows.windows(2).all(|m| m[1].2 < m[0].2), "{rows:?}");
    let first = rows.iter().find(|r| r.1 <= choice.target).map(|r| r.0);
    assert_eq!(first, Some(choice.window), "{rows:?} {choice:?}");
    assert!(choice.met);
}

#[test]
fn the_automatic_window_meets_its_target_at_small_strain() {
    // 1 % noise: the default 5 x 5 window does not meet 1e-3, a larger one does
    let (rows, choice, measured) = case(0.02, 0.01, 1e-3);
    consistent(&rows, &choice);
    assert!(choice.window > 5, "{choice:?}");
    assert!(
        measured <= choice.target,
        "measured {measured} at window {}",
        choice.window
    );
}

/// At λ = 1.6 the deformed frame's pre-filter is matched through the warp (session 20,
/// `correlate::matched_prefilter`); before, each frame was filtered in its own pixels and the
/// strain error was not all noise through the kernel (the noise-free pair measured 2.45e-3 at
/// 5 x 5), so the window chosen for 1e-3 (11 x 11) measured 1.37e-3. Session 20 measured,
/// windows 5 / 7 / 9 / 11 / 13 / 15, RMS 1.51e-3 / 9.00e-4 / 5.88e-4 / 4.01e-4 / 2.80e-4 /
/// 2.15e-4 against predicted medians of 1.54e-3 / 9.27e-4 / 6.08e-4 / 4.29e-4 / 3.26e-4 /
/// 2.57e-4 (the same pair without noise: 1.0e-4 at 5 x 5): the choice for 1e-3 is 7 x 7 and
/// meets it.
#[test]
fn at_a_60_percent_stretch_the_automatic_window_meets_its_target() {
    let (rows, choice, measured) = case(STRETCH, 0.005, 1e-3);
    consistent(&rows, &choice);
    assert!(
        measured <= choice.target,
        "measured {measured} at window {}",
        choice.window
    );
}
