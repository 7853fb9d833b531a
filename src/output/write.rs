//! Writing the result set of one correlated frame pair into a folder: the exports of the
//! chosen formats ([`render_outputs`]) and the `field.json` sidecar ([`field_json`]), each file
//! written atomically ([`crate::io::write_atomic`]), the sidecar last. `dicurve correlate` and
//! `process` (per front frame) both call [`write_field_set`], so they write the same files.

use crate::error::{Error, Result};
use crate::io::{create_dir, write_atomic};
use crate::output::export::{render_outputs, Outputs};
use crate::output::sidecar::{field_json, FieldRun, RunTimes};
use std::path::Path;
use std::time::Instant;

/// Writes the exports of `run` and its `field.json` into `dir` (created if missing); `load_s`
/// and `strain_s` are the caller's seconds for reading the frames and fitting the strain.
/// Returns the names of the files written, in order.
pub fn write_field_set(
    dir: &Path,
    run: &FieldRun,
    load_s: f64,
    strain_s: f64,
) -> Result<Vec<String>> {
    let t = Instant::now();
    create_dir(dir)?;
    let mut names = Vec::new();
    for (name, bytes) in render_outputs(&Outputs {
        field: &run.correlation.field,
        strain: Some(run.strain),
        reference: Some(&run.reference.frame.image),
        px_per_mm: run.px_per_mm,
        formats: run.formats,
    })? {
        write_atomic(&dir.join(&name), &bytes)?;
        names.push(name);
    }
    let times = RunTimes {
        load_s,
        strain_s,
        write_s: t.elapsed().as_secs_f64(),
    };
    let json = field_json(run, &times);
    let text = serde_json::to_string_pretty(&json).map_err(|e| Error::Encode {
        what: "field.json".into(),
        reason: e.to_string(),
    })?;
    write_atomic(&dir.join("field.json"), text.as_bytes())?;
    names.push("field.json".to_string());
    Ok(names)
}
