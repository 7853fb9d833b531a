//! The noise floor of a setup from still frames: two or more frames of the unloaded, unmoving
//! specimen, each still correlated against the first with the analysis settings.
//!
//! Every pair k gives, over its ok points i, the displacements `u_ki` (px) and, over its points
//! with strain, the strains `E_ki`. Per pair:
//! - the **systematic** part is the mean over the points, `ū_k = (1/n) Σ_i u_ki` (a rigid drift
//!   of the camera or the specimen, or a bias of the method);
//! - the **random** part is the standard deviation about it,
//!   `s_k = √(Σ_i (u_ki − ū_k)² / n)` (likewise v and each strain component).
//!
//! Pooled over the pairs: the systematic part is the mean of the `ū_k`, the random part
//! `√(mean of s_k²)`. Each is set beside the **predicted** σ, the root mean square of the
//! points' own predictions `√(Σ_i σ_i² / n)`: the points' `sigma_u`, `sigma_v` (frames' noise
//! through each subset's Gauss–Newton matrix, [`crate::correlate::uncertainty`]) and the strain
//! σ propagated through the strain-fit kernel ([`crate::strain`]). Points of different σ scatter
//! by their own σ, so the spread over the points is expected to be that RMS (not the median,
//! which a sparse pattern's few imprecise points leave below it); the ratio measured /
//! predicted is 1 when the noise is what the frames' own noise explains. Every still's noise enters a pair once, the first frame's in every
//! pair: the pairs share the reference's noise, so their random parts are not independent
//! (the pooled figure is not a standard error).
//!
//! Units: displacements in px (and mm with a scale), strains dimensionless.

use crate::correlate::{CorrelateOptions, Correlation, Correlator, Mask, PreparedReference};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::image::Image;
use crate::stats::mean_std;
use crate::strain::kinematics::GreenLagrange;
use crate::strain::{compute_strain, StrainField, StrainOptions};
use serde::Serialize;

/// Means, standard deviations and predictions of one pair or of the pooled pairs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseStats {
    /// Ok points (summed over the pairs when pooled).
    pub points: usize,
    /// Points with strain (likewise).
    pub strain_points: usize,
    /// Systematic part: mean u, v (px).
    pub mean_u_px: f64,
    /// See `mean_u_px`.
    pub mean_v_px: f64,
    /// Random part: standard deviation of u, v about their mean (px).
    pub std_u_px: f64,
    /// See `std_u_px`.
    pub std_v_px: f64,
    /// Predicted σ of u, v: the RMS of the points' `sigma_u`, `sigma_v` (px).
    pub predicted_sigma_u_px: f64,
    /// See `predicted_sigma_u_px`.
    pub predicted_sigma_v_px: f64,
    /// Systematic part of E_xx, E_yy, E_xy (mean over the points with strain).
    pub mean_exx: f64,
    /// See `mean_exx`.
    pub mean_eyy: f64,
    /// See `mean_exx`.
    pub mean_exy: f64,
    /// Random part of E_xx, E_yy, E_xy (standard deviation about the mean).
    pub std_exx: f64,
    /// See `std_exx`.
    pub std_eyy: f64,
    /// See `std_exx`.
    pub std_exy: f64,
    /// Predicted σ of E_xx, E_yy, E_xy (RMS of the points' propagated σ).
    pub predicted_sigma_exx: f64,
    /// See `predicted_sigma_exx`.
    pub predicted_sigma_eyy: f64,
    /// See `predicted_sigma_exx`.
    pub predicted_sigma_exy: f64,
}

/// The noise floor of a set of stills.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NoiseFloor {
    /// Each still against the first, in order.
    pub pairs: Vec<NoiseStats>,
    /// Pooled over the pairs (module docs).
    pub pooled: NoiseStats,
    /// Pairs whose random part exceeds [`NOT_STILL_RATIO`] times the prediction: frames that
    /// deform relative to each other (not stills), or noise the frames' own does not explain
    /// (vibration, heat shimmer, a loose lens), one line each.
    pub warnings: Vec<String>,
    /// The grid of the stills' fields.
    #[serde(skip)]
    pub grid: crate::field::Grid,
    /// The noise map over `grid` ([`noise_map`]; px, NaN where no pair has the point).
    #[serde(skip)]
    pub map: Vec<f64>,
}

/// Ratio of the measured to the predicted random part above which a pair is a warning.
pub(crate) const NOT_STILL_RATIO: f64 = 3.0;

/// √(mean of v²) over the finite values (NaN for none).
fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v.filter(|x| x.is_finite()) {
        s += x * x;
        n += 1;
    }
    (s / n as f64).sqrt()
}

