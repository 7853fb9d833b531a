//! Analytic frames of the tests and benches: a random speckle pattern covering a `w x h` frame
//! and everything a deformation of reach `reach` px brings into it (a margin of
//! `reach + 8σ + 4` px), rendered from the continuous speckle function with 4 x 4
//! supersampling (never by resampling an image); and a frame stored as 14-bit codes and read
//! back.

#![allow(dead_code)]

use dicurve::image::{quantise, Image};
use dicurve::synth::{render, Deformation, SpeckleParams, SpecklePattern};

/// Samples per pixel along each axis when rendering.
pub const SUPERSAMPLE: usize = 4;

/// Default speckle with blob size `sigma` (px) and `seed`.
pub fn blobs(sigma: f64, seed: u64) -> SpeckleParams {
    SpeckleParams {
        sigma,
        seed,
        ..Default::default()
    }
}

/// Sparse flat dots on a flat background: 40 % cover, σ 2 px, contrast 0.25–0.5, `seed`.
pub fn sparse_dots(seed: u64) -> SpeckleParams {
    SpeckleParams {
        dots: true,
        coverage: 0.4,
        sigma: 2.0,
        low: 0.25,
        high: 0.5,
        seed,
        ..Default::default()
    }
}

/// A speckle pattern of `params` covering a `w x h` frame moved by up to `reach` px.
pub fn pattern(w: usize, h: usize, params: &SpeckleParams, reach: f64) -> SpecklePattern {
    let m = reach + 8.0 * params.sigma + 4.0;
    SpecklePattern::random(params, [-m, -m, w as f64 + m, h as f64 + m]).unwrap()
}

/// The `w x h` frame of `p` under `d`.
pub fn draw(p: &SpecklePattern, d: &Deformation, w: usize, h: usize) -> Image {
    render(p, d, w, h, SUPERSAMPLE).unwrap()
}

/// The undeformed state.
pub fn identity() -> Deformation {
    Deformation::translation(0.0, 0.0)
}

/// Reference and deformed frame (noise-free) of one speckle pattern of `params` under `d`.
pub fn frame_pair(w: usize, h: usize, params: &SpeckleParams, d: &Deformation) -> (Image, Image) {
    let p = pattern(w, h, params, d.max_displacement(w as f64, h as f64));
    (draw(&p, &identity(), w, h), draw(&p, d, w, h))
}

/// `img` quantised to 14-bit codes (as stored) and turned back into fractions of full scale.
pub fn to_14_bit(img: &Image) -> Image {
    let st = quantise(img, 14, false).unwrap();
    let data = st.words.iter().map(|&w| f32::from(w) / 16383.0).collect();
    Image::new(img.width(), img.height(), data).unwrap()
}

/// A deterministic `w x h` frame of independent values uniform in [0, 1) drawn from `seed`
/// (speckle-like, every code used).
pub fn uniform_frame(w: usize, h: usize, seed: u64) -> Image {
    let mut r = dicurve::rng::Rng::new(seed);
    let data = (0..w * h).map(|_| r.uniform() as f32).collect();
    Image::new(w, h, data).unwrap()
}

/// Share of the pixel at `x` (covering [x − ½, x + ½]) inside [a, b] along one axis.
fn overlap(x: f64, a: f64, b: f64) -> f64 {
    ((x + 0.5).min(b) - (x - 0.5).max(a)).clamp(0.0, 1.0)
}

/// A frame of textured patches in a flat surround of intensity `surround`: patch `[x0, y0, w,
/// h]` (px, reference frame) moved by `t` shows `source`'s pixels, and a pixel on a patch's edge
/// mixes source and surround by the exact share of its area inside the moved patch (so the
/// edge moves with the texture). All sources and the result are the same size.
pub fn patches_in_surround(patches: &[([usize; 4], &Image)], t: [f64; 2], surround: f32) -> Image {
    let (w, h) = (patches[0].1.width(), patches[0].1.height());
    let mut data = vec![surround; w * h];
    for (k, v) in data.iter_mut().enumerate() {
        let (x, y) = ((k % w) as f64, (k / w) as f64);
        let mut mixed = 0.0f64;
        let mut covered = 0.0f64;
        for (p, src) in patches {
            let (a, b) = (p[0] as f64 - 0.5 + t[0], (p[0] + p[2]) as f64 - 0.5 + t[0]);
            let (c, d) = (p[1] as f64 - 0.5 + t[1], (p[1] + p[3]) as f64 - 0.5 + t[1]);
            let m = overlap(x, a, b) * overlap(y, c, d);
            mixed += m * f64::from(src.data()[k]);
            covered += m;
        }
        *v = (mixed + (1.0 - covered) * f64::from(surround)) as f32;
    }
    Image::new(w, h, data).unwrap()
}

/// The `w x h` px window of `img` whose top-left pixel is (x0, y0) (it must lie inside).
pub fn crop(img: &Image, x0: usize, y0: usize, w: usize, h: usize) -> Image {
    let data = (y0..y0 + h)
        .flat_map(|y| img.row(y)[x0..x0 + w].iter().copied())
        .collect();
    Image::new(w, h, data).unwrap()
}
