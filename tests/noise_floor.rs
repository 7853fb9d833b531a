//! The noise floor from still frames (`dicurve::metrology::noise_floor`): stills rendered from
//! one continuous speckle function (identical but for independent noise, or with a known rigid
//! drift), 14-bit, correlated with the default settings. The random part must match the points'
//! predicted σ within 15 %, the systematic part the drift within its standard error, on dense
//! speckle and on sparse dots; bad input is an error.

mod common;

use common::coverage::{dense, dots, quantise14, Pattern};
use dicurve::correlate::CorrelateOptions;
use dicurve::image::Image;
use dicurve::metrology::{measure_noise_floor, NoiseFloor};
use dicurve::strain::StrainOptions;
use dicurve::synth::{add_noise, render, Deformation, SpeckleCase};

const W: usize = 400;
const H: usize = 300;

/// Stills of `pattern`: one per drift (px), each with its own noise of σ `noise`.
fn stills(pattern: &Pattern, drifts: &[(f64, f64)], noise: f64) -> Vec<Image> {
    let mut case = SpeckleCase::new(W, H, Deformation::translation(0.6, 0.6));
    case.speckle = pattern.speckle.clone();
    let p = case.pattern().unwrap();
    drifts
        .iter()
        .enumerate()
        .map(|(k, &(u, v))| {
            let mut img = render(&p, &Deformation::translation(u, v), W, H, 4).unwrap();
            add_noise(&mut img, noise, 100 + k as u64).unwrap();
            quantise14(&mut img);
            img
        })
        .collect()
}

fn floor(images: &[Image]) -> NoiseFloor {
    let refs: Vec<&Image> = images.iter().collect();
    let (c, f) = measure_noise_floor(
        &refs,
        &CorrelateOptions::default(),
        &StrainOptions::default(),
        None,
    )
    .unwrap();
    assert_eq!(c.len(), images.len() - 1);
    f
}

#[test]
fn static_stills_give_the_predicted_noise_and_no_systematic_part() {
    for (pattern, noise) in [
        (dense(), 0.01),
        (dense(), 0.005),
        (dots("dots 40 % σ2 c25", 0.4, 2.0, 0.25, 0.5), 0.005),
    ] {
        let f = floor(&stills(&pattern, &[(0.0, 0.0); 3], noise));
        let p = f.pooled;
        println!(
            "{} noise {:.1} %: {} points; u mean {:+.5} std {:.5} (predicted {:.5}, ratio {:.3}); \
             v mean {:+.5} std {:.5} (predicted {:.5}, ratio {:.3}); E_yy mean {:+.2e} std {:.2e} \
             (predicted {:.2e}, ratio {:.2})",
            pattern.name,
            100.0 * noise,
            p.points,
            p.mean_u_px,
            p.std_u_px,
            p.predicted_sigma_u_px,
            p.std_u_px / p.predicted_sigma_u_px,
            p.mean_v_px,
            p.std_v_px,
            p.predicted_sigma_v_px,
            p.std_v_px / p.predicted_sigma_v_px,
            p.mean_eyy,
            p.std_eyy,
            p.predicted_sigma_eyy,
            p.std_eyy / p.predicted_sigma_eyy,
        );
        assert_eq!(f.pairs.len(), 2);
        assert!(f.warnings.is_empty(), "{:?}", f.warnings);
        // the map's RMS over the points is the pooled random part of u and v
        let m: Vec<f64> = f.map.iter().copied().filter(|v| v.is_finite()).collect();
        let map_rms = (m.iter().map(|v| v * v).sum::<f64>() / m.len() as f64).sqrt();
        let pooled = ((p.std_u_px.powi(2) + p.std_v_px.powi(2)) / 2.0).sqrt();
        assert_eq!(f.map.len(), f.grid.len());
        assert!(
            m.len() * 100 >= 99 * f.grid.len(),
            "{} of {}",
            m.len(),
            f.grid.len()
        );
        assert!((map_rms / pooled - 1.0).abs() < 0.02, "{map_rms} {pooled}");
        assert!(p.points > 3000, "{}", p.points);
        for (std, predicted) in [
            (p.std_u_px, p.predicted_sigma_u_px),
            (p.std_v_px, p.predicted_sigma_v_px),
        ] {
            let ratio = std / predicted;
            assert!(
                (0.85..=1.15).contains(&ratio),
                "{}: ratio {ratio}",
                pattern.name
            );
        }
        // neighbouring points share pixels (step 7 < subset 15): about 4 points per independent
        // measurement, so the standard error of the mean is about 2 σ / √n
        let se = 2.0 * p.std_u_px.max(p.std_v_px) / (p.points as f64).sqrt();
        assert!(
            p.mean_u_px.abs() <= 4.0 * se,
            "{}: mean u {}",
            pattern.name,
            p.mean_u_px
        );
        assert!(
            p.mean_v_px.abs() <= 4.0 * se,
            "{}: mean v {}",
            pattern.name,
            p.mean_v_px
        );
        // strain noise: finite, of the order of the noise sent through the fit kernel (the
        // points' noise is correlated at step < subset, so somewhat above it)
        for (std, predicted) in [
            (p.std_exx, p.predicted_sigma_exx),
            (p.std_eyy, p.predicted_sigma_eyy),
            (p.std_exy, p.predicted_sigma_exy),
        ] {
            let ratio = std / predicted;
            assert!(
                (0.7..=2.0).contains(&ratio),
                "{}: strain ratio {ratio}",
                pattern.name
            );
        }
    }
}

