//! The `Correlator` (a reference prepared once, the deformed frames' buffers reused frame after
//! frame) gives exactly what `correlate` gives for each pair, bit for bit: for four scenes
//! (dense speckle, sparse dots on a flat background, bright saturated spots, textured patches in
//! a texture-less surround), each through a sequence whose frames gain and lose glare and a
//! flat occluder, so that every reused buffer goes from holding a map to holding none and back;
//! with starting fields; from two threads at once; and after a frame it refused (wrong size, a
//! NaN pixel).

mod common;

use common::fields::first_difference;
use common::frames::{blobs, crop, draw, patches_in_surround, pattern};
use dicurve::correlate::{correlate, CorrelateOptions, Correlation, Correlator};
use dicurve::image::Image;
use dicurve::synth::{add_noise, Deformation, SpeckleParams};
use dicurve::Error;

const W: usize = 200;
const H: usize = 150;

/// A frame of `params` (pattern seed in `params`) moved by `(u, v)`, with 0.5 % noise.
fn frame(params: &SpeckleParams, u: f64, v: f64, noise_seed: u64) -> Image {
    let p = pattern(W, H, params, 3.0);
    let mut img = draw(&p, &Deformation::translation(u, v), W, H);
    add_noise(&mut img, 0.005, noise_seed).unwrap();
    img
}

fn dots() -> SpeckleParams {
    SpeckleParams {
        dots: true,
        coverage: 0.3,
        low: 0.15,
        high: 0.75,
        ..blobs(2.5, 23)
    }
}

fn spots() -> SpeckleParams {
    SpeckleParams {
        spots: 0.03,
        ..blobs(2.0, 41)
    }
}

/// Two textured patches (dense, dots) moved by `t` in a dark surround, 0.5 % noise.
fn surround(t: [f64; 2], noise_seed: u64) -> Image {
    let shift = Deformation::translation(t[0], t[1]);
    let a = draw(&pattern(W, H, &blobs(2.0, 21), 3.0), &shift, W, H);
    let b = draw(&pattern(W, H, &dots(), 3.0), &shift, W, H);
    let mut img = patches_in_surround(
        &[([10, 20, 80, 100], &a), ([110, 20, 80, 100], &b)],
        t,
        0.05,
    );
    add_noise(&mut img, 0.005, noise_seed).unwrap();
    img
}

/// Asserts that two correlations have the same field in every bit.
#[track_caller]
fn assert_same(a: &Correlation, b: &Correlation, what: &str) {
    assert!(a.field.valid_count() > 0, "{what}: nothing measured");
    if let Some(k) = first_difference(&a.field, &b.field) {
        panic!(
            "{what}: point {k} differs: {:?} against {:?}",
            a.field.points[k], b.field.points[k]
        );
    }
}

/// The scenes a correlator is made for: dense speckle, sparse dots on a flat background,
/// saturated spots, textured patches in a texture-less surround.
#[derive(Clone, Copy, Debug)]
enum Scene {
    Dense,
    Dots,
    Spots,
    Surround,
}

/// `scene` moved by `t`, with 0.5 % noise.
fn scene(s: Scene, t: [f64; 2], seed: u64) -> Image {
    match s {
        Scene::Dense => frame(&blobs(2.0, 31), t[0], t[1], seed),
        Scene::Dots => frame(&dots(), t[0], t[1], seed),
        Scene::Spots => frame(&spots(), t[0], t[1], seed),
        Scene::Surround => surround(t, seed),
    }
}

/// `img` with the rectangle `[x0, y0, w, h]` set to `value`: glare (1.0, saturated) or a flat
/// occluder (texture-less).
fn painted(img: &Image, r: [usize; 4], value: f32) -> Image {
    let mut data = img.data().to_vec();
    for y in r[1]..r[1] + r[3] {
        data[y * W + r[0]..y * W + r[0] + r[2]].fill(value);
    }
    Image::new(W, H, data).unwrap()
}

