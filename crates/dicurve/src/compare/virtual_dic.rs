//! Virtual DIC: an FE displacement field levelled as a whole map, by rendering the frames DIC
//! would have seen and correlating them with the capture's own settings (Lava et al., Strain
//! 2020; MatchID's FE–DIC validation).
//!
//! 1. **The speckle.** A pattern of the reference frame's own statistics (blob size, coverage,
//!    intensities: [`crate::synth::fit::fit_speckle`]) of the frame's size, in two
//!    realisations (fixed seeds [`SEEDS`]).
//! 2. **The frames.** For each, the reference is that pattern; the deformed frame shows it moved
//!    by the FE field ([`FeDisplacement`], gridded or nodal, by its inverse map), both rendered exactly from the
//!    continuous speckle function ([`render_inverse`]), 2 x 2 supersampled, without noise.
//! 3. **The measurement.** [`correlate`] and [`compute_strain`] with the capture's options:
//!    same subset, shape function, step, pre-filter, strain window and measure.
//!
//! Each virtual map is the FE seen through the filter **plus its speckle's own pattern error**
//! (interpolation and shape-function mismatch of that realisation, largest near steep changes:
//! on the analytic boundary layer of `tests/virtual_dic.rs` two realisations differ by an RMS
//! of 0.9–1.5 σ of the measured point noise at the band's edges on dense speckle, by below
//! 0.2 σ a decay length away). The measured
//! map carries a pattern error of the same size from its own speckle. With `a`, `b` the two
//! virtual E_yy at a point, the **levelled FE** is their mean `(a + b)/2`, and the pattern
//! error of one realisation has the variance `σ_pat² = E[(a − b)²]/2`, estimated as the mean
//! of `(a − b)²/2` over the strain window (`w x w` grid points centred on the point, those where
//! both are measured; `(a − b)` is independent of `(a + b)` for equal Gaussian errors).
//!
//! **Map against map** ([`compare_maps`]): at every grid point where the measurement, both
//! virtual maps and σ are defined,
//!
//! ```text
//! z = (E_dic − (a + b)/2) / √(σ_dic² + σ_pat² + σ_pat²/2)
//! ```
//!
//! (σ_dic from the frame's noise and the overlap of the subsets, [`crate::strain`]; σ_pat² for
//! the measured speckle's pattern error, σ_pat²/2 for the mean of the two virtual ones). For
//! an FE model that is right, z is noise of RMS near 1. The map **differs** when RMS z >
//! [`MAX_RMS_Z`], or more than [`MAX_BEYOND_3`] of the points are beyond 3σ (a local
//! difference), or the block means of z exceed their χ² limit (a smooth difference below the
//! point noise, [`super::map_blocks`]); otherwise it is **consistent**.
//!
//! Measured on that boundary layer (`tests/virtual_dic.rs`, five speckle and noise seeds, 0.5 %
//! noise): an exact FE reads RMS z 1.03–1.10 on dense speckle (the strain σ of those frames is
//! 4–10 % below their noise-only scatter) and 0.90–0.94 on sparse dots, 0.1–1.4 % beyond 3σ,
//! none beyond 5σ, block Q/N 0.4–1.5 (26 blocks, limit 2.08); a decay length 30 % too long
//! reads RMS z 1.9–2.0 on dense (Q/N 77–84), and on sparse dots RMS z 0.99–1.05 and at most
//! 1.3 % beyond 3σ (no point test finds it) but Q/N 5.6–8.8. Before the second realisation
//! (σ_dic alone, one virtual map) the exact FE read RMS z 1.16 on dense speckle.

use super::fe_displacement::FeDisplacement;
use super::map_blocks::block_test;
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
pub(crate) const MAX_RMS_Z: f64 = 1.5;
/// Largest share of points beyond 3σ of a consistent map: 2 %, what Gaussian z of RMS 1.3
/// gives. (An exact FE reads up to 1.4 % on dense speckle, where the strain σ is up to 10 %
/// below the noise-only scatter and the correlated points cross 3σ in clumps: module docs.)
pub(crate) const MAX_BEYOND_3: f64 = 0.02;
/// The two virtual speckles' seeds.
pub const SEEDS: [u64; 2] = [0x5EED_F1E1D, 0x5EED_F1E1E];

/// The virtual measurement of an FE field, in two speckle realisations.
#[derive(Clone, Debug)]
pub struct VirtualDic {
    /// The virtual correlations' fields (one per seed of [`SEEDS`]).
    pub fields: [Field; 2],
    /// Their strains; their mean is the levelled FE map (module docs).
    pub strains: [StrainField; 2],
    /// The speckle statistics they were rendered with (with the first seed).
    pub speckle: SpeckleParams,
}

impl VirtualDic {
    /// The levelled FE E_yy per grid point, the mean of the two realisations (NaN where either
    /// is not ok).
    pub fn levelled_eyy(&self) -> Vec<f64> {
        let [a, b] = &self.strains;
        (0..a.grid.len())
            .map(|k| 0.5 * (eyy(a, k) + eyy(b, k)))
            .collect()
    }

