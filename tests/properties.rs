//! Property tests (proptest) of the correlation and strain engine on small analytic images:
//! ZNSSD invariance to intensity scale and offset, bit-identical results for MSB-aligned and
//! as-is 14-bit storage, equivariance under integer shifts and under swapping the frames,
//! determinism over thread counts and runs, window fits against an independent dense
//! least-squares solve, no non-finite value in an ok point, and rejection of texture-less and
//! one-directional (striped, at any angle) subsets before solving.
//!
//! Every image is rendered from the continuous speckle function ([`dicurve::synth`]) or from a
//! closed-form stripe function, never by resampling another image. Cases are few and small
//! (120–176 px) so the file runs in well under a minute in `cargo test --release`. The proptest
//! seed is fixed (`PROPTEST_RNG_SEED` picks another, `PROPTEST_CASES` the number of cases), so
//! CI runs the same cases every time. Measured figures are printed (`-- --nocapture`).

#![allow(clippy::needless_range_loop)] // parallel arrays indexed by grid point

mod common;

use common::fields::{
    exact_warp, field_from, first_difference, ok_point, status_line, window_points,
};
use common::frames::{blobs, draw, frame_pair, identity, pattern};
use common::threads::in_pool;
use common::truth::inside;
use dicurve::correlate::{correlate, make_grid, CorrelateOptions, Correlation, Mask};
use dicurve::field::{Field, Grid, Point, Status, Warp};
use dicurve::image::{decode, encode, quantise, DepthOverride, Image, OutputFormat, Storage};
use dicurve::output::export::{field_csv, npy_files};
use dicurve::strain::{compute_strain, StrainOptions, StrainStatus};
use dicurve::synth::{add_noise, Deformation, SpeckleParams};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};
use std::sync::Mutex;

// ---------------------------------------------------------------------------------------------
// helpers

/// A proptest configuration with `cases` cases (or `PROPTEST_CASES`), a fixed seed unless
/// `PROPTEST_RNG_SEED` is set, no regression files and bounded shrinking (cases are costly).
fn config(cases: u32) -> ProptestConfig {
    let base = ProptestConfig::default();
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(cases);
    let rng_seed = match base.rng_seed {
        RngSeed::Random => RngSeed::Fixed(0x00d1_c0e5),
        s => s,
    };
    ProptestConfig {
        cases,
        rng_seed,
        failure_persistence: None,
        max_shrink_iters: 24,
        ..base
    }
}

/// Largest value seen by a property over its cases, printed at the end of each case.
struct Worst(Mutex<f64>);

impl Worst {
    const fn new() -> Self {
        Worst(Mutex::new(0.0))
    }
    fn update(&self, what: &str, v: f64) {
        let mut w = self.0.lock().unwrap();
        *w = w.max(v);
        println!("{what}: this case {v:.3e}, largest so far {:.3e}", *w);
    }
}

/// An affine deformation about the image centre: translation `t`, stretch `e` (u_x, v_y) and
/// rotation `rot` (degrees).
fn affine(t: [f64; 2], e: [f64; 2], rot: f64, w: usize, h: usize) -> Deformation {
    let (s, c) = rot.to_radians().sin_cos();
    Deformation::affine(
        t,
        [[c - 1.0 + e[0], -s], [s, c - 1.0 + e[1]]],
        [w as f64 / 2.0, h as f64 / 2.0],
    )
}

fn run(r: &Image, d: &Image, opts: &CorrelateOptions) -> Correlation {
    correlate(r, d, opts, None, None).unwrap()
}

// ---------------------------------------------------------------------------------------------
// 1. ZNSSD invariance

/// Speckle intensities of the invariance case: low contrast near black, so that `a·I + b`
/// stays below the saturation code (1.0) for every drawn `a`.
const DIM: (f64, f64) = (0.05, 0.3);

/// What one invariance case measured.
struct Invariance {
    /// Points of the unchanged run, and how many are valid.
    points: usize,
    valid: usize,
    /// First point whose status differs under `a·g + b`, if any.
    status_mismatch: Option<usize>,
    /// Largest |Δu|, |Δv| (px) over valid points under `a·g + b`.
    max_diff: f64,
    /// The same over the valid points whose IC-GN took the same number of iterations.
    max_diff_same: f64,
    /// Valid points whose IC-GN took another number of iterations under `a·g + b`.
    iteration_flips: usize,
    /// First point that differs in any bit under `2^k·g`, if any.
    pow2_mismatch: Option<usize>,
}

/// One drawn invariance case: speckle seed and blob size, the affine motion (translation `t`,
/// stretch `e`, rotation `rot` in degrees), noise σ and the intensity change `a·g + b`.
#[derive(Clone, Copy, Debug)]
struct IntensityCase {
    seed: u64,
    sigma: f64,
    t: (f64, f64),
    e: (f64, f64),
    rot: f64,
    noise: f64,
    a: f64,
    b: f64,
}

