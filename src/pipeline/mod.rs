//! The pipeline every entry point feeds (the daemon, both replays, the bench, the demo):
//! frames and fixes in arrival order (`sink`: the inputs and the [`Sink`] the outputs
//! leave through), through the fix gate (`fix_gate`) and the bearing chain to the
//! estimator (`driver`), each frame first through its sequence and refusal counts
//! (`intake`, shared with the traffic driver); sequence continuity and warning throttles
//! (`sequence`) are shared with the recorder. Pure and synchronous: no transport, no files.

pub mod driver;
pub mod fix_gate;
pub mod intake;
pub mod sequence;
pub mod sink;

pub use driver::{check_frame, FrameRejection, Pipeline, PipelineOptions, Refine};
pub use fix_gate::{FixFilter, FixFilterStats, FixRejection};
pub use intake::FrameIntake;
pub use sequence::{SequenceEvent, SequenceTracker, Throttle, WARN_EVERY};
pub use sink::{Arrival, Counts, Discard, FrameInput, Sink};

#[cfg(test)]
mod tests;
