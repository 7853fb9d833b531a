//! Curvature along the arc, κ(s), and segment means, against side views of known κ(s): straight
//! stiffener segments joined by arcs (piecewise-constant κ) and a clothoid (linear κ), 22 px
//! strip, 1375 px arc, 1 % noise, 14-bit quantisation.

mod common;

use common::frames::to_14_bit;
use dicurve::curvature::{
    leaving_sense, measure_side_view, segment_means, Curvature, CurvatureOptions, SegmentKind,
    DEFAULT_KAPPA_WINDOW_PX,
};
use dicurve::image::Image;
use dicurve::synth::{add_noise, render_side_view, KappaPiece, SideViewParams};

fn noisy(p: &SideViewParams, seed: u64) -> Image {
    let mut img = render_side_view(p).unwrap();
    add_noise(&mut img, 0.01, seed).unwrap();
    to_14_bit(&img)
}

/// Arcs of curvature `a`, `b`, `a` joined by two 200 px straight stiffeners (at 250–450 and
/// 750–950 px from the clamp).
fn stiffened(a: f64, b: f64) -> SideViewParams {
    SideViewParams {
        kappa_pieces: vec![
            KappaPiece::constant(250.0, a),
            KappaPiece::constant(200.0, 0.0),
            KappaPiece::constant(300.0, b),
            KappaPiece::constant(200.0, 0.0),
            KappaPiece::constant(425.0, a),
        ],
        ..Default::default()
    }
}

const STIFFENERS: [[f64; 2]; 2] = [[250.0, 450.0], [750.0, 950.0]];
const JOINTS: [f64; 4] = [250.0, 450.0, 750.0, 950.0];

/// −1 for a strip leaving its clamp toward −x, whose κ dicurve reads mirrored, else +1.
fn mirror(p: &SideViewParams) -> f64 {
    let t = p.truth().unwrap();
    leaving_sense([t.root_angle.cos(), -t.root_angle.sin()])
}

/// The true κ at arc length `s`, signed as dicurve signs it.
fn truth_at(p: &SideViewParams, s: f64) -> f64 {
    p.kappa_at(s) * mirror(p)
}

/// RMS of the κ(s) error over the points farther than `keep_off` from every joint, and the RMS
/// of the truth there.
fn profile_error(m: &Curvature, p: &SideViewParams, joints: &[f64], keep_off: f64) -> (f64, f64) {
    let (mut e2, mut t2, mut n) = (0.0, 0.0, 0usize);
    let sense = mirror(p);
    for (&k, &s) in m.kappa_profile_per_px.iter().zip(&m.arc_px) {
        if joints.iter().any(|j| (s - j).abs() < keep_off) {
            continue;
        }
        let truth = p.kappa_at(s) * sense;
        assert!(k.is_finite(), "κ(s) missing at s = {s}");
        e2 += (k - truth).powi(2);
        t2 += truth * truth;
        n += 1;
    }
    assert!(n > 300, "only {n} points away from the joints");
    ((e2 / n as f64).sqrt(), (t2 / n as f64).sqrt())
}

/// Where the measured κ(s) crosses half-way between `before` and `after` nearest `joint`.
fn crossing(m: &Curvature, joint: f64, before: f64, after: f64) -> f64 {
    let mid = 0.5 * (before + after);
    let mut best = f64::NAN;
    for i in 1..m.arc_px.len() {
        let (k0, k1) = (m.kappa_profile_per_px[i - 1], m.kappa_profile_per_px[i]);
        if (k0 - mid) * (k1 - mid) <= 0.0 && k0 != k1 {
            let (s0, s1) = (m.arc_px[i - 1], m.arc_px[i]);
            let s = s0 + (mid - k0) / (k1 - k0) * (s1 - s0);
            if best.is_nan() || (s - joint).abs() < (best - joint).abs() {
                best = s;
            }
        }
    }
    best
}

