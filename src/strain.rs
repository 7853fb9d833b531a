//! Strain from a displacement field: local polynomial fits over windows of grid points.
//!
//! For every grid point with a measured displacement, u and v are each fitted by least squares
//! over the `w x w` window of grid points centred on it (default 5 x 5, odd sizes 3–15) with a
//! full 2-D polynomial of order `p` (default 3):
//!
//! ```text
//! f(ξ, η) = Σ_{a+b ≤ p} c_ab ξ^a η^b          (order 1: 3 terms, 2: 6 terms, 3: 10 terms)
//! ```
//!
//! in centred, scaled coordinates `ξ = di / h`, `η = dj / h` with `di, dj ∈ −h..h` the grid-index
//! offsets from the centre and `h = (w − 1)/2`, so every coordinate lies in [−1, 1] and the fit
//! stays well conditioned. The derivatives at the centre are the first-order coefficients:
//! `∂f/∂x = c_10 / (h · step)`, `∂f/∂y = c_01 / (h · step)` (step in px), giving the displacement
//! gradient `u_x, u_y, v_x, v_y` and from it the Green–Lagrange strain ([`crate::kinematics`]):
//!
//! ```text
//! E_xx = u_x + ½(u_x² + v_x²),  E_yy = v_y + ½(u_y² + v_y²),  E_xy = ½(u_y + v_x + u_x·u_y + v_x·v_y)
//! ```
//!
//! (dimensionless, tensor shear; zero for rigid rotations).
//!
//! **Full windows** are a fixed linear filter: the two derivative kernels (rows `c_10`, `c_01` of
//! the pseudo-inverse `(AᵀA)⁻¹Aᵀ` of the design matrix) are computed once and applied as a
//! correlation (for a 5 x 5 cubic fit they are 2-D Savitzky–Golay kernels).
//!
//! **Partial windows** (invalid points inside, or the window reaching past the grid edge, where
//! points are simply missing) are fitted from the points present, when there are at least
//! `terms + 2` of them and they are well spread: the normal matrix `AᵀA` of the present points
//! is factored by Cholesky and every pivot must keep at least [`MIN_PIVOT`] of its diagonal entry
//! (the squared sine of the angle between a basis column and the span of the previous ones);
//! collinear or clustered points fail this and the point is reported
//! [`StrainStatus::TooFewNeighbours`] instead of being solved. A point without a displacement of
//! its own is [`StrainStatus::NoDisplacement`]. Values of points that are not ok are NaN.
//! (A cubic needs four distinct offsets in each direction, so with a 5 x 5 cubic fit the
//! outermost row and column of the grid, whose windows hold only three, get no strain.)
//! A partial window's kernels depend only on which positions are present, so each worker keeps
//! them for up to `KERNEL_CACHE` (1,024) patterns (the grid edges repeat a few patterns many times).
//!
//! The virtual strain gauge (the length over which strain is averaged) is
//! `VSG = (w − 1)·step + subset` px.
//!
//! Each point is computed independently from its window in a fixed order, so results are
//! identical for any thread count (rows run in parallel with rayon).

use crate::error::{Error, Result};
use crate::field::{Field, Grid};
use crate::kinematics::{Gradient, GreenLagrange};
use rayon::prelude::*;
use serde::Serialize;

/// Largest polynomial order supported (10 terms).
pub const MAX_ORDER: usize = 3;
const MAX_TERMS: usize = 10;

/// Partial-window kernels kept per worker (each at most 2 x 225 values).
const KERNEL_CACHE: usize = 1024;

/// Smallest accepted Cholesky pivot of the normal matrix relative to its diagonal entry.
pub const MIN_PIVOT: f64 = 1e-6;

/// Strain settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct StrainOptions {
    /// Window side in grid points (odd, 3..=15).
    pub window: usize,
    /// Polynomial order (1, 2 or 3).
    pub order: usize,
}

impl Default for StrainOptions {
    fn default() -> Self {
        StrainOptions {
            window: 5,
            order: 3,
        }
    }
}

impl StrainOptions {
    /// Number of polynomial terms, `(p + 1)(p + 2)/2`.
    pub fn terms(&self) -> usize {
        (self.order + 1) * (self.order + 2) / 2
    }

