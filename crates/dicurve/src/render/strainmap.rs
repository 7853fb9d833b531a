//! PNG strain maps: one strain component (or any per-point value, [`value_map_rgb`]) as a colour
//! map over the grey reference image.
//!
//! The reference is drawn in grey (`round(255 · p)`, clipped). Each grid point with ok strain
//! paints the `step x step` square centred on it with the colour of its value (viridis-like
//! ramp, 65 % opaque over the grey); invalid points leave the reference visible. The colour
//! range is the 1st to 99th percentile of the valid values. A panel on the right holds the
//! colour bar with its title (`EXX` etc.: strain dimensionless, as everywhere in dicurve;
//! Green–Lagrange by default, tensor shear) and ticks at round values (steps of 1, 2 or 5 x 10^k,
//! [`crate::render::axis::linear_ticks`], each at its value's place on the bar); with a known scale (px/mm) a white scale bar with its length in mm
//! is drawn in the bottom-left corner. Text uses the built-in bitmap font ([`crate::render::font`]).

use crate::error::{Error, Result};
use crate::field::Grid;
use crate::image::encode::encode_rgb_png;
use crate::image::Image;
use crate::render::font::{draw_text, text_height, text_width};
use crate::strain::kinematics::GreenLagrange;
use crate::strain::{StrainField, StrainStatus};

/// A strain component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StrainComponent {
    /// `E_xx`, normal strain along x.
    Exx,
    /// `E_yy`, normal strain along y.
    Eyy,
    /// `E_xy`, tensor shear.
    Exy,
}

impl StrainComponent {
    /// The three components, in the order `exx`, `eyy`, `exy`.
    pub const ALL: [StrainComponent; 3] = [
        StrainComponent::Exx,
        StrainComponent::Eyy,
        StrainComponent::Exy,
    ];
    /// Lower-case name (`"exx"`, `"eyy"`, `"exy"`); the map's file is `<name>.png`.
    pub fn name(self) -> &'static str {
        match self {
            StrainComponent::Exx => "exx",
            StrainComponent::Eyy => "eyy",
            StrainComponent::Exy => "exy",
        }
    }
    fn title(self) -> &'static str {
        match self {
            StrainComponent::Exx => "EXX",
            StrainComponent::Eyy => "EYY",
            StrainComponent::Exy => "EXY",
        }
    }
    /// This component of `e` (dimensionless).
    pub fn of(self, e: &GreenLagrange) -> f64 {
        match self {
            StrainComponent::Exx => e.exx,
            StrainComponent::Eyy => e.eyy,
            StrainComponent::Exy => e.exy,
        }
    }
}

/// Colour of `t` in [0, 1] on the viridis map (perceptually uniform, readable in grey and by
/// colour-blind readers; `colorous`); NaN is the low end.
pub fn colour(t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = colorous::VIRIDIS.eval_continuous(t);
    [c.r, c.g, c.b]
}

