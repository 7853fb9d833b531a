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

use super::context::Ctx;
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
        assert!(side <= 96 && (self.y0 + side - 1) * w + self.x0 + side <= self.fx.len());
        assert!(self.fy.len() == self.fx.len());
        let mut tot = [l.zero_block(); 3];
        // per column: the energy of the rows above and below the centre
        let (mut top, mut bottom) = ([0.0f32; 96 + BLOCK], [0.0f32; 96 + BLOCK]);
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
                // SAFETY: k0 + W <= 96 + 16 entries.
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

/// A pre-check's verdict on a point that may be solved: the half side its subset starts from
/// and whether its texture is uneven across its quadrants (one holds less than
/// [`QUADRANT_RATIO`] of another's gradient energy), which earns a quadrant check after solving.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Passed {
    /// Half side (px) of the subset the point starts from: the options' subset, grown.
    pub half: usize,
    /// Whether the solved point's quadrants are checked one by one.
    pub uneven: bool,
}

/// Pre-check of point k before solving: the centre inside the mask; saturated reference pixels
/// at most `1 − min_valid_share` of the subset (else `saturated`); at least
/// [`MIN_USABLE_SHARE`] of the subset usable once saturated, masked and plain-region pixels
/// ([`super::plain`]) are left out (else the status of the largest cause); texture of the usable
/// pixels: `min(Σ f_x², Σ f_y²)` at least the threshold times the options' subset's pixel
/// count `N₀` (the information a subset of the chosen size must hold whatever its size) and the
/// gradient matrix's eigenvalue ratio above [`MIN_ISOTROPY`] (else `no-texture`, a grown
/// subset would match along stripes). A subset that fails only the energy test grows by [`SUBSET_GROWTH`](super::options::SUBSET_GROWTH) px at a time (2 px with an
/// automatic subset) up to
/// [`CorrelateOptions::largest_subset`](super::CorrelateOptions::largest_subset) (and
/// [`super::BORDER`] px inside the frame), judged anew at each size; the gaps of a sparse
/// pattern are measured from the dots around them. So does a subset left with too few usable
/// pixels by plain regions. A subset that is saturated, outside the mask, or centred in a plain
/// region that holds a square of the largest subset ([`largest_half`]) does not grow: a point on
/// a static plain patch is never measured from the texture around it.
pub(super) fn precheck(
    ctx: &Ctx,
    mask: Option<&Mask>,
    k: usize,
) -> std::result::Result<Passed, Status> {
    let (cx, cy) = ctx.centre(k);
    if let Some(m) = mask {
        if !m.inside[cy * m.width + cx] {
            return Err(Status::OutsideMask);
        }
    }
    let in_field = in_plain_field(ctx, cx, cy);
    if in_field && plain_at_every_size(ctx, cx, cy) {
        return Err(Status::Plain);
    }
    let h_max = largest_half(ctx, cx, cy);
    let n0 = (ctx.opts.subset * ctx.opts.subset) as f64;
    let mut h = ctx.opts.subset / 2;
    let step = ctx.opts.growth_step() / 2;
    loop {
        let (sums, quad, causes) = subset_sums(ctx, cx, cy, h);
        let side = 2 * h + 1;
        match judge(ctx, (side * side) as f64, n0, sums, quad, causes) {
            // the texture energy of the usable pixels only grows with the subset: when even
            // the largest holds too little, no size can pass and the sizes between are not
            // tried (a texture-less surround costs two sums, not the whole ladder)
            Err(Verdict::Thin)
                if h == ctx.opts.subset / 2 && h + step <= h_max && {
                    let (largest, _, _) = subset_sums(ctx, cx, cy, h_max);
                    largest[0].min(largest[1]) < ctx.min_texture * n0
                } =>
            {
                return Err(Status::NoTexture)
            }
            Err(Verdict::Thin) if h + step <= h_max => h += step,
            // a point centred in a plain region that holds the largest subset
            Err(Verdict::Thin) if in_field => return Err(Status::Plain),
            Err(Verdict::Thin) => return Err(Status::NoTexture),
            Err(Verdict::Fails(s)) => return Err(s),
            Ok(uneven) => return Ok(Passed { half: h, uneven }),
        }
    }
}

/// Whether the options' subset at (cx, cy), centred in a plain field (which it cannot grow
/// out of), fails for its plain pixels, judged from the summed-area tables alone: the same
/// verdict as [`judge`] on its sums (too few usable pixels with plain regions the largest
/// cause), without reading its pixels. A subset that keeps enough usable pixels (the field's
/// edge), or one where another cause could decide, is judged in full.
fn plain_at_every_size(ctx: &Ctx, cx: usize, cy: usize) -> bool {
    let (Some(all), Some(plain)) = (ctx.occupancy.as_ref(), ctx.occupancy_plain.as_ref()) else {
        return false;
    };
    let h = (ctx.opts.subset / 2) as i64;
    let (x, y) = (cx as i64, cy as i64);
    let total = ctx.opts.subset * ctx.opts.subset;
    let excluded = all.count(x - h, y - h, x + h, y + h);
    let plain = plain.count(x - h, y - h, x + h, y + h);
    let other = excluded - plain;
    let usable = total - excluded;
    (usable as f64) < MIN_USABLE_SHARE * total as f64
        && plain > other
        && other as f64 <= (1.0 - ctx.opts.min_valid_share) * total as f64
}

/// Whether (cx, cy) lies in a plain region that holds a square of the largest subset
/// ([`super::plain::PLAIN_FIELD`]).
fn in_plain_field(ctx: &Ctx, cx: usize, cy: usize) -> bool {
    ctx.excluded
        .is_some_and(|e| e[cy * ctx.refs.width + cx] == super::exclusion::EX_FIELD)
}

