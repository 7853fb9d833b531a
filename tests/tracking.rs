//! Sequences with a fixed or an incremental reference ([`dicurve::correlate::tracking`]) on
//! analytic 12-frame sequences at 0.5 % noise: a uniaxial stretch to 60 % (E_yy 0.78
//! Green–Lagrange) and a rigid rotation to 90°. Incremental tracking must keep every interior
//! point of the reference grid, with the accumulated displacement within 0.05 px RMS and E_yy
//! within 2e-3 at the last frame; its error must grow no faster than the random walk of the
//! increments' predicted noise; `fixed` must say which points it lost (a status, never a silent
//! number). The demo's stiffener boundary layer ramped to 5x (E_yy 0.15 beside the band) is
//! held to the same targets away from the band's edges, where E_yy jumps. A patch occluded in one frame of a sparse-dot sequence loses its points there, and
//! the next frame re-finds them against the original reference.

mod common;

use common::frames::{blobs, draw, identity, pattern, sparse_dots};
use dicurve::correlate::tracking::{AutoLimits, ReferenceMode, Tracked, Tracker};
use dicurve::correlate::{CorrelateOptions, Roi};
use dicurve::field::Status;
use dicurve::image::Image;
use dicurve::strain::{compute_strain, StrainOptions, StrainStatus};
use dicurve::synth::{add_noise, Deformation};

const NOISE: f64 = 0.005;

/// The frames of a sequence: the reference, then `d(k)` for k = 1..=n, each with its own noise.
fn frames(w: usize, h: usize, n: usize, d: &dyn Fn(usize) -> Deformation) -> Vec<Image> {
    let reach = (0..=n)
        .map(|k| d(k).max_displacement(w as f64, h as f64))
        .fold(0.0, f64::max);
    let p = pattern(w, h, &blobs(2.0, 17), reach);
    (0..=n)
        .map(|k| {
            let mut img = if k == 0 {
                draw(&p, &identity(), w, h)
            } else {
                draw(&p, &d(k), w, h)
            };
            add_noise(&mut img, NOISE, 100 + k as u64).unwrap();
            img
        })
        .collect()
}

struct Run {
    last: Tracked,
    /// RMS displacement error over the interior points, per frame.
    rms: Vec<f64>,
    /// RMS of the predicted σ (√(σ_u² + σ_v²)/√2) over the same points, per frame.
    predicted: Vec<f64>,
}

/// Tracks `frames` and compares every frame's field with `d(k)` at the interior points (the
/// grid points not on the grid's edge rows and columns).
fn track(
    frames: &[Image],
    opts: &CorrelateOptions,
    mode: ReferenceMode,
    d: &dyn Fn(usize) -> Deformation,
) -> Run {
    track_with(frames, opts, mode, AutoLimits::default(), d)
}

/// [`track`] with `auto`'s limits given.
fn track_with(
    frames: &[Image],
    opts: &CorrelateOptions,
    mode: ReferenceMode,
    limits: AutoLimits,
    d: &dyn Fn(usize) -> Deformation,
) -> Run {
    let mut t = Tracker::new(&frames[0], opts, None, mode, limits).unwrap();
    let (mut rms, mut predicted) = (Vec::new(), Vec::new());
    let mut last = None;
    for (k, f) in frames.iter().enumerate().skip(1) {
        let r = t.next(f).unwrap();
        let g = r.field.grid;
        let (mut e2, mut s2, mut n) = (0.0, 0.0, 0usize);
        for (q, p) in r.field.points.iter().enumerate() {
            let (i, j) = (q % g.nx, q / g.nx);
            if i == 0 || j == 0 || i + 1 == g.nx || j + 1 == g.ny || !p.is_ok() {
                continue;
            }
            let (x, y) = g.position_of(q);
            let [u, v] = d(k).displacement(x as f64, y as f64);
            e2 += (p.warp.u - u).powi(2) + (p.warp.v - v).powi(2);
            s2 += p.sigma_u.powi(2) + p.sigma_v.powi(2);
            n += 1;
        }
        rms.push((e2 / (2 * n.max(1)) as f64).sqrt());
        predicted.push((s2 / (2 * n.max(1)) as f64).sqrt());
        last = Some(r);
    }
    Run {
        last: last.unwrap(),
        rms,
        predicted,
    }
}

