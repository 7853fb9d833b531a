//! What one IC-GN pass over a subset accumulates for a warp, with `g' = g − f_m` (the
//! reference mean): `Σ g'`, `Σ g'²`, `Σ f̃ g'` and `Σ J g'` for the `N` warp parameters, and the
//! Gauss–Newton right-hand side and ZNCC they give. The vector passes of every shape order
//! ([`crate::correlate::simd`]) return it, the solvers ([`crate::correlate::icgn`]) use it.

/// The sums of one pass over the subset for a warp, with `g' = g − f_m`: `Σ g'`, `Σ g'²`,
/// `Σ f̃ g'` and `Σ J g'` for the `N` rows of `J` (6 here, 12 for the second-order warp,
/// [`crate::correlate::icgn::second_order::Sums2`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sums<const N: usize = 6> {
    /// `Σ g'`.
    pub sg: f64,
    /// `Σ g'²`.
    pub sgg: f64,
    /// `Σ f̃ g'`.
    pub sfg: f64,
    /// `Σ J g'`, one entry per warp parameter.
    pub sjg: [f64; N],
}

impl<const N: usize> Default for Sums<N> {
    fn default() -> Self {
        Sums {
            sg: 0.0,
            sgg: 0.0,
            sfg: 0.0,
            sjg: [0.0; N],
        }
    }
}

impl<const N: usize> Sums<N> {
    /// The ZNCC of the pass and the right-hand side of the Gauss–Newton update,
    /// `−(Σ J f̃ − (Δf/Δg) Σ J (g − g_m))`, for a reference subset of `n` pixels with `Δf`,
    /// `Σ J` and `Σ J f̃`. With `g' = g − f_m`: `g_m − f_m = Σg'/N`,
    /// `Δg² = Σg'² − N (g_m − f_m)²`, `Σ f̃ g = Σ f̃ g'` and
    /// `Σ J (g − g_m) = Σ J g' − (g_m − f_m) Σ J`. `None` when `Δg² <= 1e-18` (the warped
    /// subset is flat: the solve has diverged).
    #[inline(always)]
    pub(crate) fn gauss_newton(
        &self,
        n: f64,
        df: f64,
        sum_j: &[f64; N],
        sum_jf: &[f64; N],
    ) -> Option<(f64, [f64; N])> {
        let gm = self.sg / n;
        let dg2 = self.sgg - n * gm * gm;
        if !(dg2 > 1e-18) {
            return None;
        }
        let dg = dg2.sqrt();
        // (rounding in the f32 sums can push a perfect match a few 1e-8 above 1)
        let zncc = (self.sfg / (df * dg)).min(1.0);
        let ratio = df / dg;
        let rhs = std::array::from_fn(|k| -(sum_jf[k] - ratio * (self.sjg[k] - gm * sum_j[k])));
        Some((zncc, rhs))
    }
}
