//! `synth(width, height, ...) -> dict`: an analytic speckle pair with its exact truth
//! ([`dicurve::synth::SpeckleCase`]), or a side view (`side={...}`,
//! [`dicurve::synth::SideViewParams`]): the frames as float32 arrays (fractions of full scale)
//! and, with `bits`, as the uint16 words a file of that depth stores. Parameters are the
//! library's (its names, its defaults for absent keys).

use crate::errors::OrRaise;
use dicurve::synth::truth::{side_truth, speckle_truth, Storage};
use dicurve::synth::{
    add_noise, render_side_view, Deformation, SideViewParams, SpeckleCase, SpeckleParams,
};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `value` merged over the serialised `default` and deserialised (unknown keys an error).
fn merged<T: serde::Serialize + serde::de::DeserializeOwned>(
    default: &T,
    value: serde_json::Value,
    what: &str,
) -> PyResult<T> {
    let mut base =
        serde_json::to_value(default).map_err(|e| crate::errors::value(e.to_string()))?;
    if let (Some(b), serde_json::Value::Object(v)) = (base.as_object_mut(), value) {
        b.extend(v);
    }
    serde_json::from_value(base).map_err(|e| {
        let m = e.to_string();
        crate::errors::value(format!(
            "{what}: {}",
            m.split(" at line ").next().unwrap_or(&m)
        ))
    })
}

fn arrays<'py>(
    py: Python<'py>,
    d: &Bound<'py, PyDict>,
    name: &str,
    img: &dicurve::Image,
    bits: Option<u8>,
    msb: bool,
) -> PyResult<()> {
    let shape = [img.height(), img.width()];
    d.set_item(name, PyArray1::from_slice(py, img.data()).reshape(shape)?)?;
    if let Some(b) = bits {
        let stored = dicurve::image::quantise(img, b, msb).or_raise()?;
        d.set_item(
            format!("{name}_words"),
            PyArray1::from_vec(py, stored.words).reshape(shape)?,
        )?;
    }
    Ok(())
}

/// `synth(width, height, *, deformation=None, speckle=None, supersample=None, noise=None,
/// side=None, bits=None, msb=False, threads=None) -> dict`.
#[pyfunction]
#[pyo3(signature = (width, height, *, deformation = None, speckle = None, supersample = None, noise = None, side = None, bits = None, msb = false, threads = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn synth<'py>(
    py: Python<'py>,
    width: usize,
    height: usize,
    deformation: Option<&Bound<'py, PyAny>>,
    speckle: Option<&Bound<'py, PyAny>>,
    supersample: Option<usize>,
    noise: Option<f64>,
    side: Option<&Bound<'py, PyAny>>,
    bits: Option<u8>,
    msb: bool,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let storage = Storage {
        bits: bits.unwrap_or(16),
        msb_aligned: msb,
    };
    let out = PyDict::new(py);
    if let Some(s) = side {
        let p: SideViewParams = merged(
            &SideViewParams {
                width,
                height,
                ..Default::default()
            },
            crate::json::from_py(s)?,
            "side",
        )?;
        let noise = noise.unwrap_or(0.0);
        let seed = SpeckleParams::default().seed;
        let (img, truth) = crate::wait::run(py, threads, move || {
            let mut img = render_side_view(&p).or_raise()?;
            add_noise(&mut img, noise, seed).or_raise()?;
            let t = side_truth(&p, noise, storage).or_raise()?;
            Ok((img, t))
        })?;
        arrays(py, &out, "side", &img, bits, msb)?;
        out.set_item("truth", crate::json::to_py(py, &truth)?)?;
        return Ok(out);
    }
    let def: Deformation = match deformation {
        Some(d) => serde_json::from_value(crate::json::from_py(d)?)
            .map_err(|e| crate::errors::value(format!("deformation: {e}")))?,
        None => Deformation::translation(0.0, 0.0),
    };
    let mut case = SpeckleCase::new(width, height, def);
    if let Some(s) = speckle {
        case.speckle = merged(&case.speckle, crate::json::from_py(s)?, "speckle")?;
    }
    if let Some(n) = supersample {
        case.supersample = n;
    }
    if let Some(n) = noise {
        case.noise = n;
    }
    let name = serde_json::to_value(&case.deformation)
        .ok()
        .and_then(|v| v["kind"].as_str().map(String::from))
        .unwrap_or_default();
    let c = case.clone();
    let (r, d) = crate::wait::run(py, threads, move || {
        c.speckle.validate().or_raise()?;
        c.deformation.validate().or_raise()?;
        c.render().or_raise()
    })?;
    arrays(py, &out, "reference", &r, bits, msb)?;
    arrays(py, &out, "deformed", &d, bits, msb)?;
    out.set_item(
        "truth",
        crate::json::to_py(py, &speckle_truth(&name, &case, storage))?,
    )?;
    Ok(out)
}
