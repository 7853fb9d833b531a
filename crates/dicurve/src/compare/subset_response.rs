//! What one subset measures of a known displacement field: the model a levelled FE profile is
//! built from ([`super::levelling`]).
//!
//! Linearised about the solution, IC-GN with a shape function of total degree N fits the true
//! displacement over the subset by that polynomial in weighted least squares, each pixel
//! weighing `f_y²` for v (`f_x²` for u; `f` the standardised, pre-filtered reference, the
//! gradients its Gauss–Newton matrix is built from; the small `f_x f_y` coupling between u and v
//! is left out), and reports the constant term: `v̂ = e₀ᵀ (VᵀWV)⁻¹ VᵀW v` with V the monomials
//! `ξᵃ ηᵇ` (`a + b ≤ N`, offsets scaled by L/2) of the subset's pixels and `W = diag(f_y²)`.
//! Excluded pixels (saturated, masked, plain) weigh nothing, as in the correlation.
//!
//! - [`SubsetModel::Uniform`] takes every weight equal ([`UniformSubset`]): the filter of an
//!   average pattern, with no image needed.
//! - [`SubsetModel::Reference`] takes the reference frame's own gradients: it reproduces the
//!   pattern-specific part of the filter (a subset whose texture sits on one side of a steep
//!   change reads more of that side), which on a sharp boundary layer moves a measured peak by
//!   1–3 % from seed to seed of the speckle (`tests/fe_levelling.rs`). Where the weighted fit
//!   is singular (a subset without texture) the uniform model stands in.

use crate::correlate::PreparedReference;
use crate::metrology::uniform_subset::UniformSubset;
use nalgebra::{DMatrix, DVector};

/// Which subset weights a levelled profile models.
#[derive(Clone, Copy, Debug)]
pub enum SubsetModel<'a> {
    /// Every pixel weighs the same.
    Uniform,
    /// The weights of this reference frame's gradients (module docs).
    Reference(&'a PreparedReference),
}

/// The subset responses of one order, computed once per side and reused.
pub struct Responder<'a> {
    model: SubsetModel<'a>,
    order: u8,
    uniform: Vec<UniformSubset>,
}

impl<'a> Responder<'a> {
    /// A responder for shape-function order `order` (1 to 4).
    pub fn new(model: SubsetModel<'a>, order: u8) -> Self {
        Responder {
            model,
            order: order.max(1),
            uniform: Vec::new(),
        }
    }

    /// What a subset of odd side `side` centred on pixel (x, y) measures, (u, v) px, of a field
    /// whose displacement at a pixel is `f(x, y)` (module docs).
    pub fn response(
        &mut self,
        f: &impl Fn(f64, f64) -> [f64; 2],
        x: usize,
        y: usize,
        side: usize,
    ) -> [f64; 2] {
        if let SubsetModel::Reference(r) = self.model {
            let v = weighted(r, f, x, y, side, self.order);
            if v[0].is_finite() && v[1].is_finite() {
                return v;
            }
        }
        let m = match self.uniform.iter().position(|m| m.side() == side) {
            Some(i) => &self.uniform[i],
            None => {
                self.uniform.push(UniformSubset::new(side, self.order));
                &self.uniform[self.uniform.len() - 1]
            }
        };
        [
            m.response(|x, y| f(x, y)[0], x as f64, y as f64),
            m.response(|x, y| f(x, y)[1], x as f64, y as f64),
        ]
    }
}

