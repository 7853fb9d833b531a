//! The Gaussian pre-filter chosen from the reference frame: the σ that minimises the predicted
//! total displacement error, interpolation bias plus random error (issue 39).
//!
//! **Spectrum.** The frame's power spectrum `S(k)` is measured on up to [`MAX_TILES`] tiles of
//! `T x T` px (`T` = [`TILE`], or the largest power of two that fits, at least [`MIN_TILE`]),
//! each with its mean removed and a separable Hann window `w`, averaged:
//! `S(k) = ⟨|X_k|²⟩ / Σ w²`, so that white noise of σ_n gives `S = σ_n²` in every bin and
//! `(1/T²) Σ_k S(k)` is the per-pixel variance. The frame's measured noise
//! ([`crate::image::noise::estimate`]) is taken off: `S_s = max(S − σ_n², 0)`, the pattern's
//! own spectrum. Frequencies `f = k/T` cycles/px, `−½ < f ≤ ½`.
//!
//! **Responses**, all exact for the sampled filters in use, read off impulse responses of the
//! crate's own code: the pre-filter's `G_σ(f) = Σ_j g_j cos 2πfj` (the sampled kernel of
//! [`crate::image::smooth::kernel`]); the gradient at pixel centres of the interpolating spline
//! ([`BSpline::gradients_at_pixels`]), `D(f) = −2 Σ_{j>0} h'(j) sin 2πfj` (≈ 2πf); and the
//! interpolation of a sampled tone `e^{2πifn}` at `n + δ`, whose ratio to the true value is
//! `R(f, δ) = Σ_j h(j + δ) e^{−2πif(j+δ)}` (`h` the spline's interpolant of a unit impulse,
//! [`BSpline::value`]); its phase `φ(f, δ) = arg R` is the interpolation's phase error.
//!
//! **Bias.** A tone whose interpolated phase is off by φ leaves the residual `−Aφ sin θ`;
//! projected on the gradient `−A D sin θ` by the Gauss–Newton step, a pattern of many tones
//! (both frames filtered, `W = S_s G_σ²`) measures u off by
//!
//! ```text
//! ε_u(δ) = − Σ_k W(k) D(f_x) φ(f_x, δ) / Σ_k W(k) D(f_x)²,    b_u = c_b · RMS_δ ε_u(δ)
//! ```
//!
//! over [`SHIFTS`] sub-pixel positions δ evenly in [0, 1) (v likewise with `f_y`). The Gaussian
//! takes energy near Nyquist (where φ is large) down by `G_σ² ≈ exp(−4π²σ²f²)`, more than the
//! gradient energy near the middle of the band. `c_b` = [`BIAS_SCALE`] accounts for what the
//! sampled spectrum cannot show (content beyond Nyquist that the camera's pixels alias into the
//! band moves with the true phase, not the aliased one); fitted on the analytic frames of
//! `tests/prefilter_choice.rs` (see the constant).
//!
//! **Random error.** The noise of both frames (σ_n each, independent) goes through the filter
//! too: with `a = g_x / Σ g_x²` the displacement noise is `σ_n² · 2 ‖Kᵀa‖²`
//! ([`super::uncertainty`]), which with `E₂ = (1/T²) Σ S_s G² D²` and
//! `E₄ = (1/T²) Σ S_s G⁴ D²` (per-pixel energies of the filtered gradient and of the gradient
//! filtered twice) over a subset of `N` = side² px is
//!
//! ```text
//! σ_u = σ_n · √(2 E₄ / (N E₂²))        (σ = 0: √2 σ_n / √Σ g_x²)
//! ```
//!
//! **Choice.** The predicted RMS error of one component is `√((b_u² + σ_u² + b_v² + σ_v²)/2)`;
//! the σ of [`CANDIDATES`] with the least is chosen. Pure: an image and numbers in, the choice
//! and its predictions out.

use super::CorrelateOptions;
use crate::error::{Error, Result};
use crate::image::interp::{BSpline, Kernel};
use crate::image::Image;
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use serde::Serialize;
use std::f64::consts::TAU;

