//! `curvature(image, **options) -> Curvature`: a side view's chord, dome height, radius and
//! curvature, the circle fit and κ(s) along the arc ([`dicurve::measure_side_view`]); options are
//! [`dicurve::CurvatureOptions`]' fields, lengths in px; `px_per_mm` adds the mm values.

use crate::arrays::{depth, input};
use crate::errors::OrRaise;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A side view's curvature (module docs): px and 1/px; the `_mm` values need `px_per_mm`.
#[pyclass(module = "dicurve", frozen)]
pub struct Curvature {
    m: dicurve::Curvature,
    px_per_mm: Option<f64>,
}

#[pymethods]
impl Curvature {
    /// Chord between root and free end (px).
    #[getter]
    fn chord_px(&self) -> f64 {
        self.m.chord_px
    }
    /// Dome height, signed positive toward the top of the image (px).
    #[getter]
    fn dome_px(&self) -> f64 {
        self.m.dome_px
    }
    /// Radius `c²/(8h) + h/2`, signed like the dome (px; infinite when flat).
    #[getter]
    fn radius_px(&self) -> f64 {
        self.m.radius_px
    }
    /// Curvature `1/R` (1/px).
    #[getter]
    fn curvature_per_px(&self) -> f64 {
        self.m.curvature_per_px
    }
    /// Chord (mm), with `px_per_mm`.
    #[getter]
    fn chord_mm(&self) -> Option<f64> {
        self.px_per_mm.map(|s| self.m.chord_px / s)
    }
    /// Dome height (mm), with `px_per_mm`.
    #[getter]
    fn dome_mm(&self) -> Option<f64> {
        self.px_per_mm.map(|s| self.m.dome_px / s)
    }
    /// Curvature (1/mm), with `px_per_mm`.
    #[getter]
    fn curvature_per_mm(&self) -> Option<f64> {
        self.px_per_mm.map(|s| self.m.curvature_per_px * s)
    }
    /// The least-squares circle: centre (px), radius_px, curvature_per_px, rms_residual_px, iterations.
    #[getter]
    fn circle(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.m.circle)
    }
    /// The circle fit's residual exceeds the options' limit.
    #[getter]
    fn non_circular(&self) -> bool {
        self.m.non_circular
    }
    /// Centre-line points root to tip, float64 `(n, 2)` (x, y in px).
    #[getter]
    fn centre_line<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = self.m.centre_line.iter().flatten().copied().collect();
        PyArray1::from_vec(py, flat).reshape([self.m.centre_line.len(), 2])
    }
    /// Arc length of each centre-line point from the clamp face (px).
    #[getter]
    fn arc_px<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.m.arc_px)
    }
    /// κ(s) at each centre-line point (1/px; NaN where its window holds too few points).
    #[getter]
    fn kappa_per_px<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.m.kappa_profile_per_px)
    }
    /// Every value of the measurement (the library's names and units).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.m)
    }
    /// The row `dicurve curvature` writes for this image, named `file`.
    fn csv_row(&self, file: &str) -> String {
        dicurve::output::curvature_csv::csv_row(file, &Ok(self.m.clone()), self.px_per_mm)
    }
    /// The κ(s) table `dicurve curvature --profiles` writes.
    fn kappa_profile_csv(&self) -> String {
        dicurve::output::kappa_profile_csv::kappa_profile_csv(&self.m, self.px_per_mm)
    }
    fn __repr__(&self) -> String {
        format!(
            "Curvature(chord {:.2} px, dome {:.2} px, κ {:.4e} 1/px)",
            self.m.chord_px, self.m.dome_px, self.m.curvature_per_px
        )
    }
}

/// `curvature(image, *, px_per_mm=None, bit_depth=None, threads=None, **options) -> Curvature`.
#[pyfunction]
#[pyo3(signature = (image, *, px_per_mm = None, bit_depth = None, threads = None, **options))]
pub(crate) fn curvature(
    py: Python<'_>,
    image: &Bound<'_, PyAny>,
    px_per_mm: Option<f64>,
    bit_depth: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Curvature> {
    dicurve::scale::check(px_per_mm).or_raise()?;
    let kw = crate::json::kwargs(options)?;
    let opts: dicurve::CurvatureOptions = serde_json::from_value(serde_json::Value::Object(kw))
        .map_err(|e| {
            let m = e.to_string();
            crate::errors::value(m.split(" at line ").next().unwrap_or(&m).to_string())
        })?;
    opts.validate().or_raise()?;
    let d = depth(bit_depth)?;
    let i = input(image, "image")?;
    let m = crate::wait::run(py, threads, move || {
        let f = i.load(d).or_raise()?;
        dicurve::measure_side_view(&f.image, &opts).or_raise()
    })?;
    Ok(Curvature { m, px_per_mm })
}
