//! `correlate`, `strain` and `profile`: a displacement and strain field from a frame pair,
//! strain recomputed from a `field.csv`, and a line profile through one.

use crate::args::*;
use anyhow::{Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::read_frame;
use dicurve::output::export::Format;
use dicurve::output::fieldio::parse_field_table;
use dicurve::output::sidecar::{FieldRun, Source};
use dicurve::output::write::{write_field_set, write_strain_set, StrainSet};
use dicurve::strain::window_choice::strain_with;

pub(crate) fn cmd_correlate(a: &CorrelateArgs) -> Result<bool> {
    use dicurve::correlate::correlate;
    let t0 = std::time::Instant::now();
    let depth: DepthOverride = a.input.bit_depth.parse()?;
    let opts = a.dic.options()?;
    // every option before any work
    let formats = Format::parse_list(&a.formats)?;
    check_scale(a.px_per_mm)?;
    let columns = field_columns(a.fields.as_deref(), a.px_per_mm)?;
    let strain_options = a.strain.options()?;
    let strain_target = a.strain.target()?;
    let claim = crate::output_claim(
        "correlate",
        &a.output,
        input_files(&[&a.reference, &a.deformed], &a.input),
        dicurve::output::export::file_names(&formats),
        a.force,
    );
    dicurve::output::guard::check(&claim)?;
    let (r, d) = rayon::join(
        || read_frame(&a.reference, depth),
        || read_frame(&a.deformed, depth),
    );
    let (r, d) = (r?, d?);
    for n in dicurve::correlate::pair_notes(
        (&a.reference.display().to_string(), &r.info),
        (&a.deformed.display().to_string(), &d.info),
    ) {
        tell!("note: {n}");
    }
    dicurve::correlate::check_sizes(r.image.width(), r.image.height(), &d.image).with_context(
        || {
            format!(
                "correlating {} against {}",
                a.deformed.display(),
                a.reference.display()
            )
        },
    )?;
    let mask = read_mask(&a.input, a.px_per_mm, (r.image.width(), r.image.height()))?;
    // the folder is taken (and made) once the inputs are known to be good
    let _lock = dicurve::output::guard::claim(&claim)?;
    let load_s = t0.elapsed().as_secs_f64();
    let c = correlate(&r.image, &d.image, &opts, mask.as_ref(), None).with_context(|| {
        format!(
            "correlating {} against {}",
            a.deformed.display(),
            a.reference.display()
        )
    })?;
    let t1 = std::time::Instant::now();
    let strain = strain_with(
        &c.field,
        &strain_options,
        opts.subset_of(&c.field),
        strain_target,
    )?;
    let strain_s = t1.elapsed().as_secs_f64();
    let run = FieldRun {
        reference: Source::new(a.reference.display().to_string(), &r),
        deformed: Source::new(a.deformed.display().to_string(), &d),
        mask: a.input.mask.as_ref().map(|p| p.display().to_string()),
        settings: &opts,
        correlation: &c,
        strain: &strain,
        px_per_mm: a.px_per_mm,
        formats: &formats,
        columns: columns.as_deref(),
        maps_on: a.maps_on,
        setup: None,
    };
    write_field_set(&a.output, &run, Some((load_s, strain_s)))?;
    let (n, valid) = (c.field.points.len(), c.field.valid_count());
    let sides = dicurve::output::sidecar::SubsetSummary::of(&c.field, &opts);
    let grown = match (sides.median_px, sides.max_px) {
        (Some(median), Some(max)) if opts.auto_subset => {
            format!(
                ", subsets chosen per point for σ ≤ {} px: median {median} px, largest {max} px",
                opts.max_sigma
            )
        }
        (_, Some(max)) if sides.grown > 0 => {
            format!(", {} with subsets grown up to {max} px", sides.grown)
        }
        _ => String::new(),
    };
    say!(
        "{} of {} points valid ({:.1} %{grown}); correlation {:.3} s ({:.0} points/s, {} threads); wrote {}",
        valid,
        n,
        100.0 * valid as f64 / n.max(1) as f64,
        c.timings.total_s,
        n as f64 / c.timings.total_s.max(1e-12),
        rayon::current_num_threads(),
        a.output.display()
    );
    for w in c.warnings(&opts) {
        tell!("warning: {w}");
    }
    Ok(true)
}

/// The frames, mask and ROI file a command reads.
pub(crate) fn input_files(
    frames: &[&std::path::PathBuf],
    input: &InputArgs,
) -> Vec<std::path::PathBuf> {
    let mut v: Vec<std::path::PathBuf> = frames.iter().map(|p| p.to_path_buf()).collect();
    v.extend(input.mask.iter().cloned());
    v.extend(input.roi_file.iter().cloned());
    v
}

/// The region to measure on `width x height` frames: the mask image (pixels brighter than half
/// scale are measured) and the shapes of the ROI file, when given.
pub(crate) fn read_mask(
    input: &InputArgs,
    px_per_mm: Option<f64>,
    (width, height): (usize, usize),
) -> Result<Option<dicurve::correlate::Mask>> {
    use dicurve::correlate::shapes::{region_mask, resolve_shapes, RoiFile};
    let mask = match &input.mask {
        Some(p) => Some(dicurve::correlate::Mask::from_image(
            &read_frame(p, DepthOverride::Auto)?.image,
        )),
        None => None,
    };
    let shapes = match &input.roi_file {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading --roi-file {}", p.display()))?;
            let file: RoiFile =
                toml::from_str(&text).with_context(|| format!("--roi-file {}", p.display()))?;
            resolve_shapes(&file.all_shapes(), px_per_mm).map_err(|(i, e)| {
                anyhow::anyhow!(
                    "--roi-file {}: [[shapes]] {}, key `{}`: {}",
                    p.display(),
                    i + 1,
                    e.key,
                    e.reason
                )
            })?
        }
        None => Vec::new(),
    };
    region_mask(&shapes, mask.as_ref(), width, height).context("--mask")
}