/// Tile side (px) of the spectrum estimate.
pub(crate) const TILE: usize = 128;
/// Smallest tile; a frame smaller than this on either side cannot be judged.
pub(crate) const MIN_TILE: usize = 16;
/// Most tiles averaged (evenly spread over the frame, overlapping by half where it is small).
pub(crate) const MAX_TILES: usize = 64;
/// Sub-pixel positions over which the bias is averaged.
pub const SHIFTS: usize = 16;
/// σ (px) the choice is made from: 0 to 1 px in steps of 0.1 px. Beyond 1 px the filter
/// costs spatial resolution and run time (a 9-tap kernel and more) for little: the bias is
/// then under 0.001 px on the finest renderable pattern (`tests/prefilter_choice.rs`).
pub(crate) const CANDIDATES: [f64; 11] = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];
/// The fixed σ (px) whose predictions are reported beside the choice.
pub(crate) const REPORTED: [f64; 4] = [0.0, 0.5, 0.7, 1.0];
/// The bias model's scale `c_b` (module docs).
pub(crate) const BIAS_SCALE: f64 = 1.0;
/// Subsets sampled per axis for the random error (at most this squared).
pub(crate) const SUBSETS_PER_AXIS: usize = 12;
/// Pixels around a sampled subset's filter reach taken into its window (the spline's
/// prefilter and the Gaussian see the frame, not the window's mirrored border, there).
pub(crate) const WINDOW_MARGIN: usize = 6;
/// The first two edges of the three equal bands of radial frequency (cycles/px) whose mean
/// powers give the noise floor (module docs).
pub(crate) const NOISE_BANDS: [f64; 2] = [0.42, 0.5];

/// The predicted displacement error of one component (px) with a pre-filter of σ `sigma_px`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PredictedError {
    /// Pre-filter σ (px; 0 = none).
    pub sigma_px: f64,
    /// RMS interpolation bias over sub-pixel positions (px; u and v pooled).
    pub bias_px: f64,
    /// Random error from the frames' noise (px; u and v pooled).
    pub random_px: f64,
    /// `√(bias² + random²)` (px).
    pub total_px: f64,
}

/// What the frame says about the pre-filter ([module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PrefilterChoice {
    /// The σ with the least predicted error (px).
    pub sigma_px: f64,
    /// Its predicted errors.
    pub predicted: PredictedError,
    /// The predictions at the [`REPORTED`] σ.
    pub fixed: [PredictedError; 4],
    /// The pixel noise the random error was predicted with (fraction of full scale).
    pub noise_sigma: f64,
    /// The subset side (px) the random error was predicted for.
    pub subset: usize,
}

/// The pattern's measured spectrum and the interpolation's responses, ready to predict any σ.
struct Spectrum {
    t: usize,
    /// Pattern spectrum `S_s(kx, ky)`, row-major (`ky * t + kx`).
    s: Vec<f64>,
    /// `D(f_k)` per bin index.
    d: Vec<f64>,
    /// `φ(f_k, δ_i)`, `[i * t + k]`.
    phase: Vec<f64>,
    /// The noise floor read off the spectrum (power per bin, module docs).
    floor: f64,
}

/// Chooses the pre-filter for `img` (fractions of full scale) whose pixel noise was estimated
/// as `noise_sigma` (same units; [`crate::image::noise::estimate`]), for correlations with
/// `opts` (subset, interpolation kernel, `max_sigma`). An error when the frame is smaller than
/// [`MIN_TILE`] px on a side, too small for one subset, or the noise is not a finite number
/// `>= 0`.
pub fn choose(img: &Image, noise_sigma: f64, opts: &CorrelateOptions) -> Result<PrefilterChoice> {
    Ok(Model::new(img, noise_sigma, opts)?.choice())
}

/// The predicted error of `img` with the pre-filter σ `sigma` (px, 0..5; the model of
/// [`choose`]).
pub fn predict(
    img: &Image,
    noise_sigma: f64,
    opts: &CorrelateOptions,
    sigma: f64,
) -> Result<PredictedError> {
    if !(0.0..=5.0).contains(&sigma) {
        return Err(Error::param(format!(
            "pre-filter choice: σ {sigma} must be 0..5 px"
        )));
    }
    Ok(Model::new(img, noise_sigma, opts)?.predict(sigma))
}

