//! Spatial resolution, noise and the metrological efficiency indicator from a star field, the
//! way the DIC Challenge 2.0 reports them.
//!
//! The star ([`Deformation::Star`]) is a sinusoid across the rows, `v = A·cos θ` with
//! `θ = 2π(y − y_c)/p(x)`, whose period p grows linearly with the column x; its strain variant
//! has `v_y = ε·cos θ`. A measurement smooths the sinusoid over its subset (and strain window),
//! so the measured amplitude over the true one, the **amplitude ratio** `r(p)`, falls from 1 at
//! long periods toward 0 at short ones. The measured quantity is v (px) on the displacement
//! star and the strain fit's `∂v/∂y` on the strain star (E_yy = v_y + ½v_y² on the centre line,
//! where v_x = 0; the gradient is what the fit smooths linearly).
//!
//! - **Samples**: the ok points of the centre line `y = y_c`, where the true value is A (or ε)
//!   at every period, and of the grid rows around it, which add pattern area (the ratio of a
//!   single line scatters with the speckle under each subset). Off the centre line the wave
//!   is tilted and curved: the phase changes across half a subset by the fan-out
//!   `|∂θ/∂x|·L/2 = |θ|·|p'|/p·L/2`, so a subset smooths it a little more than on the centre
//!   line. Each off-centre sample is therefore compared with a **reference** value: the true
//!   centre-line value times the ratio of what the linear-filter model of the subset
//!   ([`UniformSubset`], of the point's own side and the settings' order) measures there to what
//!   it measures on the centre line of the same column. On the centre line the reference is the
//!   true value; elsewhere every sample obeys `m = r(p)·reference` to the accuracy of the model.
//!   A row is sampled where the fan-out is at most [`MAX_FAN_OUT`] rad and the model's
//!   centre-line response is at least [`MIN_RESPONSE`] of the true value (shorter periods are
//!   read from the centre line alone). On the strain star the model is the subset's followed by
//!   the strain window's derivative kernel over the grid
//!   ([`full_window_kernels`]); a sample needs its whole window of ok grid points.
//! - **The ratio** `r(p)` is a polynomial of degree 12 in the period (Legendre basis over the
//!   sampled period range), fitted by least squares to `m ≈ r(p)·reference` (on the centre line this
//!   is the Challenge's fit of the ratio itself).
//! - **ℓ10 %** is the shortest period above which the fitted ratio stays within 10 % of 1:
//!   scanning the fit from the longest sampled period down, the first `p` with
//!   `|r(p) − 1| > 0.1` (linearly interpolated between scan steps of 1/2000 of the range). On
//!   an exactly known sinc-shaped ratio over 10–150 px the fit itself places the crossing about
//!   1 % off; on the fourth order's model ratio at 41 px, 3 % (29.5 against 30.45 px). [`Bound`] says when the whole range is within 10 % (ℓ10 % is at most the shortest
//!   sampled period) or none of it is.
//! - **n**, the noise: the standard deviation of the residual `m − r(p)·reference` over the samples
//!   with `p ≥ ℓ10 %`, scaled by `√(N/(N − 13))` for the 13 fitted coefficients (N samples).
//!   Units: px (displacement) or strain. Beside it, the noise the frames' noise predicts: the
//!   RMS of those points' own σ.
//! - **MEI** = n·ℓ10 % (px² for displacement, px for strain): the noise–resolution product,
//!   lower is better; for a given method it does not depend on the subset size.
//!
//! Theory for a first-order subset of side L: if every pixel weighed the same, the subset's
//! displacement would be the mean of the field over its L × L pixels, so across a sinusoid of
//! period p the ratio is the discrete sinc `H(p) = sin(πL/p) / (L·sin(π/p))`, and ℓ10 % solves
//! `H = 0.9`: about 3.99·L ([`uniform_subset_l10`]; 17 px → 67.7 px; second and third order,
//! about 1.3·L; fourth order, about 0.74·L). The measured ℓ10 % stays within 5 % of H's on fine
//! and on dense speckle (`tests/resolution.rs`).

