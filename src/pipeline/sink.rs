//! What goes into the pipeline (frames and fixes in arrival order, as domain values) and
//! the one interface its outputs leave through: the daemon publishes them, a replay
//! prints or writes them, the recorder's replay checks them against the daemon's.

use serde::Serialize;

use crate::base::fix::{Fix, LocalFix};
use crate::base::frame::FrameView;
use crate::bearing::Bearing;
use crate::orientation::{Estimate, JournalRecord};

/// A frame as it arrived: its samples and who sent it in which order.
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    pub view: FrameView<'a>,
    /// The publisher's id (iceoryx2's; one constant for a file).
    pub publisher: u128,
    /// The publisher's frame counter (the frame's index for a file).
    pub sequence: u64,
}

/// One input in arrival order.
#[derive(Debug, Clone, Copy)]
pub enum Arrival<'a> {
    Frame(FrameInput<'a>),
    /// A frame message the edge could not read (an unknown layout): its sequence still
    /// counts, the frame is refused as malformed.
    MalformedFrame {
        publisher: u128,
        sequence: u64,
        timestamp_ns: i64,
    },
    Fix(Fix),
    /// A fix message the edge could not read (an unknown layout): refused as malformed.
    MalformedFix(Fix),
}

/// Where the pipeline's outputs go. Every method has a default that drops the output,
/// so a sink implements only what its medium carries.
pub trait Sink {
    /// A bearing, as soon as its frame is processed; `frequency_index` in config order.
    fn bearing(&mut self, _frequency_index: u32, _bearing: &Bearing) {}
    /// A fix the fix gate let through, in the array's local frame (a report's track).
    fn accepted_fix(&mut self, _fix: &LocalFix) {}
    /// The estimate refined after new pairs; `timestamp_ns` is the newest input's time
    /// and `sequence` counts the estimates published.
    fn estimate(&mut self, _estimate: &Estimate, _timestamp_ns: i64, _sequence: u64) {}
    /// The estimator's journal records since the last call, in order (only when the
    /// pipeline journals), before the estimate they lead to: the daemon's journal keeps
    /// them for a restart.
    fn journal(&mut self, _records: &[JournalRecord]) {}
    /// The counters, when the driver asks for them ([`super::Pipeline::report_counts`]).
    fn counts(&mut self, _counts: &Counts) {}
}

/// A sink that drops everything (a benchmark, a replay that reads the end state).
#[derive(Debug, Default, Clone, Copy)]
pub struct Discard;

impl Sink for Discard {}

/// The pipeline's counters (the daemon's status carries them).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// UTC ns of the last frame's first sample and of the last fix accepted; 0 if none.
    pub last_frame_ns: i64,
    pub last_fix_ns: i64,
    /// Frames accepted.
    pub frames: u64,
    pub frames_rejected_channels: u64,
    pub frames_rejected_sample_rate: u64,
    pub frames_rejected_non_finite: u64,
    pub frames_rejected_empty: u64,
    pub frames_rejected_malformed: u64,
    /// Fixes accepted by the fix gate.
    pub fixes: u64,
    pub fixes_rejected_quality: u64,
    pub fixes_rejected_range: u64,
    pub fixes_rejected_backwards: u64,
    pub fixes_rejected_speed: u64,
    pub fixes_rejected_malformed: u64,
    /// Frames lost between sequence numbers of one publisher.
    pub sequence_gaps: u64,
    /// Times the frame stream restarted (a new publisher or a timestamp jump).
    pub stream_restarts: u64,
    pub bearings: u64,
    /// Pairs of this calibration run, restored ones included.
    pub pairs: u64,
    /// Inputs skipped after a restart as not newer than the journal's (the same run fed
    /// again): fixes by time, bearings by time per frequency.
    pub fixes_duplicate: u64,
    pub bearings_duplicate: u64,
}

impl Counts {
    pub fn frames_rejected(&self) -> u64 {
        self.frames_rejected_channels
            + self.frames_rejected_sample_rate
            + self.frames_rejected_non_finite
            + self.frames_rejected_empty
            + self.frames_rejected_malformed
    }

    pub fn fixes_rejected(&self) -> u64 {
        self.fixes_rejected_quality
            + self.fixes_rejected_range
            + self.fixes_rejected_backwards
            + self.fixes_rejected_speed
            + self.fixes_rejected_malformed
    }
}
