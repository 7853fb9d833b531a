//! The Python module `dicurve._dicurve`: the library's calls with NumPy arrays in and out.
//!
//! Conventions: every option name and default is the library's ([`dicurve::process::capture::DicSettings`]
//! for correlation and strain, [`dicurve::CurvatureOptions`] for side views), passed as keyword
//! arguments that are turned into JSON and deserialised there, so unknown keys and bad values
//! give the library's one-line message. The work runs on a thread of its own with the GIL
//! released ([`wait`]); errors are the exceptions of [`errors`]. Arrays are row-major `(ny, nx)`
//! (grid) or `(height, width)` (frames); positions and displacements in px.

mod arrays;
mod correlate;
mod curvature;
mod errors;
mod field;
mod json;
mod process;
mod settings;
mod synth;
mod wait;

use pyo3::prelude::*;

#[pymodule]
fn _dicurve(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(arrays::read_frame, m)?)?;
    m.add_function(wrap_pyfunction!(correlate::correlate, m)?)?;
    m.add_function(wrap_pyfunction!(curvature::curvature, m)?)?;
    m.add_function(wrap_pyfunction!(process::process, m)?)?;
    m.add_function(wrap_pyfunction!(process::merge, m)?)?;
    m.add_function(wrap_pyfunction!(synth::synth, m)?)?;
    m.add_function(wrap_pyfunction!(settings::defaults, m)?)?;
    m.add_class::<arrays::Frame>()?;
    m.add_class::<field::Field>()?;
    m.add_class::<correlate::Correlator>()?;
    m.add_class::<curvature::Curvature>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "STATUS_NAMES",
        dicurve::Status::ALL.map(|s| s.name()).to_vec(),
    )?;
    Ok(())
}