#[test]
fn a_rigid_drift_is_the_systematic_part() {
    let f = floor(&stills(
        &dense(),
        &[(0.0, 0.0), (0.25, -0.1), (0.0, 0.0)],
        0.005,
    ));
    let (drift, still) = (f.pairs[0], f.pairs[1]);
    println!(
        "drift: u {:+.5} v {:+.5} (std {:.5}, {:.5}); still: u {:+.5} v {:+.5}",
        drift.mean_u_px,
        drift.mean_v_px,
        drift.std_u_px,
        drift.std_v_px,
        still.mean_u_px,
        still.mean_v_px
    );
    assert!(
        (drift.mean_u_px - 0.25).abs() < 0.002,
        "{}",
        drift.mean_u_px
    );
    assert!((drift.mean_v_px + 0.1).abs() < 0.002, "{}", drift.mean_v_px);
    assert!(still.mean_u_px.abs() < 0.002 && still.mean_v_px.abs() < 0.002);
    // a rigid drift is not a deformation: no warning
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
    // the drift moves the field rigidly: its random part is that of the still pair
    assert!((drift.std_u_px / still.std_u_px - 1.0).abs() < 0.15);
    // pooled: the mean of the pairs' means
    assert!((f.pooled.mean_u_px - 0.125).abs() < 0.002);
    // the map holds the random part only: no point near the 0.27 px drift
    let worst = f
        .map
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    assert!(worst < 0.05, "{worst}");
}

#[test]
fn too_few_or_textureless_stills_are_errors() {
    let one = stills(&dense(), &[(0.0, 0.0)], 0.005);
    let opts = CorrelateOptions::default();
    let so = StrainOptions::default();
    let e = measure_noise_floor(&[&one[0]], &opts, &so, None).unwrap_err();
    assert!(e.to_string().contains("two or more"), "{e}");
    let flat = Image::new(W, H, vec![0.5; W * H]).unwrap();
    let e = measure_noise_floor(&[&flat, &flat], &opts, &so, None).unwrap_err();
    assert!(e.to_string().contains("ok points"), "{e}");
    let small = Image::new(W / 2, H, vec![0.5; W / 2 * H]).unwrap();
    assert!(measure_noise_floor(&[&one[0], &small], &opts, &so, None).is_err());
}

