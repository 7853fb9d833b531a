//! Acceptance tests of the subset-DIC engine ([`dicurve::correlate`]) against analytic ground
//! truth: synthetic speckle (blobs, 4 x 4 supersampling) under known deformations.
//!
//! Every test prints its measured figures (`cargo test --release --test correlate --
//! --nocapture`) and asserts the bound. A bound the engine does not meet yet is kept as
//! it is and the test is marked `#[ignore = "target not met: measured ..."]`.
//!
//! "Interior" points: the reference subset and its deformed position (true deformation, subset
//! corners) lie inside the image with at least `common::truth::MARGIN` (2) px to spare, away from
//! patches.

mod common;

use common::cli::dicurve;
use common::fields::{first_difference, status_line};
use common::frames::{blobs, draw, frame_pair, identity, pattern};
use common::scratch::scratch;
use common::threads::in_pool;
use common::truth::{evaluate, inside, noise_ratio_std, Eval, MARGIN};
use dicurve::correlate::{correlate, make_grid, CorrelateOptions, Correlation, Mask, Roi};
use dicurve::field::Status;
use dicurve::image::{encode, quantise, Image, OutputFormat};
use dicurve::synth::{add_noise, Deformation};
use dicurve::Error;
use std::path::Path;

// ---------------------------------------------------------------------------------------------
// helpers

/// Reference and deformed image of one case, noise-free (speckle seed 1).
fn pair(w: usize, h: usize, sigma: f64, d: &Deformation) -> (Image, Image) {
    frame_pair(w, h, &blobs(sigma, 1), d)
}

fn run(r: &Image, d: &Image, opts: &CorrelateOptions) -> Correlation {
    correlate(r, d, opts, None, None).unwrap()
}

fn half(opts: &CorrelateOptions) -> f64 {
    (opts.subset / 2) as f64
}

/// The bounds every case shares: >= 99 % of interior points valid, no valid point off by more
/// than 0.5 px.
#[track_caller]
fn assert_common(what: &str, e: &Eval) {
    assert!(e.interior > 0, "{what}: no interior points");
    assert!(
        e.valid_fraction() >= 0.99,
        "{what}: only {:.2} % of {} interior points valid",
        100.0 * e.valid_fraction(),
        e.interior
    );
    assert!(
        e.max_err <= 0.5,
        "{what}: a valid point is off by {:.3} px",
        e.max_err
    );
}

// ---------------------------------------------------------------------------------------------
// sub-pixel translation, noise-free

/// Bias and scatter over shifts 0, 0.1, ..., 1.0 px in x, in y and diagonally, for blob size
/// `sigma` on a 320 x 240 image. Returns (largest |mean error|, largest per-shift std).
fn translation_sweep(sigma: f64) -> (f64, f64) {
    let (w, h) = (320, 240);
    let p = pattern(w, h, &blobs(sigma, 7), 1.0);
    let r = draw(&p, &identity(), w, h);
    let opts = CorrelateOptions::default();
    let (mut worst_bias, mut worst_std) = (0.0f64, 0.0f64);
    println!("sigma {sigma}: shift  dir   bias_u    bias_v    std_u    std_v  valid");
    for (dir, (a, b)) in [("x", (1.0, 0.0)), ("y", (0.0, 1.0)), ("xy", (1.0, 1.0))] {
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let d = Deformation::translation(a * s, b * s);
            let c = run(&r, &draw(&p, &d, w, h), &opts);
            let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
            assert_common(&format!("sigma {sigma} shift {s} {dir}"), &e);
            let (mu, mv) = e.mean();
            let (su, sv) = e.std();
            println!(
                "sigma {sigma}: {s:4.1}  {dir:<3} {mu:+.5} {mv:+.5} {su:.5} {sv:.5} {:.1} %",
                100.0 * e.valid_fraction()
            );
            worst_bias = worst_bias.max(mu.abs()).max(mv.abs());
            worst_std = worst_std.max(su).max(sv);
        }
    }
    println!("sigma {sigma}: largest |bias| {worst_bias:.5} px (target 0.005), largest std {worst_std:.5} px (target 0.002)");
    (worst_bias, worst_std)
}

#[track_caller]
fn assert_translation(sigma: f64) {
    let (bias, std) = translation_sweep(sigma);
    assert!(bias <= 0.005, "sigma {sigma}: |bias| {bias:.5} px > 0.005");
    assert!(std <= 0.002, "sigma {sigma}: std {std:.5} px > 0.002");
}

#[test]
fn subpixel_translation_sigma_0_8() {
    assert_translation(0.8);
}

#[test]
fn subpixel_translation_sigma_1_5() {
    assert_translation(1.5);
}

#[test]
fn subpixel_translation_sigma_2_0() {
    assert_translation(2.0);
}

#[test]
fn subpixel_translation_sigma_2_5() {
    assert_translation(2.5);
}

// ---------------------------------------------------------------------------------------------
// noise

