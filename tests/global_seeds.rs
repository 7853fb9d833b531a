//! Seeds for any motion a camera can film: rigid rotation over the full circle, scale 0.7–1.4,
//! translation up to a quarter of the smaller frame side, and their combinations, on dense
//! speckle and on sparse dots, noise-free and at 1 % noise (14-bit frames rendered from the
//! continuous speckle function). The local FFT seeds reach none of these; the pair's global
//! motion (`correlate::global_motion`) seeds the tiles whose local seeds failed.
//!
//! Counted: the points whose largest subset stays in view in both frames (`coverage::evaluate`'s
//! interior), of which ≥ 99 % must be ok, and every ok point (interior or border band), none of
//! which may be off by more than 0.5 px. Unrelated frames (another seed, another pattern, a
//! blank frame) must give no ok point at all.

mod common;

use common::coverage::{dense, dots, evaluate, quantise14, Outcome, Pattern};
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::image::Image;
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

const W: usize = 320;
const H: usize = 256;

/// Rotation `deg` about the frame centre with scale `s`, then a translation `t` (px).
fn similarity(deg: f64, s: f64, t: [f64; 2]) -> Deformation {
    let (sn, c) = deg.to_radians().sin_cos();
    let centre = [0.5 * (W as f64 - 1.0), 0.5 * (H as f64 - 1.0)];
    Deformation::affine(t, [[s * c - 1.0, -s * sn], [s * sn, s * c - 1.0]], centre)
}

fn run(pattern: &Pattern, d: &Deformation, noise: f64, seed: u64) -> Outcome {
    let mut case = SpeckleCase::new(W, H, d.clone());
    case.supersample = 2;
    case.speckle = SpeckleParams {
        seed,
        ..pattern.speckle.clone()
    };
    case.noise = noise;
    let (mut r, mut def) = case.render().expect("render");
    quantise14(&mut r);
    quantise14(&mut def);
    let opts = CorrelateOptions::default();
    let c = correlate(&r, &def, &opts, None, None).expect("correlate");
    evaluate(c, d, W, H, &opts)
}

/// The statuses of the points in view that are not ok.
fn failed(o: &Outcome) -> String {
    o.failed
        .iter()
        .filter(|f| f.1 > 0)
        .map(|(s, n)| format!(", {} {n}", s.name()))
        .collect()
}

fn patterns() -> Vec<Pattern> {
    vec![dense(), dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5)]
}

/// Runs the cases, prints a line each and returns the failures.
fn check(cases: &[(String, Deformation)]) -> Vec<String> {
    let mut bad = Vec::new();
    for (pi, p) in patterns().iter().enumerate() {
        for noise in [0.0, 0.01] {
            for (ci, (name, d)) in cases.iter().enumerate() {
                let o = run(p, d, noise, 100 + 10 * pi as u64 + ci as u64);
                let share = o.ok as f64 / o.interior.max(1) as f64;
                let global = o.correlation.global_motion.is_some();
                let line = format!(
                    "{:<18} noise {:.0} % {:<26} in view {:>4}, ok {:>6.2} %, border ok {}/{}, \
                     over 0.5 px {}, max err {:.3} px, rms {:.4} px, global {} ({:.0} ms){}",
                    p.name,
                    100.0 * noise,
                    name,
                    o.interior,
                    100.0 * share,
                    o.border_ok,
                    o.border,
                    o.over_half,
                    o.max_err,
                    o.rms,
                    global,
                    1e3 * o.correlation.timings.global_s,
                    failed(&o)
                );
                println!("{line}");
                if o.interior == 0 || share < 0.99 || o.over_half > 0 {
                    bad.push(line);
                }
            }
        }
    }
    bad
}

#[test]
fn every_rotation_is_seeded() {
    let cases: Vec<(String, Deformation)> = (-12..=12)
        .map(|k| {
            let deg = 15.0 * k as f64;
            (
                format!("rotation {deg}°"),
                similarity(deg, 1.0, [3.3, -2.1]),
            )
        })
        .collect();
    let bad = check(&cases);
    assert!(bad.is_empty(), "missed:\n{}", bad.join("\n"));
}