/// How a correlation's pre-filter was set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum PrefilterSource {
    /// Chosen from the reference frame ([`choose`]).
    Auto,
    /// Given in the settings.
    Given,
    /// Asked to be chosen, but the frame was too small to judge:
    /// [`FALLBACK_PREFILTER`](super::FALLBACK_PREFILTER).
    Fallback,
}

/// The pre-filter a correlation used, how it was set, and what the reference frame predicts
/// (recorded in `field.json` under `frames.prefilter`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PrefilterFacts {
    /// The σ used (px; 0 = none).
    pub sigma_px: f64,
    /// How it was set.
    pub source: PrefilterSource,
    /// The predicted errors at the σ used (`None` when the frame was too small to judge).
    pub predicted: Option<PredictedError>,
    /// The frame's own choice and its predictions (`None` likewise).
    pub suggestion: Option<PrefilterChoice>,
}

/// `opts` with the pre-filter resolved for `reference` (noise σ `noise_sigma`): the given σ,
/// or the frame's choice ([`choose`]) when none is given, or
/// [`FALLBACK_PREFILTER`](super::FALLBACK_PREFILTER) when the frame cannot be judged; with
/// what was decided. The choice is made (and recorded) whether or not a σ is given.
pub fn resolve(
    reference: &Image,
    noise_sigma: f64,
    opts: &CorrelateOptions,
) -> (CorrelateOptions, PrefilterFacts) {
    let model = Model::new(reference, noise_sigma, opts).ok();
    let suggestion = model.as_ref().map(|m| m.choice());
    let (sigma, source) = match (opts.prefilter_sigma, suggestion) {
        (Some(s), _) => (s, PrefilterSource::Given),
        (None, Some(c)) => (c.sigma_px, PrefilterSource::Auto),
        (None, None) => (super::FALLBACK_PREFILTER, PrefilterSource::Fallback),
    };
    let facts = PrefilterFacts {
        sigma_px: sigma,
        source,
        predicted: match (source, suggestion) {
            (PrefilterSource::Auto, Some(c)) => Some(c.predicted),
            _ => model.map(|m| m.predict(sigma)),
        },
        suggestion,
    };
    (
        CorrelateOptions {
            prefilter_sigma: Some(sigma),
            ..opts.clone()
        },
        facts,
    )
}

/// The measured spectrum, the sampled subsets and the noise: everything a σ is judged on.
struct Model<'a> {
    img: &'a Image,
    spectrum: Spectrum,
    /// Subset centres sampled for the random error.
    centres: Vec<(usize, usize)>,
    noise: f64,
    opts: CorrelateOptions,
}

