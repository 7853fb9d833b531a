//! What dicurve writes and reads back: the field table (`field.csv`), NumPy and VTK exports, the
//! per-file output set of a correlation, and the side-view CSV rows.

pub mod curvature_csv;
pub mod export;
pub mod fieldio;
pub mod status_counts;
