//! Line profiles of a grid field: values sampled along a segment, averaged across a band.
//!
//! Stations lie every `step/2` px along the segment from `(x0, y0)` to `(x1, y1)` (px, reference
//! frame), the last at the end point. At each station the field is sampled bilinearly at points
//! every `step/2` px across the band of width `W` (perpendicular to the line, centred on it; one
//! sample on the line when `W < step/2`). Bilinear sampling ignores invalid (NaN) grid points by
//! renormalising the weights of the valid corners; a sample with no valid corner, or outside the
//! grid, is skipped. The station value is the mean of its samples, NaN when there are none.
//! Written as CSV by [`crate::output::profile_csv`].

use crate::error::{Error, Result};
use crate::field::{Field, Grid};
use crate::strain::StrainField;

/// A field component a profile can follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProfileComponent {
    /// Displacement along x (px).
    U,
    /// Displacement along y (px).
    V,
    /// Green–Lagrange E_xx.
    Exx,
    /// Green–Lagrange E_yy.
    Eyy,
    /// Green–Lagrange E_xy (tensor shear).
    Exy,
    /// ZNCC of the match.
    Zncc,
}

impl std::str::FromStr for ProfileComponent {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "u" => ProfileComponent::U,
            "v" => ProfileComponent::V,
            "exx" => ProfileComponent::Exx,
            "eyy" => ProfileComponent::Eyy,
            "exy" => ProfileComponent::Exy,
            "zncc" => ProfileComponent::Zncc,
            other => {
                return Err(Error::param(format!(
                    "component '{other}': expected u, v, exx, eyy, exy or zncc"
                )))
            }
        })
    }
}

impl ProfileComponent {
    /// The component's values per grid point (NaN where invalid); strain values come from
    /// `strain` (per point, e.g. the columns of a parsed field.csv).
    pub fn values(
        self,
        field: &Field,
        strain: &[crate::strain::kinematics::GreenLagrange],
    ) -> Vec<f64> {
        field
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| {
                if !p.is_ok() {
                    return f64::NAN;
                }
                let e = strain.get(k);
                match self {
                    ProfileComponent::U => p.warp.u,
                    ProfileComponent::V => p.warp.v,
                    ProfileComponent::Zncc => p.zncc,
                    ProfileComponent::Exx => e.map_or(f64::NAN, |e| e.exx),
                    ProfileComponent::Eyy => e.map_or(f64::NAN, |e| e.eyy),
                    ProfileComponent::Exy => e.map_or(f64::NAN, |e| e.exy),
                }
            })
            .collect()
    }

    /// The component's values from a computed strain field (NaN where not ok).
    pub fn values_from_strain(self, field: &Field, strain: &StrainField) -> Vec<f64> {
        let e: Vec<_> = strain
            .values
            .iter()
            .zip(&strain.status)
            .map(|(v, s)| {
                if *s == crate::strain::StrainStatus::Ok {
                    *v
                } else {
                    crate::strain::kinematics::GreenLagrange {
                        exx: f64::NAN,
                        eyy: f64::NAN,
                        exy: f64::NAN,
                    }
                }
            })
            .collect();
        self.values(field, &e)
    }
}

/// The bilinear cell of pixel (x, y) on `grid`: its lower corner (i0, j0) and the fractions
/// (fx, fy) towards the next corners; None outside the grid (1e-9 grid units of slack).
fn cell(grid: &Grid, x: f64, y: f64) -> Option<(usize, usize, f64, f64)> {
    let s = grid.step as f64;
    let gx = (x - grid.x0 as f64) / s;
    let gy = (y - grid.y0 as f64) / s;
    let (mx, my) = ((grid.nx - 1) as f64, (grid.ny - 1) as f64);
    if !(gx >= -1e-9 && gy >= -1e-9 && gx <= mx + 1e-9 && gy <= my + 1e-9) {
        return None;
    }
    let (gx, gy) = (gx.clamp(0.0, mx), gy.clamp(0.0, my));
    let (i0, j0) = (gx.floor() as usize, gy.floor() as usize);
    Some((i0, j0, gx - i0 as f64, gy - j0 as f64))
}

