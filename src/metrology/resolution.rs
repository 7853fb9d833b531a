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
//!   at every period, and of the grid rows next to it where the field is still a sinusoid in y
//!   alone: the phase's change across half a subset, `|∂θ/∂x|·L/2 = |θ|·|p'|/p·L/2`, is at most
//!   [`MAX_FAN_OUT`] rad. There a symmetric smoothing scales the local cosine by the same
//!   `r(p)`, so every sample obeys `m = r(p)·t` with t the true value; the off-centre rows add
//!   pattern area (the ratio of a single line scatters with the speckle under each subset).
//! - **The ratio** `r(p)` is a polynomial of degree 12 in the period (Legendre basis over the
//!   sampled period range), fitted by least squares to `m ≈ r(p)·t` (on the centre line this
//!   is the Challenge's fit of the ratio itself).
//! - **ℓ10 %** is the shortest period above which the fitted ratio stays within 10 % of 1:
//!   scanning the fit from the longest sampled period down, the first `p` with
//!   `|r(p) − 1| > 0.1` (linearly interpolated between scan steps of 1/2000 of the range). On
//!   an exactly known sinc-shaped ratio over 10–150 px the fit itself places the crossing about
//!   1 % off. [`Bound`] says when the whole range is within 10 % (ℓ10 % is at most the shortest
//!   sampled period) or none of it is.
//! - **n**, the noise: the standard deviation of the residual `m − r(p)·t` over the samples
//!   with `p ≥ ℓ10 %`, scaled by `√(N/(N − 13))` for the 13 fitted coefficients (N samples).
//!   Units: px (displacement) or strain. Beside it, the noise the frames' noise predicts: the
//!   RMS of those points' own σ.
//! - **MEI** = n·ℓ10 % (px² for displacement, px for strain): the noise–resolution product,
//!   lower is better; for a given method it does not depend on the subset size.
//!
//! Theory for a first-order subset of side L: if every pixel weighed the same, the subset's
//! displacement would be the mean of the field over its L × L pixels (the linear terms are
//! orthogonal to the constant on a symmetric window), so across a sinusoid of period p the
//! ratio is the discrete sinc `H(p) = sin(πL/p) / (L·sin(π/p))`, and ℓ10 % solves `H = 0.9`:
//! about 3.99·L ([`uniform_subset_l10`]; 17 px → 67.7 px; second and third order, about 1.3·L;
//! fourth order, about 0.74·L). A pixel in fact weighs its squared
//! intensity gradient, which is random; summed over a subset's rows the weights are nearly
//! even, and the measured ℓ10 % stays within 5 % of H's on fine and on dense speckle
//! (`tests/resolution.rs`).

use crate::correlate::{correlate, CorrelateOptions, Correlation, Mask, Roi, BORDER};
use crate::error::{Error, Result};
use crate::field::{Field, Status};
use crate::image::Image;
use crate::strain::{compute_strain, StrainField, StrainOptions};
use crate::synth::Deformation;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Degree of the polynomial fitted to the amplitude ratio.
pub const FIT_DEGREE: usize = 12;

/// Least number of ok centre-line points a fit needs (twice the coefficients).
pub const MIN_POINTS: usize = 2 * (FIT_DEGREE + 1);

/// The loss of amplitude that defines the spatial resolution (10 %).
pub const LOSS: f64 = 0.1;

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

/// Grid rows measured on each side of the centre line (at least; more when the strain window
/// needs them). Rows past the fan-out limit at a period are not sampled there.
pub const BAND_ROWS: usize = 12;

/// Largest change (rad) of the star's phase across half a subset for a row to be sampled.
pub const MAX_FAN_OUT: f64 = 0.05;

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