/// Whether the subset of half side `h` at (cx, cy) may be solved as grown: its pre-check does
/// not fail for a reason growth cannot cure (saturation, the mask, too few usable pixels
/// outside plain regions, one-directional texture); too little texture is fine, the solve
/// judges the precision.
pub(super) fn may_grow_to(ctx: &Ctx, cx: usize, cy: usize, h: usize) -> bool {
    let (sums, quad, causes) = subset_sums(ctx, cx, cy, h);
    let side = 2 * h + 1;
    let n0 = (ctx.opts.subset * ctx.opts.subset) as f64;
    !matches!(
        judge(ctx, (side * side) as f64, n0, sums, quad, causes),
        Err(Verdict::Fails(_))
    )
}

/// The largest half side the subset at (cx, cy) can grow to: the options' largest subset, and
/// [`super::BORDER`] px inside the frame; the options' own when (cx, cy) lies in a plain region
/// that holds a square of the largest subset ([`super::plain::PLAIN_FIELD`]: a point inside a
/// static patch is not measured from the texture around it).
pub(super) fn largest_half(ctx: &Ctx, cx: usize, cy: usize) -> usize {
    if in_plain_field(ctx, cx, cy) {
        return ctx.opts.subset / 2;
    }
    let room = cx
        .min(cy)
        .min(ctx.refs.width - 1 - cx)
        .min(ctx.refs.height - 1 - cy)
        .saturating_sub(super::BORDER);
    (ctx.opts.largest_subset() / 2)
        .min(room)
        .max(ctx.opts.subset / 2)
}

/// The sums of the subset of half side `h` at (cx, cy) over its usable pixels: `Σ f_x²`,
/// `Σ f_y²`, `Σ f_x f_y`, the gradient energy of its four quadrants, and its excluded pixels
/// by cause (saturated, masked, plain gap, next to saturated, plain patch, large plain patch).
fn subset_sums(ctx: &Ctx, cx: usize, cy: usize, h: usize) -> ([f64; 3], [f64; 4], [usize; 6]) {
    let w = ctx.refs.width;
    let side = 2 * h + 1;
    // a subset that meets no excluded pixel: its sums in vector lanes
    let clear = ctx.occupancy.as_ref().is_none_or(|o| {
        let (x0, y0) = ((cx - h) as i64, (cy - h) as i64);
        !o.any(x0, y0, x0 + side as i64 - 1, y0 + side as i64 - 1)
    });
    let (mut ex, mut ey, mut exy) = (0.0f64, 0.0f64, 0.0f64);
    let mut quad = [0.0f64; 4];
    let mut causes = [0usize; 6];
    if clear {
        let (sums, quad) = ctx.opts.isa().run(Energy {
            fx: ctx.refs.fx,
            fy: ctx.refs.fy,
            width: w,
            x0: cx - h,
            y0: cy - h,
            half: h,
        });
        return (sums, quad, causes);
    }
    // weight of one row's pixels (written before it is read: no clearing per row)
    let mut wt = [1.0f64; super::options::MAX_SUBSET];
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
    ([ex, ey, exy], quad, causes)
}

/// Why a pre-check fails: too little texture (the subset may grow), or a status that stands.
enum Verdict {
    Thin,
    Fails(Status),
}

/// The verdict from a subset's sums of `total` pixels: `Σ f_x²`, `Σ f_y²`, `Σ f_x f_y`, the
/// gradient energy of its four quadrants (top left, top right, bottom left, bottom right; the
/// centre row and column left out) and its excluded pixels by cause; the texture threshold
/// applies to `n0` pixels (the options' subset).
fn judge(
    ctx: &Ctx,
    total: f64,
    n0: f64,
    [ex, ey, exy]: [f64; 3],
    quad: [f64; 4],
    causes: [usize; 6],
) -> std::result::Result<bool, Verdict> {
    let [sat, masked, gaps, near, patch, field] = causes;
    let plain = gaps + patch + field;
    if sat as f64 > (1.0 - ctx.opts.min_valid_share) * total {
        return Err(Verdict::Fails(Status::Saturated));
    }
    let n = total - (sat + masked + plain + near) as f64;
    if n < MIN_USABLE_SHARE * total {
        return Err(if sat + near >= masked.max(plain) {
            Verdict::Fails(Status::Saturated)
        } else if masked >= plain {
            Verdict::Fails(Status::OutsideMask)
        } else {
            // mostly plain: a larger subset may reach the texture around the gaps
            Verdict::Thin
        });
    }
    // eigenvalues mean ± r of the gradient matrix [ex, exy; exy, ey]: a one-directional
    // texture at any angle (stripes) has a near-zero smaller eigenvalue
    let (mean, r) = (
        0.5 * (ex + ey),
        (0.25 * (ex - ey).powi(2) + exy * exy).sqrt(),
    );
    // one-directional texture does not become two-directional in a larger subset: it stays
    // no-texture (a subset grown over stripes would match along them). An automatic subset
    // starts so small that it may hold one edge of a dot: it grows, and stripes stay
    // one-directional up to the largest size, where they are `no-texture` all the same
    if !(mean - r >= MIN_ISOTROPY * (mean + r)) {
        return Err(if ctx.opts.auto_subset {
            Verdict::Thin
        } else {
            Verdict::Fails(Status::NoTexture)
        });
    }
    if ex.min(ey) < ctx.min_texture * n0 {
        return Err(Verdict::Thin);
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