/// The library's scale check, in the words of the `--px-per-mm` option.
pub(crate) fn check_scale(px_per_mm: Option<f64>) -> Result<()> {
    dicurve::scale::check(px_per_mm).map_err(|e| match e {
        dicurve::Error::InvalidParameter { reason, .. } => anyhow::anyhow!("--px-per-mm {reason}"),
        e => e.into(),
    })
}

pub(crate) fn cmd_strain(a: &StrainCmdArgs) -> Result<bool> {
    let step = match a.step.as_str() {
        "auto" => None,
        s => Some(
            s.parse::<usize>()
                .with_context(|| format!("--step '{s}': expected auto or a number of px"))?,
        ),
    };
    let formats = Format::parse_list(&a.formats)?;
    check_scale(a.px_per_mm)?;
    let columns = field_columns(a.fields.as_deref(), a.px_per_mm)?;
    let strain_options = a.strain.options()?;
    let strain_target = a.strain.target()?;
    let mut names = dicurve::output::export::file_names(&formats);
    names.push("strain.json".to_string());
    let claim = crate::output_claim(
        "strain",
        &a.output,
        std::iter::once(&a.field)
            .chain(&a.reference)
            .cloned()
            .collect(),
        names,
        a.force,
    );
    dicurve::output::guard::check(&claim)?;
    let text = std::fs::read_to_string(&a.field)
        .with_context(|| format!("reading {}", a.field.display()))?;
    let table =
        parse_field_table(&text, step).with_context(|| format!("parsing {}", a.field.display()))?;
    let strain = strain_with(&table.field, &strain_options, a.subset, strain_target)?;
    let reference = match &a.reference {
        Some(p) => Some(read_frame(p, DepthOverride::Auto)?.image),
        None => None,
    };
    // the folder is taken (and made) once the inputs are known to be good
    let _lock = dicurve::output::guard::claim(&claim)?;
    write_strain_set(
        &a.output,
        &StrainSet {
            field_file: a.field.display().to_string(),
            field: &table.field,
            strain: &strain,
            subset: a.subset,
            reference: reference.as_ref(),
            px_per_mm: a.px_per_mm,
            formats: &formats,
            columns: columns.as_deref(),
        },
    )?;
    let ok = strain.status_counts()[0].1;
    say!(
        "strain at {ok} of {} points (window {}, order {}, VSG {:.0} px); wrote {}",
        strain.status.len(),
        strain.window,
        strain.order,
        strain.vsg_px,
        a.output.display()
    );
    Ok(true)
}

pub(crate) fn cmd_profile(a: &ProfileArgs) -> Result<bool> {
    use dicurve::output::profile_csv::{profile_csv, MmColumn};
    use dicurve::strain::profile::{line_profile, ProfileComponent};
    check_scale(a.px_per_mm)?;
    let comp: ProfileComponent = a.component.parse()?;
    let text = std::fs::read_to_string(&a.field)
        .with_context(|| format!("reading {}", a.field.display()))?;
    let table =
        parse_field_table(&text, None).with_context(|| format!("parsing {}", a.field.display()))?;
    let values = comp.values(&table.field, &table.strain);
    let prof = line_profile(&table.field.grid, &values, a.from, a.to, a.width)?;
    let out = profile_csv(&prof, a.px_per_mm, "value", MmColumn::WithScale);
    say_raw!("{out}");
    Ok(true)
}

/// The `--fields` columns (checked against the scale), `None` for the standard set.
fn field_columns(
    fields: Option<&str>,
    px_per_mm: Option<f64>,
) -> Result<Option<Vec<dicurve::output::columns::FieldColumn>>> {
    use dicurve::output::columns::{check_columns, parse_columns};
    match fields {
        None => Ok(None),
        Some(s) => {
            let cols = parse_columns(s).context("--fields")?;
            check_columns(&cols, px_per_mm).context("--fields")?;
            Ok(Some(cols))
        }
    }
}
