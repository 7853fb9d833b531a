//! `Field`: a correlation's displacement, strain and uncertainty on its grid as NumPy arrays
//! (the library's export columns, [`dicurve::output::export::columns`], NaN where a point is
//! not ok), its status codes, settings, and on request the `field.json` metadata (the
//! specification table) and the `field.csv` text, exactly as `dicurve correlate` writes them.

use crate::errors::OrRaise;
use dicurve::output::sidecar::{field_json, FieldRun, Source};
use dicurve::process::capture::DicSettings;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// What a correlation gave, with what `field.json` needs.
pub(crate) struct FieldData {
    pub(crate) correlation: dicurve::Correlation,
    pub(crate) strain: dicurve::StrainField,
    pub(crate) reference: (String, Arc<dicurve::Frame>),
    pub(crate) deformed: (String, Arc<dicurve::Frame>),
    pub(crate) mask: Option<String>,
    pub(crate) settings: DicSettings,
    pub(crate) opts: dicurve::CorrelateOptions,
    pub(crate) px_per_mm: Option<f64>,
    /// In a sequence: the index of the frame this one was correlated against.
    pub(crate) reference_index: Option<usize>,
}

/// The displacement and strain field of one correlation on its grid (module docs). Arrays are
/// `(ny, nx)` over the grid, row-major; NaN where a point (or its strain) is not ok.
#[pyclass(module = "dicurve", frozen)]
pub struct Field {
    data: Arc<FieldData>,
    arrays: Vec<(&'static str, Py<PyArray2<f64>>)>,
    status: Py<PyArray2<u8>>,
    strain_status: Py<PyArray2<u8>>,
}

impl Field {
    /// The field of `data`, its arrays made once (moved into NumPy, not copied).
    pub(crate) fn new(py: Python<'_>, data: FieldData) -> PyResult<Field> {
        let f = &data.correlation.field;
        let shape = [f.grid.ny, f.grid.nx];
        let mut arrays = Vec::new();
        for c in dicurve::output::export::columns(f, Some(&data.strain)) {
            let name = if c.name == "subset" {
                "subset_px"
            } else {
                c.name
            };
            arrays.push((
                name,
                PyArray1::from_vec(py, c.values).reshape(shape)?.unbind(),
            ));
        }
        let codes: Vec<u8> = f.points.iter().map(|p| p.status.code()).collect();
        let status = PyArray1::from_vec(py, codes).reshape(shape)?.unbind();
        let sc: Vec<u8> = (0..f.grid.len())
            .map(|k| {
                data.strain
                    .status
                    .get(k)
                    .map_or(dicurve::StrainStatus::NoDisplacement.code(), |s| s.code())
            })
            .collect();
        let strain_status = PyArray1::from_vec(py, sc).reshape(shape)?.unbind();
        Ok(Field {
            data: Arc::new(data),
            arrays,
            status,
            strain_status,
        })
    }

    fn array(&self, py: Python<'_>, name: &str) -> Py<PyArray2<f64>> {
        self.arrays
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, a)| a.clone_ref(py))
            .expect("every export column is made")
    }

    /// `field.json` of this correlation, without timings.
    fn sidecar(&self) -> serde_json::Value {
        let d = &self.data;
        let run = FieldRun {
            reference: Source::new(d.reference.0.clone(), &d.reference.1),
            deformed: Source::new(d.deformed.0.clone(), &d.deformed.1),
            mask: d.mask.clone(),
            settings: &d.opts,
            correlation: &d.correlation,
            strain: &d.strain,
            px_per_mm: d.px_per_mm,
            formats: &dicurve::output::export::Format::DEFAULT,
            columns: None,
            maps_on: d.settings.maps_on,
            setup: None,
        };
        field_json(&run, None)
    }
}

// one `#[pymethods]` block: the array getters, then the rest
macro_rules! getters {
    ($($name:ident: $doc:literal),* $(,)?; $($rest:tt)*) => {
        #[pymethods]
        impl Field {
            $(
                #[doc = $doc]
                #[getter]
                fn $name(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
                    self.array(py, stringify!($name))
                }
            )*
            $($rest)*
        }
    };
}