use crate::correlate::{correlate, CorrelateOptions, Correlation, Mask, Roi, BORDER};
use crate::error::{Error, Result};
use crate::field::{Field, Status};
use crate::image::Image;
use crate::strain::{compute_strain, full_window_kernels, StrainField, StrainOptions};
use crate::synth::Deformation;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

pub use super::uniform_subset::{uniform_subset_l10, UniformSubset, LOSS};

/// Degree of the polynomial fitted to the amplitude ratio.
pub(crate) const FIT_DEGREE: usize = 12;

/// Least number of ok centre-line points a fit needs (twice the coefficients).
pub(crate) const MIN_POINTS: usize = 2 * (FIT_DEGREE + 1);

/// What a star measures on its centre line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// The displacement v (px), on a displacement star.
    Displacement,
    /// The strain E_yy, on a strain star.
    Strain,
}

impl Quantity {
    /// The quantity a star field carries on its centre line; an error for other fields.
    pub fn of(star: &Deformation) -> Result<Quantity> {
        match star {
            Deformation::Star { strain, .. } => Ok(if *strain {
                Quantity::Strain
            } else {
                Quantity::Displacement
            }),
            _ => Err(Error::param(
                "spatial resolution needs a star field (synth --case star)",
            )),
        }
    }
    /// The unit of its noise.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Displacement => "px",
            Quantity::Strain => "strain",
        }
    }
}

/// Largest change (rad) of the star's phase across half a subset for an off-centre row to be
/// sampled (module docs): the linear-filter model of the subset corrects the smoothing of the
/// tilted wave there, by at most a few per cent of the amplitude. Past it the real subset
/// departs from the model: on a noise-free fine-speckle star at 31 px, second order, the RMS
/// of `m − r·reference` is 3.6e-3 px where the fan-out is under 0.2 rad, 8.2e-3 at 0.2–0.4,
/// 1.4e-2 at 0.4–0.6 and 1.8e-2 at 0.6–0.8, where the ratio is also biased by +1 %.
pub(crate) const MAX_FAN_OUT: f64 = 0.4;

/// Least response of the model subset on the centre line, as a share of the true value, for a
/// period to be sampled off the centre line (module docs).
pub(crate) const MIN_RESPONSE: f64 = 0.5;

/// One ok sample point (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StarSample {
    /// Column (px).
    pub x_px: f64,
    /// Row (px).
    pub y_px: f64,
    /// The star's period at that column (px).
    pub period_px: f64,
    /// The measured value (v in px, or ∂v/∂y).
    pub measured: f64,
    /// The true value there.
    pub truth: f64,
    /// The value the ratio multiplies (module docs): the truth on the centre line; off it, the
    /// true centre-line value times the model subset's response there over its response on
    /// the centre line.
    pub reference: f64,
    /// On the centre line.
    pub centre: bool,
    /// The point's predicted σ of the measured value (`sigma_v`, or the strain fit's σ of
    /// E_yy); NaN where none.
    pub sigma: f64,
}

/// Where ℓ10 % lies against the measured period range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Bound {
    /// Found inside the range.
    Measured,
    /// Every measured period is within 10 %: ℓ10 % is at most the shortest one (reported).
    BelowRange,
    /// Even the longest measured period loses more than 10 %: ℓ10 % exceeds it (reported).
    AboveRange,
}