/// The linearised Gauss–Newton solution's constant terms (module docs); NaN when the subset
/// leaves the frame or its normal matrix is singular.
fn weighted(
    r: &PreparedReference,
    f: &impl Fn(f64, f64) -> [f64; 2],
    x: usize,
    y: usize,
    side: usize,
    order: u8,
) -> [f64; 2] {
    let (w, h) = r.size();
    let half = side / 2;
    if x < half || y < half || x + half >= w || y + half >= h {
        return [f64::NAN; 2];
    }
    let (gx, gy) = r.gradients();
    let excluded = r.exclusions();
    let degree = i32::from(order);
    let monomials: Vec<(i32, i32)> = (0..=degree)
        .flat_map(|t| (0..=t).map(move |b| (t - b, b)))
        .collect();
    let m = monomials.len();
    let n = 2 * m;
    let scale = (side as f64 / 2.0).max(1.0);
    let mut normal = DMatrix::<f64>::zeros(n, n);
    let mut rhs = DVector::<f64>::zeros(n);
    let mut jac = vec![0.0; n];
    for py in y - half..=y + half {
        for px in x - half..=x + half {
            let k = py * w + px;
            if excluded.is_some_and(|e| e[k] != 0) {
                continue;
            }
            let (fx, fy) = (f64::from(gx[k]), f64::from(gy[k]));
            if fx == 0.0 && fy == 0.0 {
                continue;
            }
            let (xi, eta) = (
                (px as f64 - x as f64) / scale,
                (py as f64 - y as f64) / scale,
            );
            for (c, &(a, b)) in monomials.iter().enumerate() {
                let mono = xi.powi(a) * eta.powi(b);
                jac[c] = fx * mono;
                jac[m + c] = fy * mono;
            }
            let [u, v] = f(px as f64, py as f64);
            let target = fx * u + fy * v;
            for i in 0..n {
                rhs[i] += jac[i] * target;
                for j in 0..=i {
                    normal[(i, j)] += jac[i] * jac[j];
                }
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            normal[(j, i)] = normal[(i, j)];
        }
    }
    match normal.cholesky() {
        Some(c) => {
            let p = c.solve(&rhs);
            [p[0], p[m]]
        }
        None => [f64::NAN; 2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correlate::CorrelateOptions;
    use crate::synth::{Deformation, SpeckleParams, SpecklePattern};

    #[test]
    fn weighted_response_reproduces_polynomials_and_differs_from_uniform_on_a_kink() {
        let p =
            SpecklePattern::random(&SpeckleParams::default(), [-10.0, -10.0, 90.0, 90.0]).unwrap();
        let img = crate::synth::render(&p, &Deformation::translation(0.0, 0.0), 80, 80, 2).unwrap();
        let prep = PreparedReference::new(&img, &CorrelateOptions::default(), None).unwrap();
        let mut weighted = Responder::new(SubsetModel::Reference(&prep), 1);
        let mut uniform = Responder::new(SubsetModel::Uniform, 1);
        // an affine field is measured exactly by both
        let affine = |x: f64, y: f64| [-0.1 + 0.02 * y, 0.3 + 0.01 * x - 0.02 * y];
        for (x, y) in [(20, 20), (40, 33), (60, 58)] {
            let want = affine(x as f64, y as f64);
            for got in [
                weighted.response(&affine, x, y, 15),
                uniform.response(&affine, x, y, 15),
            ] {
                for c in 0..2 {
                    assert!((got[c] - want[c]).abs() < 1e-9, "{got:?} {want:?}");
                }
            }
        }
        // a kink in v: the two models read it differently, the weighted one by the pattern
        let kink = |_: f64, y: f64| [0.0, 0.05 * (y - 40.0).max(0.0)];
        let diffs: Vec<f64> = (20..60)
            .step_by(7)
            .map(|x| weighted.response(&kink, x, 40, 15)[1] - uniform.response(&kink, x, 40, 15)[1])
            .collect();
        assert!(diffs.iter().any(|d| d.abs() > 1e-3), "{diffs:?}");
        assert!(diffs.iter().all(|d| d.abs() < 0.05), "{diffs:?}");
        // outside the frame the uniform model stands in
        let a = weighted.response(&affine, 3, 40, 15);
        assert!((a[1] - affine(3.0, 40.0)[1]).abs() < 1e-9);
    }
}
