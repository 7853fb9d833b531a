//! What dicurve writes and reads back: the field table (`field.csv`), NumPy and VTK exports, the
//! per-file output set of a correlation and its JSON sidecar, line profiles, status counts, the
//! side-view CSV rows, κ(s) profiles and segment means, a star's centre line, and the rules of
//! an output folder (marker, lock, inputs untouchable).

pub mod columns;
pub(crate) mod comparison_csv;
pub mod curvature_csv;
pub mod export;
pub mod fieldio;
pub mod guard;
pub mod kappa_profile_csv;
pub(crate) mod lock;
pub(crate) mod number;
pub(crate) mod probes_csv;
pub mod profile_csv;
pub mod resolution_csv;
pub mod segments_csv;
pub(crate) mod series;
pub mod sidecar;
pub(crate) mod status_counts;
pub mod write;
