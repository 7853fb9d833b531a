//! The uncertainty of a DIC line profile and of its localisation metrics, by a parametric
//! bootstrap with the points' own noise.
//!
//! The metrics (peak, its position, far field, peak-to-far ratio, decay length; [`super::metrics`])
//! are non-linear in the profile (a maximum, a selection of points, a log fit), so their σ is
//! not propagated by formula: the measured field is perturbed `N` times ([`SAMPLES`]) by
//! simulated displacement noise with the statistics the correlation predicts, and each perturbed
//! field goes through the same strain fit, profile and metrics; σ of a station or a metric is
//! half the width of the central 68.3 % of the samples (the 15.87th to 84.13th percentile: the
//! σ of a Gaussian, and unmoved by the rare sample whose fit runs off), over the samples where
//! it is defined, NaN when fewer than half are.
//!
//! **The simulated noise.** A first-order subset of side L measures the displacement as the
//! gradient-weighted mean of its pixels' residuals, so two subsets that share pixels share noise:
//! for an even texture the correlation of their errors is their overlap fraction,
//! `ρ = (1 − |Δx|/L)(1 − |Δy|/L)` (0 beyond L). The noise of point k is therefore simulated as
//! `σ_k · S_k / L_k`, with `S_k` the sum over the point's subset of independent ±1 pixel values
//! (each draw one random bit; the sum of L² of them is Gaussian to a good approximation and has
//! variance L²), `σ_k` the point's predicted σ_u or σ_v ([`crate::field::Point::sigma_u`]) and
//! `L_k` its own subset side. Only v is perturbed: u's noise enters E_yy only through
//! `u_y·δu_y`, second order (below 1 % of v's share of the variance while |u_y| < 0.01), and
//! leaving it out halves the work (the same correlation as
//! the strain σ's overlap factors, [`crate::strain`], here with every point's own σ and side);
//! through the bootstrap it is carried into every station and metric. Points without a finite σ are left
//! unperturbed and counted ([`ProfileSigma::unperturbed`]).
//!
//! Only the region of the field that the profile reads is perturbed ([`super::footprint::region`]).
//! Each sample draws from its own stream `(seed, sample)`, so the result is the same for every
//! thread count.
//!
//! **How a sample is computed without refitting.** The strain fit is linear in v, so a sample's
//! gradient at a point is the measured one plus the fit's sparse operator applied to the
//! perturbation ([`crate::strain::GradientOperator`]: the same windows and kernels as
//! [`compute_strain`]); only E_yy of the points the profile reads goes through the strain
//! measure again, and the profile is a fixed weighted sum of those values (the line's sampling
//! folded into one weight per grid point, `strain::profile::Band::weights`). The ±1 pixels are
//! bits of 64-bit words, and a subset's sum is read from per-column running sums of the rows'
//! population counts. Equal, up to rounding, to perturbing the field, running
//! [`compute_strain`] and [`ProfileLine::sample`] on it (the earlier method: σ within 1e-5
//! relative on the demo), at about a fifth of its instructions.

use super::footprint::{crop, region};
use super::{serde_nan, ProfileMetrics};
use crate::error::{Error, Result};
use crate::field::Field;
use crate::rng::Rng;
use crate::stats::percentile;
use crate::strain::profile::{ProfileComponent, ProfileLine};
use crate::strain::{compute_strain, GradientOperator, StrainOptions};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Bootstrap samples per profile: the relative standard error of a σ from N samples is about
/// `1/√(2N)`, 5 % here.
pub const SAMPLES: usize = 200;

/// Standard deviation of each localisation metric (units of the metrics; NaN where undefined).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricSigma {
    /// σ of the peak.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub peak: f64,
    /// σ of the peak's position.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub peak_at: f64,
    /// σ of the far field.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub far: f64,
    /// σ of the peak-to-far ratio.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub peak_to_far: f64,
    /// σ of the decay length.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub decay_length: f64,
}

