//! The correlation and strain settings of a call: its keyword arguments as the keys of
//! `capture.toml`'s `[dic]` table ([`DicSettings::from_json`], the library's defaults and
//! checks).

use crate::errors::OrRaise;
use dicurve::process::capture::DicSettings;
use pyo3::prelude::*;

/// The settings of keyword arguments `kw` (`[dic]` keys) at scale `px_per_mm`.
pub(crate) fn dic_settings(
    kw: serde_json::Map<String, serde_json::Value>,
    px_per_mm: Option<f64>,
) -> PyResult<DicSettings> {
    DicSettings::from_json(serde_json::Value::Object(kw), px_per_mm).or_raise()
}

/// `defaults() -> dict`: every `[dic]` setting at its default (the keyword arguments of
/// `correlate` and `Correlator`).
#[pyfunction]
pub(crate) fn defaults(py: Python<'_>) -> PyResult<Py<PyAny>> {
    crate::json::to_py(py, &DicSettings::default())
}
