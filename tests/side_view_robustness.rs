//! Side views as real cameras give them: uneven lighting (a 30 % brightness gradient across the
//! frame), out-of-focus blur (σ 2 px), a thin wire crossing the background, and 8-bit JPEG
//! files. The curvature (chord/dome and circle fit) must stay within 0.5 % of the truth with the
//! right sign; 1 % noise throughout.

mod common;

use common::frames::to_14_bit;
use dicurve::curvature::{measure_side_view, CurvatureOptions};
use dicurve::image::{quantise, DepthOverride, Image};
use dicurve::synth::{add_noise, render_side_view, SideViewParams, Wire};

fn noisy(p: &SideViewParams, seed: u64) -> Image {
    let mut img = render_side_view(p).unwrap();
    add_noise(&mut img, 0.01, seed).unwrap();
    img
}

/// The frame as an 8-bit JPEG file of `quality`, decoded the way `dicurve` reads files.
fn through_jpeg(img: &Image, quality: u8) -> Image {
    let st = quantise(img, 8, false).unwrap();
    let bytes: Vec<u8> = st.words.iter().map(|&w| w as u8).collect();
    let gray = image::GrayImage::from_raw(img.width() as u32, img.height() as u32, bytes).unwrap();
    let mut file = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut file, quality);
    gray.write_with_encoder(enc).unwrap();
    dicurve::image::decode("side.jpg", &file, DepthOverride::Auto)
        .unwrap()
        .image
}