/// The spatial resolution, noise and MEI of one star measurement.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Resolution {
    /// What was measured.
    pub quantity: Quantity,
    /// ℓ10 % (px), or the range end it lies beyond ([`Resolution::bound`]).
    pub l10_px: f64,
    /// Where ℓ10 % lies against the measured range.
    pub bound: Bound,
    /// Noise n (px for displacement, strain for strain).
    pub noise: f64,
    /// MEI = n·ℓ10 % (px² or px).
    pub mei: f64,
    /// Samples fitted.
    pub points: usize,
    /// Of them on the centre line.
    pub centre_points: usize,
    /// Points with a period of at least ℓ10 % (those the noise is taken over).
    pub noise_points: usize,
    /// The noise the frames' own noise predicts at those points: the RMS of their σ (NaN
    /// without σ). It leaves out the error a pattern makes in a curved field, which n holds.
    pub predicted_noise: f64,
    /// The measured period range (px).
    pub period_range_px: [f64; 2],
    /// Legendre coefficients of the fitted ratio over `t = (2p − p₀ − p₁)/(p₁ − p₀)`.
    pub fit: Vec<f64>,
}

impl Resolution {
    /// The fitted amplitude ratio at period `p` (px).
    pub fn ratio_at(&self, p: f64) -> f64 {
        let [p0, p1] = self.period_range_px;
        legendre_sum(&self.fit, (2.0 * p - p0 - p1) / (p1 - p0))
    }
}

/// `Σ c_k P_k(t)` (Legendre polynomials by their recurrence, [`legendre_row`]).
fn legendre_sum(c: &[f64], t: f64) -> f64 {
    if c.is_empty() {
        return 0.0;
    }
    legendre_row(c.len() - 1, t)
        .iter()
        .zip(c)
        .map(|(p, ck)| p * ck)
        .sum()
}

/// `P_0(t) … P_n(t)`.
fn legendre_row(n: usize, t: f64) -> Vec<f64> {
    let mut row = vec![1.0, t];
    for k in 2..=n {
        let kf = k as f64;
        let next = ((2.0 * kf - 1.0) * t * row[k - 1] - (kf - 1.0) * row[k - 2]) / kf;
        row.push(next);
    }
    row.truncate(n + 1);
    row
}

/// Fits the amplitude ratio of the samples and reads off ℓ10 %, n and MEI (module docs).
pub fn resolution(samples: &[StarSample], quantity: Quantity) -> Result<Resolution> {
    let usable: Vec<&StarSample> = samples
        .iter()
        .filter(|s| s.measured.is_finite() && s.reference.is_finite() && s.period_px > 0.0)
        .collect();
    let centre = usable.iter().filter(|s| s.centre).count();
    if centre < MIN_POINTS {
        return Err(Error::Measurement(format!(
            "{centre} ok points on the star's centre line; a degree-{FIT_DEGREE} fit needs {MIN_POINTS}"
        )));
    }
    let p0 = usable
        .iter()
        .map(|s| s.period_px)
        .fold(f64::INFINITY, f64::min);
    let p1 = usable.iter().map(|s| s.period_px).fold(0.0, f64::max);
    if !(p1 > p0) {
        return Err(Error::Measurement(
            "the star's samples span no range of periods".into(),
        ));
    }
    let t_of = |p: f64| (2.0 * p - p0 - p1) / (p1 - p0);
    let n = usable.len();
    let rows: Vec<Vec<f64>> = usable
        .iter()
        .map(|s| legendre_row(FIT_DEGREE, t_of(s.period_px)))
        .collect();
    let a = DMatrix::from_fn(n, FIT_DEGREE + 1, |i, k| usable[i].reference * rows[i][k]);
    let b = DVector::from_iterator(n, usable.iter().map(|s| s.measured));
    let coeffs = a
        .svd(true, true)
        .solve(&b, 1e-12)
        .map_err(|e| Error::Measurement(format!("ratio fit failed: {e}")))?;
    let mut res = Resolution {
        quantity,
        l10_px: f64::NAN,
        bound: Bound::Measured,
        noise: f64::NAN,
        mei: f64::NAN,
        points: n,
        centre_points: centre,
        noise_points: 0,
        predicted_noise: f64::NAN,
        period_range_px: [p0, p1],
        fit: coeffs.iter().copied().collect(),
    };
    (res.l10_px, res.bound) = l10(&res);
    let resid: Vec<f64> = usable
        .iter()
        .filter(|s| s.period_px >= res.l10_px)
        .map(|s| s.measured - s.reference * res.ratio_at(s.period_px))
        .collect();
    res.noise_points = resid.len();
    let sig: Vec<f64> = usable
        .iter()
        .filter(|s| s.period_px >= res.l10_px && s.sigma.is_finite())
        .map(|s| s.sigma * s.sigma)
        .collect();
    if !sig.is_empty() && sig.len() == resid.len() {
        res.predicted_noise = (sig.iter().sum::<f64>() / sig.len() as f64).sqrt();
    }
    if resid.len() >= 2 {
        let mean = resid.iter().sum::<f64>() / resid.len() as f64;
        let var = resid.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (resid.len() - 1) as f64;
        let dof = (n as f64 / (n - FIT_DEGREE - 1) as f64).sqrt();
        res.noise = var.sqrt() * dof;
        res.mei = res.noise * res.l10_px;
    }
    Ok(res)
}