getters! {
    x: "Grid point x in the reference frame (px).",
    y: "Grid point y in the reference frame (px).",
    u: "Displacement along x (px).",
    v: "Displacement along y (px).",
    exx: "Strain E_xx (dimensionless; the measure of the settings, Green–Lagrange by default).",
    eyy: "Strain E_yy (dimensionless).",
    exy: "Strain E_xy (dimensionless, tensor shear).",
    zncc: "Zero-normalised cross-correlation of the match (-1..1).",
    sigma_u: "Predicted standard deviation of u (px).",
    sigma_v: "Predicted standard deviation of v (px).",
    sigma_exx: "Predicted standard deviation of E_xx (dimensionless).",
    sigma_eyy: "Predicted standard deviation of E_yy (dimensionless).",
    sigma_exy: "Predicted standard deviation of E_xy (dimensionless).",
    subset_px: "Side of the subset each point was measured with (px).";
    /// Status code of each point, uint8 `(ny, nx)`: 0 ok, else why not (`status_names`).
    #[getter]
    fn status(&self, py: Python<'_>) -> Py<PyArray2<u8>> {
        self.status.clone_ref(py)
    }
    /// Strain status code of each point, uint8 `(ny, nx)` (0 ok).
    #[getter]
    fn strain_status(&self, py: Python<'_>) -> Py<PyArray2<u8>> {
        self.strain_status.clone_ref(py)
    }
    /// The names of the status codes, indexed by code (`"ok"`, `"outside-mask"`, ...).
    #[getter]
    fn status_names(&self) -> Vec<&'static str> {
        dicurve::Status::ALL.map(|s| s.name()).to_vec()
    }
    /// The grid: x0, y0 (px), step (px), nx, ny.
    #[getter]
    fn grid(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.data.correlation.field.grid)
    }
    /// Points measured ok.
    #[getter]
    fn valid(&self) -> usize {
        self.data.correlation.field.valid_count()
    }
    /// The `[dic]` settings of the correlation (every key, defaults filled in).
    #[getter]
    fn settings(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.data.settings)
    }
    /// The correlation's timings (s).
    #[getter]
    fn timings(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.data.correlation.timings)
    }
    /// In a sequence, the index of the frame this one was correlated against (0: the first).
    #[getter]
    fn reference_index(&self) -> Option<usize> {
        self.data.reference_index
    }
    /// The measurement specification table: rows of part, item, value, unit, source.
    #[getter]
    fn specification(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.sidecar()["specification"])
    }
    /// `field.json` as `dicurve correlate` writes it (without its timings).
    fn metadata(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.sidecar())
    }
    /// `field.csv` as `dicurve correlate` writes it: the standard columns, or `columns` as its
    /// `--fields` takes them (`"all"`, `"default,e1,e2"`, ...; mm columns need `px_per_mm`).
    #[pyo3(signature = (columns = None))]
    fn to_csv(&self, columns: Option<&str>) -> PyResult<String> {
        let (f, s) = (&self.data.correlation.field, &self.data.strain);
        match columns {
            None => Ok(dicurve::output::export::field_csv(f, Some(s))),
            Some(c) => {
                use dicurve::output::columns::{field_csv_columns, parse_columns};
                let cols = parse_columns(c).or_raise()?;
                field_csv_columns(f, Some(s), &cols, self.data.px_per_mm).or_raise()
            }
        }
    }
    /// Derived quantities of the strain (the settings' measure), `(ny, nx)` arrays, NaN where the
    /// strain is not ok: principal strains `e1` >= `e2` (dimensionless), `angle_deg` of e1 from
    /// x, `max_shear`, `eq_strain` (von Mises equivalent), `rotation_deg` (rigid rotation).
    #[getter]
    fn derived<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (f, s) = (&self.data.correlation.field, &self.data.strain);
        let shape = [f.grid.ny, f.grid.nx];
        let d: Vec<Option<dicurve::strain::measure::Derived>> =
            (0..f.grid.len()).map(|k| s.derived(k)).collect();
        type Get = fn(&dicurve::strain::measure::Derived) -> f64;
        let parts: [(&str, Get); 6] = [
            ("e1", |x| x.e1),
            ("e2", |x| x.e2),
            ("angle_deg", |x| x.angle_deg),
            ("max_shear", |x| x.max_shear),
            ("eq_strain", |x| x.equivalent),
            ("rotation_deg", |x| x.rotation_deg),
        ];
        let out = PyDict::new(py);
        for (name, get) in parts {
            let v: Vec<f64> = d.iter().map(|x| x.as_ref().map_or(f64::NAN, get)).collect();
            out.set_item(name, PyArray1::from_vec(py, v).reshape(shape)?)?;
        }
        Ok(out)
    }
    /// Every array by name, with `status_names`, `grid`, `settings` and `metadata`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, a) in &self.arrays {
            d.set_item(*n, a.bind(py))?;
        }
        d.set_item("status", self.status.bind(py))?;
        d.set_item("strain_status", self.strain_status.bind(py))?;
        d.set_item("status_names", self.status_names())?;
        d.set_item("grid", self.grid(py)?)?;
        d.set_item("settings", self.settings(py)?)?;
        d.set_item("metadata", self.metadata(py)?)?;
        Ok(d)
    }
    fn __repr__(&self) -> String {
        let f = &self.data.correlation.field;
        format!(
            "Field({} x {} points, {} ok, step {} px)",
            f.grid.nx,
            f.grid.ny,
            f.valid_count(),
            f.grid.step
        )
    }
}
