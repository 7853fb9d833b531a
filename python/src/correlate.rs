//! `correlate(reference, deformed, **options) -> Field` for one pair, and `Correlator`, which
//! prepares a reference once and follows a sequence of frames: with the `reference` setting
//! `fixed` as `process` does (each frame against the reference, starting from the previous
//! frame's field scaled by `(Φ0/Φ0_prev)²` when the fields are given,
//! [`dicurve::process::next_guess`]), with `incremental` or `auto` by the library's tracker
//! ([`dicurve::correlate::tracking::Tracker`]). Options are the `[dic]` keys ([`crate::settings`]); `mask` (a mask image's path, or
//! a bool array, true = measured), `px_per_mm` (for shapes in mm) and `threads` are the call's.

use crate::arrays::{input, Input};
use crate::errors::OrRaise;
use crate::field::{Field, FieldData};
use dicurve::correlate::shapes::{region_mask, resolve_shapes};
use dicurve::correlate::tracking::{AutoLimits, ReferenceMode, Tracker};
use dicurve::process::capture::DicSettings;
use dicurve::Mask;
use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// A mask as given.
enum MaskInput {
    /// A mask image (brighter than half scale = measured).
    Path(PathBuf),
    /// Per pixel, true = measured: width, height, row-major flags.
    Inside(usize, usize, Vec<bool>),
}

fn mask_input(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<MaskInput>> {
    let Some(o) = obj else { return Ok(None) };
    if let Ok(a) = o.extract::<PyReadonlyArray2<'_, bool>>() {
        let (h, w) = (a.shape()[0], a.shape()[1]);
        return Ok(Some(MaskInput::Inside(
            w,
            h,
            a.as_array().iter().copied().collect(),
        )));
    }
    match o.extract::<PathBuf>() {
        Ok(p) => Ok(Some(MaskInput::Path(p))),
        Err(_) => Err(crate::errors::value(
            "mask: expected a mask image's path or a 2-D bool array",
        )),
    }
}

impl MaskInput {
    fn name(&self) -> String {
        match self {
            MaskInput::Path(p) => p.display().to_string(),
            MaskInput::Inside(..) => "<array>".into(),
        }
    }
}

/// The region measured on `w x h` frames: the mask and the settings' shapes (as the CLI's
/// `--mask` and `--roi-file`, the library's [`region_mask`]).
fn region(
    m: Option<MaskInput>,
    s: &DicSettings,
    px_per_mm: Option<f64>,
    (w, h): (usize, usize),
) -> dicurve::Result<Option<Mask>> {
    let mask = match m {
        None => None,
        Some(MaskInput::Path(p)) => Some(Mask::from_image(
            &dicurve::read_frame(&p, Default::default())?.image,
        )),
        Some(MaskInput::Inside(width, height, inside)) => Some(Mask {
            width,
            height,
            inside,
        }),
    };
    let shapes = resolve_shapes(&s.shapes, px_per_mm).map_err(|(i, e)| {
        dicurve::Error::InvalidParameter {
            key: Some(e.key),
            reason: format!("shapes[{i}].{}: {}", e.key, e.reason),
        }
    })?;
    region_mask(&shapes, mask.as_ref(), w, h)
}

/// The settings of the keyword arguments (a `bit_depth` given as a number made the text the
/// setting takes).
fn settings_of(
    options: Option<&Bound<'_, PyDict>>,
    px_per_mm: Option<f64>,
) -> PyResult<DicSettings> {
    if let Some(d) = options {
        if let Some(b) = d.get_item("bit_depth")? {
            if let Ok(n) = b.extract::<u32>() {
                d.set_item("bit_depth", n.to_string())?;
            }
        }
    }
    crate::settings::dic_settings(crate::json::kwargs(options)?, px_per_mm)
}

fn bit_depth(s: &DicSettings) -> PyResult<dicurve::DepthOverride> {
    match s.bit_depth.as_deref() {
        None => Ok(Default::default()),
        Some(b) => b.parse().or_raise(),
    }
}

