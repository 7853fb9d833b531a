//! One window's polynomial fit as a linear filter: the basis, the derivative kernels of the
//! points present in a window, and a per-worker cache of partial windows' kernels.
//!
//! The fit of the module docs ([`super`]) is linear in the displacements, so the gradient at a
//! window's centre is `Σ_i k^x_i u_i`, `Σ_i k^y_i u_i` with kernels that depend only on the
//! window positions present: `k = Φ_present (Φᵀ_present Φ_present)⁻¹ e_r` for the basis
//! coefficient r of ∂/∂ξ (r = 1) and ∂/∂η (r = 2), in units of the scaled coordinates (divide by
//! `h · step` for px⁻¹). Positions are row-major over the window, `dj · w + di`, with
//! `di, dj ∈ 0..w` and the centre at `(h, h)`. A window is refused (None) when it holds fewer
//! than `terms + 2` points or a Cholesky pivot keeps less than [`MIN_PIVOT`] of its diagonal
//! entry.

use super::{StrainOptions, MIN_PIVOT};

/// Largest number of polynomial terms (order 3).
pub(crate) const MAX_TERMS: usize = 10;

/// Partial-window kernels kept per worker (each at most 2 x 225 values).
pub(crate) const KERNEL_CACHE: usize = 1024;

/// The polynomial basis on one window: exponents and basis values at every window offset.
pub(crate) struct Basis {
    /// Half side (grid points).
    pub(crate) h: usize,
    /// Side (grid points).
    pub(crate) w: usize,
    terms: usize,
    /// Basis values per window position (row-major over dj, di).
    phi: Vec<[f64; MAX_TERMS]>,
}

impl Basis {
    /// The full window's kernels (every position present, scaled coordinates).
    pub(crate) fn full_kernels(&self) -> crate::Result<(Vec<f64>, Vec<f64>)> {
        let all: Vec<usize> = (0..self.w * self.w).collect();
        let (mut kx, mut ky) = (Vec::new(), Vec::new());
        if !self.kernels(&all, &mut kx, &mut ky) {
            return Err(crate::Error::param("full window fit is singular"));
        }
        Ok((kx, ky))
    }

    /// The basis of `opts`' window and order.
    pub(crate) fn new(opts: &StrainOptions) -> Basis {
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
    pub(crate) fn kernels(&self, present: &[usize], kx: &mut Vec<f64>, ky: &mut Vec<f64>) -> bool {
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

/// A partial window's kernels (None: refused), by its present positions.
type Kernels = Option<(Vec<f64>, Vec<f64>)>;

/// One worker's window kernels: the full window's, and up to [`KERNEL_CACHE`] partial windows'
/// by their pattern of present positions (edges and hole borders repeat a few patterns many
/// times; a pattern's kernels are a pure function of it, so caching changes no value).
pub(crate) struct WindowCache<'a> {
    basis: &'a Basis,
    full: (&'a [f64], &'a [f64]),
    cache: std::collections::HashMap<[u64; 4], Kernels>,
    scratch: Kernels,
    present: Vec<usize>,
    at: Vec<usize>,
}

impl<'a> WindowCache<'a> {
    /// A cache for `basis`, whose full-window kernels are `full`.
    pub(crate) fn new(basis: &'a Basis, full: (&'a [f64], &'a [f64])) -> Self {
        let n = basis.w * basis.w;
        WindowCache {
            basis,
            full,
            cache: std::collections::HashMap::new(),
            scratch: None,
            present: Vec::with_capacity(n),
            at: Vec::with_capacity(n),
        }
    }

    /// The window of grid point (i, j) on an `nx x ny` grid whose point q is missing when
    /// `missing(q)`: the grid indices of the points present (row-major over the window) and
    /// their kernels `(k^x, k^y)` (scaled coordinates), or None when the fit is refused.
    pub(crate) fn window(
        &mut self,
        missing: impl Fn(usize) -> bool,
        (nx, ny): (usize, usize),
        (i, j): (usize, usize),
    ) -> Option<(&[usize], &[f64], &[f64])> {
        let (w, h) = (self.basis.w, self.basis.h as i64);
        self.present.clear();
        self.at.clear();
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
                let q = y as usize * nx + x as usize;
                if missing(q) {
                    continue;
                }
                self.present.push(dj * w + di);
                self.at.push(q);
            }
        }
        if self.present.len() == w * w {
            return Some((&self.at, self.full.0, self.full.1));
        }
        let mut key = [0u64; 4];
        for &p in &self.present {
            key[p / 64] |= 1 << (p % 64);
        }
        let (basis, present) = (self.basis, &self.present);
        let fit = || {
            let (mut kx, mut ky) = (Vec::new(), Vec::new());
            basis.kernels(present, &mut kx, &mut ky).then_some((kx, ky))
        };
        // bounded: a field full of random holes would make every window new
        let entry = if self.cache.len() < KERNEL_CACHE || self.cache.contains_key(&key) {
            self.cache.entry(key).or_insert_with(fit)
        } else {
            self.scratch = fit();
            &mut self.scratch
        };
        entry
            .as_ref()
            .map(|(kx, ky)| (&self.at[..], &kx[..], &ky[..]))
    }
}

