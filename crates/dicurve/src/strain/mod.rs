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
//! gradient `u_x, u_y, v_x, v_y` and from it the Green–Lagrange strain ([`crate::strain::kinematics`]):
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
//! **Predicted uncertainty** ([`StrainField::sigma`]): every fit is linear in the displacements,
//! so the gradient at the centre is `u_x = Σ_i k^x_i u_i`, `u_y = Σ_i k^y_i u_i` (and likewise
//! for v) with `k^x`, `k^y` the window's derivative kernels in px⁻¹ (the full-window kernels, or
//! the partial window's own). With the points' predicted standard deviations `σ_u,i`, `σ_v,i`
//! ([`crate::field::Point::sigma_u`]) and **independent noise from point to point** (and between
//! u and v):
//!
//! ```text
//! V(u_x) = Σ_i (k^x_i)² σ_u,i²,  V(u_y) = Σ_i (k^y_i)² σ_u,i²,  C(u_x, u_y) = Σ_i k^x_i k^y_i σ_u,i²
//! ```
//!
//! (v alike with `σ_v,i`): for full windows a correlation of `σ²` with the squared (and the
//! product) kernels, done in the same pass as the gradient. The strain's standard deviation is the
//! first-order propagation of these through the Green–Lagrange formulas about the measured
//! gradient ([`Gradient::green_lagrange_sigma`]); for small gradients
//! `σ(E_xx) = σ(u_x)`, `σ(E_yy) = σ(v_y)`, `σ(E_xy) = ½ √(V(u_y) + V(v_x))`. It is NaN where the
//! strain is not ok or any point of the window lacks a finite σ.
//!
//! **Overlapping subsets.** With a grid step below the subset side L, neighbouring subsets share
//! pixels and their noise is correlated: for an even texture the errors of two first-order
//! subsets at offset (Δx, Δy) correlate by their overlap fraction
//! `ρ = max(0, 1 − |Δx|/L)·max(0, 1 − |Δy|/L)`. Along the derivative direction the kernel is a
//! difference, which cancels part of that shared noise; across it the weights share their sign,
//! which adds to it; for the 5 x 5 cubic fit at step 7 px and L = 15 px the second wins (the
//! independent-noise variance is about 1.3² too small). The variances above are therefore
//! multiplied by the full window's factors `F_x = Σ_ab k^x_a k^x_b ρ_ab / Σ_a (k^x_a)²` (and
//! `F_y` with k^y; the covariance terms by `√(F_x F_y)`), computed once per setting
//! ([`overlap_factors`]; L is the `subset` given to [`compute_strain`], 0 for none). This is
//! exact for even σ and full windows; partial windows and grown subsets take the same factors.
//! `tests/strain.rs` checks the result against the scatter of real correlations at step 7 and
//! step 15.
//!
//! Each point is computed independently from its window in a fixed order, so results are
//! identical for any thread count (rows run in parallel with rayon).

pub mod kinematics;
pub mod measure;
pub(crate) mod probes;
pub mod profile;
pub mod window_choice;
mod window_fit;

use crate::error::{Error, Result};
use crate::field::{Field, Grid};
use crate::serde_nan;
use crate::strain::kinematics::{Gradient, GradientVariance, GreenLagrange};
pub use crate::strain::measure::StrainMeasure;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
pub(crate) use window_fit::GradientOperator;
use window_fit::{Basis, WindowCache};

/// Largest polynomial order supported (10 terms).
pub const MAX_ORDER: usize = 3;

/// Smallest accepted Cholesky pivot of the normal matrix relative to its diagonal entry.
pub(crate) const MIN_PIVOT: f64 = 1e-6;

/// Strain settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct StrainOptions {
    /// Window side in grid points (odd, 3..=15).
    pub window: usize,
    /// Polynomial order (1, 2 or 3).
    pub order: usize,
    /// The strain tensor of the strain values and their σ ([`measure`]).
    pub measure: StrainMeasure,
}

impl Default for StrainOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl StrainOptions {
    /// The defaults (see [`crate::correlate::CorrelateOptions::DEFAULT`]).
    pub const DEFAULT: StrainOptions = StrainOptions {
        window: 5,
        order: 3,
        measure: StrainMeasure::Green,
    };