    pub fn validate(&self) -> Result<()> {
        if self.window.is_multiple_of(2) || !(3..=15).contains(&self.window) {
            return Err(Error::param(format!(
                "strain window {}: must be odd, 3..15 grid points",
                self.window
            )));
        }
        if !(1..=MAX_ORDER).contains(&self.order) {
            return Err(Error::param(format!(
                "strain order {}: must be 1, 2 or 3",
                self.order
            )));
        }
        if self.window * self.window < self.terms() + 2 {
            return Err(Error::param(format!(
                "strain window {0} x {0} is too small for an order-{1} fit ({2} terms need at least {3} points)",
                self.window,
                self.order,
                self.terms(),
                self.terms() + 2
            )));
        }
        Ok(())
    }

    /// Virtual strain gauge `(window − 1)·step + subset` in px.
    pub fn vsg_px(&self, step: usize, subset: usize) -> f64 {
        ((self.window - 1) * step + subset) as f64
    }
}

/// Why a grid point has (or has no) strain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrainStatus {
    /// Fitted.
    Ok,
    /// The point itself has no valid displacement.
    NoDisplacement,
    /// Too few valid points in the window, or not spread enough to fit the polynomial.
    TooFewNeighbours,
}

impl StrainStatus {
    pub const ALL: [StrainStatus; 3] = [
        StrainStatus::Ok,
        StrainStatus::NoDisplacement,
        StrainStatus::TooFewNeighbours,
    ];
    /// Stable numeric code (written to files).
    pub fn code(self) -> u8 {
        self as u8
    }
    pub fn name(self) -> &'static str {
        match self {
            StrainStatus::Ok => "ok",
            StrainStatus::NoDisplacement => "no-displacement",
            StrainStatus::TooFewNeighbours => "too-few-neighbours",
        }
    }
}

/// Strain on the grid of a displacement field.
#[derive(Clone, Debug, PartialEq)]
pub struct StrainField {
    pub grid: Grid,
    pub window: usize,
    pub order: usize,
    /// Virtual strain gauge (px).
    pub vsg_px: f64,
    /// Green–Lagrange strain per point (NaN where the status is not ok).
    pub values: Vec<GreenLagrange>,
    /// Displacement gradient per point (NaN where the status is not ok).
    pub gradients: Vec<Gradient>,
    pub status: Vec<StrainStatus>,
}

impl StrainField {
    /// Number of points with each status, in [`StrainStatus::ALL`] order.
    pub fn status_counts(&self) -> Vec<(StrainStatus, usize)> {
        StrainStatus::ALL
            .iter()
            .map(|&s| (s, self.status.iter().filter(|&&t| t == s).count()))
            .collect()
    }
}

/// The polynomial basis on one window: exponents and basis values at every window offset.
struct Basis {
    h: usize,
    w: usize,
    terms: usize,
    /// Basis values per window position (row-major over dj, di).
    phi: Vec<[f64; MAX_TERMS]>,
}

impl Basis {
    fn new(opts: &StrainOptions) -> Basis {
        let h = opts.window / 2;
        let w = opts.window;
        let mut exps = Vec::new();
        for d in 0..=opts.order {
            for b in 0..=d {
                exps.push((d - b, b));
            }
        }
        let s = h as f64;
        let mut phi = Vec::with_capacity(w * w);
        for dj in 0..w {
            for di in 0..w {
                let xi = (di as f64 - s) / s;
                let eta = (dj as f64 - s) / s;
                let mut row = [0.0; MAX_TERMS];
                for (t, &(a, b)) in exps.iter().enumerate() {
                    row[t] = xi.powi(a as i32) * eta.powi(b as i32);
                }
                phi.push(row);
            }
        }
        Basis {
            h,
            w,
            terms: exps.len(),
            phi,
        }
    }

