//! The case groups of the sweep a user selects (`dicurve sweep --cases`), by name; what each
//! group renders is in `cases.rs`.

use crate::error::{Error, Result};
use serde::Serialize;

/// A group of analytic cases, named as `dicurve sweep --cases` takes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CaseKind {
    /// Noise-free sub-pixel translations ([`SweepGrid::shifts`](super::SweepGrid::shifts)): displacement bias.
    Bias,
    /// Translation (0.3, 0.6) px at 0.5 % and 2 % image noise: displacement noise.
    Noise,
    /// Uniform strain at 0.5 % noise: strain bias and noise.
    Strain,
    /// The stiffener boundary layer at 0.5 % noise: peak error.
    Layer,
    /// Noise-free sinusoids ([`SweepGrid::periods`](super::SweepGrid::periods)): smallest period resolved.
    Sine,
}

impl CaseKind {
    /// Every case group, in the order the cases are rendered.
    pub const ALL: [CaseKind; 5] = [
        CaseKind::Bias,
        CaseKind::Noise,
        CaseKind::Strain,
        CaseKind::Layer,
        CaseKind::Sine,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CaseKind::Bias => "bias",
            CaseKind::Noise => "noise",
            CaseKind::Strain => "strain",
            CaseKind::Layer => "layer",
            CaseKind::Sine => "sine",
        }
    }

    /// True for the cases measured through the strain (strain rows need one of them).
    pub fn needs_strain(self) -> bool {
        matches!(self, CaseKind::Strain | CaseKind::Layer | CaseKind::Sine)
    }
}

impl std::str::FromStr for CaseKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim().to_ascii_lowercase();
        CaseKind::ALL
            .into_iter()
            .find(|c| c.name() == t)
            .ok_or_else(|| {
                Error::param(format!(
                    "case '{s}': expected bias, noise, strain, layer or sine"
                ))
            })
    }
}