/// `correlate(reference, deformed, *, mask=None, px_per_mm=None, threads=None, **options)
/// -> Field`: the displacement and strain field of a pair, as `dicurve correlate` computes it.
#[pyfunction]
#[pyo3(signature = (reference, deformed, /, *, mask = None, px_per_mm = None, threads = None, **options))]
pub(crate) fn correlate(
    py: Python<'_>,
    reference: &Bound<'_, PyAny>,
    deformed: &Bound<'_, PyAny>,
    mask: Option<&Bound<'_, PyAny>>,
    px_per_mm: Option<f64>,
    threads: Option<usize>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Field> {
    let settings = settings_of(options, px_per_mm)?;
    dicurve::scale::check(px_per_mm).or_raise()?;
    let depth = bit_depth(&settings)?;
    let (ri, di) = (input(reference, "reference")?, input(deformed, "deformed")?);
    let m = mask_input(mask)?;
    let data = crate::wait::run(py, threads, move || {
        work_pair(ri, di, m, settings, px_per_mm, depth).or_raise()
    })?;
    Field::new(py, data)
}

fn work_pair(
    ri: Input,
    di: Input,
    m: Option<MaskInput>,
    settings: DicSettings,
    px_per_mm: Option<f64>,
    depth: dicurve::DepthOverride,
) -> dicurve::Result<FieldData> {
    let names = (ri.name(), di.name());
    let (r, d) = (ri.load(depth)?, di.load(depth)?);
    let (w, h) = (r.image.width(), r.image.height());
    dicurve::correlate::check_sizes(w, h, &d.image)?;
    let mask_name = m.as_ref().map(MaskInput::name);
    let region = region(m, &settings, px_per_mm, (w, h))?;
    let opts = settings.correlate_options();
    let correlation = dicurve::correlate(&r.image, &d.image, &opts, region.as_ref(), None)?;
    let strain = settings.strain_of(&correlation.field, &opts)?;
    Ok(FieldData {
        correlation,
        strain,
        reference: (names.0, r),
        deformed: (names.1, d),
        mask: mask_name,
        settings,
        opts,
        px_per_mm,
        reference_index: None,
    })
}

/// How a `Correlator` follows its frames.
enum Sequence {
    /// Against the reference, from the last ok frame's field and its nominal field.
    Fixed(
        Box<dicurve::Correlator>,
        Option<(dicurve::Field, Option<f64>)>,
    ),
    /// The tracker of an incremental or auto reference.
    Tracked(Box<Tracker>),
}

/// A reference prepared once, and a sequence of frames followed against it (module docs):
/// `Correlator(reference, *, mask=None, px_per_mm=None, threads=None, **options)`, then
/// `correlate(frame) -> Field` for each frame in order. The `reference` option says how the
/// reference moves: `fixed` (every frame against the first), `incremental` (against the
/// previous one), `auto` (against the first until the correlation degrades).
#[pyclass(module = "dicurve", frozen)]
pub struct Correlator {
    sequence: Arc<Mutex<Sequence>>,
    reference: (String, Arc<dicurve::Frame>),
    mask: Option<String>,
    settings: DicSettings,
    px_per_mm: Option<f64>,
    threads: Option<usize>,
}

#[pymethods]
impl Correlator {
    #[new]
    #[pyo3(signature = (reference, /, *, mask = None, px_per_mm = None, threads = None, **options))]
    fn new(
        py: Python<'_>,
        reference: &Bound<'_, PyAny>,
        mask: Option<&Bound<'_, PyAny>>,
        px_per_mm: Option<f64>,
        threads: Option<usize>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Correlator> {
        let settings = settings_of(options, px_per_mm)?;
        dicurve::scale::check(px_per_mm).or_raise()?;
        let depth = bit_depth(&settings)?;
        let ri = input(reference, "reference")?;
        let m = mask_input(mask)?;
        let s = settings.clone();
        let (sequence, reference, mask) = crate::wait::run(py, threads, move || {
            let name = ri.name();
            let r = ri.load(depth).or_raise()?;
            let mask_name = m.as_ref().map(MaskInput::name);
            let region =
                region(m, &s, px_per_mm, (r.image.width(), r.image.height())).or_raise()?;
            let opts = s.correlate_options();
            let seq = if s.reference == ReferenceMode::Fixed {
                let prepared =
                    dicurve::correlate::PreparedReference::new(&r.image, &opts, region.as_ref())
                        .or_raise()?;
                Sequence::Fixed(Box::new(dicurve::Correlator::from_prepared(prepared)), None)
            } else {
                Sequence::Tracked(Box::new(
                    Tracker::new(
                        &r.image,
                        &opts,
                        region.as_ref(),
                        s.reference,
                        AutoLimits::default(),
                    )
                    .or_raise()?,
                ))
            };
            Ok((seq, (name, r), mask_name))
        })?;
        Ok(Correlator {
            sequence: Arc::new(Mutex::new(sequence)),
            reference,
            mask,
            settings,
            px_per_mm,
            threads,
        })
    }

    /// The next frame of the sequence: its field at the reference's grid points (the
    /// displacement accumulated since the reference). `field`: the frame's nominal field Φ0
    /// (MV/m, or any quantity proportional to it, the same for every frame): with `fixed`, the
    /// previous frame's displacement times `(Φ0/Φ0_prev)²` starts this one, as in `process`.
    #[pyo3(signature = (frame, *, field = None))]
    fn correlate(
        &self,
        py: Python<'_>,
        frame: &Bound<'_, PyAny>,
        field: Option<f64>,
    ) -> PyResult<Field> {
        let fi = input(frame, "frame")?;
        let depth = bit_depth(&self.settings)?;
        let sequence = self.sequence.clone();
        let (settings, reference, mask, px_per_mm) = (
            self.settings.clone(),
            self.reference.clone(),
            self.mask.clone(),
            self.px_per_mm,
        );
        let data = crate::wait::run(py, self.threads, move || {
            let name = fi.name();
            let d = fi.load(depth).or_raise()?;
            let mut seq = sequence.lock().map_err(|_| {
                crate::errors::raise(
                    crate::errors::Kind::Base,
                    "an earlier frame failed inside the sequence".into(),
                )
            })?;
            let (correlation, reference_index) = match &mut *seq {
                Sequence::Fixed(c, last) => {
                    let guess = last.as_ref().and_then(|(f, prev)| {
                        dicurve::process::next_guess(f, dicurve::process::guess_ratio(*prev, field))
                    });
                    let cor = c.correlate_from(&d.image, guess.as_ref()).or_raise()?;
                    // the last frame correlated is the next one's start, as in `process`
                    *last = Some((cor.field.clone(), field));
                    (cor, 0)
                }
                Sequence::Tracked(t) => {
                    let tracked = t.next(&d.image).or_raise()?;
                    let mut cor = tracked.increment;
                    cor.field = tracked.field;
                    (cor, tracked.reference_index)
                }
            };
            drop(seq);
            let opts = settings.correlate_options();
            let strain = settings.strain_of(&correlation.field, &opts).or_raise()?;
            Ok(FieldData {
                correlation,
                strain,
                reference,
                deformed: (name, d),
                mask,
                settings,
                opts,
                px_per_mm,
                reference_index: Some(reference_index),
            })
        })?;
        Field::new(py, data)
    }

    /// The `[dic]` settings (every key, defaults filled in).
    #[getter]
    fn settings(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        crate::json::to_py(py, &self.settings)
    }
}
