//! The checks before any solving, and the texture and noise levels they judge by.
//!
//! [`precheck`] decides from the reference alone whether a point can be measured: its centre
//! in the mask, few enough saturated pixels, enough usable pixels, and enough texture in both
//! directions (`min(Σ f_x², Σ f_y²)/N` against the threshold, the gradient matrix's eigenvalue
//! ratio against [`MIN_ISOTROPY`]). The threshold comes from the frames' noise
//! ([`texture_threshold`]) unless the options fix it.
//!
//! Gradients are those of the standardised reference (unit standard deviation), so the
//! threshold the driver passes in [`Ctx::min_texture`] is in those units.

use super::worker::Ctx;
use super::Mask;
use crate::field::Status;
use crate::simd::{reduce, Lanes, WithLanes, BLOCK};

/// The sums of a subset without excluded pixels, in `f32` lanes (one vector of columns over all
/// rows at a time, as the IC-GN load): `Σ f_x²`, `Σ f_y²`, `Σ f_x f_y` (added in the fixed
/// order of [`reduce`]) and the quadrants' `Σ (f_x² + f_y²)`, per column, then added in `f64`.
struct Energy<'a> {
    fx: &'a [f32],
    fy: &'a [f32],
    width: usize,
    x0: usize,
    y0: usize,
    half: usize,
}

impl WithLanes for Energy<'_> {
    type Output = ([f64; 3], [f64; 4]);
    #[inline(always)]
    fn run<L: Lanes>(self, l: L) -> ([f64; 3], [f64; 4]) {
        let (h, w) = (self.half, self.width);
        let side = 2 * h + 1;
        assert!(side <= 64 && (self.y0 + side - 1) * w + self.x0 + side <= self.fx.len());
        assert!(self.fy.len() == self.fx.len());
        let mut tot = [l.zero_block(); 3];
        // per column: the energy of the rows above and below the centre
        let (mut top, mut bottom) = ([0.0f32; 64 + BLOCK], [0.0f32; 64 + BLOCK]);
        let per_block = BLOCK / L::W;
        for b in 0..side.div_ceil(BLOCK) {
            for v in 0..per_block {
                let k0 = b * BLOCK + v * L::W;
                if k0 >= side {
                    break;
                }
                let n = (side - k0).min(L::W);
                let mut acc = [l.splat(0.0); 5];
                for j in 0..side {
                    let o = (self.y0 + j) * w + self.x0 + k0;
                    // SAFETY: lanes below n read o .. o + n, inside the frame (asserted).
                    let (a, c) = unsafe {
                        if n == L::W {
                            (
                                l.load(self.fx.as_ptr().add(o)),
                                l.load(self.fy.as_ptr().add(o)),
                            )
                        } else {
                            (
                                l.load_first(self.fx.as_ptr().add(o), n),
                                l.load_first(self.fy.as_ptr().add(o), n),
                            )
                        }
                    };
                    acc[0] = l.fma(a, a, acc[0]);
                    acc[1] = l.fma(c, c, acc[1]);
                    acc[2] = l.fma(a, c, acc[2]);
                    let e = l.fma(a, a, l.mul(c, c));
                    if j < h {
                        acc[3] = l.add(acc[3], e);
                    } else if j > h {
                        acc[4] = l.add(acc[4], e);
                    }
                }
                for (t, a) in tot.iter_mut().zip(acc) {
                    t.as_mut()[v] = l.add(t.as_ref()[v], a);
                }
                // SAFETY: k0 + W <= 64 + 16 entries.
                unsafe {
                    l.store(top.as_mut_ptr().add(k0), acc[3]);
                    l.store(bottom.as_mut_ptr().add(k0), acc[4]);
                }
            }
        }
        let sums = [reduce(l, &tot[0]), reduce(l, &tot[1]), reduce(l, &tot[2])];
        let part = |c: &[f32]| c.iter().map(|&v| f64::from(v)).sum::<f64>();
        let quad = [
            part(&top[..h]),
            part(&top[h + 1..side]),
            part(&bottom[..h]),
            part(&bottom[h + 1..side]),
        ];
        (sums, quad)
    }
}