    /// The pattern error σ_pat² of one realisation's E_yy per grid point: the mean of
    /// `(a − b)²/2` over the `window x window` grid points centred on it where both are
    /// measured (NaN where there are none; module docs).
    pub fn pattern_variance(&self, window: usize) -> Vec<f64> {
        let [a, b] = &self.strains;
        let g = a.grid;
        let d2: Vec<f64> = (0..g.len())
            .map(|k| (eyy(a, k) - eyy(b, k)).powi(2) / 2.0)
            .collect();
        let h = window / 2;
        (0..g.len())
            .map(|k| {
                let (i, j) = (k % g.nx, k / g.nx);
                let (mut s, mut n) = (0.0, 0usize);
                for y in j.saturating_sub(h)..(j + h + 1).min(g.ny) {
                    for x in i.saturating_sub(h)..(i + h + 1).min(g.nx) {
                        let v = d2[y * g.nx + x];
                        if v.is_finite() {
                            s += v;
                            n += 1;
                        }
                    }
                }
                if n == 0 {
                    f64::NAN
                } else {
                    s / n as f64
                }
            })
            .collect()
    }
}

/// E_yy at point `k`, NaN where the strain is not ok.
fn eyy(s: &StrainField, k: usize) -> f64 {
    if s.status[k] == StrainStatus::Ok {
        s.values[k].eyy
    } else {
        f64::NAN
    }
}

/// Renders and measures the FE field `fe` as a capture of `reference`'s size and speckle would
/// show it, with the capture's `opts` and `strain` options, once per seed of [`SEEDS`] (module
/// docs).
pub fn virtual_dic(
    reference: &Image,
    fe: &FeDisplacement,
    opts: &CorrelateOptions,
    strain: &StrainOptions,
) -> Result<VirtualDic> {
    let (w, h) = (reference.width(), reference.height());
    let fitted = fit_speckle(reference)?.params;
    // the pattern covers every reference point the deformed frame shows
    let mut reach: f64 = 0.0;
    for j in 0..=16 {
        for i in 0..=16 {
            let [u, v] = fe.displacement(w as f64 * i as f64 / 16.0, h as f64 * j as f64 / 16.0);
            reach = reach.max(u.abs()).max(v.abs());
        }
    }
    let m = reach + 8.0 * fitted.sigma + 4.0;
    let measure = |seed: u64| -> Result<(Field, StrainField)> {
        let speckle = SpeckleParams { seed, ..fitted };
        let pattern = SpecklePattern::random(&speckle, [-m, -m, w as f64 + m, h as f64 + m])?;
        let r = render(&pattern, &Deformation::translation(0.0, 0.0), w, h, 2)?;
        let d = render_inverse(&pattern, &|x, y| fe.inverse(x, y), false, w, h, 2)?;
        let c = correlate(&r, &d, opts, None, None)?;
        let s = compute_strain(&c.field, strain, opts.subset)?;
        Ok((c.field, s))
    };
    let (f0, s0) = measure(SEEDS[0])?;
    let (f1, s1) = measure(SEEDS[1])?;
    Ok(VirtualDic {
        fields: [f0, f1],
        strains: [s0, s1],
        speckle: SpeckleParams {
            seed: SEEDS[0],
            ..fitted
        },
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
    /// Blocks of the block test ([`super::map_blocks`]; 0 in a record written before it).
    #[serde(default)]
    pub blocks: usize,
    /// The block test's `Q / N`, the mean squared standardised block mean of z.
    #[serde(default = "nan", deserialize_with = "super::serde_nan::f64")]
    pub block_chi2: f64,
    /// Its limit, `χ²(N) / N` at 1 − [`super::map_blocks::FALSE_ALARM`].
    #[serde(default = "nan", deserialize_with = "super::serde_nan::f64")]
    pub block_limit: f64,
    /// Consistent, differs, or undetermined (no point compared).
    pub verdict: Verdict,
}

/// NaN, the value of a figure a record does not have.
fn nan() -> f64 {
    f64::NAN
}

/// `z` per grid point (NaN where not compared) of the measured E_yy `dic` against the virtual
/// measurement `virt` on the same grid, and its statistics (module docs).
pub fn compare_maps(dic: &StrainField, virt: &VirtualDic) -> Result<(Vec<f64>, MapComparison)> {
    if virt.strains.iter().any(|s| s.grid != dic.grid) {
        return Err(Error::Mismatch(
            "virtual DIC: the levelled map's grid is not the measurement's".into(),
        ));
    }
    let levelled = virt.levelled_eyy();
    let pattern = virt.pattern_variance(dic.window);
    let z: Vec<f64> = (0..dic.grid.len())
        .map(|k| {
            let s = dic.sigma[k].eyy;
            let var = s * s + 1.5 * pattern[k];
            if dic.status[k] == StrainStatus::Ok && s > 0.0 && var.is_finite() {
                (dic.values[k].eyy - levelled[k]) / var.sqrt()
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
    let blocks = block_test(&z, dic)?;
    let verdict = if n == 0 {
        Verdict::Undetermined
    } else if rms_z <= MAX_RMS_Z
        && beyond_3 <= MAX_BEYOND_3
        && (blocks.blocks == 0 || blocks.chi2_per_block <= blocks.limit_per_block)
    {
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
            blocks: blocks.blocks,
            block_chi2: blocks.chi2_per_block,
            block_limit: blocks.limit_per_block,
            verdict,
        },
    ))
}
