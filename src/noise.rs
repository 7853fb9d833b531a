//! `noise`: the noise floor of a setup from still frames ([`dicurve::metrology`]).

use crate::args::*;
use anyhow::{Context, Result};
use dicurve::image::DepthOverride;
use dicurve::io::read_frame;
use dicurve::metrology::measure_noise_floor;
use dicurve::output::sidecar::noise_json;
use dicurve::output::write::write_json;
use rayon::prelude::*;

pub(crate) fn cmd_noise(a: &NoiseArgs) -> Result<bool> {
    let opts = a.dic.options()?;
    let strain = a.strain.fixed("noise")?;
    crate::correlate::check_scale(a.px_per_mm)?;
    let depth: DepthOverride = a.input.bit_depth.parse()?;
    let inputs: Vec<&std::path::PathBuf> = a.frames.iter().collect();
    let claim = crate::output_claim(
        "noise",
        &a.output,
        crate::correlate::input_files(&inputs, &a.input),
        vec!["noise.json".into(), "noise_map.png".into()],
        a.force,
    );
    dicurve::output::guard::check(&claim)?;
    let frames: Vec<_> = a
        .frames
        .par_iter()
        .map(|p| read_frame(p, depth))
        .collect::<dicurve::Result<_>>()?;
    let size = frames
        .first()
        .map_or((0, 0), |f| (f.image.width(), f.image.height()));
    let mask = crate::correlate::read_mask(&a.input, a.px_per_mm, size)?;
    let _lock = dicurve::output::guard::claim(&claim)?;
    let images: Vec<_> = frames.iter().map(|f| &f.image).collect();
    let (_, floor) = measure_noise_floor(&images, &opts, &strain, mask.as_ref())
        .with_context(|| format!("noise floor of {} stills", a.frames.len()))?;
    let map = dicurve::render::strainmap::value_map_png(
        images[0],
        &floor.grid,
        &floor.map,
        "NOISE (PX)",
        1.0,
        a.px_per_mm,
    )?;
    let names: Vec<String> = a.frames.iter().map(|p| p.display().to_string()).collect();
    dicurve::io::create_dir(&a.output)?;
    let path = a.output.join("noise.json");
    write_json(
        &path,
        &noise_json(&names, &opts, &strain, a.px_per_mm, &floor),
    )?;
    let p = floor.pooled;
    let mm = |px: f64| {
        a.px_per_mm
            .map_or(String::new(), |s| format!(" ({:.5} mm)", px / s))
    };
    let n = a.frames.len() - 1;
    say!(
        "{n} still{} against {}: {} ok points",
        if n == 1 { "" } else { "s" },
        names[0],
        p.points
    );
    say!(
        "u: mean {:+.5} px{}, std {:.5} px{} (predicted {:.5} px)",
        p.mean_u_px,
        mm(p.mean_u_px),
        p.std_u_px,
        mm(p.std_u_px),
        p.predicted_sigma_u_px
    );
    say!(
        "v: mean {:+.5} px{}, std {:.5} px{} (predicted {:.5} px)",
        p.mean_v_px,
        mm(p.mean_v_px),
        p.std_v_px,
        mm(p.std_v_px),
        p.predicted_sigma_v_px
    );
    for (name, mean, std, predicted) in [
        ("E_xx", p.mean_exx, p.std_exx, p.predicted_sigma_exx),
        ("E_yy", p.mean_eyy, p.std_eyy, p.predicted_sigma_eyy),
        ("E_xy", p.mean_exy, p.std_exy, p.predicted_sigma_exy),
    ] {
        say!("{name}: mean {mean:+.2e}, std {std:.2e} (predicted {predicted:.2e})");
    }
    for w in &floor.warnings {
        tell!("warning: {w}");
    }
    let map_path = a.output.join("noise_map.png");
    dicurve::io::write_atomic(&map_path, &map)?;
    say!("wrote {} and {}", path.display(), map_path.display());
    Ok(true)
}
