//! Interpolation of an image by tensor-product B-splines (cubic or quintic), with gradients;
//! plus plain bilinear interpolation (the degree-1 B-spline, no prefilter) as a cheap option.
//!
//! The interpolant is `g(x, y) = Σ_{i,j} c_{ij} β(x − i) β(y − j)` with `β` the centred B-spline
//! of degree 3 or 5. The coefficients `c` are chosen so that `g` passes through every pixel
//! value (`g(i, j) = I_{ij}`): a separable recursive prefilter (Unser; Thévenaz, Blu & Unser
//! 2000) with poles `z = √3 − 2` (cubic) or `z₁ ≈ −0.4306, z₂ ≈ −0.0431` (quintic) and
//! mirror-symmetric boundaries, computed once per frame. Evaluation at (x, y) costs 16 (36)
//! coefficient reads; points are valid in `[0, w − 1] x [0, h − 1]`.
//!
//! Coefficients are stored as `f32` with a mirrored margin of [`MARGIN`] px so that evaluation in
//! the valid range needs no bounds logic. The row prefilter runs in `f64`, the column
//! prefilter in `f32` in place (its causal initialisation in `f64`), evaluation in `f64`; the
//! interpolant reproduces the pixel values to ~1e-7 of their range.
//!
//! Bilinear: `g(x, y) = Σ c_{ij} Λ(x − i) Λ(y − j)` with the hat `Λ(t) = max(0, 1 − |t|)` and
//! `c = I` (no poles); 2 x 2 taps. Its gradient is discontinuous at pixel lines; at pixel centres
//! [`BSpline::gradients_at_pixels`] gives central differences `(I_{i+1} − I_{i−1})/2`.

use crate::image::Image;
use rayon::prelude::*;

/// Width of the mirrored coefficient margin on each side (enough for the quintic kernel).
pub const MARGIN: usize = 3;

/// Zeros after the last coefficient row, so that a vector load of up to 16 lanes that starts at
/// any coefficient stays inside the allocation (the vector passes mask such lanes out).
pub(crate) const TAIL: usize = 16;

/// The B-spline degree used for interpolation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum Kernel {
    /// Bicubic B-spline (4 x 4 support), the default.
    #[default]
    CubicBSpline,
    /// Biquintic B-spline (6 x 6 support): less interpolation bias, about twice the cost.
    QuinticBSpline,
    /// Bilinear (2 x 2 support): cheapest, with the largest interpolation bias.
    Bilinear,
}

impl Kernel {
    fn poles(self) -> &'static [f64] {
        match self {
            Kernel::CubicBSpline => &[-0.267_949_192_431_122_7],
            Kernel::QuinticBSpline => &[-0.430_575_347_099_973_8, -0.043_096_288_203_264_65],
            Kernel::Bilinear => &[],
        }
    }
    /// Number of coefficient taps per axis.
    pub fn taps(self) -> usize {
        match self {
            Kernel::CubicBSpline => 4,
            Kernel::QuinticBSpline => 6,
            Kernel::Bilinear => 2,
        }
    }
}

impl Kernel {
    /// Every kernel, in the order the command line lists them.
    pub const ALL: [Kernel; 3] = [
        Kernel::CubicBSpline,
        Kernel::QuinticBSpline,
        Kernel::Bilinear,
    ];

    /// The kernel's short name as the command line (`correlate --interp`, `sweep --kernels`)
    /// and `sweep.csv` write it: `cubic`, `quintic` or `bilinear`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::CubicBSpline => "cubic",
            Kernel::QuinticBSpline => "quintic",
            Kernel::Bilinear => "bilinear",
        }
    }
}

/// Writes [`Kernel::name`].
impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`Kernel::name`]. Like the standard library's number parse errors it
/// does not repeat the input: the caller quotes it where it knows it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("expected cubic, quintic or bilinear")]
pub struct ParseKernelError;

/// The kernel of a [`Kernel::name`], exactly as written (case and spaces count).
impl std::str::FromStr for Kernel {
    type Err = ParseKernelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Kernel::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or(ParseKernelError)
    }
}

/// Cubic B-spline weights for taps at offsets −1..=2 from `floor(x)`, `t = x − floor(x)`.
#[inline(always)]
pub(crate) fn cubic_weights(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    let s = 1.0 - t;
    [
        s * s * s * (1.0 / 6.0),
        (0.5 * t3 - t2) + (2.0 / 3.0),
        (-0.5 * t3 + 0.5 * t2 + 0.5 * t) + (1.0 / 6.0),
        t3 * (1.0 / 6.0),
    ]
}