/// The bootstrap's result for one profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileSigma {
    /// σ of each station's value, in the profile's order.
    #[serde(deserialize_with = "serde_nan::vec")]
    pub stations: Vec<f64>,
    /// σ of each metric.
    pub metrics: MetricSigma,
    /// Bootstrap samples.
    pub samples: usize,
    /// Measured points of the region that had no finite σ and were not perturbed.
    pub unperturbed: usize,
}

/// The metrics of a profile `(d px, value)`, as the caller defines them (unit, far field).
pub type MetricsOf<'a> = dyn Fn(&[(f64, f64)]) -> ProfileMetrics + Sync + 'a;

impl ProfileSigma {
    /// No σ known (NaN) for a profile of `stations` stations: what a profile without measured
    /// points near its line has.
    pub fn unknown(stations: usize) -> ProfileSigma {
        ProfileSigma {
            stations: vec![f64::NAN; stations],
            metrics: MetricSigma {
                peak: f64::NAN,
                peak_at: f64::NAN,
                far: f64::NAN,
                peak_to_far: f64::NAN,
                decay_length: f64::NAN,
            },
            samples: 0,
            unperturbed: 0,
        }
    }
}

/// A ±1 pixel field over a `w x h` pixel box, one bit per pixel (1: +1), row by row in 64-bit
/// words: bit `x % 64` of word `x / 64` of row y, the words drawn in row order.
struct SignRows {
    words: usize,
    bits: Vec<u64>,
}

impl SignRows {
    fn new() -> Self {
        SignRows {
            words: 0,
            bits: Vec::new(),
        }
    }

    /// Draws the field of a `w x h` box from `rng`.
    fn fill(&mut self, rng: &mut Rng, w: usize, h: usize) {
        self.words = w.div_ceil(64);
        self.bits.clear();
        self.bits
            .extend((0..self.words * h).map(|_| rng.next_u64()));
    }

    /// Sum of the pixel values over columns `x0..x1`, rows `y0..y1` (box-relative, non-empty).
    #[cfg(test)]
    fn box_sum(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> i32 {
        let (w0, w1) = (x0 / 64, (x1 - 1) / 64);
        let head = !0u64 << (x0 % 64);
        let tail = !0u64 >> (63 - (x1 - 1) % 64);
        let mut ones = 0u32;
        for row in self.bits.chunks_exact(self.words).take(y1).skip(y0) {
            ones += if w0 == w1 {
                (row[w0] & head & tail).count_ones()
            } else {
                (row[w0] & head).count_ones()
                    + row[w0 + 1..w1].iter().map(|b| b.count_ones()).sum::<u32>()
                    + (row[w1] & tail).count_ones()
            };
        }
        2 * ones as i32 - ((x1 - x0) * (y1 - y0)) as i32
    }

    /// The running sums of the rows' sums over columns `x0..x1` (non-empty): `out[y]` is the sum
    /// over rows `0..y`, so the box `x0..x1 x y0..y1` sums to `out[y1] − out[y0]`. Integer
    /// counts, so the CPU's population count instruction (where it has one) gives the same sums.
    fn column_prefix(&self, x0: usize, x1: usize, out: &mut Vec<i32>) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("popcnt") {
            // SAFETY: the CPU has the instruction (checked just above).
            return unsafe { self.column_prefix_popcnt(x0, x1, out) };
        }
        self.column_prefix_any(x0, x1, out)
    }

    /// [`Self::column_prefix`] compiled with the population count instruction.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "popcnt")]
    unsafe fn column_prefix_popcnt(&self, x0: usize, x1: usize, out: &mut Vec<i32>) {
        self.column_prefix_any(x0, x1, out)
    }

    #[inline(always)]
    fn column_prefix_any(&self, x0: usize, x1: usize, out: &mut Vec<i32>) {
        let (w0, w1) = (x0 / 64, (x1 - 1) / 64);
        let head = !0u64 << (x0 % 64);
        let tail = !0u64 >> (63 - (x1 - 1) % 64);
        let width = (x1 - x0) as i32;
        out.clear();
        out.push(0);
        let mut run = 0i32;
        for row in self.bits.chunks_exact(self.words.max(1)) {
            let ones = if w0 == w1 {
                (row[w0] & head & tail).count_ones()
            } else {
                (row[w0] & head).count_ones()
                    + row[w0 + 1..w1].iter().map(|b| b.count_ones()).sum::<u32>()
                    + (row[w1] & tail).count_ones()
            };
            run += 2 * ones as i32 - width;
            out.push(run);
        }
    }
}

