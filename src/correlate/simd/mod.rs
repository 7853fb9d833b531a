//! Vector (`f32`-lane) kernels of IC-GN, written once over [`crate::simd::Lanes`]: the
//! per-iteration sums of the first- and second-order shape functions and the lane-packed subset
//! load. They run on the subset's instruction set ([`crate::correlate::subset::Subset::isa`],
//! the fastest this CPU runs unless the options choose one); the quintic and bilinear kernels
//! use the scalar `f64` passes in [`super::icgn`].

pub mod first_order;
pub mod second_order;