/// Translation with 1 % Gaussian noise in both images: each valid point's error divided by its
/// own noise bound √2·σ/√(Σ f_x²) (f_y for v), with f_x, f_y the cubic B-spline gradients of the
/// NOISE-FREE reference at the pixel centres, summed over the point's subset.
#[test]
fn noise_error_is_near_the_noise_bound() {
    let (w, h) = (400, 300);
    let noise = 0.01;
    let d = Deformation::translation(0.3, 0.6);
    let p = pattern(w, h, &blobs(2.0, 3), 1.0);
    let clean = draw(&p, &identity(), w, h);
    let mut r = clean.clone();
    let mut def = draw(&p, &d, w, h);
    add_noise(&mut r, noise, 101).unwrap();
    add_noise(&mut def, noise, 202).unwrap();
    let opts = CorrelateOptions::default();
    let c = run(&r, &def, &opts);
    let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
    println!("noise 1 %: {} [{}]", e.line(), status_line(&c.field));
    assert_common("noise 1 %", &e);
    let (ru, rv) = noise_ratio_std(&c, &e, &clean, opts.subset / 2, noise);
    let (su, sv) = e.std();
    let (mu, mv) = e.mean();
    println!(
        "noise 1 %: plain std u {su:.5} v {sv:.5} px, bias u {mu:+.5} v {mv:+.5} px; \
         std of error/bound u {ru:.3} v {rv:.3} (target <= 1.2) over {} points",
        e.errs.len()
    );
    assert!(ru <= 1.2, "u noise ratio {ru:.3} > 1.2");
    assert!(rv <= 1.2, "v noise ratio {rv:.3} > 1.2");
}

// ---------------------------------------------------------------------------------------------
// rotation, strain, large displacement

#[track_caller]
fn affine_case(what: &str, d: Deformation, w: usize, h: usize) -> Eval {
    let (r, def) = pair(w, h, 2.0, &d);
    let opts = CorrelateOptions::default();
    let c = run(&r, &def, &opts);
    let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
    println!(
        "{what}: {} rms {:.5} px, seeds {} [{}]",
        e.line(),
        e.rms(),
        c.stats.seeds_tried,
        status_line(&c.field)
    );
    assert_common(what, &e);
    e
}

#[test]
fn rigid_rotation_2_degrees() {
    let (w, h) = (400, 300);
    let d = Deformation::rotation(2.0, [0.0, 0.0], [200.0, 150.0]);
    let e = affine_case("rotation 2 deg", d, w, h);
    assert!(e.rms() <= 0.01, "rotation rms {:.5} px > 0.01", e.rms());
}

#[test]
fn uniform_strain_with_shift() {
    let (w, h) = (400, 300);
    let d = Deformation::uniform_strain(0.004, 0.012, [1.3, -0.6], [200.0, 150.0]);
    let e = affine_case("strain 0.004/0.012 + shift", d, w, h);
    assert!(e.rms() <= 0.01, "strain rms {:.5} px > 0.01", e.rms());
}

#[test]
fn large_displacement_without_hint() {
    let (w, h) = (400, 300);
    let d = Deformation::affine([8.0, -5.5], [[0.02, 0.0], [0.0, 0.03]], [200.0, 150.0]);
    let e = affine_case("large 8/-5.5 px + 2/3 % strain", d, w, h);
    // assert_common checked >= 99 % of interior points valid and none off by more than 0.5 px
    assert!(e.errs.len() > 1000);
}

/// Second-order shape function: on a sinusoidal field whose curvature a 21 px subset sees
/// (v = 0.5 px · sin(2πx / 60 px), v'' up to 0.0055 /px), it removes most of the first order's
/// error; the fourth order removes most of what is left; on an affine field the second and
/// fourth orders are as accurate as the first.
#[test]
fn second_order_shape_function_follows_curvature() {
    let (w, h) = (300, 200);
    let d = Deformation::Sinusoid {
        component: dicurve::synth::Component::V,
        along: dicurve::synth::Axis::X,
        amplitude: 0.5,
        period: 60.0,
        phase: 0.3,
    };
    let (r, def) = pair(w, h, 2.0, &d);
    let rms = |order: u8, subset: usize| {
        let opts = CorrelateOptions {
            subset,
            max_subset: Some(subset),
            shape_order: order,
            ..Default::default()
        };
        let c = run(&r, &def, &opts);
        let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
        println!(
            "sinusoid, shape order {order}, {subset} px: {} rms {:.5} px [{}]",
            e.line(),
            e.rms(),
            status_line(&c.field)
        );
        assert_common("sinusoid", &e);
        e.rms()
    };
    let (first, second) = (rms(1, 21), rms(2, 21));
    assert!(
        second < 0.25 * first,
        "second order rms {second:.5} px vs first order {first:.5} px"
    );
    // over 31 px the quadratic model's error dominates: the sinusoid's third- and
    // fourth-derivative terms reach A(2π/60)³·15³/6 = 0.32 px and A(2π/60)⁴·15⁴/24 = 0.13 px at
    // the subset edge. The cubic holds the quadratic and follows the odd part (which enters the
    // centre's u through the uneven pixel weights), so it is no worse; the quartic follows the
    // even part too
    let (second, third, fourth) = (rms(2, 31), rms(3, 31), rms(4, 31));
    assert!(
        third <= second && fourth < 0.3 * second,
        "31 px: rms second {second:.5}, third {third:.5}, fourth {fourth:.5} px"
    );
    // affine field: the higher-order terms must come out zero, not add error
    let d = Deformation::uniform_strain(0.004, 0.012, [1.3, -0.6], [150.0, 100.0]);
    let (r, def) = pair(w, h, 2.0, &d);
    for order in [2u8, 4] {
        // the former fixed pre-filter: with the automatic one (chosen for first-order
        // translation) order 2 measured rms 0.00283 px here (issue 39 report)
        let opts = CorrelateOptions {
            shape_order: order,
            subset: if order == 4 { 21 } else { 15 },
            prefilter_sigma: Some(dicurve::correlate::FALLBACK_PREFILTER),
            ..Default::default()
        };
        let c = run(&r, &def, &opts);
        let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
        println!(
            "strain, shape order {order}: {} rms {:.5} px",
            e.line(),
            e.rms()
        );
        assert_common("strain, higher shape order", &e);
        assert!(e.rms() <= 0.002, "order {order}: rms {:.5}", e.rms());
    }
}

