//! `sweep`: run time against error of the settings on analytic images.

use crate::args::*;
use anyhow::{Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::read_frame;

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
    /// A grid error in the command line's words: the name of the grid field the message starts
    /// with (`width x height` for the frame size) becomes `sweep` and the option that sets it,
    /// `subsets: 11 is listed twice` -> `sweep --subsets: 11 is listed twice`.
    fn with_option(e: dicurve::Error) -> dicurve::Error {
        // (grid field, option)
        const OPTIONS: [(&str, &str); 15] = [
            ("subsets", "--subsets"),
            ("steps", "--steps"),
            ("windows", "--windows"),
            ("orders", "--orders"),
            ("kernels", "--kernels"),
            ("prefilters", "--prefilters"),
            ("tolerances", "--tolerances"),
            ("shape_orders", "--shape-orders"),
            ("shifts", "--shifts"),
            ("periods", "--periods"),
            ("band_width", "--band-width"),
            ("width", "--size"),
            ("height", "--size"),
            ("timing_rounds", "--rounds"),
            ("cases", "--cases"),
        ];
        if let dicurve::Error::InvalidParameter {
            key: Some(key),
            reason,
        } = &e
        {
            let name = match *key {
                "width" | "height" => "width x height",
                k => k,
            };
            let option = OPTIONS.iter().find(|o| o.0 == *key);
            if let (Some((_, option)), Some(rest)) = (option, reason.strip_prefix(name)) {
                return dicurve::Error::InvalidParameter {
                    key: Some(key),
                    reason: format!("sweep {option}{rest}"),
                };
            }
        }
        e
    }
    let dir = a.output.as_path();
    let mut grid = sweep_grid(a);
    grid.validate().map_err(with_option)?;
    // made and locked before the long run, so that a folder that cannot be written fails at
    // once
    let _lock = dicurve::output::guard::claim(&crate::output_claim(
        "sweep",
        dir,
        a.like.iter().cloned().collect(),
        sweep::file_names(),
        a.force,
    ))?;
    if let Some(path) = &a.like {
        let frame = read_frame(path, DepthOverride::Auto)?.image;
        let fit = dicurve::synth::fit::fit_speckle(&frame)
            .with_context(|| format!("fitting a speckle model to {}", path.display()))?;
        let p = &fit.params;
        say!(
            "speckle fitted to {}: blob sigma {:.2} px, coverage {:.2}, low {:.3}, high {:.3}",
            path.display(),
            p.sigma,
            p.coverage,
            p.low,
            p.high
        );
        grid.speckle = fit.params;
    }
    let report = sweep::run_sweep(&grid, |line| tell!("{line}"))?;
    let summary = sweep::write_outputs(dir, &report)?;
    say!("{summary}");
    say!("wrote {}", dir.display());
    Ok(true)
}