/// The ℓ10 % (px) that a subset of side `subset` (px) and shape-function order `shape_order`
/// (1 to 4) would have if every pixel weighed the same (module docs): the transfer function
/// `H(p) = Σ_j h_j cos(2πj/p)` of the constant term of a least-squares polynomial of that
/// degree in the offset `j = −L/2 … L/2`, `h_j = e₀ᵀ (VᵀV)⁻¹ v(j)` with `v(j) = (1, j, …, jᴺ)`
/// (the uniform mean `1/L` for first order; `(m₄ − m₂ j²) / (L (m₄ − m₂²))` with `m_k` the mean
/// of `j^k` for second order, and the same for third: odd powers do not enter the constant on
/// a symmetric window), scanned from 100 L down for the first period with `|H − 1| > 0.1`.
/// (A field that varies along y alone sees, in a 2-D total-degree fit, the 1-D fit of degree N
/// in y averaged over x.)
pub fn uniform_subset_l10(subset: usize, shape_order: u8) -> f64 {
    let half = (subset / 2) as i64;
    let l = subset as f64;
    let offsets = || (-half..=half).map(|j| j as f64);
    let degree = usize::from(shape_order.max(1));
    // the constant term's weights: first row of (VᵀV)⁻¹ times v(j), in offsets scaled by L/2
    let scale = (l / 2.0).max(1.0);
    let v = |j: f64| DVector::from_fn(degree + 1, |k, _| (j / scale).powi(k as i32));
    let mut vtv = DMatrix::<f64>::zeros(degree + 1, degree + 1);
    for j in offsets() {
        let r = v(j);
        vtv += &r * r.transpose();
    }
    let row = vtv
        .try_inverse()
        .map(|m| m.row(0).transpose())
        .unwrap_or_else(|| DVector::from_element(degree + 1, f64::NAN));
    let h = |j: f64| row.dot(&v(j));
    let transfer = |p: f64| {
        let k = std::f64::consts::TAU / p;
        offsets().map(|j| h(j) * (k * j).cos()).sum::<f64>()
    };
    let off = |p: f64| (transfer(p) - 1.0).abs() - LOSS;
    let (mut p, dp) = (100.0 * l, 0.01 * l);
    while p > dp && off(p - dp) <= 0.0 {
        p -= dp;
    }
    // refine the crossing between p − dp (off) and p (within) by bisection
    let (mut lo, mut hi) = (p - dp, p);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if off(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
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
        .filter(|s| s.measured.is_finite() && s.truth.is_finite() && s.period_px > 0.0)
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
    let a = DMatrix::from_fn(n, FIT_DEGREE + 1, |i, k| usable[i].truth * rows[i][k]);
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
        .map(|s| s.measured - s.truth * res.ratio_at(s.period_px))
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

/// The ok sample points (module docs): v from the field, or ∂v/∂y from the strain fit. The grid
/// must have a row on `y_c` ([`star_options`] arranges one); `subset` is the subset side (px).
pub fn samples(
    field: &Field,
    strain: Option<&StrainField>,
    star: &Deformation,
    subset: usize,
) -> Result<Vec<StarSample>> {
    let quantity = Quantity::of(star)?;
    let Deformation::Star {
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
    if !(0..g.ny).any(|j| (g.y0 + j * g.step) as f64 == centre_y) {
        return Err(Error::param(format!(
            "no grid row on the star's centre line y = {centre_y} (rows at {} + k·{})",
            g.y0, g.step
        )));
    }
    if quantity == Quantity::Strain && strain.is_none() {
        return Err(Error::param("a strain star needs the strain field"));
    }
    let dp = ((period_max - period_min) / span).abs();
    let mut out = Vec::new();
    for k in 0..g.len() {
        let (x, y) = g.position_of(k);
        let (x, y) = (x as f64, y as f64);
        let point = field.points[k];
        let Some(p) = star.star_period(x) else {
            continue;
        };
        let theta = std::f64::consts::TAU * (y - centre_y) / p;
        if point.status != Status::Ok || theta.abs() * dp / p * 0.5 * subset as f64 > MAX_FAN_OUT {
            continue;
        }
        let (measured, truth, sigma) = match (quantity, strain) {
            (Quantity::Displacement, _) => {
                (point.warp.v, star.displacement(x, y)[1], point.sigma_v)
            }
            (Quantity::Strain, Some(s)) => {
                (s.gradients[k].vy, star.gradient(x, y).vy, s.sigma[k].eyy)
            }
            (Quantity::Strain, None) => unreachable!("checked above"),
        };
        if measured.is_finite() {
            out.push(StarSample {
                x_px: x,
                y_px: y,
                period_px: p,
                measured,
                truth,
                centre: y == centre_y,
                sigma,
            });
        }
    }
    Ok(out)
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

/// Correlates a star pair over a band of [`BAND_ROWS`] grid rows each side of its centre line
/// (more if the strain window needs them), then measures the spatial resolution.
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
    let rows = (strain.window / 2 + 2).max(BAND_ROWS);
    let options = star_options(opts, star, reference.width(), reference.height(), rows)?;
    let correlation = correlate(reference, deformed, &options, mask, None)?;
    let strain_field = match quantity {
        Quantity::Strain => Some(compute_strain(&correlation.field, strain, options.subset)?),
        Quantity::Displacement => None,
    };
    let samples = samples(
        &correlation.field,
        strain_field.as_ref(),
        star,
        options.subset,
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

    #[test]
    fn uniform_subset_theory_matches_the_issue_figure() {
        let l = uniform_subset_l10(17, 1);
        assert!((l - 67.7).abs() < 0.1, "{l}");
        // the discrete sinc sin(πL/p) / (L sin(π/p)) is 0.9 there
        let a = std::f64::consts::PI / l;
        assert!(((17.0 * a).sin() / (17.0 * a.sin()) - 0.9).abs() < 1e-9);
        // about 3.99 L at any size
        for s in [11, 21, 41] {
            let r = uniform_subset_l10(s, 1) / s as f64;
            assert!((r - 3.99).abs() < 0.02, "{s}: {r}");
        }
        // second order: the quadratic term absorbs the field's curvature, ℓ10 % about 1.3 L
        for s in [15, 31] {
            let r = uniform_subset_l10(s, 2) / s as f64;
            assert!((1.2..1.35).contains(&r), "{s}: {r}");
        }
    }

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