// ---------------------------------------------------------------------------------------------
// texture-less and saturated patches

/// Pixel rectangle [x0, x1) x [y0, y1).
#[derive(Clone, Copy)]
struct Rect(f64, f64, f64, f64);

impl Rect {
    /// True when the square of half-size `hs` around (x, y), grown by `grow`, meets the rectangle.
    fn meets(&self, x: f64, y: f64, hs: f64, grow: f64) -> bool {
        let r = hs + grow;
        x + r >= self.0 && x - r <= self.2 - 1.0 && y + r >= self.1 && y - r <= self.3 - 1.0
    }
    fn fill(&self, img: &mut Image, value: f32) {
        let w = img.width();
        let data = img.data_mut();
        for y in self.1 as usize..self.3 as usize {
            for x in self.0 as usize..self.2 as usize {
                data[y * w + x] = value;
            }
        }
    }
}

/// The patch scene: 900 x 700 px, 1 % noise in both images, translation (1.4, -0.8) px; a
/// 300 x 300 texture-less patch (constant 0.5 under the same noise) and a 200 x 200 saturated
/// patch (1.0) pasted into both images at the same place. Also the same images without patches.
struct PatchScene {
    w: usize,
    h: usize,
    d: Deformation,
    flat: Rect,
    sat: Rect,
    with: Correlation,
    without: Correlation,
}

fn patch_scene() -> &'static PatchScene {
    static SCENE: std::sync::OnceLock<PatchScene> = std::sync::OnceLock::new();
    SCENE.get_or_init(|| {
        let (w, h) = (900, 700);
        let d = Deformation::translation(1.4, -0.8);
        let flat = Rect(100.0, 150.0, 400.0, 450.0);
        let sat = Rect(550.0, 250.0, 750.0, 450.0);
        let p = pattern(w, h, &blobs(2.0, 5), 2.0);
        let (r0, d0) = (draw(&p, &identity(), w, h), draw(&p, &d, w, h));
        let (mut r, mut def) = (r0.clone(), d0.clone());
        for img in [&mut r, &mut def] {
            flat.fill(img, 0.5);
        }
        let (mut r0, mut d0) = (r0, d0);
        add_noise(&mut r, 0.01, 11).unwrap();
        add_noise(&mut def, 0.01, 12).unwrap();
        add_noise(&mut r0, 0.01, 11).unwrap();
        add_noise(&mut d0, 0.01, 12).unwrap();
        for img in [&mut r, &mut def] {
            sat.fill(img, 1.0);
        }
        // one pre-filter for both runs: the automatic one is chosen from each reference, and
        // the patches change the frame's spectrum (the runs must differ by the patches alone)
        let opts = CorrelateOptions {
            prefilter_sigma: Some(dicurve::correlate::FALLBACK_PREFILTER),
            ..Default::default()
        };
        PatchScene {
            w,
            h,
            d,
            flat,
            sat,
            with: run(&r, &def, &opts),
            without: run(&r0, &d0, &opts),
        }
    })
}