/// ℓ10 % of a fitted ratio and where it lies (module docs).
fn l10(fit: &Resolution) -> (f64, Bound) {
    const STEPS: usize = 2000;
    let [p0, p1] = fit.period_range_px;
    let excess = |p: f64| (fit.ratio_at(p) - 1.0).abs() - LOSS;
    let at = |k: usize| p1 - (p1 - p0) * k as f64 / STEPS as f64;
    if excess(p1) > 0.0 {
        return (p1, Bound::AboveRange);
    }
    for k in 1..=STEPS {
        let (pa, pb) = (at(k - 1), at(k));
        let (da, db) = (excess(pa), excess(pb));
        if db > 0.0 {
            // the crossing between the last good scan point and this one
            let f = if db > da { -da / (db - da) } else { 0.0 };
            return (pa + f.clamp(0.0, 1.0) * (pb - pa), Bound::Measured);
        }
    }
    (p0, Bound::BelowRange)
}

/// The ok sample points (module docs): v from the field, or ∂v/∂y from the strain fit (with
/// the strain settings, whose window the model follows). The grid must have a row on `y_c`
/// ([`star_options`] arranges one); `subset` (px) and `shape_order` are the correlation's, the
/// side applying to points that record none of their own.
pub fn samples(
    field: &Field,
    strain: Option<(&StrainField, &StrainOptions)>,
    star: &Deformation,
    subset: usize,
    shape_order: u8,
) -> Result<Vec<StarSample>> {
    let quantity = Quantity::of(star)?;
    let Deformation::Star {
        amplitude,
        centre_y,
        period_min,
        period_max,
        span,
        ..
    } = *star
    else {
        unreachable!("Quantity::of accepts stars only")
    };
    let g = field.grid;
    let Some(centre_row) = (0..g.ny).find(|&j| (g.y0 + j * g.step) as f64 == centre_y) else {
        return Err(Error::param(format!(
            "no grid row on the star's centre line y = {centre_y} (rows at {} + k·{})",
            g.y0, g.step
        )));
    };
    let strain = match (quantity, strain) {
        (Quantity::Strain, None) => {
            return Err(Error::param("a strain star needs the strain field"))
        }
        (Quantity::Strain, Some((s, o))) => Some((s, full_window_kernels(o)?.1, o.window)),
        (Quantity::Displacement, _) => None,
    };
    let dp = ((period_max - period_min) / span).abs();
    let mut model = Model::new(field, star, subset, shape_order);
    let mut out = Vec::new();
    for k in 0..g.len() {
        let point = field.points[k];
        let (i, j) = (k % g.nx, k / g.nx);
        let (x, y) = g.position_of(k);
        let (x, y) = (x as f64, y as f64);
        let Some(p) = star.star_period(x) else {
            continue;
        };
        if point.status != Status::Ok {
            continue;
        }
        let centre = j == centre_row;
        let side = model.side(k);
        let theta = std::f64::consts::TAU * (y - centre_y) / p;
        if !centre && theta.abs() * dp / p * 0.5 * side as f64 > MAX_FAN_OUT {
            continue;
        }
        let (measured, truth, sigma) = match strain {
            None => (point.warp.v, star.displacement(x, y)[1], point.sigma_v),
            Some((s, _, _)) => (s.gradients[k].vy, star.gradient(x, y).vy, s.sigma[k].eyy),
        };
        if !measured.is_finite() {
            continue;
        }
        let reference = if centre {
            truth
        } else {
            // the model's response here and on the centre line of this column
            let (here, on_centre) = match &strain {
                None => (
                    model.displacement(k, side),
                    model.displacement(centre_row * g.nx + i, side),
                ),
                Some((_, kernel, window)) => {
                    match (
                        model.strain(i, j, kernel, *window, true),
                        model.strain(i, centre_row, kernel, *window, false),
                    ) {
                        (Some(a), Some(b)) => (a, b),
                        _ => continue,
                    }
                }
            };
            if !(on_centre / amplitude >= MIN_RESPONSE) {
                continue;
            }
            amplitude * here / on_centre
        };
        out.push(StarSample {
            x_px: x,
            y_px: y,
            period_px: p,
            measured,
            truth,
            reference,
            centre,
            sigma,
        });
    }
    Ok(out)
}