/// The 1st and 99th percentile of the finite values, widened when (nearly) equal; None if none.
pub(crate) fn colour_range(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    // order statistics by selection (linear time), the same values a full sort gives
    let mut at = |q: f64| {
        let k = ((v.len() - 1) as f64 * q).round() as usize;
        *v.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let (mut lo, mut hi) = (at(0.01), at(0.99));
    if hi - lo < 1e-9 {
        let d = (0.1 * lo.abs()).max(1e-6);
        lo -= d;
        hi += d;
    }
    Some((lo, hi))
}

/// Paints the pixels of `x x y` (clipped to the buffer) with `c`.
pub(crate) fn fill(
    rgb: &mut [u8],
    w: usize,
    x: std::ops::Range<usize>,
    y: std::ops::Range<usize>,
    c: [u8; 3],
) {
    let h = rgb.len() / (3 * w.max(1));
    for py in y.start.min(h)..y.end.min(h) {
        for px in x.start.min(w)..x.end.min(w) {
            let k = 3 * (py * w + px);
            rgb[k..k + 3].copy_from_slice(&c);
        }
    }
}

const PANEL: usize = 170;
const SCALE: usize = 2;
const WHITE: [u8; 3] = [255, 255, 255];
const BLACK: [u8; 3] = [0, 0, 0];

/// The map as RGB bytes; returns (width, height, bytes).
pub fn strain_map_rgb(
    reference: &Image,
    strain: &StrainField,
    component: StrainComponent,
    px_per_mm: Option<f64>,
) -> Result<(usize, usize, Vec<u8>)> {
    strain_map_rgb_on(MapBase::Reference(reference), strain, component, px_per_mm)
}

/// Where a map is drawn: over the reference at the grid points, or over the deformed frame at
/// the points' deformed positions `(x + u, y + v)` (rounded to the pixel), where the material
/// is in that frame.
#[derive(Clone, Copy)]
pub enum MapBase<'a> {
    /// The reference frame.
    Reference(&'a Image),
    /// The deformed frame and the field that carries the points there.
    Deformed {
        /// The deformed frame.
        image: &'a Image,
        /// The displacement field (on the strain's grid).
        field: &'a crate::field::Field,
    },
}

/// [`strain_map_rgb`] over the reference or over the deformed frame ([`MapBase`]).
pub(crate) fn strain_map_rgb_on(
    base: MapBase,
    strain: &StrainField,
    component: StrainComponent,
    px_per_mm: Option<f64>,
) -> Result<(usize, usize, Vec<u8>)> {
    let g = strain.grid;
    if strain.values.len() != g.len() || strain.status.len() != g.len() {
        return Err(Error::Mismatch(
            "strain arrays do not match the grid".into(),
        ));
    }
    let vals: Vec<f64> = (0..g.len())
        .map(|k| {
            if strain.status[k] == StrainStatus::Ok {
                component.of(&strain.values[k])
            } else {
                f64::NAN
            }
        })
        .collect();
    let (image, shifts) = match base {
        MapBase::Reference(img) => (img, None),
        MapBase::Deformed { image, field } => {
            if field.grid != g {
                return Err(Error::Mismatch(
                    "the field and the strain are on different grids".into(),
                ));
            }
            let s: Vec<[f64; 2]> = field
                .points
                .iter()
                .map(|p| {
                    if p.is_ok() {
                        [p.warp.u, p.warp.v]
                    } else {
                        [f64::NAN, f64::NAN]
                    }
                })
                .collect();
            (image, Some(s))
        }
    };
    value_map_rgb_shifted(
        image,
        &g,
        &vals,
        shifts.as_deref(),
        component.title(),
        1.0,
        px_per_mm,
    )
}

/// A map of any per-point value (NaN: none) drawn the same way as a strain map: the colour
/// bar titled `title`, its labels the values times `label_factor` (1 for a value in its own
/// unit). Returns (width, height, bytes).
pub(crate) fn value_map_rgb(
    reference: &Image,
    g: &Grid,
    vals: &[f64],
    title: &str,
    label_factor: f64,
    px_per_mm: Option<f64>,
) -> Result<(usize, usize, Vec<u8>)> {
    value_map_rgb_shifted(reference, g, vals, None, title, label_factor, px_per_mm)
}

/// [`value_map_rgb`] with each point's square moved by `shifts[k]` (px; a point with a
/// non-finite shift is not drawn).
fn value_map_rgb_shifted(
    reference: &Image,
    g: &Grid,
    vals: &[f64],
    shifts: Option<&[[f64; 2]]>,
    title: &str,
    label_factor: f64,
    px_per_mm: Option<f64>,
) -> Result<(usize, usize, Vec<u8>)> {
    if vals.len() != g.len() || shifts.is_some_and(|s| s.len() != g.len()) {
        return Err(Error::Mismatch(format!(
            "{} map values for a grid of {} points",
            vals.len(),
            g.len()
        )));
    }
    let (iw, ih) = (reference.width(), reference.height());
    let g = *g;
    let w = iw + PANEL;
    let h = ih.max(260);
    let mut rgb = grey_canvas(reference, w, h);
    let range = colour_range(vals);
    if let Some((lo, hi)) = range {
        for (k, &v) in vals.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let c = colour((v - lo) / (hi - lo));
            let (xs, ys) = match shifts {
                None => footprint(&g, k, iw, ih),
                Some(s) => match shifted_footprint(&g, k, s[k], iw, ih) {
                    Some(f) => f,
                    None => continue,
                },
            };
            let (x0, x1) = (xs.start, xs.end);
            // 35 % image, 65 % colour, rounded half up, in integers
            let c65 = c.map(|v| 65 * u32::from(v) + 50);
            for y in ys {
                for px in rgb[3 * (y * w + x0)..3 * (y * w + x1)].chunks_exact_mut(3) {
                    for (a, &cc) in px.iter_mut().zip(&c65) {
                        *a = ((35 * u32::from(*a) + cc) / 100) as u8;
                    }
                }
            }
        }
    }
    // colour bar panel
    let bx = iw + 16;
    let (by0, by1) = (40, h - 30);
    draw_text(&mut rgb, w, h, (iw + 10, 12), title, SCALE, WHITE);
    match range {
        Some((lo, hi)) => {
            let n = by1 - by0;
            for y in by0..by1 {
                let t = 1.0 - (y - by0) as f64 / (n - 1).max(1) as f64;
                fill(&mut rgb, w, bx..bx + 20, y..y + 1, colour(t));
            }
            let (a, b) = (label_factor * lo, label_factor * hi);
            let eps = 1e-9 * (b - a).abs();
            let ticks = crate::render::axis::linear_ticks(a.min(b), a.max(b)).2;
            for v in ticks
                .into_iter()
                .filter(|v| *v >= a.min(b) - eps && *v <= a.max(b) + eps)
            {
                let t = if b != a { (v - a) / (b - a) } else { 0.5 };
                let y = by1 - 1 - ((n - 1) as f64 * t).round() as usize;
                fill(&mut rgb, w, bx + 20..bx + 26, y..y + 1, WHITE);
                let label = crate::render::axis::linear_label(v);
                let ty = y.saturating_sub(text_height(SCALE) / 2);
                draw_text(&mut rgb, w, h, (bx + 30, ty), &label, SCALE, WHITE);
            }
        }
        None => draw_text(&mut rgb, w, h, (bx, by0), "-", SCALE, WHITE),
    }
    draw_scale_bar(&mut rgb, w, h, (iw, ih), px_per_mm);
    Ok((w, h, rgb))
}

