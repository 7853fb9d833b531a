//! Frames in: a path, a `Frame`, or a 2-D array (uint8 or uint16 words, the bit depth given or
//! detected as for a file's words; float32/float64 fractions of full scale in `0..1`), copied
//! once into the library's buffer; and `read_frame` with the `Frame` it returns.

use crate::errors::OrRaise;
use dicurve::image::DepthOverride;
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A frame as given, before decoding or normalising (done on the worker thread).
pub(crate) enum Input {
    /// A file.
    Path(PathBuf),
    /// A frame already read.
    Frame(Arc<dicurve::Frame>),
    /// Storage words of `bits` (8 or 16) bits.
    Words(usize, usize, Vec<u16>, u8),
    /// Fractions of full scale.
    Pixels(usize, usize, Vec<f32>),
}

impl Input {
    /// How the frame is named in messages and `field.json`.
    pub(crate) fn name(&self) -> String {
        match self {
            Input::Path(p) => p.display().to_string(),
            _ => "<array>".to_string(),
        }
    }

    /// The decoded, normalised frame.
    pub(crate) fn load(self, depth: DepthOverride) -> dicurve::Result<Arc<dicurve::Frame>> {
        match self {
            Input::Path(p) => dicurve::read_frame(&p, depth).map(Arc::new),
            Input::Frame(f) => Ok(f),
            Input::Words(w, h, words, bits) => {
                dicurve::Frame::from_words(w, h, words, bits, depth).map(Arc::new)
            }
            Input::Pixels(w, h, data) => dicurve::Frame::from_pixels(w, h, data).map(Arc::new),
        }
    }
}

/// `obj` as an input frame (`what` names it in errors).
pub(crate) fn input(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Input> {
    if let Ok(f) = obj.cast::<Frame>() {
        return Ok(Input::Frame(f.borrow().frame.clone()));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, u16>>() {
        let (h, w) = (a.shape()[0], a.shape()[1]);
        let words = match a.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => a.as_array().iter().copied().collect(),
        };
        return Ok(Input::Words(w, h, words, 16));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, u8>>() {
        let (h, w) = (a.shape()[0], a.shape()[1]);
        return Ok(Input::Words(
            w,
            h,
            a.as_array().iter().map(|&v| u16::from(v)).collect(),
            8,
        ));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f32>>() {
        let (h, w) = (a.shape()[0], a.shape()[1]);
        let data = match a.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => a.as_array().iter().copied().collect(),
        };
        return Ok(Input::Pixels(w, h, data));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let (h, w) = (a.shape()[0], a.shape()[1]);
        return Ok(Input::Pixels(
            w,
            h,
            a.as_array().iter().map(|&v| v as f32).collect(),
        ));
    }
    if obj.hasattr("ndim")? {
        return Err(crate::errors::value(format!(
            "{what}: expected a 2-D array of uint8, uint16, float32 or float64, got {} of dtype {}",
            obj.getattr("ndim")
                .map(|n| format!("{n}-D"))
                .unwrap_or_default(),
            obj.getattr("dtype")
                .map(|d| d.to_string())
                .unwrap_or_default()
        )));
    }
    match obj.extract::<PathBuf>() {
        Ok(p) => Ok(Input::Path(p)),
        Err(_) => Err(crate::errors::value(format!(
            "{what}: expected a path, a Frame or a 2-D array, got {}",
            obj.get_type().name()?
        ))),
    }
}

/// A bit-depth statement (`None`: detect): `auto`, `14` (as-is) or `14msb`, or an int.
pub(crate) fn depth(obj: Option<&Bound<'_, PyAny>>) -> PyResult<DepthOverride> {
    match obj {
        None => Ok(DepthOverride::Auto),
        Some(o) => {
            let s = match o.extract::<u32>() {
                Ok(n) => n.to_string(),
                Err(_) => o.extract::<String>()?,
            };
            s.parse::<DepthOverride>().or_raise()
        }
    }
}

/// A decoded frame: the pixels normalised to `[0, 1]` (fractions of full scale), the bit depth
/// and how it was found, the saturated pixels.
#[pyclass(module = "dicurve", frozen)]
pub struct Frame {
    pub(crate) frame: Arc<dicurve::Frame>,
}

#[pymethods]
impl Frame {
    /// The pixels, float32 `(height, width)`, fractions of full scale in `[0, 1]` (a copy).
    #[getter]
    fn image<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let i = &self.frame.image;
        numpy::PyArray1::from_slice(py, i.data()).reshape([i.height(), i.width()])
    }
    /// Saturated pixels (at full scale), bool `(height, width)`: left out of every subset.
    #[getter]
    fn saturated<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let i = &self.frame.image;
        numpy::PyArray1::from_vec(py, i.saturated()).reshape([i.height(), i.width()])
    }
    /// Width (px).
    #[getter]
    fn width(&self) -> usize {
        self.frame.image.width()
    }
    /// Height (px).
    #[getter]
    fn height(&self) -> usize {
        self.frame.image.height()
    }
    /// Bits of the sensor's codes (0 for float input, which has none).
    #[getter]
    fn bit_depth(&self) -> u8 {
        self.frame.info.bit_depth
    }
    /// How the codes sit in their words: `as-is` or `msb-aligned`.
    #[getter]
    fn storage(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.frame.info.storage)
    }
    /// Where the bit depth came from (`--bit-depth` for a given one, `file metadata`,
    /// `pixel values`, `word size`).
    #[getter]
    fn depth_source(&self) -> &'static str {
        self.frame.info.depth_source.describe()
    }
    /// Every fact of the frame (container, word bits, bit depth, storage, notes, ...).
    #[getter]
    fn info(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.frame.info)
    }
    fn __repr__(&self) -> String {
        let i = &self.frame.info;
        format!(
            "Frame({} x {} px, {} bits {:?} from {})",
            i.width,
            i.height,
            i.bit_depth,
            i.storage,
            i.depth_source.describe()
        )
    }
}

/// `read_frame(path, *, bit_depth=None) -> Frame`: a frame file (TIFF, PNG, PGM/PPM, BMP,
/// JPEG) or a 2-D array, decoded and normalised; the bit depth detected unless given (`"14"`
/// as-is, `"14msb"` MSB-aligned).
#[pyfunction]
#[pyo3(signature = (path, *, bit_depth = None))]
pub(crate) fn read_frame(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    bit_depth: Option<&Bound<'_, PyAny>>,
) -> PyResult<Frame> {
    let d = depth(bit_depth)?;
    let i = input(path, "path")?;
    let frame = crate::wait::run(py, None, move || i.load(d).or_raise())?;
    Ok(Frame { frame })
}