impl<'a> Model<'a> {
    fn new(img: &'a Image, noise_sigma: f64, opts: &CorrelateOptions) -> Result<Model<'a>> {
        if !(noise_sigma >= 0.0 && noise_sigma.is_finite()) {
            return Err(Error::param(format!(
                "pre-filter choice: noise {noise_sigma} must be a finite number >= 0"
            )));
        }
        let (w, h) = (img.width(), img.height());
        let reach = opts.subset / 2 + WINDOW_MARGIN + largest_radius();
        if w < 2 * reach + 1 || h < 2 * reach + 1 {
            return Err(Error::param(format!(
                "pre-filter choice: a {w} x {h} px frame is too small for one {} px subset and \
                 its filter margin",
                opts.subset
            )));
        }
        let spectrum = Spectrum::measure(img, opts.kernel)?;
        // the frame's noise, or the spectrum's floor where that is lower (module docs)
        let noise = noise_sigma.min(spectrum.floor.sqrt());
        let spectrum = spectrum.without_noise(noise);
        let along = |n: usize| {
            let count = ((n - 2 * reach) / opts.subset.max(1)).clamp(1, SUBSETS_PER_AXIS);
            origins(n - 2 * reach, 1, count)
                .into_iter()
                .map(move |o| o + reach)
        };
        let centres = along(h)
            .flat_map(|y| along(w).map(move |x| (x, y)))
            .collect();
        Ok(Model {
            img,
            spectrum,
            centres,
            noise,
            opts: opts.clone(),
        })
    }

    /// The candidate with the least predicted error (the first of equals).
    fn choice(&self) -> PrefilterChoice {
        let all: Vec<PredictedError> = CANDIDATES.iter().map(|&s| self.predict(s)).collect();
        let best = *all
            .iter()
            .min_by(|a, b| a.total_px.total_cmp(&b.total_px))
            .expect("candidates are not empty");
        // (the reported σ are candidates: their predictions are at hand)
        let at = |s: f64| {
            all.iter()
                .find(|p| p.sigma_px == s)
                .copied()
                .unwrap_or_else(|| self.predict(s))
        };
        PrefilterChoice {
            sigma_px: best.sigma_px,
            predicted: best,
            fixed: REPORTED.map(at),
            noise_sigma: self.noise,
            subset: self.opts.subset,
        }
    }

    fn predict(&self, sigma: f64) -> PredictedError {
        let b2 = self.spectrum.bias2(sigma);
        let r2 = self.random2(sigma);
        let fix = |v: f64| {
            if v.is_finite() {
                v.sqrt()
            } else {
                f64::INFINITY
            }
        };
        PredictedError {
            sigma_px: sigma,
            bias_px: fix(b2),
            random_px: fix(r2),
            total_px: fix(b2 + r2),
        }
    }

    /// Mean over the sampled subsets of `(σ_u² + σ_v²)/2`, each at most `max_sigma²`.
    fn random2(&self, sigma: f64) -> f64 {
        let k = crate::image::smooth::kernel(sigma);
        let r = k.len() / 2;
        let half = self.opts.subset / 2;
        let side = 2 * half + 1;
        let o = r + WINDOW_MARGIN;
        let ws = side + 2 * o;
        let n2 = self.noise * self.noise;
        let nu = n2 * super::uncertainty::gradient_noise_gain(sigma, self.opts.kernel);
        let cap = self.opts.max_sigma * self.opts.max_sigma;
        let (w, h, data) = (self.img.width(), self.img.height(), self.img.data());
        let big = side + 2 * r;
        // a σ beyond the candidates' (a fixed one, recorded beside the choice) needs a wider
        // window than the centres were placed for: the centres where it does not fit are skipped
        let fits = |&&(cx, cy): &&(usize, usize)| {
            cx >= half + o && cy >= half + o && cx + half + o < w && cy + half + o < h
        };
        let vars: Vec<f64> = self
            .centres
            .par_iter()
            .filter(fits)
            .map(|&(cx, cy)| {
                let (x0, y0) = (cx - half - o, cy - half - o);
                let win: Vec<f32> = (0..ws)
                    .flat_map(|y| data[(y0 + y) * w + x0..][..ws].iter().copied())
                    .collect();
                let Ok(win) = Image::new(ws, ws, win) else {
                    return cap;
                };
                let win = crate::image::smooth::gaussian(&win, sigma);
                let (fx, fy) = BSpline::new(&win, self.opts.kernel).gradients_at_pixels();
                let mut var = 0.0;
                for g in [&fx, &fy] {
                    // Σ g² over the subset and ‖K (g·1_S)‖²
                    let mut e = 0.0;
                    let mut a = vec![0.0f64; big * big];
                    for y in 0..side {
                        for x in 0..side {
                            let v = f64::from(g[(o + y) * ws + o + x]);
                            e += v * v;
                            a[(r + y) * big + r + x] = v;
                        }
                    }
                    let q = filtered_energy(&a, big, &k);
                    let signal = e - (side * side) as f64 * nu;
                    var += if signal > 0.5 * e {
                        (2.0 * n2 * q / (signal * signal)).min(cap)
                    } else {
                        cap
                    };
                }
                0.5 * var
            })
            .collect();
        if vars.is_empty() {
            return cap;
        }
        vars.iter().sum::<f64>() / vars.len() as f64
    }
}

/// `Σ (K a)²` of the `n x n` array `a` for the separable kernel `k`, zero outside.
fn filtered_energy(a: &[f64], n: usize, k: &[f64]) -> f64 {
    let r = (k.len() / 2) as isize;
    let pass = |src: &[f64], along_x: bool| {
        let mut out = vec![0.0f64; n * n];
        for y in 0..n {
            for x in 0..n {
                let mut s = 0.0;
                for (j, kj) in k.iter().enumerate() {
                    let d = j as isize - r;
                    let (xx, yy) = if along_x {
                        (x as isize + d, y as isize)
                    } else {
                        (x as isize, y as isize + d)
                    };
                    if (0..n as isize).contains(&xx) && (0..n as isize).contains(&yy) {
                        s += kj * src[yy as usize * n + xx as usize];
                    }
                }
                out[y * n + x] = s;
            }
        }
        out
    };
    pass(&pass(a, true), false).iter().map(|v| v * v).sum()
}

/// Radius (px) of the largest candidate's kernel.
fn largest_radius() -> usize {
    crate::image::smooth::kernel(CANDIDATES[CANDIDATES.len() - 1]).len() / 2
}

/// Signed frequency (cycles/px) of bin `k` of `t`.
fn freq(k: usize, t: usize) -> f64 {
    if 2 * k <= t {
        k as f64 / t as f64
    } else {
        k as f64 / t as f64 - 1.0
    }
}

/// Separable Hann window of side `t`.
fn hann(t: usize) -> Vec<f64> {
    (0..t)
        .map(|i| 0.5 - 0.5 * (TAU * (i as f64 + 0.5) / t as f64).cos())
        .collect()
}

/// Tile origins along a side of `n` px: `count` evenly spaced (first at 0, last at `n − t`).
fn origins(n: usize, t: usize, count: usize) -> Vec<usize> {
    if count <= 1 || n == t {
        return vec![(n - t) / 2];
    }
    (0..count).map(|i| i * (n - t) / (count - 1)).collect()
}

impl Spectrum {
    fn measure(img: &Image, kernel: Kernel) -> Result<Spectrum> {
        let (w, h) = (img.width(), img.height());
        if w.min(h) < MIN_TILE {
            return Err(Error::param(format!(
                "pre-filter choice: a {w} x {h} px frame is smaller than the {MIN_TILE} px needed"
            )));
        }
        let t = TILE.min(1 << (usize::BITS - 1 - w.min(h).leading_zeros()));
        // tiles overlapping by half, at most MAX_TILES (fewer per axis in proportion)
        let (mut nx, mut ny) = ((2 * w / t).max(2) - 1, (2 * h / t).max(2) - 1);
        while nx * ny > MAX_TILES {
            if nx >= ny {
                nx -= 1
            } else {
                ny -= 1
            }
        }
        let (ox, oy) = (origins(w, t, nx), origins(h, t, ny));
        let win = hann(t);
        let w2: f64 = win.iter().map(|v| v * v).sum::<f64>().powi(2);
        let fft = FftPlanner::<f64>::new().plan_fft_forward(t);
        let data = img.data();
        let mut acc = vec![0.0f64; t * t];
        let mut buf = vec![Complex::new(0.0, 0.0); t * t];
        let mut col = vec![Complex::new(0.0, 0.0); t];
        let mut tiles = 0usize;
        for &y0 in &oy {
            for &x0 in &ox {
                let mut mean = 0.0;
                for y in 0..t {
                    for x in 0..t {
                        mean += f64::from(data[(y0 + y) * w + x0 + x]);
                    }
                }
                mean /= (t * t) as f64;
                for y in 0..t {
                    for x in 0..t {
                        let v = f64::from(data[(y0 + y) * w + x0 + x]) - mean;
                        buf[y * t + x] = Complex::new(v * win[x] * win[y], 0.0);
                    }
                }
                for row in buf.chunks_exact_mut(t) {
                    fft.process(row);
                }
                for x in 0..t {
                    for y in 0..t {
                        col[y] = buf[y * t + x];
                    }
                    fft.process(&mut col);
                    for y in 0..t {
                        acc[y * t + x] += col[y].norm_sqr();
                    }
                }
                tiles += 1;
            }
        }
        let s: Vec<f64> = acc.iter().map(|a| a / (tiles as f64 * w2)).collect();
        // the noise floor: mean power in three equal bands of radial frequency beyond the
        // axes' Nyquist, extrapolated to a geometric decay of the pattern's part (Aitken)
        let mut bands = [(0.0f64, 0usize); 3];
        for ky in 0..t {
            for kx in 0..t {
                let rho = freq(kx, t).hypot(freq(ky, t));
                let i = ((rho - NOISE_BANDS[0]) / (NOISE_BANDS[1] - NOISE_BANDS[0])).floor();
                if (0.0..3.0).contains(&i) {
                    bands[i as usize].0 += s[ky * t + kx];
                    bands[i as usize].1 += 1;
                }
            }
        }
        let [s1, s2, s3] = bands.map(|(sum, n)| sum / n.max(1) as f64);
        let floor = if s2 - s3 > 0.05 * s3 && s1 - s2 > s2 - s3 {
            ((s1 * s3 - s2 * s2) / (s1 + s3 - 2.0 * s2)).clamp(0.0, s3)
        } else {
            s3
        };
        let (d, phase) = responses(kernel, t);
        Ok(Spectrum {
            t,
            s,
            d,
            phase,
            floor,
        })
    }