/// The corners of pixel (x, y)'s cell with a positive weight: (grid index, bilinear weight),
/// in the order (i0, j0), (i0, j0 + 1), (i0 + 1, j0), (i0 + 1, j0 + 1).
fn corners(grid: &Grid, x: f64, y: f64) -> impl Iterator<Item = (usize, f64)> {
    let c = cell(grid, x, y);
    let (nx, ny) = (grid.nx, grid.ny);
    [(0, 0), (0, 1), (1, 0), (1, 1)]
        .into_iter()
        .filter_map(move |(di, dj)| {
            let (i0, j0, fx, fy) = c?;
            let wgt = [1.0 - fx, fx][di] * [1.0 - fy, fy][dj];
            let (i, j) = (i0 + di, j0 + dj);
            (wgt > 0.0 && i < nx && j < ny).then_some((j * nx + i, wgt))
        })
}

/// Bilinear sample of `values` on `grid` at pixel (x, y), ignoring NaN corners.
pub fn sample(grid: &Grid, values: &[f64], x: f64, y: f64) -> f64 {
    let (mut sw, mut sv) = (0.0, 0.0);
    for (k, wgt) in corners(grid, x, y) {
        let v = values.get(k).copied().unwrap_or(f64::NAN);
        if v.is_finite() {
            sw += wgt;
            sv += wgt * v;
        }
    }
    if sw > 1e-12 {
        sv / sw
    } else {
        f64::NAN
    }
}

/// A profile's line: from `from` (distance 0) to `to`, averaged across a band of `width` (all
/// px, reference frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfileLine {
    /// Start point (px).
    pub from: (f64, f64),
    /// End point (px).
    pub to: (f64, f64),
    /// Band width across the line (px).
    pub width: f64,
}

impl ProfileLine {
    /// Length of the line (px).
    pub fn length(&self) -> f64 {
        (self.to.0 - self.from.0).hypot(self.to.1 - self.from.1)
    }

    /// Unit vector from `from` toward `to` (NaN for a line of zero length).
    pub fn direction(&self) -> (f64, f64) {
        let l = self.length();
        ((self.to.0 - self.from.0) / l, (self.to.1 - self.from.1) / l)
    }

    /// [`line_profile`] of `values` on `grid` along this line.
    pub fn sample(&self, grid: &Grid, values: &[f64]) -> Result<Vec<(f64, f64)>> {
        line_profile(grid, values, self.from, self.to, self.width)
    }

    /// The line's band on `grid` (its stations and sample points).
    pub(crate) fn band(&self, grid: &Grid) -> Result<Band> {
        Band::new(grid, self.from, self.to, self.width)
    }
}

/// The most samples (stations x samples across the band) a profile takes.
pub(crate) const MAX_PROFILE_SAMPLES: usize = 10_000_000;

/// (distance along the line in px, band-averaged value) pairs; see the module docs.
pub fn line_profile(
    grid: &Grid,
    values: &[f64],
    from: (f64, f64),
    to: (f64, f64),
    width: f64,
) -> Result<Vec<(f64, f64)>> {
    if values.len() != grid.len() {
        return Err(Error::Mismatch(format!(
            "{} values for a grid of {} points",
            values.len(),
            grid.len()
        )));
    }
    let band = Band::new(grid, from, to, width)?;
    let mut out = Vec::with_capacity(band.dists.len());
    for &d in &band.dists {
        let (mut n, mut s) = (0usize, 0.0);
        for (x, y) in band.points(d) {
            let v = sample(grid, values, x, y);
            if v.is_finite() {
                n += 1;
                s += v;
            }
        }
        out.push((d, if n > 0 { s / n as f64 } else { f64::NAN }));
    }
    Ok(out)
}

/// A line's band on a grid: its stations and the sample points across each (module docs).
pub(crate) struct Band {
    /// Distance of each station from the start (px).
    pub(crate) dists: Vec<f64>,
    from: (f64, f64),
    /// Unit vector along the line.
    t: (f64, f64),
    /// Samples on each side of the line.
    across: i64,
    /// Sample spacing (px): half the grid step.
    h: f64,
}

