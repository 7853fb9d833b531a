//! The linear-filter model of a subset measurement: what a subset of side L and shape-function
//! order N would measure if every pixel weighed the same.
//!
//! Fitting a polynomial of total degree N in the offsets `(i, j)`, `|i|, |j| ≤ L/2`, to a field
//! f by least squares, the constant term (the displacement at the subset centre) is the fixed
//! weighted sum `Σ h_ij f(x + i, y + j)` with `h_ij = e₀ᵀ (VᵀV)⁻¹ v(i, j)`, `v` the monomials
//! `iᵃ jᵇ` (`a + b ≤ N`, offsets scaled by L/2 for conditioning) and V their matrix over the
//! L × L pixels. For first order h is the uniform mean `1/L²` (the linear terms are orthogonal
//! to the constant on a symmetric window); for higher orders it has negative side lobes. The
//! weights reproduce every polynomial of total degree ≤ N exactly (`Σ h_ij iᵃ jᵇ = δ_{a0} δ_{b0}`).
//!
//! - **Transfer function** of a plane wave `cos(k_x i + k_y j)`: `H(k) = Σ h_ij cos(k_x i +
//!   k_y j)` (h is even in i and in j, so the sine part vanishes). For a field that varies
//!   along y alone, the column sums `Σ_i h_ij` are the 1-D degree-N fit's weights (both are the
//!   unique even polynomial of degree ≤ N in j that reproduces `1, j², …`), so this is the
//!   1-D transfer function `Σ_j h_j cos(k j)`; for first order the discrete sinc
//!   `sin(kL/2) / (L·sin(k/2))`.
//! - **ℓ10 %** ([`uniform_subset_l10`]): the shortest period `p = 2π/k` above which
//!   `|H(0, 2π/p) − 1| ≤ 0.1`, scanned from 100·L down in steps of L/100 and refined by
//!   bisection: about 3.99·L for first order (17 px → 67.7 px), 1.3·L for second and third,
//!   0.74·L for fourth.
//! - **Response** to any field ([`UniformSubset::response`]): the weighted sum itself, which
//!   the star measurement uses to model how a tilted and curved wave off its centre line is
//!   smoothed, relative to the centre line.
//!
//! A real subset weighs each pixel by its squared intensity gradient, which is random; summed
//! over rows the weights are nearly even, and measured ℓ10 % stay within 5 % of this model
//! (`tests/resolution.rs`).

use nalgebra::{DMatrix, DVector};

/// The loss of amplitude that defines the spatial resolution (10 %), of the star's fit
/// ([`super::resolution`]) and of this model alike.
pub const LOSS: f64 = 0.1;

/// The least-squares constant-term weights of one subset side and shape-function order.
#[derive(Clone, Debug, PartialEq)]
pub struct UniformSubset {
    side: usize,
    order: u8,
    /// `h_ij`, row-major over `j` then `i`, offsets `−L/2 … L/2`.
    weights: Vec<f64>,
}

impl UniformSubset {
    /// The weights of a subset of odd side `side` (px; an even side is measured as the odd
    /// one below it, as subsets are) and total-degree order `order` (1 to 4; 0 reads as 1).
    pub fn new(side: usize, order: u8) -> UniformSubset {
        let half = (side / 2) as i64;
        let scale = (side as f64 / 2.0).max(1.0);
        let degree = i32::from(order.max(1));
        let monomials: Vec<(i32, i32)> = (0..=degree)
            .flat_map(|t| (0..=t).map(move |b| (t - b, b)))
            .collect();
        let row = |i: i64, j: i64| {
            let (x, y) = (i as f64 / scale, j as f64 / scale);
            DVector::from_iterator(
                monomials.len(),
                monomials.iter().map(|&(a, b)| x.powi(a) * y.powi(b)),
            )
        };
        let offsets = || (-half..=half).flat_map(|j| (-half..=half).map(move |i| (i, j)));
        let mut normal = DMatrix::<f64>::zeros(monomials.len(), monomials.len());
        for (i, j) in offsets() {
            let r = row(i, j);
            normal += &r * r.transpose();
        }
        // a subset of side ≥ order + 1 makes the normal matrix positive definite
        let first = normal
            .cholesky()
            .map(|c| c.inverse().row(0).transpose())
            .unwrap_or_else(|| DVector::from_element(monomials.len(), f64::NAN));
        UniformSubset {
            side: (2 * half + 1) as usize,
            order: order.max(1),
            weights: offsets().map(|(i, j)| first.dot(&row(i, j))).collect(),
        }
    }

    /// The subset side (px, odd).
    pub fn side(&self) -> usize {
        self.side
    }

    /// The shape-function order.
    pub fn order(&self) -> u8 {
        self.order
    }

