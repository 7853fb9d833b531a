//! Virtual DIC against a capture whose truth is known: an analytic boundary layer filmed at
//! 0.5 % noise, its FE field given as the exact displacement on a 2 px lattice, on dense
//! speckle and on sparse dots, over five speckle and noise seeds. An FE field that is the truth
//! is consistent with the measurement map to map (RMS z 0.85–1.15, no point beyond 5σ); one
//! whose decay length is 30 % too long differs on both. On sparse dots the point noise is
//! 2–3x larger and the wrong field stays within the point allowances (RMS z about 1.0): the
//! block means of z find it. The same FE given at 5738 scattered nodes (refined towards the
//! band, linear per Delaunay triangle) reads as the lattice: dense RMS z 1.085 both, sparse dots
//! 0.909 against 0.910, the levelled maps apart by RMS 0.006–0.009σ (at most 0.11σ), and its
//! wrong decay length differs as on the lattice.

mod common;

use common::coverage::quantise14;
use common::layers::{dense, sparse};
use dicurve::compare::fe_displacement::FeDisplacement;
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
                let v = virtual_dic(&r, &g.into(), &opts, &sopts).unwrap();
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

/// The field of `d` at scattered nodes over the frame, as an FE mesh refined towards the
/// stiffener would give them: node rows on the band's edges (y = 30 and 70 px, the mesh
/// conforming to the stiffener) and on the straight border 8 px outside the frame, between
/// them rows spaced 1.5 px at the band's edges growing to 6 px far from it, the nodes of a row
/// as far apart as the rows, each moved at random by up to ±0.3 of that spacing along x and y.
/// Rows in mm at 1 px/mm.
fn scattered_rows(d: &Deformation, w: usize, h: usize, seed: u64) -> Vec<[f64; 4]> {
    use dicurve::rng::Rng;
    let mut rng = Rng::new(seed);
    let (lo, hi) = ([-8.0, -8.0], [w as f64 + 8.0, h as f64 + 8.0]);
    let edges = [30.0, 70.0];
    let spacing = |y: f64| {
        let dist = edges
            .iter()
            .map(|e| (y - e).abs())
            .fold(f64::INFINITY, f64::min);
        1.5 + 4.5 * (1.0 - (-dist / 40.0).exp())
    };
    // row levels: stepped by the spacing, the band edges and the border exactly
    let mut levels = vec![lo[1]];
    let mut y = lo[1];
    loop {
        y += spacing(y);
        if y >= hi[1] - 0.5 * spacing(hi[1]) {
            break;
        }
        levels.push(y);
    }
    levels.retain(|y| edges.iter().all(|e| (y - e).abs() > 0.4 * spacing(*e)));
    levels.extend(edges);
    levels.push(hi[1]);
    levels.sort_by(f64::total_cmp);
    let mut rows = Vec::new();
    for &y in &levels {
        let s = spacing(y);
        let fixed = y == lo[1] || y == hi[1] || edges.contains(&y);
        let mut xs = vec![lo[0]];
        let mut x = lo[0] + s * (0.5 + 0.5 * rng.uniform());
        while x < hi[0] - 0.5 * s {
            xs.push(x + 0.3 * s * (2.0 * rng.uniform() - 1.0));
            x += s;
        }
        xs.push(hi[0]);
        for (k, &x) in xs.iter().enumerate() {
            let border = k == 0 || k + 1 == xs.len();
            let yy = if fixed || border {
                y
            } else {
                y + 0.3 * s * (2.0 * rng.uniform() - 1.0)
            };
            let [u, v] = d.displacement(x, yy);
            rows.push([x, yy, u, v]);
        }
    }
    rows
}