/// The linear-filter model's response at grid points (module docs), computed once per point
/// and side.
struct Model<'a> {
    field: &'a Field,
    star: &'a Deformation,
    subset: usize,
    order: u8,
    subsets: Vec<UniformSubset>,
    /// `(grid index, side) → v response`.
    cache: std::collections::HashMap<(usize, usize), f64>,
}

impl<'a> Model<'a> {
    fn new(field: &'a Field, star: &'a Deformation, subset: usize, order: u8) -> Self {
        Model {
            field,
            star,
            subset,
            order,
            subsets: Vec::new(),
            cache: Default::default(),
        }
    }

    /// The side of the subset a point was measured with.
    fn side(&self, k: usize) -> usize {
        match self.field.points[k].subset_px {
            0 => self.subset,
            s => usize::from(s),
        }
    }

    /// The model subset's v at grid point `k` with a subset of side `side`.
    fn displacement(&mut self, k: usize, side: usize) -> f64 {
        if let Some(&v) = self.cache.get(&(k, side)) {
            return v;
        }
        let at = match self.subsets.iter().position(|s| s.side() == side | 1) {
            Some(at) => at,
            None => {
                self.subsets.push(UniformSubset::new(side, self.order));
                self.subsets.len() - 1
            }
        };
        let (x, y) = self.field.grid.position_of(k);
        let star = self.star;
        let v = self.subsets[at].response(|x, y| star.displacement(x, y)[1], x as f64, y as f64);
        self.cache.insert((k, side), v);
        v
    }

    /// The strain window's ∂v/∂y of the model's v at grid column `i`, row `j` (each point with
    /// its own side); `None` where the window leaves the grid or, with `need_ok`, holds a point
    /// that is not ok.
    fn strain(
        &mut self,
        i: usize,
        j: usize,
        kernel: &[f64],
        window: usize,
        need_ok: bool,
    ) -> Option<f64> {
        let g = self.field.grid;
        let h = window / 2;
        if i < h || j < h || i + h >= g.nx || j + h >= g.ny {
            return None;
        }
        let mut sum = 0.0;
        for b in 0..window {
            for a in 0..window {
                let k = (j + b - h) * g.nx + (i + a - h);
                if need_ok && self.field.points[k].status != Status::Ok {
                    return None;
                }
                let side = self.side(k);
                sum += kernel[b * window + a] * self.displacement(k, side);
            }
        }
        Some(sum / g.step as f64)
    }
}

