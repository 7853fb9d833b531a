//! What a frame's record holds ([`super::record::FrameRecord`]): the results of a front frame
//! (field summary, profiles, FE comparison, map previews) and of a side frame (curvature with
//! its σ and κ(s)), as written to `record.json` and read back on resume.

use crate::compare::footprint::Footprint;
use crate::compare::profile_sigma::ProfileSigma;
use crate::compare::virtual_dic::MapComparison;
use crate::compare::ProfileMetrics;
use crate::curvature::uncertainty::CurvatureSigma;
use crate::curvature::SegmentCurvature;
use crate::serde_nan;
use crate::strain::UncertaintySummary;
use serde::{Deserialize, Serialize};

/// Results of a front frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontResult {
    /// Grid points.
    pub points: usize,
    /// Points with status ok.
    pub valid: usize,
    /// Points with a strain value.
    pub strain_ok: usize,
    /// Grid points per point status ([`crate::field::Status::name`], count), in
    /// [`crate::field::Status::ALL`] order.
    pub status_counts: Vec<(String, usize)>,
    /// Virtual strain gauge size (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub vsg_px: f64,
    /// The strain window the frame used (grid points; chosen for a target with
    /// `strain_window = "auto"`); `None` in a record written before it was kept.
    #[serde(default)]
    pub strain_window: Option<usize>,
    /// The median subset side of the ok points (px; chosen per point with `subset = "auto"`).
    #[serde(default)]
    pub median_subset_px: Option<usize>,
    /// Median E_yy over the points with strain.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_eyy: f64,
    /// Median E_xx over the points with strain.
    #[serde(deserialize_with = "serde_nan::f64")]
    pub median_exx: f64,
    /// Medians of the predicted σ of u, v (px) and of the strains (all NaN in a record written
    /// before they existed).
    #[serde(default)]
    pub uncertainty: UncertaintySummary,
    /// The frame whose displacement seeded this one.
    pub guess_from: Option<String>,
    /// The front frame this one was correlated against, when not the capture's reference (an
    /// incremental or auto sequence); its field is given at the reference's grid points all the
    /// same.
    #[serde(default)]
    pub correlated_against: Option<String>,
    /// Points lost earlier in such a sequence and re-found against the capture's reference in
    /// this frame.
    #[serde(default)]
    pub refound: usize,
    /// The E_yy profile along each stiffener line.
    pub profiles: Vec<LineProfile>,
    /// The report's preview maps (none in a record written before they were listed).
    #[serde(default)]
    pub maps: Vec<MapPreview>,
    /// What each `[[probes]]` probe read ([`crate::strain::probes`]).
    #[serde(default)]
    pub probes: Vec<crate::strain::probes::ProbeReading>,
    /// What the correlation warns about ([`Correlation::warnings`](crate::correlate::Correlation::warnings)): no point measured, or
    /// fewer than half of them; empty when nothing is amiss.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// This frame against each FE displacement field of its load case, map to map
    /// ([`crate::compare::virtual_dic`]).
    #[serde(default)]
    pub fe_maps: Vec<FeMap>,
}

/// A front frame against an FE displacement field, map to map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeMap {
    /// The FE field's table.
    pub fe_file: String,
    /// The z map's statistics and verdict.
    pub comparison: MapComparison,
    /// The z map's preview in the frame's folder.
    pub map: String,
}

/// What a preview map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapKind {
    /// E_yy of the capture's strain measure (dimensionless).
    Eyy,
    /// u (px).
    U,
    /// v (px).
    V,
    /// The point statuses.
    Status,
    /// `(E_yy DIC − E_yy levelled FE) / σ` against an FE displacement field (dimensionless).
    FeZ,
}

impl MapKind {
    /// `eyy`, `u`, `v`, `status`: the file-name stem.
    pub fn name(self) -> &'static str {
        match self {
            MapKind::Eyy => "eyy",
            MapKind::U => "u",
            MapKind::V => "v",
            MapKind::Status => "status",
            MapKind::FeZ => "fe_z",
        }
    }
}

/// A preview map in the frame's folder ([`crate::render::preview`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapPreview {
    /// What it shows.
    pub kind: MapKind,
    /// Its file in the frame's folder.
    pub file: String,
    /// The colour range (the quantity's unit: dimensionless strain, px), low to high; `None`
    /// for the status map or without a value.
    pub range: Option<[f64; 2]>,
    /// Width of the full-size map (px), before the preview was shrunk (for the scale bar).
    pub width_px: usize,
}

/// An E_yy profile along a stiffener line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineProfile {
    /// The stiffener line's name.
    pub line: String,
    /// The profile's CSV in the frame's folder.
    pub file: String,
    /// "mm" with a scale, else "px".
    pub unit: String,
    /// (distance, E_yy) in `unit`.
    #[serde(deserialize_with = "serde_nan::pairs")]
    pub points: Vec<(f64, f64)>,
    /// Localisation metrics of the profile (distances in `unit`).
    pub metrics: ProfileMetrics,
    /// The σ of every station and metric (parametric bootstrap,
    /// [`crate::compare::profile_sigma`]; distances in `unit`).
    pub sigma: ProfileSigma,
    /// Which points near the line were measured, with which subsets: what a levelled FE
    /// profile of this frame needs ([`crate::compare::levelling`]); none when the line's band
    /// misses the grid.
    pub footprint: Option<Footprint>,
}

/// Results of a side frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideResult {
    /// Chord between the root and the free end (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub chord_px: f64,
    /// Dome height, positive toward the top of the image (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub dome_px: f64,
    /// Curvature from chord and dome (1/px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub curvature_per_px: f64,
    /// Curvature of the circle fitted to the centre line (1/px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub circle_curvature_per_px: f64,
    /// RMS residual of the circle fit (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub circle_rms_px: f64,
    /// The circle fit's residual exceeds the curvature options' limit.
    pub non_circular: bool,
    /// Median strip thickness (px).
    #[serde(deserialize_with = "serde_nan::f64")]
    pub thickness_px: f64,
    /// Arc length of the strip from the clamp face to the free end (px).
    #[serde(default, deserialize_with = "serde_nan::f64")]
    pub length_px: f64,
    /// Smoothing length of κ(s) (px of arc).
    #[serde(default, deserialize_with = "serde_nan::f64")]
    pub kappa_window_px: f64,
    /// κ(s) every [`PROFILE_STEP_PX`](super::side::PROFILE_STEP_PX) px of arc: (s px from the clamp face, κ 1/px).
    #[serde(default)]
    pub kappa_profile: Vec<[f64; 2]>,
    /// Mean curvature of the stiffeners and the strip between them (when stiffeners are given).
    #[serde(default)]
    pub segments: Vec<SegmentCurvature>,
    /// σ of the curvatures from the frame's pixel noise
    /// ([`crate::curvature::uncertainty`]); `None` in records written before it existed.
    #[serde(default)]
    pub sigma: Option<CurvatureSigma>,
}