/// One still against the first: its field and, per grid point, its strain and the strain's
/// predicted σ (non-finite where the point has no strain).
#[derive(Clone, Copy, Debug)]
pub struct PairFields<'a> {
    /// The displacement field.
    pub field: &'a Field,
    /// Strain per grid point (row-major over the field's grid).
    pub strain: &'a [GreenLagrange],
    /// Predicted σ of the strain per grid point.
    pub strain_sigma: &'a [GreenLagrange],
}

impl<'a> PairFields<'a> {
    /// A pair from a field and its computed strain (points whose strain is not ok have none).
    pub fn new(field: &'a Field, strain: &'a StrainField) -> Self {
        PairFields {
            field,
            strain: &strain.values,
            strain_sigma: &strain.sigma,
        }
    }

    /// The grid points with a strain (every component finite).
    fn with_strain(&self) -> Vec<usize> {
        (0..self.strain.len().min(self.field.points.len()))
            .filter(|&k| {
                let e = self.strain[k];
                e.exx.is_finite() && e.eyy.is_finite() && e.exy.is_finite()
            })
            .collect()
    }
}

/// The statistics of one pair.
fn pair_stats(pair: &PairFields) -> NoiseStats {
    let ok: Vec<&crate::field::Point> = pair.field.points.iter().filter(|p| p.is_ok()).collect();
    let col = |f: &dyn Fn(&crate::field::Point) -> f64| -> Vec<f64> {
        ok.iter().map(|p| f(p)).filter(|v| v.is_finite()).collect()
    };
    let (mean_u, std_u) = mean_std(&col(&|p| p.warp.u));
    let (mean_v, std_v) = mean_std(&col(&|p| p.warp.v));
    let with = pair.with_strain();
    let comp = |f: &dyn Fn(&GreenLagrange) -> f64, sigma: bool| {
        with.iter()
            .map(|&k| {
                f(if sigma {
                    &pair.strain_sigma[k]
                } else {
                    &pair.strain[k]
                })
            })
            .filter(|v| v.is_finite())
            .collect::<Vec<f64>>()
    };
    let (mean_exx, std_exx) = mean_std(&comp(&|e| e.exx, false));
    let (mean_eyy, std_eyy) = mean_std(&comp(&|e| e.eyy, false));
    let (mean_exy, std_exy) = mean_std(&comp(&|e| e.exy, false));
    NoiseStats {
        points: ok.len(),
        strain_points: with.len(),
        mean_u_px: mean_u,
        mean_v_px: mean_v,
        std_u_px: std_u,
        std_v_px: std_v,
        predicted_sigma_u_px: rms(col(&|p| p.sigma_u).into_iter()),
        predicted_sigma_v_px: rms(col(&|p| p.sigma_v).into_iter()),
        mean_exx,
        mean_eyy,
        mean_exy,
        std_exx,
        std_eyy,
        std_exy,
        predicted_sigma_exx: rms(comp(&|e| e.exx, true).into_iter()),
        predicted_sigma_eyy: rms(comp(&|e| e.eyy, true).into_iter()),
        predicted_sigma_exy: rms(comp(&|e| e.exy, true).into_iter()),
    }
}

