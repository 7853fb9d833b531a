//! Vector (`f32`-lane) kernels of IC-GN, written once over [`crate::simd::Lanes`]: the
//! per-iteration sums of every shape order (first, second, and the polynomials of degree 3
//! and 4) and the lane-packed subset loads of the first two. They run on the subset's
//! instruction set ([`crate::correlate::subset::Subset::isa`], the fastest this CPU runs unless
//! the options choose one); the quintic and bilinear kernels use the scalar `f64` passes in
//! [`super::icgn`].

pub mod first_order;
pub(crate) mod polynomial;
pub(crate) mod second_order;