/// Tracks `frames` incrementally and holds the run to the targets: every interior point
/// kept, the last frame within 0.05 px RMS, the error within the random walk.
fn track_incremental(
    name: &str,
    frames: &[Image],
    opts: &CorrelateOptions,
    d: &dyn Fn(usize) -> Deformation,
) -> Run {
    let inc = track(frames, opts, ReferenceMode::Incremental, d);
    let last = inc.rms[inc.rms.len() - 1];
    let (n_lost, by) = lost(&inc.last);
    println!("{name} incremental: lost {n_lost} {by:?}, last rms {last:.4} px");
    assert_eq!(n_lost, 0, "{name}: {by:?}");
    assert!(last <= 0.05, "{name}: {last}");
    check_random_walk(name, &inc);
    inc
}

/// Interior points that are not ok, and the status counts of the lost ones.
fn lost(r: &Tracked) -> (usize, Vec<(Status, usize)>) {
    let g = r.field.grid;
    let mut n = 0;
    let mut by = Vec::<(Status, usize)>::new();
    for (q, p) in r.field.points.iter().enumerate() {
        let (i, j) = (q % g.nx, q / g.nx);
        if i == 0 || j == 0 || i + 1 == g.nx || j + 1 == g.ny || p.is_ok() {
            continue;
        }
        // a lost point carries no number
        assert!(p.warp.u.is_nan() && p.warp.v.is_nan(), "{p:?}");
        n += 1;
        match by.iter_mut().find(|(s, _)| *s == p.status) {
            Some(e) => e.1 += 1,
            None => by.push((p.status, 1)),
        }
    }
    (n, by)
}

/// E_yy of the accumulated field against `eyy` with strain settings `so`: RMS error, mean error,
/// the RMS of the predicted σ(E_yy) (the accumulated displacement σ sent through the fit
/// kernel) and the number of points.
fn eyy_error(r: &Tracked, eyy: f64, subset: usize, so: &StrainOptions) -> (f64, f64, f64, usize) {
    let s = compute_strain(&r.field, so, subset).unwrap();
    let (mut e2, mut e1, mut p2, mut n) = (0.0, 0.0, 0.0, 0usize);
    for (k, st) in s.status.iter().enumerate() {
        if *st == StrainStatus::Ok {
            e2 += (s.values[k].eyy - eyy).powi(2);
            e1 += s.values[k].eyy - eyy;
            p2 += s.sigma[k].eyy.powi(2);
            n += 1;
        }
    }
    let m = n.max(1) as f64;
    ((e2 / m).sqrt(), e1 / m, (p2 / m).sqrt(), n)
}

/// The E_yy checks at the last frame: no bias beyond 2e-4, and a scatter within what the
/// displacement noise sent through the fit kernel predicts (with 1.5x of room for the
/// correlated noise of overlapping subsets at step 7 < subset 15, as the strain docs measure
/// 1.3x); prints the figures for the default 5 x 5 cubic and a 9 x 9 quadratic window.
fn check_eyy(name: &str, r: &Tracked, eyy: f64, subset: usize) {
    for so in [
        StrainOptions::DEFAULT,
        StrainOptions {
            window: 9,
            order: 2,
            ..StrainOptions::DEFAULT
        },
    ] {
        let (rms, mean, pred, n) = eyy_error(r, eyy, subset, &so);
        println!(
            "{name}: E_yy ({} x {}, order {}) rms error {rms:.2e}, mean {mean:+.1e}, predicted σ {pred:.2e}, {n} points",
            so.window, so.window, so.order
        );
        assert!(mean.abs() <= 2e-4, "{name}: E_yy bias {mean}");
        assert!(
            rms <= 1.5 * pred,
            "{name}: E_yy scatter {rms} against predicted {pred}"
        );
    }
}

fn check_random_walk(name: &str, run: &Run) {
    // the accumulated error stays within the random walk of the increments' predicted noise
    // (with the predicted σ a lower bound of the scatter when the step is below the subset,
    // as the strain docs say: a factor 2 of room)
    for (k, (e, s)) in run.rms.iter().zip(&run.predicted).enumerate() {
        println!(
            "{name} frame {:2}: rms error {e:.4} px, random-walk prediction {s:.4} px",
            k + 1
        );
        assert!(
            *e <= 2.0 * s + 0.005,
            "{name} frame {}: {e} px against {s} px",
            k + 1
        );
    }
}