/// Checks a patch: returns (points whose subset overlaps it, how many of them are valid, the
/// largest error of those). Asserts that its clear neighbours (reference subset, grown by the
/// displacement and the margin, misses both patches) are >= 99 % valid, within 0.5 px, and
/// unaffected: within 0.01 px of the correlation of the same images without patches.
/// Returns the points whose subset overlaps `patch`, how many of them are valid, their largest
/// error and how far the deepest valid one reaches into the patch (px).
fn check_patch(name: &str, patch: Rect, other: Rect) -> (usize, usize, f64, f64, f64) {
    let s = patch_scene();
    let hs = half(&CorrelateOptions::default());
    let grow = 2.0 + MARGIN;
    let near = |x: f64, y: f64| s.flat.meets(x, y, hs, grow) || s.sat.meets(x, y, hs, grow);
    let e = evaluate(&s.with, &s.d, s.w, s.h, hs, near);
    let g = s.with.field.grid;
    let (mut over, mut over_valid, mut over_err, mut over_bad) = (0, 0, 0.0f64, 0);
    // largest |error| / predicted σ of the valid overlapping points
    let mut over_z = 0.0f64;
    let mut depth = Vec::new();
    // valid overlapping points (and those off by > 0.5 px) by reach into the patch (px)
    let mut by_depth = [(0usize, 0usize); 16];
    let mut changed = 0.0f64;
    let mut clear_both = 0;
    let mut worst = 0.0f64;
    for (k, p) in s.with.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        let (x, y) = (x as f64, y as f64);
        if p.is_ok() && !other.meets(x, y, hs, 0.0) {
            let [u, v] = s.d.displacement(x, y);
            worst = worst.max((p.warp.u - u).abs()).max((p.warp.v - v).abs());
        }
        if patch.meets(x, y, hs, 0.0) {
            over += 1;
            if p.is_ok() {
                over_valid += 1;
                let [u, v] = s.d.displacement(x, y);
                let err = (p.warp.u - u).abs().max((p.warp.v - v).abs());
                over_err = over_err.max(err);
                over_z = over_z
                    .max((p.warp.u - u).abs() / p.sigma_u)
                    .max((p.warp.v - v).abs() / p.sigma_v);
                over_bad += usize::from(err > 0.5);
                // how far the subset reaches into the patch (px)
                let reach = (x + hs - patch.0 + 1.0)
                    .min(patch.2 - (x - hs))
                    .min(y + hs - patch.1 + 1.0)
                    .min(patch.3 - (y - hs));
                depth.push(reach);
                let b = (reach as usize).min(15);
                by_depth[b].0 += 1;
                by_depth[b].1 += usize::from(err > 0.5);
            }
        }
        let q = s.without.field.points[k];
        if !near(x, y) && inside(&s.d, x, y, hs, MARGIN, s.w, s.h) && p.is_ok() && q.is_ok() {
            clear_both += 1;
            changed = changed
                .max((p.warp.u - q.warp.u).abs())
                .max((p.warp.v - q.warp.v).abs());
        }
    }
    depth.sort_by(f64::total_cmp);
    println!(
        "{name}: neighbours {}, std {:.4}/{:.4} px; largest change from the patch-free run \
         {changed:.5} px over {clear_both} points [{}]",
        e.line(),
        e.std().0,
        e.std().1,
        status_line(&s.with.field)
    );
    println!(
        "{name}: {over} points overlap the patch, {over_valid} valid, {over_bad} of them off by > 0.5 px \
         (largest error {over_err:.3} px, {over_z:.1} predicted σ; they reach {:?}..{:?} px into it)",
        depth.first(),
        depth.last()
    );
    let hist: Vec<String> = by_depth
        .iter()
        .enumerate()
        .filter(|(_, n)| n.0 > 0)
        .map(|(d, n)| format!("{d} px: {}/{}", n.1, n.0))
        .collect();
    println!(
        "{name}: valid overlapping points by reach, off by > 0.5 px / valid: {}",
        hist.join(", ")
    );
    println!("{name}: largest error of valid points not overlapping the other patch {worst:.3} px");
    assert_common(name, &e);
    assert!(
        worst <= 0.5,
        "{name}: a valid point is off by {worst:.3} px"
    );
    assert!(clear_both as f64 >= 0.99 * e.interior as f64);
    assert!(
        changed <= 0.01,
        "{name}: neighbours moved by {changed:.4} px"
    );
    (
        over,
        over_valid,
        over_err,
        depth.last().copied().unwrap_or(0.0),
        over_z,
    )
}

/// Saturated pixels are left out one by one: a subset keeps its point while at least 75 % of
/// its pixels are not saturated (a corner of the 200 x 200 saturated patch), and is measured
/// from them within 6 predicted σ; a subset reaching further in, or lying on the patch, is
/// `saturated`.
#[test]
fn saturated_patch_is_rejected() {
    let s = patch_scene();
    let (over, valid, err, reach, z) = check_patch("saturated patch", s.sat, s.flat);
    assert!(over > 500);
    assert!(
        valid > 0,
        "no subset overlapping the saturated patch is measured"
    );
    assert!(
        z <= 6.0,
        "a point overlapping the saturated patch is {z:.1} σ off ({err:.3} px)"
    );
    // a corner overlap of reach r covers r² pixels: at most a quarter of 15 x 15
    assert!(
        reach * reach <= 0.25 * 225.0,
        "a valid subset reaches {reach} px into it"
    );
    let g = s.with.field.grid;
    let sat = (0..g.len())
        .filter(|&k| {
            let (x, y) = g.position_of(k);
            let (x, y) = (x as f64, y as f64);
            x >= s.sat.0 && x < s.sat.2 && y >= s.sat.1 && y < s.sat.3
        })
        .map(|k| s.with.field.points[k].status)
        .collect::<Vec<_>>();
    assert!(!sat.is_empty());
    assert!(sat.iter().all(|&st| st == Status::Saturated));
    println!("saturated patch: {valid} of {over} overlapping subsets measured, worst {err:.3} px ({z:.1} σ)");
}

