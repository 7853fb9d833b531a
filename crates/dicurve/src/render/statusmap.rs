//! PNG status map: why each grid point has (or has no) a measurement, one colour per [`Status`].
//!
//! Drawn like the strain maps ([`crate::render::strainmap`]): the reference in grey (`round(255 · p)`,
//! clipped), and each grid point `k` paints the `step x step` square centred on its reference
//! pixel `grid.position_of(k)` (pixel centres, x right, y down; an even step has the extra pixel
//! left of and above the centre). Unlike the strain maps the squares are opaque, so a status reads as
//! exactly its colour. Every point is painted, whatever its status; the reference shows only
//! outside the grid. A panel on the right holds the title `STATUS` and the legend: one swatch
//! per status that occurs, in [`Status::ALL`] order, with its name (upper case, as the bitmap
//! font [`crate::render::font`] has no lower case beyond `e m x`) and below it the count and share
//! of all grid points.
//! There is no scale bar, so that no point is hidden.
//!
//! The colours are the Okabe–Ito palette (told apart with the common colour-vision deficiencies)
//! plus two greys; ok is the palette's bluish green and no invalid status shares a hue with it:
//!
//! | status | colour | RGB |
//! |---|---|---|
//! | ok | bluish green | 0, 158, 115 |
//! | outside-mask | grey | 140, 140, 140 |
//! | no-texture | sky blue | 86, 180, 233 |
//! | saturated | yellow | 240, 228, 66 |
//! | leaves-image | blue | 0, 114, 178 |
//! | diverged | vermillion | 213, 94, 0 |
//! | low-correlation | orange | 230, 159, 0 |
//! | inconsistent | reddish purple | 204, 121, 167 |
//! | unreached | black | 0, 0, 0 |
//! | plain | light grey | 235, 235, 235 |

use crate::error::{Error, Result};
use crate::field::{Field, Status};
use crate::image::encode::encode_rgb_png;
use crate::image::Image;
use crate::render::font::{draw_text, text_height};
use crate::render::strainmap::{fill, footprint, grey_canvas};

/// The colour of a status on the map (see the table in the module documentation).
pub(crate) fn colour_of(s: Status) -> [u8; 3] {
    match s {
        Status::Ok => [0, 158, 115],
        Status::OutsideMask => [140, 140, 140],
        Status::NoTexture => [86, 180, 233],
        Status::Saturated => [240, 228, 66],
        Status::LeavesImage => [0, 114, 178],
        Status::Diverged => [213, 94, 0],
        Status::LowCorrelation => [230, 159, 0],
        Status::Inconsistent => [204, 121, 167],
        Status::Unreached => [0, 0, 0],
        Status::Plain => [235, 235, 235],
    }
}

/// The colour of a status as a CSS hex colour (`#009e73`), for the HTML report.
pub(crate) fn css_colour(s: Status) -> String {
    let [r, g, b] = colour_of(s);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// The status of a [`Status::name`] (`"no-texture"`), if it is one.
pub(crate) fn status_named(name: &str) -> Option<Status> {
    Status::ALL.iter().copied().find(|s| s.name() == name)
}

/// One line of the legend.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    /// The status this line shows.
    pub status: Status,
    /// Number of grid points with that status.
    pub count: usize,
    /// Share of all grid points, in percent.
    pub percent: f64,
}

/// The legend: every status that occurs in the field, in [`Status::ALL`] order, with its count.
pub fn legend(field: &Field) -> Vec<LegendEntry> {
    let n = field.points.len().max(1) as f64;
    field
        .status_counts()
        .into_iter()
        .filter(|&(_, count)| count > 0)
        .map(|(status, count)| LegendEntry {
            status,
            count,
            percent: 100.0 * count as f64 / n,
        })
        .collect()
}

/// A share in percent with one decimal, never rounded to look like none or all: `<0.1%`,
/// `>99.9%`.
fn share(percent: f64) -> String {
    if percent > 0.0 && percent < 0.05 {
        "<0.1%".into()
    } else if (99.95..100.0).contains(&percent) {
        ">99.9%".into()
    } else {
        format!("{percent:.1}%")
    }
}

/// Width of the legend panel: the longest name (`LOW-CORRELATION`, 15 characters at scale 2 is
/// 178 px) after the swatch, with margins.
const PANEL: usize = 230;
const SCALE: usize = 2;
const SWATCH: usize = 16;
/// Top of the first legend entry and the vertical distance between entries (name line, count
/// line, gap).
const LEGEND_TOP: usize = 40;
const PITCH: usize = 44;
const TEXT: [u8; 3] = [255, 255, 255];
const SUBTEXT: [u8; 3] = [200, 200, 200];
const OUTLINE: [u8; 3] = [220, 220, 220];

/// Top-left corner of the swatch of legend entry `row` on a map of an `iw` px wide image.
fn swatch_origin(iw: usize, row: usize) -> (usize, usize) {
    (iw + 10, LEGEND_TOP + row * PITCH)
}

