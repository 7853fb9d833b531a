//! Stress limits of the DIC engine ([`dicurve::correlate`], issue 8): large strain, large
//! rotation, blurred or coarse speckle, low contrast and heavy noise, each on small analytic
//! images rendered from the continuous speckle function (never by resampling an image), plus
//! degenerate inputs (too small, ROI outside, constant frames, step 1).
//!
//! For every case each grid point must be either valid and within the accuracy README's
//! "Limits" section states for that regime, or reported invalid with NaN values; the share of
//! valid interior points must reach the stated fraction. Figures are printed per case
//! (`cargo test --release --test stress -- --nocapture`). A stated limit the engine does not
//! meet is kept as it is and its test marked `#[ignore = "defect: ..."]`.
//!
//! "Interior" points: the reference subset and its true deformed position lie at least 2 px
//! inside the image; only they count in the valid fraction. Errors are taken over every valid
//! point, interior or not.

mod common;

use common::fields::{exact_warp, field_from, ok_point, status_line};
use common::frames::{draw, identity};
use common::truth::{inside, MARGIN};
use dicurve::correlate::{correlate, make_grid, CorrelateOptions, Correlation, Mask, Roi};
use dicurve::field::{Field, Point, Status, Warp};
use dicurve::image::Image;
use dicurve::synth::{add_noise, Blob, Deformation, SpeckleParams, SpecklePattern};
use dicurve::Error;

const W: usize = 400;
const H: usize = 300;
const CENTRE: [f64; 2] = [200.0, 150.0];
/// Sub-pixel shift added to every deformation, so no case sits on integer pixels.
const SHIFT: [f64; 2] = [0.3, -0.2];

// ---------------------------------------------------------------------------------------------
// scenes

/// One synthetic case: speckle, optional analytic blur, deformation, noise, quantisation.
#[derive(Clone)]
struct Scene {
    name: String,
    speckle: SpeckleParams,
    /// σ (px) of a Gaussian blur applied analytically to the optical density: every blob of
    /// σ_k becomes one of √(σ_k² + b²) with its integral kept (amplitude · σ_k²/(σ_k² + b²)).
    blur: f64,
    deformation: Deformation,
    /// Gaussian noise σ (fraction of full scale), independent in both images.
    noise: f64,
    /// Quantise both images to this many bits (after noise).
    bits: Option<u32>,
}

impl Scene {
    fn new(name: impl Into<String>, deformation: Deformation) -> Self {
        Scene {
            name: name.into(),
            speckle: SpeckleParams::default(),
            blur: 0.0,
            deformation,
            noise: 0.0,
            bits: None,
        }
    }

    fn pattern(&self) -> SpecklePattern {
        let reach = self.deformation.max_displacement(W as f64, H as f64);
        let m = reach + 8.0 * self.speckle.sigma.max(self.blur) + 4.0;
        let p = SpecklePattern::random(&self.speckle, [-m, -m, W as f64 + m, H as f64 + m])
            .expect("pattern");
        if self.blur == 0.0 {
            return p;
        }
        let b2 = self.blur * self.blur;
        let blobs = p
            .blobs()
            .iter()
            .map(|k| {
                let s2 = k.sigma * k.sigma + b2;
                Blob {
                    sigma: s2.sqrt(),
                    amplitude: k.amplitude * k.sigma * k.sigma / s2,
                    ..*k
                }
            })
            .collect();
        SpecklePattern::from_blobs(blobs, self.speckle.low, self.speckle.high).expect("blurred")
    }

    /// (reference, deformed).
    fn render(&self) -> (Image, Image) {
        let p = self.pattern();
        let mut r = draw(&p, &identity(), W, H);
        let mut d = draw(&p, &self.deformation, W, H);
        add_noise(&mut r, self.noise, 11).unwrap();
        add_noise(&mut d, self.noise, 12).unwrap();
        if let Some(bits) = self.bits {
            let max = f64::from((1u32 << bits) - 1);
            for img in [&mut r, &mut d] {
                for v in img.data_mut() {
                    *v = ((f64::from(*v) * max).round().clamp(0.0, max) / max) as f32;
                }
            }
        }
        (r, d)
    }
}

