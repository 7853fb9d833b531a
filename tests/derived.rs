//! Derived quantities and strain measures through the strain fit and `field.csv`: exact affine
//! displacement fields (a uniform stretch with a rotation, a simple shear) go through
//! `compute_strain` (5 x 5 cubic fit) and `--fields all`; every column must equal its closed form
//! within 1e-6 at every interior point, for every strain measure.

mod common;

use common::fields::{field_from, ok_point};
use dicurve::field::{Grid, Warp};
use dicurve::output::columns::{field_csv_columns, parse_columns};
use dicurve::strain::{compute_strain, StrainMeasure, StrainOptions};

/// Principal stretches, shear and rotation of `F = R(θ)·[[a, s], [0, b]]` as an affine field.
struct Affine {
    theta_deg: f64,
    a: f64,
    b: f64,
    s: f64,
}

impl Affine {
    fn f(&self) -> [[f64; 2]; 2] {
        let (sn, c) = self.theta_deg.to_radians().sin_cos();
        [
            [c * self.a, c * self.s - sn * self.b],
            [sn * self.a, sn * self.s + c * self.b],
        ]
    }
}

/// The closed forms: per measure, from the principal stretches of `C = FᵀF`.
fn expected(f: [[f64; 2]; 2], m: StrainMeasure) -> [f64; 8] {
    // C and its eigen decomposition by hand
    let c11 = f[0][0] * f[0][0] + f[1][0] * f[1][0];
    let c22 = f[0][1] * f[0][1] + f[1][1] * f[1][1];
    let c12 = f[0][0] * f[0][1] + f[1][0] * f[1][1];
    let mean = 0.5 * (c11 + c22);
    let rad = (0.25 * (c11 - c22).powi(2) + c12 * c12).sqrt();
    let (l1, l2) = ((mean + rad).sqrt(), (mean - rad).sqrt());
    let fun = |l: f64| match m {
        StrainMeasure::Green => 0.5 * (l * l - 1.0),
        StrainMeasure::Engineering => l - 1.0,
        StrainMeasure::Log => l.ln(),
        StrainMeasure::Almansi => 0.5 * (1.0 - 1.0 / (l * l)),
        other => panic!("no closed form for the measure {other:?} in this test"),
    };
    let (e1, e2) = (fun(l1), fun(l2));
    // reference axes: C's eigenvectors; Euler–Almansi: b = FFᵀ's
    let (p11, p22, p12) = if m == StrainMeasure::Almansi {
        (
            f[0][0] * f[0][0] + f[0][1] * f[0][1],
            f[1][0] * f[1][0] + f[1][1] * f[1][1],
            f[0][0] * f[1][0] + f[0][1] * f[1][1],
        )
    } else {
        (c11, c22, c12)
    };
    let th = 0.5 * (2.0 * p12).atan2(p11 - p22);
    let (sn, cs) = th.sin_cos();
    let exx = e1 * cs * cs + e2 * sn * sn;
    let eyy = e1 * sn * sn + e2 * cs * cs;
    let exy = (e1 - e2) * sn * cs;
    let rot = (f[1][0] - f[0][1]).atan2(f[0][0] + f[1][1]).to_degrees();
    let eq = 2.0 / 3f64.sqrt() * (e1 * e1 + e1 * e2 + e2 * e2).sqrt();
    let mut angle = th.to_degrees();
    if angle <= -90.0 {
        angle += 180.0;
    }
    [exx, eyy, exy, e1, e2, rot, eq, angle]
}

