//! Pictures: axis ticks, log-log charts, strain and status maps as PNG, and the bitmap font
//! they label with.

pub mod axis;
pub mod chart;
pub mod font;
pub mod statusmap;
pub mod strainmap;