/// The speckle with intensities in [0.5 − c/2, 0.5 + c/2] (contrast c of full scale).
fn contrast(c: f64, seed: u64) -> SpeckleParams {
    SpeckleParams {
        low: 0.5 - 0.5 * c,
        high: 0.5 + 0.5 * c,
        seed,
        ..Default::default()
    }
}

fn seeded(seed: u64) -> SpeckleParams {
    SpeckleParams {
        seed,
        ..Default::default()
    }
}

// ---------------------------------------------------------------------------------------------
// evaluation

/// Figures of one correlation against the truth.
struct Eval {
    name: String,
    interior: usize,
    interior_valid: usize,
    valid: usize,
    rms: f64,
    max_err: f64,
    /// Valid points off by more than 0.5 px: (x, y, error, zncc, ok 8-neighbours).
    wrong: Vec<(usize, usize, f64, f64, usize)>,
    /// Valid points without a valid 8-neighbour (printed: what a neighbour check would drop).
    isolated: usize,
    statuses: String,
}

impl Eval {
    fn valid_fraction(&self) -> f64 {
        self.interior_valid as f64 / self.interior.max(1) as f64
    }
    fn print(&self) {
        println!(
            "{:<44} interior {:>5}  valid {:>6.2} %  (all valid {:>5}, isolated {})  rms {:.5}  max {:.4} px  [{}]",
            self.name,
            self.interior,
            100.0 * self.valid_fraction(),
            self.valid,
            self.isolated,
            self.rms,
            self.max_err,
            self.statuses
        );
        for w in &self.wrong {
            println!(
                "    wrong valid point at ({}, {}): off by {:.2} px, zncc {:.4}, {} ok 8-neighbours",
                w.0, w.1, w.2, w.3, w.4
            );
        }
    }
}

/// Every point is either ok with finite values or not ok with NaN values.
#[track_caller]
fn assert_statuses_sound(what: &str, f: &Field) {
    assert_eq!(f.points.len(), f.grid.len(), "{what}: field size");
    for (k, p) in f.points.iter().enumerate() {
        let w = &p.warp;
        if p.is_ok() {
            assert!(
                w.is_finite() && p.zncc.is_finite(),
                "{what}: ok point {k} has a non-finite value: {p:?}"
            );
        } else {
            assert!(
                w.u.is_nan() && w.v.is_nan(),
                "{what}: invalid point {k} ({}) carries numbers: {p:?}",
                p.status.name()
            );
        }
    }
}

fn evaluate(name: &str, c: &Correlation, d: &Deformation, opts: &CorrelateOptions) -> Eval {
    let f = &c.field;
    assert_statuses_sound(name, f);
    let g = f.grid;
    let hs = (opts.subset / 2) as f64;
    let (mut interior, mut interior_valid, mut valid) = (0, 0, 0);
    let (mut sq, mut max_err) = (0.0f64, 0.0f64);
    let mut wrong = Vec::new();
    let mut isolated = 0;
    for (k, p) in f.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        let int = inside(d, x as f64, y as f64, hs, MARGIN, W, H);
        interior += usize::from(int);
        if !p.is_ok() {
            continue;
        }
        valid += 1;
        interior_valid += usize::from(int);
        let [u, v] = d.displacement(x as f64, y as f64);
        let (du, dv) = (p.warp.u - u, p.warp.v - v);
        sq += du * du + dv * dv;
        let e = du.abs().max(dv.abs());
        max_err = max_err.max(e);
        let (i, j) = ((k % g.nx) as i64, (k / g.nx) as i64);
        let mut ok_nb = 0;
        for dj in -1..=1i64 {
            for di in -1..=1i64 {
                let (a, b) = (i + di, j + dj);
                if (di, dj) != (0, 0)
                    && a >= 0
                    && b >= 0
                    && a < g.nx as i64
                    && b < g.ny as i64
                    && f.points[b as usize * g.nx + a as usize].is_ok()
                {
                    ok_nb += 1;
                }
            }
        }
        isolated += usize::from(ok_nb == 0);
        if e > 0.5 {
            wrong.push((x, y, e, p.zncc, ok_nb));
        }
    }
    Eval {
        name: name.to_string(),
        interior,
        interior_valid,
        valid,
        rms: (sq / valid.max(1) as f64).sqrt(),
        max_err,
        wrong,
        isolated,
        statuses: status_line(f),
    }
}