/// Half the central 68.3 % interval of the finite values (module docs); NaN when fewer than
/// `min` are finite.
fn std_of(values: impl Iterator<Item = f64>, min: usize) -> f64 {
    let v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.len() < min.max(2) {
        return f64::NAN;
    }
    let mut v = v;
    0.5 * (percentile(&mut v, 0.841_34) - percentile(&mut v, 0.158_66))
}

/// The σ of the E_yy profile of `field` along `line` (strain options `strain`, options' subset
/// `subset` px for points whose own side is unknown) and of the metrics `metric_of` computes from
/// it, by `samples` bootstrap samples from `seed` (module docs).
pub fn profile_sigma(
    field: &Field,
    line: &ProfileLine,
    strain: &StrainOptions,
    subset: usize,
    metric_of: &MetricsOf<'_>,
    samples: usize,
    seed: u64,
) -> Result<ProfileSigma> {
    if samples < 2 {
        return Err(Error::param("profile σ: at least 2 bootstrap samples"));
    }
    let (sub, i0, j0) = region(&field.grid, line, strain.window)
        .ok_or_else(|| Error::param("profile σ: the line's band misses the grid"))?;
    let base = crop(field, &sub, i0, j0);
    // the pixel box the region's subsets cover
    let side = |p: &crate::field::Point| -> usize {
        let s = if p.subset_px > 0 {
            usize::from(p.subset_px)
        } else {
            subset
        };
        (s / 2) * 2 + 1
    };
    let (mut x_lo, mut y_lo, mut x_hi, mut y_hi) = (usize::MAX, usize::MAX, 0usize, 0usize);
    let mut unperturbed = 0;
    for (k, p) in base.points.iter().enumerate() {
        if !p.is_ok() {
            continue;
        }
        if !(p.sigma_u.is_finite() && p.sigma_v.is_finite()) {
            unperturbed += 1;
            continue;
        }
        let (x, y) = sub.position_of(k);
        let h = side(p) / 2;
        x_lo = x_lo.min(x.saturating_sub(h));
        y_lo = y_lo.min(y.saturating_sub(h));
        x_hi = x_hi.max(x + h + 1);
        y_hi = y_hi.max(y + h + 1);
    }
    if x_hi == 0 {
        return Err(Error::Measurement(
            "profile σ: no measured point with a σ near the line".into(),
        ));
    }
    let (bw, bh) = (x_hi - x_lo, y_hi - y_lo);
    if bw.saturating_mul(bh) > 200_000_000 {
        return Err(Error::param("profile σ: the line's band is too large"));
    }
    // the strain fit is linear in v: a sample's gradient is the measured one plus the fit's
    // operator applied to its perturbation; only the points the profile reads go through the
    // measure again, and the profile is their weighted sum
    let e0 = compute_strain(&base, strain, subset)?;
    let op = GradientOperator::of(&base, strain)?;
    let eyy0 = ProfileComponent::Eyy.values_from_strain(&base, &e0);
    let band = line.band(&sub)?;
    let weights = band.weights(&sub, |k| eyy0[k].is_finite());
    let mut read: Vec<usize> = weights.iter().flatten().map(|t| t.0).collect();
    read.sort_unstable();
    read.dedup();
    let draws: Vec<(Vec<f64>, ProfileMetrics)> = (0..samples)
        .into_par_iter()
        .map_init(
            || {
                let (sides, prefixes) = (Vec::<usize>::new(), Vec::<Vec<i32>>::new());
                (
                    SignRows::new(),
                    sides,
                    prefixes,
                    vec![0.0; base.points.len()],
                    eyy0.clone(),
                )
            },
            |(signs, sides, prefixes, dv, eyy), s| -> (Vec<f64>, ProfileMetrics) {
                let mut rng = Rng::stream(seed, s as u64);
                signs.fill(&mut rng, bw, bh);
                // the points of a grid column share their pixel columns (per subset side)
                for i in 0..sub.nx {
                    sides.clear();
                    for j in 0..sub.ny {
                        let k = j * sub.nx + i;
                        let p = &base.points[k];
                        dv[k] = 0.0;
                        if !(p.is_ok() && p.sigma_u.is_finite() && p.sigma_v.is_finite()) {
                            continue;
                        }
                        let (x, y) = sub.position_of(k);
                        let l = side(p);
                        let h = l / 2;
                        let (bx, by) = (x - h - x_lo, y - h - y_lo);
                        let at = match sides.iter().position(|&q| q == l) {
                            Some(at) => at,
                            None => {
                                if prefixes.len() == sides.len() {
                                    prefixes.push(Vec::new());
                                }
                                signs.column_prefix(bx, bx + l, &mut prefixes[sides.len()]);
                                sides.push(l);
                                sides.len() - 1
                            }
                        };
                        let sv = f64::from(prefixes[at][by + l] - prefixes[at][by]);
                        dv[k] = p.sigma_v * sv / l as f64;
                    }
                }
                for &k in &read {
                    let (dvx, dvy) = op.apply(k, dv);
                    let mut g = e0.gradients[k];
                    g.vx += dvx;
                    g.vy += dvy;
                    eyy[k] = strain.measure.of(&g).eyy;
                }
                let prof: Vec<(f64, f64)> = band
                    .dists
                    .iter()
                    .zip(&weights)
                    .map(|(&d, w)| {
                        let v = if w.is_empty() {
                            f64::NAN
                        } else {
                            w.iter().map(|&(k, wgt)| wgt * eyy[k]).sum()
                        };
                        (d, v)
                    })
                    .collect();
                let m = metric_of(&prof);
                (prof.into_iter().map(|p| p.1).collect(), m)
            },
        )
        .collect();
    let stations = draws.first().map_or(0, |d| d.0.len());
    let half = samples.div_ceil(2);
    let metric = |f: fn(&ProfileMetrics) -> f64| std_of(draws.iter().map(|d| f(&d.1)), half);
    Ok(ProfileSigma {
        stations: (0..stations)
            .map(|i| std_of(draws.iter().map(|d| d.0[i]), half))
            .collect(),
        metrics: MetricSigma {
            peak: metric(|m| m.peak),
            peak_at: metric(|m| m.peak_at),
            far: metric(|m| m.far),
            peak_to_far: metric(|m| m.peak_to_far),
            decay_length: metric(|m| m.decay_length),
        },
        samples,
        unperturbed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compare::metrics;
    use crate::field::{Grid, Point, Warp};

    fn uniform_field(sigma: f64, step: usize, subset: u16) -> Field {
        let grid = Grid {
            x0: 20,
            y0: 20,
            step,
            nx: 12,
            ny: 40,
        };
        let points = (0..grid.len())
            .map(|k| {
                let (_, y) = grid.position_of(k);
                let mut p = Point::from_warp(Warp::translation(0.0, 0.01 * y as f64));
                p.sigma_u = sigma;
                p.sigma_v = sigma;
                p.subset_px = subset;
                p
            })
            .collect();
        Field { grid, points }
    }

    #[test]
    fn box_sums_count_the_signs_inside_the_box() {
        let (w, h) = (200, 9);
        let mut t = SignRows::new();
        t.fill(&mut Rng::stream(5, 0), w, h);
        let pixel = |x: usize, y: usize| -> i32 {
            if t.bits[y * t.words + x / 64] >> (x % 64) & 1 == 1 {
                1
            } else {
                -1
            }
        };
        for (x0, x1) in [
            (0, 1),
            (3, 64),
            (63, 65),
            (60, 130),
            (0, 200),
            (128, 129),
            (70, 199),
        ] {
            for (y0, y1) in [(0, 1), (2, 9), (0, 9)] {
                let want: i32 = (y0..y1)
                    .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                    .map(|(x, y)| pixel(x, y))
                    .sum();
                assert_eq!(t.box_sum(x0, y0, x1, y1), want, "{x0}..{x1} x {y0}..{y1}");
                let mut prefix = Vec::new();
                t.column_prefix(x0, x1, &mut prefix);
                assert_eq!(prefix[y1] - prefix[y0], want, "{x0}..{x1} x {y0}..{y1}");
                t.column_prefix_any(x0, x1, &mut prefix);
                assert_eq!(prefix[y1] - prefix[y0], want, "{x0}..{x1} x {y0}..{y1}");
            }
        }
    }

    #[test]
    fn simulated_point_noise_has_the_overlap_correlation() {
        // the box sums of neighbouring points at Δ = 7 px, L = 15 px share 8/15 of their columns
        let (w, h) = (200, 40);
        let mut t = SignRows::new();
        let (mut s00, mut s01, mut s11) = (0.0, 0.0, 0.0);
        let n = 400;
        for s in 0..n {
            let mut rng = Rng::stream(3, s);
            t.fill(&mut rng, w, h);
            for x in (0..w - 30).step_by(23) {
                let a = f64::from(t.box_sum(x, 5, x + 15, 20)) / 15.0;
                let b = f64::from(t.box_sum(x + 7, 5, x + 22, 20)) / 15.0;
                s00 += a * a;
                s11 += b * b;
                s01 += a * b;
            }
        }
        let m = (n * ((w - 30) as u64).div_ceil(23)) as f64;
        let (va, vb, r) = (s00 / m, s11 / m, s01 / (s00 * s11).sqrt());
        assert!(
            (va - 1.0).abs() < 0.05 && (vb - 1.0).abs() < 0.05,
            "{va} {vb}"
        );
        assert!((r - 8.0 / 15.0).abs() < 0.04, "{r}");
    }

    #[test]
    fn station_sigma_follows_the_point_sigma_and_the_overlap() {
        let line = ProfileLine {
            from: (62.0, 48.0),
            to: (62.0, 260.0),
            width: 0.0,
        };
        let opts = StrainOptions::DEFAULT;
        let m = |p: &[(f64, f64)]| metrics(p, 150.0);
        // independent points (step = subset): the strain σ of the strain module is exact
        let f = uniform_field(0.01, 15, 15);
        let line15 = ProfileLine {
            from: (95.0, 80.0),
            to: (95.0, 500.0),
            width: 0.0,
        };
        let ps = profile_sigma(&f, &line15, &opts, 15, &m, 400, 1).unwrap();
        let e = compute_strain(&f, &opts, 15).unwrap();
        let k = f.grid.nx * 20 + 5;
        let want = e.sigma[k].eyy;
        // the station on grid point (5, 20): y = 20 + 300 = 320, d = 240
        let st = ps.stations[(240.0f64 / 7.5).round() as usize];
        assert!((st / want - 1.0).abs() < 0.12, "{st} {want}");
        // overlapping subsets (step 7, L 15): the strain σ's overlap factors model the same
        // correlation (for even σ and full windows exactly)
        let f = uniform_field(0.01, 7, 15);
        let ps = profile_sigma(&f, &line, &opts, 15, &m, 400, 1).unwrap();
        let e = compute_strain(&f, &opts, 15).unwrap();
        let want = e.sigma[f.grid.nx * 20 + 6].eyy;
        let st = ps.stations[(112.0f64 / 3.5).round() as usize];
        assert!((st / want - 1.0).abs() < 0.12, "{st} {want}");
        let independent = compute_strain(&f, &opts, 7).unwrap().sigma[f.grid.nx * 20 + 6].eyy;
        assert!(st / independent > 1.15, "{st} {independent}");
        assert_eq!(ps.unperturbed, 0);
        // thread counts do not change it
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| profile_sigma(&f, &line, &opts, 15, &m, 50, 9).unwrap());
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| profile_sigma(&f, &line, &opts, 15, &m, 50, 9).unwrap());
        assert_eq!(one, two);
    }
}