    /// Derivative kernels (∂/∂ξ, ∂/∂η at the centre) over the window positions `present`, or
    /// None when the points are too few or badly spread.
    fn kernels(&self, present: &[usize], kx: &mut Vec<f64>, ky: &mut Vec<f64>) -> bool {
        let t = self.terms;
        kx.clear();
        ky.clear();
        if present.len() < t + 2 {
            return false;
        }
        // normal matrix (lower triangle)
        let mut m = [[0.0f64; MAX_TERMS]; MAX_TERMS];
        for &p in present {
            let f = &self.phi[p];
            for r in 0..t {
                for c in 0..=r {
                    m[r][c] += f[r] * f[c];
                }
            }
        }
        // Cholesky M = L Lᵀ with a relative pivot check
        let mut l = [[0.0f64; MAX_TERMS]; MAX_TERMS];
        for i in 0..t {
            for j in 0..=i {
                let s = m[i][j]
                    - l[i][..j]
                        .iter()
                        .zip(&l[j][..j])
                        .map(|(a, b)| a * b)
                        .sum::<f64>();
                if i == j {
                    if s.is_nan() || s <= MIN_PIVOT * m[i][i] {
                        return false;
                    }
                    l[i][i] = s.sqrt();
                } else {
                    l[i][j] = s / l[j][j];
                }
            }
        }
        // z_r = M⁻¹ e_r for r = 1 (ξ) and 2 (η); kernel value at p is z_r · φ(p)
        let solve = |r: usize| {
            let mut y = [0.0f64; MAX_TERMS];
            for i in 0..t {
                let mut s = if i == r { 1.0 } else { 0.0 };
                for k in 0..i {
                    s -= l[i][k] * y[k];
                }
                y[i] = s / l[i][i];
            }
            let mut z = [0.0f64; MAX_TERMS];
            for i in (0..t).rev() {
                let mut s = y[i];
                for k in i + 1..t {
                    s -= l[k][i] * z[k];
                }
                z[i] = s / l[i][i];
            }
            z
        };
        let (zx, zy) = (solve(1), solve(2));
        for &p in present {
            let f = &self.phi[p];
            kx.push((0..t).map(|i| zx[i] * f[i]).sum());
            ky.push((0..t).map(|i| zy[i] * f[i]).sum());
        }
        true
    }
}

/// The derivative kernels of a full window (∂/∂x, ∂/∂y at the centre, per px of grid step 1,
/// i.e. to be divided by the step), row-major over the window: the fixed linear filter that a
/// full-window fit amounts to.
pub fn full_window_kernels(opts: &StrainOptions) -> Result<(Vec<f64>, Vec<f64>)> {
    opts.validate()?;
    let basis = Basis::new(opts);
    let all: Vec<usize> = (0..basis.w * basis.w).collect();
    let (mut kx, mut ky) = (Vec::new(), Vec::new());
    if !basis.kernels(&all, &mut kx, &mut ky) {
        return Err(Error::param("full window fit is singular"));
    }
    let s = basis.h as f64;
    Ok((
        kx.iter().map(|k| k / s).collect(),
        ky.iter().map(|k| k / s).collect(),
    ))
}