#[test]
fn every_column_matches_its_closed_form_for_every_measure() {
    let grid = Grid {
        x0: 20,
        y0: 20,
        step: 7,
        nx: 30,
        ny: 25,
    };
    let cases = [
        (
            "stretch 1.3 x 0.8 rotated 25°",
            Affine {
                theta_deg: 25.0,
                a: 1.3,
                b: 0.8,
                s: 0.0,
            },
        ),
        (
            "simple shear γ 0.4",
            Affine {
                theta_deg: 0.0,
                a: 1.0,
                b: 1.0,
                s: 0.4,
            },
        ),
        (
            "stretch and shear rotated −60°",
            Affine {
                theta_deg: -60.0,
                a: 1.05,
                b: 1.2,
                s: -0.15,
            },
        ),
    ];
    let cols = parse_columns("all").unwrap();
    let names: Vec<&str> = cols.iter().map(|c| c.name()).collect();
    let idx = |n: &str| names.iter().position(|&m| m == n).unwrap();
    let mut worst: f64 = 0.0;
    for (what, a) in &cases {
        let f = a.f();
        // u(x) = (F − I)(x − x_c), exactly affine
        let (xc, yc) = (120.0, 100.0);
        let field = field_from(grid, |x, y| {
            let (dx, dy) = (x - xc, y - yc);
            ok_point(Warp::translation(
                (f[0][0] - 1.0) * dx + f[0][1] * dy,
                f[1][0] * dx + (f[1][1] - 1.0) * dy,
            ))
        });
        for m in StrainMeasure::ALL {
            let opts = StrainOptions {
                measure: m,
                ..StrainOptions::DEFAULT
            };
            let st = compute_strain(&field, &opts, 15).unwrap();
            let text = field_csv_columns(&field, Some(&st), &cols, Some(20.0)).unwrap();
            let want = expected(f, m);
            let mut checked = 0;
            for line in text.lines().skip(1) {
                let v: Vec<&str> = line.split(',').collect();
                let num = |n: &str| v[idx(n)].parse::<f64>().unwrap();
                if v[idx("exx")] == "NaN" {
                    continue; // the grid's outermost row and column (no cubic fit)
                }
                let got = [
                    num("exx"),
                    num("eyy"),
                    num("exy"),
                    num("e1"),
                    num("e2"),
                    num("rotation_deg"),
                    num("eq_strain"),
                    num("angle_deg"),
                ];
                for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                    let err = (g - w).abs();
                    worst = worst.max(err);
                    assert!(
                        err <= 1e-6,
                        "{what}, {}: column {k} {g} against {w}",
                        m.name()
                    );
                }
                // gradient columns and the max shear
                for (n, w) in [
                    ("ux", f[0][0] - 1.0),
                    ("uy", f[0][1]),
                    ("vx", f[1][0]),
                    ("vy", f[1][1] - 1.0),
                    ("max_shear", 0.5 * (want[3] - want[4])),
                ] {
                    assert!((num(n) - w).abs() <= 1e-6, "{what}: {n} {} vs {w}", num(n));
                }
                // mm columns: px over the scale
                assert!((num("x_mm") - num("x_px") / 20.0).abs() < 1e-6);
                assert!((num("u_mm") - num("u_px") / 20.0).abs() < 1e-6);
                checked += 1;
            }
            assert!(checked >= 500, "{what}: only {checked} points checked");
        }
    }
    println!("worst deviation from the closed forms: {worst:.2e}");
}

#[test]
fn principal_angle_is_the_stretch_direction() {
    // a stretch of 1.2 along the direction 30° from +x toward +y: F = Q·diag(1.2, 1)·Qᵀ
    let th = 30f64.to_radians();
    let (s, c) = th.sin_cos();
    let l = 1.2;
    let f = [
        [1.0 + (l - 1.0) * c * c, (l - 1.0) * s * c],
        [(l - 1.0) * s * c, 1.0 + (l - 1.0) * s * s],
    ];
    let g = dicurve::strain::kinematics::Gradient {
        ux: f[0][0] - 1.0,
        uy: f[0][1],
        vx: f[1][0],
        vy: f[1][1] - 1.0,
    };
    for m in StrainMeasure::ALL {
        let d = dicurve::strain::measure::derive(&g, m);
        assert!(
            (d.angle_deg - 30.0).abs() < 1e-9,
            "{}: {}",
            m.name(),
            d.angle_deg
        );
        assert!(d.rotation_deg.abs() < 1e-9);
        assert!(d.e2.abs() < 1e-12);
    }
}

#[test]
fn the_default_columns_column_by_column_are_the_fast_paths_bytes() {
    // a field with NaN points and rows without strain, so every number format is met
    let grid = Grid {
        x0: 20,
        y0: 20,
        step: 7,
        nx: 30,
        ny: 25,
    };
    let mut field = field_from(grid, |x, y| {
        ok_point(Warp::translation(
            1e-3 * x + 2e-4 * (x * y).sqrt(),
            -0.5 + 3e-5 * y * y,
        ))
    });
    for k in [0, 17, 100, 101, 433] {
        field.points[k] = dicurve::field::Point::invalid(dicurve::field::Status::NoTexture);
    }
    let st = compute_strain(&field, &StrainOptions::DEFAULT, 15).unwrap();
    let default = dicurve::output::columns::FieldColumn::DEFAULT;
    for strain in [None, Some(&st)] {
        let slow = field_csv_columns(&field, strain, &default, None).unwrap();
        let fast = dicurve::output::export::field_csv(&field, strain);
        assert_eq!(slow, fast, "strain {}", strain.is_some());
    }
}
