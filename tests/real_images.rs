//! Real images: the open-hole CFRP pair of the DIC Challenge 1.0 (sample 12), compared with
//! OpenCorr's published FFT-CC + IC-GN result for the same subset (33 px) and grid (step 2,
//! x 30..228, y 30..628). See `../shared/real/README.md`. Skipped (with a message) when the folder
//! is missing.

mod common;

use common::fields::status_line;
use common::real::{
    options, read_reference, DEFORMED_FRAME, OPENCORR_CSV, REAL_DIR, REFERENCE_FRAME,
};
use dicurve::correlate::{correlate, make_grid, Correlation};
use dicurve::image::DepthOverride;
use dicurve::io::read_frame;
use std::path::PathBuf;

fn real_dir() -> Option<PathBuf> {
    let d = PathBuf::from(REAL_DIR);
    if d.join(OPENCORR_CSV).exists() {
        Some(d)
    } else {
        println!("{}: not found, skipping the real-image test", d.display());
        None
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn oht_cfrp_agrees_with_opencorr() {
    let Some(dir) = real_dir() else { return };
    let r = read_frame(&dir.join(REFERENCE_FRAME), DepthOverride::Auto).unwrap();
    let d = read_frame(&dir.join(DEFORMED_FRAME), DepthOverride::Auto).unwrap();
    let reference = read_reference(&dir.join(OPENCORR_CSV));
    let opts = options();
    let (w, h) = (r.image.width(), r.image.height());
    let grid = make_grid(w, h, &opts).unwrap();
    assert_eq!(
        (grid.x0, grid.y0, grid.step, grid.nx, grid.ny),
        (30, 30, 2, 100, 300)
    );
    assert_eq!(reference.len(), grid.len());
    let c: Correlation = correlate(&r.image, &d.image, &opts, None, None).unwrap();
    let (mut du, mut dv) = (Vec::new(), Vec::new());
    let mut within = 0;
    let (mut low_ref, mut low_ref_invalid, mut low_ref_close) = (0, 0, 0);
    let mut ours_invalid_ref_confident = 0;
    for q in &reference {
        let (i, j) = ((q.x - grid.x0) / grid.step, (q.y - grid.y0) / grid.step);
        assert_eq!(grid.position(i, j), (q.x, q.y));
        let p = c.field.points[j * grid.nx + i];
        if q.zncc < 0.9 {
            low_ref += 1;
            if !p.is_ok() {
                low_ref_invalid += 1;
            } else if (p.warp.u - q.u).abs().max((p.warp.v - q.v).abs()) <= 0.02 {
                low_ref_close += 1;
            }
            continue;
        }
        if !p.is_ok() {
            ours_invalid_ref_confident += 1;
            continue;
        }
        let (a, b) = ((p.warp.u - q.u).abs(), (p.warp.v - q.v).abs());
        within += usize::from(a <= 0.02 && b <= 0.02);
        du.push(a);
        dv.push(b);
    }
    let n = du.len();
    let frac = within as f64 / n as f64;
    let (mu, mv) = (percentile(&mut du, 0.5), percentile(&mut dv, 0.5));
    let (pu, pv) = (percentile(&mut du, 0.95), percentile(&mut dv, 0.95));
    println!(
        "real: {} points, ours valid {} [{}], reference ZNCC >= 0.9: {}; compared {n}",
        reference.len(),
        c.field.valid_count(),
        status_line(&c.field),
        reference.len() - low_ref
    );
    println!("real: |du| median {mu:.4} p95 {pu:.4}; |dv| median {mv:.4} p95 {pv:.4} px");
    println!(
        "real: both within 0.02 px at {:.2} % of compared points (target 95 %)",
        100.0 * frac
    );
    println!(
        "real: reference-confident points we reject: {ours_invalid_ref_confident}; \
         reference ZNCC < 0.9: {low_ref}, of which we mark {low_ref_invalid} invalid \
         ({:.1} %), and {low_ref_close} valid within 0.02 px of the reference",
        100.0 * low_ref_invalid as f64 / low_ref.max(1) as f64
    );
    assert!(n > 25_000, "only {n} points compared");
    assert!(
        pu <= 0.02 && pv <= 0.02,
        "p95 |du| {pu:.4}, |dv| {pv:.4} px"
    );
    assert!(frac >= 0.95, "{:.2} % within 0.02 px", 100.0 * frac);
    assert!(
        low_ref_invalid * 2 > low_ref,
        "only {low_ref_invalid} of {low_ref} low-ZNCC reference points invalid"
    );
}
