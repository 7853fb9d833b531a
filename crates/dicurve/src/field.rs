//! The data every stage after correlation shares: the grid of points and the displacement field.
//!
//! Grid point (i, j) sits at reference pixel `(x0 + i·step, y0 + j·step)`; values are stored
//! row-major (`j · nx + i`). A point that could not be measured carries a [`Status`] other than
//! `Ok` and NaN values: it is never a zero.

use serde::{Deserialize, Serialize};

/// A regular grid of points of interest, in reference pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Grid {
    /// Reference pixel column of point (0, 0) (px).
    pub x0: usize,
    /// Reference pixel row of point (0, 0) (px).
    pub y0: usize,
    /// Spacing between neighbouring points, the same along x and y (px).
    pub step: usize,
    /// Number of points along x (columns).
    pub nx: usize,
    /// Number of points along y (rows).
    pub ny: usize,
}

impl Grid {
    /// Number of points, `nx · ny`.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }
    /// True when the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Pixel position of point (i, j).
    pub fn position(&self, i: usize, j: usize) -> (usize, usize) {
        (self.x0 + i * self.step, self.y0 + j * self.step)
    }
    /// Pixel position of point with row-major index k.
    pub fn position_of(&self, k: usize) -> (usize, usize) {
        self.position(k % self.nx, k / self.nx)
    }
}

/// Why a grid point has (or has no) a measurement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Status {
    /// Measured and trusted.
    Ok,
    /// Outside the region of interest or the mask.
    OutsideMask,
    /// Too little texture in the reference subset (judged before solving).
    NoTexture,
    /// The reference or deformed subset holds saturated pixels.
    Saturated,
    /// The subset (reference or deformed position) leaves the image.
    LeavesImage,
    /// IC-GN did not converge within the iteration cap, or produced a non-finite value.
    Diverged,
    /// Converged with a ZNCC below the threshold.
    LowCorrelation,
    /// Disagrees with its neighbours and could not be re-solved consistently.
    Inconsistent,
    /// No seed or converged neighbour reached this point.
    Unreached,
    /// Centred in a plain region of the reference large enough that no subset of any size
    /// can be measured there (a hole, a texture-less surround or static patch: the
    /// plain-region map's largest regions); judged from the map alone, never solved.
    Plain,
}

impl Status {
    /// Every status, in [`Status::code`] order (`Ok` = 0 … `Plain` = 9).
    pub const ALL: [Status; 10] = [
        Status::Ok,
        Status::OutsideMask,
        Status::NoTexture,
        Status::Saturated,
        Status::LeavesImage,
        Status::Diverged,
        Status::LowCorrelation,
        Status::Inconsistent,
        Status::Unreached,
        Status::Plain,
    ];
    /// Stable numeric code (written to files).
    pub fn code(self) -> u8 {
        self as u8
    }
    /// Kebab-case name, as written to files and reports (`"ok"`, `"outside-mask"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::OutsideMask => "outside-mask",
            Status::NoTexture => "no-texture",
            Status::Saturated => "saturated",
            Status::LeavesImage => "leaves-image",
            Status::Diverged => "diverged",
            Status::LowCorrelation => "low-correlation",
            Status::Inconsistent => "inconsistent",
            Status::Unreached => "unreached",
            Status::Plain => "plain",
        }
    }
    /// The status whose [`Status::name`] is `name`; None for an unknown name.
    pub fn from_name(name: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// The first-order shape-function parameters of one point: displacement (px) and its gradient.
///
/// The warp maps a reference point to its position in the deformed frame; x runs along image
/// columns (rightwards), y along image rows (downwards).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Warp {
    /// Displacement along x (px).
    pub u: f64,
    /// ∂u/∂x (dimensionless).
    pub ux: f64,
    /// ∂u/∂y (dimensionless).
    pub uy: f64,
    /// Displacement along y (px).
    pub v: f64,
    /// ∂v/∂x (dimensionless).
    pub vx: f64,
    /// ∂v/∂y (dimensionless).
    pub vy: f64,
}

