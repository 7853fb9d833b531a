//! The strain window chosen for a target strain noise (`--strain-window auto`).
//!
//! The strain of a full window is a linear filter of the displacements, so its predicted
//! standard deviation (the module docs of [`crate::strain`]: the points' σ through the
//! window's derivative kernels, their noise correlated by the overlap of their subsets, through
//! the chosen strain measure) falls as the window grows: for a cubic fit over `w x w` points at
//! step `s` px, `σ(ε) ∝ σ_u / (s · w^{5/2})` roughly. The chosen window is the smallest odd side,
//! from the smallest the fit's order allows (`w² ≥ terms + 2`) to 15, whose **median** predicted
//! σ of each component (E_xx, E_yy, E_xy, over the points whose strain is ok) is at most the
//! target; when even 15 does not reach it, 15 with `met = false`. Every side is judged on the
//! strain it gives (each tried side is one strain fit), so the choice uses the same σ the
//! outputs report, at any strain and in any measure. One choice per frame: a window that varied
//! from point to point would make the strain field's spatial resolution vary with its noise.

use super::{compute_strain, StrainField, StrainOptions, StrainStatus, UncertaintySummary};
use crate::error::{Error, Result};
use crate::field::Field;
use serde::Serialize;

/// The default target of an automatic strain window (`--target-strain-noise`,
/// `target_strain_noise`): 1e-3, a tenth of a typical actuator strain.
pub const DEFAULT_TARGET_STRAIN_NOISE: f64 = 1e-3;

/// Largest window side tried (grid points; that of [`StrainOptions::validate`]).
const LARGEST: usize = 15;

/// How a strain window was chosen for a target noise.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowChoice {
    /// The target strain σ (dimensionless).
    pub target: f64,
    /// The chosen side (grid points).
    pub window: usize,
    /// Whether the chosen window meets the target (false: the largest, 15, does not).
    pub met: bool,
    /// Per side tried, in order: (side, largest median predicted σ of E_xx, E_yy, E_xy).
    pub tried: Vec<(usize, f64)>,
}

/// Checks a target strain noise: positive and finite (the error's key is
/// `target_strain_noise`).
pub fn check_target(target: f64) -> Result<()> {
    if target > 0.0 && target.is_finite() {
        return Ok(());
    }
    Err(Error::setting(
        "target_strain_noise",
        format!("target strain noise {target}: expected a positive number"),
    ))
}

/// The strain of `field` with the smallest window meeting `target` (module docs), the other
/// settings from `opts` (its `window` is ignored), `subset` (px) as for [`compute_strain`].
/// The result's [`StrainField::window_choice`] says how it was chosen.
pub fn strain_for_target(
    field: &Field,
    opts: &StrainOptions,
    subset: usize,
    target: f64,
) -> Result<StrainField> {
    check_target(target)?;
    let smallest = (3..=LARGEST)
        .step_by(2)
        .find(|w| w * w >= opts.terms() + 2)
        .unwrap_or(LARGEST);
    let mut tried = Vec::new();
    let mut last = None;
    for w in (smallest..=LARGEST).step_by(2) {
        let o = StrainOptions { window: w, ..*opts };
        let s = compute_strain(field, &o, subset)?;
        let worst = UncertaintySummary::of(field, &s).worst_strain_sigma();
        tried.push((w, worst));
        let enough = s.status.contains(&StrainStatus::Ok);
        if enough && worst <= target {
            return Ok(chosen(s, target, true, tried));
        }
        last = Some(s);
    }
    let s = last.ok_or_else(|| Error::param("no strain window to try"))?;
    Ok(chosen(s, target, false, tried))
}

fn chosen(mut s: StrainField, target: f64, met: bool, tried: Vec<(usize, f64)>) -> StrainField {
    s.window_choice = Some(WindowChoice {
        target,
        window: s.window,
        met,
        tried,
    });
    s
}

/// The strain of `field` with `opts`, or, when `target` is given (`--strain-window auto`),
/// with the window chosen for it ([`strain_for_target`]).
pub fn strain_with(
    field: &Field,
    opts: &StrainOptions,
    subset: usize,
    target: Option<f64>,
) -> Result<StrainField> {
    match target {
        Some(t) => strain_for_target(field, opts, subset, t),
        None => compute_strain(field, opts, subset),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Grid, Point, Warp};

    /// A uniform 1 % stretch on a 60 x 60 grid at step 7, every point with σ `s` px.
    fn field(s: f64) -> Field {
        let grid = Grid {
            x0: 20,
            y0: 20,
            step: 7,
            nx: 60,
            ny: 60,
        };
        let points = (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                let mut p = Point::from_warp(Warp::translation(0.01 * x as f64, 0.01 * y as f64));
                (p.sigma_u, p.sigma_v) = (s, s);
                p
            })
            .collect();
        Field { grid, points }
    }

    #[test]
    fn the_smallest_window_that_meets_the_target_is_chosen() {
        let f = field(0.03);
        let opts = StrainOptions::DEFAULT;
        let s = strain_for_target(&f, &opts, 15, 1e-3).unwrap();
        let c = s.window_choice.clone().unwrap();
        assert!(c.met && c.tried.len() >= 2, "{c:?}");
        assert_eq!(c.window, s.window);
        // the chosen one meets the target and the one before it does not
        let (last, before) = (c.tried[c.tried.len() - 1], c.tried[c.tried.len() - 2]);
        assert_eq!(last.0, c.window);
        assert!(last.1 <= 1e-3 && before.1 > 1e-3, "{c:?}");
        // the predicted σ falls with the window
        assert!(c.tried.windows(2).all(|p| p[1].1 < p[0].1), "{c:?}");
        // what is recorded is the strain's own median σ
        let u = UncertaintySummary::of(&f, &s);
        assert!(
            (u.median_sigma_eyy
                .max(u.median_sigma_exx)
                .max(u.median_sigma_exy)
                - last.1)
                .abs()
                < 1e-15
        );
        // a noisier field needs a larger window; a quieter one a smaller one
        let noisy = strain_for_target(&field(0.08), &opts, 15, 1e-3).unwrap();
        let quiet = strain_for_target(&field(0.01), &opts, 15, 1e-3).unwrap();
        assert!(
            noisy.window > s.window && quiet.window < s.window,
            "{} {} {}",
            quiet.window,
            s.window,
            noisy.window
        );
    }

    #[test]
    fn an_unreachable_target_says_so_and_bad_targets_are_refused() {
        let f = field(0.5);
        let s = strain_for_target(&f, &StrainOptions::DEFAULT, 15, 1e-5).unwrap();
        let c = s.window_choice.unwrap();
        assert!(!c.met);
        assert_eq!(c.window, 15);
        assert_eq!(c.tried.len(), 6, "5, 7, ..., 15 for the cubic fit");
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = strain_for_target(&f, &StrainOptions::DEFAULT, 15, t).unwrap_err();
            assert!(e.to_string().contains("target strain noise"), "{e}");
        }
        // order 1 starts at 3 x 3
        let o = StrainOptions {
            order: 1,
            ..StrainOptions::DEFAULT
        };
        let s = strain_for_target(&field(0.01), &o, 15, 1.0).unwrap();
        assert_eq!(s.window, 3);
    }
}
