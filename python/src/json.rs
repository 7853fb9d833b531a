//! Values between Python and the library's serde types, through JSON text (Python's `json`
//! module on one side, serde_json on the other): keyword arguments in, settings and summaries
//! out.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A Python object (dict, list, number, str, bool, None) as JSON.
pub(crate) fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let py = obj.py();
    let text: String = py
        .import("json")?
        .call_method1("dumps", (obj,))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| crate::errors::value(format!("options: {e}")))
}

/// Keyword arguments as a JSON object (empty without any).
pub(crate) fn kwargs(
    kw: Option<&Bound<'_, PyDict>>,
) -> PyResult<serde_json::Map<String, serde_json::Value>> {
    match kw {
        None => Ok(Default::default()),
        Some(d) => match from_py(d.as_any())? {
            serde_json::Value::Object(m) => Ok(m),
            _ => Err(crate::errors::value("options: expected keyword arguments")),
        },
    }
}

/// A serialisable value as Python objects.
pub(crate) fn to_py<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| crate::errors::raise(crate::errors::Kind::Base, format!("JSON: {e}")))?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}
