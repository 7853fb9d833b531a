//! `resolution`: ℓ10 %, noise and MEI of the settings from a star pair
//! ([`dicurve::metrology::resolution`]).

use crate::args::*;
use anyhow::{bail, Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::{read_frame, write_atomic};
use dicurve::metrology::resolution::Bound;
use dicurve::metrology::{measure_star, uniform_subset_l10};
use dicurve::output::resolution_csv::resolution_csv;
use dicurve::output::sidecar::resolution_json;
use dicurve::output::write::write_json;
use dicurve::report::resolution_chart::resolution_svg;
use dicurve::synth::Deformation;

pub(crate) fn cmd_resolution(a: &ResolutionArgs) -> Result<bool> {
    let opts = a.dic.options()?;
    let strain = a.strain.fixed("resolution")?;
    let truth_path = a.truth.clone().unwrap_or_else(|| {
        a.reference
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join("truth.json")
    });
    let text = std::fs::read_to_string(&truth_path)
        .with_context(|| format!("reading the star's truth {}", truth_path.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not JSON", truth_path.display()))?;
    let star: Deformation = serde_json::from_value(value["render"]["deformation"].clone())
        .with_context(|| {
            format!(
                "{}: no render.deformation of a synth truth file",
                truth_path.display()
            )
        })?;
    if !matches!(star, Deformation::Star { .. }) {
        bail!(
            "{}: the frames are not a star (synth --case star)",
            truth_path.display()
        );
    }
    let depth: DepthOverride = a.input.bit_depth.parse()?;
    let mut inputs = crate::correlate::input_files(&[&a.reference, &a.deformed], &a.input);
    inputs.push(truth_path.clone());
    let claim = crate::output_claim(
        "resolution",
        &a.output,
        inputs,
        ["resolution.json", "resolution.csv", "resolution.svg"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        a.force,
    );
    dicurve::output::guard::check(&claim)?;
    let (r, d) = rayon::join(
        || read_frame(&a.reference, depth),
        || read_frame(&a.deformed, depth),
    );
    let (r, d) = (r?, d?);
    let mask = crate::correlate::read_mask(&a.input, None, (r.image.width(), r.image.height()))?;
    let _lock = dicurve::output::guard::claim(&claim)?;
    let m = measure_star(&r.image, &d.image, &star, &opts, &strain, mask.as_ref())
        .context("measuring the star")?;
    let res = &m.resolution;
    dicurve::io::create_dir(&a.output)?;
    let names = [
        a.reference.display().to_string(),
        a.deformed.display().to_string(),
    ];
    let json_path = a.output.join("resolution.json");
    write_json(
        &json_path,
        &resolution_json([&names[0], &names[1]], &star, &m, &strain),
    )?;
    let csv_path = a.output.join("resolution.csv");
    write_atomic(&csv_path, resolution_csv(&m.samples, res).as_bytes())?;
    let svg_path = a.output.join("resolution.svg");
    write_atomic(&svg_path, resolution_svg(&m.samples, res).as_bytes())?;
    let [p0, p1] = res.period_range_px;
    say!(
        "{} samples ({} on the centre line), periods {p0:.1}–{p1:.1} px",
        res.points,
        res.centre_points
    );
    if !m.lost.is_empty() {
        let mut counts = std::collections::BTreeMap::new();
        for &(_, p, st) in &m.lost {
            let e = counts
                .entry(st.name())
                .or_insert((0usize, f64::INFINITY, 0.0f64));
            e.0 += 1;
            e.1 = e.1.min(p);
            e.2 = e.2.max(p);
        }
        for (name, (n, lo, hi)) in counts {
            say!("  {n} centre-line points {name}, at periods {lo:.1}–{hi:.1} px");
        }
    }
    let l10 = match res.bound {
        Bound::Measured => format!("{:.1} px", res.l10_px),
        Bound::BelowRange => format!("≤ {:.1} px (every measured period within 10 %)", res.l10_px),
        Bound::AboveRange => format!(
            "> {:.1} px (even the longest period loses 10 %)",
            res.l10_px
        ),
    };
    say!("ℓ10 %: {l10}");
    if res.quantity == dicurve::metrology::resolution::Quantity::Displacement {
        say!(
            "  uniform-subset theory for a {} px subset, order {}: {:.1} px",
            m.options.subset,
            m.options.shape_order,
            uniform_subset_l10(m.options.subset, m.options.shape_order)
        );
    }
    say!(
        "noise n: {:.3e} {} over {} points (predicted from the frames' noise {:.3e}); \
         MEI = n·ℓ10 % = {:.3} {}",
        res.noise,
        res.quantity.unit(),
        res.noise_points,
        res.predicted_noise,
        res.mei,
        if res.quantity.unit() == "px" {
            "px²"
        } else {
            "px"
        }
    );
    for p in [&json_path, &csv_path, &svg_path] {
        say!("wrote {}", p.display());
    }
    Ok(true)
}
