//! Virtual DIC: an FE displacement field levelled as a whole map, by rendering the frames DIC
//! would have seen and correlating them with the capture's own settings (Lava et al., Strain
//! 2020; MatchID's FE–DIC validation).
//!
//! 1. **The speckle.** A pattern of the reference frame's own statistics (blob size, coverage,
//!    intensities: [`crate::synth::fit::fit_speckle`]) with a fixed seed, of the frame's size.
//! 2. **The frames.** The reference is that pattern; the deformed frame shows it moved by the FE
//!    field ([`GriddedField`], by its inverse map), both rendered exactly from the continuous
//!    speckle function ([`render_inverse`]), 2 x 2 supersampled, without noise: the virtual
//!    measurement is the filter alone, so its map is the levelled FE.
//! 3. **The measurement.** [`correlate`] and [`compute_strain`] with the capture's options:
//!    same subset, shape function, step, pre-filter, strain window and measure.
//!
//! **Map against map** ([`compare_maps`]): at every grid point where both have an E_yy and the
//! measurement a σ, `z = (E_dic − E_levelled) / σ(E_dic)` (σ from the frame's noise and the
//! overlap of the subsets, [`crate::strain`]). For an FE model that is right, z is the
//! measurement's noise: RMS near 1, about 0.3 % of the points beyond 3σ. The map is
//! **consistent** when RMS z ≤ [`MAX_RMS_Z`] and at most [`MAX_BEYOND_3`] of the points are
//! beyond 3σ, otherwise the model **differs**. The virtual pattern is not the specimen's (its
//! pattern-specific error near steep changes is its own), which the allowances cover.

use super::fe_field::GriddedField;
use super::verdict::Verdict;
use crate::correlate::{correlate, CorrelateOptions};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::image::Image;
use crate::strain::{compute_strain, StrainField, StrainOptions, StrainStatus};
use crate::synth::fit::fit_speckle;
use crate::synth::{render, render_inverse, Deformation, SpeckleParams, SpecklePattern};
use serde::{Deserialize, Serialize};

/// Largest RMS of z of a consistent map.
pub const MAX_RMS_Z: f64 = 1.5;
/// Largest share of points beyond 3σ of a consistent map: 2 %, what Gaussian z of RMS 1.3
/// gives. (The σ is the measured frame's; the virtual frames' own pattern error, a different
/// speckle realisation correlated noise-free, is not in it: an exact FE reads RMS 0.94–1.16.)
pub const MAX_BEYOND_3: f64 = 0.02;
/// The virtual speckle's seed.
const SEED: u64 = 0x5EED_F1E1D;

/// The virtual measurement of an FE field.
#[derive(Clone, Debug)]
pub struct VirtualDic {
    /// The virtual correlation's field.
    pub field: Field,
    /// Its strain: the levelled FE map.
    pub strain: StrainField,
    /// The speckle it was rendered with.
    pub speckle: SpeckleParams,
}

/// Renders and measures the FE field `fe` as a capture of `reference`'s size and speckle would
/// show it, with the capture's `opts` and `strain` options (module docs).
pub fn virtual_dic(
    reference: &Image,
    fe: &GriddedField,
    opts: &CorrelateOptions,
    strain: &StrainOptions,
) -> Result<VirtualDic> {
    let (w, h) = (reference.width(), reference.height());
    let speckle = SpeckleParams {
        seed: SEED,
        ..fit_speckle(reference)?.params
    };
    // the pattern covers every reference point the deformed frame shows
    let mut reach: f64 = 0.0;
    for j in 0..=16 {
        for i in 0..=16 {
            let [u, v] = fe.displacement(w as f64 * i as f64 / 16.0, h as f64 * j as f64 / 16.0);
            reach = reach.max(u.abs()).max(v.abs());
        }
    }
    let m = reach + 8.0 * speckle.sigma + 4.0;
    let pattern = SpecklePattern::random(&speckle, [-m, -m, w as f64 + m, h as f64 + m])?;
    let r = render(&pattern, &Deformation::translation(0.0, 0.0), w, h, 2)?;
    let d = render_inverse(&pattern, &|x, y| fe.inverse(x, y), false, w, h, 2)?;
    let c = correlate(&r, &d, opts, None, None)?;
    let s = compute_strain(&c.field, strain, opts.subset)?;
    Ok(VirtualDic {
        field: c.field,
        strain: s,
        speckle,
    })
}

/// What the map of `z` says (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapComparison {
    /// Points compared.
    pub points: usize,
    /// RMS of z.
    #[serde(deserialize_with = "super::serde_nan::f64")]
    pub rms_z: f64,
    /// Share of the points with |z| > 2.
    #[serde(deserialize_with = "super::serde_nan::f64")]
    pub beyond_2: f64,
    /// Share of the points with |z| > 3.
    #[serde(deserialize_with = "super::serde_nan::f64")]
    pub beyond_3: f64,
    /// Points with |z| > 5.
    pub beyond_5: usize,
    /// Largest |z|.
    #[serde(deserialize_with = "super::serde_nan::f64")]
    pub max_abs_z: f64,
    /// Consistent, differs, or undetermined (no point compared).
    pub verdict: Verdict,
}

/// `z` per grid point (NaN where not compared) of the measured E_yy `dic` against the levelled
/// `levelled` on the same grid, and its statistics (module docs).
pub fn compare_maps(
    dic: &StrainField,
    levelled: &StrainField,
) -> Result<(Vec<f64>, MapComparison)> {
    if dic.grid != levelled.grid {
        return Err(Error::Mismatch(
            "virtual DIC: the levelled map's grid is not the measurement's".into(),
        ));
    }
    let z: Vec<f64> = (0..dic.grid.len())
        .map(|k| {
            let ok = dic.status[k] == StrainStatus::Ok && levelled.status[k] == StrainStatus::Ok;
            let s = dic.sigma[k].eyy;
            if ok && s > 0.0 {
                (dic.values[k].eyy - levelled.values[k].eyy) / s
            } else {
                f64::NAN
            }
        })
        .collect();
    let fin: Vec<f64> = z.iter().copied().filter(|v| v.is_finite()).collect();
    let n = fin.len();
    let share = |t: f64| fin.iter().filter(|v| v.abs() > t).count() as f64 / n.max(1) as f64;
    let rms_z = if n == 0 {
        f64::NAN
    } else {
        (fin.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt()
    };
    let beyond_3 = share(3.0);
    let verdict = if n == 0 {
        Verdict::Undetermined
    } else if rms_z <= MAX_RMS_Z && beyond_3 <= MAX_BEYOND_3 {
        Verdict::Consistent
    } else {
        Verdict::Differs
    };
    Ok((
        z,
        MapComparison {
            points: n,
            rms_z,
            beyond_2: share(2.0),
            beyond_3,
            beyond_5: fin.iter().filter(|v| v.abs() > 5.0).count(),
            max_abs_z: fin.iter().fold(f64::NAN, |m, v| {
                if v.abs() > m || m.is_nan() {
                    v.abs()
                } else {
                    m
                }
            }),
            verdict,
        },
    ))
}
