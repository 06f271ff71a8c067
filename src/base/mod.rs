//! The base layer: what every other part of sonorient uses and nothing here imports from
//! above: the time base, angles, geodesy, frames of samples, GPS fixes, the small statistics
//! the estimators share and the names of the telemetry events.

pub mod angle;
pub mod events;
pub mod fix;
pub mod frame;
pub mod geo;
pub mod gps_noise;
pub mod stats;
pub mod time;
