//! The exceptions: `DicurveError` and its subclasses that are also `ValueError` (bad options
//! or inputs), `FileNotFoundError` and `OSError` (files), made at import as Python classes with
//! two bases. Each carries the library error's one-line message.

use pyo3::exceptions::{PyException, PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

static BASE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static VALUE: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static NOT_FOUND: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static OS: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// A class `name` deriving from `bases`, of the module `dicurve`.
fn class(
    py: Python<'_>,
    name: &str,
    bases: Vec<Bound<'_, PyType>>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let d = PyDict::new(py);
    d.set_item("__module__", "dicurve")?;
    d.set_item("__doc__", doc)?;
    let t = py
        .get_type::<PyType>()
        .call1((name, PyTuple::new(py, bases)?, d))?;
    Ok(t.cast_into::<PyType>()?.unbind())
}

/// Makes the classes and adds them to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let base = class(
        py,
        "DicurveError",
        vec![py.get_type::<PyException>()],
        "Every error dicurve raises.",
    )?;
    let b = base.bind(py).clone();
    let value = class(
        py,
        "DicurveValueError",
        vec![b.clone(), py.get_type::<PyValueError>()],
        "A bad option, setting or input (the library's message).",
    )?;
    let nf = class(
        py,
        "DicurveFileNotFoundError",
        vec![b.clone(), py.get_type::<PyFileNotFoundError>()],
        "A file that is not there.",
    )?;
    let os = class(
        py,
        "DicurveOSError",
        vec![b, py.get_type::<PyOSError>()],
        "A file that cannot be read, decoded or written.",
    )?;
    for (n, t) in [
        ("DicurveError", &base),
        ("DicurveValueError", &value),
        ("DicurveFileNotFoundError", &nf),
        ("DicurveOSError", &os),
    ] {
        m.add(n, t.bind(py))?;
    }
    let _ = BASE.set(py, base);
    let _ = VALUE.set(py, value);
    let _ = NOT_FOUND.set(py, nf);
    let _ = OS.set(py, os);
    Ok(())
}

/// Which exception a library error is.
#[derive(Clone, Copy)]
pub(crate) enum Kind {
    Base,
    Value,
    NotFound,
    Os,
}

/// The exception of `kind` with `message`.
pub(crate) fn raise(kind: Kind, message: String) -> PyErr {
    Python::attach(|py| {
        let cell = match kind {
            Kind::Base => &BASE,
            Kind::Value => &VALUE,
            Kind::NotFound => &NOT_FOUND,
            Kind::Os => &OS,
        };
        match cell.get(py) {
            Some(t) => match t.bind(py).call1((message.clone(),)) {
                Ok(e) => PyErr::from_value(e),
                Err(e) => e,
            },
            None => PyException::new_err(message),
        }
    })
}

/// The exception of a library error.
pub(crate) fn to_py(e: dicurve::Error) -> PyErr {
    use dicurve::Error as E;
    let kind = match &e {
        E::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => Kind::NotFound,
        E::Io { .. }
        | E::Remove { .. }
        | E::Decode { .. }
        | E::Unsupported { .. }
        | E::Output(_) => Kind::Os,
        E::InvalidParameter { .. }
        | E::Manifest { .. }
        | E::Parse { .. }
        | E::Mismatch(_)
        | E::TooLarge(_) => Kind::Value,
        _ => Kind::Base,
    };
    raise(kind, e.to_string())
}

/// `ValueError` (a `DicurveError`) with `message`.
pub(crate) fn value(message: impl Into<String>) -> PyErr {
    raise(Kind::Value, message.into())
}

/// Library results as Python results.
pub(crate) trait OrRaise<T> {
    /// The value, or the library error as its exception.
    fn or_raise(self) -> PyResult<T>;
}

impl<T> OrRaise<T> for dicurve::Result<T> {
    fn or_raise(self) -> PyResult<T> {
        self.map_err(to_py)
    }
}
