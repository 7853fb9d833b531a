//! Pictures: axis ticks, log-log charts, strain and status maps as PNG, the bitmap font they
//! label with, and thumbnails.

pub(crate) mod axis;
pub(crate) mod canvas;
pub(crate) mod chart;
pub(crate) mod font;
pub mod preview;
pub mod statusmap;
pub mod strainmap;
pub mod thumbnail;
