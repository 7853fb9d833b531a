//! What a reviewer asks of a DIC measurement besides the field itself: the noise floor of the
//! setup, measured from still frames of the unloaded specimen ([`noise_floor`]).

pub mod noise_floor;

pub use noise_floor::{measure_noise_floor, noise_floor, NoiseFloor, NoiseStats, PairFields};