impl Band {
    /// The band of width `width` px along `from`→`to` on `grid`, checked: finite ends, non-zero
    /// length, at most [`MAX_PROFILE_SAMPLES`] samples.
    pub(crate) fn new(grid: &Grid, from: (f64, f64), to: (f64, f64), width: f64) -> Result<Band> {
        if ![from.0, from.1, to.0, to.1, width]
            .iter()
            .all(|v| v.is_finite())
            || width < 0.0
        {
            return Err(Error::param(
                "profile: finite end points and width >= 0 needed",
            ));
        }
        if grid.step == 0 || grid.is_empty() {
            return Err(Error::param("profile: empty grid"));
        }
        let (dx, dy) = (to.0 - from.0, to.1 - from.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len == 0.0 {
            return Err(Error::param("profile: the line has zero length"));
        }
        let h = grid.step as f64 / 2.0;
        let stations = (len / h).floor() + 1.0;
        let across = (width / 2.0 / h).floor();
        let samples = stations * (2.0 * across + 1.0);
        if samples > MAX_PROFILE_SAMPLES as f64 {
            return Err(Error::param(format!(
                "profile: a line of {len:.0} px with a band {width} px wide takes {samples:.3e} \
                 samples (every {h} px along and across), over the limit of {MAX_PROFILE_SAMPLES}; \
                 the grid spans {} x {} px",
                (grid.nx - 1) * grid.step + 1,
                (grid.ny - 1) * grid.step + 1
            )));
        }
        let stations = stations as usize;
        let mut dists: Vec<f64> = (0..stations).map(|k| k as f64 * h).collect();
        if len - dists[stations - 1] > 1e-9 {
            dists.push(len);
        }
        Ok(Band {
            dists,
            from,
            t: (dx / len, dy / len),
            across: across as i64,
            h,
        })
    }

    /// The sample points (px) across the band at the station `d` px along the line.
    pub(crate) fn points(&self, d: f64) -> impl Iterator<Item = (f64, f64)> + '_ {
        let (tx, ty) = self.t;
        let (nx, ny) = (-ty, tx);
        let (px, py) = (self.from.0 + tx * d, self.from.1 + ty * d);
        (-self.across..=self.across).map(move |a| {
            let o = a as f64 * self.h;
            (px + nx * o, py + ny * o)
        })
    }

    /// Each station's value as a weighted sum of grid values, for values finite exactly where
    /// `finite(k)`: `(grid index, weight)` pairs (sorted by index; empty: the station is NaN).
    /// The same sampling as [`line_profile`] (the mean over samples of each sample's bilinear
    /// weights renormalised over its finite corners), folded into one weight per grid point.
    pub(crate) fn weights(
        &self,
        grid: &Grid,
        finite: impl Fn(usize) -> bool,
    ) -> Vec<Vec<(usize, f64)>> {
        let mut taps: Vec<(usize, f64)> = Vec::new();
        self.dists
            .iter()
            .map(|&d| {
                taps.clear();
                let mut n = 0usize;
                for (x, y) in self.points(d) {
                    let start = taps.len();
                    let mut sw = 0.0;
                    for (k, wgt) in corners(grid, x, y) {
                        if finite(k) {
                            sw += wgt;
                            taps.push((k, wgt));
                        }
                    }
                    if sw > 1e-12 {
                        n += 1;
                        for t in &mut taps[start..] {
                            t.1 /= sw;
                        }
                    } else {
                        taps.truncate(start);
                    }
                }
                taps.sort_by_key(|t| t.0);
                let mut merged: Vec<(usize, f64)> = Vec::new();
                for &(k, wgt) in &taps {
                    match merged.last_mut() {
                        Some(last) if last.0 == k => last.1 += wgt,
                        _ => merged.push((k, wgt)),
                    }
                }
                for t in &mut merged {
                    t.1 /= n as f64;
                }
                merged
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_field_is_reproduced_and_holes_are_ignored() {
        let grid = Grid {
            x0: 5,
            y0: 5,
            step: 4,
            nx: 10,
            ny: 8,
        };
        let mut vals: Vec<f64> = (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                0.5 * x as f64 - 0.25 * y as f64
            })
            .collect();
        let p = line_profile(&grid, &vals, (5.0, 9.0), (37.0, 9.0), 6.0).unwrap();
        assert_eq!(p.len(), 17);
        for (d, v) in &p {
            assert!(
                (v - (0.5 * (5.0 + d) - 0.25 * 9.0)).abs() < 1e-12,
                "{d} {v}"
            );
        }
        vals[grid.nx * 2 + 3] = f64::NAN;
        let q = line_profile(&grid, &vals, (5.0, 13.0), (37.0, 13.0), 0.0).unwrap();
        // only the station exactly on the hole has no valid corner with weight
        let nan: Vec<f64> = q
            .iter()
            .filter(|(_, v)| v.is_nan())
            .map(|(d, _)| *d)
            .collect();
        assert_eq!(nan, vec![12.0]);
        let r = line_profile(&grid, &vals, (100.0, 100.0), (120.0, 100.0), 0.0).unwrap();
        assert!(r.iter().all(|(_, v)| v.is_nan()));
    }
}