impl Warp {
    /// The identity: no displacement, no gradient.
    pub const ZERO: Warp = Warp {
        u: 0.0,
        ux: 0.0,
        uy: 0.0,
        v: 0.0,
        vx: 0.0,
        vy: 0.0,
    };
    /// All six parameters NaN: the warp of a point that was not measured.
    pub const NAN: Warp = Warp {
        u: f64::NAN,
        ux: f64::NAN,
        uy: f64::NAN,
        v: f64::NAN,
        vx: f64::NAN,
        vy: f64::NAN,
    };
    /// A pure translation by (u, v) px, with zero gradient.
    pub fn translation(u: f64, v: f64) -> Warp {
        Warp { u, v, ..Warp::ZERO }
    }
    /// The same affine map seen from a point offset by (dx, dy): displacement extrapolated.
    pub fn shifted(&self, dx: f64, dy: f64) -> Warp {
        Warp {
            u: self.u + self.ux * dx + self.uy * dy,
            v: self.v + self.vx * dx + self.vy * dy,
            ..*self
        }
    }
    /// True when all six parameters are finite.
    pub fn is_finite(&self) -> bool {
        [self.u, self.ux, self.uy, self.v, self.vx, self.vy]
            .iter()
            .all(|v| v.is_finite())
    }
}

/// The result at one grid point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Point {
    /// The measured shape-function parameters; [`Warp::NAN`] when not measured.
    pub warp: Warp,
    /// Zero-normalised cross-correlation of the final match (1 = perfect); NaN if not solved.
    pub zncc: f64,
    /// IC-GN iterations of the final solve; 0 when none was run.
    pub iterations: u32,
    /// Why the point has (or has no) a measurement; only [`Status::Ok`] points carry values.
    pub status: Status,
    /// Predicted standard deviation of `u` (px) from the frames' noise and the subset's
    /// Gauss–Newton matrix, widened where the converged residual exceeds the noise's
    /// ([`crate::correlate::uncertainty`]); NaN when not measured.
    pub sigma_u: f64,
    /// Predicted standard deviation of `v` (px), as [`Point::sigma_u`]; NaN when not measured.
    pub sigma_v: f64,
    /// Side (px) of the subset the point was measured with: the options' subset, or larger
    /// where that one held too little texture
    /// ([`CorrelateOptions::max_subset`](crate::correlate::CorrelateOptions::max_subset));
    /// 0 when not measured or not known.
    pub subset_px: u16,
}

impl Point {
    /// A point without a measurement: NaN warp, ZNCC and sigmas, 0 iterations, the given status.
    pub fn invalid(status: Status) -> Point {
        Point {
            warp: Warp::NAN,
            zncc: f64::NAN,
            iterations: 0,
            status,
            sigma_u: f64::NAN,
            sigma_v: f64::NAN,
            subset_px: 0,
        }
    }
    /// True when the status is [`Status::Ok`].
    pub fn is_ok(&self) -> bool {
        self.status == Status::Ok
    }
    /// An ok point whose warp is given rather than measured (an initial guess, a known truth):
    /// ZNCC 1, no iterations, σ unknown (NaN).
    pub fn from_warp(warp: Warp) -> Point {
        Point {
            warp,
            zncc: 1.0,
            iterations: 0,
            status: Status::Ok,
            sigma_u: f64::NAN,
            sigma_v: f64::NAN,
            subset_px: 0,
        }
    }
}

/// A displacement field on a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Where the points sit.
    pub grid: Grid,
    /// One result per grid point, row-major (`j · nx + i`); `grid.len()` of them.
    pub points: Vec<Point>,
}

impl Field {
    /// Number of points with each status, in [`Status::ALL`] order.
    pub fn status_counts(&self) -> Vec<(Status, usize)> {
        Status::ALL
            .iter()
            .map(|&s| (s, self.points.iter().filter(|p| p.status == s).count()))
            .collect()
    }
    /// Number of points with [`Status::Ok`].
    pub fn valid_count(&self) -> usize {
        self.points.iter().filter(|p| p.is_ok()).count()
    }
    /// The subset sides (px) of the ok points of known side, in ascending order.
    pub fn subset_sides(&self) -> Vec<u16> {
        let mut sides: Vec<u16> = self
            .points
            .iter()
            .filter(|p| p.is_ok() && p.subset_px > 0)
            .map(|p| p.subset_px)
            .collect();
        sides.sort_unstable();
        sides
    }
    /// The median of [`Field::subset_sides`] (the upper median of an even count); `None`
    /// without an ok point of known side.
    pub fn median_subset_px(&self) -> Option<usize> {
        let sides = self.subset_sides();
        sides.get(sides.len() / 2).map(|&s| usize::from(s))
    }
    /// Every point with its index `k` in [`Field::points`] and its pixel `(x, y)` in the
    /// reference, in row-major order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, (usize, usize), &Point)> + '_ {
        self.points
            .iter()
            .enumerate()
            .map(|(k, p)| (k, self.grid.position_of(k), p))
    }
    /// The [`Status::Ok`] points of [`Field::iter`].
    pub fn ok_points(&self) -> impl Iterator<Item = (usize, (usize, usize), &Point)> + '_ {
        self.iter().filter(|(_, _, p)| p.is_ok())
    }
}