/// The boundary layer given at scattered nodes (linear per Delaunay triangle) reads as the
/// same FE as on the 2 px lattice: both consistent with the measurement map to map, with the
/// same point and block figures within a few hundredths, the levelled maps apart by a small
/// share of the point σ; and a wrong decay length given at nodes still differs.
#[test]
fn an_fe_field_at_scattered_nodes_reads_as_the_gridded_one() {
    for (name, speckle, seed) in [("dense", dense(), 3), ("sparse dots", sparse(), 11)] {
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
        let nodes = scattered_rows(&truth, w, h, 5);
        let nodal = FeDisplacement::from_rows(&nodes, 1.0, [0.0, 0.0]).unwrap();
        assert_eq!(nodal.kind(), "nodal");
        let gridded = FeDisplacement::from_rows(&fe_rows(&truth, w, h), 1.0, [0.0, 0.0]).unwrap();
        assert_eq!(gridded.kind(), "gridded");
        // the interpolated displacement against the closed form over the frame, off the
        // lattice's nodes
        let mut worst: [f64; 2] = [0.0; 2];
        for j in 0..90 {
            for i in 0..50 {
                let (x, y) = (i as f64 * 4.0 + 0.37, j as f64 * 4.0 + 1.61);
                let t = truth.displacement(x, y);
                for (k, f) in [&gridded, &nodal].iter().enumerate() {
                    let u = f.displacement(x, y);
                    worst[k] = worst[k].max((u[0] - t[0]).abs().max((u[1] - t[1]).abs()));
                }
            }
        }
        let vg = virtual_dic(&r, &gridded, &opts, &sopts).unwrap();
        let vn = virtual_dic(&r, &nodal, &opts, &sopts).unwrap();
        let (_, mg) = compare_maps(&measured, &vg).unwrap();
        let (_, mn) = compare_maps(&measured, &vn).unwrap();
        // the two levelled maps apart, in the measurement's point σ
        let (lg, ln) = (vg.levelled_eyy(), vn.levelled_eyy());
        let dz: Vec<f64> = (0..lg.len())
            .map(|k| (lg[k] - ln[k]) / measured.sigma[k].eyy)
            .filter(|v| v.is_finite())
            .collect();
        let rms_dz = (dz.iter().map(|v| v * v).sum::<f64>() / dz.len() as f64).sqrt();
        let max_dz = dz.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        println!(
            "{name} seed {seed}: {} nodes; max |u − truth| gridded {:.2e} px, nodal {:.2e} px; \
             RMS z gridded {:.3}, nodal {:.3}; beyond 3σ {:.2} %, {:.2} %; block χ²/N {:.2}, \
             {:.2} (limit {:.2}); levelled maps apart by RMS {:.3}σ, max {:.3}σ over {} \
             points: {:?}, {:?}",
            nodes.len(),
            worst[0],
            worst[1],
            mg.rms_z,
            mn.rms_z,
            100.0 * mg.beyond_3,
            100.0 * mn.beyond_3,
            mg.block_chi2,
            mn.block_chi2,
            mn.block_limit,
            rms_dz,
            max_dz,
            dz.len(),
            mg.verdict,
            mn.verdict
        );
        assert_eq!(mg.verdict, Verdict::Consistent, "{name}: gridded");
        assert_eq!(mn.verdict, Verdict::Consistent, "{name}: nodal");
        assert!(
            (0.85..=1.15).contains(&mn.rms_z),
            "{name}: RMS z {}",
            mn.rms_z
        );
        assert_eq!(mn.beyond_5, 0, "{name}: max |z| {}", mn.max_abs_z);
        assert!(dz.len() > measured.grid.len() / 2);
        assert!((mn.rms_z - mg.rms_z).abs() < 0.03, "{name}");
        assert!(rms_dz < 0.05 && max_dz < 0.3, "{name}: {rms_dz} {max_dz}");
        assert!(worst[1] < 2e-3, "{name}: {}", worst[1]);
        // a decay length 30 % too long, at the same nodes: differs
        let wrong =
            FeDisplacement::from_rows(&scattered_rows(&layer(71.5), w, h, 5), 1.0, [0.0, 0.0])
                .unwrap();
        let (_, mw) =
            compare_maps(&measured, &virtual_dic(&r, &wrong, &opts, &sopts).unwrap()).unwrap();
        println!(
            "{name} seed {seed}, nodal decay +30 %: RMS z {:.3}, block χ²/N {:.2}: {:?}",
            mw.rms_z, mw.block_chi2, mw.verdict
        );
        assert_eq!(mw.verdict, Verdict::Differs, "{name}: wrong at nodes");
    }
}
