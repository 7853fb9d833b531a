//! What a reviewer asks of a DIC measurement besides the field itself: the noise floor of the
//! setup, measured from still frames of the unloaded specimen ([`noise_floor`]), and the
//! spatial resolution, noise and metrological efficiency of the settings, measured on a star
//! ([`resolution`]).

pub mod noise_floor;
pub mod resolution;

pub use noise_floor::{measure_noise_floor, noise_floor, NoiseFloor, NoiseStats, PairFields};
pub use resolution::{measure_star, uniform_subset_l10, Resolution, StarMeasurement};
