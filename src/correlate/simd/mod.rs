//! Vector (`f32`-lane) passes of IC-GN: the per-iteration sums of the first- and second-order
//! shape functions and the lane-packed subset load, chosen at run time when the CPU has the
//! instruction set ([`first_order::available`]); otherwise the scalar passes in
//! [`super::icgn`] run.

pub mod first_order;
pub mod second_order;
