//! The settings of a correlation: [`CorrelateOptions`] (with its one set of defaults,
//! [`CorrelateOptions::DEFAULT`], and the range checks of [`CorrelateOptions::validate`]), the
//! region of interest [`Roi`] and the pixel [`Mask`].
//!
//! Lengths are in px of the reference frame; intensities in fractions of full scale.

use crate::error::{Error, Result};
use crate::image::interp::Kernel;
use crate::image::Image;
use crate::simd::Isa;
use serde::Serialize;

/// A rectangle of the reference frame, `x0 <= x < x1`, `y0 <= y < y1` (px).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Roi {
    /// Left edge (first column inside).
    pub x0: usize,
    /// Top edge (first row inside).
    pub y0: usize,
    /// Right edge (first column past the rectangle).
    pub x1: usize,
    /// Bottom edge (first row past the rectangle).
    pub y1: usize,
}

/// Which pixels of the reference frame may be measured (`true` = inside).
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// Width (px), that of the frames.
    pub width: usize,
    /// Height (px), that of the frames.
    pub height: usize,
    /// Per pixel, row-major (`inside[y * width + x]`): may it be measured.
    pub inside: Vec<bool>,
}

impl Mask {
    /// Pixels brighter than half scale are inside.
    pub fn from_image(img: &Image) -> Mask {
        Mask {
            width: img.width(),
            height: img.height(),
            inside: img.data().iter().map(|&v| v > 0.5).collect(),
        }
    }
}

/// Largest subset side (px) of any point, grown or not.
pub(crate) const MAX_SUBSET: usize = 81;

/// The automatic largest subset, in multiples of the subset ([`CorrelateOptions::max_subset`]).
pub(crate) const AUTO_GROWTH: usize = 6;

/// How much (px) a point's subset side grows at a time (3 px on each side).
pub(crate) const SUBSET_GROWTH: usize = 6;

/// The smallest subset side (px) an automatic subset ([`CorrelateOptions::auto_subset`]) is
/// tried at: about three speckles of the finest pattern worth correlating.
pub const AUTO_SMALLEST_SUBSET: usize = 9;

/// How much (px) an automatic subset grows at a time (1 px on each side): the subset a point
/// gets is within 2 px of the smallest that meets its target.
pub(crate) const AUTO_SUBSET_GROWTH: usize = 2;

/// The subset side (px) an automatic subset's plain regions are judged against (gaps of 13 px,
/// patches of 25 px). The smallest automatic subset sits in ordinary gaps of a sparse pattern,
/// which it is to grow out of; judged against it, the gaps (dilated by 2 px) took the dots'
/// edges with them on a low-contrast pattern (dots of contrast 0.15 at 2 % noise: σ 0.045 px
/// needed a 51 px subset with 7 px gaps, 37 px with 13 px gaps; 15 and 21: 75 and 10 interior
/// points of 1836 that no size could measure, 25 and 31: 4).
pub(crate) const AUTO_PLAIN_SUBSET: usize = 25;

/// A size that may be `auto` as written (the subset, the strain window): `Some(None)` for
/// auto, `Some(Some(n))` for a whole number, `None` for anything else.
pub fn parse_auto_size(text: &str) -> Option<Option<usize>> {
    let t = text.trim();
    if t.eq_ignore_ascii_case(AUTO) {
        return Some(None);
    }
    t.parse::<usize>().ok().map(Some)
}

/// A subset setting as written (`auto`, or a side in px): `None` for auto.
pub fn parse_subset(text: &str) -> Result<Option<usize>> {
    parse_auto_size(text).ok_or_else(|| {
        Error::setting(
            "subset",
            format!("subset '{text}': expected \"auto\" or an odd side of 7..61 px"),
        )
    })
}

/// A size setting that may be `"auto"` in a settings file or output (the subset, the strain
/// window): `"auto"` for `None`, the number otherwise.
pub mod auto_size_serde {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serializer};

    /// `"auto"` for `None`, the number otherwise.
    pub fn serialize<S: Serializer>(v: &Option<usize>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => s.serialize_u64(*x as u64),
            None => s.serialize_str(super::AUTO),
        }
    }

    /// `"auto"` or a whole number.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(u64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(x) => Ok(Some(x as usize)),
            Raw::Text(t) => match super::parse_auto_size(&t) {
                Some(None) => Ok(None),
                _ => Err(D::Error::custom(format!(
                    "'{t}': expected \"auto\" or a whole number"
                ))),
            },
        }
    }
}