/// The static texture-less patch (constant under noise) next to moving speckle: its pixels and
/// a 3 px band past its edge get weight 0 in both frames ([`dicurve::correlate::plain`]), so a
/// subset reaching into it is measured from its speckle without being pulled to a compromise
/// by the patch's static edge (before pixel weights, subsets reaching 3 px or more in were
/// rejected outright, and earlier still a subset 7 rows in was up to 0.77 px off). Every valid
/// overlapping point is within 6 predicted σ; no point inside the patch is valid.
#[test]
fn textureless_patch_is_rejected() {
    let s = patch_scene();
    let (over, valid, err, reach, z) = check_patch("texture-less patch", s.flat, s.sat);
    assert!(over > 1000);
    assert!(
        z <= 6.0,
        "a valid subset reaching {reach} px in is {z:.1} σ off ({err:.3} px)"
    );
    let g = s.with.field.grid;
    let inside = (0..g.len())
        .filter(|&k| {
            let (x, y) = g.position_of(k);
            let (x, y) = (x as f64, y as f64);
            s.with.field.points[k].is_ok()
                && x >= s.flat.0
                && x < s.flat.2
                && y >= s.flat.1
                && y < s.flat.3
        })
        .count();
    assert_eq!(inside, 0, "valid points inside the texture-less patch");
    println!(
        "texture-less patch: {valid} of {over} overlapping subsets measured (reaching up to \
         {reach} px in), worst {err:.3} px ({z:.1} σ); {} rejected",
        over - valid
    );
}

/// The same static texture-less patch (200 x 200 px) without noise: no point whose 15 px subset
/// lies wholly on it is ok, and every ok point whose subset (of its own, possibly grown, side)
/// reaches into it is within 0.05 px of the speckle's motion; says how many are measured and
/// how many rejected.
#[test]
fn textureless_patch_without_noise_gives_no_compromise_match() {
    let (w, h) = (500, 400);
    let d = Deformation::translation(1.4, -0.8);
    let flat = Rect(150.0, 100.0, 350.0, 300.0);
    let p = pattern(w, h, &blobs(2.0, 5), 2.0);
    let (mut r, mut def) = (draw(&p, &identity(), w, h), draw(&p, &d, w, h));
    for img in [&mut r, &mut def] {
        flat.fill(img, 0.5);
    }
    let c = run(&r, &def, &CorrelateOptions::default());
    let g = c.field.grid;
    let (mut over, mut measured, mut worst) = (0, 0, 0.0f64);
    for (k, q) in c.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        let (x, y) = (x as f64, y as f64);
        let wholly = x - 7.0 >= flat.0 && x + 7.0 < flat.2 && y - 7.0 >= flat.1 && y + 7.0 < flat.3;
        assert!(
            !(wholly && q.is_ok()),
            "ok point on the patch at ({x}, {y}): {q:?}"
        );
        let hs = (usize::from(q.subset_px).max(15) / 2) as f64;
        if !flat.meets(x, y, hs, 0.0) {
            continue;
        }
        over += 1;
        if q.is_ok() {
            measured += 1;
            let [u, v] = d.displacement(x, y);
            worst = worst.max((q.warp.u - u).abs().max((q.warp.v - v).abs()));
        }
    }
    println!(
        "noise-free texture-less patch: {measured} of {over} overlapping subsets measured, \
         worst {worst:.4} px; {} rejected",
        over - measured
    );
    assert!(over > 300, "{over}");
    assert!(worst <= 0.05, "an overlapping point is {worst:.4} px off");
}

// ---------------------------------------------------------------------------------------------
// determinism

/// A case with several tiles, failures and re-solves: rotation, grid step 4, a flat patch.
fn busy_case() -> (Image, Image, Deformation) {
    let (w, h) = (400, 300);
    let d = Deformation::rotation(2.0, [0.4, -0.3], [200.0, 150.0]);
    let (mut r, mut def) = pair(w, h, 2.0, &d);
    let flat = Rect(150.0, 100.0, 220.0, 170.0);
    flat.fill(&mut r, 0.4);
    flat.fill(&mut def, 0.4);
    (r, def, d)
}

