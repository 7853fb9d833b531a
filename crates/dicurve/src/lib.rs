//! dicurve: digital image correlation and side-view curvature for soft dielectric-elastomer
//! actuators.
//!
//! Front views of a speckled surface give in-plane displacement and Green–Lagrange strain; side
//! views of the bent actuator give its curvature from chord and dome height. Every stage is a
//! plain function on plain data ([`image::Image`], ...); only [`io`], [`process`], [`sweep`],
//! [`demo`] and the binary touch files.
//! [`synth`] renders analytic images with exact ground truth, against which everything is tested.
//!
//! A whole capture folder is handled by [`process::capture`] (frames, manifest, fields from file
//! names) and [`process`] (DIC on front frames, curvature on side frames, the [`model`] fit, the FE
//! [`compare`]ison, resumable per-frame records, `summary.json` and the [`report`]);
//! [`demo`] synthesises such a folder with known truth.

// `!(x > t)` is used on purpose: it is true for NaN, which must fail every such check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![deny(missing_docs)]

pub mod compare;
pub mod correlate;
pub mod curvature;
pub mod demo;
pub mod error;
pub mod field;
pub mod image;
pub mod io;
pub mod metrology;
pub mod model;
pub mod output;
pub mod process;
pub mod render;
pub mod report;
pub mod rng;
pub mod scale;
pub mod simd;
pub mod stats;
pub mod strain;
pub mod sweep;
pub mod synth;
pub mod synth_capture;

pub use error::{Error, Result};

/// The README's Rust examples, compiled as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;

/// The library page's Rust examples, compiled as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/library.md")]
pub struct LibraryDoctests;
