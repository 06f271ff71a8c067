//! The base layer: what every other part of sonorient uses and nothing here imports from
//! above: the time base, geodesy, frames of samples and GPS fixes.

pub mod angle;
pub mod fix;
pub mod frame;
pub mod geo;
pub mod time;
