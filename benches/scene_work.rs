//! Work only where it pays (issue 39): a 2048 x 1536 frame holding four speckled patches
//! (500 x 400 px, dense blobs of σ 2 px) inside a dark, texture-less surround (0.03 of full
//! scale), both frames with 0.5 % noise, the deformed frame translated by (0.4, −0.3) px with
//! the patches (edges rendered exactly: [`frames::patches_in_surround`]). Correlated with the
//! default settings: the full frame against the same frames cropped to the patches' bounding
//! box, and to each patch on its own (crops 24 px or a little more larger than what they hold,
//! their origins on the full frame's grid lattice so that the same points are measured).
//! Prints the run times (median of 5; `SCENE_RUNS` changes the count) and how the crops'
//! points compare with the full frame's: points whose subset lies inside a patch within 1e-6,
//! 1e-4 and 1e-3 px, edge points, and the edge points' largest error against the truth.
//! `SCENE_ONLY=full|box` runs one correlation of that frame only, and `SCENE_CACHE=<dir>`
//! keeps the rendered frames there, for instruction counts under valgrind.
//!
//! `cargo bench --bench scene_work`

#[path = "../tests/common/frames.rs"]
mod frames;
#[path = "common/timing.rs"]
mod timing;

use dicurve::correlate::{correlate, CorrelateOptions, Correlation};
use dicurve::image::Image;
use dicurve::synth::{add_noise, Deformation};
use frames::{blobs, crop, identity, patches_in_surround, pattern};
use std::time::Instant;
use timing::median;

const W: usize = 2048;
const H: usize = 1536;
const SHIFT: [f64; 2] = [0.4, -0.3];
const DARK: f32 = 0.03;
/// Patches: x0, y0, width, height (px, reference frame).
const PATCHES: [[usize; 4]; 4] = [
    [250, 200, 500, 400],
    [1300, 200, 500, 400],
    [250, 940, 500, 400],
    [1300, 940, 500, 400],
];
/// Margin (px) of a crop around its patch.
const MARGIN: usize = 24;

fn timed(r: &Image, d: &Image, opts: &CorrelateOptions) -> (f64, Correlation) {
    let mut t = Vec::new();
    let mut last = None;
    let runs = std::env::var("SCENE_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    for _ in 0..runs {
        let s = Instant::now();
        let c = correlate(r, d, opts, None, None).expect("correlate");
        t.push(s.elapsed().as_secs_f64());
        last = Some(c);
    }
    t.sort_by(f64::total_cmp);
    (median(&t), last.expect("ran"))
}

/// Distance (px) of (x, y) inside the nearest patch's edge (negative outside every patch).
fn depth(x: usize, y: usize) -> i64 {
    PATCHES
        .iter()
        .map(|p| {
            let (x, y) = (x as i64, y as i64);
            let (a, b, c, d) = (
                p[0] as i64,
                (p[0] + p[2]) as i64 - 1,
                p[1] as i64,
                (p[1] + p[3]) as i64 - 1,
            );
            (x - a).min(b - x).min(y - c).min(d - y)
        })
        .max()
        .unwrap_or(-1)
}

/// What the points of a cropped correlation show against the full frame's.
#[derive(Default)]
struct Agreement {
    ok_crop: usize,
    compared: usize,
    /// Crop points ok that are not ok on the full frame: centre inside a patch / outside.
    lost_inside: usize,
    lost_outside: usize,
    /// Largest |Δu|, |Δv| (px) of points whose subset lies inside a patch, and of the others.
    worst_inner: f64,
    worst_edge: f64,
    /// Points whose subset lies inside a patch, and how many of them agree within 1e-6,
    /// 1e-4 and 1e-3 px (the IC-GN stopping tolerance).
    inner: usize,
    within: [usize; 3],
    /// Largest error against the truth of the full frame's and the crop's edge points.
    err_full: f64,
    err_crop: f64,
}

