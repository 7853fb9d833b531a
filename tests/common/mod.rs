//! Helpers shared by the integration tests, one concept a file; a test binary takes them with
//! `mod common;`, a bench or an example includes the single files it needs with
//! `#[path = "../tests/common/<file>.rs"] mod <file>;`.

pub mod auto_subset;
pub mod cli;
pub mod coverage;
pub mod fields;
pub mod frames;
pub mod lab_capture;
pub mod layers;
pub mod real;
pub mod scratch;
pub mod sidecar;
pub mod threads;
pub mod truth;
pub mod vtk;