/// The pre-filter σ (px) of a frame too small to choose one from (at least a 16 px tile and a
/// subset with its filter margin): the former fixed default.
pub const FALLBACK_PREFILTER: f64 = 0.7;

/// The word that asks for the pre-filter to be chosen from the frame (`--prefilter auto`,
/// `prefilter = "auto"`).
pub const AUTO: &str = "auto";

/// A pre-filter setting as written (`auto`, or σ in px, 0..5): `None` for auto.
pub fn parse_prefilter(text: &str) -> Result<Option<f64>> {
    let t = text.trim();
    if t.eq_ignore_ascii_case(AUTO) {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(s) if (0.0..=5.0).contains(&s) => Ok(Some(s)),
        _ => Err(Error::setting(
            "prefilter_sigma",
            format!("pre-filter '{text}': expected \"auto\" or a σ of 0..5 px"),
        )),
    }
}

/// A pre-filter setting in a settings file or output: `"auto"` or σ (px).
pub mod prefilter_serde {
    use serde::de::Error as _;
    use serde::{Deserialize, Deserializer, Serializer};

    /// `"auto"` for `None`, the number otherwise.
    pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => s.serialize_f64(*x),
            None => s.serialize_str(super::AUTO),
        }
    }

    /// `"auto"` or a σ of 0..5 px.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(x) => super::parse_prefilter(&x.to_string()),
            Raw::Text(t) => super::parse_prefilter(&t),
        }
        .map_err(|e| D::Error::custom(e.to_string()))
    }
}

/// Correlation settings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CorrelateOptions {
    /// Subset side (px, odd, 7..=61); with [`CorrelateOptions::auto_subset`], the smallest
    /// side a point is tried at.
    pub subset: usize,
    /// Each point's subset chosen from the reference (`--subset auto`): the smallest side, from
    /// `subset` up in steps of [`AUTO_SUBSET_GROWTH`] px to the largest
    /// ([`CorrelateOptions::largest_subset`], by default [`MAX_SUBSET`]), whose Gauss–Newton
    /// matrix predicts a σ of u and v of at most `max_sigma` (then the target σ) at the frames'
    /// noise: the information criterion, with the shape function's coupling and the
    /// pre-filter's gain in it. The same rule as growth, on a finer ladder from a smaller start
    /// ([`CorrelateOptions::auto`]); each point reports its side (`subset_px`).
    pub auto_subset: bool,
    /// Largest subset side (px, odd, `subset..=81`) a point's subset may grow to where the
    /// `subset` px square holds too little texture for `max_sigma` (a sparse pattern's gaps):
    /// the subset grows by [`SUBSET_GROWTH`] px at a time until it does
    /// ([`super::precheck`], [`super::worker`]); each point reports the side it was measured
    /// with. `None` (the default): 6 × `subset`, at most [`MAX_SUBSET`]; `Some(subset)`: no
    /// growth.
    pub max_subset: Option<usize>,
    /// Grid step (px).
    pub step: usize,
    /// Region of the reference whose points are measured; `None`: the whole frame.
    pub roi: Option<Roi>,
    /// Interpolation kernel of the deformed frame and of the reference's gradients.
    pub kernel: Kernel,
    /// Convergence: largest displacement of the subset edge by the last update (px).
    pub tolerance: f64,
    /// IC-GN iterations at most per solve; a solve that reaches the cap has diverged.
    pub max_iterations: u32,
    /// Points with a lower ZNCC are reported as low-correlation; `None` (the default) judges
    /// each match against the residual the frames' noise predicts ([`uncertainty`](super::uncertainty)).
    pub min_zncc: Option<f64>,
    /// Share of a subset's pixels that must remain when saturated pixels (either frame) are
    /// left out; below it the point is `saturated`.
    pub min_valid_share: f64,
    /// Largest predicted σ of u or v (px) of an ok point; a point measured less precisely is
    /// `no-texture` (judged at no less than [`ACCEPTANCE_NOISE`](super::ACCEPTANCE_NOISE)).
    /// The noise-derived texture threshold uses it too
    /// ([`texture_threshold`](super::texture_threshold)).
    pub max_sigma: f64,
    /// Mean squared gradient (full scale²/px²) a subset needs in both x and y; `None` (the
    /// default) derives it from the frames' noise
    /// ([`texture_threshold`](super::texture_threshold)).
    pub min_texture: Option<f64>,
    /// Largest disagreement (px) with the neighbours' prediction before a point is re-solved.
    pub max_mismatch: f64,
    /// FFT window for seeds (px, power of two); finds shifts up to a quarter of it.
    pub seed_window: usize,
    /// Tile side in grid points.
    pub tile: usize,
    /// Gaussian pre-filter σ (px, 0..5; 0 = off) applied to both frames before interpolation;
    /// default [`FALLBACK_PREFILTER`] (0.7 px). `None` ("auto"): the σ that minimises the
    /// displacement error predicted from the reference frame's spectrum and noise
    /// ([`super::prefilter_choice`]; its model assumes a locally uniform motion, and under
    /// rotation, large strain or higher shape orders it has measured worse than 0.7, so it is
    /// not the default); a correlation's outputs record the σ it used
    /// ([`super::FrameFacts::prefilter`]).
    #[serde(serialize_with = "prefilter_serde::serialize")]
    pub prefilter_sigma: Option<f64>,
    /// Shape function order: 1 (affine subsets, the vector path), 2 (adds the second
    /// derivatives of the displacement, [`super::icgn::second_order`]), 3 or 4 (polynomials of
    /// that degree, [`super::icgn::polynomial`]).
    pub shape_order: u8,
    /// Instruction set of the vector kernels ([`crate::simd`]); `None` (the default): the
    /// fastest this CPU runs. Every variant gives the same numbers; recorded in outputs as the
    /// one that ran ([`CorrelateOptions::isa`]).
    #[serde(rename = "simd", serialize_with = "serialize_isa")]
    pub simd: Option<Isa>,
}

