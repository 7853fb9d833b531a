//! Writing the result set of one correlated frame pair into a folder: the exports of the
//! chosen formats ([`render_outputs`]) and the `field.json` sidecar ([`field_json`](crate::output::sidecar::field_json)), each file
//! written atomically ([`crate::io::write_atomic`]), the sidecar last. `dicurve correlate` and
//! `process` (per front frame) both call [`write_field_set`], so they write the same files.

use crate::error::{Error, Result};
use crate::field::Field;
use crate::image::Image;
use crate::io::{create_dir, write_atomic};
use crate::output::export::{render_outputs, Files, Format, Outputs};
use crate::output::sidecar::{
    field_json_untimed, source_stats, strain_sidecar, with_times, FieldRun, RunTimes,
};
use crate::strain::StrainField;
use std::path::Path;
use std::time::Instant;

/// Writes the exports of `run` and its `field.json` into `dir` (created if missing).
/// `times` are the caller's seconds for reading the frames and fitting the strain, written
/// into `field.json` with the seconds of the writing; `None` leaves every timing out of it
/// ([`field_json`](crate::output::sidecar::field_json)). Returns the names of the files written, in order.
pub fn write_field_set(
    dir: &Path,
    run: &FieldRun,
    times: Option<(f64, f64)>,
) -> Result<Vec<String>> {
    let t = Instant::now();
    create_dir(dir)?;
    // the exports and the sidecar (the frames' statistics, the specification), side by side
    let (files, json) = rayon::join(
        || {
            render_outputs(&Outputs {
                field: &run.correlation.field,
                strain: Some(run.strain),
                reference: Some(&run.reference.frame.image),
                px_per_mm: run.px_per_mm,
                formats: run.formats,
                columns: run.columns,
                maps_on: run.maps_on,
                deformed: Some(&run.deformed.frame.image),
            })
        },
        || field_json_untimed(run, source_stats(run)),
    );
    let mut names = write_files(dir, files?)?;
    let times = times.map(|(load_s, strain_s)| RunTimes {
        load_s,
        strain_s,
        write_s: t.elapsed().as_secs_f64(),
    });
    write_json(
        &dir.join("field.json"),
        &with_times(run, json, times.as_ref()),
    )?;
    names.push("field.json".to_string());
    Ok(names)
}

/// The strain recomputed from a field table (`dicurve strain`): its exports and `strain.json`.
pub struct StrainSet<'a> {
    /// The field file the strain was computed from, as the user named it.
    pub field_file: String,
    /// The field read from it.
    pub field: &'a Field,
    /// The strain.
    pub strain: &'a StrainField,
    /// The subset size of the correlation (px; enters the VSG only).
    pub subset: usize,
    /// The reference image, for the PNG maps.
    pub reference: Option<&'a Image>,
    /// Image scale (px per mm), if known.
    pub px_per_mm: Option<f64>,
    /// The exports to write.
    pub formats: &'a [Format],
    /// The columns of `field.csv`; `None` = the standard set.
    pub columns: Option<&'a [crate::output::columns::FieldColumn]>,
}

/// Writes the exports of a recomputed strain and its `strain.json` into `dir` (created if
/// missing); returns the names of the files written.
pub fn write_strain_set(dir: &Path, s: &StrainSet) -> Result<Vec<String>> {
    create_dir(dir)?;
    let mut names = write_files(
        dir,
        render_outputs(&Outputs {
            field: s.field,
            strain: Some(s.strain),
            reference: s.reference,
            px_per_mm: s.px_per_mm,
            formats: s.formats,
            columns: s.columns,
            maps_on: crate::output::export::MapsOn::Reference,
            deformed: None,
        })?,
    )?;
    let json = strain_sidecar(
        &s.field_file,
        s.field,
        s.strain,
        s.subset,
        s.px_per_mm,
        s.formats,
    );
    write_json(&dir.join("strain.json"), &json)?;
    names.push("strain.json".to_string());
    Ok(names)
}

/// Writes named files into `dir`, each atomically; returns their names.
pub(crate) fn write_files(dir: &Path, files: Files) -> Result<Vec<String>> {
    // one I/O thread per file (a set of exports is a dozen files): each waits for its own
    // flush to the disk, and the flushes overlap instead of queueing behind the compute threads
    std::thread::scope(|scope| {
        let jobs: Vec<_> = files
            .into_iter()
            .map(|(name, bytes)| {
                scope.spawn(move || write_atomic(&dir.join(&name), &bytes).map(|()| name))
            })
            .collect();
        jobs.into_iter()
            .map(|j| {
                j.join()
                    .unwrap_or_else(|_| Err(Error::param("a file writer thread panicked")))
            })
            .collect()
    })
}

/// Writes a JSON value, pretty-printed, atomically.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(|e| Error::Encode {
        what: path.display().to_string(),
        reason: e.to_string(),
    })?;
    write_atomic(path, text.as_bytes())
}