/// Every point's window fit as one sparse linear operator: the gradient of point k is
/// `(Σ k^x_t f_t, Σ k^y_t f_t) / (h · step)` over its taps t (the points its window holds and
/// their kernels, [`WindowCache::window`]), the same windows and kernels as
/// [`super::compute_strain`]; a point without a displacement of its own, or whose window is
/// refused, has no taps. For a field perturbed by `δf`, the gradient moves by the operator
/// applied to `δf` (a bootstrap then costs the taps, not a refit).
pub(crate) struct GradientOperator {
    /// `start[k]..start[k + 1]` are point k's taps.
    start: Vec<usize>,
    at: Vec<u32>,
    kx: Vec<f64>,
    ky: Vec<f64>,
    /// `1 / (h · step)`, px⁻¹.
    scale: f64,
}

impl GradientOperator {
    /// The operator of `opts`' fit on `field`'s grid and measured points.
    pub(crate) fn of(field: &crate::field::Field, opts: &StrainOptions) -> crate::Result<Self> {
        opts.validate()?;
        let grid = field.grid;
        if grid.step == 0 || field.points.len() != grid.len() {
            return Err(crate::Error::param(
                "gradient operator: field and grid differ",
            ));
        }
        let basis = Basis::new(opts);
        let (fkx, fky) = basis.full_kernels()?;
        let missing: Vec<bool> = field
            .points
            .iter()
            .map(|p| !(p.is_ok() && p.warp.u.is_finite() && p.warp.v.is_finite()))
            .collect();
        let mut windows = WindowCache::new(&basis, (&fkx, &fky));
        let mut op = GradientOperator {
            start: Vec::with_capacity(grid.len() + 1),
            at: Vec::new(),
            kx: Vec::new(),
            ky: Vec::new(),
            scale: 1.0 / (basis.h as f64 * grid.step as f64),
        };
        op.start.push(0);
        for k in 0..grid.len() {
            if !missing[k] {
                let (i, j) = (k % grid.nx, k / grid.nx);
                if let Some((at, kx, ky)) =
                    windows.window(|q| missing[q], (grid.nx, grid.ny), (i, j))
                {
                    op.at.extend(at.iter().map(|&q| q as u32));
                    op.kx.extend_from_slice(kx);
                    op.ky.extend_from_slice(ky);
                }
            }
            op.start.push(op.at.len());
        }
        Ok(op)
    }

    /// `(∂f/∂x, ∂f/∂y)` (per px) at point `k` of the values `f` (one per grid point); (0, 0) for
    /// a point without taps.
    #[inline]
    pub(crate) fn apply(&self, k: usize, f: &[f64]) -> (f64, f64) {
        let (s, e) = (self.start[k], self.start[k + 1]);
        let (mut gx, mut gy) = (0.0, 0.0);
        for ((&q, &kx), &ky) in self.at[s..e].iter().zip(&self.kx[s..e]).zip(&self.ky[s..e]) {
            let v = f[q as usize];
            gx += kx * v;
            gy += ky * v;
        }
        (gx * self.scale, gy * self.scale)
    }
}
