//! Which camera a frame comes from: the front view (the speckled surface, for DIC and strain) or
//! the side view (the bent strip, for curvature). Its name is also the view's output folder.

use serde::{Deserialize, Serialize};

/// Front (speckle, DIC) or side (curvature) view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// The speckled surface, seen from the front: DIC and strain.
    Front,
    /// The bent strip, seen from the side: curvature.
    Side,
}

impl View {
    /// `front` or `side` (also the name of the view's output folder).
    pub fn name(self) -> &'static str {
        match self {
            View::Front => "front",
            View::Side => "side",
        }
    }
}
