//! Levelled FE: an FE strain profile as dicurve would measure it with a frame's own settings.
//!
//! DIC reads the true field through a linear filter: each subset measures a weighted mean of the
//! displacement over its pixels, the strain window fits a polynomial to those means and takes its
//! derivative, the profile takes band means of bilinear samples. A raw FE profile beside that is
//! a comparison of two different quantities; the levelled profile passes the FE field through the
//! same chain (Lava et al., Strain 2020):
//!
//! 1. **The FE field.** The table gives the normal strain `ε(d)` along the line (d the distance
//!    from the line start, px here; linear between the table's rows, held at its end values
//!    outside them) in the capture's strain measure. The field is taken uniaxial along the
//!    line's direction `t` and uniform across it: the stretch is `λ(d) = 1 + g(d)` with `g` from
//!    ε by the measure (`√(1 + 2ε) − 1` for Green–Lagrange, `ε` engineering, `e^ε − 1` log,
//!    `1/√(1 − 2ε) − 1` Euler–Almansi), the displacement `(u, v) = w(d)·t` with
//!    `w(d) = ∫₀ᵈ g`, integrated by the trapezoid rule on a 1/8 px lattice (the start of the line
//!    does not move; a constant offset does not change any strain).
//! 2. **The subsets.** At every grid point of the measurement's [`Footprint`] that was measured,
//!    the displacement is what a subset of its own side and the settings' shape-function order
//!    measures of that field ([`super::subset_response`]: the reference frame's own gradient
//!    weights, or uniform weights); points that were not measured stay unmeasured.
//! 3. **The strain window and the profile**: [`compute_strain`] with the frame's strain options
//!    on that field, and the profile along the same line and band ([`ProfileLine::sample`]) of
//!    the component the DIC profile reads (E_yy).
//!
//! For a line along y (normal to a stiffener along x, as the stiffener lines are) the table's ε
//! is E_yy; along another direction it is read as the strain along the line, and the levelled
//! E_yy is what DIC reads of such a uniaxial field.
//!
//! The pre-filter (a Gaussian of σ_p ≤ 1 px on both frames) is left out: it blurs the pattern,
//! not the motion; it changes the measured displacement by the change of the warp across the
//! kernel, `O(σ_p²·∂²u)`, which is 4e-7 px for the steepest layer tested (`E_yy` excess 0.03,
//! δ = 20 px). `tests/fe_levelling.rs` measures how closely real correlations follow the model.
//!
//! **Reach.** The filter reads the field up to `L/2 + h·step + step` px beyond each end of the
//! line (h = (window − 1)/2, the bilinear corner). Where the FE table stops short of that at the
//! line's start, the levelled profile rests on the held end value there; [`Levelled::extrapolated_px`]
//! says by how much, so that the caller can warn (the stiffener side of an FE path should be in
//! the table).

use super::footprint::Footprint;
use super::subset_response::{Responder, SubsetModel};
use crate::error::{Error, Result};
use crate::field::{Field, Point, Status, Warp};
use crate::strain::profile::{ProfileComponent, ProfileLine};
use crate::strain::{compute_strain, StrainMeasure, StrainOptions};

/// Lattice spacing of the tabulated displacement (px).
const LATTICE: f64 = 0.125;

/// A levelled FE profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Levelled {
    /// (distance along the line px, levelled E_yy) at the DIC profile's stations.
    pub points: Vec<(f64, f64)>,
    /// How far (px) before the FE table's first distance the filter reads the field at the
    /// line's start (0 when the table covers the reach).
    pub extrapolated_px: f64,
}

/// The stretch minus one, `λ − 1`, of a uniaxial strain `e` in `measure` (module docs); NaN
/// where no stretch has that strain.
pub(crate) fn uniaxial_gradient(measure: StrainMeasure, e: f64) -> f64 {
    match measure {
        StrainMeasure::Green => (1.0 + 2.0 * e).sqrt() - 1.0,
        StrainMeasure::Engineering => e,
        StrainMeasure::Log => e.exp_m1(),
        StrainMeasure::Almansi => 1.0 / (1.0 - 2.0 * e).sqrt() - 1.0,
    }
}

/// The displacement `w(d)` along the line of a uniaxial strain table, tabulated on a lattice.
struct AlongLine {
    start: f64,
    w: Vec<f64>,
}

