//! Difference maps of dicurve against OpenCorr's published result on the open-hole CFRP pair
//! (`../shared/real`): writes `docs/real_diff_u.png` and `docs/real_diff_v.png`.
//!
//! One grid point (step 2 px) is a 3 x 3 block. Colour: blue (dicurve − OpenCorr = −0.03 px)
//! through white (0) to red (+0.03 px), clipped; black where either side is not confident
//! (our status not ok or the reference ZNCC < 0.9). A strip on the right shows the fractional
//! part of OpenCorr's displacement (black 0 → white 1) so bias periodic in the sub-pixel
//! position can be told from specimen structure.
//!
//! `cargo run --release --example real_diff_map [REAL_DIR] [OUT_DIR]`

#[path = "../tests/common/real.rs"]
mod real;

use dicurve::correlate::{correlate, make_grid};
use dicurve::image::DepthOverride;
use dicurve::io::read_frame;
use std::path::PathBuf;

const SCALE: u32 = 3;
const RANGE: f64 = 0.03;

fn colour(d: f64) -> [u8; 3] {
    let t = (d / RANGE).clamp(-1.0, 1.0);
    let fade = |t: f64| (255.0 * (1.0 - t.abs())).round() as u8;
    if t >= 0.0 {
        [255, fade(t), fade(t)]
    } else {
        [fade(t), fade(t), 255]
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = PathBuf::from(
        args.get(1)
            .cloned()
            .unwrap_or_else(|| real::REAL_DIR.into()),
    );
    let out = PathBuf::from(
        args.get(2)
            .cloned()
            .unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/docs").into()),
    );
    let r = read_frame(&dir.join(real::REFERENCE_FRAME), DepthOverride::Auto).unwrap();
    let d = read_frame(&dir.join(real::DEFORMED_FRAME), DepthOverride::Auto).unwrap();
    let opts = real::options();
    let grid = make_grid(r.image.width(), r.image.height(), &opts).unwrap();
    let c = correlate(&r.image, &d.image, &opts, None, None).unwrap();
    // (du, dv, ref u, ref v) per grid point; None where not comparable
    let mut diff: Vec<Option<[f64; 4]>> = vec![None; grid.len()];
    for q in real::read_reference(&dir.join(real::OPENCORR_CSV)) {
        let k = (q.y - grid.y0) / grid.step * grid.nx + (q.x - grid.x0) / grid.step;
        let p = c.field.points[k];
        if p.is_ok() && q.zncc >= 0.9 {
            diff[k] = Some([p.warp.u - q.u, p.warp.v - q.v, q.u, q.v]);
        }
    }
    std::fs::create_dir_all(&out).unwrap();
    let strip = 12u32;
    for (comp, name) in [(0usize, "u"), (1, "v")] {
        let (w, h) = (grid.nx as u32 * SCALE, grid.ny as u32 * SCALE);
        let mut img = image::RgbImage::new(w + 2 * strip, h);
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                let k = j * grid.nx + i;
                let (px, fr) = match diff[k] {
                    Some(d) => {
                        let f = d[comp + 2] - d[comp + 2].floor();
                        (colour(d[comp]), Some((255.0 * f).round() as u8))
                    }
                    None => ([0, 0, 0], None),
                };
                for a in 0..SCALE {
                    for b in 0..SCALE {
                        img.put_pixel(i as u32 * SCALE + a, j as u32 * SCALE + b, image::Rgb(px));
                    }
                }
                // fractional part of the reference displacement along the row's centre column
                if i == grid.nx / 2 {
                    let g = fr.map_or([0, 0, 80], |f| [f, f, f]);
                    for a in strip..2 * strip {
                        for b in 0..SCALE {
                            img.put_pixel(w + a, j as u32 * SCALE + b, image::Rgb(g));
                        }
                    }
                }
            }
        }
        let path = out.join(format!("real_diff_{name}.png"));
        img.save(&path).unwrap();
        let vals: Vec<f64> = diff.iter().flatten().map(|d| d[comp]).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        println!(
            "{}: {} points, mean d{name} {mean:+.5} px",
            path.display(),
            vals.len()
        );
        // mean difference against the fractional part of the reference displacement: a
        // systematic curve here is interpolation bias (of either engine)
        let mut bins: Vec<Vec<f64>> = vec![Vec::new(); 10];
        for d in diff.iter().flatten() {
            let f = d[comp + 2] - d[comp + 2].floor();
            bins[((f * 10.0) as usize).min(9)].push(d[comp]);
        }
        let row: Vec<String> = bins
            .iter_mut()
            .enumerate()
            .map(|(b, v)| {
                v.sort_by(f64::total_cmp);
                match v.get(v.len() / 2) {
                    Some(m) => format!("{:.1}: {m:+.4} ({})", b as f64 / 10.0, v.len()),
                    None => format!("{:.1}: -", b as f64 / 10.0),
                }
            })
            .collect();
        println!("median d{name} by fractional {name}: {}", row.join(", "));
    }
}