fn agree(full: &Correlation, c: &Correlation, x0: usize, y0: usize, half: i64, a: &mut Agreement) {
    let g = full.field.grid;
    for (k, pt) in c.field.points.iter().enumerate() {
        if !pt.is_ok() {
            continue;
        }
        a.ok_crop += 1;
        let (x, y) = c.field.grid.position_of(k);
        let (gx, gy) = (x + x0, y + y0);
        let j = ((gy - g.y0) / g.step) * g.nx + (gx - g.x0) / g.step;
        assert!(
            (gx - g.x0).is_multiple_of(g.step) && (gy - g.y0).is_multiple_of(g.step),
            "crop off the lattice"
        );
        let f = &full.field.points[j];
        if !f.is_ok() {
            if depth(gx, gy) >= 0 {
                a.lost_inside += 1;
            } else {
                a.lost_outside += 1;
            }
            continue;
        }
        a.compared += 1;
        let e = (f.warp.u - pt.warp.u)
            .abs()
            .max((f.warp.v - pt.warp.v).abs());
        let err = |p: &dicurve::field::Point| {
            (p.warp.u - SHIFT[0]).abs().max((p.warp.v - SHIFT[1]).abs())
        };
        if depth(gx, gy) >= half {
            a.worst_inner = a.worst_inner.max(e);
            a.inner += 1;
            for (n, t) in a.within.iter_mut().zip([1e-6, 1e-4, 1e-3]) {
                *n += usize::from(e <= t);
            }
        } else {
            a.worst_edge = a.worst_edge.max(e);
            a.err_full = a.err_full.max(err(f));
            a.err_crop = a.err_crop.max(err(pt));
        }
    }
}

/// The patches' bounding box: x0, y0, x1, y1 (px, exclusive ends).
fn bounding_box() -> (usize, usize, usize, usize) {
    PATCHES.iter().fold((W, H, 0, 0), |(a, b, c, d), q| {
        (
            a.min(q[0]),
            b.min(q[1]),
            c.max(q[0] + q[2]),
            d.max(q[1] + q[3]),
        )
    })
}

fn render_frames() -> (Image, Image) {
    let p = pattern(W, H, &blobs(2.0, 11), 2.0);
    let s0 = dicurve::synth::render(&p, &identity(), W, H, 2).expect("render");
    let s1 = dicurve::synth::render(&p, &Deformation::translation(SHIFT[0], SHIFT[1]), W, H, 2)
        .expect("render");
    let on0: Vec<([usize; 4], &Image)> = PATCHES.iter().map(|p| (*p, &s0)).collect();
    let on1: Vec<([usize; 4], &Image)> = PATCHES.iter().map(|p| (*p, &s1)).collect();
    let mut r = patches_in_surround(&on0, [0.0, 0.0], DARK);
    let mut d = patches_in_surround(&on1, SHIFT, DARK);
    add_noise(&mut r, 0.005, 1).expect("noise");
    add_noise(&mut d, 0.005, 2).expect("noise");
    (r, d)
}

/// The frames, read from `SCENE_CACHE` (a folder) when they were stored there before (for
/// instruction counts under valgrind, where rendering would dominate).
fn frames() -> (Image, Image) {
    let Some(dir) = std::env::var_os("SCENE_CACHE").map(std::path::PathBuf::from) else {
        return render_frames();
    };
    let path = |n: &str| dir.join(n);
    let read = |n: &str| {
        std::fs::read(path(n)).ok().map(|b| {
            let data = b
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            Image::new(W, H, data).expect("cached frame")
        })
    };
    if let (Some(r), Some(d)) = (read("r.f32"), read("d.f32")) {
        return (r, d);
    }
    let (r, d) = render_frames();
    for (n, img) in [("r.f32", &r), ("d.f32", &d)] {
        let bytes: Vec<u8> = img.data().iter().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(path(n), bytes).expect("cache");
    }
    (r, d)
}

