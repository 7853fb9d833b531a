//! The cases of `--subset auto` shared by `tests/auto_subset.rs` (assertions) and
//! `benches/auto_subset.rs` (the table in BENCHMARKS.md): a 400 x 300 pair of analytic speckle
//! (4 x 4 supersampled, 14-bit, independent Gaussian noise in both frames) translated by
//! (0.3, −0.2) px, correlated with an automatic subset for a target σ `t` and with fixed
//! subsets (no growth, `max_sigma = t`, the same precision rule).
//!
//! Judged on the interior points (centre at least [`EDGE`] px from every edge, so a 41 px
//! subset fits): the share of their u and v components within 2.576 t of the exact
//! displacement (the 99 % band of a normal error of σ t; a point that is not ok counts as two
//! components outside), the RMS error over the ok ones in units of t, and the median subset.

#![allow(dead_code)]

use super::coverage::{render_pair, Pattern};
use dicurve::correlate::{correlate, CorrelateOptions};
use dicurve::image::Image;
use dicurve::synth::Deformation;

/// Frame size (px).
pub const SIZE: (usize, usize) = (400, 300);

/// Interior points keep their centre this far (px) from every edge.
pub const EDGE: usize = 22;

/// The 99 % band of a normal error, in σ.
pub const BAND: f64 = 2.576;

/// The rendered pair of a case ([`render_pair`]) and its deformation.
pub fn pair(pattern: &Pattern, noise: f64, seed: u64) -> (Image, Image, Deformation) {
    let d = Deformation::translation(0.3, -0.2);
    let (r, def) = render_pair(pattern, d.clone(), noise, seed, SIZE);
    (r, def, d)
}

/// What a correlation of a pair measured for a target σ.
#[derive(Clone, Copy, Debug)]
pub struct Judged {
    /// Interior points.
    pub interior: usize,
    /// Of them ok.
    pub ok: usize,
    /// Share of the interior components within [`BAND`] t.
    pub within: f64,
    /// RMS error of the ok interior components over t.
    pub rms_over_t: f64,
    /// Median subset side (px) of the ok interior points.
    pub median_subset: f64,
    /// Largest reported σ (u or v) over t.
    pub worst_sigma_over_t: f64,
}

/// Correlates `(r, d)` with `opts` and judges it against `truth` for the target `t`.
pub fn judge(r: &Image, d: &Image, truth: &Deformation, opts: &CorrelateOptions, t: f64) -> Judged {
    let c = correlate(r, d, opts, None, None).expect("correlate");
    let (w, h) = SIZE;
    let g = c.field.grid;
    let (mut interior, mut ok, mut inside, mut se) = (0usize, 0usize, 0usize, 0.0);
    let (mut sides, mut worst) = (Vec::new(), 0.0f64);
    for (k, p) in c.field.points.iter().enumerate() {
        let (x, y) = g.position_of(k);
        if x < EDGE || y < EDGE || x + EDGE >= w || y + EDGE >= h {
            continue;
        }
        interior += 1;
        if !p.is_ok() {
            continue;
        }
        ok += 1;
        let [u, v] = truth.displacement(x as f64, y as f64);
        for e in [p.warp.u - u, p.warp.v - v] {
            inside += usize::from(e.abs() <= BAND * t);
            se += e * e;
        }
        sides.push(f64::from(p.subset_px));
        worst = worst.max(p.sigma_u.max(p.sigma_v) / t);
    }
    sides.sort_by(f64::total_cmp);
    Judged {
        interior,
        ok,
        within: inside as f64 / (2 * interior).max(1) as f64,
        rms_over_t: (se / (2 * ok).max(1) as f64).sqrt() / t,
        median_subset: sides.get(sides.len() / 2).copied().unwrap_or(f64::NAN),
        worst_sigma_over_t: worst,
    }
}

/// Fixed subsets compared with the automatic one: 9 to 41 px.
pub const FIXED: [usize; 17] = [
    9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31, 33, 35, 37, 39, 41,
];

/// Fixed-subset options for a target: no growth, `max_sigma = t`.
pub fn fixed(subset: usize, t: f64) -> CorrelateOptions {
    CorrelateOptions {
        subset,
        max_subset: Some(subset),
        max_sigma: t,
        ..Default::default()
    }
}

/// The smallest fixed subset whose share within the band reaches `within` (the automatic
/// one's), and that share; `None` when none up to 41 px does.
pub fn smallest_fixed(
    r: &Image,
    d: &Image,
    truth: &Deformation,
    t: f64,
    within: f64,
) -> Option<(usize, Judged)> {
    FIXED.iter().find_map(|&s| {
        let j = judge(r, d, truth, &fixed(s, t), t);
        (j.within >= within).then_some((s, j))
    })
}