fn run(scene: &Scene, opts: &CorrelateOptions) -> Eval {
    let (r, d) = scene.render();
    let c = correlate(&r, &d, opts, None, None).expect("correlate");
    let e = evaluate(&scene.name, &c, &scene.deformation, opts);
    e.print();
    e
}

/// A documented limit: at least `min_valid` of the interior points valid, no valid point off
/// by more than `max_err` px in u or v, RMS of the error vector over valid points <= `max_rms`.
#[derive(Clone, Copy)]
struct Limit {
    min_valid: f64,
    max_err: f64,
    max_rms: f64,
}

impl Limit {
    /// The limit (min_valid, max_err px, max_rms px).
    const fn new(min_valid: f64, max_err: f64, max_rms: f64) -> Limit {
        Limit {
            min_valid,
            max_err,
            max_rms,
        }
    }
}

/// Runs every case, prints all figures, then asserts every limit.
#[track_caller]
fn check_all(cases: &[(Scene, Limit)], opts: &CorrelateOptions) {
    let evals: Vec<Eval> = cases.iter().map(|(s, _)| run(s, opts)).collect();
    for (e, (_, l)) in evals.iter().zip(cases) {
        assert!(
            e.interior > 500,
            "{}: only {} interior points",
            e.name,
            e.interior
        );
        assert!(
            e.valid_fraction() >= l.min_valid,
            "{}: {:.2} % of interior points valid, limit {:.0} %",
            e.name,
            100.0 * e.valid_fraction(),
            100.0 * l.min_valid
        );
        assert!(
            e.max_err <= l.max_err,
            "{}: a valid point is off by {:.4} px (limit {} px); wrong points {:?}",
            e.name,
            e.max_err,
            l.max_err,
            e.wrong
        );
        assert!(
            e.rms <= l.max_rms,
            "{}: RMS error {:.5} px > {} px",
            e.name,
            e.rms,
            l.max_rms
        );
    }
}

fn defaults() -> CorrelateOptions {
    CorrelateOptions::default()
}

// ---------------------------------------------------------------------------------------------
// strain

fn strain(sx: f64, sy: f64) -> Deformation {
    Deformation::uniform_strain(sx, sy, SHIFT, CENTRE)
}

fn shear(g: f64) -> Deformation {
    Deformation::affine(SHIFT, [[0.0, g], [g, 0.0]], CENTRE)
}

/// Default settings (pre-filter σ 0.7 px on both frames).
#[test]
fn large_strain_up_to_20_percent() {
    let moderate = Limit::new(0.99, 0.04, 0.01);
    let large = Limit::new(0.99, 0.1, 0.025);
    let cases = [
        (Scene::new("strain u_x 5 %", strain(0.05, 0.0)), moderate),
        (Scene::new("strain u_x 10 %", strain(0.1, 0.0)), moderate),
        (
            Scene::new("strain biaxial 10 %", strain(0.1, 0.1)),
            moderate,
        ),
        (Scene::new("strain u_x 20 %", strain(0.2, 0.0)), large),
        (Scene::new("strain biaxial 20 %", strain(0.2, 0.2)), large),
        (
            Scene::new("strain biaxial -20 %", strain(-0.2, -0.2)),
            large,
        ),
        (Scene::new("shear u_y = v_x = 10 %", shear(0.1)), moderate),
    ];
    check_all(&cases, &defaults());
}