/// The instruction set that runs, by name.
fn serialize_isa<S: serde::Serializer>(
    isa: &Option<Isa>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(isa.unwrap_or_else(Isa::best).name())
}

impl Default for CorrelateOptions {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl CorrelateOptions {
    /// The defaults: the one place every caller (the library, `capture.toml`, the command
    /// line, the sweep) takes them from.
    pub const DEFAULT: CorrelateOptions = CorrelateOptions {
        subset: 15,
        auto_subset: false,
        max_subset: None,
        step: 7,
        roi: None,
        kernel: Kernel::CubicBSpline,
        tolerance: 1e-3,
        max_iterations: 30,
        min_zncc: None,
        min_valid_share: 0.75,
        max_sigma: 0.1,
        min_texture: None,
        max_mismatch: 0.25,
        seed_window: 128,
        tile: 32,
        prefilter_sigma: Some(FALLBACK_PREFILTER),
        shape_order: 1,
        simd: None,
    };

    /// Options that choose each point's subset for a target σ of u and v (px): the defaults
    /// with [`CorrelateOptions::auto_subset`], the smallest side [`AUTO_SMALLEST_SUBSET`] and
    /// `max_sigma` the target.
    pub fn auto(target_sigma: f64) -> CorrelateOptions {
        CorrelateOptions {
            subset: AUTO_SMALLEST_SUBSET,
            auto_subset: true,
            max_sigma: target_sigma,
            ..Self::DEFAULT
        }
    }

    /// The defaults with the subset `Some(side)`, or (`None`) chosen per point for the target
    /// `max_sigma` ([`CorrelateOptions::auto`]; a fixed subset keeps the default `max_sigma`):
    /// what a `subset` setting written as a side or `auto` gives.
    pub fn for_subset(subset: Option<usize>, max_sigma: f64) -> CorrelateOptions {
        match subset {
            Some(subset) => CorrelateOptions {
                subset,
                ..Self::DEFAULT
            },
            None => Self::auto(max_sigma),
        }
    }

    /// The largest subset side a point may grow to ([`CorrelateOptions::max_subset`]; when it
    /// is `None`, the automatic 6 × `subset` capped at [`MAX_SUBSET`] px, or [`MAX_SUBSET`]
    /// with [`CorrelateOptions::auto_subset`]).
    pub fn largest_subset(&self) -> usize {
        let auto = if self.auto_subset {
            MAX_SUBSET
        } else {
            (AUTO_GROWTH * self.subset).min(MAX_SUBSET)
        };
        self.max_subset.unwrap_or(auto).max(self.subset)
    }

    /// The subset side (px) that stands for a correlated field's points (the strain's overlap
    /// correlation and VSG, the spatial resolution): `subset`, or with
    /// [`CorrelateOptions::auto_subset`] the median side of the ok points (`subset` without
    /// one).
    pub fn subset_of(&self, field: &crate::field::Field) -> usize {
        if self.auto_subset {
            field.median_subset_px().unwrap_or(self.subset)
        } else {
            self.subset
        }
    }

