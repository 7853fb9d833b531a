//! `synth`: analytic synthetic frames with their exact ground truth.

use crate::args::*;
use anyhow::{bail, Context, Result};
use dicurve::image::{quantise, OutputFormat};
use dicurve::io::write_atomic;
use dicurve::output::write::write_json;
use dicurve::synth::truth::{side_truth, speckle_truth, Storage};
use dicurve::synth::{
    add_noise, render_side_view, Axis, Component, Deformation, SideViewParams, SpeckleCase,
    SpeckleParams,
};
use std::path::PathBuf;

pub(crate) fn cmd_synth(a: &SynthArgs) -> Result<()> {
    if ![8u8, 14, 16].contains(&a.bits) {
        bail!("--bits {}: expected 8, 14 or 16", a.bits);
    }
    if a.msb && a.bits != 14 {
        bail!("--msb applies to 14-bit output only");
    }
    let format: OutputFormat = a.format.parse()?;
    let speckle = SpeckleParams {
        sigma: a.sigma,
        coverage: a.coverage,
        low: a.low,
        high: a.high,
        seed: a.seed,
        dots: a.dots,
        spots: a.spots,
        spot_sigma: a.spot_sigma,
        spot_peak: a.spot_peak,
        ..Default::default()
    };
    if let Case::Side = a.case {
        if a.dots || a.spots != 0.0 {
            bail!("--dots and --spots apply to the speckle cases, not to --case side");
        }
    } else {
        if a.pieces.is_some() {
            bail!("--pieces applies to --case side");
        }
        speckle.validate().with_context(|| {
            "speckle options (--sigma, --coverage, --low, --high, --dots, --spots, \
             --spot-sigma, --spot-peak)"
        })?;
    }
    let star = matches!(a.case, Case::Star);
    let width = a.width.unwrap_or(if star { 2000 } else { 1624 });
    let height = a.height.unwrap_or(if star { 501 } else { 1224 });
    if a.star_strain.is_some() && !star {
        bail!("--star-strain applies to --case star only");
    }
    // every option that sizes the work, before any of it
    dicurve::image::limits::check_size("synth --width x --height", width as u64, height as u64)?;
    if !(0.0..=1.0).contains(&a.noise) {
        bail!("--noise {}: expected 0..1 of full scale", a.noise);
    }
    if !(1..=16).contains(&a.supersample) {
        bail!("--supersample {}: expected 1..16", a.supersample);
    }
    if let Some(n) = a.frames {
        return synth_sequence(a, n, speckle, format, width, height);
    }
    if a.side_views {
        bail!("--side-views applies with --frames");
    }
    let max_sample = (a.bits == 14 && !a.msb).then_some(16383u16);
    let names = ["ref", "def", "side"]
        .iter()
        .map(|n| format!("{n}.{}", format.extension()))
        .chain(["truth.json".to_string()])
        .collect();
    let claim = crate::output_claim("synth", &a.output, Vec::new(), names, a.force);
    dicurve::output::guard::check(&claim)?;
    // the folder is taken (and made) with the first frame, once the rendering succeeded
    let lock = std::cell::OnceCell::new();
    let save = |name: &str, img: &dicurve::image::Image| -> Result<PathBuf> {
        if lock.get().is_none() {
            let _ = lock.set(dicurve::output::guard::claim(&claim)?);
        }
        let stored = quantise(img, a.bits, a.msb)?;
        let bytes = dicurve::image::encode(&stored, format, max_sample)?;
        let path = a.output.join(format!("{name}.{}", format.extension()));
        write_atomic(&path, &bytes)?;
        Ok(path)
    };
    let storage = Storage {
        bits: a.bits,
        msb_aligned: a.msb,
    };
    let truth = if let Case::Side = a.case {
        let kappa_pieces = match &a.pieces {
            Some(t) => crate::args::parse_pieces(t)?,
            None => Vec::new(),
        };
        let p = SideViewParams {
            kappa_pieces,
            ..side_params(a, width, height)
        };
        let mut img = render_side_view(&p)?;
        add_noise(&mut img, a.noise, a.seed)?;
        let path = save("side", &img)?;
        say!("wrote {}", path.display());
        side_truth(&p, a.noise, storage)?
    } else {
        let deformation = deformation(a, width, height, 1.0);
        let case = SpeckleCase {
            width,
            height,
            supersample: a.supersample,
            speckle,
            deformation,
            noise: a.noise,
        };
        let t0 = std::time::Instant::now();
        let (reference, deformed) = case.render()?;
        let r = save("ref", &reference)?;
        let d = save("def", &deformed)?;
        say!(
            "wrote {} and {} ({:.2} s)",
            r.display(),
            d.display(),
            t0.elapsed().as_secs_f64()
        );
        speckle_truth(case_name(a.case), &case, storage)
    };
    let path = a.output.join("truth.json");
    write_json(&path, &truth)?;
    say!("wrote {}", path.display());
    Ok(())
}