/// The same frames without the pre-filter: the same blur of both frames is not the same blur
/// in reference coordinates once the deformed frame is stretched, and that mismatch is most of
/// the error above.
#[test]
fn large_strain_without_prefilter() {
    let limit = Limit::new(0.99, 0.02, 0.005);
    let cases = [
        (
            Scene::new("no pre-filter: strain u_x 20 %", strain(0.2, 0.0)),
            limit,
        ),
        (
            Scene::new("no pre-filter: strain biaxial 20 %", strain(0.2, 0.2)),
            limit,
        ),
        (
            Scene::new("no pre-filter: strain biaxial -20 %", strain(-0.2, -0.2)),
            limit,
        ),
        (Scene::new("no pre-filter: shear 10 %", shear(0.1)), limit),
    ];
    let opts = CorrelateOptions {
        prefilter_sigma: Some(0.0),
        ..defaults()
    };
    check_all(&cases, &opts);
}

// ---------------------------------------------------------------------------------------------
// rotation

fn rotation(deg: f64, seed: u64) -> Scene {
    let mut s = Scene::new(
        format!("rotation {deg} deg, pattern {seed}"),
        Deformation::rotation(deg, SHIFT, CENTRE),
    );
    s.speckle = seeded(seed);
    s
}

/// The rotations by each of `angles` (degrees) on patterns 1 and 2, all held to `limit`.
fn rotations(angles: &[f64], limit: Limit) -> Vec<(Scene, Limit)> {
    angles
        .iter()
        .flat_map(|&a| (1..=2).map(move |seed| (rotation(a, seed), limit)))
        .collect()
}

const ROTATION: Limit = Limit::new(0.99, 0.005, 0.001);

#[test]
fn rotation_up_to_12_degrees() {
    check_all(&rotations(&[5.0, 10.0, 12.0, -12.0], ROTATION), &defaults());
}

/// Beyond about 12 degrees the local FFT seeds (pure translation) start to fail; a tile whose
/// seeds all fail is seeded from the pair's global motion (`correlate::global_motion`), so
/// these rotations are held to the same limit as the small ones (`tests/global_seeds.rs`
/// covers the full circle, scale and large shifts).
#[test]
fn rotation_15_to_30_degrees() {
    check_all(&rotations(&[15.0, 20.0, 25.0, 30.0], ROTATION), &defaults());
}

/// With a starting field (as a sequence supplies from the previous frame) IC-GN itself
/// handles 30 degrees: the limit above is the seeding's.
#[test]
fn rotation_30_degrees_with_initial_field() {
    let opts = defaults();
    let s = rotation(30.0, 1);
    let (r, d) = s.render();
    let grid = make_grid(W, H, &opts).unwrap();
    // the truth rounded to whole pixels, gradient included (what a previous frame gives)
    let initial = field_from(grid, |x, y| {
        let w = exact_warp(&s.deformation, x, y);
        ok_point(Warp {
            u: w.u.round(),
            v: w.v.round(),
            ..w
        })
    });
    let c = correlate(&r, &d, &opts, None, Some(&initial)).unwrap();
    let e = evaluate("rotation 30 deg, initial field", &c, &s.deformation, &opts);
    e.print();
    assert!(e.valid_fraction() >= ROTATION.min_valid);
    assert!(e.max_err <= ROTATION.max_err, "max error {}", e.max_err);
    assert!(e.rms <= ROTATION.max_rms);
}

// ---------------------------------------------------------------------------------------------
// blur and speckle size