/// [`cubic_weights`] in `f32`, written lane-wise (`w = ((a₃t + a₂)t + a₁)t + a₀` per tap).
#[inline(always)]
pub(crate) fn cubic_weights_f32(t: f32) -> [f32; 4] {
    const A3: [f32; 4] = [-1.0 / 6.0, 0.5, -0.5, 1.0 / 6.0];
    const A2: [f32; 4] = [0.5, -1.0, 0.5, 0.0];
    const A1: [f32; 4] = [-0.5, 0.0, 0.5, 0.0];
    const A0: [f32; 4] = [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0, 0.0];
    let mut w = [0f32; 4];
    for i in 0..4 {
        w[i] = ((A3[i] * t + A2[i]) * t + A1[i]) * t + A0[i];
    }
    w
}

/// Derivatives of [`cubic_weights`] with respect to t.
#[inline(always)]
pub(crate) fn cubic_weight_derivs(t: f64) -> [f64; 4] {
    let t2 = t * t;
    let s = 1.0 - t;
    [
        -0.5 * s * s,
        1.5 * t2 - 2.0 * t,
        -1.5 * t2 + t + 0.5,
        0.5 * t2,
    ]
}

/// Linear (hat) weights for taps at offsets 0, 1 from `floor(x)`.
#[inline(always)]
pub(crate) fn linear_weights(t: f64) -> [f64; 2] {
    [1.0 - t, t]
}

/// Derivatives of [`linear_weights`] with respect to t.
#[inline(always)]
pub(crate) fn linear_weight_derivs(_t: f64) -> [f64; 2] {
    [-1.0, 1.0]
}

/// The powers of `t` and of `s = 1 − t` the quintic weights and their derivatives are made of:
/// `(t², t³, t⁴, t⁵, s, s²)`.
#[inline(always)]
fn quintic_powers(t: f64) -> (f64, f64, f64, f64, f64, f64) {
    let t2 = t * t;
    let t3 = t2 * t;
    let t4 = t3 * t;
    let s = 1.0 - t;
    (t2, t3, t4, t4 * t, s, s * s)
}

/// Quintic B-spline weights for taps at offsets −2..=3 from `floor(x)`.
#[inline(always)]
pub(crate) fn quintic_weights(t: f64) -> [f64; 6] {
    let (t2, t3, t4, t5, s, s2) = quintic_powers(t);
    const K: f64 = 1.0 / 120.0;
    [
        s2 * s2 * s * K,
        (26.0 - 50.0 * t + 20.0 * t2 + 20.0 * t3 - 20.0 * t4 + 5.0 * t5) * K,
        (66.0 - 60.0 * t2 + 30.0 * t4 - 10.0 * t5) * K,
        (26.0 + 50.0 * t + 20.0 * t2 - 20.0 * t3 - 20.0 * t4 + 10.0 * t5) * K,
        (1.0 + 5.0 * t + 10.0 * t2 + 10.0 * t3 + 5.0 * t4 - 5.0 * t5) * K,
        t5 * K,
    ]
}

/// Derivatives of [`quintic_weights`] with respect to t.
#[inline(always)]
pub(crate) fn quintic_weight_derivs(t: f64) -> [f64; 6] {
    let (t2, t3, t4, _, _, s2) = quintic_powers(t);
    const K: f64 = 1.0 / 120.0;
    [
        -5.0 * s2 * s2 * K,
        (-50.0 + 40.0 * t + 60.0 * t2 - 80.0 * t3 + 25.0 * t4) * K,
        (-120.0 * t + 120.0 * t3 - 50.0 * t4) * K,
        (50.0 + 40.0 * t - 60.0 * t2 - 80.0 * t3 + 50.0 * t4) * K,
        (5.0 + 20.0 * t + 30.0 * t2 + 20.0 * t3 - 25.0 * t4) * K,
        5.0 * t4 * K,
    ]
}

/// B-spline coefficients of an image, ready for evaluation.
#[derive(Clone, Debug)]
pub struct BSpline {
    kernel: Kernel,
    width: usize,
    height: usize,
    stride: usize,
    coeffs: Vec<f32>,
}

/// Terms of the causal initialisation sum for pole `z`: where `|z|ⁿ` falls below 1e-12.
fn pole_horizon(z: f64) -> usize {
    ((1e-12f64).ln() / z.abs().ln()).ceil() as usize
}

/// Recursive B-spline prefilter of one line in place (mirror boundaries).
fn prefilter_line(line: &mut [f64], poles: &[f64]) {
    let n = line.len();
    if n < 2 {
        return;
    }
    let gain: f64 = poles.iter().map(|&z| (1.0 - z) * (1.0 - 1.0 / z)).product();
    for v in line.iter_mut() {
        *v *= gain;
    }
    for &z in poles {
        line[0] = causal_init(line, z);
        for k in 1..n {
            line[k] += z * line[k - 1];
        }
        line[n - 1] = (z / (z * z - 1.0)) * (line[n - 1] + z * line[n - 2]);
        for k in (0..n - 1).rev() {
            line[k] = z * (line[k + 1] - line[k]);
        }
    }
}

