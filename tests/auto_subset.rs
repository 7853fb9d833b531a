//! `--subset auto` (issue 39): each point's subset the smallest whose predicted σ meets a
//! target, on dense speckle and sparse dots at 0.5–2 % noise (cases of
//! [`common::auto_subset`]). Asserted: at least 99 % of the interior u and v components within
//! 2.576 t of the exact displacement (the 99 % band of an error of σ t), an RMS error of at
//! most t, no reported σ above t, and a median subset no larger than the smallest fixed subset
//! (no growth, the same precision rule) that reaches the same share; stripes stay `no-texture`
//! at every size, and a target no subset can reach leaves its points `no-texture` rather than
//! measured worse. The table over more cases: `cargo bench --bench auto_subset`.

mod common;

use common::auto_subset::{judge, pair, smallest_fixed, SIZE};
use common::coverage::{dense, dots, quantise14};
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::field::Status;
use dicurve::image::Image;

#[test]
fn automatic_subsets_meet_their_target_with_smaller_subsets_than_any_fixed_one() {
    let cases = [
        (dense(), 0.005, 0.02),
        (dense(), 0.02, 0.05),
        (dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5), 0.01, 0.02),
        (
            dots("dots 25 % σ1.5 c15", 0.25, 1.5, 0.3, 0.45),
            0.005,
            0.05,
        ),
    ];
    for (p, noise, t) in cases {
        let (r, d, truth) = pair(&p, noise, 11);
        let a = judge(&r, &d, &truth, &CorrelateOptions::auto(t), t);
        let f = smallest_fixed(&r, &d, &truth, t, a.within);
        eprintln!(
            "{} at {noise}, target {t} px: {a:?}; smallest fixed {:?}",
            p.name,
            f.map(|f| f.0)
        );
        assert!(a.within >= 0.99, "{}: {a:?}", p.name);
        assert!(a.rms_over_t <= 1.0, "{}: {a:?}", p.name);
        assert!(a.worst_sigma_over_t <= 1.0 + 1e-9, "{}: {a:?}", p.name);
        let (side, _) = f.unwrap_or_else(|| panic!("{}: no fixed subset reaches {a:?}", p.name));
        assert!(
            a.median_subset <= side as f64,
            "{}: median {} > {side}",
            p.name,
            a.median_subset
        );
    }
}

#[test]
fn a_target_out_of_reach_leaves_points_no_texture() {
    // dots of contrast 0.15 at 2 % noise: 0.01 px would need subsets beyond 81 px
    let p = dots("dots 25 % σ1.5 c15", 0.25, 1.5, 0.3, 0.45);
    let (r, d, _) = pair(&p, 0.02, 11);
    let c = correlate(&r, &d, &CorrelateOptions::auto(0.01), None, None).unwrap();
    let ok = c.field.valid_count();
    let thin = c
        .field
        .points
        .iter()
        .filter(|q| q.status == Status::NoTexture)
        .count();
    assert!(
        ok * 50 < c.field.points.len(),
        "{ok} of {} ok",
        c.field.points.len()
    );
    assert!(thin * 10 >= 9 * c.field.points.len(), "{thin} no-texture");
    assert!(c
        .field
        .points
        .iter()
        .filter(|q| q.is_ok())
        .all(|q| q.sigma_u <= 0.01 && q.sigma_v <= 0.01));
}

/// Sine stripes of period 9 px along `theta` (rad), moved by (0.3, −0.2) px in the second frame.
fn stripes(theta: f64) -> (Image, Image) {
    let (w, h) = SIZE;
    let (c, s) = (theta.cos(), theta.sin());
    let frame = |du: f64, dv: f64| {
        let data = (0..w * h)
            .map(|k| {
                let q = ((k % w) as f64 - du) * c + ((k / w) as f64 - dv) * s;
                (0.5 + 0.3 * (std::f64::consts::TAU * q / 9.0).sin()) as f32
            })
            .collect();
        let mut img = Image::new(w, h, data).expect("stripes");
        quantise14(&mut img);
        img
    };
    (frame(0.0, 0.0), frame(0.3, -0.2))
}

#[test]
fn stripes_stay_no_texture_at_every_automatic_size() {
    for theta in [0.0, 0.5] {
        let (r, d) = stripes(theta);
        let c = correlate(&r, &d, &CorrelateOptions::auto(0.02), None, None).unwrap();
        let ok = c.field.valid_count();
        assert_eq!(ok, 0, "θ {theta}: {ok} points measured on stripes");
    }
}
