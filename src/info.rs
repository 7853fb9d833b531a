//! `info`: what dicurve reads from a frame (size, bit depth, intensities, texture, noise).

use anyhow::{bail, Result};
use dicurve::correlate::prefilter_choice::choose;
use dicurve::correlate::CorrelateOptions;
use dicurve::image::inspect::frame_stats;
use dicurve::image::speckle_size::{speckle_advice, speckle_size};
use dicurve::image::DepthOverride;
use dicurve::io::read_frame;
use dicurve::metrology::settings_advice::settings_advice;
use dicurve::simd::Isa;
use dicurve::strain::window_choice::DEFAULT_TARGET_STRAIN_NOISE;
use std::path::PathBuf;

pub(crate) fn cmd_info(
    images: &[PathBuf],
    bit_depth: &str,
    subset: usize,
    json: bool,
) -> Result<bool> {
    let depth: DepthOverride = bit_depth.parse()?;
    if !(3..=301).contains(&subset) {
        bail!("--subset {subset}: expected 3..301 px");
    }
    let mut all_ok = true;
    let available: Vec<&str> = Isa::available().iter().map(|i| i.name()).collect();
    let mut kernel_told = false;
    for path in images {
        let frame = match read_frame(path, depth) {
            Ok(f) => f,
            Err(e) => {
                tell!("error: {e}");
                all_ok = false;
                continue;
            }
        };
        let stats = frame_stats(&frame.image, subset);
        let speckle = speckle_size(&frame.image, stats.noise.sigma);
        let advice = speckle.as_ref().and_then(|s| speckle_advice(s, subset));
        let opts = CorrelateOptions {
            subset,
            ..CorrelateOptions::DEFAULT
        };
        let prefilter = choose(&frame.image, stats.noise.sigma, &opts);
        let advice_targets = [0.01, 0.02, 0.05, CorrelateOptions::DEFAULT.max_sigma];
        let sizes = settings_advice(&frame.image, &advice_targets, DEFAULT_TARGET_STRAIN_NOISE);
        if json {
            let v = serde_json::json!({
                "file": path.display().to_string(),
                "frame": frame.info,
                "stats": stats,
                "speckle_size": speckle,
                "speckle_advice": advice,
                "prefilter_suggestion": prefilter.as_ref().ok(),
                "subset_suggestions": sizes.as_ref().ok(),
                "simd": Isa::best().name(),
                "simd_available": available,
            });
            say!("{v}");
            continue;
        }
        if !kernel_told {
            say!(
                "kernel: {} (the vector kernels this CPU runs: {})",
                Isa::best(),
                available.join(", ")
            );
            kernel_told = true;
        }
        let i = &frame.info;
        say!("{}", path.display());
        say!(
            "  size            {} x {} px, {} {}-bit words",
            i.width,
            i.height,
            i.container.name(),
            i.word_bits
        );
        say!(
            "  bit depth       {} ({}, from {})",
            i.bit_depth,
            match i.storage {
                dicurve::image::Storage::AsIs => "as-is",
                dicurve::image::Storage::MsbAligned => "MSB-aligned",
            },
            i.depth_source.describe()
        );
        for n in &i.notes {
            say!("  note            {n}");
        }
        let fs = f64::from(i.max_code);
        say!(
            "  intensity       min {:.0}  max {:.0}  mean {:.1} (codes of {})",
            stats.min * fs,
            stats.max * fs,
            stats.mean * fs,
            i.max_code
        );
        say!(
            "  saturated       {:.4} % of pixels at code {}",
            100.0 * stats.saturated_fraction,
            i.max_code
        );
        say!(
            "  texture         mean squared gradient {:.3e} (full scale/px)^2; {:.1} % of {}x{} subsets below {:.1e} (noise-derived)",
            stats.mean_sq_gradient,
            100.0 * stats.low_texture_fraction,
            stats.tile,
            stats.tile,
            stats.texture_threshold
        );
        say!(
            "  noise           σ {:.4} % of full scale ({:.1} codes), from {} of {} blocks",
            100.0 * stats.noise.sigma,
            stats.noise.sigma * fs,
            stats.noise.blocks_used,
            stats.noise.blocks
        );
        match &speckle {
            Some(s) => say!(
                "  speckle         {:.1} px (x {:.1}, y {:.1}; autocorrelation FWHM / √2), {:.1} across a {subset} px subset",
                s.mean_px,
                s.x_px,
                s.y_px,
                subset as f64 / s.mean_px
            ),
            None => say!("  speckle         no size (no texture, or larger than 90 px)"),
        }
        if let Some(a) = &advice {
            say!("  note            {a}");
        }
        match &prefilter {
            Ok(p) => say!(
                "  pre-filter      σ {} px suggested for {subset} px subsets: predicted error {:.4} px (bias {:.4}, random {:.4}); at σ {}: {} px",
                p.sigma_px,
                p.predicted.total_px,
                p.predicted.bias_px,
                p.predicted.random_px,
                p.fixed.map(|f| f.sigma_px.to_string()).join(" / "),
                p.fixed.map(|f| format!("{:.4}", f.total_px)).join(" / ")
            ),
            Err(e) => say!("  pre-filter      no suggestion: {e}"),
        }
        match &sizes {
            Ok(list) => {
                for a in list {
                    let what = match a.subset_px {
                        Some([lo, mid, hi]) => format!(
                            "median {mid} px (10–90 %: {lo}–{hi}), ℓ10 % {:.1} px, {:.1} % of the points",
                            a.l10_px.unwrap_or(f64::NAN),
                            100.0 * a.measured_share
                        ),
                        None => "no point reaches it".into(),
                    };
                    let window = match a.strain_window {
                        Some((w, true)) => format!(
                            "; --strain-window auto: {w} x {w} for strain noise {}",
                            a.target_strain_noise
                        ),
                        Some((_, false)) => format!(
                            "; no strain window up to 15 x 15 meets strain noise {}",
                            a.target_strain_noise
                        ),
                        None => String::new(),
                    };
                    say!(
                        "  subset auto     --target-sigma {}: {what}{window}",
                        a.target_sigma_px
                    );
                }
            }
            Err(e) => say!("  subset auto     no suggestion: {e}"),
        }
        say!("  view guess      {}", stats.view.describe());
    }
    Ok(all_ok)
}