/// `dicurve noise` on three 16-bit TIFF stills: `noise.json` holds both pairs, the pooled figures
/// and their mm values, the random part matches the library's; one frame is a usage error.
#[test]
fn the_noise_command_writes_noise_json() {
    use common::cli::{assert_success, dicurve, os};
    use dicurve::image::{encode, quantise, OutputFormat};
    let dir = common::scratch::temp_scratch("noise_floor", "cli");
    let images = stills(&dense(), &[(0.0, 0.0); 3], 0.005);
    let paths: Vec<std::path::PathBuf> = images
        .iter()
        .enumerate()
        .map(|(k, img)| {
            let p = dir.join(format!("still_{k}.tif"));
            let bytes =
                encode(&quantise(img, 16, false).unwrap(), OutputFormat::Tiff, None).unwrap();
            std::fs::write(&p, bytes).unwrap();
            p
        })
        .collect();
    let out = dir.join("out");
    let mut args: Vec<&std::ffi::OsStr> = vec![os("noise")];
    args.extend(paths.iter().map(os));
    args.extend([os("-o"), os(&out), os("--px-per-mm"), os("50")]);
    let o = dicurve(&args);
    assert_success(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("u: mean") && text.contains("noise.json"),
        "{text}"
    );
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("noise.json")).unwrap()).unwrap();
    assert_eq!(j["noise_floor"]["pairs"].as_array().unwrap().len(), 2);
    let png = std::fs::read(out.join("noise_map.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let std_u = j["noise_floor"]["pooled"]["std_u_px"].as_f64().unwrap();
    let lib = floor(&images).pooled.std_u_px;
    // (16-bit storage re-quantises the 14-bit stills: the same up to a hair)
    assert!((std_u / lib - 1.0).abs() < 0.02, "{std_u} {lib}");
    assert!(
        (j["noise_floor"]["pooled_mm"]["std_u_mm"].as_f64().unwrap() - std_u / 50.0).abs() < 1e-12
    );
    let o = dicurve(&[os("noise"), os(&paths[0]), os("-o"), os(&out)]);
    assert_eq!(o.status.code(), Some(2));
}

/// `process` of a capture whose front frames are three stills at 0 V (no manifest): the first is
/// the reference, the other two give the noise floor in `summary.json` (with the stills named)
/// and a "Noise floor" section in the report, with the random part as predicted.
#[test]
fn process_measures_the_noise_floor_of_its_stills() {
    use dicurve::image::{encode, quantise, OutputFormat};
    use dicurve::process::capture::resolve;
    use dicurve::process::{process, ProcessOptions};
    let dir = common::scratch::temp_scratch("noise_floor", "process");
    std::fs::create_dir_all(dir.join("front")).unwrap();
    for (k, img) in stills(&dense(), &[(0.0, 0.0); 3], 0.005).iter().enumerate() {
        let bytes = encode(&quantise(img, 16, false).unwrap(), OutputFormat::Tiff, None).unwrap();
        let name = ["a", "b", "c"][k];
        std::fs::write(dir.join(format!("front/still_{name}_0kV.tif")), bytes).unwrap();
    }
    let c = resolve(&dir).unwrap();
    let stills: Vec<&str> = c
        .frames
        .iter()
        .filter(|f| f.still)
        .map(|f| f.file.as_str())
        .collect();
    assert_eq!(stills, ["front/still_b_0kV.tif", "front/still_c_0kV.tif"]);
    let out = dir.join("out");
    let o = ProcessOptions {
        out: out.clone(),
        ..Default::default()
    };
    process(&c, &o, &mut |_| {}).unwrap();
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let n = &j["noise_floor"];
    assert_eq!(n["stills"].as_array().unwrap().len(), 2, "{n}");
    let p = &n["pooled"];
    let ratio = p["std_u_px"].as_f64().unwrap() / p["predicted_sigma_u_px"].as_f64().unwrap();
    println!(
        "process: pooled std u {} px, ratio {ratio:.3}",
        p["std_u_px"]
    );
    assert!((0.85..=1.15).contains(&ratio), "{ratio}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Noise floor") && html.contains("front/still_c_0kV.tif"));
    assert!(html.contains("noise map: the random part"));
    assert!(std::fs::read(out.join("noise_map.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    // the specification table takes the measured floor, not the prediction
    let floor = j["specification"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["item"] == "displacement noise floor")
        .unwrap()
        .clone();
    assert!(
        floor["source"].as_str().unwrap().starts_with("measured"),
        "{floor}"
    );
    let expected =
        ((p["std_u_px"].as_f64().unwrap().powi(2) + p["std_v_px"].as_f64().unwrap().powi(2)) / 2.0)
            .sqrt();
    assert!((floor["value"].as_f64().unwrap() - expected).abs() < 1e-12);
}

/// Frames that deform relative to each other are no stills: a 1 % stretch between them scatters
/// the displacement far beyond the noise, which is a warning naming the pair.
#[test]
fn deforming_frames_are_a_warning() {
    let mut case = SpeckleCase::new(W, H, Deformation::translation(0.6, 0.6));
    case.speckle = dense().speckle;
    let p = case.pattern().unwrap();
    let centre = [0.5 * W as f64, 0.5 * H as f64];
    let mut images = Vec::new();
    for (k, d) in [
        Deformation::translation(0.0, 0.0),
        Deformation::uniform_strain(0.0, 0.01, [0.0, 0.0], centre),
    ]
    .iter()
    .enumerate()
    {
        let mut img = render(&p, d, W, H, 4).unwrap();
        add_noise(&mut img, 0.005, 300 + k as u64).unwrap();
        quantise14(&mut img);
        images.push(img);
    }
    let f = floor(&images);
    assert_eq!(f.warnings.len(), 1, "{:?}", f.warnings);
    assert!(
        f.warnings[0].starts_with("still 2 against the first"),
        "{}",
        f.warnings[0]
    );
}