#[test]
fn blurred_and_coarse_speckle() {
    let t = Deformation::translation(0.37, -0.21);
    let sharp = Limit::new(0.99, 0.005, 0.001);
    let coarse = Limit::new(0.70, 0.05, 0.002);
    let blur = |b: f64| {
        let mut s = Scene::new(
            format!("blur {b} px (blob sigma 2 -> {:.1})", (4.0 + b * b).sqrt()),
            t.clone(),
        );
        s.blur = b;
        s
    };
    let blob = |sigma: f64| {
        let mut s = Scene::new(format!("blob sigma {sigma} px"), t.clone());
        s.speckle.sigma = sigma;
        s
    };
    let cases = [
        (blur(1.0), sharp),
        (blur(2.0), sharp),
        (blur(3.0), sharp),
        (blur(4.0), coarse),
        (blob(4.0), coarse),
        (blob(5.0), coarse),
    ];
    check_all(&cases, &defaults());
}

// ---------------------------------------------------------------------------------------------
// contrast and bit depth

/// The default texture threshold follows the frames' noise: noise-free low-contrast speckle down
/// to 2 % is measured (it was `no-texture` as a whole under the fixed 1e-4 full scale²/px² of
/// earlier versions, which an explicit `min_texture` still gives), while the same speckle under
/// 1 % noise, whose 15 px subsets would be measured to no better than 0.1 px, is `no-texture`
/// at that size (`max_subset = subset`). With subset growth (the default) the 10 % contrast
/// speckle under 1 % noise is measured instead, from larger subsets, each point within its
/// predicted σ (at most `max_sigma`): no point off by more than 0.5 px.
#[test]
fn low_contrast_with_default_threshold_follows_the_noise() {
    let t = Deformation::translation(0.37, -0.21);
    let mut s = Scene::new("contrast 20 %, 14-bit", t.clone());
    s.speckle = contrast(0.2, 1);
    s.bits = Some(14);
    check_all(&[(s, Limit::new(0.95, 0.005, 0.001))], &defaults());
    for share in [0.1, 0.05, 0.02] {
        let mut s = Scene::new(format!("contrast {} %, 14-bit", 100.0 * share), t.clone());
        s.speckle = contrast(share, 1);
        s.bits = Some(14);
        check_all(&[(s.clone(), Limit::new(0.99, 0.01, 0.002))], &defaults());
        let fixed = CorrelateOptions {
            min_texture: Some(1e-4),
            ..defaults()
        };
        s.noise = 0.01;
        s.name = format!("{}, noise 1 %", s.name);
        let fixed_size = |o: CorrelateOptions| CorrelateOptions {
            max_subset: Some(o.subset),
            ..o
        };
        let (r, d) = s.render();
        for opts in [fixed_size(fixed), fixed_size(defaults())] {
            let c = correlate(&r, &d, &opts, None, None).unwrap();
            evaluate(&s.name, &c, &s.deformation, &opts).print();
            // (a lone subset above the threshold may be measured, or stay unreached)
            assert!(
                c.field.valid_count() * 100 <= c.field.points.len(),
                "{} (min texture {:?}): [{}]",
                s.name,
                opts.min_texture,
                status_line(&c.field)
            );
        }
        // grown subsets: measured where larger subsets reach 0.1 px (84.6 % of the interior
        // points at 10 % contrast, measured; the rest stay no-texture at 81 px)
        let c = correlate(&r, &d, &defaults(), None, None).unwrap();
        let e = evaluate(&s.name, &c, &s.deformation, &defaults());
        e.print();
        let ok: Vec<(usize, &Point)> = c
            .field
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.is_ok())
            .collect();
        let small = ok.iter().filter(|(_, p)| p.subset_px <= 15).count();
        assert!(
            small * 100 <= ok.len(),
            "{}: {small} ungrown ok points",
            s.name
        );
        assert!(e.wrong.is_empty(), "{}: {:?}", s.name, e.wrong);
        if share >= 0.1 {
            assert!(
                e.interior_valid * 5 >= e.interior * 4,
                "{}: [{}]",
                s.name,
                e.statuses
            );
        }
        let beyond = ok
            .iter()
            .filter(|(k, p)| {
                let (x, y) = c.field.grid.position_of(*k);
                let [u, v] = s.deformation.displacement(x as f64, y as f64);
                ((p.warp.u - u) / p.sigma_u)
                    .abs()
                    .max(((p.warp.v - v) / p.sigma_v).abs())
                    > 6.0
            })
            .count();
        assert!(
            beyond * 1000 <= ok.len(),
            "{}: {beyond} points beyond 6 σ",
            s.name
        );
        for (_, p) in &ok {
            assert!(p.sigma_u.max(p.sigma_v) <= 0.1, "{}: {p:?}", s.name);
        }
    }
}

