//! What every frame meets before its chain, in one place for the pipeline and the traffic
//! driver: its publisher's sequence (gaps and restarts counted), and a refusal counted by
//! reason and logged throttled per reason.

use std::time::Instant;

use super::driver::FrameRejection;
use super::sequence::{SequenceEvent, SequenceTracker, Throttle};
use super::sink::Counts;
use crate::base::events;
use crate::bearing::FrameError;

impl FrameRejection {
    /// The reason a chain's refusal is counted under.
    pub fn of(e: &FrameError) -> FrameRejection {
        match e {
            FrameError::Channels { .. } => FrameRejection::Channels,
            FrameError::SampleRate { .. } => FrameRejection::SampleRate,
            FrameError::NonFinite { .. } => FrameRejection::NonFinite,
            FrameError::Length { .. } | FrameError::SubarrayNotHeld { .. } => {
                FrameRejection::Malformed
            }
        }
    }
}

/// See the module documentation.
#[derive(Debug, Default)]
pub struct FrameIntake {
    sequences: SequenceTracker,
    warnings: [Throttle; 5],
}

impl FrameIntake {
    /// The sequence of a frame from `publisher`: true if the stream restarted.
    pub fn observe_sequence(
        &mut self,
        counts: &mut Counts,
        publisher: u128,
        sequence: u64,
    ) -> bool {
        match self.sequences.observe(publisher, sequence) {
            SequenceEvent::InOrder => false,
            SequenceEvent::Gap(n) => {
                counts.sequence_gaps += n;
                tracing::debug!(event = events::SEQUENCE_GAP, lost = n, sequence);
                false
            }
            SequenceEvent::Restart => {
                counts.stream_restarts += 1;
                tracing::info!(
                    event = events::STREAM_RESTART,
                    sequence,
                    "frame stream restarted (new or restarted publisher)"
                );
                true
            }
        }
    }

    /// A frame refused for `reason`: counted, and logged at most every
    /// `sequence::WARN_EVERY` per reason with the count since.
    pub fn reject(
        &mut self,
        counts: &mut Counts,
        reason: FrameRejection,
        sequence: u64,
        timestamp_ns: i64,
        detail: &str,
    ) {
        match reason {
            FrameRejection::Channels => counts.frames_rejected_channels += 1,
            FrameRejection::SampleRate => counts.frames_rejected_sample_rate += 1,
            FrameRejection::NonFinite => counts.frames_rejected_non_finite += 1,
            FrameRejection::Empty => counts.frames_rejected_empty += 1,
            FrameRejection::Malformed => counts.frames_rejected_malformed += 1,
        }
        if let Some(count) = self.warnings[reason.index()].hit(Instant::now()) {
            tracing::warn!(
                event = events::FRAME_REJECTED,
                reason = reason.name(),
                count,
                sequence,
                timestamp_ns,
                detail,
                "frames rejected ({count} since the last report of this reason)"
            );
        }
    }
}

/// The chain of a stream at `rate_hz` in `chain` (built for `chain_rate_hz`): built at the
/// first frame, and again when a restarted stream comes at another rate; the error's text
/// when `build` refuses the rate (the frame is then refused for its sample rate).
pub fn set_up_chain<C, E: std::fmt::Display>(
    chain: &mut Option<C>,
    chain_rate_hz: &mut f64,
    rate_hz: f64,
    restarted: bool,
    what: &'static str,
    build: impl FnOnce(f64) -> Result<C, E>,
) -> Result<(), String> {
    if chain.is_some() && !(restarted && *chain_rate_hz != rate_hz) {
        return Ok(());
    }
    let built = build(rate_hz).map_err(|e| e.to_string())?;
    tracing::info!(
        event = events::STREAM_RATE,
        sample_rate_hz = rate_hz,
        chain = what,
        "{what} set up"
    );
    *chain = Some(built);
    *chain_rate_hz = rate_hz;
    Ok(())
}
