//! `sweep`: run time against error of the settings on analytic images.

use crate::args::*;
use anyhow::{Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::{create_dir, read_frame, write_atomic};

/// The sweep's grid: the preset with the levels given on the command line.
pub(crate) fn sweep_grid(a: &SweepArgs) -> dicurve::sweep::SweepGrid {
    let mut g = if a.quick {
        dicurve::sweep::SweepGrid::quick()
    } else {
        dicurve::sweep::SweepGrid::full()
    };
    fn set<T: Clone>(level: &Option<T>, field: &mut T) {
        if let Some(v) = level {
            *field = v.clone();
        }
    }
    set(&a.subsets, &mut g.subsets);
    set(&a.steps, &mut g.steps);
    set(&a.windows, &mut g.windows);
    set(&a.orders, &mut g.orders);
    set(&a.kernels, &mut g.kernels);
    set(&a.prefilters, &mut g.prefilters);
    set(&a.tolerances, &mut g.tolerances);
    set(&a.shape_orders, &mut g.shape_orders);
    set(&a.shifts, &mut g.shifts);
    set(&a.periods, &mut g.periods);
    set(&a.band_width, &mut g.band_width);
    set(&a.rounds, &mut g.timing_rounds);
    set(&a.cases, &mut g.cases);
    if let Some((w, h)) = a.size {
        (g.width, g.height) = (w, h);
    }
    g
}

pub(crate) fn cmd_sweep(a: &SweepArgs) -> Result<bool> {
    use dicurve::sweep;
    let dir = a.output.as_path();
    let mut grid = sweep_grid(a);
    grid.validate()?;
    if let Some(path) = &a.like {
        let frame = read_frame(path, DepthOverride::Auto)?.image;
        let fit = sweep::fit_speckle(&frame)
            .with_context(|| format!("fitting a speckle model to {}", path.display()))?;
        let p = &fit.params;
        println!(
            "speckle fitted to {}: blob sigma {:.2} px, coverage {:.2}, low {:.3}, high {:.3}",
            path.display(),
            p.sigma,
            p.coverage,
            p.low,
            p.high
        );
        grid.speckle = fit.params;
    }
    create_dir(dir)?;
    let report = sweep::run_sweep(&grid, |line| eprintln!("{line}"))?;
    write_atomic(
        &dir.join("sweep.csv"),
        sweep::sweep_csv(&report.rows).as_bytes(),
    )?;
    let charts = sweep::charts(&report.rows)?;
    for m in &sweep::METRICS {
        // a chart of an earlier run that this one does not measure would be stale
        let name = m.chart_file();
        if !charts.iter().any(|(n, _)| *n == name) {
            match std::fs::remove_file(dir.join(&name)) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(e)
                        .with_context(|| format!("removing {}", dir.join(&name).display()))
                }
                _ => {}
            }
        }
    }
    for (name, png) in charts {
        write_atomic(&dir.join(name), &png)?;
    }
    let summary = sweep::summary_markdown(&report);
    write_atomic(&dir.join("summary.md"), summary.as_bytes())?;
    write_atomic(
        &dir.join("sweep.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    println!("{summary}");
    println!("wrote {}", dir.display());
    Ok(true)
}