/// The texture threshold scaled with contrast² (`min_texture = 1e-4 · (c / 0.8)²`, the default
/// speckle spanning 0.8 of full scale): low-contrast speckle is measured.
#[test]
fn low_contrast_down_to_2_percent_with_scaled_threshold() {
    let t = Deformation::translation(0.37, -0.21);
    let case = |c: f64, bits: u32, noise: f64, l: Limit| {
        let mut s = Scene::new(
            format!(
                "contrast {} %, {bits}-bit, noise {} %",
                100.0 * c,
                100.0 * noise
            ),
            t.clone(),
        );
        s.speckle = contrast(c, 1);
        s.bits = Some(bits);
        s.noise = noise;
        let opts = CorrelateOptions {
            min_texture: Some(1e-4 * (c / 0.8f64).powi(2)),
            max_sigma: if bits == 8 { 0.5 } else { 0.1 },
            ..defaults()
        };
        (s, l, opts)
    };
    let clean = Limit::new(0.99, 0.01, 0.002);
    // noise at 1 % of the contrast: the same relative noise as 1 % at full contrast (below)
    let noisy = Limit::new(0.99, 0.1, 0.025);
    // 8 bits: the 2 % contrast spans 5 codes; quantisation acts as noise (predicted σ above the
    // default 0.1 px limit: the case raises it, below)
    let coarse = Limit::new(0.98, 0.5, 0.12);
    let cases = [
        case(0.1, 14, 0.0, clean),
        case(0.05, 14, 0.0, clean),
        case(0.02, 14, 0.0, clean),
        case(
            0.02,
            12,
            0.0,
            Limit {
                max_err: 0.05,
                max_rms: 0.01,
                ..clean
            },
        ),
        case(0.02, 14, 0.0002, noisy),
        case(0.02, 8, 0.0, coarse),
    ];
    for (s, l, opts) in cases {
        check_all(&[(s, l)], &opts);
    }
}

// ---------------------------------------------------------------------------------------------
// noise

/// Noise σ of full scale in both images: RMS <= 2.5·σ px, no valid point off by more than
/// 10·σ px (0.5 px at 5 %). At 5 % the predicted σ of some subsets exceeds the default 0.1 px
/// limit (they are `no-texture`, 12 % here); with the limit raised to 0.5 px they are measured.
#[test]
fn noise_up_to_5_percent() {
    let t = Deformation::translation(0.37, -0.21);
    let cases: Vec<(Scene, Limit)> = [(0.01, 0.99), (0.02, 0.98)]
        .iter()
        .map(|&(n, min_valid)| {
            let mut s = Scene::new(format!("noise {} %", 100.0 * n), t.clone());
            s.noise = n;
            (
                s,
                Limit {
                    min_valid,
                    max_err: 10.0 * n,
                    max_rms: 2.5 * n,
                },
            )
        })
        .collect();
    check_all(&cases, &defaults());
    let mut s = Scene::new("noise 5 %, max σ 0.5 px", t.clone());
    s.noise = 0.05;
    let permissive = CorrelateOptions {
        max_sigma: 0.5,
        ..defaults()
    };
    check_all(&[(s.clone(), Limit::new(0.90, 0.5, 0.125))], &permissive);
    let (r, d) = s.render();
    let c = correlate(&r, &d, &defaults(), None, None).unwrap();
    evaluate("noise 5 %, default max σ", &c, &s.deformation, &defaults()).print();
    assert!(c
        .field
        .points
        .iter()
        .all(|p| !p.is_ok() || p.sigma_u.max(p.sigma_v) <= 0.1));
}