/// The noise floor from the fields and strains of each still against the first (module docs).
///
/// # Errors
/// When no pair is given, or a pair has fewer than two ok points.
pub fn noise_floor(pairs: &[PairFields]) -> Result<NoiseFloor> {
    if pairs.is_empty() {
        return Err(Error::param(
            "a noise floor needs two or more still frames (one pair at least)",
        ));
    }
    let stats: Vec<NoiseStats> = pairs.iter().map(pair_stats).collect();
    if let Some(k) = stats.iter().position(|s| s.points < 2) {
        return Err(Error::Measurement(format!(
            "still {} against the first has {} ok points: no noise floor can be measured",
            k + 2,
            stats[k].points
        )));
    }
    let m = stats.len() as f64;
    let mean = |f: fn(&NoiseStats) -> f64| stats.iter().map(f).sum::<f64>() / m;
    let pooled_rms = |f: fn(&NoiseStats) -> f64| rms(stats.iter().map(f));
    let all_sigma = |f: fn(&crate::field::Point) -> f64| {
        rms(pairs
            .iter()
            .flat_map(|p| p.field.points.iter().filter(|q| q.is_ok()).map(f)))
    };
    let all_strain_sigma = |f: fn(&GreenLagrange) -> f64| {
        rms(pairs.iter().flat_map(|p| {
            p.with_strain()
                .into_iter()
                .map(|k| f(&p.strain_sigma[k]))
                .collect::<Vec<f64>>()
        }))
    };
    let pooled = NoiseStats {
        points: stats.iter().map(|s| s.points).sum(),
        strain_points: stats.iter().map(|s| s.strain_points).sum(),
        mean_u_px: mean(|s| s.mean_u_px),
        mean_v_px: mean(|s| s.mean_v_px),
        std_u_px: pooled_rms(|s| s.std_u_px),
        std_v_px: pooled_rms(|s| s.std_v_px),
        predicted_sigma_u_px: all_sigma(|p| p.sigma_u),
        predicted_sigma_v_px: all_sigma(|p| p.sigma_v),
        mean_exx: mean(|s| s.mean_exx),
        mean_eyy: mean(|s| s.mean_eyy),
        mean_exy: mean(|s| s.mean_exy),
        std_exx: pooled_rms(|s| s.std_exx),
        std_eyy: pooled_rms(|s| s.std_eyy),
        std_exy: pooled_rms(|s| s.std_exy),
        predicted_sigma_exx: all_strain_sigma(|e| e.exx),
        predicted_sigma_eyy: all_strain_sigma(|e| e.eyy),
        predicted_sigma_exy: all_strain_sigma(|e| e.exy),
    };
    let warnings = stats
        .iter()
        .enumerate()
        .filter_map(|(k, s)| {
            let ratio =
                (s.std_u_px / s.predicted_sigma_u_px).max(s.std_v_px / s.predicted_sigma_v_px);
            (ratio > NOT_STILL_RATIO).then(|| {
                format!(
                    "still {} against the first: its displacement scatters {ratio:.1} times more \
                     than the frames' noise predicts (std u {:.4}, v {:.4} px; mean u {:+.4}, v \
                     {:+.4} px): are these stills of an unloaded, unmoving specimen?",
                    k + 2,
                    s.std_u_px,
                    s.std_v_px,
                    s.mean_u_px,
                    s.mean_v_px
                )
            })
        })
        .collect();
    Ok(NoiseFloor {
        pairs: stats,
        pooled,
        warnings,
        grid: pairs[0].field.grid,
        map: noise_map(pairs)?,
    })
}

/// The noise map: per grid point, the displacement's random part over the pairs,
/// `√(Σ_k ((u_ki − ū_k)² + (v_ki − v̄_k)²) / (2 n_i))` (px) over the `n_i` pairs in which point i
/// is ok, about each pair's mean `ū_k, v̄_k`; NaN where it is ok in none. Every pair must be on
/// the same grid (the stills share the reference and the settings).
///
/// # Errors
/// When no pair is given or the pairs' grids differ.
pub fn noise_map(pairs: &[PairFields]) -> Result<Vec<f64>> {
    let Some(first) = pairs.first() else {
        return Err(Error::param(
            "a noise map needs one pair of stills at least",
        ));
    };
    let grid = first.field.grid;
    if pairs.iter().any(|p| p.field.grid != grid) {
        return Err(Error::Mismatch(
            "the stills' fields are on different grids".into(),
        ));
    }
    let mut sum = vec![0.0f64; grid.len()];
    let mut count = vec![0usize; grid.len()];
    for p in pairs {
        let s = pair_stats(p);
        for (k, q) in p.field.points.iter().enumerate() {
            if q.is_ok() {
                sum[k] += (q.warp.u - s.mean_u_px).powi(2) + (q.warp.v - s.mean_v_px).powi(2);
                count[k] += 1;
            }
        }
    }
    Ok(sum
        .iter()
        .zip(&count)
        .map(|(&s, &n)| {
            if n > 0 {
                (s / (2 * n) as f64).sqrt()
            } else {
                f64::NAN
            }
        })
        .collect())
}

/// Correlates every still against the first (`stills[0]`, prepared once) with `opts` and
/// `mask`, computes each pair's strain with `strain`, and returns the correlations and the
/// noise floor ([`noise_floor`]).
///
/// # Errors
/// Fewer than two stills, settings out of range, frames of different sizes, or a pair without
/// ok points.
pub fn measure_noise_floor(
    stills: &[&Image],
    opts: &CorrelateOptions,
    strain: &StrainOptions,
    mask: Option<&Mask>,
) -> Result<(Vec<Correlation>, NoiseFloor)> {
    if stills.len() < 2 {
        return Err(Error::param(format!(
            "a noise floor needs two or more still frames, {} given",
            stills.len()
        )));
    }
    opts.validate()?;
    strain.validate()?;
    let correlator = Correlator::from_prepared(PreparedReference::new(stills[0], opts, mask)?);
    let mut correlations = Vec::with_capacity(stills.len() - 1);
    let mut strains = Vec::with_capacity(stills.len() - 1);
    for still in &stills[1..] {
        let c = correlator.correlate(still)?;
        strains.push(compute_strain(&c.field, strain, opts.subset)?);
        correlations.push(c);
    }
    let pairs: Vec<PairFields> = correlations
        .iter()
        .zip(&strains)
        .map(|(c, s)| PairFields::new(&c.field, s))
        .collect();
    let floor = noise_floor(&pairs)?;
    Ok((correlations, floor))
}