/// The star's centre line `y_c` (NaN for other fields).
fn star_centre(star: &Deformation) -> f64 {
    match star {
        Deformation::Star { centre_y, .. } => *centre_y,
        _ => f64::NAN,
    }
}

/// The settings with an ROI whose grid has a row on the star's centre line and `rows_each_side`
/// rows above and below it (as many as fit), over the columns of the given ROI (or the frame).
pub fn star_options(
    opts: &CorrelateOptions,
    star: &Deformation,
    width: usize,
    height: usize,
    rows_each_side: usize,
) -> Result<CorrelateOptions> {
    let Deformation::Star { centre_y, .. } = *star else {
        return Err(Error::param(
            "spatial resolution needs a star field (synth --case star)",
        ));
    };
    let yc = centre_y as usize;
    if yc as f64 != centre_y || yc >= height {
        return Err(Error::param(format!(
            "the star's centre line y = {centre_y} is not a pixel row of the {height} px frame"
        )));
    }
    let b = opts.subset / 2 + BORDER;
    let s = opts.step;
    let fit = |room: usize| (room / s).min(rows_each_side);
    let above = fit(yc.saturating_sub(b));
    let below = fit((height - 1).saturating_sub(b).saturating_sub(yc));
    let (x0, x1) = opts.roi.map_or((0, width), |r| (r.x0, r.x1));
    let mut out = opts.clone();
    out.roi = Some(Roi {
        x0,
        y0: yc - above * s,
        x1,
        y1: yc + below * s + 1,
    });
    Ok(out)
}

/// A star measured end to end.
#[derive(Debug)]
pub struct StarMeasurement {
    /// The settings used (with the centre-line ROI of [`star_options`]).
    pub options: CorrelateOptions,
    /// The correlation.
    pub correlation: Correlation,
    /// The ok sample points (module docs).
    pub samples: Vec<StarSample>,
    /// The other centre-line points: column (px), period (px) and status.
    pub lost: Vec<(f64, f64, Status)>,
    /// ℓ10 %, n and MEI.
    pub resolution: Resolution,
}