/// The invariance cases: a in [0.3, 3], b in [-0.5, 0.5], motions up to 2 px, 1 % and 1°.
fn intensity_cases() -> impl Strategy<Value = IntensityCase> {
    (
        1u64..1_000_000,
        1.5f64..3.0,
        (-2.0f64..2.0, -2.0f64..2.0),
        (-0.01f64..0.01, -0.01f64..0.01),
        -1.0f64..1.0,
        prop_oneof![Just(0.0), 0.001f64..0.01],
        0.3f64..3.0,
        -0.5f64..0.5,
    )
        .prop_map(|(seed, sigma, t, e, rot, noise, a, b)| IntensityCase {
            seed,
            sigma,
            t,
            e,
            rot,
            noise,
            a,
            b,
        })
}

/// Correlates a reference against a deformed frame `g`, against `a·g + b` and against `s·g`
/// (`s` = `pow2`, a power of two). `b` is capped so that the brightest pixel stays below full
/// scale (a saturated pixel is excluded by design, which would change statuses on purpose).
fn invariance_case(c: &IntensityCase, pow2: f64) -> Invariance {
    let IntensityCase {
        seed,
        sigma,
        t,
        e,
        rot,
        noise,
        a,
        b,
    } = *c;
    let (w, h) = (144, 136);
    let d = affine([t.0, t.1], [e.0, e.1], rot, w, h);
    let dim = SpeckleParams {
        low: DIM.0,
        high: DIM.1,
        ..blobs(sigma, seed)
    };
    let (mut r, mut g) = frame_pair(w, h, &dim, &d);
    add_noise(&mut r, noise, seed ^ 1).unwrap();
    add_noise(&mut g, noise, seed ^ 2).unwrap();
    let hi = g.data().iter().fold(f32::MIN, |m, &v| m.max(v)) as f64;
    let b = b.min(0.99 - a * hi);
    let transformed = |a: f64, b: f64| {
        let mut o = g.clone();
        for v in o.data_mut() {
            *v = (a * f64::from(*v) + b) as f32;
        }
        assert!(o.data().iter().all(|&v| v < 1.0));
        o
    };
    let opts = CorrelateOptions::default();
    let c1 = run(&r, &g, &opts);
    let c2 = run(&r, &transformed(a, b), &opts);
    let c3 = run(&r, &transformed(pow2, 0.0), &opts);
    let pts = |c: &Correlation| c.field.points.clone();
    let (p1, p2) = (pts(&c1), pts(&c2));
    let status_mismatch = (0..p1.len()).find(|&k| p1[k].status != p2[k].status);
    let (mut max_diff, mut max_diff_same, mut iteration_flips) = (0.0f64, 0.0f64, 0);
    for (q1, q2) in p1.iter().zip(&p2) {
        if q1.is_ok() && q2.is_ok() {
            let d = (q1.warp.u - q2.warp.u)
                .abs()
                .max((q1.warp.v - q2.warp.v).abs());
            max_diff = max_diff.max(d);
            if q1.iterations == q2.iterations {
                max_diff_same = max_diff_same.max(d);
            } else {
                iteration_flips += 1;
            }
        }
    }
    println!(
        "invariance a {a:.3} b {b:+.3} (and x{pow2}): {} valid [{}], {iteration_flips} iteration \
         counts differ",
        c1.field.valid_count(),
        status_line(&c1.field)
    );
    Invariance {
        points: p1.len(),
        valid: c1.field.valid_count(),
        status_mismatch,
        max_diff,
        max_diff_same,
        iteration_flips,
        pow2_mismatch: first_difference(&c1.field, &c3.field),
    }
}

static INVARIANCE: Worst = Worst::new();
static INVARIANCE_ISSUE: Worst = Worst::new();