#[test]
fn stretch_to_60_percent_incremental_keeps_every_interior_point() {
    let (w, h, n) = (240, 480, 12);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let d = |k: usize| Deformation::uniform_strain(0.0, 0.05 * k as f64, [0.0, 0.0], c);
    let fs = frames(w, h, n, &d);
    // the rows that stay in view at 60 % (|y − c| · 1.6 within the frame, a subset to spare)
    let half = ((0.5 * h as f64 - 20.0) / 1.6) as usize;
    let opts = CorrelateOptions {
        roi: Some(Roi {
            x0: 20,
            y0: h / 2 - half,
            x1: w - 20,
            y1: h / 2 + half,
        }),
        ..CorrelateOptions::DEFAULT
    };
    let inc = track_incremental("stretch", &fs, &opts, &d);
    // fixed: whatever it keeps carries numbers, what it loses says why
    let fixed = track(&fs, &opts, ReferenceMode::Fixed, &d);
    let (f_lost, f_by) = lost(&fixed.last);
    println!(
        "fixed: lost {f_lost} {f_by:?}, last rms {:.4} px",
        fixed.rms[n - 1]
    );
    check_eyy("stretch incremental", &inc.last, 0.78, opts.subset);
    // fixed keeps every point here too (seeded by the previous frame), with less displacement
    // noise; its predicted σ, taken from the reference subsets, understates the scatter of a
    // subset stretched 60 % (printed, not held to the rule)
    let (rms, mean, pred, _) = eyy_error(&fixed.last, 0.78, opts.subset, &StrainOptions::DEFAULT);
    println!("stretch fixed: E_yy rms error {rms:.2e}, mean {mean:+.1e}, predicted σ {pred:.2e}");
    assert!(mean.abs() <= 2e-4);
    assert_eq!(f_lost, 0, "{f_by:?}");
    assert_eq!(fixed.last.reference_index, 0);
    assert_eq!(inc.last.reference_index, n - 1);
}

#[test]
fn rotation_to_90_degrees_incremental_keeps_every_interior_point() {
    let (w, h, n) = (400, 400, 12);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let d = |k: usize| Deformation::rotation(7.5 * k as f64, [0.0, 0.0], c);
    let fs = frames(w, h, n, &d);
    // a square whose corners stay in view through the whole turn
    let opts = CorrelateOptions {
        roi: Some(Roi {
            x0: 95,
            y0: 95,
            x1: 305,
            y1: 305,
        }),
        ..CorrelateOptions::DEFAULT
    };
    let inc = track_incremental("rotation", &fs, &opts, &d);
    check_eyy("rotation incremental", &inc.last, 0.0, opts.subset);
    let fixed = track(&fs, &opts, ReferenceMode::Fixed, &d);
    let (f_lost, f_by) = lost(&fixed.last);
    println!(
        "fixed: lost {f_lost} {f_by:?}, last rms {:.4} px",
        fixed.rms[n - 1]
    );
    // auto moves the reference when the fixed one degrades, and keeps the points
    let auto = track(&fs, &opts, ReferenceMode::Auto, &d);
    let (a_lost, a_by) = lost(&auto.last);
    println!(
        "auto: lost {a_lost} {a_by:?}, last rms {:.4} px, last reference frame {}",
        auto.rms[n - 1],
        auto.last.reference_index
    );
    // the fixed reference, seeded by the previous frame, follows the whole turn here, so auto
    // never needs to move it and gives the fixed reference's field
    if auto.last.reference_index == 0 {
        assert_eq!(auto.last.field, fixed.last.field);
    }
    assert!(a_lost <= f_lost);
    // limits no correlation meets move auto's reference to the frame before at every frame:
    // each frame is correlated against the current reference, found degraded, and correlated
    // again against the frame before (which it adopts), starting from where the degraded
    // correlation put the points
    let strict = AutoLimits {
        min_ok_share: 1.0,
        min_median_zncc: 1.0,
    };
    let moving = track_with(&fs, &opts, ReferenceMode::Auto, strict, &d);
    let (m_lost, m_by) = lost(&moving.last);
    println!(
        "auto, moving every frame: lost {m_lost} {m_by:?}, last rms {:.4} px, last reference frame {}",
        moving.rms[n - 1],
        moving.last.reference_index
    );
    assert_eq!(moving.last.reference_index, n - 1);
    assert_eq!(m_lost, 0, "{m_by:?}");
    assert!(moving.rms[n - 1] <= 0.05, "{}", moving.rms[n - 1]);
}

