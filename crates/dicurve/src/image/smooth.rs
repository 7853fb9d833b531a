//! Separable Gaussian smoothing of an image (optional DIC pre-filter).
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

#[cfg(test)]
mod tests {
    use super::*;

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
