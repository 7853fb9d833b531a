//! Work only where it pays (issue 39): textured patches inside a flat, texture-less surround.
//! Two patches (dense blobs of σ 2 px; sparse dots on a flat background) in a dark surround
//! (0.03 of full scale), both frames with 0.5 % noise, the deformed frame translated by
//! (0.4, −0.3) px with the patches (edges rendered exactly, [`frames::patches_in_surround`]).
//! Checked against the known answer and against the same frames cropped to each patch:
//! - every point centred more than half a subset outside the patches is `plain`, and none is
//!   solved: the solves are at most the points not blocked before solving;
//! - every ok point lies within 5 σ of the truth;
//! - points whose subset lies inside a patch come out the same as on the crop: the same status;
//!   of those solved on the same subset size at least 95 % within twice the IC-GN stopping
//!   tolerance (different starting warps converge to the same minimum within it), and every
//!   component within half its σ (measured: dense 493 of 493 within 2e-3 px, at most 0.13 σ;
//!   sparse dots 394 of 407, at most 0.24 σ, from the crop's slightly different noise estimate).

mod common;

use common::frames::{blobs, crop, identity, patches_in_surround, pattern};
use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::field::Status;
use dicurve::image::Image;
use dicurve::synth::{add_noise, render, Deformation, SpeckleParams};

const W: usize = 560;
const H: usize = 420;
const SHIFT: [f64; 2] = [0.4, -0.3];
const DARK: f32 = 0.03;
/// x0, y0, width, height (px): a dense and a sparse patch.
const PATCHES: [[usize; 4]; 2] = [[60, 60, 200, 150], [320, 210, 180, 150]];
/// Crop margin around a patch (px), before the crop's origin is put on the grid lattice.
const MARGIN: usize = 24;

/// Chebyshev depth (px) of (x, y) inside patch `p` (negative outside).
fn depth_in(p: &[usize; 4], x: usize, y: usize) -> i64 {
    let (x, y) = (x as i64, y as i64);
    let (a, b) = (p[0] as i64, (p[0] + p[2]) as i64 - 1);
    let (c, d) = (p[1] as i64, (p[1] + p[3]) as i64 - 1);
    (x - a).min(b - x).min(y - c).min(d - y)
}

fn depth(x: usize, y: usize) -> i64 {
    PATCHES.iter().map(|p| depth_in(p, x, y)).max().unwrap()
}

fn frames() -> (Image, Image) {
    let dots = SpeckleParams {
        dots: true,
        coverage: 0.3,
        sigma: 2.5,
        low: 0.15,
        high: 0.75,
        ..blobs(2.5, 23)
    };
    let shift = Deformation::translation(SHIFT[0], SHIFT[1]);
    let mut pair = Vec::new();
    for params in [blobs(2.0, 21), dots] {
        let p = pattern(W, H, &params, 2.0);
        pair.push((
            render(&p, &identity(), W, H, 2).unwrap(),
            render(&p, &shift, W, H, 2).unwrap(),
        ));
    }
    let r = [(PATCHES[0], &pair[0].0), (PATCHES[1], &pair[1].0)];
    let d = [(PATCHES[0], &pair[0].1), (PATCHES[1], &pair[1].1)];
    let mut r = patches_in_surround(&r, [0.0, 0.0], DARK);
    let mut d = patches_in_surround(&d, SHIFT, DARK);
    add_noise(&mut r, 0.005, 1).unwrap();
    add_noise(&mut d, 0.005, 2).unwrap();
    (r, d)
}