#[test]
fn scale_translation_and_combinations_are_seeded() {
    let q = (W.min(H) / 4) as f64;
    let mut cases: Vec<(String, Deformation)> = Vec::new();
    for s in [0.7, 0.85, 1.2, 1.4] {
        cases.push((format!("scale {s}"), similarity(0.0, s, [0.4, 0.3])));
    }
    for t in [[q, 0.0], [0.0, -q], [-q, q], [40.0, -40.0]] {
        cases.push((
            format!("shift ({}, {})", t[0], t[1]),
            similarity(0.0, 1.0, t),
        ));
    }
    for (deg, s, t) in [
        (30.0, 0.8, [20.0, -10.0]),
        (-60.0, 1.3, [-15.0, 25.0]),
        (135.0, 0.9, [q, 0.0]),
        (-165.0, 1.15, [0.0, q]),
        (90.0, 0.7, [10.0, 10.0]),
        (45.0, 1.4, [-10.0, -5.0]),
    ] {
        cases.push((
            format!("{deg}° x{s} ({}, {})", t[0], t[1]),
            similarity(deg, s, t),
        ));
    }
    let bad = check(&cases);
    assert!(bad.is_empty(), "missed:\n{}", bad.join("\n"));
}

/// Pairs of frames that do not show the same pattern: no point may be ok.
#[test]
fn unrelated_frames_give_no_point() {
    let (w, h) = (192, 160);
    let render = |params: SpeckleParams, noise: f64| {
        let mut case = SpeckleCase::new(w, h, Deformation::translation(0.0, 0.0));
        case.supersample = 1;
        case.speckle = params;
        case.noise = noise;
        let (mut r, _) = case.render().expect("render");
        quantise14(&mut r);
        r
    };
    let kinds: Vec<SpeckleParams> = patterns()
        .into_iter()
        .map(|p| p.speckle)
        .chain([SpeckleParams {
            sigma: 4.0,
            ..Default::default()
        }])
        .collect();
    let blank = Image::filled(w, h, 0.4).unwrap();
    let opts = CorrelateOptions::default();
    let (mut pairs, mut ok, mut global) = (0, 0, 0);
    for i in 0..500u64 {
        let a = SpeckleParams {
            seed: 1000 + i,
            ..kinds[(i % 3) as usize].clone()
        };
        let r = render(a, 0.005);
        let d = if i % 25 == 24 {
            blank.clone()
        } else {
            let b = SpeckleParams {
                seed: 5000 + i,
                ..kinds[((i / 3) % 3) as usize].clone()
            };
            render(b, 0.005)
        };
        let c = correlate(&r, &d, &opts, None, None).expect("correlate");
        pairs += 1;
        ok += c.field.valid_count();
        global += usize::from(c.global_motion.is_some());
    }
    println!("{pairs} unrelated pairs: {ok} points ok, {global} seeded from a global motion");
    assert_eq!(ok, 0);
}

/// A 60 % uniaxial stretch is no similarity: on a 480 x 320 dense pair the probe seed (at the
/// centre, where the displacement is small) failed, the pair's similarity estimate came out
/// wrong (scale 1.26, and every tile seeded from it lost every point: session 19, before the
/// fallback). Tiles the global motion loses are seeded again locally: most points in view are
/// measured, each within 0.5 px of the truth.
#[test]
fn a_stretch_the_global_motion_cannot_seed_falls_back_to_local_seeds() {
    let (w, h) = (480, 320);
    let centre = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let d = Deformation::uniform_strain(0.0, 0.6, [0.3, -0.2], centre);
    let mut case = SpeckleCase::new(w, h, d.clone());
    case.supersample = 2;
    case.speckle = SpeckleParams {
        seed: 21,
        ..dense().speckle
    };
    case.noise = 0.005;
    let (mut r, mut def) = case.render().expect("render");
    quantise14(&mut r);
    quantise14(&mut def);
    let opts = CorrelateOptions::default();
    let c = correlate(&r, &def, &opts, None, None).expect("correlate");
    let o = evaluate(c, &d, w, h, &opts);
    println!("{} of {} interior ok; {}", o.ok, o.interior, failed(&o));
    assert!(
        o.ok * 2 > o.interior,
        "{} of {}: {}",
        o.ok,
        o.interior,
        failed(&o)
    );
    assert!(o.max_err <= 0.5, "largest error {} px", o.max_err);
}