/// The map as RGB bytes; returns (width, height, bytes). Width is the reference width plus the
/// legend panel; height the reference height, or more when the legend needs it.
pub(crate) fn status_map_rgb(reference: &Image, field: &Field) -> Result<(usize, usize, Vec<u8>)> {
    let (iw, ih) = (reference.width(), reference.height());
    let g = field.grid;
    if field.points.len() != g.len() {
        return Err(Error::Mismatch(format!(
            "{} points on a grid of {} x {}",
            field.points.len(),
            g.nx,
            g.ny
        )));
    }
    let entries = legend(field);
    let w = iw + PANEL;
    let h = ih.max(260).max(LEGEND_TOP + entries.len() * PITCH + 10);
    let mut rgb = grey_canvas(reference, w, h);
    for (k, p) in field.points.iter().enumerate() {
        let (xs, ys) = footprint(&g, k, iw, ih);
        fill(&mut rgb, w, xs, ys, colour_of(p.status));
    }
    draw_text(&mut rgb, w, h, (iw + 10, 12), "STATUS", SCALE, TEXT);
    if entries.is_empty() {
        draw_text(&mut rgb, w, h, (iw + 10, LEGEND_TOP), "-", SCALE, TEXT);
    }
    for (row, e) in entries.iter().enumerate() {
        let (x, y) = swatch_origin(iw, row);
        fill(&mut rgb, w, x..x + SWATCH, y..y + SWATCH, OUTLINE);
        fill(
            &mut rgb,
            w,
            x + 1..x + SWATCH - 1,
            y + 1..y + SWATCH - 1,
            colour_of(e.status),
        );
        let tx = x + SWATCH + 8;
        let ty = y + 1;
        let name = e.status.name().to_uppercase();
        draw_text(&mut rgb, w, h, (tx, ty), &name, SCALE, TEXT);
        let count = format!("{} ({})", e.count, share(e.percent));
        let cy = ty + text_height(SCALE) + 5;
        draw_text(&mut rgb, w, h, (tx, cy), &count, SCALE, SUBTEXT);
    }
    Ok((w, h, rgb))
}