/// A sequence of `s` whose frames change state, so that each buffer of the correlator is
/// refilled from every other state: clean, with glare, with a flat occluder, with both.
fn sequence(s: Scene) -> Vec<(&'static str, Image)> {
    let (glare, occluder) = ([120, 40, 30, 30], [30, 60, 40, 40]);
    vec![
        ("clean 0.4 px", scene(s, [0.4, -0.3], 2)),
        ("glare", painted(&scene(s, [0.2, 0.1], 3), glare, 1.0)),
        ("clean 1.3 px", scene(s, [1.3, 0.6], 4)),
        (
            "occluder",
            painted(&scene(s, [-0.5, 0.2], 5), occluder, 0.3),
        ),
        (
            "glare and occluder",
            painted(
                &painted(&scene(s, [0.7, -0.4], 6), glare, 1.0),
                occluder,
                0.3,
            ),
        ),
        ("clean 0.9 px", scene(s, [0.9, -1.1], 7)),
        (
            "occluder again",
            painted(&scene(s, [-0.6, 0.3], 8), occluder, 0.3),
        ),
    ]
}

#[test]
fn a_sequence_through_one_correlator_equals_each_pair_correlated_alone() {
    let opts = CorrelateOptions::default();
    for s in [Scene::Dense, Scene::Dots, Scene::Spots, Scene::Surround] {
        let reference = scene(s, [0.0, 0.0], 1);
        let correlator = Correlator::new(&reference, &opts).unwrap();
        let mut previous: Option<Correlation> = None;
        for (name, img) in &sequence(s) {
            let what = format!("{s:?}, {name}");
            let alone = correlate(&reference, img, &opts, None, None).unwrap();
            let seq = correlator.correlate(img).unwrap();
            assert_same(&seq, &alone, &what);
            // and from the previous frame's field as the starting field
            if let Some(p) = &previous {
                let alone = correlate(&reference, img, &opts, None, Some(&p.field)).unwrap();
                let seq = correlator.correlate_from(img, Some(&p.field)).unwrap();
                assert_same(&seq, &alone, &format!("{what}, from the last"));
            }
            previous = Some(seq);
        }
    }
}

#[test]
fn two_threads_share_one_correlator() {
    let opts = CorrelateOptions::default();
    let reference = scene(Scene::Surround, [0.0, 0.0], 1);
    let correlator = Correlator::new(&reference, &opts).unwrap();
    let sequence = sequence(Scene::Surround);
    let alone: Vec<Correlation> = sequence
        .iter()
        .map(|(_, img)| correlate(&reference, img, &opts, None, None).unwrap())
        .collect();
    let (evens, odds) = rayon::join(
        || {
            (0..sequence.len())
                .step_by(2)
                .map(|k| (k, correlator.correlate(&sequence[k].1).unwrap()))
                .collect::<Vec<_>>()
        },
        || {
            (1..sequence.len())
                .step_by(2)
                .map(|k| (k, correlator.correlate(&sequence[k].1).unwrap()))
                .collect::<Vec<_>>()
        },
    );
    assert_eq!(evens.len() + odds.len(), sequence.len());
    for (k, c) in evens.iter().chain(&odds) {
        assert_same(c, &alone[*k], sequence[*k].0);
    }
}

#[test]
fn a_refused_frame_leaves_the_correlator_working() {
    let opts = CorrelateOptions::default();
    let reference = frame(&blobs(2.0, 31), 0.0, 0.0, 1);
    let correlator = Correlator::new(&reference, &opts).unwrap();
    let good = frame(&blobs(2.0, 31), 0.4, -0.3, 2);
    let first = correlator.correlate(&good).unwrap();
    // a frame of another size
    let small = crop(&good, 0, 0, W - 10, H);
    match correlator.correlate(&small) {
        Err(Error::Mismatch(m)) => assert!(m.contains("190 x 150"), "{m}"),
        other => panic!(
            "a 190 x 150 frame against 200 x 150: {:?}",
            other.map(|_| ())
        ),
    }
    // a frame with a NaN pixel, refused in the middle of its preparation
    let mut data = good.data().to_vec();
    data[W * 70 + 100] = f32::NAN;
    let nan = Image::new(W, H, data).unwrap();
    let e = correlator.correlate(&nan).map(|_| ()).unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
    // the next frame is measured exactly as before
    let again = correlator.correlate(&good).unwrap();
    assert_same(&again, &first, "after the refused frames");
    let alone = correlate(&reference, &good, &opts, None, None).unwrap();
    assert_same(&again, &alone, "against correlate");
    // the options and reference it reports are those it was made with
    assert_eq!(correlator.options().subset, opts.subset);
    assert_eq!(correlator.reference().size(), (W, H));
}
