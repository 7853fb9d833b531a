//! Virtual DIC against a capture whose truth is known: an analytic boundary layer filmed at
//! 0.5 % noise, its FE field given as the exact displacement on a 2 px lattice, on dense
//! speckle and on sparse dots, over five speckle and noise seeds. An FE field that is the truth
//! is consistent with the measurement map to map (RMS z 0.85–1.15, no point beyond 5σ); one
//! whose decay length is 30 % too long differs on both. On sparse dots the point noise is
//! 2–3x larger and the wrong field stays within the point allowances (RMS z about 1.0): the
//! block means of z find it.

mod common;

use common::coverage::quantise14;
use common::layers::{dense, sparse};
use dicurve::compare::fe_field::GriddedField;
use dicurve::compare::map_blocks::chi2_quantile;
use dicurve::compare::verdict::Verdict;
use dicurve::compare::virtual_dic::{compare_maps, virtual_dic};
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::strain::{compute_strain, StrainOptions};
use dicurve::synth::{Deformation, SpeckleCase, SpeckleParams};

fn layer(decay: f64) -> Deformation {
    Deformation::BoundaryLayer {
        band_centre_y: 50.0,
        band_width: 40.0,
        e_band: 0.0005,
        e_far: 0.01,
        peak_ratio: 3.0,
        decay_length: decay,
        e_xx: 0.002,
        cx: 100.0,
    }
}

/// The field of `d` on a 2 px lattice over the frame, as rows in mm at 1 px/mm.
fn fe_rows(d: &Deformation, w: usize, h: usize) -> Vec<[f64; 4]> {
    let mut rows = Vec::new();
    for j in (0..=h + 8).step_by(2) {
        for i in (0..=w + 8).step_by(2) {
            let (x, y) = (i as f64 - 4.0, j as f64 - 4.0);
            let [u, v] = d.displacement(x, y);
            rows.push([x, y, u, v]);
        }
    }
    rows
}

/// The speckle and noise seeds of the measured frames.
const SEEDS: [u64; 5] = [3, 11, 23, 37, 51];

#[test]
fn an_exact_fe_field_is_consistent_map_to_map_and_a_wrong_one_differs() {
    for (name, speckle) in [("dense", dense()), ("sparse dots", sparse())] {
        for seed in SEEDS {
            let (w, h) = (200, 360);
            let truth = layer(55.0);
            let mut case = SpeckleCase::new(w, h, truth.clone());
            case.speckle = SpeckleParams { seed, ..speckle };
            case.noise = 0.005;
            let (mut r, mut d) = case.render().unwrap();
            quantise14(&mut r);
            quantise14(&mut d);
            let opts = CorrelateOptions::default();
            let sopts = StrainOptions::default();
            let c = correlate(&r, &d, &opts, None, None).unwrap();
            let measured = compute_strain(&c.field, &sopts, opts.subset).unwrap();
            let mut seen = Vec::new();
            for (fe_name, fe, want) in [
                ("exact", layer(55.0), Verdict::Consistent),
                ("decay +30 %", layer(71.5), Verdict::Differs),
            ] {
                let g = GriddedField::from_rows(&fe_rows(&fe, w, h), 1.0, [0.0, 0.0]).unwrap();
                let v = virtual_dic(&r, &g, &opts, &sopts).unwrap();
                let (z, m) = compare_maps(&measured, &v).unwrap();
                println!(
                    "{name} seed {seed}, FE {fe_name}: {} points, RMS z {:.3}, beyond 2σ \
                     {:.2} %, beyond 3σ {:.2} %, beyond 5σ {}, max |z| {:.2}, block χ²/N {:.2} \
                     over {} (limit {:.2}): {:?}",
                    m.points,
                    m.rms_z,
                    100.0 * m.beyond_2,
                    100.0 * m.beyond_3,
                    m.beyond_5,
                    m.max_abs_z,
                    m.block_chi2,
                    m.blocks,
                    m.block_limit,
                    m.verdict
                );
                assert_eq!(z.len(), measured.grid.len());
                assert!(m.points > measured.grid.len() / 2, "{} points", m.points);
                assert!(m.blocks >= 20, "{} blocks", m.blocks);
                assert_eq!(m.verdict, want, "{name} seed {seed}, FE {fe_name}");
                if want == Verdict::Consistent {
                    assert!(
                        (0.85..=1.15).contains(&m.rms_z),
                        "{name} seed {seed}: RMS z {}",
                        m.rms_z
                    );
                    assert_eq!(m.beyond_5, 0, "{name} seed {seed}: max |z| {}", m.max_abs_z);
                }
                seen.push(m);
            }
            // the wrong field is further from the measurement than the exact one, point by
            // point and block by block
            assert!(
                seen[1].rms_z > seen[0].rms_z + 0.05,
                "{name} seed {seed}: RMS z {} then {}",
                seen[0].rms_z,
                seen[1].rms_z
            );
            assert!(
                seen[1].block_chi2 > 2.0 * seen[0].block_chi2,
                "{name} seed {seed}: block χ²/N {} then {}",
                seen[0].block_chi2,
                seen[1].block_chi2
            );
        }
    }
}

/// The block test's χ² limit at 0.1 % false alarm (Wilson–Hilferty) against the exact
/// quantiles χ²_0.999(k) (regularised incomplete gamma): on the safe side, by at most 0.6 %.
#[test]
fn the_block_limit_is_the_chi2_quantile() {
    for (k, exact, within) in [
        (10.0, 29.588, 0.006),
        (26.0, 54.052, 0.0021),
        (48.0, 84.037, 0.001),
    ] {
        let q = chi2_quantile(k, 3.090_232);
        assert!(
            q >= exact && q <= exact * (1.0 + within),
            "k {k}: {q} against {exact}"
        );
    }
}