#[test]
fn field_is_identical_with_1_and_2_threads() {
    let (r, def, _) = busy_case();
    let opts = CorrelateOptions {
        step: 4,
        ..Default::default()
    };
    let (a, b) = (
        in_pool(1, || run(&r, &def, &opts)),
        in_pool(2, || run(&r, &def, &opts)),
    );
    println!(
        "threads: {} points, {} x {} grid, [{}], seeds {} / {}",
        a.field.points.len(),
        a.field.grid.nx,
        a.field.grid.ny,
        status_line(&a.field),
        a.stats.seeds_tried,
        b.stats.seeds_tried
    );
    assert!(a.field.grid.nx > opts.tile && a.field.grid.ny > opts.tile);
    assert!(a.field.valid_count() > 0 && a.field.valid_count() < a.field.points.len());
    if let Some(k) = first_difference(&a.field, &b.field) {
        panic!(
            "point {k} differs: {:?} vs {:?}",
            a.field.points[k], b.field.points[k]
        );
    }
}

/// Sparse dots under 1 % noise, where most subsets grow (by texture, precision, slow or
/// diverged solves and deformed-frame exclusions): the field, σ and subset sides are identical
/// with 1 and 2 threads.
#[test]
fn grown_subsets_are_identical_with_1_and_2_threads() {
    use dicurve::synth::{SpeckleCase, SpeckleParams};
    let (w, h) = (300, 220);
    let mut case = SpeckleCase::new(
        w,
        h,
        Deformation::rotation(2.0, [0.3, -0.2], [150.0, 110.0]),
    );
    case.speckle = SpeckleParams {
        dots: true,
        coverage: 0.25,
        sigma: 3.0,
        low: 0.3,
        high: 0.7,
        ..Default::default()
    };
    case.noise = 0.01;
    let (r, def) = case.render().unwrap();
    let opts = CorrelateOptions::default();
    let (a, b) = (
        in_pool(1, || run(&r, &def, &opts)),
        in_pool(2, || run(&r, &def, &opts)),
    );
    let grown = a
        .field
        .points
        .iter()
        .filter(|p| usize::from(p.subset_px) > opts.subset)
        .count();
    println!(
        "grown subsets: {grown} of {} points [{}]",
        a.field.points.len(),
        status_line(&a.field)
    );
    assert!(grown * 2 > a.field.valid_count(), "{grown}");
    if let Some(k) = first_difference(&a.field, &b.field) {
        panic!(
            "point {k} differs: {:?} vs {:?}",
            a.field.points[k], b.field.points[k]
        );
    }
}

