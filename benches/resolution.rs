//! Spatial resolution ℓ10 %, noise n and MEI = n·ℓ10 % on analytic DIC Challenge 2.0 style star
//! images ([`dicurve::metrology::resolution`]), for several settings, patterns, noise levels and
//! seeds.
//!
//! Stars: 2000 x 501 px, period 10 → 150 px across the width, 4 x 4 supersampling; the
//! displacement star has A = 0.5 px, the strain star ε = 5 %. Patterns: the default dense
//! speckle (blob σ 2 px, 80 % coverage) and a fine one (σ 1.2 px). Noise: 0, 0.5 and 1 % of full
//! scale, independent in both frames. Each row is the median over 3 seeds, with the spread of
//! ℓ10 % and n: the largest deviation of a seed from the seeds' mean.
//!
//! `cargo bench --bench resolution` prints the table (about 15 minutes on 2 cores), then a second
//! one: the default and the best settings (41 px, fourth order, no pre-filter) on the
//! displacement star over six seeds, with the standard deviation and the largest deviation of
//! ℓ10 % and n across them (about 10 minutes more). `DICURVE_BENCH_QUICK=1`: one seed, 1 %
//! noise only, no second table; `DICURVE_BENCH_SIX_SEEDS=1`: the second table alone.

use dicurve::correlate::CorrelateOptions;
use dicurve::metrology::resolution::Bound;
use dicurve::metrology::{measure_star, uniform_subset_l10};
use dicurve::strain::StrainOptions;
use dicurve::synth::{add_noise, Deformation, SpeckleCase};

fn star(strain: bool) -> Deformation {
    Deformation::challenge_star(strain)
}

struct Setting {
    name: &'static str,
    subset: usize,
    order: u8,
    growth: bool,
    /// The pre-filter σ (px); `None`: the default.
    prefilter: Option<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The largest deviation of a seed's value from the seeds' mean, relative to the mean.
fn spread(v: &[f64]) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.iter().map(|x| (x / mean - 1.0).abs()).fold(0.0, f64::max)
}

/// The standard deviation of the seeds' values and their largest deviation from the mean, both
/// relative to the mean.
fn std_and_spread(v: &[f64]) -> (f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x / mean - 1.0).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (var.sqrt(), spread(v))
}

/// The second table (module docs).
fn six_seeds() {
    let seeds = 1..=6u64;
    let settings = [
        ("default (15 px, 1st order, growth)", 15, 1, true, None),
        ("41 px, 4th order, no pre-filter", 41, 4, false, Some(0.0)),
    ];
    println!();
    println!("| pattern | noise | setting | ℓ10 % (px) | std | largest deviation | n | std | largest deviation |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (pattern, sigma) in [("dense σ 2 px", 2.0), ("fine σ 1.2 px", 1.2)] {
        let clean: Vec<_> = seeds
            .clone()
            .map(|seed| {
                let mut case = SpeckleCase::new(2000, 501, star(false));
                case.speckle.sigma = sigma;
                case.speckle.seed = seed;
                (seed, case.render().expect("render"))
            })
            .collect();
        for noise in [0.0, 0.005, 0.01] {
            for &(name, subset, order, growth, prefilter) in &settings {
                let opts = CorrelateOptions {
                    subset,
                    shape_order: order,
                    max_subset: (!growth).then_some(subset),
                    prefilter_sigma: prefilter.or(CorrelateOptions::DEFAULT.prefilter_sigma),
                    ..CorrelateOptions::DEFAULT
                };
                let (mut l10, mut n) = (Vec::new(), Vec::new());
                for (seed, (r, d)) in &clean {
                    let (mut r, mut d) = (r.clone(), d.clone());
                    add_noise(&mut r, noise, 1000 + seed).unwrap();
                    add_noise(&mut d, noise, 2000 + seed).unwrap();
                    let m =
                        measure_star(&r, &d, &star(false), &opts, &StrainOptions::DEFAULT, None)
                            .expect("star");
                    l10.push(m.resolution.l10_px);
                    n.push(m.resolution.noise);
                }
                let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
                let ((sl, dl), (sn, dn)) = (std_and_spread(&l10), std_and_spread(&n));
                println!(
                    "| {pattern} | {:.1} % | {name} | {:.2} | {:.1} % | {:.1} % | {:.3e} | {:.1} % | {:.1} % |",
                    noise * 100.0,
                    mean(&l10),
                    100.0 * sl,
                    100.0 * dl,
                    mean(&n),
                    100.0 * sn,
                    100.0 * dn
                );
            }
        }
    }
}