impl AlongLine {
    /// `w` over `[lo, hi]` px from the table `(d px, ε)` sorted by d (module docs).
    fn new(table: &[(f64, f64)], measure: StrainMeasure, lo: f64, hi: f64) -> Result<AlongLine> {
        let strain_at = |d: f64| -> f64 {
            let k = table.partition_point(|p| p.0 < d);
            if k == 0 {
                return table[0].1;
            }
            if k >= table.len() {
                return table[table.len() - 1].1;
            }
            let (a, b) = (table[k - 1], table[k]);
            if b.0 <= a.0 {
                return b.1;
            }
            a.1 + (b.1 - a.1) * (d - a.0) / (b.0 - a.0)
        };
        let n = ((hi - lo) / LATTICE).ceil() as usize + 1;
        if n > 50_000_000 {
            return Err(Error::param("levelling: the line is too long"));
        }
        let g: Vec<f64> = (0..n)
            .map(|k| uniaxial_gradient(measure, strain_at(lo + k as f64 * LATTICE)))
            .collect();
        if let Some(k) = g.iter().position(|v| !(v.is_finite() && *v > -1.0)) {
            return Err(Error::param(format!(
                "levelling: the FE strain at {:.1} px has no stretch in the {} measure",
                lo + k as f64 * LATTICE,
                measure.name()
            )));
        }
        let mut w = vec![0.0; n];
        for k in 1..n {
            w[k] = w[k - 1] + 0.5 * LATTICE * (g[k - 1] + g[k]);
        }
        // w(0) = 0 at the line's start
        let at0 = {
            let t = (0.0 - lo) / LATTICE;
            let k = (t.floor() as usize).min(n - 2);
            w[k] + (w[k + 1] - w[k]) * (t - k as f64)
        };
        w.iter_mut().for_each(|v| *v -= at0);
        Ok(AlongLine { start: lo, w })
    }

    /// `w(d)`, linear between lattice points (clamped to the lattice).
    #[inline]
    fn at(&self, d: f64) -> f64 {
        let t = ((d - self.start) / LATTICE).max(0.0);
        let k = (t as usize).min(self.w.len() - 2);
        let f = (t - k as f64).min(1.0);
        self.w[k] + (self.w[k + 1] - self.w[k]) * f
    }
}