/// Correlates a star pair over every grid row that fits the frame, with one on the centre
/// line, then measures the spatial resolution.
pub fn measure_star(
    reference: &Image,
    deformed: &Image,
    star: &Deformation,
    opts: &CorrelateOptions,
    strain: &StrainOptions,
    mask: Option<&Mask>,
) -> Result<StarMeasurement> {
    let quantity = Quantity::of(star)?;
    star.validate()?;
    strain.validate()?;
    let options = star_options(
        opts,
        star,
        reference.width(),
        reference.height(),
        usize::MAX,
    )?;
    let correlation = correlate(reference, deformed, &options, mask, None)?;
    let strain_field = match quantity {
        Quantity::Strain => Some(compute_strain(&correlation.field, strain, options.subset)?),
        Quantity::Displacement => None,
    };
    let samples = samples(
        &correlation.field,
        strain_field.as_ref().map(|s| (s, strain)),
        star,
        options.subset,
        options.shape_order,
    )?;
    let resolution = resolution(&samples, quantity)?;
    let g = correlation.field.grid;
    let row = (0..g.ny)
        .find(|&j| g.position(0, j).1 as f64 == star_centre(star))
        .unwrap_or(0);
    let lost = (0..g.nx)
        .filter_map(|i| {
            let p = correlation.field.points[row * g.nx + i];
            let x = g.position(i, row).0 as f64;
            (p.status != Status::Ok).then(|| (x, star.star_period(x).unwrap_or(f64::NAN), p.status))
        })
        .collect();
    Ok(StarMeasurement {
        options,
        correlation,
        samples,
        lost,
        resolution,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a known transfer function: the ratio H(p) of a 17 px mean, plus noise.
    fn samples(noise: f64) -> Vec<StarSample> {
        let mut rng = crate::rng::Rng::new(7);
        (0..300)
            .map(|i| {
                let x = 7.0 * i as f64;
                let p = 10.0 + 140.0 * x / 2000.0;
                let a = std::f64::consts::PI / p;
                let h = (17.0 * a).sin() / (17.0 * a.sin());
                StarSample {
                    x_px: x,
                    y_px: 250.0,
                    period_px: p,
                    measured: 0.5 * h + noise * rng.normal(),
                    truth: 0.5,
                    reference: 0.5,
                    centre: true,
                    sigma: noise,
                }
            })
            .collect()
    }

    #[test]
    fn fit_recovers_l10_and_the_noise_of_a_known_ratio() {
        // the degree-12 fit itself moves the crossing of a sinc-shaped ratio by about 1 %
        let r = resolution(&samples(0.0), Quantity::Displacement).unwrap();
        assert_eq!(r.bound, Bound::Measured);
        assert!((r.l10_px / 67.7 - 1.0).abs() < 0.02, "{}", r.l10_px);
        let r = resolution(&samples(0.01), Quantity::Displacement).unwrap();
        assert!((r.l10_px - 67.7).abs() < 3.0, "{}", r.l10_px);
        assert!((r.noise / 0.01 - 1.0).abs() < 0.15, "{}", r.noise);
        assert!((r.mei - r.noise * r.l10_px).abs() < 1e-12);
    }

    #[test]
    fn bounds_are_reported_when_the_range_holds_no_crossing() {
        let flat: Vec<StarSample> = samples(0.0)
            .into_iter()
            .map(|s| StarSample { measured: 0.5, ..s })
            .collect();
        let r = resolution(&flat, Quantity::Displacement).unwrap();
        assert_eq!(r.bound, Bound::BelowRange);
        assert_eq!(r.l10_px, 10.0);
        let lost: Vec<StarSample> = flat
            .iter()
            .map(|s| StarSample {
                measured: 0.2,
                ..*s
            })
            .collect();
        let r = resolution(&lost, Quantity::Displacement).unwrap();
        assert_eq!(r.bound, Bound::AboveRange);
        assert!(resolution(&flat[..10], Quantity::Displacement).is_err());
    }

    /// A linear-filter measurement of the displacement star: every grid point holds what the
    /// uniform model subset measures there, over every row of a 2000 x 501 frame.
    fn linear_filter_field(star: &Deformation, subset: usize, order: u8) -> Field {
        let model = UniformSubset::new(subset, order);
        let step = 14;
        let grid = crate::field::Grid {
            x0: 28,
            y0: 250 - 16 * step,
            step,
            nx: (2000 - 56) / step,
            ny: 33,
        };
        let points = (0..grid.len())
            .map(|k| {
                let (x, y) = grid.position_of(k);
                let v = model.response(|x, y| star.displacement(x, y)[1], x as f64, y as f64);
                crate::field::Point {
                    warp: crate::field::Warp::translation(0.0, v),
                    zncc: 1.0,
                    iterations: 1,
                    status: Status::Ok,
                    sigma_u: 0.01,
                    sigma_v: 0.01,
                    subset_px: subset as u16,
                }
            })
            .collect();
        Field { grid, points }
    }

    #[test]
    fn off_centre_samples_of_a_linear_filter_give_its_centre_line_resolution() {
        let star = Deformation::challenge_star(false);
        for (subset, order) in [(15, 1), (31, 2), (41, 4)] {
            let field = linear_filter_field(&star, subset, order);
            let all = super::samples(&field, None, &star, subset, order).unwrap();
            let centre: Vec<StarSample> = all.iter().filter(|s| s.centre).copied().collect();
            assert!(all.len() > 4 * centre.len(), "{subset} px: {}", all.len());
            // every sample's ratio to its reference is its column's centre-line ratio, which
            // the plain truth misses off the centre line
            let model = UniformSubset::new(subset, order);
            let (mut exact, mut plain) = (0.0f64, 0.0f64);
            for s in &all {
                let on_centre =
                    model.response(|x, y| star.displacement(x, y)[1], s.x_px, 250.0) / 0.5;
                exact = exact.max((s.measured / s.reference - on_centre).abs());
                if s.truth.abs() > 0.25 {
                    plain = plain.max((s.measured / s.truth - on_centre).abs());
                }
            }
            assert!(exact < 1e-9, "{subset} px: {exact}");
            assert!(plain > 0.005, "{subset} px: {plain}");
            // the band reads the centre line's resolution, up to how the degree-12 fit weighs
            // a ratio it cannot follow exactly: that fit alone places the crossing up to 3 %
            // off the model's (fourth order: 29.5 against 30.45 px) and leaves a misfit of up
            // to 1e-3 px in n
            let theory = uniform_subset_l10(subset, order);
            let wide = resolution(&all, Quantity::Displacement).unwrap();
            let line = resolution(&centre, Quantity::Displacement).unwrap();
            println!(
                "{subset} px order {order}: theory {theory:.2}, centre line {:.2}, band {:.2} \
                 (n {:.1e}), largest error of the plain truth {plain:.3}, {} samples",
                line.l10_px,
                wide.l10_px,
                wide.noise,
                all.len()
            );
            assert!(
                (wide.l10_px / line.l10_px - 1.0).abs() < 0.01,
                "{subset} px"
            );
            assert!((wide.l10_px / theory - 1.0).abs() < 0.035, "{subset} px");
            assert!(wide.noise < 1.5e-3, "{subset} px: {}", wide.noise);
        }
    }

    #[test]
    fn off_centre_strain_samples_of_a_linear_filter_obey_their_column_ratio() {
        // the strain star measured by the model subset, then by the default strain fit: every
        // off-centre sample over its reference gives the ratio of its column's centre point
        let star = Deformation::challenge_star(true);
        let field = linear_filter_field(&star, 15, 1);
        let opts = StrainOptions::DEFAULT;
        let strain = compute_strain(&field, &opts, 15).unwrap();
        let all = super::samples(&field, Some((&strain, &opts)), &star, 15, 1).unwrap();
        let centre: std::collections::HashMap<i64, f64> = all
            .iter()
            .filter(|s| s.centre)
            .map(|s| (s.x_px as i64, s.measured / s.truth))
            .collect();
        let (mut worst, mut plain, mut off) = (0.0f64, 0.0f64, 0);
        for s in all.iter().filter(|s| !s.centre) {
            let Some(&r) = centre.get(&(s.x_px as i64)) else {
                continue;
            };
            off += 1;
            worst = worst.max((s.measured / s.reference - r).abs());
            if s.truth.abs() > 0.025 {
                plain = plain.max((s.measured / s.truth - r).abs());
            }
        }
        println!(
            "{off} off-centre samples: ratio error {worst:.1e}, with the plain truth {plain:.3}"
        );
        assert!(off > 2 * centre.len(), "{off}");
        assert!(worst < 1e-6, "{worst}");
        assert!(plain > 0.005, "{plain}");
        let r = resolution(&all, Quantity::Strain).unwrap();
        assert_eq!(r.bound, Bound::Measured);
    }

    #[test]
    fn star_options_put_a_grid_row_on_the_centre_line() {
        let star = Deformation::challenge_star(false);
        for (subset, step) in [(15, 7), (21, 5), (31, 3), (41, 11)] {
            let opts = CorrelateOptions {
                subset,
                step,
                ..CorrelateOptions::DEFAULT
            };
            let o = star_options(&opts, &star, 2000, 501, 4).unwrap();
            let g = crate::correlate::make_grid(2000, 501, &o).unwrap();
            assert!(
                (0..g.ny).any(|j| g.y0 + j * g.step == 250),
                "{subset} {step}"
            );
            assert_eq!(g.ny, 9);
        }
        assert!(star_options(&CorrelateOptions::DEFAULT, &star, 2000, 200, 4).is_err());
    }
}