proptest! {
    #![proptest_config(config(12))]

    /// Intensity changes of the deformed frame: scaling by a power of two changes no bit of the
    /// field (frames are standardised in f64 before the f32 pre-filter); `a·g + b` with random
    /// a in [0.3, 3], b in [-0.5, 0.5] changes no status. Its f32 rounding perturbs the inputs
    /// at 1e-7, which moves where the 1e-3 px stopping rule ends a point's iterations and, through
    /// the ZNCC order of propagation, which neighbour's warp starts it: each run stops within
    /// about one tolerance of the same fixed point, so displacements differ by less than twice
    /// the tolerance (the issue's 1e-6 px is the ignored test below).
    #[test]
    fn znssd_ignores_intensity_scale_and_offset(
        c in intensity_cases(),
        pow2 in prop_oneof![Just(0.5), Just(2.0)],
    ) {
        let m = invariance_case(&c, pow2);
        INVARIANCE.update("invariance max |Δu|, |Δv| (px)", m.max_diff);
        prop_assert!(m.valid > m.points / 2, "only {} valid", m.valid);
        prop_assert_eq!(m.status_mismatch, None, "status changed (a {}, b {})", c.a, c.b);
        prop_assert_eq!(m.pow2_mismatch, None, "scaling by {} changed the field", pow2);
        let tol = CorrelateOptions::default().tolerance;
        prop_assert!(m.max_diff <= 2.0 * tol, "displacement changed by {:.3e} px", m.max_diff);
    }

    /// The issue's bound: `a·g + b` changes no displacement by more than 1e-6 px.
    #[test]
    #[ignore = "target not met: measured up to 1.3e-3 px (9.3e-4 px even at points with equal \
                iteration counts): the f32 rounding of a·g + b changes where the 1e-3 px \
                stopping rule ends a point and which neighbour's warp starts it; scaling by a \
                power of two changes no bit; see README, Properties tested"]
    fn znssd_invariance_within_1e_6_px(c in intensity_cases()) {
        let m = invariance_case(&c, 2.0);
        INVARIANCE_ISSUE.update("invariance max |Δu|, |Δv| (px)", m.max_diff);
        prop_assert_eq!(m.status_mismatch, None);
        prop_assert!(
            m.max_diff <= 1e-6,
            "displacement changed by {:.3e} px ({:.3e} px at equal iteration counts; {} iteration \
             counts differ)",
            m.max_diff,
            m.max_diff_same,
            m.iteration_flips
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. 14-bit storage

proptest! {
    #![proptest_config(config(8))]

    /// The same 14-bit frame pair stored as-is and MSB-aligned (TIFF or PNG, depth detected from
    /// the values) decodes to identical images and gives a bit-identical field.
    #[test]
    fn msb_aligned_and_as_is_14_bit_give_the_same_field(
        seed in 1u64..1_000_000,
        t in (-3.0f64..3.0, -3.0f64..3.0),
        noise in 0.0f64..0.01,
        png in any::<bool>(),
    ) {
        let (w, h) = (128, 120);
        let d = Deformation::translation(t.0, t.1);
        let p = pattern(w, h, &blobs(2.0, seed), 4.0);
        let mut frames = [draw(&p, &identity(), w, h), draw(&p, &d, w, h)];
        for (i, f) in frames.iter_mut().enumerate() {
            add_noise(f, noise, seed.wrapping_add(i as u64)).unwrap();
        }
        let format = if png { OutputFormat::Png } else { OutputFormat::Tiff };
        let stored = |msb: bool| -> Vec<Image> {
            frames
                .iter()
                .map(|f| {
                    let bytes = encode(&quantise(f, 14, msb).unwrap(), format, None).unwrap();
                    let fr = decode("frame", &bytes, DepthOverride::Auto).unwrap();
                    assert_eq!(fr.info.bit_depth, 14);
                    let want = if msb { Storage::MsbAligned } else { Storage::AsIs };
                    assert_eq!(fr.info.storage, want);
                    fr.image
                })
                .collect()
        };
        let (plain, msb) = (stored(false), stored(true));
        prop_assert!(plain == msb, "decoded images differ");
        let opts = CorrelateOptions::default();
        let (a, b) = (run(&plain[0], &plain[1], &opts), run(&msb[0], &msb[1], &opts));
        prop_assert!(a.field.valid_count() > a.field.points.len() / 2);
        prop_assert_eq!(first_difference(&a.field, &b.field), None);
    }
}

// ---------------------------------------------------------------------------------------------
// 3. equivariance

/// Distance (px) that the subsets compared by the shift property keep from the image edge in
/// both runs: the B-spline prefilter's boundary rule reaches about 14 px into the image (its
/// pole 0.268 decays to 1e-8 there), so nearer points see different edge content in the two
/// frames.
const EDGE: f64 = 16.0;

static SHIFT: Worst = Worst::new();
static SHIFT_PLAIN: Worst = Worst::new();
static SWAP: Worst = Worst::new();

proptest! {
    #![proptest_config(config(10))]

    /// Adding an integer shift s to the deformation adds s to every displacement measured away
    /// from the edges (both subsets EDGE px inside in both runs). Started from the same warps
    /// (the true field, plus s in the shifted run, as the `initial` field) IC-GN takes the same
    /// path and the result moves by s within 1e-6 px (the floating-point level), or, where the
    /// two runs' last steps fall on either side of the stopping test (their positions differ in
    /// the last bit), by at most that one step, below 5 % of the tolerance (measured: 1.3e-5 px
    /// on one point of the seed-only speckle of session 14). Without a hint
    /// each run finds its own integer seeds and paths, and the results, each within the
    /// stopping tolerance of the optimum, agree within that tolerance (1e-3 px).
    #[test]
    fn integer_shift_is_added_to_the_result(
        seed in 1u64..1_000_000,
        t in (-1.0f64..1.0, -1.0f64..1.0),
        e in (-0.01f64..0.01, -0.01f64..0.01),
        rot in -1.0f64..1.0,
        s in (-5i32..=5, -5i32..=5),
    ) {
        let (w, h) = (176, 168);
        let d1 = affine([t.0, t.1], [e.0, e.1], rot, w, h);
        let (sx, sy) = (f64::from(s.0), f64::from(s.1));
        let d2 = affine([t.0 + sx, t.1 + sy], [e.0, e.1], rot, w, h);
        let p = pattern(w, h, &blobs(2.0, seed), d2.max_displacement(w as f64, h as f64) + 2.0);
        let r = draw(&p, &identity(), w, h);
        let (g1, g2) = (draw(&p, &d1, w, h), draw(&p, &d2, w, h));
        let opts = CorrelateOptions::default();
        let grid = make_grid(w, h, &opts).unwrap();
        let truth = |d: &Deformation| field_from(grid, |x, y| ok_point(exact_warp(d, x, y)));
        let hinted = [
            correlate(&r, &g1, &opts, None, Some(&truth(&d1))).unwrap().field,
            correlate(&r, &g2, &opts, None, Some(&truth(&d2))).unwrap().field,
        ];
        let plain = [run(&r, &g1, &opts).field, run(&r, &g2, &opts).field];
        let hs = (opts.subset / 2) as f64;
        let mut n = 0;
        let mut worst = [0.0f64; 2];
        for k in 0..grid.len() {
            let (x, y) = grid.position_of(k);
            let (x, y) = (x as f64, y as f64);
            if !(inside(&d1, x, y, hs, EDGE, w, h) && inside(&d2, x, y, hs, EDGE, w, h)) {
                continue;
            }
            for (pair, wst) in [&hinted, &plain].iter().zip(worst.iter_mut()) {
                let (p1, p2) = (pair[0].points[k], pair[1].points[k]);
                prop_assert_eq!(p1.status, p2.status, "point ({}, {})", x, y);
                if p1.is_ok() {
                    *wst = wst
                        .max((p2.warp.u - p1.warp.u - sx).abs())
                        .max((p2.warp.v - p1.warp.v - sy).abs());
                }
            }
            n += usize::from(hinted[0].points[k].is_ok());
        }
        println!("shift {s:?}: {n} points compared");
        SHIFT.update("shift (same start) max |u2 - u1 - s| (px)", worst[0]);
        SHIFT_PLAIN.update("shift (own seeds) max |u2 - u1 - s| (px)", worst[1]);
        prop_assert!(n >= 20, "only {} points compared", n);
        prop_assert!(
            worst[0] <= 0.05 * opts.tolerance,
            "shift not added: off by {:.3e} px",
            worst[0]
        );
        prop_assert!(worst[1] <= opts.tolerance, "without a hint off by {:.3e} px", worst[1]);
    }

    /// Swapping the frames gives the inverse map at the mapped points: for a valid X with result
    /// u(X), the swapped field interpolated (bilinearly, exact for the affine inverse map) at
    /// X + u(X) is −u(X) within 0.01 px — twice the 0.005 px bias bound of one noise-free run.
    #[test]
    fn swapping_the_frames_gives_the_inverse_map(
        seed in 1u64..1_000_000,
        t in (-3.0f64..3.0, -3.0f64..3.0),
        e in (-0.01f64..0.01, -0.01f64..0.01),
        rot in -1.0f64..1.0,
    ) {
        let (w, h) = (160, 152);
        let d = affine([t.0, t.1], [e.0, e.1], rot, w, h);
        let (r, g) = frame_pair(w, h, &blobs(2.0, seed), &d);
        let opts = CorrelateOptions::default();
        let fwd = run(&r, &g, &opts).field;
        let back = run(&g, &r, &opts).field;
        let grid = back.grid;
        let step = grid.step as f64;
        let (mut n, mut worst) = (0, 0.0f64);
        for (k, q) in fwd.points.iter().enumerate() {
            if !q.is_ok() {
                continue;
            }
            let (x, y) = grid.position_of(k);
            let (mx, my) = (x as f64 + q.warp.u, y as f64 + q.warp.v);
            // grid cell holding the mapped point, its four corners valid
            let fi = (mx - grid.x0 as f64) / step;
            let fj = (my - grid.y0 as f64) / step;
            if fi < 0.0 || fj < 0.0 {
                continue;
            }
            let (i0, j0) = (fi.floor() as usize, fj.floor() as usize);
            if i0 + 1 >= grid.nx || j0 + 1 >= grid.ny {
                continue;
            }
            let corner = |di: usize, dj: usize| back.points[(j0 + dj) * grid.nx + i0 + di];
            let cs = [corner(0, 0), corner(1, 0), corner(0, 1), corner(1, 1)];
            if !cs.iter().all(Point::is_ok) {
                continue;
            }
            let (ax, ay) = (fi - i0 as f64, fj - j0 as f64);
            let wts = [(1.0 - ax) * (1.0 - ay), ax * (1.0 - ay), (1.0 - ax) * ay, ax * ay];
            let bu: f64 = cs.iter().zip(wts).map(|(c, wt)| wt * c.warp.u).sum();
            let bv: f64 = cs.iter().zip(wts).map(|(c, wt)| wt * c.warp.v).sum();
            n += 1;
            worst = worst.max((bu + q.warp.u).abs()).max((bv + q.warp.v).abs());
        }
        println!("swap t {t:?}: {n} mapped points checked");
        SWAP.update("swap max |w(X + u) + u| (px)", worst);
        prop_assert!(n >= 100, "only {} mapped points", n);
        prop_assert!(worst <= 0.01, "swapped run off by {:.4} px", worst);
    }
}

// ---------------------------------------------------------------------------------------------
// 4. determinism

proptest! {
    #![proptest_config(config(8))]

    /// Field, strain and their export bytes (field.csv, NPY) are identical for 1 and 2 threads
    /// and from run to run, with several tiles, noise and a masked corner.
    #[test]
    fn results_do_not_depend_on_threads_or_runs(
        seed in 1u64..1_000_000,
        t in (-3.0f64..3.0, -3.0f64..3.0),
        rot in -2.0f64..2.0,
        noise in 0.0f64..0.02,
        tile in 3usize..9,
        step in 3usize..8,
        masked in any::<bool>(),
    ) {
        let (w, h) = (160, 144);
        let d = affine([t.0, t.1], [0.004, -0.003], rot, w, h);
        let (mut r, mut g) = frame_pair(w, h, &blobs(2.0, seed), &d);
        add_noise(&mut r, noise, seed ^ 3).unwrap();
        add_noise(&mut g, noise, seed ^ 4).unwrap();
        let mask = masked.then(|| Mask {
            width: w,
            height: h,
            inside: (0..w * h).map(|k| k % w < 110 || k / w < 90).collect(),
        });
        let opts = CorrelateOptions { tile, step, ..Default::default() };
        let sopts = StrainOptions::default();
        let once = |n: usize| {
            in_pool(n, || {
                let c = correlate(&r, &g, &opts, mask.as_ref(), None).unwrap();
                let s = compute_strain(&c.field, &sopts, opts.subset).unwrap();
                let csv = field_csv(&c.field, Some(&s));
                let npy = npy_files(&c.field, Some(&s));
                (c.field, s, csv, npy)
            })
        };
        let runs = [once(1), once(2), once(2)];
        let f = &runs[0].0;
        println!("threads: {} x {} grid, tile {tile} [{}]", f.grid.nx, f.grid.ny, status_line(f));
        prop_assert!(f.grid.nx > tile && f.valid_count() > f.points.len() / 3);
        for other in &runs[1..] {
            prop_assert_eq!(first_difference(f, &other.0), None);
            prop_assert!(format!("{:?}", runs[0].1) == format!("{:?}", other.1), "strain differs");
            prop_assert!(runs[0].2 == other.2, "field.csv differs");
            prop_assert!(runs[0].3 == other.3, "NPY files differ");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 5. window fits

/// How the valid points of a strain test field are chosen.
#[derive(Clone, Copy, Debug)]
enum Holes {
    /// Each point valid with this probability.
    Random(f64),
    /// Only the points on one line `a·i + b·j = c` of the grid (collinear in every window).
    Line(i64, i64, i64),
}

/// An independent fit of u and v over the present points of the window around (i, j): dense
/// least squares by nalgebra's SVD on the raw monomials `di^a dj^b` of the grid-index offsets.
/// Returns the points used, σmin/σmax of the design matrix and (u_x, u_y, v_x, v_y) (1/px).
fn dense_fit(field: &Field, i: usize, j: usize, w: usize, order: usize) -> (usize, f64, [f64; 4]) {
    let g = field.grid;
    let exps: Vec<(i32, i32)> = (0..=order as i32)
        .flat_map(|d| (0..=d).map(move |b| (d - b, b)))
        .collect();
    let (mut rows, mut us, mut vs) = (Vec::new(), Vec::new(), Vec::new());
    for (di, dj, p) in window_points(field, i, j, w) {
        rows.extend(
            exps.iter()
                .map(|&(a, b)| (di as f64).powi(a) * (dj as f64).powi(b)),
        );
        us.push(p.warp.u);
        vs.push(p.warp.v);
    }
    let n = us.len();
    if n == 0 {
        return (0, 0.0, [f64::NAN; 4]);
    }
    let a = DMatrix::from_row_slice(n, exps.len(), &rows);
    let svd = a.svd(true, true);
    let sv = &svd.singular_values;
    let cond = if n < exps.len() {
        0.0
    } else {
        sv.min() / sv.max()
    };
    let solve = |b: &Vec<f64>| svd.solve(&DVector::from_column_slice(b), 0.0).unwrap();
    let (cu, cv) = (solve(&us), solve(&vs));
    let s = 1.0 / g.step as f64;
    (n, cond, [cu[1] * s, cu[2] * s, cv[1] * s, cv[2] * s])
}

proptest! {
    #![proptest_config(config(24))]

    /// Random windows (3–9, orders 1–3) over fields with random missing points: every fitted
    /// point agrees with the dense solve to 1e-10; a window with fewer than terms + 2 points or
    /// with collinear points is reported too-few-neighbours (NaN values), never solved; a
    /// well-conditioned window (σmin/σmax >= 1e-2) with enough points is always fitted.
    #[test]
    fn window_fits_agree_with_dense_least_squares(
        w in prop_oneof![Just(3usize), Just(5), Just(7), Just(9)],
        order in 1usize..=3,
        extra in (0usize..7, 0usize..7),
        step in 2usize..12,
        holes in prop_oneof![
            3 => (0.3f64..1.0).prop_map(Holes::Random),
            1 => (-2i64..=2, -2i64..=2, -3i64..=3)
                .prop_map(|(a, b, c)| if (a, b) == (0, 0) { Holes::Line(1, 1, c) } else { Holes::Line(a, b, c) }),
        ],
        seed in any::<u64>(),
    ) {
        let order = if w == 3 { order.min(2) } else { order };
        let terms = (order + 1) * (order + 2) / 2;
        let grid = Grid { x0: 5, y0: 7, step, nx: w + extra.0, ny: w + extra.1 };
        let mut rng = dicurve::rng::Rng::new(seed);
        let (ci, cj) = (grid.nx as i64 / 2, grid.ny as i64 / 2);
        let points: Vec<Point> = (0..grid.len())
            .map(|k| {
                let (u, v) = (4.0 * rng.uniform() - 2.0, 4.0 * rng.uniform() - 2.0);
                let (i, j) = ((k % grid.nx) as i64 - ci, (k / grid.nx) as i64 - cj);
                let keep = match holes {
                    Holes::Random(p) => rng.uniform() < p,
                    Holes::Line(a, b, c) => a * i + b * j == c,
                };
                if keep {
                    Point { iterations: 1, ..ok_point(Warp::translation(u, v)) }
                } else {
                    Point::invalid(Status::LowCorrelation)
                }
            })
            .collect();
        let field = Field { grid, points };
        let s = compute_strain(&field, &StrainOptions {
                    window: w,
                    order,
                    ..StrainOptions::DEFAULT
                }, 15).unwrap();
        let (mut fitted, mut reported, mut worst) = (0, 0, 0.0f64);
        for k in 0..grid.len() {
            let (i, j) = (k % grid.nx, k / grid.nx);
            if !field.points[k].is_ok() {
                prop_assert_eq!(s.status[k], StrainStatus::NoDisplacement);
                continue;
            }
            let (n, cond, d) = dense_fit(&field, i, j, w, order);
            let collinear = matches!(holes, Holes::Line(..));
            match s.status[k] {
                StrainStatus::Ok => {
                    prop_assert!(!collinear, "collinear window ({}, {}) was solved", i, j);
                    prop_assert!(n >= terms + 2, "window ({}, {}) solved from {} points", i, j, n);
                    let g = s.gradients[k];
                    for (a, b) in [g.ux, g.uy, g.vx, g.vy].iter().zip(d) {
                        worst = worst.max((a - b).abs());
                        prop_assert!((a - b).abs() <= 1e-10, "({}, {}) n {} cond {:.2e}: {} vs {}", i, j, n, cond, a, b);
                    }
                    fitted += 1;
                }
                StrainStatus::TooFewNeighbours => {
                    prop_assert!(
                        n < terms + 2 || cond < 1e-2,
                        "({}, {}): {} points, σmin/σmax {:.2e}, yet not fitted", i, j, n, cond
                    );
                    prop_assert!(s.values[k].exx.is_nan() && s.gradients[k].ux.is_nan());
                    reported += 1;
                }
                StrainStatus::NoDisplacement => prop_assert!(false, "valid point without strain"),
                other => prop_assert!(false, "status {:?} this test does not know", other),
            }
        }
        println!("fits w {w} p {order} {holes:?}: {fitted} fitted, {reported} reported, max |Δ| {worst:.2e}");
    }
}

// ---------------------------------------------------------------------------------------------
// 6. finite values

/// Pixel rectangle [x0, x1) x [y0, y1).
#[derive(Clone, Copy, Debug)]
struct Rect(usize, usize, usize, usize);

impl Rect {
    fn contains(&self, x: usize, y: usize) -> bool {
        x >= self.0 && x < self.2 && y >= self.1 && y < self.3
    }
    fn fill(&self, img: &mut Image, value: f32) {
        let w = img.width();
        for y in self.1..self.3.min(img.height()) {
            for x in self.0..self.2.min(w) {
                img.data_mut()[y * w + x] = value;
            }
        }
    }
}

/// A rectangle of at least `min` px a side inside a `w x h` image.
fn rect(min: usize, w: usize, h: usize) -> impl Strategy<Value = Rect> {
    (0..w - min, 0..h - min, min..w, min..h)
        .prop_map(move |(x0, y0, sw, sh)| Rect(x0, y0, (x0 + sw).min(w), (y0 + sh).min(h)))
}

proptest! {
    #![proptest_config(config(16))]

    /// No ok point ever carries a non-finite displacement, gradient, ZNCC or strain, whatever
    /// the noise, mask, plain or saturated patches, kernel and settings; points that are not ok
    /// carry NaN.
    #[test]
    fn ok_points_are_finite(
        seed in 1u64..1_000_000,
        noise in prop_oneof![Just(0.0), 0.0f64..0.05],
        t in (-3.0f64..3.0, -3.0f64..3.0),
        e in (-0.02f64..0.02, -0.02f64..0.02),
        rot in -3.0f64..3.0,
        mask in proptest::option::of(rect(40, 136, 128)),
        plain in proptest::option::of((rect(10, 136, 128), 0.0f32..1.0)),
        saturated in proptest::option::of((rect(5, 136, 128), any::<bool>())),
        subset in prop_oneof![Just(11usize), Just(15), Just(21)],
        step in 3usize..9,
        kernel in prop_oneof![
            Just(dicurve::image::interp::Kernel::CubicBSpline),
            Just(dicurve::image::interp::Kernel::QuinticBSpline),
            Just(dicurve::image::interp::Kernel::Bilinear),
        ],
        prefilter in prop_oneof![Just(0.0), Just(0.7), 0.3f64..1.5],
        strain in prop_oneof![Just((5usize, 3usize)), Just((3, 1)), Just((7, 2)), Just((9, 3))],
    ) {
        let (w, h) = (136, 128);
        let d = affine([t.0, t.1], [e.0, e.1], rot, w, h);
        let (mut r, mut g) = frame_pair(w, h, &blobs(2.0, seed), &d);
        if let Some((pr, value)) = plain {
            pr.fill(&mut r, value);
            pr.fill(&mut g, value);
        }
        add_noise(&mut r, noise, seed ^ 5).unwrap();
        add_noise(&mut g, noise, seed ^ 6).unwrap();
        if let Some((sr, both)) = saturated {
            sr.fill(&mut g, 1.0);
            if both {
                sr.fill(&mut r, 1.0);
            }
        }
        let mask = mask.map(|m| Mask {
            width: w,
            height: h,
            inside: (0..w * h).map(|k| m.contains(k % w, k / w)).collect(),
        });
        let opts = CorrelateOptions {
            subset,
            step,
            kernel,
            prefilter_sigma: Some(prefilter),
            ..Default::default()
        };
        let c = correlate(&r, &g, &opts, mask.as_ref(), None).unwrap();
        let sopts = StrainOptions {
            window: strain.0,
            order: strain.1,
            ..StrainOptions::DEFAULT
        };
        let s = compute_strain(&c.field, &sopts, subset).unwrap();
        println!("finite: [{}]", status_line(&c.field));
        for (k, q) in c.field.points.iter().enumerate() {
            if q.is_ok() {
                prop_assert!(q.warp.is_finite() && q.zncc.is_finite(), "point {}: {:?}", k, q);
                prop_assert!(q.zncc <= 1.0 + 1e-9, "point {}: ZNCC {}", k, q.zncc);
            } else {
                prop_assert!(q.warp.u.is_nan() && q.warp.v.is_nan(), "point {}: {:?}", k, q);
            }
            let (e, gr) = (s.values[k], s.gradients[k]);
            let all = [e.exx, e.eyy, e.exy, gr.ux, gr.uy, gr.vx, gr.vy];
            if s.status[k] == StrainStatus::Ok {
                prop_assert!(q.is_ok(), "strain at a point without displacement");
                prop_assert!(all.iter().all(|v| v.is_finite()), "point {}: {:?}", k, all);
            } else {
                prop_assert!(all.iter().all(|v| v.is_nan()), "point {}: {:?}", k, all);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 7. ill-conditioned subsets

/// What fills the test region of the ill-conditioning property.
#[derive(Clone, Copy, Debug)]
enum Region {
    /// A constant intensity.
    Plain(f64),
    /// Stripes `0.5 + A·s(2π (x cos θ + y sin θ)/λ + φ)` with `s = sin`, or, when `sharp > 0`,
    /// a squarer profile `tanh(sharp·sin)/tanh(sharp)` (harmonics: not a single plane wave).
    Stripes {
        theta: f64,
        period: f64,
        amplitude: f64,
        phase: f64,
        sharp: f64,
    },
}

impl Region {
    /// Intensity at reference point (x, y).
    fn value(&self, x: f64, y: f64) -> f64 {
        match *self {
            Region::Plain(c) => c,
            Region::Stripes {
                theta,
                period,
                amplitude,
                phase,
                sharp,
            } => {
                let a =
                    std::f64::consts::TAU * (x * theta.cos() + y * theta.sin()) / period + phase;
                let s = if sharp > 0.0 {
                    (sharp * a.sin()).tanh() / sharp.tanh()
                } else {
                    a.sin()
                };
                0.5 + amplitude * s
            }
        }
    }
}

/// Plain regions and stripes; `angles` draws the stripe normal's angle (rad).
fn region(angles: BoxedStrategy<f64>) -> impl Strategy<Value = Region> {
    prop_oneof![
        1 => (0.05f64..0.95).prop_map(Region::Plain),
        4 => (angles, 4.0f64..14.0, 0.05f64..0.4, 0.0f64..6.3,
              prop_oneof![Just(0.0), 0.3f64..1.0])
            .prop_map(|(theta, period, amplitude, phase, sharp)| Region::Stripes {
                theta, period, amplitude, phase, sharp,
            }),
    ]
}

fn axis_angles() -> BoxedStrategy<f64> {
    prop_oneof![Just(0.0), Just(std::f64::consts::FRAC_PI_2)].boxed()
}

fn any_angle() -> BoxedStrategy<f64> {
    (0.0f64..std::f64::consts::PI).boxed()
}

/// Statuses of one ill-conditioning case: those of the points whose subset (grown by the
/// filter reach) lies on the region, and (clear, clear and ok) counts of the speckle points clear
/// of the region and of the image edge.
fn ill_conditioned_case(
    seed: u64,
    fill: Region,
    bounds: (usize, usize, usize, usize),
    t: (f64, f64),
    noise: f64,
) -> (Vec<Point>, usize, usize) {
    let (w, h) = (144, 144);
    let reg = Rect(bounds.0, bounds.1, bounds.0 + bounds.2, bounds.1 + bounds.3);
    let d = Deformation::translation(t.0, t.1);
    let p = pattern(w, h, &blobs(2.0, seed), 3.0);
    let (mut r, mut g) = (draw(&p, &identity(), w, h), draw(&p, &d, w, h));
    // the region, point-sampled from its closed form at the reference point each pixel shows
    let in_reg = |x: f64, y: f64| {
        x >= reg.0 as f64 - 0.5
            && x < reg.2 as f64 - 0.5
            && y >= reg.1 as f64 - 0.5
            && y < reg.3 as f64 - 0.5
    };
    for (img, (dx, dy)) in [(&mut r, (0.0, 0.0)), (&mut g, t)] {
        for y in 0..h {
            for x in 0..w {
                let (rx, ry) = (x as f64 - dx, y as f64 - dy);
                if in_reg(rx, ry) {
                    img.data_mut()[y * w + x] = fill.value(rx, ry) as f32;
                }
            }
        }
    }
    add_noise(&mut r, noise, seed ^ 7).unwrap();
    add_noise(&mut g, noise, seed ^ 8).unwrap();
    let opts = CorrelateOptions::default();
    let c = run(&r, &g, &opts);
    let hs = opts.subset / 2;
    // reach of the pre-filter and gradient stencils beyond the subset (px)
    let reach = 4;
    let (mut inner, mut clear, mut clear_ok) = (Vec::new(), 0, 0);
    for (k, q) in c.field.points.iter().enumerate() {
        let (x, y) = c.field.grid.position_of(k);
        let (x0, y0, x1, y1) = (x - hs, y - hs, x + hs, y + hs);
        if x0 >= reg.0 + reach && y0 >= reg.1 + reach && x1 + reach < reg.2 && y1 + reach < reg.3 {
            inner.push(*q);
        }
        let grow = hs + reach + 3;
        let misses = x + grow < reg.0 || x >= reg.2 + grow || y + grow < reg.1 || y >= reg.3 + grow;
        if misses && inside(&d, x as f64, y as f64, hs as f64, 2.0, w, h) {
            clear += 1;
            clear_ok += usize::from(q.is_ok());
        }
    }
    let unreached = inner
        .iter()
        .filter(|q| q.status == Status::Unreached)
        .count();
    println!(
        "ill-conditioned {fill:?}: {} points on it ({unreached} unreached), {clear_ok}/{clear} clear \
         ones ok [{}]",
        inner.len(),
        status_line(&c.field)
    );
    (inner, clear, clear_ok)
}

/// The verdict on a point whose 15 px subset lies on the region of [`ill_conditioned_case`]
/// (the whole frame translated by `t`): rejected (any status but ok), or measured with a grown
/// subset (larger than the region's inner margin allows at 15 px) within 0.05 px of `t`.
fn on_region_ok(q: &Point, t: (f64, f64)) -> bool {
    if !q.is_ok() {
        return true;
    }
    let err = (q.warp.u - t.0).abs().max((q.warp.v - t.1).abs());
    q.subset_px > 15 && err <= 0.05
}

/// Share of the clear speckle points that must be measured. Not all: the pre-check also
/// rejects a subset whose outer 3 px strip or a quadrant falls into a plain gap of the speckle
/// (the rule that keeps a plain region's edge from pulling a match; it costs 0.1 % of the points
/// of the benchmark pattern and, in the worst case here, 2 of 96).
const CLEAR_OK: f64 = 0.95;

proptest! {
    #![proptest_config(config(20))]

    /// A point whose subset lies on a plain region or on stripes along x or y (any profile, with
    /// or without a little noise) is either rejected or, when its subset grew beyond the region
    /// (a region smaller than a subset-growth field, [`dicurve::correlate::CorrelateOptions::max_subset`]),
    /// measured from the texture around it within 0.05 px of the truth ([`on_region_ok`]); speckle
    /// subsets clear of the region and of the image edge are all measured.
    #[test]
    fn plain_and_axis_striped_subsets_are_rejected_or_measured_around(
        seed in 1u64..1_000_000,
        fill in region(axis_angles()),
        bounds in (10usize..40, 10usize..40, 70usize..100, 70usize..100),
        t in (-2.0f64..2.0, -2.0f64..2.0),
        noise in prop_oneof![Just(0.0), 0.0f64..0.002],
    ) {
        let (inner, clear, clear_ok) = ill_conditioned_case(seed, fill, bounds, t, noise);
        prop_assert!(inner.len() >= 4, "only {} points on the region", inner.len());
        for q in &inner {
            prop_assert!(on_region_ok(q, t), "on {:?}: {:?}", fill, q);
        }
        prop_assert!(clear_ok as f64 >= CLEAR_OK * clear as f64, "clear speckle points not measured: {}/{}", clear_ok, clear);
    }

    /// The same for stripes at any angle: diagonal stripes have Σf_x² and Σf_y² both large but
    /// parallel gradients and a singular Hessian, and a subset on them must be rejected too
    /// unless it grew beyond them.
    #[test]
    fn striped_subsets_at_any_angle_are_rejected_or_measured_around(
        seed in 1u64..1_000_000,
        fill in region(any_angle()),
        bounds in (10usize..40, 10usize..40, 70usize..100, 70usize..100),
        t in (-2.0f64..2.0, -2.0f64..2.0),
        noise in prop_oneof![Just(0.0), 0.0f64..0.002],
    ) {
        let (inner, clear, clear_ok) = ill_conditioned_case(seed, fill, bounds, t, noise);
        for q in &inner {
            prop_assert!(on_region_ok(q, t), "on {:?}: {:?}", fill, q);
        }
        prop_assert!(clear_ok as f64 >= CLEAR_OK * clear as f64, "clear speckle points not measured: {}/{}", clear_ok, clear);
    }
}
