//! Pictures: axis ticks, log-log charts, strain and status maps as PNG, the bitmap font they
//! label with, and thumbnails.

pub mod axis;
pub mod canvas;
pub mod chart;
pub mod font;
pub mod preview;
pub mod statusmap;
pub mod strainmap;
pub mod thumbnail;
