//! The report's preview maps: the map area alone, without a legend panel, scale bar or text. The
//! report draws legends, colour bars and scale bars in HTML and SVG beside them, so their text
//! stays legible at whatever size the page shows the picture.
//!
//! A value map paints the `step x step` square of every grid point with a finite value
//! opaquely with its viridis colour ([`crate::render::strainmap::colour`]) over the colour range
//! (the 1st to 99th percentile, [`crate::render::strainmap::colour_range`], returned with the
//! picture); a status map paints every point's square with its status colour
//! ([`crate::render::statusmap::colour_of`]). Pixels without a point show the reference in grey
//! levels rounded down to a multiple of 8 (`8·⌊255 p / 8⌋`), so that the speckle, which the
//! preview does not need, costs little space in the PNG.

use crate::error::{Error, Result};
use crate::field::{Field, Grid};
use crate::image::Image;
use crate::render::statusmap::colour_of;
use crate::render::strainmap::{colour, colour_range, footprint};

/// The reference in coarse grey, `3 · w · h` bytes.
fn coarse_grey(reference: &Image) -> Vec<u8> {
    let data = reference.data();
    let mut rgb = vec![0u8; 3 * data.len()];
    for (px, &p) in rgb.chunks_exact_mut(3).zip(data) {
        let g = ((f64::from(p) * 255.0).round().clamp(0.0, 255.0) as u8) & !7;
        px.copy_from_slice(&[g, g, g]);
    }
    rgb
}

fn paint(
    rgb: &mut [u8],
    w: usize,
    xs: std::ops::Range<usize>,
    ys: std::ops::Range<usize>,
    c: [u8; 3],
) {
    for y in ys {
        for px in rgb[3 * (y * w + xs.start)..3 * (y * w + xs.end)].chunks_exact_mut(3) {
            px.copy_from_slice(&c);
        }
    }
}

/// A preview picture: width, height, RGB bytes and the colour range (`None` when no value is
/// finite).
pub type ValuePreview = (usize, usize, Vec<u8>, Option<(f64, f64)>);

/// A value map over the reference (module docs).
pub fn value_preview_rgb(reference: &Image, g: &Grid, vals: &[f64]) -> Result<ValuePreview> {
    if vals.len() != g.len() {
        return Err(Error::Mismatch(format!(
            "{} map values for a grid of {} points",
            vals.len(),
            g.len()
        )));
    }
    let (w, h) = (reference.width(), reference.height());
    let mut rgb = coarse_grey(reference);
    let range = colour_range(vals);
    if let Some((lo, hi)) = range {
        for (k, &v) in vals.iter().enumerate() {
            if v.is_finite() {
                let (xs, ys) = footprint(g, k, w, h);
                paint(&mut rgb, w, xs, ys, colour((v - lo) / (hi - lo)));
            }
        }
    }
    Ok((w, h, rgb, range))
}

/// A status map over the reference (module docs): (width, height, bytes).
pub fn status_preview_rgb(reference: &Image, field: &Field) -> Result<(usize, usize, Vec<u8>)> {
    let g = field.grid;
    if field.points.len() != g.len() {
        return Err(Error::Mismatch(format!(
            "{} points on a grid of {} x {}",
            field.points.len(),
            g.nx,
            g.ny
        )));
    }
    let (w, h) = (reference.width(), reference.height());
    let mut rgb = coarse_grey(reference);
    for (k, p) in field.points.iter().enumerate() {
        let (xs, ys) = footprint(&g, k, w, h);
        paint(&mut rgb, w, xs, ys, colour_of(p.status));
    }
    Ok((w, h, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squares_take_the_colour_of_their_value_and_the_rest_is_coarse_grey() {
        let img = Image::new(20, 10, vec![0.5; 200]).unwrap();
        let g = Grid {
            x0: 5,
            y0: 5,
            step: 10,
            nx: 2,
            ny: 1,
        };
        let (w, h, rgb, range) = value_preview_rgb(&img, &g, &[0.0, 1.0]).unwrap();
        assert_eq!((w, h), (20, 10));
        let (lo, hi) = range.unwrap();
        assert!(lo < hi);
        let at = |x: usize, y: usize| {
            [
                rgb[3 * (y * w + x)],
                rgb[3 * (y * w + x) + 1],
                rgb[3 * (y * w + x) + 2],
            ]
        };
        assert_eq!(at(2, 2), colour(0.0));
        assert_eq!(at(15, 7), colour(1.0));
        // a NaN value leaves the coarse grey: round(127.5) = 128 -> 128
        let (_, _, rgb, _) = value_preview_rgb(&img, &g, &[f64::NAN, 1.0]).unwrap();
        assert_eq!(&rgb[..3], &[128, 128, 128]);
        assert!(value_preview_rgb(&img, &g, &[1.0]).is_err());
    }
}