fn main() {
    let opts = CorrelateOptions::default();
    let (r, d) = frames();
    let half = (opts.subset / 2) as i64;
    let only = std::env::var("SCENE_ONLY").ok();
    if only.as_deref() == Some("box") {
        let (x0, y0, x1, y1) = bounding_box();
        let (x0, y0) = (
            (x0 - MARGIN) / opts.step * opts.step,
            (y0 - MARGIN) / opts.step * opts.step,
        );
        let (w, h) = (x1 + MARGIN - x0, y1 + MARGIN - y0);
        let (t, c) = timed(&crop(&r, x0, y0, w, h), &crop(&d, x0, y0, w, h), &opts);
        println!("{t:.3} s, {:?}", c.timings);
        return;
    }
    let (t_full, full) = timed(&r, &d, &opts);
    let ok_full = full.field.points.iter().filter(|p| p.is_ok()).count();
    if only.as_deref() == Some("full") {
        println!("{t_full:.3} s, {:?}", full.timings);
        return;
    }
    // crop origins on the full frame's grid lattice, so both grids hold the same points
    let step = opts.step;
    let on_lattice = |v: usize| v / step * step;
    let crop_of = |x0: usize, y0: usize, x1: usize, y1: usize| {
        let (x0, y0) = (on_lattice(x0 - MARGIN), on_lattice(y0 - MARGIN));
        let (w, h) = (x1 + MARGIN - x0, y1 + MARGIN - y0);
        (x0, y0, crop(&r, x0, y0, w, h), crop(&d, x0, y0, w, h))
    };
    println!("| frame | px | correlation (median of 5) | global estimate | ok points |");
    println!("|---|---|---|---|---|");
    let row = |name: &str, px: usize, t: f64, c: &Correlation, ok: usize| {
        println!(
            "| {name} | {:.2} M | {t:.3} s | {:.3} s | {ok} |",
            px as f64 / 1e6,
            c.timings.global_s
        );
    };
    row(
        "2048 x 1536, four patches in a dark surround",
        W * H,
        t_full,
        &full,
        ok_full,
    );
    let mut lines = Vec::new();
    // the bounding box of the patches
    let (bx, by, x1, y1) = bounding_box();
    let (x0, y0, cr, cd) = crop_of(bx, by, x1, y1);
    let (t_box, cbox) = timed(&cr, &cd, &opts);
    let mut a = Agreement::default();
    agree(&full, &cbox, x0, y0, half, &mut a);
    row(
        "cropped to the patches' bounding box",
        cr.width() * cr.height(),
        t_box,
        &cbox,
        a.ok_crop,
    );
    lines.push(("bounding box", t_box, a));
    // each patch on its own
    let (mut t_each, mut px, mut a) = (0.0, 0, Agreement::default());
    for q in PATCHES {
        let (x0, y0, cr, cd) = crop_of(q[0], q[1], q[0] + q[2], q[1] + q[3]);
        let (t, c) = timed(&cr, &cd, &opts);
        t_each += t;
        px += cr.width() * cr.height();
        agree(&full, &c, x0, y0, half, &mut a);
    }
    let ok_each = a.ok_crop;
    println!(
        "| the four patches cropped one by one (sum) | {:.2} M | {t_each:.3} s | | {ok_each} |",
        px as f64 / 1e6
    );
    lines.push(("patches one by one", t_each, a));
    println!();
    println!("| full frame against | time ratio | points compared | ok in crop only (centre on a patch / off) | subset inside a patch: within 1e-6 / 1e-4 / 1e-3 px, max Δ | edge points: max Δ | edge error vs truth full / crop |");
    println!("|---|---|---|---|---|---|---|");
    for (name, t, a) in lines {
        let share = |n: usize| 100.0 * n as f64 / a.inner.max(1) as f64;
        println!(
            "| {name} | {:.2}x | {} | {} / {} | {:.1} / {:.1} / {:.2} % of {}, {:.1e} px | {:.1e} px | {:.3} / {:.3} px |",
            t_full / t, a.compared, a.lost_inside, a.lost_outside, share(a.within[0]), share(a.within[1]),
            share(a.within[2]), a.inner, a.worst_inner, a.worst_edge, a.err_full, a.err_crop
        );
    }
}