    /// The pattern's own spectrum: white noise of σ `noise` taken off every bin.
    fn without_noise(mut self, noise: f64) -> Spectrum {
        let n2 = noise * noise;
        for v in &mut self.s {
            *v = (*v - n2).max(0.0);
        }
        self
    }

    /// `b²` at pre-filter σ `sigma`: the squared RMS bias, u and v pooled.
    fn bias2(&self, sigma: f64) -> f64 {
        let t = self.t;
        let k = crate::image::smooth::kernel(sigma);
        let r = (k.len() / 2) as i64;
        let g: Vec<f64> = (0..t)
            .map(|b| {
                let f = freq(b, t);
                (-r..=r)
                    .map(|j| k[(j + r) as usize] * (TAU * f * j as f64).cos())
                    .sum()
            })
            .collect();
        // along x (u) with the spectrum as is, along y (v) with it transposed
        let axis = |transposed: bool| {
            // per f bin of the axis: Σ over the other axis of S G_other²
            let m2: Vec<f64> = (0..t)
                .map(|a| {
                    g.iter()
                        .enumerate()
                        .map(|(o, go)| {
                            let s = if transposed {
                                self.s[a * t + o]
                            } else {
                                self.s[o * t + a]
                            };
                            s * go * go
                        })
                        .sum()
                })
                .collect();
            // the slope of the residual against u: Σ W D 2πf
            let e2: f64 = (0..t)
                .map(|a| m2[a] * g[a] * g[a] * self.d[a] * TAU * freq(a, t))
                .sum();
            let bias2 = (0..SHIFTS)
                .map(|i| {
                    let num: f64 = (0..t)
                        .map(|a| m2[a] * g[a] * g[a] * self.d[a] * self.phase[i * t + a])
                        .sum();
                    (num / e2).powi(2)
                })
                .sum::<f64>()
                / SHIFTS as f64;
            BIAS_SCALE * BIAS_SCALE * bias2
        };
        // (a frame without pattern: 0/0, NaN, read as infinite by the caller)
        let b2 = 0.5 * (axis(false) + axis(true));
        if b2.is_nan() {
            f64::INFINITY
        } else {
            b2
        }
    }
}

/// `D(f_k)` and `φ(f_k, δ_i)` of `kernel` on `t` bins (module docs), from the interpolant of a
/// unit impulse.
fn responses(kernel: Kernel, t: usize) -> (Vec<f64>, Vec<f64>) {
    const N: usize = 65;
    const C: usize = N / 2;
    const REACH: i64 = 16;
    let mut data = vec![0.0f32; N * N];
    data[C * N + C] = 1.0;
    let img = Image::new(N, N, data).expect("a fixed-size impulse frame");
    let spline = BSpline::new(&img, kernel);
    let (fx, _) = spline.gradients_at_pixels();
    let dj: Vec<f64> = (1..=REACH as usize)
        .map(|j| f64::from(fx[C * N + C + j]))
        .collect();
    let d = (0..t)
        .map(|b| {
            let f = freq(b, t);
            -2.0 * dj
                .iter()
                .enumerate()
                .map(|(j, v)| v * (TAU * f * (j + 1) as f64).sin())
                .sum::<f64>()
        })
        .collect();
    let mut phase = vec![0.0f64; SHIFTS * t];
    for i in 0..SHIFTS {
        let delta = i as f64 / SHIFTS as f64;
        let h: Vec<(f64, f64)> = (-REACH..=REACH)
            .map(|j| {
                let x = j as f64 + delta;
                (x, spline.value(C as f64 + x, C as f64).unwrap_or(0.0))
            })
            .collect();
        for b in 0..t {
            let f = freq(b, t);
            let (re, im) = h.iter().fold((0.0, 0.0), |(re, im), &(x, v)| {
                let a = -TAU * f * x;
                (re + v * a.cos(), im + v * a.sin())
            });
            phase[i * t + b] = im.atan2(re);
        }
    }
    (d, phase)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A frame of two tones along x and the same along y, at 0.05 and `f` cycles/px
    /// (amplitudes 0.1 and 0.025).
    fn tones(f: f64, w: usize, h: usize) -> Image {
        let one = |x: f64| 0.1 * (TAU * 0.05 * x).cos() + 0.025 * (TAU * f * x).cos();
        let data = (0..w * h)
            .map(|i| (0.5 + one((i % w) as f64) + one((i / w) as f64)) as f32)
            .collect();
        Image::new(w, h, data).unwrap()
    }

    #[test]
    fn responses_are_those_of_the_cubic_b_spline() {
        let t = 64;
        let (d, phase) = responses(Kernel::CubicBSpline, t);
        for b in 0..t {
            let f = freq(b, t);
            let c = TAU * f;
            // D = sin 2πf / ((2 + cos 2πf)/3)
            assert!((d[b] - c.sin() * 3.0 / (2.0 + c.cos())).abs() < 1e-5, "{f}");
            // no phase error at δ = 0 (interpolation at the samples)
            assert!(phase[b].abs() < 1e-5);
        }
        // at δ = ½ the interpolation is symmetric: no phase error either
        // (at Nyquist R(½, ½) = 0: no phase to speak of)
        let half = &phase[SHIFTS / 2 * t..][..t];
        assert!((0..t).filter(|&b| 2 * b != t).all(|b| half[b].abs() < 1e-5));
    }

    #[test]
    fn a_flat_or_tiny_frame_is_refused_or_left_infinite() {
        let small = Image::new(10, 40, vec![0.5; 400]).unwrap();
        assert!(choose(&small, 0.01, &CorrelateOptions::DEFAULT).is_err());
        let big = tones(0.1, 64, 64);
        assert!(choose(&big, f64::NAN, &CorrelateOptions::DEFAULT).is_err());
        let flat = Image::new(64, 64, vec![0.5; 64 * 64]).unwrap();
        let c = choose(&flat, 0.01, &CorrelateOptions::DEFAULT).unwrap();
        assert!(c.predicted.total_px.is_infinite());
    }

    #[test]
    fn blur_takes_the_bias_of_the_fine_tone_away_and_noise_makes_it_pay_less() {
        // without noise the bias rules: it falls with σ, and the most blur wins
        let clean = choose(&tones(0.35, 128, 128), 0.0, &CorrelateOptions::DEFAULT).unwrap();
        assert_eq!(clean.sigma_px, *CANDIDATES.last().unwrap());
        assert!(clean.fixed.windows(2).all(|p| p[1].bias_px < p[0].bias_px));
        assert!(clean.fixed[0].bias_px > 10.0 * clean.predicted.bias_px);
        assert!(clean.predicted.random_px == 0.0);
        // the same frame with 2 % noise (white, added): the random error counts, and is the
        // larger the more the filter reshapes the gradients
        let mut noisy = tones(0.35, 128, 128);
        crate::synth::add_noise(&mut noisy, 0.02, 7).unwrap();
        let n = crate::image::noise::estimate(&noisy).sigma;
        let c = choose(&noisy, n, &CorrelateOptions::DEFAULT).unwrap();
        assert!(c.predicted.random_px > 0.0);
        assert!(c.sigma_px < clean.sigma_px, "{c:?}");
    }
}
