//! The grid of measured points: every `step` px inside the ROI, where a subset of side
//! `subset` fits with [`BORDER`] px to spare from the image edge.
//!
//! Grid point `(i, j)` sits at pixel `(x0 + i·step, y0 + j·step)` and has index `j·nx + i`
//! ([`crate::field::Grid`]). A [`Placement`] keeps a grid's points and their neighbours but puts
//! each point at a pixel of its own (a sequence's material points where a later frame sees
//! them, [`super::tracking`]).

use super::{CorrelateOptions, Roi};
use crate::error::{Error, Result};
use crate::field::Grid;

/// Distance (px) a reference subset keeps from the image edge.
pub const BORDER: usize = 2;

/// The grid of points whose subsets fit inside the image (BORDER px from its edge) and the ROI.
pub fn make_grid(width: usize, height: usize, opts: &CorrelateOptions) -> Result<Grid> {
    let half = opts.subset / 2;
    let roi = opts.roi.unwrap_or(Roi {
        x0: 0,
        y0: 0,
        x1: width,
        y1: height,
    });
    if roi.x0 >= roi.x1 || roi.y0 >= roi.y1 || roi.x1 > width || roi.y1 > height {
        return Err(Error::param(format!(
            "ROI {},{},{},{} is empty or outside the {width} x {height} image",
            roi.x0, roi.y0, roi.x1, roi.y1
        )));
    }
    // subsets keep BORDER px from the image edge: the outermost pixel's interpolant depends on
    // the boundary rule, and one more pixel leaves room for updates at the noise level
    let b = half + BORDER;
    let lo_x = roi.x0.max(b);
    let lo_y = roi.y0.max(b);
    let hi_x = (roi.x1 - 1).min(width.saturating_sub(b + 1));
    let hi_y = (roi.y1 - 1).min(height.saturating_sub(b + 1));
    if width < opts.subset + 2 * BORDER
        || height < opts.subset + 2 * BORDER
        || hi_x < lo_x
        || hi_y < lo_y
    {
        return Err(Error::param(format!(
            "no {0} x {0} subset fits in the {width} x {height} image and ROI",
            opts.subset
        )));
    }
    Ok(Grid {
        x0: lo_x,
        y0: lo_y,
        step: opts.step,
        nx: (hi_x - lo_x) / opts.step + 1,
        ny: (hi_y - lo_y) / opts.step + 1,
    })
}

/// A grid's points placed at pixels of their own: point k (index `j·nx + i` of `grid`, whose
/// rows and columns still say which points are neighbours and which tile a point is solved in)
/// is measured at pixel `centres[k]`, or not at all (`None`). [`super::correlate_at`] gives a
/// point whose subset of the options' size does not fit [`BORDER`] px inside the frame the
/// status `leaves-image`, like one not placed.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The points' topology.
    pub grid: Grid,
    /// Each point's pixel, `grid.len()` of them.
    pub centres: Vec<Option<(usize, usize)>>,
}

impl Placement {
    /// The grid's own positions: the same points as a correlation on `grid`.
    pub fn regular(grid: Grid) -> Placement {
        Placement {
            grid,
            centres: (0..grid.len()).map(|k| Some(grid.position_of(k))).collect(),
        }
    }

    /// Point k where it is, rounded to the nearest pixel, for positions `at(k)` (px, `None`: not
    /// placed); a position that is not finite or off the frame is not placed.
    pub fn rounded(grid: Grid, at: impl Fn(usize) -> Option<[f64; 2]>) -> Placement {
        Placement {
            grid,
            centres: (0..grid.len())
                .map(|k| {
                    let [x, y] = at(k)?;
                    let (x, y) = (x.round(), y.round());
                    (x.is_finite() && y.is_finite() && x >= 0.0 && y >= 0.0 && x < 1e9 && y < 1e9)
                        .then_some((x as usize, y as usize))
                })
                .collect(),
        }
    }

    /// Whether a subset of side `subset` at `(cx, cy)` fits [`BORDER`] px inside a `w x h`
    /// frame, as on a regular grid ([`make_grid`]).
    pub fn fits(subset: usize, (cx, cy): (usize, usize), w: usize, h: usize) -> bool {
        let b = subset / 2 + BORDER;
        cx >= b && cy >= b && cx + b < w && cy + b < h
    }
}