#[test]
fn stiffened_strip_profile_joints_and_segment_means() {
    let w = DEFAULT_KAPPA_WINDOW_PX;
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    // both bending senses, clamp on the left and on the right
    for (i, (a, b, angle)) in [
        (1.0 / 500.0, 1.0 / 350.0, None),
        (-1.0 / 500.0, -1.0 / 350.0, None),
        (1.0 / 600.0, 1.0 / 400.0, Some(180.0)),
        (-1.0 / 600.0, -1.0 / 400.0, Some(180.0)),
    ]
    .into_iter()
    .enumerate()
    {
        let p = SideViewParams {
            root_angle_deg: angle,
            ..stiffened(a, b)
        };
        let m = measure_side_view(&noisy(&p, 40 + i as u64), &CurvatureOptions::default())
            .unwrap_or_else(|e| panic!("case {i}: {e}"));
        let sign = mirror(&p);
        // κ(s) away from the joints
        let (rms, truth_rms) = profile_error(&m, &p, &JOINTS, 0.5 * w + 2.0);
        let rel = rms / truth_rms;
        // the joints, from the half-way crossings
        let levels = [(a, 0.0), (0.0, b), (b, 0.0), (0.0, a)];
        let mut joint_err: f64 = 0.0;
        for (j, &(k0, k1)) in JOINTS.iter().zip(&levels) {
            let s = crossing(&m, *j, k0 * sign, k1 * sign);
            assert!(
                s.is_finite(),
                "case {i}: no crossing near the joint at {j} px"
            );
            joint_err = joint_err.max((s - j).abs());
        }
        // segment means
        let segs = segment_means(&m, &STIFFENERS).unwrap();
        let kinds: Vec<SegmentKind> = segs.iter().map(|s| s.kind).collect();
        assert_eq!(
            kinds,
            [
                SegmentKind::Between,
                SegmentKind::Stiffener,
                SegmentKind::Between,
                SegmentKind::Stiffener,
                SegmentKind::Between
            ]
        );
        let expect = [a, 0.0, b, 0.0, a];
        let mut seg_err: f64 = 0.0;
        for (sg, &e) in segs.iter().zip(&expect) {
            let k = sg
                .kappa_per_px
                .unwrap_or_else(|| panic!("case {i}: {sg:?}"));
            // relative to the segment's own κ, or to the neighbouring arcs' for a stiffener
            let scale = if e == 0.0 { a.abs() } else { e.abs() };
            seg_err = seg_err.max((k - e * sign).abs() / scale);
        }
        println!(
            "case {i}: κ(s) rms err {:.2} % of rms κ ({rms:.2e} /px), worst joint {joint_err:.1} px, worst segment {:.2} %",
            100.0 * rel,
            100.0 * seg_err
        );
        assert!(rel <= 0.03, "case {i}: κ(s) rms error {rel}");
        assert!(joint_err <= w, "case {i}: joint {joint_err} px off");
        assert!(seg_err <= 0.02, "case {i}: segment mean off by {seg_err}");
        worst = (
            worst.0.max(rel),
            worst.1.max(joint_err),
            worst.2.max(seg_err),
        );
    }
    println!(
        "worst: κ(s) {:.2} %, joint {:.1} px (window {w} px), segment {:.2} %",
        100.0 * worst.0,
        worst.1,
        100.0 * worst.2
    );
}

#[test]
fn clothoid_profile_follows_linear_kappa() {
    // κ from 1/3000 at the root to 1/300 at the free end, both senses
    for (i, sign) in [1.0, -1.0].into_iter().enumerate() {
        let (k0, k1) = (sign / 3000.0, sign / 300.0);
        let p = SideViewParams {
            kappa_pieces: vec![KappaPiece {
                length: 1375.0,
                kappa_start: k0,
                kappa_end: k1,
            }],
            ..Default::default()
        };
        let m = measure_side_view(&noisy(&p, 60 + i as u64), &CurvatureOptions::default()).unwrap();
        let (rms, truth_rms) = profile_error(&m, &p, &[], 0.0);
        println!(
            "clothoid {sign:+}: κ(s) rms err {:.2} % of rms κ ({rms:.2e} /px)",
            100.0 * rms / truth_rms
        );
        assert!(
            rms / truth_rms <= 0.03,
            "κ(s) rms error {}",
            rms / truth_rms
        );
        // one segment: the whole strip, a mean of κ over it
        let segs = segment_means(&m, &[]).unwrap();
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].kind, SegmentKind::Between);
        assert!(segs[0].kappa_per_px.unwrap().signum() == truth_at(&p, 700.0).signum());
    }
}

#[test]
fn circular_arc_profile_is_flat_at_the_arc_curvature() {
    for (i, r) in [400.0, -2000.0].into_iter().enumerate() {
        let p = SideViewParams {
            curvature: 1.0 / r,
            ..Default::default()
        };
        let m = measure_side_view(&noisy(&p, 80 + i as u64), &CurvatureOptions::default()).unwrap();
        let (rms, truth_rms) = profile_error(&m, &p, &[], 0.0);
        println!(
            "arc R {r}: κ(s) rms err {:.2} % ({rms:.2e} /px)",
            100.0 * rms / truth_rms
        );
        assert!(rms / truth_rms <= 0.03);
        // the profile's mean agrees with the chord/dome curvature
        let mean: f64 =
            m.kappa_profile_per_px.iter().sum::<f64>() / m.kappa_profile_per_px.len() as f64;
        assert!(
            (mean - m.curvature_per_px).abs() <= 0.005 * m.curvature_per_px.abs(),
            "mean κ(s) {mean} vs chord/dome {}",
            m.curvature_per_px
        );
    }
}

#[test]
fn segment_means_reject_disordered_stiffeners() {
    let p = stiffened(1.0 / 500.0, 1.0 / 350.0);
    let m = measure_side_view(&noisy(&p, 5), &CurvatureOptions::default()).unwrap();
    for bad in [
        vec![[450.0, 250.0]],
        vec![[250.0, 450.0], [400.0, 600.0]],
        vec![[-10.0, 100.0]],
        vec![[f64::NAN, 100.0]],
    ] {
        assert!(segment_means(&m, &bad).is_err(), "{bad:?} accepted");
    }
    // a stiffener past the free end gets a note, not a number
    let segs = segment_means(&m, &[[250.0, 450.0], [2000.0, 2100.0]]).unwrap();
    let last = segs.last().unwrap();
    assert_eq!(last.kind, SegmentKind::Stiffener);
    assert!(last.kappa_per_px.is_none() && last.note.is_some());
    // a window that is not a positive length is refused
    let opts = CurvatureOptions {
        kappa_window_px: 0.0,
        ..Default::default()
    };
    assert!(measure_side_view(&noisy(&p, 5), &opts).is_err());
}