/// A `w x h` RGB canvas of dark grey (40) with the reference drawn in grey in its top-left
/// corner (`round(255 · p)`, clipped).
pub(crate) fn grey_canvas(reference: &Image, w: usize, h: usize) -> Vec<u8> {
    let ih = reference.height();
    let mut rgb = vec![40u8; 3 * w * h];
    for (y, line) in rgb.chunks_exact_mut(3 * w).take(ih).enumerate() {
        for (px, &p) in line.chunks_exact_mut(3).zip(reference.row(y)) {
            // round half up; the cast saturates, so out-of-range values clamp to 0 or 255
            let v = (f64::from(p) * 255.0 + 0.5) as u8;
            px.copy_from_slice(&[v, v, v]);
        }
    }
    rgb
}

/// The pixels grid point `k` paints: the `step x step` square centred on its position (an even
/// step has the extra pixel left of and above the centre), clipped to the `iw x ih` image.
pub(crate) fn footprint(
    g: &Grid,
    k: usize,
    iw: usize,
    ih: usize,
) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
    let half = g.step / 2;
    let (cx, cy) = g.position_of(k);
    let x0 = cx.saturating_sub(half).min(iw);
    let y0 = cy.saturating_sub(half).min(ih);
    let x1 = (cx + g.step - half).min(iw).max(x0);
    let y1 = (cy + g.step - half).min(ih).max(y0);
    (x0..x1, y0..y1)
}

/// The `step x step` square of point k moved by `shift` (rounded), clipped to the image; `None`
/// when the shift is not finite.
fn shifted_footprint(
    g: &Grid,
    k: usize,
    shift: [f64; 2],
    iw: usize,
    ih: usize,
) -> Option<(std::ops::Range<usize>, std::ops::Range<usize>)> {
    if !(shift[0].is_finite() && shift[1].is_finite()) {
        return None;
    }
    let half = (g.step / 2) as i64;
    let (cx, cy) = g.position_of(k);
    let cx = cx as i64 + shift[0].round() as i64;
    let cy = cy as i64 + shift[1].round() as i64;
    let step = g.step as i64;
    let clip = |v: i64, n: usize| v.clamp(0, n as i64) as usize;
    let (x0, x1) = (clip(cx - half, iw), clip(cx - half + step, iw));
    let (y0, y1) = (clip(cy - half, ih), clip(cy - half + step, ih));
    Some((x0..x1, y0..y1))
}