/// `synth --frames N`: a capture folder of one pattern under the case's deformation, ramped.
fn synth_sequence(
    a: &SynthArgs,
    n: usize,
    speckle: SpeckleParams,
    format: OutputFormat,
    width: usize,
    height: usize,
) -> Result<()> {
    if matches!(a.case, Case::Side | Case::Star) {
        bail!(
            "--frames applies to --case translation, strain, rotation, layer or sine (side views \
             come with --side-views)"
        );
    }
    let side = a.side_views.then(|| {
        (
            SideViewParams {
                // the clamp in proportion to the strip, as the demo's
                clamp_length: 5.0 * a.thickness,
                clamp_height: 4.0 * a.thickness,
                ..side_params(a, width, height)
            },
            a.noise,
        )
    });
    let spec = dicurve::synth_capture::SequenceSpec {
        front: dicurve::synth_capture::FrontSequence {
            width,
            height,
            supersample: a.supersample,
            speckle,
            noise: a.noise,
        },
        frames: n,
        max_kv: a.max_kv,
        case: case_name(a.case).to_string(),
        side,
        format: dicurve::synth_capture::FrameFormat {
            bits: a.bits,
            msb: a.msb,
            format,
        },
    };
    let t0 = std::time::Instant::now();
    let files =
        dicurve::synth_capture::sequence(&a.output, &spec, &|f| deformation(a, width, height, f))?;
    say!(
        "wrote {} front frames{} into {} with capture.toml and truth.json ({:.2} s); process \
         it with `dicurve process {}`",
        files.len(),
        if a.side_views {
            " and their side views"
        } else {
            ""
        },
        a.output.display(),
        t0.elapsed().as_secs_f64(),
        a.output.display()
    );
    Ok(())
}

/// The deformation of the case at the fraction `f` of its size (the shift, strains, angle,
/// layer strains, amplitude times `f`); the identity for `--case side`, which has none.
/// The side view the options describe (strip, bend, sampling), on a `width x height` frame.
fn side_params(a: &SynthArgs, width: usize, height: usize) -> SideViewParams {
    SideViewParams {
        width,
        height,
        thickness: a.thickness,
        arc_length: a.arc_length,
        curvature: if a.radius == 0.0 { 0.0 } else { 1.0 / a.radius },
        curvature_rate: a.curvature_rate,
        supersample: a.supersample,
        ..Default::default()
    }
}

fn deformation(a: &SynthArgs, width: usize, height: usize, f: f64) -> Deformation {
    let (cx, cy) = (0.5 * (width as f64 - 1.0), 0.5 * (height as f64 - 1.0));
    let shift = [f * a.shift.0, f * a.shift.1];
    match a.case {
        Case::Translation => Deformation::translation(shift[0], shift[1]),
        Case::Strain => {
            Deformation::uniform_strain(f * a.strain.0, f * a.strain.1, shift, [cx, cy])
        }
        Case::Rotation => Deformation::rotation(f * a.rotation, shift, [cx, cy]),
        Case::Layer => Deformation::BoundaryLayer {
            band_centre_y: cy,
            band_width: a.band_width,
            e_band: 0.0,
            e_far: f * a.e_far,
            peak_ratio: a.peak_ratio,
            decay_length: a.decay,
            e_xx: 0.0,
            cx,
        },
        Case::Sine => Deformation::Sinusoid {
            component: Component::V,
            along: Axis::X,
            amplitude: f * a.amplitude,
            period: a.period,
            phase: 0.0,
        },
        Case::Star => Deformation::Star {
            amplitude: f * a.star_strain.unwrap_or(a.amplitude),
            period_min: a.periods.0,
            period_max: a.periods.1,
            span: width as f64,
            centre_y: (0.5 * (height as f64 - 1.0)).floor(),
            strain: a.star_strain.is_some(),
        },
        Case::Side => Deformation::translation(0.0, 0.0),
    }
}

pub(crate) fn case_name(c: Case) -> &'static str {
    match c {
        Case::Translation => "translation",
        Case::Strain => "strain",
        Case::Rotation => "rotation",
        Case::Layer => "layer",
        Case::Sine => "sine",
        Case::Side => "side",
        Case::Star => "star",
    }
}
