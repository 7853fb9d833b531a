//! Measured displacement fields against the analytic truth.
//!
//! "Interior" points: the reference subset of half-size `hs` (its four corners) and its position
//! under the true deformation stay `margin` px inside the `w x h` frame (pixel centres 0 ..
//! w − 1); [`MARGIN`] = 2 px unless a test says otherwise. Errors are measured − true
//! displacement (px); means, standard deviations and RMS are over the valid interior points
//! (population statistics, divided by n).
//!
//! The noise bound of a point: √2·σ/√(Σ f_x²) px for u (f_y for v), σ the noise of each frame,
//! f_x, f_y the cubic B-spline gradients of the noise-free reference at the pixel centres,
//! summed over the point's subset.
//!
//! Also the truth as a measurement sees it: the displacement averaged over a subset's rows (what
//! a first-order subset reports of a field varying along y) and a closed form averaged over a
//! box (what a strain window of that width reports).

#![allow(dead_code)]

use dicurve::correlate::Correlation;
use dicurve::image::interp::{BSpline, Kernel};
use dicurve::image::Image;
use dicurve::synth::Deformation;

/// Distance (px) interior subsets keep from the frame edge in both frames.
pub const MARGIN: f64 = 2.0;

/// True when the subset of half-size `hs` at (x, y) and its position under `d` stay `margin` px
/// inside the `w x h` frame.
pub fn inside(d: &Deformation, x: f64, y: f64, hs: f64, margin: f64, w: usize, h: usize) -> bool {
    let m = margin;
    let ok =
        |a: f64, b: f64| a >= m && b >= m && a <= w as f64 - 1.0 - m && b <= h as f64 - 1.0 - m;
    [(-hs, -hs), (hs, -hs), (-hs, hs), (hs, hs)]
        .iter()
        .all(|&(sx, sy)| {
            let (a, b) = (x + sx, y + sy);
            let [u, v] = d.displacement(a, b);
            ok(a, b) && ok(a + u, b + v)
        })
}

/// Errors of one correlation against the truth.
pub struct Eval {
    /// Interior points (after the caller's exclusion).
    pub interior: usize,
    /// How many of the interior points are valid.
    pub interior_valid: usize,
    /// Errors (du, dv) of the valid interior points, with their grid index.
    pub errs: Vec<(usize, f64, f64)>,
    /// Largest |error| component over every valid point not excluded (interior or not).
    pub max_err: f64,
    /// Valid points not excluded (interior or not).
    pub valid: usize,
}

impl Eval {
    /// Share of the interior points that are valid.
    pub fn valid_fraction(&self) -> f64 {
        self.interior_valid as f64 / self.interior.max(1) as f64
    }
    /// Mean error (du, dv): the bias.
    pub fn mean(&self) -> (f64, f64) {
        let n = self.errs.len() as f64;
        (
            self.errs.iter().map(|e| e.1).sum::<f64>() / n,
            self.errs.iter().map(|e| e.2).sum::<f64>() / n,
        )
    }
    /// Standard deviation of the error (du, dv): the scatter.
    pub fn std(&self) -> (f64, f64) {
        let (mu, mv) = self.mean();
        let n = self.errs.len() as f64;
        (
            (self.errs.iter().map(|e| (e.1 - mu).powi(2)).sum::<f64>() / n).sqrt(),
            (self.errs.iter().map(|e| (e.2 - mv).powi(2)).sum::<f64>() / n).sqrt(),
        )
    }
    /// RMS of the displacement error vector.
    pub fn rms(&self) -> f64 {
        let n = self.errs.len() as f64;
        (self.errs.iter().map(|e| e.1 * e.1 + e.2 * e.2).sum::<f64>() / n).sqrt()
    }
    /// The counts and the largest error, as one line.
    pub fn line(&self) -> String {
        format!(
            "interior {} valid {} ({:.2} %), all valid {}, max |err| {:.4} px",
            self.interior,
            self.interior_valid,
            100.0 * self.valid_fraction(),
            self.valid,
            self.max_err
        )
    }
}