/// The map encoded as an 8-bit RGB PNG.
pub fn status_map_png(reference: &Image, field: &Field) -> Result<Vec<u8>> {
    let (w, h, rgb) = status_map_rgb(reference, field)?;
    encode_rgb_png(w, h, &rgb, "status map PNG")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid of `nx` x `ny` points from (x0, y0) at `step` px.
    fn grid(x0: usize, y0: usize, step: usize, nx: usize, ny: usize) -> Grid {
        Grid {
            x0,
            y0,
            step,
            nx,
            ny,
        }
    }
    use crate::field::{Grid, Point};

    /// A 60 x 50 reference of grey 0.5 and a 5 x 4 grid (step 10 from (10, 10)) whose point k
    /// has status `pick(k)`.
    fn setup(pick: impl Fn(usize) -> Status) -> (Image, Field) {
        let img = Image::filled(60, 50, 0.5).unwrap();
        let grid = grid(10, 10, 10, 5, 4);
        let points = (0..grid.len()).map(|k| Point::invalid(pick(k))).collect();
        (img, Field { grid, points })
    }

    fn pixel(rgb: &[u8], w: usize, (x, y): (usize, usize)) -> [u8; 3] {
        let k = 3 * (y * w + x);
        [rgb[k], rgb[k + 1], rgb[k + 2]]
    }

    #[test]
    fn colours_are_distinct_and_not_the_panel_or_text() {
        for (i, &a) in Status::ALL.iter().enumerate() {
            for &b in &Status::ALL[i + 1..] {
                assert_ne!(colour_of(a), colour_of(b), "{a:?} and {b:?}");
            }
            for other in [TEXT, SUBTEXT, OUTLINE, [40, 40, 40]] {
                assert_ne!(colour_of(a), other, "{a:?}");
            }
            assert_eq!(status_named(a.name()), Some(a));
        }
        assert_eq!(css_colour(Status::Ok), "#009e73");
        assert_eq!(status_named("nonsense"), None);
    }

    #[test]
    fn each_grid_point_has_its_status_colour_and_the_size_is_image_plus_panel() {
        let pick = |k: usize| Status::ALL[k % Status::ALL.len()];
        let (img, field) = setup(pick);
        let (w, h, rgb) = status_map_rgb(&img, &field).unwrap();
        assert_eq!(w, 60 + PANEL);
        // ten legend entries need more than the 50 px image and the 260 px minimum
        assert_eq!(h, LEGEND_TOP + Status::ALL.len() * PITCH + 10);
        assert_eq!(rgb.len(), 3 * w * h);
        for k in 0..field.grid.len() {
            let (x, y) = field.grid.position_of(k);
            assert_eq!(pixel(&rgb, w, (x, y)), colour_of(pick(k)), "point {k}");
            // the whole square, corners included: (x - 5, y - 5) to (x + 4, y + 4)
            assert_eq!(pixel(&rgb, w, (x - 5, y - 5)), colour_of(pick(k)));
            assert_eq!(pixel(&rgb, w, (x + 4, y + 4)), colour_of(pick(k)));
        }
        // outside the grid the grey reference shows (round(255 · 0.5) = 128)
        assert_eq!(pixel(&rgb, w, (2, 2)), [128, 128, 128]);
        // the PNG decodes to the same size
        let png = status_map_png(&img, &field).unwrap();
        let d = image::load_from_memory(&png).unwrap();
        assert_eq!((d.width() as usize, d.height() as usize), (w, h));
    }

    #[test]
    fn legend_lists_exactly_the_occurring_statuses_with_counts() {
        // 20 points: 14 ok, 3 no-texture, 1 saturated, 2 diverged
        let pick = |k: usize| match k {
            0..=2 => Status::NoTexture,
            3 => Status::Saturated,
            17 | 19 => Status::Diverged,
            _ => Status::Ok,
        };
        let (img, field) = setup(pick);
        let l = legend(&field);
        let got: Vec<(Status, usize)> = l.iter().map(|e| (e.status, e.count)).collect();
        assert_eq!(
            got,
            [
                (Status::Ok, 14),
                (Status::NoTexture, 3),
                (Status::Saturated, 1),
                (Status::Diverged, 2)
            ]
        );
        assert!((l[1].percent - 15.0).abs() < 1e-12);
        let (w, h, rgb) = status_map_rgb(&img, &field).unwrap();
        assert_eq!(h, 260);
        for (row, e) in l.iter().enumerate() {
            let (x, y) = swatch_origin(60, row);
            assert_eq!(pixel(&rgb, w, (x, y)), OUTLINE, "outline of row {row}");
            assert_eq!(
                pixel(&rgb, w, (x + SWATCH / 2, y + SWATCH / 2)),
                colour_of(e.status),
                "swatch of row {row}"
            );
            // name and count are written beside the swatch
            let text = |colour: [u8; 3], y0: usize| {
                (y0..y0 + text_height(SCALE))
                    .flat_map(|yy| (x + SWATCH..w).map(move |xx| (xx, yy)))
                    .filter(|&p| pixel(&rgb, w, p) == colour)
                    .count()
            };
            assert!(text(TEXT, y + 1) > 20, "name of row {row}");
            assert!(
                text(SUBTEXT, y + 1 + text_height(SCALE) + 5) > 20,
                "count of row {row}"
            );
        }
        // no swatch for a fifth entry, and no colour of an absent status in the panel
        let (x, y) = swatch_origin(60, 4);
        assert_eq!(
            pixel(&rgb, w, (x + SWATCH / 2, y + SWATCH / 2)),
            [40, 40, 40]
        );
        for s in Status::ALL
            .iter()
            .filter(|s| !got.iter().any(|g| g.0 == **s))
        {
            let found = (0..h)
                .flat_map(|yy| (60..w).map(move |xx| (xx, yy)))
                .any(|p| pixel(&rgb, w, p) == colour_of(*s));
            assert!(!found, "{s:?} is in the panel but not in the field");
        }
    }

    #[test]
    fn shares_never_round_to_none_or_all() {
        assert_eq!(share(100.0 / 2255.0), "<0.1%");
        assert_eq!(share(100.0 * 2254.0 / 2255.0), ">99.9%");
        assert_eq!(share(0.0), "0.0%");
        assert_eq!(share(100.0), "100.0%");
        assert_eq!(share(12.34), "12.3%");
    }

    #[test]
    fn empty_grid_and_mismatched_points() {
        let img = Image::filled(30, 20, 0.0).unwrap();
        let grid = grid(0, 0, 5, 0, 0);
        let (w, h, _) = status_map_rgb(
            &img,
            &Field {
                grid,
                points: Vec::new(),
            },
        )
        .unwrap();
        assert_eq!((w, h), (30 + PANEL, 260));
        let bad = Field {
            grid: Grid {
                nx: 2,
                ny: 2,
                ..grid
            },
            points: vec![Point::invalid(Status::Ok)],
        };
        assert!(matches!(
            status_map_rgb(&img, &bad),
            Err(Error::Mismatch(_))
        ));
    }

    #[test]
    fn points_past_the_image_are_clipped() {
        // a grid that runs past a smaller reference paints nothing outside the image
        let img = Image::filled(25, 25, 0.5).unwrap();
        let grid = grid(10, 10, 10, 5, 4);
        let field = Field {
            grid,
            points: vec![Point::invalid(Status::Saturated); grid.len()],
        };
        let (w, h, rgb) = status_map_rgb(&img, &field).unwrap();
        assert_eq!(pixel(&rgb, w, (24, 24)), colour_of(Status::Saturated));
        // right of the image up to the legend swatches (at x = 35), and below the image
        let outside = (0..h)
            .flat_map(|y| (25..35).map(move |x| (x, y)))
            .chain((25..h).flat_map(|y| (0..25).map(move |x| (x, y))));
        for p in outside {
            assert_ne!(pixel(&rgb, w, p), colour_of(Status::Saturated), "{p:?}");
        }
    }
}