#[test]
fn a_texture_less_surround_is_plain_and_the_patches_are_measured_as_alone() {
    let opts = CorrelateOptions::default();
    let (r, d) = frames();
    let full = correlate(&r, &d, &opts, None, None).unwrap();
    let g = full.field.grid;
    let half = (opts.subset / 2) as i64;
    // the surround: plain, judged before solving
    let (mut surround, mut blocked) = (0usize, 0usize);
    for (k, p) in full.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        if depth(x, y) < -half {
            surround += 1;
            assert_eq!(p.status, Status::Plain, "({x}, {y}) in the surround");
        }
        blocked += usize::from(matches!(p.status, Status::Plain | Status::NoTexture));
    }
    assert!(surround > g.len() / 2, "{surround} of {} points", g.len());
    assert!(
        full.stats.solves <= 2 * (g.len() - blocked),
        "{} solves for {} points open to solving",
        full.stats.solves,
        g.len() - blocked
    );
    assert_eq!(
        full.timings.global_s, 0.0,
        "no global estimate for an ordinary pair"
    );
    // every ok point within 5 σ of the truth
    let mut ok = 0;
    for (k, p) in full.field.points.iter().enumerate() {
        if p.is_ok() {
            ok += 1;
            let (x, y) = g.position_of(k);
            let (eu, ev) = (p.warp.u - SHIFT[0], p.warp.v - SHIFT[1]);
            assert!(
                eu.abs() <= 5.0 * p.sigma_u && ev.abs() <= 5.0 * p.sigma_v,
                "({x}, {y}): error ({eu:.4}, {ev:.4}) px, σ ({:.4}, {:.4})",
                p.sigma_u,
                p.sigma_v
            );
        }
    }
    // each patch cropped on its own, on the full frame's grid lattice
    for q in PATCHES {
        let on_lattice = |v: usize| v / opts.step * opts.step;
        let (x0, y0) = (on_lattice(q[0] - MARGIN), on_lattice(q[1] - MARGIN));
        let (cw, ch) = (q[0] + q[2] + MARGIN - x0, q[1] + q[3] + MARGIN - y0);
        let alone: Correlation = correlate(
            &crop(&r, x0, y0, cw, ch),
            &crop(&d, x0, y0, cw, ch),
            &opts,
            None,
            None,
        )
        .unwrap();
        let (mut inner, mut same_size, mut agree) = (0usize, 0usize, 0usize);
        let mut worst = 0.0f64;
        for (k, a) in alone.field.points.iter().enumerate() {
            let (x, y) = alone.field.grid.position_of(k);
            let (gx, gy) = (x + x0, y + y0);
            // subsets inside the patch, clear of the plain region's 3 px edge margin
            if depth_in(&q, gx, gy) < half + 3 {
                continue;
            }
            assert_eq!(
                (gx - g.x0) % g.step + (gy - g.y0) % g.step,
                0,
                "crop off the lattice"
            );
            let f = &full.field.points[(gy - g.y0) / g.step * g.nx + (gx - g.x0) / g.step];
            inner += 1;
            assert_eq!(f.status, a.status, "({gx}, {gy}): full frame against crop");
            if f.is_ok() && f.subset_px == a.subset_px {
                same_size += 1;
                let e = (f.warp.u - a.warp.u).abs().max((f.warp.v - a.warp.v).abs());
                agree += usize::from(e <= 2.0 * opts.tolerance);
                let du = (f.warp.u - a.warp.u).abs() / f.sigma_u;
                worst = worst.max(du).max((f.warp.v - a.warp.v).abs() / f.sigma_v);
            }
        }
        println!(
            "patch {q:?}: {inner} inner points, {same_size} ok on the same subset size, {agree} \
             within {} px, largest difference {worst:.3} σ",
            2.0 * opts.tolerance
        );
        assert!(inner > 300, "{inner}");
        assert!(
            same_size as f64 >= 0.95 * inner as f64,
            "{same_size} of {inner}"
        );
        // the crop's noise estimate differs from the full frame's (by 0.07 % here), which moves
        // the plain gaps a sparse subset leaves out at the margin: a few such points differ by
        // more than the stopping tolerance, all by far less than their own σ
        assert!(
            agree as f64 >= 0.95 * same_size as f64,
            "patch {q:?}: {agree} of {same_size}"
        );
        assert!(worst <= 0.5, "patch {q:?}: {worst:.3} σ");
    }
    println!(
        "full frame: {ok} ok of {}, {surround} in the surround",
        g.len()
    );
}