/// Pre-check of point k before solving: the centre inside the mask; saturated reference pixels
/// at most `1 − min_valid_share` of the subset (else `saturated`); at least
/// [`MIN_USABLE_SHARE`] of the subset usable once saturated, masked and plain-region pixels
/// ([`super::plain`]) are left out (else the status of the largest cause); texture of the usable
/// pixels (`min(Σ f_x², Σ f_y²)/N` with `N` the whole square's pixel count
/// above the threshold and the gradient matrix's eigenvalue ratio above [`MIN_ISOTROPY`]: plain
/// or one-directional subsets fail). On success it tells whether the subset's texture is uneven
/// across its quadrants (one holds less than [`QUADRANT_RATIO`] of another's gradient energy),
/// which earns a quadrant check after solving.
pub(super) fn precheck(
    ctx: &Ctx,
    mask: Option<&Mask>,
    k: usize,
) -> std::result::Result<bool, Status> {
    let (cx, cy) = ctx.grid.position_of(k);
    if let Some(m) = mask {
        if !m.inside[cy * m.width + cx] {
            return Err(Status::OutsideMask);
        }
    }
    let h = ctx.opts.subset / 2;
    let w = ctx.refs.width;
    let side = 2 * h + 1;
    let total = (side * side) as f64;
    // a subset that meets no excluded pixel: its sums in vector lanes
    let clear = ctx.occupancy.as_ref().is_none_or(|o| {
        let (x0, y0) = ((cx - h) as i64, (cy - h) as i64);
        !o.any(x0, y0, x0 + side as i64 - 1, y0 + side as i64 - 1)
    });
    let (mut ex, mut ey, mut exy) = (0.0f64, 0.0f64, 0.0f64);
    let mut quad = [0.0f64; 4];
    // excluded pixels by cause: saturated, mask, plain
    let mut causes = [0usize; 4];
    if clear {
        ([ex, ey, exy], quad) = ctx.opts.isa().run(Energy {
            fx: ctx.refs.fx,
            fy: ctx.refs.fy,
            width: w,
            x0: cx - h,
            y0: cy - h,
            half: h,
        });
        return judge(ctx, total, [ex, ey, exy], quad, causes);
    }
    // weight of one row's pixels (written before it is read: no clearing per row)
    let mut wt = [1.0f64; 61];
    for y in cy - h..=cy + h {
        let o = y * w + cx - h;
        if let Some(ex) = ctx.excluded {
            for (d, &e) in wt.iter_mut().zip(&ex[o..o + side]) {
                *d = f64::from(u8::from(e == 0));
                if e != 0 {
                    causes[usize::from(e - 1)] += 1;
                }
            }
        }
        let (fx, fy) = (&ctx.refs.fx[o..o + side], &ctx.refs.fy[o..o + side]);
        let (mut rx, mut ry, mut rxy) = (0.0f64, 0.0f64, 0.0f64);
        let (mut left, mut right) = (0.0f64, 0.0f64);
        for (i, ((&a, &b), &q)) in fx.iter().zip(fy).zip(&wt[..side]).enumerate() {
            let (a, b) = (f64::from(a) * q, f64::from(b) * q);
            rx += a * a;
            ry += b * b;
            rxy += a * b;
            let e = a * a + b * b;
            if i < h {
                left += e;
            } else if i > h {
                right += e;
            }
        }
        ex += rx;
        ey += ry;
        exy += rxy;
        if y != cy {
            let qy = 2 * usize::from(y > cy);
            quad[qy] += left;
            quad[qy + 1] += right;
        }
    }
    judge(ctx, total, [ex, ey, exy], quad, causes)
}

