//! `--strain-window auto` (issue 39): a dense speckle pair stretched along y by λ = 1.02 (1 %
//! noise) and by λ = 1.6 (0.5 % noise) against the undeformed frame (what `reference =
//! "fixed"` correlates), 14-bit, default correlation settings. Per window side: the median
//! predicted σ(E_yy) and the measured RMS error of E_yy against the exact Green–Lagrange value
//! ½(λ² − 1) over the points with strain whose window lies whole inside the grid (a uniform
//! strain: the fit has no bias, every error is noise). Asserted: the automatic window for a
//! target of 1e-3 is the smallest whose prediction meets it, the measured noise falls with the
//! window, and at small strain the measured noise meets the target; at λ = 1.6 it does not
//! (see the second test).

mod common;

use common::coverage::{dense, quantise14};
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
    // a pre-filter at large strain is told (library warnings, printed by the commands)
    let told = c
        .warnings(&opts)
        .iter()
        .any(|w| w.contains("--prefilter 0"));
    assert_eq!(told, stretch >= 0.15, "{:?}", c.warnings(&opts));
    assert!(
        c.field.valid_count() * 2 > grid.len(),
        "{:?}",
        c.field.status_counts()
    );
    let truth = 0.5 * ((1.0 + stretch) * (1.0 + stretch) - 1.0);
    // over the points whose window lies whole inside the grid (a partial window at the edge
    // has its own, larger σ; the target is the typical point's)
    let rms = |s: &dicurve::strain::StrainField| {
        let (g, h) = (s.grid, s.window / 2);
        let e: Vec<f64> = (0..g.len())
            .filter(|&k| {
                let (i, j) = (k % g.nx, k / g.nx);
                let inside = i > h && j > h && i + h + 1 < g.nx && j + h + 1 < g.ny;
                inside && s.status[k] == StrainStatus::Ok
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

/// At λ = 1.6 the points' σ is honest since session 19 (taken through the warp's gradient,
/// `tests/large_strain_sigma.rs`), but the strain's error is not all noise through the kernel:
/// session 19 measured 2.89e-3 / 2.41e-3 / 1.97e-3 / 1.37e-3 / 1.04e-3 / 9.55e-4 at windows
/// 5 / 7 / 9 / 11 / 13 / 15 against predicted medians of 3.03e-3 / 1.82e-3 / 1.19e-3 /
/// 8.39e-4 / 6.31e-4 / 5.02e-4 (measured over predicted growing from 0.95 to 1.9 with the
/// window: an error correlated over tens of px; the same pair without noise measures 2.45e-3 at
/// 5 x 5 and 7.6e-4 at 15 x 15, a deterministic error of the pattern's pixel footprint and
/// pre-filter at this stretch), so the window chosen for 1e-3 (11 x 11)
/// measures 1.37e-3: **the target is not met at this strain** (only 15 x 15 does). Held: the
/// choice follows the prediction, and the measured noise stays within 1.6x the target so that
/// a regression shows.
#[test]
fn at_a_60_percent_stretch_the_choice_follows_the_prediction() {
    let (rows, choice, measured) = case(STRETCH, 0.005, 1e-3);
    consistent(&rows, &choice);
    assert!(
        measured <= 1.6 * choice.target,
        "measured {measured} at window {}",
        choice.window
    );
}