/// [`prefilter_line`] on `L` lines of length `n` at once, interleaved: `buf[k·L + j]` is
/// sample `k` of line `j`. Each line sees exactly the operations of [`prefilter_line`] in the
/// same order (so the same values), but the `L` recursions run side by side, which turns a
/// latency-bound loop into a vectorised one. The lines must be longer than every pole's
/// horizon (the truncated causal initialisation of [`causal_init`]).
fn prefilter_lines_interleaved<const L: usize>(buf: &mut [f64], n: usize, poles: &[f64]) {
    let buf = &mut buf[..n * L];
    let gain: f64 = poles.iter().map(|&z| (1.0 - z) * (1.0 - 1.0 / z)).product();
    for v in buf.iter_mut() {
        *v *= gain;
    }
    for &z in poles {
        let horizon = pole_horizon(z);
        let mut sum = [0.0f64; L];
        sum.copy_from_slice(&buf[..L]);
        let mut zn = z;
        for k in 1..horizon {
            for (s, &v) in sum.iter_mut().zip(&buf[k * L..(k + 1) * L]) {
                *s += zn * v;
            }
            zn *= z;
        }
        buf[..L].copy_from_slice(&sum);
        for k in 1..n {
            let (prev, cur) = buf[(k - 1) * L..(k + 1) * L].split_at_mut(L);
            for (c, &p) in cur.iter_mut().zip(prev.iter()) {
                *c += z * p;
            }
        }
        let c = z / (z * z - 1.0);
        {
            let (prev, last) = buf[(n - 2) * L..n * L].split_at_mut(L);
            for (l, &p) in last.iter_mut().zip(prev.iter()) {
                *l = c * (*l + z * p);
            }
        }
        for k in (0..n - 1).rev() {
            let (cur, next) = buf[k * L..(k + 2) * L].split_at_mut(L);
            for (c, &nx) in cur.iter_mut().zip(next.iter()) {
                *c = z * (nx - *c);
            }
        }
    }
}

/// [`prefilter_line`] applied to every column of a strip at once: `rows[y]` is row `y` of the
/// strip (all the same width), and the recursion runs down the rows, a whole row per step.
/// Long columns use the truncated causal initialisation of [`causal_init`]; columns shorter
/// than its horizon are filtered one by one with the exact one.
fn prefilter_columns(rows: &mut [&mut [f32]], poles: &[f64], line: &mut Vec<f64>) {
    let h = rows.len();
    if h < 2 {
        return;
    }
    let sw = rows[0].len();
    let horizon = poles.iter().map(|&z| pole_horizon(z)).max().unwrap_or(h);
    if horizon >= h {
        line.resize(h, 0.0);
        for x in 0..sw {
            for (l, r) in line.iter_mut().zip(rows.iter()) {
                *l = f64::from(r[x]);
            }
            prefilter_line(line, poles);
            for (l, r) in line.iter().zip(rows.iter_mut()) {
                r[x] = *l as f32;
            }
        }
        return;
    }
    let gain: f64 = poles.iter().map(|&z| (1.0 - z) * (1.0 - 1.0 / z)).product();
    let gain = gain as f32;
    for r in rows.iter_mut() {
        for v in r.iter_mut() {
            *v *= gain;
        }
    }
    line.resize(sw, 0.0);
    for &z in poles {
        let hz = pole_horizon(z);
        // causal initialisation (truncated sum, as in causal_init), accumulated in f64
        for (a, &b) in line.iter_mut().zip(rows[0].iter()) {
            *a = f64::from(b);
        }
        let mut zn = z;
        for r in &rows[1..hz] {
            for (a, &b) in line.iter_mut().zip(r.iter()) {
                *a += zn * f64::from(b);
            }
            zn *= z;
        }
        for (c, &a) in rows[0].iter_mut().zip(line.iter()) {
            *c = a as f32;
        }
        let zf = z as f32;
        for y in 1..h {
            let (prev, cur) = rows.split_at_mut(y);
            for (c, p) in cur[0].iter_mut().zip(prev[y - 1].iter()) {
                *c += zf * p;
            }
        }
        let k = (z / (z * z - 1.0)) as f32;
        {
            let (prev, last) = rows.split_at_mut(h - 1);
            for (l, p) in last[0].iter_mut().zip(prev[h - 2].iter()) {
                *l = k * (*l + zf * p);
            }
        }
        for y in (0..h - 1).rev() {
            let (cur, next) = rows.split_at_mut(y + 1);
            for (c, n) in cur[y].iter_mut().zip(next[0].iter()) {
                *c = zf * (n - *c);
            }
        }
    }
}