/// The FE profile `table` (distance from the line start px, strain in `strain.measure`) as the
/// measurement of `footprint` along `line` would read it with subsets of `model`, shape-function
/// order `shape_order` and strain options `strain` (module docs).
pub fn levelled_profile(
    table: &[(f64, f64)],
    line: &ProfileLine,
    footprint: &Footprint,
    model: SubsetModel<'_>,
    shape_order: u8,
    strain: &StrainOptions,
) -> Result<Levelled> {
    let mut table: Vec<(f64, f64)> = table
        .iter()
        .copied()
        .filter(|(d, e)| d.is_finite() && e.is_finite())
        .collect();
    if table.is_empty() {
        return Err(Error::param("levelling: the FE profile has no finite rows"));
    }
    table.sort_by(|a, b| a.0.total_cmp(&b.0));
    let sides = footprint
        .sides()
        .ok_or_else(|| Error::param("levelling: the footprint's runs do not fit its grid"))?;
    let grid = footprint.grid;
    let (tx, ty) = line.direction();
    if !(tx.is_finite() && ty.is_finite()) {
        return Err(Error::param("levelling: the line has zero length"));
    }
    let largest = sides.iter().copied().max().unwrap_or(0);
    let reach =
        largest as f64 / 2.0 + ((strain.window.max(1) - 1) / 2 + 1) as f64 * grid.step as f64;
    // the distances the subsets of the region read, along the line
    let along = |x: f64, y: f64| (x - line.from.0) * tx + (y - line.from.1) * ty;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, &s) in sides.iter().enumerate() {
        if s == 0 {
            continue;
        }
        let (x, y) = grid.position_of(k);
        let h = (s / 2) as f64 + 1.0;
        for (dx, dy) in [(-h, -h), (-h, h), (h, -h), (h, h)] {
            let d = along(x as f64 + dx, y as f64 + dy);
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    if !(lo < hi) {
        return Err(Error::Measurement(
            "levelling: no measured point near the line".into(),
        ));
    }
    let (lo, hi) = (lo.min(0.0), hi.max(0.0));
    let w = AlongLine::new(&table, strain.measure, lo, hi)?;
    let mut responder = Responder::new(model, shape_order);
    let field_at = |x: f64, y: f64| {
        let s = w.at(along(x, y));
        [tx * s, ty * s]
    };
    let mut points = Vec::with_capacity(sides.len());
    for (k, &s) in sides.iter().enumerate() {
        if s == 0 {
            points.push(Point::invalid(Status::Unreached));
            continue;
        }
        let side = (s / 2) * 2 + 1;
        let (x, y) = grid.position_of(k);
        let [u, v] = responder.response(&field_at, x, y, side);
        let mut p = Point::from_warp(Warp::translation(u, v));
        p.subset_px = side as u16;
        points.push(p);
    }
    let field = Field { grid, points };
    let strained = compute_strain(&field, strain, largest)?;
    let eyy = ProfileComponent::Eyy.values_from_strain(&field, &strained);
    let profile = line.sample(&grid, &eyy)?;
    Ok(Levelled {
        points: profile,
        extrapolated_px: (table[0].0 + reach).max(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::footprint::Footprint;
    use crate::field::Grid;

    fn full_footprint(grid: Grid, side: u32) -> Footprint {
        Footprint {
            grid,
            runs: vec![[grid.len() as u32, side]],
        }
    }

    #[test]
    fn uniform_strain_is_levelled_to_itself_in_every_measure() {
        let grid = Grid {
            x0: 20,
            y0: 20,
            step: 7,
            nx: 9,
            ny: 40,
        };
        let line = ProfileLine {
            from: (48.0, 34.0),
            to: (48.0, 260.0),
            width: 14.0,
        };
        for measure in StrainMeasure::ALL {
            let opts = StrainOptions {
                measure,
                ..StrainOptions::DEFAULT
            };
            let table = vec![(-100.0, 0.02), (0.0, 0.02), (400.0, 0.02)];
            let l = levelled_profile(
                &table,
                &line,
                &full_footprint(grid, 15),
                SubsetModel::Uniform,
                1,
                &opts,
            )
            .unwrap();
            assert!(l.points.len() > 50);
            let ok: Vec<f64> = l
                .points
                .iter()
                .filter(|p| p.1.is_finite())
                .map(|p| p.1)
                .collect();
            assert!(ok.len() > 50, "{measure:?}");
            for v in ok {
                assert!((v - 0.02).abs() < 1e-9, "{measure:?}: {v}");
            }
            assert_eq!(l.extrapolated_px, 0.0);
        }
    }

    #[test]
    fn a_step_is_smoothed_over_the_subset_and_window_and_a_short_table_is_reported() {
        let grid = Grid {
            x0: 20,
            y0: 20,
            step: 7,
            nx: 9,
            ny: 40,
        };
        let line = ProfileLine {
            from: (48.0, 104.0),
            to: (48.0, 260.0),
            width: 0.0,
        };
        // E_yy 0.01 before d = 50 px, 0.03 after: the levelled profile climbs over about the
        // VSG (43 px) and is exact far from the step
        let table = vec![(-200.0, 0.01), (50.0, 0.01), (50.001, 0.03), (400.0, 0.03)];
        let opts = StrainOptions::DEFAULT;
        let l = levelled_profile(
            &table,
            &line,
            &full_footprint(grid, 15),
            SubsetModel::Uniform,
            1,
            &opts,
        )
        .unwrap();
        let at = |d: f64| crate::compare::interpolate(&l.points, d);
        assert!((at(0.0) - 0.01).abs() < 1e-6, "{}", at(0.0));
        assert!((at(140.0) - 0.03).abs() < 1e-6, "{}", at(140.0));
        let mid = at(50.0);
        assert!((mid - 0.02).abs() < 2e-3, "{mid}");
        // the filter reaches 7 (subset) + 14 (window) + 7 (bilinear) px: exact beyond that
        for &(d, v) in &l.points {
            let want = if d <= 50.0 - 28.5 {
                0.01
            } else if d >= 50.0 + 28.5 {
                0.03
            } else {
                continue;
            };
            assert!((v - want).abs() < 1e-9, "{d}: {v}");
        }
        // inside it the cubic window rings by a few per cent of the step
        assert!(l.points.iter().all(|p| (0.0095..0.0305).contains(&p.1)));
        assert!(at(35.0) < 0.01 && at(63.0) > 0.03);
        assert_eq!(l.extrapolated_px, 0.0);
        // a table that starts at the line's start: the filter reads 7.5 + 21 px before it
        let short = vec![(0.0, 0.01), (50.0, 0.01), (50.001, 0.03), (400.0, 0.03)];
        let l = levelled_profile(
            &short,
            &line,
            &full_footprint(grid, 15),
            SubsetModel::Uniform,
            1,
            &opts,
        )
        .unwrap();
        assert!(
            (l.extrapolated_px - (8.0 + 21.0)).abs() < 1.01,
            "{}",
            l.extrapolated_px
        );
    }
}
