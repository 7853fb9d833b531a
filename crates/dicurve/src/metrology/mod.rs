//! What a reviewer asks of a DIC measurement besides the field itself: the noise floor of the
//! setup, measured from still frames of the unloaded specimen ([`noise_floor`]), and the
//! spatial resolution, noise and metrological efficiency of the settings, measured on a star
//! ([`resolution`], with the linear-filter model of a subset, [`uniform_subset`]), the measurement specification table that states them with the hardware
//! and the settings ([`specification`]), and the pseudo-strain that out-of-plane motion puts into
//! a front view ([`out_of_plane`]), and the subset and strain window a frame calls for
//! ([`settings_advice`]).

pub mod noise_floor;
pub(crate) mod out_of_plane;
pub mod resolution;
pub mod settings_advice;
pub(crate) mod specification;
pub(crate) mod uniform_subset;

pub use noise_floor::{
    measure_noise_floor, noise_floor, noise_map, NoiseFloor, NoiseStats, PairFields,
};
pub use resolution::{measure_star, uniform_subset_l10, Resolution, StarMeasurement};
