//! Gaussian smoothing of an image (the DIC pre-filter): separable and isotropic, or of any
//! covariance (the deformed frame's pre-filter matched through the warp,
//! [`crate::correlate::matched_prefilter`]).
//!
//! `g = I * G_σ` with the sampled kernel `G(k) ∝ exp(−k²/(2σ²))`, `|k| ≤ ⌈3σ⌉`, normalised to
//! sum 1 (accumulated in `f32`, ~1e-7 of full scale), applied along rows then columns with
//! mirror-symmetric borders. Smoothing both frames
//! with the same kernel suppresses the near-Nyquist content that bicubic interpolation
//! reproduces worst (and that aliasing puts there), at a small cost in noise sensitivity.

use crate::image::Image;
use rayon::prelude::*;

/// Mirror index `… 1 0 | 0 1 … n−1 | n−1 n−2 …` clamped to the image (half-sample symmetric).
fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let mut i = i;
    while i < 0 || i >= n {
        if i < 0 {
            i = -i - 1;
        }
        if i >= n {
            i = 2 * n - i - 1;
        }
    }
    i as usize
}

/// The normalised sampled kernel `G(k)`, `k = −⌈3σ⌉..=⌈3σ⌉` (`[1]` for σ <= 0).
pub fn kernel(sigma: f64) -> Vec<f64> {
    if !(sigma > 0.0) {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f64> = (-r..=r)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    for v in &mut k {
        *v /= s;
    }
    k
}

/// Smooths `img` with a Gaussian of standard deviation `sigma` px (returns a copy if σ <= 0).
pub fn gaussian(img: &Image, sigma: f64) -> Image {
    gaussian_mapped(img, sigma, |v| v)
}

/// [`gaussian`] in place (nothing happens if σ <= 0).
pub(crate) fn gaussian_in_place(img: &mut Image, sigma: f64) {
    if sigma > 0.0 {
        *img = gaussian_mapped(img, sigma, |v| v);
    }
}

/// Rows per band of [`gaussian_mapped`] (a band's row-filtered rows fit in L2).
const BAND: usize = 32;

/// `gaussian(map(img))`: each pixel value goes through `map` before it is filtered, so that a
/// pointwise transform (e.g. a standardisation) costs no pass of its own. The frame is filtered
/// in bands of [`BAND`] rows, in parallel: a band's rows (and the `r` rows either side that
/// its columns reach) are filtered along x into a band-sized buffer, then along y into the
/// output, so that no frame-sized temporary is written. Taps are added in a fixed order (the
/// kernel's), interior and mirrored borders alike: the same values for any band or thread.
pub(crate) fn gaussian_mapped(img: &Image, sigma: f64, map: impl Fn(f32) -> f32 + Sync) -> Image {
    let mut out = img.clone();
    gaussian_mapped_into(img, sigma, map, &mut out);
    out
}

/// [`gaussian_mapped`] into `out`, whose buffer is reused (resized to `img`'s size when it is
/// not): the same values, without allocating a frame.
pub(crate) fn gaussian_mapped_into(
    img: &Image,
    sigma: f64,
    map: impl Fn(f32) -> f32 + Sync,
    out: &mut Image,
) {
    let (w, h) = (img.width(), img.height());
    let src = img.data();
    out.reshape(w, h);
    if !(sigma > 0.0) {
        out.data_mut()
            .par_iter_mut()
            .zip(src.par_iter())
            .for_each(|(o, &v)| *o = map(v));
        return;
    }
    let k = kernel(sigma);
    let r = (k.len() / 2) as isize;
    let ru = r as usize;
    let kf: Vec<f32> = k.iter().map(|&v| v as f32).collect();
    let row_pass = |line: &[f32], mapped: &mut [f32], row: &mut [f32]| {
        for (m, &v) in mapped.iter_mut().zip(line) {
            *m = map(v);
        }
        // interior: one pass per tap over the row (vectorises), the taps added in the
        // same order as at the borders
        if w > 2 * ru {
            let inner = &mut row[ru..w - ru];
            inner.fill(0.0);
            for (t, kv) in kf.iter().enumerate() {
                for (o, v) in inner.iter_mut().zip(&mapped[t..]) {
                    *o += kv * v;
                }
            }
        }
        for x in (0..ru.min(w)).chain(ru.max(w.saturating_sub(ru))..w) {
            let mut acc = 0f32;
            for (t, kv) in kf.iter().enumerate() {
                acc += kv * mapped[reflect(x as isize + t as isize - r, w)];
            }
            row[x] = acc;
        }
    };
    out.data_mut()
        .par_chunks_mut(BAND * w.max(1))
        .enumerate()
        .for_each_init(
            || (vec![0f32; w], Vec::new()),
            |(mapped, rows), (b, band)| {
                let y0 = b * BAND;
                let n = band.len() / w.max(1);
                // the rows this band's columns read (mirrored at the frame's edges)
                let (mut lo, mut hi) = (usize::MAX, 0);
                for y in y0..y0 + n {
                    for t in 0..kf.len() {
                        let yy = reflect(y as isize + t as isize - r, h);
                        lo = lo.min(yy);
                        hi = hi.max(yy);
                    }
                }
                rows.resize((hi - lo + 1) * w, 0.0);
                for (yy, row) in (lo..=hi).zip(rows.chunks_mut(w)) {
                    row_pass(&src[yy * w..(yy + 1) * w], mapped, row);
                }
                for (y, row) in (y0..y0 + n).zip(band.chunks_mut(w)) {
                    row.fill(0.0);
                    for (t, kv) in kf.iter().enumerate() {
                        let yy = reflect(y as isize + t as isize - r, h) - lo;
                        for (o, v) in row.iter_mut().zip(&rows[yy * w..(yy + 1) * w]) {
                            *o += kv * v;
                        }
                    }
                }
            },
        );
}

/// A sampled 2-D Gaussian kernel ([`kernel_covariance`]): `taps[(j + ry)(2rx + 1) + i + rx]`
/// is the weight of the pixel `(x + i, y + j)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Kernel2 {
    /// The weights, row-major, summing to 1.
    pub taps: Vec<f64>,
    /// Reach along x (px).
    pub rx: usize,
    /// Reach along y (px).
    pub ry: usize,
}

