//! The pipeline every entry point feeds: frames and fixes in arrival order, through the fix
//! gate (`fix_gate`) and the bearing chain to the estimator, outputs out (`engine`).

pub mod engine;
pub mod fix_gate;