fn write_png(img: &Image, path: &Path) {
    let bytes = encode(&quantise(img, 16, false).unwrap(), OutputFormat::Png, None).unwrap();
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn cli_field_csv_is_identical_with_1_and_2_threads() {
    let dir = scratch("correlate", "threads");
    let (r, def, _) = busy_case();
    let (rp, dp) = (dir.join("ref.png"), dir.join("def.png"));
    write_png(&r, &rp);
    write_png(&def, &dp);
    let mut csv = Vec::new();
    for n in ["1", "2"] {
        let out = dir.join(format!("out{n}"));
        let o = dicurve(&[
            "correlate".as_ref(),
            rp.as_os_str(),
            dp.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--step".as_ref(),
            "4".as_ref(),
            "--threads".as_ref(),
            n.as_ref(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        println!(
            "cli --threads {n}: {}",
            String::from_utf8_lossy(&o.stdout).trim()
        );
        csv.push(std::fs::read(out.join("field.csv")).unwrap());
        assert!(out.join("field.json").exists());
    }
    let text = String::from_utf8(csv[0].clone()).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(dicurve::output::export::FIELD_CSV_HEADER)
    );
    let rows: Vec<&str> = lines.collect();
    let valid = rows
        .iter()
        .filter(|l| l.split(',').nth(8) == Some("1"))
        .count();
    println!("cli: {} rows, {valid} valid", rows.len());
    assert!(valid > rows.len() / 2 && valid < rows.len());
    assert!(
        csv[0] == csv[1],
        "field.csv differs between 1 and 2 threads"
    );
}

#[test]
fn cli_missing_file_is_named() {
    let dir = scratch("correlate", "missing");
    let rp = dir.join("ref.png");
    write_png(&Image::filled(64, 64, 0.5).unwrap(), &rp);
    let missing = dir.join("no_such_deformed_frame.png");
    let o = dicurve(&[
        "correlate".as_ref(),
        rp.as_os_str(),
        missing.as_os_str(),
        "-o".as_ref(),
        dir.join("out").as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    println!(
        "cli missing file: exit {:?}, stderr: {}",
        o.status.code(),
        err.trim()
    );
    assert!(!o.status.success());
    assert!(err.contains("no_such_deformed_frame.png"), "{err}");
    assert!(!dir.join("out").join("field.csv").exists());
}

// ---------------------------------------------------------------------------------------------
// initial field

#[test]
fn initial_field_is_used() {
    let (w, h) = (400, 300);
    let c0 = [200.0, 150.0];
    let d1 = Deformation::uniform_strain(0.004, 0.012, [1.3, -0.6], c0);
    let d2 = Deformation::uniform_strain(0.005, 0.013, [1.45, -0.5], c0);
    let p = pattern(w, h, &blobs(2.0, 9), 4.0);
    let r = draw(&p, &identity(), w, h);
    let (def1, def2) = (draw(&p, &d1, w, h), draw(&p, &d2, w, h));
    let opts = CorrelateOptions::default();
    let first = run(&r, &def1, &opts);
    let fresh = run(&r, &def2, &opts);
    let seeded = correlate(&r, &def2, &opts, None, Some(&first.field)).unwrap();
    let hs = half(&opts);
    let e_fresh = evaluate(&fresh, &d2, w, h, hs, |_, _| false);
    let e = evaluate(&seeded, &d2, w, h, hs, |_, _| false);
    println!(
        "initial: without {} rms {:.5} seeds {}; with {} rms {:.5} seeds {}",
        e_fresh.line(),
        e_fresh.rms(),
        fresh.stats.seeds_tried,
        e.line(),
        e.rms(),
        seeded.stats.seeds_tried
    );
    assert_common("with initial field", &e);
    assert!(e.rms() <= 0.01, "rms {:.5} px", e.rms());
    assert!(e.rms() <= e_fresh.rms() + 0.002);
    assert!(fresh.stats.seeds_tried > 0);
    assert_eq!(
        seeded.stats.seeds_tried, 0,
        "the initial field should replace FFT seeds"
    );
    // a field on another grid is refused
    let other = CorrelateOptions {
        step: 5,
        ..Default::default()
    };
    let wrong = run(&r, &def1, &other);
    assert!(matches!(
        correlate(&r, &def2, &opts, None, Some(&wrong.field)),
        Err(Error::Mismatch(_))
    ));
}

// ---------------------------------------------------------------------------------------------
// bad input

#[test]
fn bad_inputs_are_refused() {
    let (r, d) = pair(160, 120, 2.0, &Deformation::translation(0.2, 0.1));
    let opts = CorrelateOptions::default();
    // sizes
    let small = Image::filled(150, 120, 0.5).unwrap();
    let e = correlate(&r, &small, &opts, None, None);
    assert!(matches!(e, Err(Error::Mismatch(_))), "{e:?}");
    // subset even or out of 7..61
    for s in [0, 5, 6, 14, 16, 62, 63, 101] {
        let o = CorrelateOptions {
            subset: s,
            ..Default::default()
        };
        let e = correlate(&r, &d, &o, None, None);
        assert!(
            matches!(e, Err(Error::InvalidParameter { .. })),
            "subset {s}: {e:?}"
        );
    }
    for s in [7, 61] {
        let o = CorrelateOptions {
            subset: s,
            ..Default::default()
        };
        let c = correlate(&r, &d, &o, None, None).unwrap();
        assert!(c.field.valid_count() > 0, "subset {s}: nothing valid");
    }
    // ROI outside the image, or empty
    for roi in [
        Roi {
            x0: 100,
            y0: 10,
            x1: 200,
            y1: 50,
        },
        Roi {
            x0: 10,
            y0: 10,
            x1: 100,
            y1: 121,
        },
        Roi {
            x0: 50,
            y0: 50,
            x1: 50,
            y1: 90,
        },
        Roi {
            x0: 300,
            y0: 300,
            x1: 400,
            y1: 400,
        },
    ] {
        let o = CorrelateOptions {
            roi: Some(roi),
            ..Default::default()
        };
        let e = correlate(&r, &d, &o, None, None);
        assert!(
            matches!(e, Err(Error::InvalidParameter { .. })),
            "{roi:?}: {e:?}"
        );
    }
    // an image smaller than a subset (and one just too small for the border)
    for n in [10, 15, 18] {
        let tiny = Image::filled(n, n, 0.5).unwrap();
        let e = correlate(&tiny, &tiny, &opts, None, None);
        assert!(
            matches!(e, Err(Error::InvalidParameter { .. })),
            "{n} px: {e:?}"
        );
    }
    // a mask of the wrong size
    let mask = Mask {
        width: 10,
        height: 10,
        inside: vec![true; 100],
    };
    assert!(matches!(
        correlate(&r, &d, &opts, Some(&mask), None),
        Err(Error::Mismatch(_))
    ));
}

#[test]
fn constant_image_is_all_plain() {
    let flat = Image::filled(200, 150, 0.5).unwrap();
    let c = correlate(&flat, &flat, &CorrelateOptions::default(), None, None).unwrap();
    println!("constant image: [{}]", status_line(&c.field));
    assert!(!c.field.points.is_empty());
    assert!(c
        .field
        .points
        .iter()
        .all(|p| p.status == Status::Plain && p.warp.u.is_nan()));
    // the same with noise only: a plain region at the noise level
    let mut noisy = flat.clone();
    add_noise(&mut noisy, 0.002, 4).unwrap();
    let c = correlate(&noisy, &noisy, &CorrelateOptions::default(), None, None).unwrap();
    println!("noise-only image (0.2 %): [{}]", status_line(&c.field));
    assert!(c.field.points.iter().all(|p| p.status == Status::Plain));
}

// ---------------------------------------------------------------------------------------------
// ROI and mask

#[test]
fn roi_restricts_the_grid() {
    let (w, h) = (400, 300);
    let d = Deformation::translation(0.3, 0.2);
    let (r, def) = pair(w, h, 2.0, &d);
    let roi = Roi {
        x0: 60,
        y0: 50,
        x1: 250,
        y1: 200,
    };
    let opts = CorrelateOptions {
        roi: Some(roi),
        ..Default::default()
    };
    let c = run(&r, &def, &opts);
    let g = c.field.grid;
    assert_eq!(g, make_grid(w, h, &opts).unwrap());
    assert_eq!((g.x0, g.y0, g.step), (60, 50, 7));
    assert_eq!((g.nx, g.ny), ((249 - 60) / 7 + 1, (199 - 50) / 7 + 1));
    let full = make_grid(w, h, &CorrelateOptions::default()).unwrap();
    println!("roi: grid {g:?}, full grid {} x {}", full.nx, full.ny);
    for k in 0..g.len() {
        let (x, y) = g.position_of(k);
        assert!(
            (60..250).contains(&x) && (50..200).contains(&y),
            "({x}, {y})"
        );
    }
    let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
    println!("roi: {}", e.line());
    assert_common("roi", &e);
    assert_eq!(e.interior, g.len());
}

#[test]
fn mask_marks_points_outside_it() {
    let (w, h) = (400, 300);
    let d = Deformation::translation(0.3, 0.2);
    let (r, def) = pair(w, h, 2.0, &d);
    // inside: a disc of radius 100 px around (200, 150)
    let inside: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64 - 200.0, (i / w) as f64 - 150.0);
            x * x + y * y <= 100.0 * 100.0
        })
        .collect();
    let mask = Mask {
        width: w,
        height: h,
        inside: inside.clone(),
    };
    let opts = CorrelateOptions::default();
    let c = correlate(&r, &def, &opts, Some(&mask), None).unwrap();
    let g = c.field.grid;
    let (mut n_in, mut n_out) = (0, 0);
    for (k, p) in c.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        if inside[y * w + x] {
            n_in += 1;
            assert_ne!(p.status, Status::OutsideMask, "({x}, {y}) is inside");
        } else {
            n_out += 1;
            assert_eq!(p.status, Status::OutsideMask, "({x}, {y}) is outside");
        }
    }
    let e = evaluate(&c, &d, w, h, half(&opts), |x, y| {
        !inside[y as usize * w + x as usize]
    });
    println!(
        "mask: {n_in} inside, {n_out} outside; {} [{}]",
        e.line(),
        status_line(&c.field)
    );
    assert!(n_in > 100 && n_out > 100);
    assert_common("mask", &e);
}

#[test]
fn smallest_images_and_extreme_settings_are_measured() {
    // the smallest image a subset fits in (subset + 2 x border), and a few near it, with
    // extreme subset, step and seed-window settings
    for (n, subset, step, window) in [
        (19, 15, 7, 128),
        (20, 15, 1, 16),
        (24, 7, 1, 1024),
        (65, 61, 1, 16),
        (70, 61, 1000, 128),
        (40, 31, 3, 64),
    ] {
        let d = Deformation::translation(0.3, 0.2);
        let (r, def) = pair(n, n + 3, 2.0, &d);
        // (geometry at its limits, not precision: the tiny frames' noise estimate is mostly
        // texture, which would flag 7 px subsets as imprecise)
        let opts = CorrelateOptions {
            subset,
            step,
            seed_window: window,
            max_sigma: 1.0,
            ..Default::default()
        };
        let c = correlate(&r, &def, &opts, None, None).unwrap();
        let e = evaluate(&c, &d, n, n + 3, half(&opts), |_, _| false);
        println!(
            "{n} x {} px, subset {subset}, step {step}, window {window}: {} [{}]",
            n + 3,
            e.line(),
            status_line(&c.field)
        );
        assert!(!c.field.points.is_empty());
        assert_eq!(c.field.valid_count(), c.field.points.len());
        assert!(e.max_err <= 0.5);
    }
}

/// An image smaller than the default FFT seed window (128 px) is still measured.
#[test]
fn image_smaller_than_the_seed_window_is_measured() {
    for (w, h) in [(120, 100), (300, 90), (40, 43)] {
        let d = Deformation::translation(0.3, 0.2);
        let (r, def) = pair(w, h, 2.0, &d);
        let opts = CorrelateOptions {
            step: 3,
            ..Default::default()
        };
        let c = run(&r, &def, &opts);
        let e = evaluate(&c, &d, w, h, half(&opts), |_, _| false);
        println!(
            "{w} x {h} px, default seed window: {} [{}]",
            e.line(),
            status_line(&c.field)
        );
        assert_common(&format!("{w} x {h}"), &e);
    }
}