/// The verdict from a subset's sums: `Σ f_x²`, `Σ f_y²`, `Σ f_x f_y`, the gradient energy of its
/// four quadrants (top left, top right, bottom left, bottom right; the centre row and column
/// left out) and its excluded pixels by cause.
fn judge(
    ctx: &Ctx,
    total: f64,
    [ex, ey, exy]: [f64; 3],
    quad: [f64; 4],
    causes: [usize; 4],
) -> std::result::Result<bool, Status> {
    let [sat, masked, plain, near] = causes;
    if sat as f64 > (1.0 - ctx.opts.min_valid_share) * total {
        return Err(Status::Saturated);
    }
    let n = total - (sat + masked + plain + near) as f64;
    if n < MIN_USABLE_SHARE * total {
        return Err(if sat + near >= masked.max(plain) {
            Status::Saturated
        } else if masked >= plain {
            Status::OutsideMask
        } else {
            Status::NoTexture
        });
    }
    // eigenvalues mean ± r of the gradient matrix [ex, exy; exy, ey]: a one-directional
    // texture at any angle (stripes) has a near-zero smaller eigenvalue
    let (mean, r) = (
        0.5 * (ex + ey),
        (0.25 * (ex - ey).powi(2) + exy * exy).sqrt(),
    );
    if ex.min(ey) / total < ctx.min_texture || !(mean - r >= MIN_ISOTROPY * (mean + r)) {
        return Err(Status::NoTexture);
    }
    let (lo, hi) = quad
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, u), &e| (l.min(e), u.max(e)));
    Ok(lo < QUADRANT_RATIO * hi)
}

/// Share of a subset's pixels that must remain usable, whatever excluded the others (the
/// texture of the rest decides; a sparse pattern's subset may hold mostly plain gaps).
const MIN_USABLE_SHARE: f64 = 0.125;

/// Smallest accepted ratio of the gradient matrix's eigenvalues in the pre-check. Speckle
/// subsets of 15 px measure 0.03 and more (blob σ 0.8–3 px); sampled sine stripes at any angle
/// stay below 1e-4, stripes with mild harmonics below 2e-3.
const MIN_ISOTROPY: f64 = 0.01;

/// Least noise the precision rule assumes in each frame, as a share of the frame's standard
/// deviation (0.3 % of full scale for speckle of standard deviation 0.25): a point is
/// `no-texture` when its predicted σ at `max(estimated noise, this)` exceeds `max_sigma`.
pub const ACCEPTANCE_NOISE: f64 = 1.2e-2;

/// Smallest noise-derived texture threshold ((full scale / px)²: an rms gradient of 0.01 % of
/// full scale per px, 1.6 codes per px at 14 bits).
pub const MIN_TEXTURE_FLOOR: f64 = 1e-8;

/// The texture threshold the frames' noise implies: a subset of `N = subset²` pixels whose
/// mean squared gradient is `t` in x has a displacement noise of about `√((σ_r² + σ_d²) / (N t))`
/// (the bound of [`uncertainty`](super::uncertainty) without pre-filter), so `t = (σ_r² + σ_d²) / (N σ_max²)` with
/// `σ_max` the largest predicted σ allowed ([`CorrelateOptions::max_sigma`](super::CorrelateOptions::max_sigma)), and at least
/// [`MIN_TEXTURE_FLOOR`]. With 1 % noise in both frames, 15 px subsets and 0.1 px this is
/// 8.9e-5, close to the fixed 1e-4 of earlier versions.
pub fn texture_threshold(sigma_ref: f64, sigma_def: f64, subset: usize, max_sigma: f64) -> f64 {
    let n = (subset * subset) as f64;
    ((sigma_ref * sigma_ref + sigma_def * sigma_def) / (n * max_sigma * max_sigma))
        .max(MIN_TEXTURE_FLOOR)
}

/// Quadrant energy ratio below which a solved subset's quadrants are checked one by one
/// ([`super::consistency::quadrants_agree`]).
const QUADRANT_RATIO: f64 = 0.25;