/// Initial causal coefficient for mirror-symmetric extension.
fn causal_init(s: &[f64], z: f64) -> f64 {
    let n = s.len();
    let horizon = pole_horizon(z);
    if horizon < n {
        let mut zn = z;
        let mut sum = s[0];
        for &v in &s[1..horizon] {
            sum += zn * v;
            zn *= z;
        }
        sum
    } else {
        // exact: mirror extension with period 2n − 2
        let iz = 1.0 / z;
        let mut zn = z;
        let mut z2n = z.powi(n as i32 - 1);
        let mut sum = s[0] + z2n * s[n - 1];
        z2n = z2n * z2n * iz;
        for &v in &s[1..n - 1] {
            sum += (zn + z2n) * v;
            zn *= z;
            z2n *= iz;
        }
        sum / (1.0 - zn * zn)
    }
}

/// Mirror index for the symmetric extension `… 2 1 | 0 1 2 … n−1 | n−2 …`.
fn mirror(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let p = 2 * (n as isize - 1);
    let mut k = i.rem_euclid(p);
    if k >= n as isize {
        k = p - k;
    }
    k as usize
}

impl BSpline {
    /// Prefilters an image (once per frame).
    ///
    /// Rows are filtered in `f64` (one line buffer per thread) and stored as `f32` straight
    /// into the coefficient array; columns are then filtered in place, in strips of
    /// `STRIP` (64) columns that fit in cache; last, the margins are mirrored in. No
    /// frame-sized temporary is allocated besides the result.
    pub fn new(img: &Image, kernel: Kernel) -> Self {
        let mut spline = BSpline::empty(kernel);
        spline.refill(img, kernel);
        spline
    }

    /// A spline of no image holding no buffer, to be [`BSpline::refill`]ed.
    pub(crate) fn empty(kernel: Kernel) -> Self {
        BSpline {
            kernel,
            width: 0,
            height: 0,
            stride: 0,
            coeffs: Vec::new(),
        }
    }

    /// [`BSpline::new`] of `img` in place, reusing the coefficient buffer: the same
    /// coefficients, without allocating a frame (a sequence's frames one after another).
    pub fn refill(&mut self, img: &Image, kernel: Kernel) {
        let (w, h) = (img.width(), img.height());
        let poles = kernel.poles();
        let stride = w + 2 * MARGIN;
        let rows = h + 2 * MARGIN;
        let mut coeffs = std::mem::take(&mut self.coeffs);
        coeffs.clear();
        coeffs.resize(stride * rows + TAIL, 0.0);
        let interior = &mut coeffs[MARGIN * stride..(MARGIN + h) * stride];
        let horizon = poles.iter().map(|&z| pole_horizon(z)).max().unwrap_or(0);
        if w > horizon.max(2) {
            // groups of ROWS rows, filtered side by side (interleaved)
            const ROWS: usize = 8;
            interior
                .par_chunks_mut(ROWS * stride)
                .zip(img.data().par_chunks(ROWS * w))
                .for_each_init(
                    || vec![0f64; ROWS * w],
                    |buf, (rows, src)| {
                        let m = src.len() / w;
                        for (k, b) in buf.chunks_exact_mut(ROWS).enumerate() {
                            for (j, v) in b.iter_mut().enumerate() {
                                *v = if j < m {
                                    f64::from(src[j * w + k])
                                } else {
                                    0.0
                                };
                            }
                        }
                        prefilter_lines_interleaved::<ROWS>(buf, w, poles);
                        for (j, row) in rows.chunks_mut(stride).enumerate() {
                            for (k, c) in row[MARGIN..MARGIN + w].iter_mut().enumerate() {
                                *c = buf[k * ROWS + j] as f32;
                            }
                        }
                    },
                );
        } else {
            interior
                .par_chunks_mut(stride)
                .zip(img.data().par_chunks(w.max(1)))
                .for_each_init(
                    || vec![0f64; w],
                    |line, (row, src)| {
                        for (l, &v) in line.iter_mut().zip(src) {
                            *l = f64::from(v);
                        }
                        prefilter_line(line, poles);
                        for (c, &l) in row[MARGIN..MARGIN + w].iter_mut().zip(line.iter()) {
                            *c = l as f32;
                        }
                    },
                );
        }
        if !poles.is_empty() {
            // columns: strip s holds columns [s·STRIP, (s+1)·STRIP) of every interior row
            let mut strips: Vec<Vec<&mut [f32]>> = (0..w.div_ceil(Self::STRIP))
                .map(|_| Vec::with_capacity(h))
                .collect();
            for row in interior.chunks_mut(stride) {
                for (s, part) in row[MARGIN..MARGIN + w].chunks_mut(Self::STRIP).enumerate() {
                    strips[s].push(part);
                }
            }
            strips
                .par_iter_mut()
                .for_each_init(Vec::new, |line, strip| {
                    prefilter_columns(strip, poles, line)
                });
        }
        // mirrored margins: columns within each interior row, then whole rows
        interior.par_chunks_mut(stride).for_each(|row| {
            for m in 0..MARGIN {
                row[m] = row[MARGIN + mirror(m as isize - MARGIN as isize, w)];
                row[MARGIN + w + m] = row[MARGIN + mirror((w + m) as isize, w)];
            }
        });
        for r in (0..MARGIN).chain(MARGIN + h..rows) {
            let y = mirror(r as isize - MARGIN as isize, h) + MARGIN;
            coeffs.copy_within(y * stride..(y + 1) * stride, r * stride);
        }
        *self = BSpline {
            kernel,
            width: w,
            height: h,
            stride,
            coeffs,
        };
    }