// ---------------------------------------------------------------------------------------------
// degenerate inputs

fn speckle_pair(w: usize, h: usize) -> (Image, Image) {
    let p = SpecklePattern::random(
        &SpeckleParams::default(),
        [-30.0, -30.0, w as f64 + 30.0, h as f64 + 30.0],
    )
    .unwrap();
    let t = Deformation::translation(0.37, -0.21);
    (draw(&p, &identity(), w, h), draw(&p, &t, w, h))
}

#[track_caller]
fn expect_error(what: &str, r: Result<Correlation, Error>, words: &[&str]) {
    match r {
        Ok(c) => panic!(
            "{what}: expected an error, got a field [{}]",
            status_line(&c.field)
        ),
        Err(e) => {
            let msg = e.to_string();
            println!("{what}: {msg}");
            for w in words {
                assert!(msg.contains(w), "{what}: message {msg:?} lacks {w:?}");
            }
        }
    }
}

#[test]
fn image_smaller_than_a_subset_is_an_error() {
    let opts = defaults();
    for (w, h) in [(10, 10), (18, 300), (300, 18)] {
        let (r, d) = speckle_pair(w, h);
        expect_error(
            &format!("{w} x {h} image"),
            correlate(&r, &d, &opts, None, None),
            &["15 x 15 subset", &format!("{w} x {h} image")],
        );
    }
    // the smallest image that holds one subset (subset + 2 · 2 px border) gives one point
    let (r, d) = speckle_pair(19, 19);
    let c = correlate(&r, &d, &opts, None, None).unwrap();
    assert_eq!(c.field.grid.len(), 1);
    assert_statuses_sound("19 x 19", &c.field);
    println!("19 x 19 image: [{}]", status_line(&c.field));
    // the largest subset on the smallest image that fits it
    let big = CorrelateOptions {
        subset: 61,
        ..defaults()
    };
    let (r, d) = speckle_pair(65, 65);
    let c = correlate(&r, &d, &big, None, None).unwrap();
    assert_eq!(c.field.grid.len(), 1);
    assert_statuses_sound("65 x 65, subset 61", &c.field);
    let (r, d) = speckle_pair(64, 64);
    expect_error(
        "64 x 64, subset 61",
        correlate(&r, &d, &big, None, None),
        &["61 x 61 subset", "64 x 64 image"],
    );
}

#[test]
fn roi_outside_or_partly_outside_is_an_error() {
    let (r, d) = speckle_pair(200, 150);
    let with = |roi: Roi| CorrelateOptions {
        roi: Some(roi),
        ..defaults()
    };
    let roi = |x0, y0, x1, y1| Roi { x0, y0, x1, y1 };
    for (what, rect) in [
        ("ROI outside", roi(300, 200, 400, 300)),
        ("ROI partly outside (x)", roi(100, 20, 260, 120)),
        ("ROI partly outside (y)", roi(20, 100, 120, 151)),
        ("empty ROI", roi(50, 50, 50, 80)),
        ("inverted ROI", roi(120, 50, 60, 80)),
    ] {
        expect_error(
            what,
            correlate(&r, &d, &with(rect), None, None),
            &["ROI", "200 x 150 image"],
        );
    }
    // inside the image but too close to its edge for any subset centre
    expect_error(
        "ROI in the border strip",
        correlate(&r, &d, &with(roi(0, 0, 5, 150)), None, None),
        &["subset", "ROI"],
    );
    // a ROI exactly the image is the same as none
    let a = correlate(&r, &d, &with(roi(0, 0, 200, 150)), None, None).unwrap();
    let b = correlate(&r, &d, &defaults(), None, None).unwrap();
    assert_eq!(a.field, b.field);
}