impl Kernel2 {
    /// `Σ k²`, the share of white noise's variance the kernel passes.
    pub fn norm2(&self) -> f64 {
        self.taps.iter().map(|k| k * k).sum()
    }
}

/// The normalised sampled kernel of a Gaussian of covariance `cov = [Σxx, Σxy, Σyy]` (px²):
/// `G(i, j) ∝ exp(−½ (i, j) Σ⁻¹ (i, j)ᵀ)` over `|i| ≤ ⌈3√Σxx⌉`, `|j| ≤ ⌈3√Σyy⌉` (three
/// marginal standard deviations each way). For `Σ = σ² I` it is the outer product of
/// [`kernel`]`(σ)` with itself. A covariance that is not positive definite (or not finite)
/// gives the identity `[1]`.
pub fn kernel_covariance(cov: [f64; 3]) -> Kernel2 {
    let [a, b, c] = cov;
    let det = a * c - b * b;
    if !(a > 0.0 && c > 0.0 && det > 1e-12 * a * c && det.is_finite()) {
        return Kernel2 {
            taps: vec![1.0],
            rx: 0,
            ry: 0,
        };
    }
    let (rx, ry) = (
        (3.0 * a.sqrt()).ceil() as usize,
        (3.0 * c.sqrt()).ceil() as usize,
    );
    // Σ⁻¹ = [c, −b; −b, a] / det
    let (ia, ib, ic) = (c / det, -b / det, a / det);
    let mut taps = Vec::with_capacity((2 * rx + 1) * (2 * ry + 1));
    for j in -(ry as isize)..=ry as isize {
        for i in -(rx as isize)..=rx as isize {
            let (x, y) = (i as f64, j as f64);
            taps.push((-0.5 * (ia * x * x + 2.0 * ib * x * y + ic * y * y)).exp());
        }
    }
    let s: f64 = taps.iter().sum();
    for t in &mut taps {
        *t /= s;
    }
    Kernel2 { taps, rx, ry }
}

/// `G_Σ * map(img)` into `out` (resized to `img`'s size): the 2-D Gaussian of covariance
/// `cov` ([`kernel_covariance`]), not separable when `Σxy ≠ 0`, applied directly with
/// mirror-symmetric borders (the same as [`gaussian_mapped_into`]'s). The mapped frame is
/// first copied with its mirrored border into one padded buffer (allocated per call); each
/// output row then adds the kernel's taps in a fixed order, one pass per tap over the row: the
/// same values for any thread count.
pub(crate) fn gaussian_covariance_mapped_into(
    img: &Image,
    cov: [f64; 3],
    map: impl Fn(f32) -> f32 + Sync,
    out: &mut Image,
) {
    let (w, h) = (img.width(), img.height());
    let k = kernel_covariance(cov);
    let (rx, ry) = (k.rx, k.ry);
    let (pw, ph) = (w + 2 * rx, h + 2 * ry);
    let src = img.data();
    let mut padded = vec![0f32; pw * ph];
    padded.par_chunks_mut(pw).enumerate().for_each(|(py, row)| {
        let y = reflect(py as isize - ry as isize, h);
        let line = &src[y * w..(y + 1) * w];
        for (px, o) in row.iter_mut().enumerate() {
            *o = map(line[reflect(px as isize - rx as isize, w)]);
        }
    });
    let kf: Vec<f32> = k.taps.iter().map(|&v| v as f32).collect();
    let side = 2 * rx + 1;
    out.reshape(w, h);
    out.data_mut()
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            row.fill(0.0);
            for (j, taps) in kf.chunks(side).enumerate() {
                let line = &padded[(y + j) * pw..(y + j + 1) * pw];
                for (i, &kv) in taps.iter().enumerate() {
                    for (o, &v) in row.iter_mut().zip(&line[i..i + w]) {
                        *o += kv * v;
                    }
                }
            }
        });
}