    /// The subset side (px) plain regions are judged against ([`super::plain`]: gaps of half
    /// of it, patches of it): `subset`, or with [`CorrelateOptions::auto_subset`]
    /// [`AUTO_PLAIN_SUBSET`] (at least `subset`).
    pub(crate) fn plain_subset(&self) -> usize {
        if self.auto_subset {
            self.subset.max(AUTO_PLAIN_SUBSET)
        } else {
            self.subset
        }
    }

    /// How much (px) a point's subset side grows at a time: [`SUBSET_GROWTH`], or
    /// [`AUTO_SUBSET_GROWTH`] with [`CorrelateOptions::auto_subset`].
    pub(crate) fn growth_step(&self) -> usize {
        if self.auto_subset {
            AUTO_SUBSET_GROWTH
        } else {
            SUBSET_GROWTH
        }
    }

    /// The pre-filter σ (px) given, or [`FALLBACK_PREFILTER`] while it is to be chosen from a
    /// frame (a correlation resolves it first, [`super::prefilter_choice::resolve`]).
    pub fn prefilter_px(&self) -> f64 {
        self.prefilter_sigma.unwrap_or(FALLBACK_PREFILTER)
    }

    /// The instruction set the kernels run on: [`CorrelateOptions::simd`] or the fastest.
    pub fn isa(&self) -> Isa {
        self.simd.unwrap_or_else(Isa::best)
    }

    /// Checks every setting's range; the error names the setting that is wrong.
    pub fn validate(&self) -> Result<()> {
        if let Some(isa) = self.simd {
            isa.check()?;
        }
        if !(1..=crate::correlate::icgn::polynomial::MAX_ORDER).contains(&self.shape_order) {
            return Err(Error::setting(
                "shape_order",
                format!(
                    "shape function order {}: expected 1, 2, 3 or 4",
                    self.shape_order
                ),
            ));
        }
        if self.subset.is_multiple_of(2) || !(7..=61).contains(&self.subset) {
            return Err(Error::setting(
                "subset",
                format!("subset {}: must be odd, 7..61 px", self.subset),
            ));
        }
        if let Some(m) = self.max_subset {
            if m.is_multiple_of(2) || m < self.subset || m > MAX_SUBSET {
                return Err(Error::setting(
                    "max_subset",
                    format!(
                        "largest subset {m}: must be odd, from the subset ({}) to {MAX_SUBSET} px",
                        self.subset
                    ),
                ));
            }
        }
        if self.step == 0 || self.step > 1000 {
            return Err(Error::setting(
                "step",
                format!("step {}: must be 1..1000 px", self.step),
            ));
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(Error::setting(
                "tolerance",
                format!("tolerance {}: must be in (0, 1) px", self.tolerance),
            ));
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return Err(Error::setting(
                "max_iterations",
                "max iterations must be 1..1000",
            ));
        }
        if self.min_zncc.is_some_and(|z| !(-1.0..=1.0).contains(&z)) {
            return Err(Error::setting("min_zncc", "min ZNCC must be in [-1, 1]"));
        }
        if !(self.max_sigma > 0.0 && self.max_sigma.is_finite()) {
            return Err(Error::setting(
                "max_sigma",
                format!(
                    "max sigma {}: expected a positive number of px",
                    self.max_sigma
                ),
            ));
        }
        if !(self.min_valid_share > 0.0 && self.min_valid_share <= 1.0) {
            return Err(Error::setting(
                "min_valid_share",
                format!(
                    "min valid share {}: expected a share in (0, 1]",
                    self.min_valid_share
                ),
            ));
        }
        if let Some(t) = self.min_texture.filter(|t| !(*t >= 0.0 && t.is_finite())) {
            return Err(Error::setting(
                "min_texture",
                format!("min texture {t}: expected a finite number >= 0 ((full scale/px)²)"),
            ));
        }
        if !(self.max_mismatch > 0.0) {
            return Err(Error::setting(
                "max_mismatch",
                "mismatch tolerance must be > 0",
            ));
        }
        if !(16..=1024).contains(&self.seed_window) || !self.seed_window.is_power_of_two() {
            return Err(Error::setting(
                "seed_window",
                "seed window must be a power of two, 16..1024",
            ));
        }
        if self
            .prefilter_sigma
            .is_some_and(|s| !(0.0..=5.0).contains(&s))
        {
            return Err(Error::setting(
                "prefilter_sigma",
                "pre-filter sigma must be 0..5 px",
            ));
        }
        if self.tile == 0 {
            return Err(Error::setting("tile", "tile must be >= 1"));
        }
        Ok(())
    }
}