#[test]
fn constant_images_give_a_full_field_of_statuses() {
    let (w, h) = (120, 90);
    let (speckle, _) = speckle_pair(w, h);
    let opts = defaults();
    let flat = |v: f32| Image::filled(w, h, v).unwrap();
    let cases = [
        ("all zero", flat(0.0), flat(0.0), Status::Plain),
        ("all mid-grey", flat(0.5), flat(0.5), Status::Plain),
        ("all saturated", flat(1.0), flat(1.0), Status::Saturated),
        ("grey reference", flat(0.5), speckle.clone(), Status::Plain),
        (
            "saturated reference",
            flat(1.0),
            speckle.clone(),
            Status::Saturated,
        ),
    ];
    for (what, r, d, expected) in cases {
        let c = correlate(&r, &d, &opts, None, None).unwrap();
        println!("{what}: [{}]", status_line(&c.field));
        assert_statuses_sound(what, &c.field);
        assert!(c.field.grid.len() > 100);
        assert!(
            c.field.points.iter().all(|p| p.status == expected),
            "{what}: [{}], expected all {}",
            status_line(&c.field),
            expected.name()
        );
    }
    // a textured reference against a plain or saturated deformed frame: nothing matches
    for (what, d) in [
        ("grey deformed", flat(0.5)),
        ("zero deformed", flat(0.0)),
        ("saturated deformed", flat(1.0)),
    ] {
        let c = correlate(&speckle, &d, &opts, None, None).unwrap();
        println!("{what}: [{}]", status_line(&c.field));
        assert_statuses_sound(what, &c.field);
        assert_eq!(
            c.field.valid_count(),
            0,
            "{what}: [{}]",
            status_line(&c.field)
        );
    }
}

#[test]
fn step_1_on_a_small_image_measures_every_pixel() {
    let (w, h) = (80, 60);
    let (r, d) = speckle_pair(w, h);
    let opts = CorrelateOptions {
        step: 1,
        ..defaults()
    };
    let c = correlate(&r, &d, &opts, None, None).unwrap();
    // centres 9..=w-10 in x and 9..=h-10 in y (half subset 7 + 2 px border)
    assert_eq!((c.field.grid.nx, c.field.grid.ny), (w - 18, h - 18));
    let truth = Deformation::translation(0.37, -0.21);
    let e = evaluate("step 1, 80 x 60", &c, &truth, &opts);
    e.print();
    assert!(e.valid_fraction() >= 0.99);
    assert!(e.max_err <= 0.005, "max error {}", e.max_err);
}

#[test]
fn mismatched_inputs_are_errors() {
    let (r, _) = speckle_pair(120, 90);
    let (d, _) = speckle_pair(121, 90);
    expect_error(
        "sizes",
        correlate(&r, &d, &defaults(), None, None),
        &["120 x 90", "121 x 90"],
    );
    let mask = Mask {
        width: 10,
        height: 10,
        inside: vec![true; 100],
    };
    expect_error(
        "mask size",
        correlate(&r, &r, &defaults(), Some(&mask), None),
        &["mask", "10 x 10"],
    );
}

/// A non-finite pixel (possible only through `Image::new`, not from decoded files) is an error
/// of `correlate` naming the frame and the count, never a field (it would spread through the
/// recursive spline pre-filter to every point).
#[test]
fn non_finite_pixels_are_an_error() {
    for (what, in_ref, v) in [
        ("NaN in reference", true, f32::NAN),
        ("NaN in deformed", false, f32::NAN),
        ("infinity in deformed", false, f32::INFINITY),
    ] {
        let (mut r, mut d) = speckle_pair(120, 90);
        let img = if in_ref { &mut r } else { &mut d };
        img.data_mut()[45 * 120 + 60] = v;
        let e = correlate(&r, &d, &defaults(), None, None)
            .unwrap_err()
            .to_string();
        println!("{what}: {e}");
        let frame = if in_ref { "reference" } else { "deformed" };
        assert!(
            e.contains(frame) && e.contains("1 non-finite pixel"),
            "{what}: {e}"
        );
    }
}