/// With a known scale (px/mm), a white bar of a round length in mm and its label in the
/// bottom-left corner of the `iw x ih` image inside the `w x h` buffer.
fn draw_scale_bar(
    rgb: &mut [u8],
    w: usize,
    h: usize,
    (iw, ih): (usize, usize),
    px_per_mm: Option<f64>,
) {
    if let Some(ppm) = px_per_mm.filter(|s| *s > 0.0 && s.is_finite()) {
        let target = iw as f64 / 5.0 / ppm;
        let p10 = 10f64.powf(target.log10().floor());
        let nice = [5.0, 2.0, 1.0]
            .iter()
            .map(|m| m * p10)
            .find(|&v| v <= target)
            .unwrap_or(p10);
        let len = (nice * ppm).round() as usize;
        if len >= 4 && len + 20 < iw && ih > 40 {
            let (x0, y0) = (10, ih - 16);
            fill(rgb, w, x0 - 1..x0 + len + 1, y0 - 1..y0 + 7, BLACK);
            fill(rgb, w, x0..x0 + len, y0..y0 + 6, WHITE);
            let label = if nice >= 1.0 {
                format!("{nice:.0} mm")
            } else {
                format!("{nice} mm")
            };
            let ty = y0 - 4 - text_height(SCALE);
            let tw = text_width(&label, SCALE);
            fill(
                rgb,
                w,
                x0 - 2..x0 + tw + 2,
                ty - 2..ty + text_height(SCALE) + 2,
                BLACK,
            );
            draw_text(rgb, w, h, (x0, ty), &label, SCALE, WHITE);
        }
    }
}

/// A [`value_map_rgb`] map encoded as an 8-bit RGB PNG.
pub fn value_map_png(
    reference: &Image,
    g: &Grid,
    vals: &[f64],
    title: &str,
    label_factor: f64,
    px_per_mm: Option<f64>,
) -> Result<Vec<u8>> {
    let (w, h, rgb) = value_map_rgb(reference, g, vals, title, label_factor, px_per_mm)?;
    encode_rgb_png(w, h, &rgb, &format!("{title} map PNG"))
}

/// The map encoded as an 8-bit RGB PNG.
pub fn strain_map_png(
    base: MapBase,
    strain: &StrainField,
    component: StrainComponent,
    px_per_mm: Option<f64>,
) -> Result<Vec<u8>> {
    let (w, h, rgb) = strain_map_rgb_on(base, strain, component, px_per_mm)?;
    encode_rgb_png(w, h, &rgb, &format!("{} strain map PNG", component.name()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Field, Point, Warp};
    use crate::strain::{compute_strain, StrainOptions};

    /// Bounding box (x0, y0, x1, y1) of the coloured (not grey) pixels of the map's image area.
    fn coloured_box(w: usize, iw: usize, ih: usize, rgb: &[u8]) -> [usize; 4] {
        let mut b = [usize::MAX, usize::MAX, 0, 0];
        for y in 0..ih {
            for x in 0..iw {
                let p = &rgb[3 * (y * w + x)..3 * (y * w + x) + 3];
                if p[0] != p[1] || p[1] != p[2] {
                    b = [b[0].min(x), b[1].min(y), b[2].max(x + 1), b[3].max(y + 1)];
                }
            }
        }
        b
    }

    #[test]
    fn maps_on_the_deformed_frame_sit_at_the_deformed_positions() {
        let (iw, ih) = (200, 150);
        let img = Image::new(iw, ih, vec![0.5; iw * ih]).unwrap();
        let grid = Grid {
            x0: 40,
            y0: 40,
            step: 10,
            nx: 8,
            ny: 6,
        };
        let (u, v) = (12.4, -7.3);
        let field = Field {
            grid,
            points: (0..grid.len())
                .map(|_| Point::from_warp(Warp::translation(u, v)))
                .collect(),
        };
        let strain = compute_strain(&field, &StrainOptions::DEFAULT, 15).unwrap();
        let on_ref = strain_map_rgb(&img, &strain, StrainComponent::Exx, None).unwrap();
        let on_def = strain_map_rgb_on(
            MapBase::Deformed {
                image: &img,
                field: &field,
            },
            &strain,
            StrainComponent::Exx,
            None,
        )
        .unwrap();
        let a = coloured_box(on_ref.0, iw, ih, &on_ref.2);
        let b = coloured_box(on_def.0, iw, ih, &on_def.2);
        assert!(a[0] < a[2], "nothing drawn");
        // every edge moves by the rounded displacement
        assert_eq!([b[0] - a[0], b[2] - a[2]], [12, 12]);
        assert_eq!([a[1] - b[1], a[3] - b[3]], [7, 7]);
        // a field on another grid is refused
        let other = Field {
            grid: Grid { nx: 7, ..grid },
            points: vec![Point::from_warp(Warp::translation(u, v)); 7 * 6],
        };
        let base = MapBase::Deformed {
            image: &img,
            field: &other,
        };
        assert!(strain_map_rgb_on(base, &strain, StrainComponent::Exx, None).is_err());
    }
}
