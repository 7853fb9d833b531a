//! Inverse-compositional Gauss–Newton (IC-GN) sub-pixel registration of one subset: the
//! first-order (affine, 6 parameters) and second-order (quadratic, 12 parameters) shape
//! functions. Both minimise the zero-mean normalised sum of squared differences (ZNSSD) with the
//! Hessian of the reference subset, fixed across iterations; the vector passes they call are in
//! [`super::simd`].

pub(crate) mod anderson;
pub mod first_order;
pub mod polynomial;
pub mod second_order;