/// The curvature of every case within `tol` of the truth, sign right; returns the worst error.
fn check(name: &str, p: &SideViewParams, img: &Image, tol: f64) -> f64 {
    let t = p.truth().unwrap();
    let m = measure_side_view(img, &CurvatureOptions::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let k = 1.0 / t.chord_dome_radius;
    let e_cd = (m.curvature_per_px - k).abs() / k.abs();
    let e_c = (m.circle.curvature_per_px - k).abs() / k.abs();
    println!(
        "{name:<34} chord/dome {:+.4} %, circle {:+.4} %",
        100.0 * (m.curvature_per_px - k) / k.abs(),
        100.0 * (m.circle.curvature_per_px - k) / k.abs()
    );
    assert_eq!(m.curvature_per_px.signum(), k.signum(), "{name}: sign");
    assert_eq!(
        m.circle.curvature_per_px.signum(),
        k.signum(),
        "{name}: sign"
    );
    assert!(e_cd <= tol, "{name}: chord/dome κ off by {e_cd}");
    assert!(e_c <= tol, "{name}: circle κ off by {e_c}");
    e_cd.max(e_c)
}

/// The first and last rows holding strip or clamp (brighter than half-way), px.
fn bright_rows(img: &Image) -> (f64, f64) {
    let rows: Vec<usize> = (0..img.height())
        .filter(|&j| (0..img.width()).any(|i| img.get(i, j).unwrap() > 0.35))
        .collect();
    (rows[0] as f64, rows[rows.len() - 1] as f64)
}

/// Both senses at two radii.
fn strips() -> Vec<(String, SideViewParams)> {
    [400.0, -400.0, 2000.0, -2000.0]
        .into_iter()
        .map(|r| {
            (
                format!("R {r}"),
                SideViewParams {
                    curvature: 1.0 / r,
                    ..Default::default()
                },
            )
        })
        .collect()
}

#[test]
fn uneven_lighting_30_percent_across_the_frame() {
    let mut worst: f64 = 0.0;
    for (i, (name, base)) in strips().into_iter().enumerate() {
        for angle in [0.0, 90.0, 135.0] {
            let p = SideViewParams {
                illumination_gradient: 0.3,
                illumination_angle_deg: angle,
                ..base.clone()
            };
            let img = to_14_bit(&noisy(&p, 100 + i as u64));
            worst = worst.max(check(
                &format!("{name}, gradient at {angle}°"),
                &p,
                &img,
                0.005,
            ));
        }
    }
    println!("worst {:.4} %", 100.0 * worst);
}

#[test]
fn out_of_focus_blur_sigma_2_px() {
    let mut worst: f64 = 0.0;
    for (i, (name, base)) in strips().into_iter().enumerate() {
        let p = SideViewParams {
            edge_blur: 2.0,
            ..base
        };
        let img = to_14_bit(&noisy(&p, 200 + i as u64));
        worst = worst.max(check(&format!("{name}, blur σ 2 px"), &p, &img, 0.005));
    }
    println!("worst {:.4} %", 100.0 * worst);
}

#[test]
fn thin_wire_across_the_background() {
    let mut worst: f64 = 0.0;
    for (i, (name, base)) in strips().into_iter().enumerate() {
        let t = base.truth().unwrap();
        // a bright lead from the clamp down out of the frame; a dark and a bright wire across
        // the frame, 60 px clear of the strip (below it, or above it when there is more room
        // there); a bright wire from the top to the bottom of the frame, behind the strip
        let (y0, y1) = bright_rows(&render_side_view(&base).unwrap());
        let (y_clear, side) = if 1224.0 - y1 > y0 {
            (y1 + 60.0, 1.0)
        } else {
            (y0 - 60.0, -1.0)
        };
        let wires = [
            (
                "lead from the clamp",
                Wire {
                    from: [t.root[0] - 60.0, t.root[1]],
                    to: [t.root[0] - 200.0, 1300.0],
                    width: 3.0,
                    level: 0.6,
                },
            ),
            (
                "bright wire across",
                Wire {
                    from: [-10.0, y_clear + side * 20.0],
                    to: [1640.0, y_clear + side * 120.0],
                    width: 2.5,
                    level: 0.7,
                },
            ),
            (
                "bright wire behind the strip",
                Wire {
                    from: [700.0, -10.0],
                    to: [900.0, 1240.0],
                    width: 3.0,
                    level: 0.6,
                },
            ),
            (
                "dark wire across",
                Wire {
                    from: [-10.0, y_clear + side * 20.0],
                    to: [1640.0, y_clear + side * 120.0],
                    width: 4.0,
                    level: 0.0,
                },
            ),
        ];
        for (j, (what, wire)) in wires.into_iter().enumerate() {
            let p = SideViewParams {
                wire: Some(wire),
                ..base.clone()
            };
            let img = to_14_bit(&noisy(&p, 300 + 10 * i as u64 + j as u64));
            worst = worst.max(check(&format!("{name}, {what}"), &p, &img, 0.005));
        }
    }
    println!("worst {:.4} %", 100.0 * worst);
}

#[test]
fn eight_bit_jpeg_files() {
    let mut worst: f64 = 0.0;
    for (i, (name, p)) in strips().into_iter().enumerate() {
        for quality in [90, 75] {
            let img = through_jpeg(&noisy(&p, 400 + i as u64), quality);
            worst = worst.max(check(
                &format!("{name}, JPEG quality {quality}"),
                &p,
                &img,
                0.005,
            ));
        }
    }
    println!("worst {:.4} %", 100.0 * worst);
}

#[test]
fn everything_at_once() {
    // gradient, blur, a lead from the clamp and a JPEG file together
    for (i, (name, base)) in strips().into_iter().enumerate() {
        let t = base.truth().unwrap();
        let p = SideViewParams {
            illumination_gradient: 0.3,
            illumination_angle_deg: 45.0,
            edge_blur: 2.0,
            wire: Some(Wire {
                from: [t.root[0] - 60.0, t.root[1]],
                to: [t.root[0] - 200.0, 1223.0],
                width: 3.0,
                level: 0.6,
            }),
            ..base
        };
        let img = through_jpeg(&noisy(&p, 500 + i as u64), 90);
        check(&format!("{name}, all at once"), &p, &img, 0.005);
    }
}