#[test]
fn points_lost_under_a_passing_occluder_are_re_found_against_the_original_reference() {
    // sparse flat dots (40 % cover, σ 2 px, 25 % contrast), stretched 5 % a frame to 40 %;
    // frame 4 has a flat grey patch over the middle (a passing shadow, a hand)
    let (w, h, n, occluded) = (240, 400, 8, 4);
    let c = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let d = |k: usize| Deformation::uniform_strain(0.0, 0.05 * k as f64, [0.0, 0.0], c);
    let params = sparse_dots(7);
    let reach = d(n).max_displacement(w as f64, h as f64);
    let p = pattern(w, h, &params, reach);
    let patch = (100..140, 180..220);
    let fs: Vec<Image> = (0..=n)
        .map(|k| {
            let mut img = draw(&p, &if k == 0 { identity() } else { d(k) }, w, h);
            if k == occluded {
                let mut data = img.data().to_vec();
                for y in patch.1.clone() {
                    for x in patch.0.clone() {
                        data[y * w + x] = 0.4;
                    }
                }
                img = Image::new(w, h, data).unwrap();
            }
            add_noise(&mut img, NOISE, 300 + k as u64).unwrap();
            img
        })
        .collect();
    let half = ((0.5 * h as f64 - 20.0) / 1.4) as usize;
    let opts = CorrelateOptions {
        roi: Some(Roi {
            x0: 20,
            y0: h / 2 - half,
            x1: w - 20,
            y1: h / 2 + half,
        }),
        ..CorrelateOptions::DEFAULT
    };
    let mut t = Tracker::new(
        &fs[0],
        &opts,
        None,
        ReferenceMode::Incremental,
        AutoLimits::default(),
    )
    .unwrap();
    let mut lost_at_occlusion = 0;
    let mut refound_after = 0;
    let mut last = None;
    for (k, f) in fs.iter().enumerate().skip(1) {
        let r = t.next(f).unwrap();
        let (lost_now, by) = lost(&r);
        println!(
            "frame {k}: {lost_now} interior points lost {by:?}, {} re-found",
            r.refound
        );
        if k < occluded {
            // at most one marginal point (session 20: a sparse-dot subset of frame 3 that the
            // increment loses and whose re-find against the original, with the pre-filter
            // matched to the accumulated 15 % stretch, the consistency pass refuses; it is
            // re-found in frame 4; unmatched, it had been re-found at once, 0.18 px from its
            // neighbours' v); every point is back by the last frame (below)
            assert!(lost_now <= 1, "frame {k}: {by:?}");
        }
        if k == occluded {
            lost_at_occlusion = lost_now;
        }
        if k == occluded + 1 {
            refound_after = r.refound;
        }
        last = Some(r);
    }
    let last = last.unwrap();
    // the occluder took points in its frame, which came back in the next one
    assert!(lost_at_occlusion >= 10, "{lost_at_occlusion}");
    assert!(
        refound_after >= lost_at_occlusion,
        "{refound_after} of {lost_at_occlusion}"
    );
    let (n_lost, by) = lost(&last);
    assert_eq!(n_lost, 0, "{by:?}");
    // and every interior point carries a number within its predicted σ: this low-contrast
    // sparse pattern measures 0.05–0.25 px at 40 % stretch, so the error is judged against σ
    let g = last.field.grid;
    let (mut e2, mut s2, mut m, mut worst_z) = (0.0, 0.0, 0usize, 0.0f64);
    for (q, pt) in last.field.points.iter().enumerate() {
        let (i, j) = (q % g.nx, q / g.nx);
        if i == 0 || j == 0 || i + 1 == g.nx || j + 1 == g.ny {
            continue;
        }
        let (x, y) = g.position_of(q);
        let [u, v] = d(n).displacement(x as f64, y as f64);
        let (du, dv) = (pt.warp.u - u, pt.warp.v - v);
        worst_z = worst_z.max((du / pt.sigma_u).abs().max((dv / pt.sigma_v).abs()));
        e2 += du * du + dv * dv;
        s2 += pt.sigma_u.powi(2) + pt.sigma_v.powi(2);
        m += 1;
    }
    let (rms, pred) = ((e2 / (2 * m) as f64).sqrt(), (s2 / (2 * m) as f64).sqrt());
    println!(
        "last frame: rms error {rms:.4} px, predicted {pred:.4} px, worst |error|/σ {worst_z:.2} over {m} points"
    );
    assert!(
        rms <= 1.5 * pred && worst_z <= 6.0,
        "{rms} {pred} {worst_z}"
    );
}