fn main() {
    if std::env::var_os("DICURVE_BENCH_SIX_SEEDS").is_some() {
        six_seeds();
        return;
    }
    let quick = std::env::var_os("DICURVE_BENCH_QUICK").is_some();
    let seeds: &[u64] = if quick { &[1] } else { &[1, 2, 3] };
    let noises: &[f64] = if quick { &[0.01] } else { &[0.0, 0.005, 0.01] };
    let settings = [
        Setting {
            name: "default (15 px, 1st order, growth)",
            subset: 15,
            order: 1,
            growth: true,
            prefilter: None,
        },
        Setting {
            name: "15 px, 1st order, no growth",
            subset: 15,
            order: 1,
            growth: false,
            prefilter: None,
        },
        Setting {
            name: "21 px, 2nd order",
            subset: 21,
            order: 2,
            growth: false,
            prefilter: None,
        },
        Setting {
            name: "31 px, 2nd order",
            subset: 31,
            order: 2,
            growth: false,
            prefilter: None,
        },
        Setting {
            name: "41 px, 2nd order",
            subset: 41,
            order: 2,
            growth: false,
            prefilter: None,
        },
        Setting {
            name: "31 px, 2nd order, no pre-filter",
            subset: 31,
            order: 2,
            growth: false,
            prefilter: Some(0.0),
        },
        Setting {
            name: "41 px, 4th order",
            subset: 41,
            order: 4,
            growth: false,
            prefilter: None,
        },
        Setting {
            name: "41 px, 4th order, no pre-filter",
            subset: 41,
            order: 4,
            growth: false,
            prefilter: Some(0.0),
        },
        Setting {
            name: "51 px, 4th order, no pre-filter",
            subset: 51,
            order: 4,
            growth: false,
            prefilter: Some(0.0),
        },
    ];
    let strain_opts = StrainOptions::DEFAULT;
    println!("| star | pattern | noise | setting | ℓ10 % (px) | spread | n | spread | MEI | theory ℓ10 % |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for strain in [false, true] {
        for (pattern, sigma) in [("dense σ 2 px", 2.0), ("fine σ 1.2 px", 1.2)] {
            // noise-free renders per seed, noise added per level
            let clean: Vec<_> = seeds
                .iter()
                .map(|&seed| {
                    let mut case = SpeckleCase::new(2000, 501, star(strain));
                    case.speckle.sigma = sigma;
                    case.speckle.seed = seed;
                    case.render().expect("render")
                })
                .collect();
            for &noise in noises {
                let frames: Vec<_> = clean
                    .iter()
                    .zip(seeds)
                    .map(|((r, d), &seed)| {
                        let (mut r, mut d) = (r.clone(), d.clone());
                        add_noise(&mut r, noise, 1000 + seed).unwrap();
                        add_noise(&mut d, noise, 2000 + seed).unwrap();
                        (r, d)
                    })
                    .collect();
                for s in &settings {
                    let opts = CorrelateOptions {
                        subset: s.subset,
                        shape_order: s.order,
                        max_subset: (!s.growth).then_some(s.subset),
                        prefilter_sigma: s.prefilter.or(CorrelateOptions::DEFAULT.prefilter_sigma),
                        ..CorrelateOptions::DEFAULT
                    };
                    let mut l10 = Vec::new();
                    let mut n = Vec::new();
                    let mut mei = Vec::new();
                    let mut bounded = false;
                    for (r, d) in &frames {
                        let m = measure_star(r, d, &star(strain), &opts, &strain_opts, None)
                            .expect("star");
                        let res = m.resolution;
                        bounded |= res.bound != Bound::Measured;
                        l10.push(res.l10_px);
                        n.push(res.noise);
                        mei.push(res.mei);
                    }
                    let theory = if !strain {
                        format!("{:.1}", uniform_subset_l10(s.subset, s.order))
                    } else {
                        "–".into()
                    };
                    println!(
                        "| {} | {pattern} | {:.1} % | {} | {:.1}{} | {:.1} % | {:.3e} | {:.1} % | {} | {theory} |",
                        if strain { "strain 5 %" } else { "disp. 0.5 px" },
                        noise * 100.0,
                        s.name,
                        median(l10.clone()),
                        if bounded { " (bound)" } else { "" },
                        100.0 * spread(&l10),
                        median(n.clone()),
                        100.0 * spread(&n),
                        if noise > 0.0 {
                            format!("{:.3}", median(mei))
                        } else {
                            "–".into()
                        },
                    );
                }
            }
        }
    }
    if !quick {
        six_seeds();
    }
}