/// Strain of a displacement field; `subset` (px) only enters the reported VSG.
pub fn compute_strain(field: &Field, opts: &StrainOptions, subset: usize) -> Result<StrainField> {
    opts.validate()?;
    let grid = field.grid;
    if field.points.len() != grid.len() {
        return Err(Error::Mismatch(format!(
            "field has {} points but its grid {} x {} has {}",
            field.points.len(),
            grid.nx,
            grid.ny,
            grid.len()
        )));
    }
    if grid.step == 0 {
        return Err(Error::param("grid step 0"));
    }
    let basis = Basis::new(opts);
    let all: Vec<usize> = (0..basis.w * basis.w).collect();
    let (mut fkx, mut fky) = (Vec::new(), Vec::new());
    if !basis.kernels(&all, &mut fkx, &mut fky) {
        return Err(Error::param("full window fit is singular"));
    }
    let scale = 1.0 / (basis.h as f64 * grid.step as f64);
    // displacements with NaN where invalid
    let uv: Vec<(f64, f64)> = field
        .points
        .iter()
        .map(|p| {
            if p.is_ok() && p.warp.u.is_finite() && p.warp.v.is_finite() {
                (p.warp.u, p.warp.v)
            } else {
                (f64::NAN, f64::NAN)
            }
        })
        .collect();
    let (nx, ny) = (grid.nx, grid.ny);
    let h = basis.h as i64;
    let w = basis.w;
    let nan_g = Gradient {
        ux: f64::NAN,
        uy: f64::NAN,
        vx: f64::NAN,
        vy: f64::NAN,
    };
    // kernels of partial windows by their pattern of present positions (a bit set over the
    // at most 15 x 15 window): edges and hole borders repeat a few patterns many times, and a
    // pattern's kernels are a pure function of it, so caching changes no value
    type Kernels = Option<(Vec<f64>, Vec<f64>)>;
    let rows: Vec<Vec<(Gradient, StrainStatus)>> = (0..ny)
        .into_par_iter()
        .map_init(
            || (std::collections::HashMap::<[u64; 4], Kernels>::new(), None),
            |(cache, scratch), j| {
                let mut present = Vec::with_capacity(w * w);
                let mut vals: Vec<(f64, f64)> = Vec::with_capacity(w * w);
                (0..nx)
                    .map(|i| {
                        if uv[j * nx + i].0.is_nan() {
                            return (nan_g, StrainStatus::NoDisplacement);
                        }
                        present.clear();
                        vals.clear();
                        for dj in 0..w {
                            let y = j as i64 + dj as i64 - h;
                            if y < 0 || y >= ny as i64 {
                                continue;
                            }
                            for di in 0..w {
                                let x = i as i64 + di as i64 - h;
                                if x < 0 || x >= nx as i64 {
                                    continue;
                                }
                                let q = uv[y as usize * nx + x as usize];
                                if q.0.is_nan() {
                                    continue;
                                }
                                present.push(dj * w + di);
                                vals.push(q);
                            }
                        }
                        let (ax, ay) = if present.len() == w * w {
                            (&fkx, &fky)
                        } else {
                            let mut key = [0u64; 4];
                            for &p in &present {
                                key[p / 64] |= 1 << (p % 64);
                            }
                            let fit = || {
                                let (mut kx, mut ky) = (Vec::new(), Vec::new());
                                basis
                                    .kernels(&present, &mut kx, &mut ky)
                                    .then_some((kx, ky))
                            };
                            // bounded: a field full of random holes would make every window new
                            let entry = if cache.len() < KERNEL_CACHE || cache.contains_key(&key) {
                                cache.entry(key).or_insert_with(fit)
                            } else {
                                *scratch = fit();
                                &mut *scratch
                            };
                            match entry {
                                Some((kx, ky)) => (&*kx, &*ky),
                                None => return (nan_g, StrainStatus::TooFewNeighbours),
                            }
                        };
                        let (mut ux, mut uy, mut vx, mut vy) = (0.0, 0.0, 0.0, 0.0);
                        for (k, &(u, v)) in vals.iter().enumerate() {
                            ux += ax[k] * u;
                            uy += ay[k] * u;
                            vx += ax[k] * v;
                            vy += ay[k] * v;
                        }
                        (
                            Gradient {
                                ux: ux * scale,
                                uy: uy * scale,
                                vx: vx * scale,
                                vy: vy * scale,
                            },
                            StrainStatus::Ok,
                        )
                    })
                    .collect()
            },
        )
        .collect();
    let n = grid.len();
    let mut gradients = Vec::with_capacity(n);
    let mut status = Vec::with_capacity(n);
    for (g, s) in rows.into_iter().flatten() {
        gradients.push(g);
        status.push(s);
    }
    let values = gradients.iter().map(Gradient::green_lagrange).collect();
    Ok(StrainField {
        grid,
        window: opts.window,
        order: opts.order,
        vsg_px: opts.vsg_px(grid.step, subset),
        values,
        gradients,
        status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Point, Status, Warp};

    fn field_from(grid: Grid, f: impl Fn(f64, f64) -> (f64, f64)) -> Field {
        let points = (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                let (u, v) = f(x as f64, y as f64);
                Point {
                    warp: Warp::translation(u, v),
                    zncc: 1.0,
                    iterations: 1,
                    status: Status::Ok,
                    sigma_u: f64::NAN,
                    sigma_v: f64::NAN,
                }
            })
            .collect();
        Field { grid, points }
    }

    #[test]
    fn cached_partial_window_kernels_give_the_fits_of_each_window() {
        // random holes: more distinct window patterns than the cache keeps, so both the cached
        // and the uncached path run; every gradient must equal its own window's direct fit
        let grid = Grid {
            x0: 0,
            y0: 0,
            step: 5,
            nx: 120,
            ny: 120,
        };
        let mut f = field_from(grid, |x, y| {
            (1e-3 * x + 2e-6 * x * y, -4e-3 * y + 1e-6 * x * x)
        });
        let mut state = 12345u64;
        for p in &mut f.points {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            if (state >> 33).is_multiple_of(5) {
                *p = Point::invalid(Status::Diverged);
            }
        }
        let opts = StrainOptions::default();
        // one thread: one cache sees every pattern and overflows; two threads: the same values
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let s = one.install(|| compute_strain(&f, &opts, 15).unwrap());
        let s2 = compute_strain(&f, &opts, 15).unwrap();
        let bits = |s: &StrainField| -> Vec<[u64; 4]> {
            s.gradients
                .iter()
                .map(|g| [g.ux, g.uy, g.vx, g.vy].map(f64::to_bits))
                .collect()
        };
        assert!(bits(&s) == bits(&s2), "1 and 2 threads differ");
        let basis = Basis::new(&opts);
        let (w, h) = (basis.w, basis.h as i64);
        let mut patterns = std::collections::HashSet::new();
        let (mut kx, mut ky) = (Vec::new(), Vec::new());
        let mut checked = 0;
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                if !f.points[j * grid.nx + i].is_ok() {
                    continue;
                }
                let (mut present, mut vals) = (Vec::new(), Vec::new());
                for dj in 0..w {
                    for di in 0..w {
                        let (x, y) = (i as i64 + di as i64 - h, j as i64 + dj as i64 - h);
                        if x < 0 || y < 0 || x >= grid.nx as i64 || y >= grid.ny as i64 {
                            continue;
                        }
                        let q = f.points[y as usize * grid.nx + x as usize];
                        if q.is_ok() {
                            present.push(dj * w + di);
                            vals.push((q.warp.u, q.warp.v));
                        }
                    }
                }
                patterns.insert(present.clone());
                let k = j * grid.nx + i;
                if !basis.kernels(&present, &mut kx, &mut ky) {
                    assert_eq!(s.status[k], StrainStatus::TooFewNeighbours);
                    continue;
                }
                let (mut ux, mut vy) = (0.0, 0.0);
                for (n, &(u, v)) in vals.iter().enumerate() {
                    ux += kx[n] * u;
                    vy += ky[n] * v;
                }
                let scale = 1.0 / (basis.h as f64 * grid.step as f64);
                assert_eq!(s.status[k], StrainStatus::Ok);
                assert_eq!(s.gradients[k].ux.to_bits(), (ux * scale).to_bits());
                assert_eq!(s.gradients[k].vy.to_bits(), (vy * scale).to_bits());
                checked += 1;
            }
        }
        assert!(checked > 10_000);
        assert!(
            patterns.len() > 2 * KERNEL_CACHE,
            "{} patterns",
            patterns.len()
        );
    }

    #[test]
    fn cubic_fields_are_differentiated_exactly_even_at_the_edges() {
        let grid = Grid {
            x0: 10,
            y0: 20,
            step: 7,
            nx: 12,
            ny: 9,
        };
        let f = |x: f64, y: f64| {
            let (a, b) = (x * 1e-2, y * 1e-2);
            (
                0.3 + 0.01 * a - 0.02 * b + 0.003 * a * a * b,
                -0.1 + 0.02 * a * b + 0.004 * b * b * b,
            )
        };
        let s = compute_strain(&field_from(grid, f), &StrainOptions::default(), 15).unwrap();
        assert_eq!(s.vsg_px, 43.0);
        for k in 0..grid.len() {
            let (i, j) = (k % grid.nx, k / grid.nx);
            let rim = i == 0 || i == grid.nx - 1 || j == 0 || j == grid.ny - 1;
            if rim {
                // on the outermost row/column the window holds 3 distinct offsets across the
                // edge, too few for a cubic in that direction: reported, not solved
                assert_eq!(s.status[k], StrainStatus::TooFewNeighbours);
                assert!(s.values[k].exx.is_nan());
                continue;
            }
            assert_eq!(s.status[k], StrainStatus::Ok);
            let (x, y) = grid.position_of(k);
            let (a, b) = (x as f64 * 1e-2, y as f64 * 1e-2);
            let want = [
                1e-2 * (0.01 + 0.006 * a * b),
                1e-2 * (-0.02 + 0.003 * a * a),
                1e-2 * (0.02 * b),
                1e-2 * (0.02 * a + 0.012 * b * b),
            ];
            let g = s.gradients[k];
            for (got, want) in [g.ux, g.uy, g.vx, g.vy].iter().zip(want) {
                assert!((got - want).abs() < 1e-12, "{got} vs {want}");
            }
        }
    }

    #[test]
    fn options_are_validated() {
        for (w, o) in [(4, 3), (3, 3), (17, 1), (5, 0), (5, 4)] {
            assert!(StrainOptions {
                window: w,
                order: o
            }
            .validate()
            .is_err());
        }
        assert!(StrainOptions {
            window: 3,
            order: 2
        }
        .validate()
        .is_ok());
    }
}