#[test]
fn stiffener_layer_ramped_to_5x_the_demo_keeps_every_interior_point() {
    // the demo's full-size layer (band 165 px wide, δ 55 px, E_yy 3x e_far at its edge), with
    // e_far ramped to 5x the demo's 0.01 in 12 frames; a 300 x 480 crop across the band
    let (w, h, n) = (300, 480, 12);
    let (yb, band) = (0.5 * (h as f64 - 1.0), 165.0);
    let d = |k: usize| {
        let e_far = 0.05 * k as f64 / n as f64;
        Deformation::BoundaryLayer {
            band_centre_y: yb,
            band_width: band,
            e_band: 0.0,
            e_far,
            peak_ratio: 3.0,
            decay_length: 55.0,
            e_xx: 0.5 * e_far,
            cx: 0.5 * (w as f64 - 1.0),
        }
    };
    let fs = frames(w, h, n, &d);
    // the rows that stay in view (v at the top and bottom edges of the crop, a subset to spare)
    let reach = d(n).displacement(0.0, 0.0)[1].abs();
    let margin = (reach + 12.0).ceil() as usize;
    let opts = CorrelateOptions {
        roi: Some(Roi {
            x0: 30,
            y0: margin,
            x1: w - 30,
            y1: h - margin,
        }),
        ..CorrelateOptions::DEFAULT
    };
    let inc = track_incremental("layer", &fs, &opts, &d);
    let fixed = track(&fs, &opts, ReferenceMode::Fixed, &d);
    let (f_lost, f_by) = lost(&fixed.last);
    println!(
        "layer fixed: lost {f_lost} {f_by:?}, last rms {:.4} px",
        fixed.rms[n - 1]
    );
    // E_yy against the closed form, away from the band's edges (the strain window and the
    // subset straddle the jump of E_yy from 0 to 0.15 within half a window and half a subset)
    let truth = d(n);
    for (name, run) in [("incremental", &inc.last), ("fixed", &fixed.last)] {
        for so in [
            StrainOptions::DEFAULT,
            StrainOptions {
                window: 9,
                order: 2,
                ..StrainOptions::DEFAULT
            },
        ] {
            let keep = (so.window / 2 * opts.step + opts.subset / 2 + 1) as f64;
            let s = compute_strain(&run.field, &so, opts.subset).unwrap();
            let g = run.field.grid;
            let (mut e2, mut e1, mut p2, mut m) = (0.0, 0.0, 0.0, 0usize);
            for (k, st) in s.status.iter().enumerate() {
                let (_, y) = g.position_of(k);
                let edge = ((y as f64 - yb).abs() - 0.5 * band).abs();
                if *st != StrainStatus::Ok || edge < keep {
                    continue;
                }
                let e = s.values[k].eyy - truth.layer_eyy(y as f64).unwrap();
                e2 += e * e;
                e1 += e;
                p2 += s.sigma[k].eyy.powi(2);
                m += 1;
            }
            let (rms, mean, pred) = (
                (e2 / m as f64).sqrt(),
                e1 / m as f64,
                (p2 / m as f64).sqrt(),
            );
            println!(
                "layer {name}: E_yy ({0} x {0}, order {1}) rms error {rms:.2e}, mean {mean:+.1e}, predicted σ {pred:.2e}, {m} points",
                so.window, so.order
            );
            assert!(m > 300, "{m}");
            // the default window: no bias beyond 2e-4, the 2e-3, and (incremental,
            // whose σ is the random walk) no excess over the predicted scatter; the 9 x 9
            // quadratic is printed only: over 56 px it smooths the layer's exponential decay
            // (δ 55 px), a bias of the window, not of the tracking
            if so.window == StrainOptions::DEFAULT.window {
                assert!(mean.abs() <= 2e-4, "layer {name}: E_yy bias {mean}");
                assert!(rms <= 2e-3, "layer {name}: E_yy {rms}");
                if name == "incremental" {
                    assert!(rms <= 1.5 * pred, "layer {name}: {rms} against {pred}");
                }
            }
        }
    }
}