    /// `Σ h_ij f(x + i, y + j)`: what the model subset centred on (x, y) measures of `f`.
    pub fn response(&self, f: impl Fn(f64, f64) -> f64, x: f64, y: f64) -> f64 {
        let half = (self.side / 2) as f64;
        self.weights
            .chunks_exact(self.side)
            .enumerate()
            .map(|(j, row)| {
                let y = y + j as f64 - half;
                row.iter()
                    .enumerate()
                    .map(|(i, h)| h * f(x + i as f64 - half, y))
                    .sum::<f64>()
            })
            .sum()
    }

    /// `H(k) = Σ h_ij cos(k_x i + k_y j)` (rad/px).
    pub fn transfer(&self, kx: f64, ky: f64) -> f64 {
        self.response(|i, j| (kx * i + ky * j).cos(), 0.0, 0.0)
    }

    /// ℓ10 % of the model (module docs), px.
    pub fn l10(&self) -> f64 {
        let l = self.side as f64;
        // the column sums: the 1-D weights of a field that varies along y alone
        let columns: Vec<(f64, f64)> = self
            .weights
            .chunks_exact(self.side)
            .enumerate()
            .map(|(j, row)| (j as f64 - (self.side / 2) as f64, row.iter().sum()))
            .collect();
        let transfer = |p: f64| {
            let k = std::f64::consts::TAU / p;
            columns.iter().map(|(j, h)| h * (k * j).cos()).sum::<f64>()
        };
        let off = |p: f64| (transfer(p) - 1.0).abs() - LOSS;
        let (mut p, dp) = (100.0 * l, 0.01 * l);
        while p > dp && off(p - dp) <= 0.0 {
            p -= dp;
        }
        // the crossing between p − dp (off) and p (within), by bisection
        let (mut lo, mut hi) = (p - dp, p);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if off(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// The ℓ10 % (px) that a subset of side `subset` (px) and shape-function order `shape_order`
/// (1 to 4) would have if every pixel weighed the same (module docs).
pub fn uniform_subset_l10(subset: usize, shape_order: u8) -> f64 {
    UniformSubset::new(subset, shape_order).l10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_reproduce_the_polynomials_of_their_degree() {
        for (side, order) in [(15, 1), (21, 2), (31, 3), (41, 4), (7, 4)] {
            let s = UniformSubset::new(side, order);
            for a in 0..=i32::from(order) {
                for b in 0..=i32::from(order) - a {
                    let m = s.response(|x, y| x.powi(a) * y.powi(b), 0.0, 0.0);
                    let want = if a == 0 && b == 0 { 1.0 } else { 0.0 };
                    let scale = (side as f64 / 2.0).powi(a + b);
                    assert!(
                        (m - want).abs() < 1e-9 * scale,
                        "{side} px order {order}: x^{a} y^{b} -> {m}"
                    );
                }
            }
        }
        // first order is the plain mean
        let s = UniformSubset::new(9, 1);
        assert!(s.weights.iter().all(|h| (h - 1.0 / 81.0).abs() < 1e-14));
        // a degree above the order is not reproduced: the first-order mean of x² is positive
        let s = UniformSubset::new(15, 1);
        assert!(s.response(|x, _| x * x, 0.0, 0.0) > 1.0);
    }

    #[test]
    fn transfer_is_the_separable_sinc_for_first_order() {
        let s = UniformSubset::new(15, 1);
        let sinc = |k: f64| (7.5 * k).sin() / (15.0 * (0.5 * k).sin());
        for (kx, ky) in [(0.0, 0.2), (0.05, 0.2), (0.3, 0.1), (0.0, 1.0)] {
            let want = if kx == 0.0 {
                sinc(ky)
            } else {
                sinc(kx) * sinc(ky)
            };
            assert!((s.transfer(kx, ky) - want).abs() < 1e-12, "{kx} {ky}");
        }
    }

    #[test]
    fn l10_matches_the_issue_figure_and_the_known_ratios() {
        let l = uniform_subset_l10(17, 1);
        assert!((l - 67.7).abs() < 0.1, "{l}");
        // the discrete sinc sin(πL/p) / (L sin(π/p)) is 0.9 there
        let a = std::f64::consts::PI / l;
        assert!(((17.0 * a).sin() / (17.0 * a.sin()) - 0.9).abs() < 1e-9);
        for s in [11, 21, 41] {
            let r = uniform_subset_l10(s, 1) / s as f64;
            assert!((r - 3.99).abs() < 0.02, "{s}: {r}");
        }
        // second order: the quadratic term absorbs the field's curvature, ℓ10 % about 1.3 L
        for s in [15, 31] {
            let r = uniform_subset_l10(s, 2) / s as f64;
            assert!((1.2..1.35).contains(&r), "{s}: {r}");
        }
        // fourth order, about 0.74 L
        let r = uniform_subset_l10(41, 4) / 41.0;
        assert!((0.7..0.78).contains(&r), "{r}");
        // the 2-D weights at k_x = 0 give the same ratio as the scan reads
        let s = UniformSubset::new(31, 2);
        let p = s.l10();
        assert!((s.transfer(0.0, std::f64::consts::TAU / p) - 0.9).abs() < 1e-9);
    }
}