/// Compares the field of `c` on a `w x h` frame with the truth `d` (interior margin
/// [`MARGIN`], subset half-size `hs`); points with `exclude(x, y)` are left out.
pub fn evaluate(
    c: &Correlation,
    d: &Deformation,
    w: usize,
    h: usize,
    hs: f64,
    exclude: impl Fn(f64, f64) -> bool,
) -> Eval {
    let g = c.field.grid;
    let mut e = Eval {
        interior: 0,
        interior_valid: 0,
        errs: Vec::new(),
        max_err: 0.0,
        valid: 0,
    };
    for (k, p) in c.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        let (x, y) = (x as f64, y as f64);
        let [u, v] = d.displacement(x, y);
        let excluded = exclude(x, y);
        let interior = inside(d, x, y, hs, MARGIN, w, h) && !excluded;
        if p.is_ok() && !excluded {
            let (du, dv) = (p.warp.u - u, p.warp.v - v);
            e.valid += 1;
            e.max_err = e.max_err.max(du.abs()).max(dv.abs());
            if interior {
                e.errs.push((k, du, dv));
            }
        }
        if interior {
            e.interior += 1;
            e.interior_valid += usize::from(p.is_ok());
        }
    }
    e
}

/// The standard deviation (u, v) over the valid interior points of `e` (of the correlation `c`)
/// of each error divided by the point's own noise bound: subset half-size `hs`, noise σ `noise`
/// in both frames, `clean` the noise-free reference.
pub fn noise_ratio_std(
    c: &Correlation,
    e: &Eval,
    clean: &Image,
    hs: usize,
    noise: f64,
) -> (f64, f64) {
    let (gx, gy) = BSpline::new(clean, Kernel::CubicBSpline).gradients_at_pixels();
    let (g, w) = (c.field.grid, clean.width());
    let ratios: Vec<(f64, f64)> = e
        .errs
        .iter()
        .map(|&(k, du, dv)| {
            let (x, y) = g.position_of(k);
            let (mut ex, mut ey) = (0.0f64, 0.0f64);
            for yy in y - hs..=y + hs {
                for xx in x - hs..=x + hs {
                    ex += f64::from(gx[yy * w + xx]).powi(2);
                    ey += f64::from(gy[yy * w + xx]).powi(2);
                }
            }
            let bu = 2f64.sqrt() * noise / ex.sqrt();
            let bv = 2f64.sqrt() * noise / ey.sqrt();
            (du / bu, dv / bv)
        })
        .collect();
    let n = ratios.len() as f64;
    let std_of = |f: &dyn Fn(&(f64, f64)) -> f64| {
        let m = ratios.iter().map(f).sum::<f64>() / n;
        (ratios.iter().map(|r| (f(r) - m).powi(2)).sum::<f64>() / n).sqrt()
    };
    (std_of(&|r| r.0), std_of(&|r| r.1))
}

/// The displacement of `d` at (x, y) averaged over the `2·half + 1` rows y − half ..= y + half.
pub fn row_mean_displacement(d: &Deformation, x: f64, y: f64, half: i64) -> (f64, f64) {
    let (mut su, mut sv) = (0.0, 0.0);
    for t in -half..=half {
        let [u, v] = d.displacement(x, y + t as f64);
        su += u;
        sv += v;
    }
    let n = (2 * half + 1) as f64;
    (su / n, sv / n)
}

/// The mean of `f` over the box of `width` centred on `y`, by the midpoint rule on `n` steps.
pub fn box_mean(f: impl Fn(f64) -> f64, y: f64, width: f64, n: usize) -> f64 {
    (0..n)
        .map(|k| f(y - 0.5 * width + width * (k as f64 + 0.5) / n as f64))
        .sum::<f64>()
        / n as f64
}