    /// Number of polynomial terms, `(p + 1)(p + 2)/2`.
    pub fn terms(&self) -> usize {
        (self.order + 1) * (self.order + 2) / 2
    }

    /// Checks the settings: window odd in 3..=15 with at least `terms() + 2` points, order
    /// 1..=3; the error's key is `strain_window` or `strain_order`.
    pub fn validate(&self) -> Result<()> {
        if self.window.is_multiple_of(2) || !(3..=15).contains(&self.window) {
            return Err(Error::setting(
                "strain_window",
                format!(
                    "strain window {}: must be odd, 3..15 grid points",
                    self.window
                ),
            ));
        }
        if !(1..=MAX_ORDER).contains(&self.order) {
            return Err(Error::setting(
                "strain_order",
                format!("strain order {}: must be 1, 2 or 3", self.order),
            ));
        }
        if self.window * self.window < self.terms() + 2 {
            return Err(Error::setting("strain_window", format!(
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
#[non_exhaustive]
pub enum StrainStatus {
    /// Fitted.
    Ok,
    /// The point itself has no valid displacement.
    NoDisplacement,
    /// Too few valid points in the window, or not spread enough to fit the polynomial.
    TooFewNeighbours,
}

impl StrainStatus {
    /// Every status, in [`StrainStatus::code`] order (`Ok` = 0 … `TooFewNeighbours` = 2).
    pub const ALL: [StrainStatus; 3] = [
        StrainStatus::Ok,
        StrainStatus::NoDisplacement,
        StrainStatus::TooFewNeighbours,
    ];
    /// Stable numeric code (written to files).
    pub fn code(self) -> u8 {
        self as u8
    }
    /// Kebab-case name, as written to files and reports (`"ok"`, `"no-displacement"`, ...).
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
    /// The displacement field's grid; every per-point vector is row-major over it.
    pub grid: Grid,
    /// Fit window side (grid points).
    pub window: usize,
    /// Polynomial order of the fit.
    pub order: usize,
    /// The strain measure of `values` and `sigma`.
    pub measure: StrainMeasure,
    /// Virtual strain gauge (px).
    pub vsg_px: f64,
    /// Strain per point in `measure` (Green–Lagrange by default; NaN where the status is not
    /// ok).
    pub values: Vec<GreenLagrange>,
    /// Displacement gradient per point (NaN where the status is not ok).
    pub gradients: Vec<Gradient>,
    /// Predicted standard deviation of each strain component per point (dimensionless), from
    /// the points' `sigma_u`, `sigma_v`, their noise correlated by the overlap of their subsets
    /// (module docs); NaN where
    /// the status is not ok or a point of the window has no finite σ.
    pub sigma: Vec<GreenLagrange>,
    /// Why each point has (or has no) strain.
    pub status: Vec<StrainStatus>,
    /// How the window was chosen for a target strain noise (`--strain-window auto`,
    /// [`window_choice`]); `None` when it was given.
    pub window_choice: Option<window_choice::WindowChoice>,
}

impl StrainField {
    /// Everything derived at point `k` ([`measure::derive`]): gradient, principal strains and
    /// angle, maximum shear, equivalent strain, rotation; `None` where the strain is not ok.
    pub fn derived(&self, k: usize) -> Option<measure::Derived> {
        (self.status.get(k) == Some(&StrainStatus::Ok))
            .then(|| measure::derive(&self.gradients[k], self.measure))
    }

    /// Number of points with each status, in [`StrainStatus::ALL`] order.
    pub fn status_counts(&self) -> Vec<(StrainStatus, usize)> {
        StrainStatus::ALL
            .iter()
            .map(|&s| (s, self.status.iter().filter(|&&t| t == s).count()))
            .collect()
    }
}

/// Medians of the predicted uncertainties of a result, for the JSON sidecars: `σ_u`, `σ_v` (px)
/// over the points whose displacement is ok, `σ(E_xx)`, `σ(E_yy)`, `σ(E_xy)` (dimensionless)
/// over the points whose strain is ok; points without a finite σ are left out, NaN (`null` in
/// JSON) when none remains.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncertaintySummary {
    /// Median `σ_u` (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_sigma_u_px: f64,
    /// Median `σ_v` (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_sigma_v_px: f64,
    /// Median `σ(E_xx)` (dimensionless).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_sigma_exx: f64,
    /// Median `σ(E_yy)` (dimensionless).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_sigma_eyy: f64,
    /// Median `σ(E_xy)` (dimensionless, tensor shear).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_sigma_exy: f64,
}

impl Default for UncertaintySummary {
    /// All NaN: nothing known (e.g. a record written before the uncertainties existed).
    fn default() -> Self {
        UncertaintySummary {
            median_sigma_u_px: f64::NAN,
            median_sigma_v_px: f64::NAN,
            median_sigma_exx: f64::NAN,
            median_sigma_eyy: f64::NAN,
            median_sigma_exy: f64::NAN,
        }
    }
}

impl UncertaintySummary {
    /// The largest of the three median strain σ (E_xx, E_yy, E_xy); NaN when one of them is
    /// unknown.
    pub fn worst_strain_sigma(&self) -> f64 {
        let m = [
            self.median_sigma_exx,
            self.median_sigma_eyy,
            self.median_sigma_exy,
        ];
        if m.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        m.into_iter().fold(0.0, f64::max)
    }

    /// The medians of `field`'s point σ and of `strain`'s σ (see the type).
    pub fn of(field: &Field, strain: &StrainField) -> UncertaintySummary {
        use crate::stats::median;
        let ok = || field.points.iter().filter(|p| p.is_ok());
        let st = |f: fn(&GreenLagrange) -> f64| -> f64 {
            median(
                strain
                    .sigma
                    .iter()
                    .zip(&strain.status)
                    .filter(|(_, &s)| s == StrainStatus::Ok)
                    .map(|(e, _)| f(e))
                    .collect(),
            )
        };
        UncertaintySummary {
            median_sigma_u_px: median(ok().map(|p| p.sigma_u).collect()),
            median_sigma_v_px: median(ok().map(|p| p.sigma_v).collect()),
            median_sigma_exx: st(|e| e.exx),
            median_sigma_eyy: st(|e| e.eyy),
            median_sigma_exy: st(|e| e.exy),
        }
    }
}

/// The derivative kernels of a full window (∂/∂x, ∂/∂y at the centre, per px of grid step 1,
/// i.e. to be divided by the step), row-major over the window: the fixed linear filter that a
/// full-window fit amounts to.
pub fn full_window_kernels(opts: &StrainOptions) -> Result<(Vec<f64>, Vec<f64>)> {
    opts.validate()?;
    let basis = Basis::new(opts);
    let (kx, ky) = basis.full_kernels()?;
    let s = basis.h as f64;
    Ok((
        kx.iter().map(|k| k / s).collect(),
        ky.iter().map(|k| k / s).collect(),
    ))
}

/// `acc[t] += k · x[t]` over the common length (one tap of a row correlation).
#[inline(always)]
fn axpy(acc: &mut [f64], k: f64, x: &[f64]) {
    for (a, &x) in acc.iter_mut().zip(x) {
        *a += k * x;
    }
}

/// The factors `(F_x, F_y)` by which subsets of side `subset` px that overlap at grid step
/// `step` px multiply the independent-noise variances of the gradient of full windows with
/// kernels `kx`, `ky` over `w x w` points (module docs); 1 without overlap.
pub fn overlap_factors(kx: &[f64], ky: &[f64], w: usize, step: usize, subset: usize) -> (f64, f64) {
    if subset == 0 || step >= subset {
        return (1.0, 1.0);
    }
    let l = subset as f64;
    let rho = |d: i64| (1.0 - (d.unsigned_abs() as f64 * step as f64) / l).max(0.0);
    let factor = |k: &[f64]| {
        let (mut num, mut den) = (0.0, 0.0);
        for a in 0..w * w {
            den += k[a] * k[a];
            for b in 0..w * w {
                let (di, dj) = (
                    (a % w) as i64 - (b % w) as i64,
                    (a / w) as i64 - (b / w) as i64,
                );
                num += k[a] * k[b] * rho(di) * rho(dj);
            }
        }
        if den > 0.0 {
            num / den
        } else {
            1.0
        }
    };
    (factor(kx), factor(ky))
}

/// Strain of a displacement field; `subset` (px) enters the reported VSG and the correlation of
/// overlapping subsets' noise in σ (module docs).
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
    let (fkx, fky) = basis.full_kernels()?;
    let scale = 1.0 / (basis.h as f64 * grid.step as f64);
    // displacements (NaN where invalid) and variances σ_u², σ_v² (NaN where σ is not finite),
    // one array each so that full windows run as contiguous correlations
    let n = grid.len();
    let (mut us, mut vs) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let (mut su2, mut sv2) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for p in &field.points {
        let ok = p.is_ok() && p.warp.u.is_finite() && p.warp.v.is_finite();
        us.push(if ok { p.warp.u } else { f64::NAN });
        vs.push(if ok { p.warp.v } else { f64::NAN });
        let known = p.sigma_u.is_finite() && p.sigma_v.is_finite();
        su2.push(if known {
            p.sigma_u * p.sigma_u
        } else {
            f64::NAN
        });
        sv2.push(if known {
            p.sigma_v * p.sigma_v
        } else {
            f64::NAN
        });
    }
    let (nx, ny) = (grid.nx, grid.ny);
    let hu = basis.h;
    let w = basis.w;
    let nan_g = Gradient {
        ux: f64::NAN,
        uy: f64::NAN,
        vx: f64::NAN,
        vy: f64::NAN,
    };
    let nan_e = GreenLagrange {
        exx: f64::NAN,
        eyy: f64::NAN,
        exy: f64::NAN,
    };
    let (f_x, f_y) = overlap_factors(&fkx, &fky, basis.w, grid.step, subset);
    let f_xy = (f_x * f_y).sqrt();
    let scale2 = scale * scale;
    // the point's result from its 10 window sums: Σk^x u, Σk^y u, Σk^x v, Σk^y v and
    // Σ(k^x)²σ_u², Σ(k^y)²σ_u², Σk^x k^y σ_u², Σ(k^x)²σ_v², Σ(k^y)²σ_v², Σk^x k^y σ_v²
    let finish = |a: [f64; 10]| -> (Gradient, GreenLagrange, StrainStatus) {
        let g = Gradient {
            ux: a[0] * scale,
            uy: a[1] * scale,
            vx: a[2] * scale,
            vy: a[3] * scale,
        };
        let var = GradientVariance {
            ux: a[4] * scale2 * f_x,
            uy: a[5] * scale2 * f_y,
            ux_uy: a[6] * scale2 * f_xy,
            vx: a[7] * scale2 * f_x,
            vy: a[8] * scale2 * f_y,
            vx_vy: a[9] * scale2 * f_xy,
        };
        (g, opts.measure.sigma(&g, &var), StrainStatus::Ok)
    };
    // full windows of a row: interior columns lo..hi of interior rows
    let (lo, hi) = (hu, nx.saturating_sub(hu));
    let m = hi.saturating_sub(lo);
    // each worker's window kernels (the full window's, partial ones cached by pattern)
    let rows: Vec<Vec<(Gradient, GreenLagrange, StrainStatus)>> = (0..ny)
        .into_par_iter()
        .map_init(
            || {
                (
                    WindowCache::new(&basis, (&fkx, &fky)),
                    std::array::from_fn::<Vec<f64>, 10, _>(|_| vec![0.0; m]),
                )
            },
            |(windows, acc), j| {
                // The full windows of the row as a correlation with the fixed kernels: the 10
                // sums of every interior point, tap by tap in the window's row-major order (the
                // order of the per-window sums below, so either way gives the same bits). A
                // missing point makes its windows' sums NaN (NaN·k = NaN for every k), which
                // sends those points to the per-window path.
                let conv = j >= hu && j + hu < ny && m > 0;
                if conv {
                    for a in acc.iter_mut() {
                        a.fill(0.0);
                    }
                    let [aux, auy, avx, avy, sux, suy, suxy, svx, svy, svxy] = acc;
                    for dj in 0..w {
                        let row = (j + dj - hu) * nx;
                        for di in 0..w {
                            let tap = dj * w + di;
                            let (kx, ky) = (fkx[tap], fky[tap]);
                            let (kxx, kyy, kxy) = (kx * kx, ky * ky, kx * ky);
                            // output column lo + t reads column lo + t + di - h = t + di
                            let r = row + di..row + di + m;
                            let (u, v) = (&us[r.clone()], &vs[r.clone()]);
                            let (a, b) = (&su2[r.clone()], &sv2[r]);
                            axpy(aux, kx, u);
                            axpy(auy, ky, u);
                            axpy(avx, kx, v);
                            axpy(avy, ky, v);
                            axpy(sux, kxx, a);
                            axpy(suy, kyy, a);
                            axpy(suxy, kxy, a);
                            axpy(svx, kxx, b);
                            axpy(svy, kyy, b);
                            axpy(svxy, kxy, b);
                        }
                    }
                }
                let mut out = Vec::with_capacity(nx);
                for i in 0..nx {
                    if us[j * nx + i].is_nan() {
                        out.push((nan_g, nan_e, StrainStatus::NoDisplacement));
                        continue;
                    }
                    if conv && (lo..hi).contains(&i) {
                        let t = i - lo;
                        if !(acc[0][t].is_nan() || acc[2][t].is_nan()) {
                            out.push(finish(std::array::from_fn(|c| acc[c][t])));
                            continue;
                        }
                    }
                    let Some((at, ax, ay)) = windows.window(|q| us[q].is_nan(), (nx, ny), (i, j))
                    else {
                        out.push((nan_g, nan_e, StrainStatus::TooFewNeighbours));
                        continue;
                    };
                    // the same 10 sums over the points present, with this window's kernels
                    let mut a = [0.0f64; 10];
                    for (k, &q) in at.iter().enumerate() {
                        let (u, v) = (us[q], vs[q]);
                        a[0] += ax[k] * u;
                        a[1] += ay[k] * u;
                        a[2] += ax[k] * v;
                        a[3] += ay[k] * v;
                    }
                    for (k, &q) in at.iter().enumerate() {
                        let (kx, ky) = (ax[k], ay[k]);
                        let (kxx, kyy, kxy) = (kx * kx, ky * ky, kx * ky);
                        let (s, t) = (su2[q], sv2[q]);
                        a[4] += kxx * s;
                        a[5] += kyy * s;
                        a[6] += kxy * s;
                        a[7] += kxx * t;
                        a[8] += kyy * t;
                        a[9] += kxy * t;
                    }
                    out.push(finish(a));
                }
                out
            },
        )
        .collect();
    let mut gradients = Vec::with_capacity(n);
    let mut sigma = Vec::with_capacity(n);
    let mut status = Vec::with_capacity(n);
    for (g, e, s) in rows.into_iter().flatten() {
        gradients.push(g);
        sigma.push(e);
        status.push(s);
    }
    let values = gradients.iter().map(|g| opts.measure.of(g)).collect();
    Ok(StrainField {
        grid,
        window: opts.window,
        order: opts.order,
        measure: opts.measure,
        vsg_px: opts.vsg_px(grid.step, subset),
        values,
        gradients,
        sigma,
        status,
        window_choice: None,
    })
}

#[cfg(test)]
mod tests {
    use super::window_fit::KERNEL_CACHE;
    use super::*;
    use crate::field::{Point, Status, Warp};

    fn field_from(grid: Grid, f: impl Fn(f64, f64) -> (f64, f64)) -> Field {
        let points = (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                let (u, v) = f(x as f64, y as f64);
                Point::from_warp(Warp::translation(u, v))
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
                order: o,
                ..StrainOptions::DEFAULT
            }
            .validate()
            .is_err());
        }
        assert!(StrainOptions {
            window: 3,
            order: 2,
            ..StrainOptions::DEFAULT
        }
        .validate()
        .is_ok());
    }
}