/// Smooths `img` with a Gaussian of covariance `cov = [Σxx, Σxy, Σyy]` px²
/// ([`gaussian_covariance_mapped_into`]).
pub fn gaussian_covariance(img: &Image, cov: [f64; 3]) -> Image {
    let mut out = Image::empty();
    gaussian_covariance_mapped_into(img, cov, |v| v, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_covariance_kernel_is_the_definition_and_the_isotropic_case_is_the_separable_one() {
        let (w, h) = (23, 17);
        let data: Vec<f32> = (0..w * h)
            .map(|k| ((k * 7919) % 101) as f32 / 101.0)
            .collect();
        let img = Image::new(w, h, data.clone()).unwrap();
        // σ² I: the separable filter's values
        let iso = gaussian_covariance(&img, [0.49, 0.0, 0.49]);
        let sep = gaussian(&img, 0.7);
        for (a, b) in iso.data().iter().zip(sep.data()) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        // a sheared, stretched covariance against a direct evaluation, borders included
        let cov = [0.49, 0.3, 1.2];
        let got = gaussian_covariance(&img, cov);
        let det = cov[0] * cov[2] - cov[1] * cov[1];
        let (rx, ry) = (
            (3.0 * cov[0].sqrt()).ceil() as isize,
            (3.0 * cov[2].sqrt()).ceil() as isize,
        );
        assert_eq!((rx, ry), (3, 4));
        let g = |i: isize, j: isize| {
            let (x, y) = (i as f64, j as f64);
            (-0.5 * (cov[2] * x * x - 2.0 * cov[1] * x * y + cov[0] * y * y) / det).exp()
        };
        let norm: f64 = (-ry..=ry)
            .flat_map(|j| (-rx..=rx).map(move |i| g(i, j)))
            .sum();
        for y in 0..h {
            for x in 0..w {
                let mut want = 0.0;
                for j in -ry..=ry {
                    for i in -rx..=rx {
                        let xx = reflect(x as isize + i, w);
                        let yy = reflect(y as isize + j, h);
                        want += g(i, j) * f64::from(data[yy * w + xx]);
                    }
                }
                want /= norm;
                let v = f64::from(got.get(x, y).unwrap());
                assert!((v - want).abs() < 1e-6, "({x},{y}): {v} vs {want}");
            }
        }
        // the tilt is the covariance's: the weight at (1, 1) exceeds the one at (1, −1)
        let k = kernel_covariance(cov);
        let at = |i: isize, j: isize| k.taps[((j + ry) * (2 * rx + 1) + i + rx) as usize];
        assert!(at(1, 1) > 1.5 * at(1, -1));
        // white noise's variance falls as 1/(4π √det Σ) (sampled: within 2 %)
        let want = 1.0 / (4.0 * std::f64::consts::PI * det.sqrt());
        assert!(
            (k.norm2() / want - 1.0).abs() < 0.02,
            "{} vs {want}",
            k.norm2()
        );
        // not positive definite: the identity
        assert_eq!(kernel_covariance([1.0, 1.0, 1.0]).taps, vec![1.0]);
        assert_eq!(kernel_covariance([f64::NAN, 0.0, 1.0]).taps, vec![1.0]);
    }

    #[test]
    fn matches_a_direct_evaluation_of_the_definition() {
        // borders (mirror), narrow images (all border) and the vectorised interior alike
        for (w, h, sigma) in [
            (40, 30, 0.7),
            (9, 5, 1.0),
            (3, 4, 1.3),
            (1, 6, 0.7),
            (25, 1, 2.0),
        ] {
            let data: Vec<f32> = (0..w * h)
                .map(|k| ((k * 7919) % 101) as f32 / 101.0)
                .collect();
            let img = Image::new(w, h, data.clone()).unwrap();
            let out = gaussian(&img, sigma);
            let r = (3.0 * sigma).ceil() as isize;
            let g: Vec<f64> = (-r..=r)
                .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
                .collect();
            let sum: f64 = g.iter().sum();
            for y in 0..h {
                for x in 0..w {
                    let mut want = 0.0;
                    for (j, gy) in g.iter().enumerate() {
                        for (i, gx) in g.iter().enumerate() {
                            let xx = reflect(x as isize + i as isize - r, w);
                            let yy = reflect(y as isize + j as isize - r, h);
                            want += gx * gy * f64::from(data[yy * w + xx]);
                        }
                    }
                    want /= sum * sum;
                    let got = f64::from(out.get(x, y).unwrap());
                    assert!(
                        (got - want).abs() < 1e-6,
                        "{w}x{h} σ {sigma} at ({x},{y}): {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn preserves_constants_and_linear_ramps_in_the_interior() {
        let (w, h) = (40, 30);
        let data = (0..w * h).map(|k| 0.2 + 0.01 * (k % w) as f32).collect();
        let img = Image::new(w, h, data).unwrap();
        let s = gaussian(&img, 1.0);
        for y in 0..h {
            for x in 5..w - 5 {
                assert!((s.get(x, y).unwrap() - img.get(x, y).unwrap()).abs() < 1e-6);
            }
        }
    }
}
