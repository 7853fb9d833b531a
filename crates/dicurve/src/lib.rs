//! dicurve: digital image correlation and side-view curvature for soft dielectric-elastomer
//! actuators.
//!
//! Front views of a speckled surface give in-plane displacement and Green–Lagrange strain; side
//! views of the bent actuator give its curvature from chord and dome height. Every stage is a
//! plain function on plain data ([`Image`], [`Field`], ...); only [`io`], [`process`](mod@process), [`sweep`],
//! [`demo`] and the command line touch files. [`synth`] renders analytic images with exact
//! ground truth, against which everything is tested.
//!
//! # Two frames, the displacement and strain of every point
//!
//! ```no_run
//! use dicurve::{compute_strain, CorrelateOptions, Correlator, Frame, StrainOptions};
//!
//! fn main() -> dicurve::Result<()> {
//!     let (reference, deformed) = (Frame::open("ref.tif")?, Frame::open("def.tif")?);
//!     let opts = CorrelateOptions::default();
//!     let c = Correlator::new(&reference.image, &opts)?.correlate(&deformed.image)?;
//!     let strain = compute_strain(&c.field, &StrainOptions::default(), opts.subset)?;
//!     for (k, (x, y), p) in c.field.ok_points() {
//!         let (u, v, e_yy, sigma_u) = (p.warp.u, p.warp.v, strain.values[k].eyy, p.sigma_u);
//!         println!("{x} {y} px: u {u:.4} v {v:.4} px, E_yy {e_yy:.2e}, σ_u {sigma_u:.4} px");
//!     }
//!     Ok(())
//! }
//! ```
//!
//! Frames come from files ([`Frame::open`]), from a file's bytes in memory
//! ([`Frame::from_bytes`]) or from a sensor's codes ([`Image::from_codes`]); the bit depth is
//! detected unless given. A [`Correlator`] prepares the reference once and correlates any number
//! of frames against it, reusing its buffers (`examples/sequence.rs`).
//!
//! # The rest of the pipeline
//!
//! A whole capture folder is handled by [`process::capture`] (frames, manifest, fields from file
//! names) and [`process()`] (DIC on front frames, curvature on side frames, the [`model`] fit,
//! the FE [`compare`]ison, resumable per-frame records, `summary.json` and the [`report`]);
//! [`demo`] synthesises such a folder with known truth. A side view's curvature is
//! [`measure_side_view`]; written outputs are [`output`].

// `!(x > t)` is used on purpose: it is true for NaN, which must fail every such check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![deny(missing_docs)]
// The docs of public items name the internal files that implement them (for maintainers);
// `cargo doc --document-private-items` resolves those links, the public docs show them as text.
#![allow(rustdoc::private_intra_doc_links)]

pub mod compare;
pub mod correlate;
pub mod curvature;
pub mod demo;
mod error;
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
mod serde_nan;
pub mod simd;
pub mod stats;
pub mod strain;
pub mod sweep;
pub mod synth;
pub mod synth_capture;

pub use correlate::{correlate, CorrelateOptions, Correlation, Correlator, Mask, Roi};
pub use curvature::{measure_side_view, Curvature, CurvatureOptions};
pub use error::{Error, Result};
pub use field::{Field, Grid, Point, Status, Warp};
pub use image::{DepthOverride, Frame, FrameInfo, Image};
pub use io::read_frame;
pub use process::{process, ProcessOptions, RunSummary};
pub use strain::{compute_strain, StrainField, StrainMeasure, StrainOptions, StrainStatus};

/// The README's Rust examples, compiled as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;

/// The library page's Rust examples, compiled as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/library.md")]
pub struct LibraryDoctests;