    /// Columns per strip of the column prefilter (a strip of a full-height frame fits in L2).
    const STRIP: usize = 64;

    /// The kernel of the interpolant.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }
    /// Width (px) of the interpolated image.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height (px) of the interpolated image.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The margin-padded coefficients, row-major with [`BSpline::stride`]: pixel (x, y) is at
    /// `(y + MARGIN) * stride + x + MARGIN`; followed by [`TAIL`] zeros.
    pub(crate) fn coefficients(&self) -> &[f32] {
        &self.coeffs
    }
    /// Row length of [`BSpline::coefficients`].
    pub(crate) fn stride(&self) -> usize {
        self.stride
    }

    /// True when (x, y) lies in the valid range `[0, w − 1] x [0, h − 1]`.
    #[inline(always)]
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= 0.0 && y >= 0.0 && x <= (self.width - 1) as f64 && y <= (self.height - 1) as f64
    }

    /// Interpolated value at (x, y); `None` outside the valid range.
    pub fn value(&self, x: f64, y: f64) -> Option<f64> {
        self.contains(x, y).then(|| self.value_unchecked(x, y))
    }

    /// Interpolated value and gradient (g, g_x, g_y) at (x, y); `None` outside the valid range.
    pub fn value_gradient(&self, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        if !self.contains(x, y) {
            return None;
        }
        Some(match self.kernel {
            Kernel::CubicBSpline => {
                self.eval_grad::<4>(x, y, 1, cubic_weights, cubic_weight_derivs)
            }
            Kernel::QuinticBSpline => {
                self.eval_grad::<6>(x, y, 2, quintic_weights, quintic_weight_derivs)
            }
            Kernel::Bilinear => self.eval_grad::<2>(x, y, 0, linear_weights, linear_weight_derivs),
        })
    }

    /// Interpolated value at a point the caller has checked with [`BSpline::contains`].
    /// Outside the valid range (but within the margin) it evaluates the mirrored extension.
    #[inline(always)]
    pub fn value_unchecked(&self, x: f64, y: f64) -> f64 {
        match self.kernel {
            Kernel::CubicBSpline => self.eval_taps::<4>(x, y, 1, cubic_weights),
            Kernel::QuinticBSpline => self.eval_taps::<6>(x, y, 2, quintic_weights),
            Kernel::Bilinear => self.eval_taps::<2>(x, y, 0, linear_weights),
        }
    }

    #[inline(always)]
    fn base(&self, x: f64, y: f64, back: usize) -> (usize, f64, f64) {
        let fx = x.floor();
        let fy = y.floor();
        // clamp keeps the index inside the margin even for slightly out-of-range callers
        let ix = (fx as isize).clamp(-1, self.width as isize) + MARGIN as isize - back as isize;
        let iy = (fy as isize).clamp(-1, self.height as isize) + MARGIN as isize - back as isize;
        (iy as usize * self.stride + ix as usize, x - fx, y - fy)
    }

    /// Bicubic value at (x, y) without range checks: the IC-GN inner loop. The 4 x 4 taps are
    /// combined in `f32` lanes (rows weighted first, then the column weights), which the
    /// compiler maps onto SIMD registers; the rounding error (~1e-7 of full scale) is far below
    /// 14-bit quantisation.
    ///
    /// # Safety
    /// The kernel must be [`Kernel::CubicBSpline`] and `0 <= x <= w − 1`, `0 <= y <= h − 1`
    /// (the caller checks the corners of its convex sample region once).
    #[inline(always)]
    pub(crate) unsafe fn cubic_unchecked(&self, x: f64, y: f64) -> f64 {
        debug_assert!(self.kernel == Kernel::CubicBSpline && self.contains(x, y));
        // x, y >= 0 and finite, so truncation is floor: a single conversion instruction
        // (no libm floor call, no saturation checks)
        // SAFETY: the precondition bounds x and y to [0, w − 1] x [0, h − 1], within i32.
        let (ix, iy) = unsafe { (x.to_int_unchecked::<i32>(), y.to_int_unchecked::<i32>()) };
        let wx = cubic_weights_f32((x - f64::from(ix)) as f32);
        let wy = cubic_weights_f32((y - f64::from(iy)) as f32);
        let (ix, iy) = (ix as usize, iy as usize);
        let stride = self.stride;
        let base = (iy + MARGIN - 1) * stride + ix + MARGIN - 1;
        debug_assert!(base + 3 * stride + 3 < self.coeffs.len());
        let mut acc = [0f32; 4];
        for (r, w) in wy.iter().enumerate() {
            // SAFETY: by the precondition the 4 x 4 taps lie inside the margin-padded
            // coefficients (rows iy−1..=iy+2, columns ix−1..=ix+2, MARGIN >= 2).
            let row: [f32; 4] = unsafe {
                std::ptr::read_unaligned(
                    self.coeffs.as_ptr().add(base + r * stride) as *const [f32; 4]
                )
            };
            for i in 0..4 {
                acc[i] += w * row[i];
            }
        }
        f64::from((acc[0] * wx[0] + acc[1] * wx[1]) + (acc[2] * wx[2] + acc[3] * wx[3]))
    }

    /// Bilinear value at (x, y) without range checks (IC-GN's inner loop), in `f32`.
    ///
    /// # Safety
    /// The kernel must be [`Kernel::Bilinear`] and `0 <= x <= w − 1`, `0 <= y <= h − 1`.
    #[inline(always)]
    pub(crate) unsafe fn linear_unchecked(&self, x: f64, y: f64) -> f64 {
        debug_assert!(self.kernel == Kernel::Bilinear && self.contains(x, y));
        // SAFETY: the precondition bounds x and y to [0, w − 1] x [0, h − 1], within i32.
        let (ix, iy) = unsafe { (x.to_int_unchecked::<i32>(), y.to_int_unchecked::<i32>()) };
        let tx = (x - f64::from(ix)) as f32;
        let ty = (y - f64::from(iy)) as f32;
        let base = (iy as usize + MARGIN) * self.stride + ix as usize + MARGIN;
        debug_assert!(base + self.stride + 1 < self.coeffs.len());
        // SAFETY: taps (ix, iy)..=(ix + 1, iy + 1) lie inside the margin-padded coefficients.
        let (c00, c01, c10, c11) = unsafe {
            let c = self.coeffs.as_ptr().add(base);
            (*c, *c.add(1), *c.add(self.stride), *c.add(self.stride + 1))
        };
        let top = c00 + tx * (c01 - c00);
        let bottom = c10 + tx * (c11 - c10);
        f64::from(top + ty * (bottom - top))
    }

    /// Evaluation kernel for callers that monomorphise on the kernel (IC-GN's inner loop):
    /// `T` taps from `back` before `floor(x)`, weights from `weights`. The point must be valid.
    #[inline(always)]
    pub fn eval_taps<const T: usize>(
        &self,
        x: f64,
        y: f64,
        back: usize,
        weights: fn(f64) -> [f64; T],
    ) -> f64 {
        let (start, tx, ty) = self.base(x, y, back);
        let wx = weights(tx);
        let wy = weights(ty);
        let mut acc = 0.0;
        for (j, wyj) in wy.iter().enumerate() {
            let off = start + j * self.stride;
            let row: &[f32; T] = match self
                .coeffs
                .get(off..off + T)
                .and_then(|s| s.try_into().ok())
            {
                Some(r) => r,
                None => return f64::NAN,
            };
            let mut s = 0.0;
            for i in 0..T {
                s += wx[i] * f64::from(row[i]);
            }
            acc += wyj * s;
        }
        acc
    }

    #[inline(always)]
    fn eval_grad<const T: usize>(
        &self,
        x: f64,
        y: f64,
        back: usize,
        weights: fn(f64) -> [f64; T],
        derivs: fn(f64) -> [f64; T],
    ) -> (f64, f64, f64) {
        let (start, tx, ty) = self.base(x, y, back);
        let (wx, dx) = (weights(tx), derivs(tx));
        let (wy, dy) = (weights(ty), derivs(ty));
        let (mut v, mut gx, mut gy) = (0.0, 0.0, 0.0);
        for j in 0..T {
            let off = start + j * self.stride;
            let Some(row) = self.coeffs.get(off..off + T) else {
                return (f64::NAN, f64::NAN, f64::NAN);
            };
            let (mut s, mut sd) = (0.0, 0.0);
            for i in 0..T {
                let c = f64::from(row[i]);
                s += wx[i] * c;
                sd += dx[i] * c;
            }
            v += wy[j] * s;
            gx += wy[j] * sd;
            gy += dy[j] * s;
        }
        (v, gx, gy)
    }

    /// Gradient images (g_x, g_y) of the interpolant at every pixel centre.
    ///
    /// At integer positions the B-spline weights are fixed stencils (applied in `f32`): value `v = (1, 4, 1)/6`
    /// (cubic) or `(1, 26, 66, 26, 1)/120` (quintic) and derivative `d = (−1, 0, 1)/2` or
    /// `(−5, −50, 0, 50, 5)/120`, so `g_x = v_y * (d_x * c)` and `g_y = d_y * (v_x * c)`.
    pub fn gradients_at_pixels(&self) -> (Vec<f32>, Vec<f32>) {
        match self.kernel {
            Kernel::CubicBSpline => {
                self.stencil_gradients([1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0], [-0.5, 0.0, 0.5])
            }
            Kernel::QuinticBSpline => self.stencil_gradients(
                [1.0, 26.0, 66.0, 26.0, 1.0].map(|v| v / 120.0),
                [-5.0, -50.0, 0.0, 50.0, 5.0].map(|v| v / 120.0),
            ),
            Kernel::Bilinear => self.stencil_gradients([0.0, 1.0, 0.0], [-0.5, 0.0, 0.5]),
        }
    }

    fn stencil_gradients<const N: usize>(
        &self,
        vs: [f32; N],
        ds: [f32; N],
    ) -> (Vec<f32>, Vec<f32>) {
        let (w, h) = (self.width, self.height);
        let r = N / 2;
        let stride = self.stride;
        let mut gx = vec![0f32; w * h];
        let mut gy = vec![0f32; w * h];
        // per output row: for each of the N coefficient rows, the row filtered by v and by d
        // (one pass per tap over the whole row, which vectorises), then combined across rows;
        // the sums run in the same order as a per-pixel evaluation, so the values are the same
        gx.par_chunks_mut(w.max(1))
            .zip(gy.par_chunks_mut(w.max(1)))
            .enumerate()
            .for_each_init(
                || (vec![0f32; w], vec![0f32; w]),
                |(a, b), (y, (rx, ry))| {
                    rx.fill(0.0);
                    ry.fill(0.0);
                    for t in 0..N {
                        let row = &self.coeffs[(y + MARGIN + t - r) * stride..][..stride];
                        a.fill(0.0);
                        b.fill(0.0);
                        for i in 0..N {
                            let src = &row[MARGIN - r + i..][..w];
                            for ((a, b), &c) in a.iter_mut().zip(b.iter_mut()).zip(src) {
                                *a += vs[i] * c;
                                *b += ds[i] * c;
                            }
                        }
                        for (((gx, gy), &a), &b) in
                            rx.iter_mut().zip(ry.iter_mut()).zip(&*a).zip(&*b)
                        {
                            *gx += vs[t] * b;
                            *gy += ds[t] * a;
                        }
                    }
                },
            );
        (gx, gy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_image(w: usize, h: usize) -> Image {
        let data = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f64, (k / w) as f64);
                (0.5 + 0.3 * (0.37 * x).sin() * (0.23 * y + 0.4).cos()
                    + 0.01 * ((k * 7919) % 13) as f64) as f32
            })
            .collect();
        Image::new(w, h, data).unwrap()
    }

    #[test]
    fn bilinear_interpolates_pixels_and_planes_and_uses_central_differences() {
        let img = test_image(31, 17);
        let s = BSpline::new(&img, Kernel::Bilinear);
        for (x, y) in [(0usize, 0usize), (30, 16), (7, 9)] {
            let v = s.value(x as f64, y as f64).unwrap();
            assert!((v - f64::from(img.get(x, y).unwrap())).abs() < 1e-6);
        }
        // midpoint of four pixels is their mean
        let m = (0..4)
            .map(|k| f64::from(img.get(7 + k % 2, 9 + k / 2).unwrap()))
            .sum::<f64>()
            / 4.0;
        assert!((s.value(7.5, 9.5).unwrap() - m).abs() < 1e-6);
        let plane = Image::new(
            20,
            10,
            (0..200)
                .map(|k| (0.1 + 0.01 * (k % 20) as f64 + 0.02 * (k / 20) as f64) as f32)
                .collect(),
        )
        .unwrap();
        let p = BSpline::new(&plane, Kernel::Bilinear);
        let (v, gx, gy) = p.value_gradient(3.3, 4.6).unwrap();
        assert!((v - (0.1 + 0.033 + 0.092)).abs() < 1e-6);
        assert!((gx - 0.01).abs() < 1e-6 && (gy - 0.02).abs() < 1e-6);
        let (fx, fy) = s.gradients_at_pixels();
        let c = |x: usize, y: usize| f64::from(img.get(x, y).unwrap());
        assert!((f64::from(fx[9 * 31 + 7]) - 0.5 * (c(8, 9) - c(6, 9))).abs() < 1e-6);
        assert!((f64::from(fy[9 * 31 + 7]) - 0.5 * (c(7, 10) - c(7, 8))).abs() < 1e-6);
    }

    #[test]
    fn interpolates_pixel_values_exactly() {
        for kernel in [Kernel::CubicBSpline, Kernel::QuinticBSpline] {
            // (150, 70): several column strips, columns longer than both kernels' horizons
            for (w, h) in [(37, 23), (5, 4), (200, 3), (150, 70)] {
                let img = test_image(w, h);
                let s = BSpline::new(&img, kernel);
                for y in 0..h {
                    for x in 0..w {
                        let v = s.value(x as f64, y as f64).unwrap();
                        let p = f64::from(img.get(x, y).unwrap());
                        assert!(
                            (v - p).abs() < 2e-6,
                            "{kernel:?} {w}x{h} at ({x},{y}): {v} vs {p}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn gradient_matches_finite_difference_of_the_interpolant() {
        for kernel in [Kernel::CubicBSpline, Kernel::QuinticBSpline] {
            let img = test_image(40, 30);
            let s = BSpline::new(&img, kernel);
            let h = 1e-4;
            for k in 0..50 {
                let (x, y) = (3.0 + 0.61 * k as f64, 2.0 + 0.47 * k as f64);
                let (v, gx, gy) = s.value_gradient(x, y).unwrap();
                let fx = (s.value(x + h, y).unwrap() - s.value(x - h, y).unwrap()) / (2.0 * h);
                let fy = (s.value(x, y + h).unwrap() - s.value(x, y - h).unwrap()) / (2.0 * h);
                assert!((v - s.value(x, y).unwrap()).abs() < 1e-12);
                assert!(
                    (gx - fx).abs() < 1e-5 && (gy - fy).abs() < 1e-5,
                    "{kernel:?} {gx} {fx} {gy} {fy}"
                );
            }
        }
    }

    #[test]
    fn reproduces_low_order_polynomials() {
        // B-splines of degree >= 1 reproduce linear functions exactly (away from borders).
        let (w, h) = (64, 48);
        let data = (0..w * h)
            .map(|k| (0.1 + 0.004 * (k % w) as f64 + 0.003 * (k / w) as f64) as f32)
            .collect();
        let img = Image::new(w, h, data).unwrap();
        for kernel in [Kernel::CubicBSpline, Kernel::QuinticBSpline] {
            let s = BSpline::new(&img, kernel);
            for k in 0..40 {
                let (x, y) = (20.0 + 0.577 * k as f64, 15.0 + 0.31 * k as f64);
                let want = 0.1 + 0.004 * x + 0.003 * y;
                assert!((s.value(x, y).unwrap() - want).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn pixel_gradients_match_general_evaluation() {
        for kernel in [Kernel::CubicBSpline, Kernel::QuinticBSpline] {
            let img = test_image(23, 17);
            let s = BSpline::new(&img, kernel);
            let (gx, gy) = s.gradients_at_pixels();
            for y in 0..17 {
                for x in 0..23 {
                    let (_, a, b) = s.value_gradient(x as f64, y as f64).unwrap();
                    assert!((f64::from(gx[y * 23 + x]) - a).abs() < 1e-6);
                    assert!((f64::from(gy[y * 23 + x]) - b).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn unchecked_linear_matches_checked_evaluation() {
        let s = BSpline::new(&test_image(23, 19), Kernel::Bilinear);
        for (x, y) in [(0.0, 0.0), (22.0, 18.0), (3.7, 11.2), (21.99, 0.5)] {
            // SAFETY: the points are inside [0, w − 1] x [0, h − 1] of a bilinear spline
            let a = unsafe { s.linear_unchecked(x, y) };
            assert!((a - s.value(x, y).unwrap()).abs() < 1e-6, "{x} {y}");
        }
    }

    #[test]
    fn unchecked_cubic_matches_checked_evaluation() {
        let img = test_image(30, 20);
        let s = BSpline::new(&img, Kernel::CubicBSpline);
        for k in 0..200 {
            let (x, y) = ((k as f64 * 0.1377) % 29.0, (k as f64 * 0.0913) % 19.0);
            // SAFETY: (x, y) is inside the valid range and the kernel is cubic.
            let fast = unsafe { s.cubic_unchecked(x, y) };
            assert!((fast - s.value(x, y).unwrap()).abs() < 1e-6);
        }
    }

    #[test]
    fn outside_is_none() {
        let s = BSpline::new(&test_image(10, 10), Kernel::CubicBSpline);
        assert!(s.value(-0.01, 3.0).is_none());
        assert!(s.value(9.0, 9.0).is_some());
        assert!(s.value(9.0001, 2.0).is_none());
    }
}
