//! The daemon's engine, free of any transport: frames (a `SonorientFrameHeader` and its
//! `&[f32]` payload, with the publisher's id) and `SonorientGpsFix` values in, bearings
//! and refined estimates out, with the sequence tracking, the frame checks, the counters
//! and the throttled warnings of the live daemon. The ingest thread feeds it from
//! iceoryx2; `sonorient replay --recording` feeds it from a recording, so that both run
//! the very same code and give the same bits.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use super::fix_gate::{FixFilter, FixRejection};
use crate::base::frame::FrameView;
use crate::base::geo::EnuFrame;
use crate::bearing::{Bearing, BearingProcessor, BearingStats, FrameError};
use crate::config::Config;
use crate::live::journal::{Journal, JournalError, JournalLoad};
use crate::orientation::{Estimator, EstimatorStats, OrientationError};
use crate::wire::{
    SonorientBearing, SonorientFrameHeader, SonorientGpsFix, SonorientOrientation, SonorientStatus,
    LAYOUT_VERSION,
};

/// A repeated warning is logged at most this often (with the count since the last one).
pub const WARN_EVERY: Duration = Duration::from_secs(10);

/// What the engine gives the publishing task.
#[derive(Debug, Clone, Copy)]
pub enum Output {
    Bearing(SonorientBearing),
    Orientation(SonorientOrientation),
}

/// Why a frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameRejection {
    Channels,
    SampleRate,
    NonFinite,
    Empty,
    /// Header and payload disagree, or an unknown layout_version.
    Malformed,
}

impl FrameRejection {
    fn index(self) -> usize {
        self as usize
    }
    fn name(self) -> &'static str {
        match self {
            FrameRejection::Channels => "channels",
            FrameRejection::SampleRate => "sample_rate",
            FrameRejection::NonFinite => "non_finite",
            FrameRejection::Empty => "empty",
            FrameRejection::Malformed => "malformed",
        }
    }
}

fn fix_index(r: FixRejection) -> usize {
    match r {
        FixRejection::Quality => 0,
        FixRejection::Range => 1,
        FixRejection::Backwards => 2,
        FixRejection::Speed => 3,
        FixRejection::Malformed => 4,
    }
}

/// Logs the first occurrence, then at most every [`WARN_EVERY`] with the count since.
#[derive(Debug, Default, Clone)]
pub(crate) struct Throttle {
    last: Option<Instant>,
    since: u64,
}

impl Throttle {
    /// Some(occurrences since the last log, this one included) when it is time to log.
    pub(crate) fn hit(&mut self, now: Instant) -> Option<u64> {
        self.since += 1;
        if self
            .last
            .is_some_and(|l| now.duration_since(l) < WARN_EVERY)
        {
            return None;
        }
        self.last = Some(now);
        Some(std::mem::take(&mut self.since))
    }
}

/// What a frame's sequence number says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    InOrder,
    /// Frames lost between this and the publisher's previous frame.
    Gap(u64),
    /// A new publisher, or one whose sequence went back (restarted).
    Restart,
}

/// Per-publisher sequence continuity (publishers keyed by iceoryx2's unique id).
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    /// (publisher id, last sequence), the most recent publisher last; a few are kept.
    publishers: VecDeque<(u128, u64)>,
}

impl SequenceTracker {
    const KEPT: usize = 8;

    pub fn observe(&mut self, publisher: u128, sequence: u64) -> SequenceEvent {
        let known = self.publishers.iter().position(|&(p, _)| p == publisher);
        let current = self.publishers.back().map(|&(p, _)| p);
        let event = match known {
            None if current.is_none() => SequenceEvent::InOrder,
            None => SequenceEvent::Restart,
            Some(i) => {
                let last = self.publishers[i].1;
                if current != Some(publisher) || sequence <= last {
                    SequenceEvent::Restart
                } else if sequence - last > 1 {
                    SequenceEvent::Gap(sequence - last - 1)
                } else {
                    SequenceEvent::InOrder
                }
            }
        };
        if let Some(i) = known {
            self.publishers.remove(i);
        }
        self.publishers.push_back((publisher, sequence));
        if self.publishers.len() > Self::KEPT {
            self.publishers.pop_front();
        }
        event
    }
}

/// The header and payload checks the bearing chain does not make.
pub fn check_frame(
    header: &SonorientFrameHeader,
    payload_len: usize,
    channels: usize,
) -> Result<(), FrameRejection> {
    if header.layout_version != LAYOUT_VERSION {
        return Err(FrameRejection::Malformed);
    }
    if payload_len == 0 || header.channels == 0 || header.samples_per_channel == 0 {
        return Err(FrameRejection::Empty);
    }
    let declared = (header.channels as usize).checked_mul(header.samples_per_channel as usize);
    if declared != Some(payload_len) {
        return Err(FrameRejection::Malformed);
    }
    if header.channels as usize != channels {
        return Err(FrameRejection::Channels);
    }
    if !(header.sample_rate_hz.is_finite() && header.sample_rate_hz > 0.0) {
        return Err(FrameRejection::SampleRate);
    }
    Ok(())
}

/// The daemon's engine: the replay chain, its counters and (in the daemon) the journal.
pub struct Engine {
    config: Config,
    processor: Option<BearingProcessor>,
    /// The sample rate `processor` was built for.
    stream_rate_hz: f64,
    estimator: Box<dyn Estimator + Send>,
    /// The estimate of the last [`Engine::orientation`].
    latest: Option<crate::orientation::Estimate>,
    /// A frame brought new pairs since the last refinement.
    refine_pending: bool,
    fixes: FixFilter,
    /// None in a replay: nothing to continue, nothing to keep.
    journal: Option<Journal>,
    sequences: SequenceTracker,
    status: SonorientStatus,
    newest_ns: i64,
    orientation_sequence: u64,
    frame_warnings: [Throttle; 5],
    fix_warnings: [Throttle; 5],
    bearings: Vec<Bearing>,
    journal_failed: bool,
}

impl Engine {
    /// A fresh engine of `config` without a journal (a replay).
    pub fn new(config: &Config) -> Result<Engine, OrientationError> {
        Engine::build(config, None, &JournalLoad::default())
    }

    /// The daemon's engine of `config`, continuing the run in `load` (the journal's
    /// records re-applied to the estimator in their order) and journaling every new one.
    pub fn with_journal(
        config: &Config,
        journal: Journal,
        load: &JournalLoad,
    ) -> Result<Engine, OrientationError> {
        Engine::build(config, Some(journal), load)
    }

    fn build(
        config: &Config,
        journal: Option<Journal>,
        load: &JournalLoad,
    ) -> Result<Engine, OrientationError> {
        let mut estimator = crate::orientation::from_config(config)?;
        let mut refused = 0u64;
        for r in &load.records {
            if estimator.restore(r).is_err() {
                refused += 1;
            }
        }
        if refused > 0 {
            tracing::warn!(
                event = "journal_pairs_refused",
                refused,
                "journal records outside the config were skipped"
            );
        }
        // Records from here on go to the journal (a replay has none to feed).
        if journal.is_some() {
            estimator.start_journal();
        }
        let origin = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
        let status = SonorientStatus {
            layout_version: LAYOUT_VERSION,
            pairs: estimator.input_count(),
            ..Default::default()
        };
        Ok(Engine {
            config: config.clone(),
            processor: None,
            stream_rate_hz: 0.0,
            estimator,
            latest: None,
            refine_pending: false,
            fixes: FixFilter::new(origin, config.live.max_ship_speed_mps),
            journal,
            sequences: SequenceTracker::default(),
            status,
            newest_ns: 0,
            orientation_sequence: 0,
            frame_warnings: Default::default(),
            fix_warnings: Default::default(),
            bearings: Vec::new(),
            journal_failed: false,
        })
    }

    /// The counters (timestamp, state and frame rate are the publisher's to fill).
    pub fn status(&self) -> SonorientStatus {
        self.status
    }

    /// The estimate last published (computed once per refinement, not again here).
    pub fn estimate(&self) -> Option<&crate::orientation::Estimate> {
        self.latest.as_ref()
    }

    /// The current estimate, if any, as published. Nothing is refitted here: a continued
    /// run publishes the estimate of its restored state (a refit at the restart would be
    /// one the uninterrupted run never made, and the sine fit's refits are its state).
    pub fn orientation(&mut self) -> Option<SonorientOrientation> {
        if self.latest.is_none() {
            self.estimator.current_estimate_into(&mut self.latest);
        }
        let e = self.latest.as_ref()?;
        self.orientation_sequence += 1;
        Some(SonorientOrientation::new(
            e,
            self.newest_ns,
            self.orientation_sequence,
        ))
    }

    fn reject_frame(
        &mut self,
        reason: FrameRejection,
        header: &SonorientFrameHeader,
        detail: &str,
    ) {
        let s = &mut self.status;
        match reason {
            FrameRejection::Channels => s.frames_rejected_channels += 1,
            FrameRejection::SampleRate => s.frames_rejected_sample_rate += 1,
            FrameRejection::NonFinite => s.frames_rejected_non_finite += 1,
            FrameRejection::Empty => s.frames_rejected_empty += 1,
            FrameRejection::Malformed => s.frames_rejected_malformed += 1,
        }
        if let Some(count) = self.frame_warnings[reason.index()].hit(Instant::now()) {
            tracing::warn!(
                event = "frame_rejected",
                reason = reason.name(),
                count,
                sequence = header.sequence,
                timestamp_ns = header.timestamp_ns,
                detail,
                "frames rejected ({count} since the last report of this reason)"
            );
        }
    }

    /// One frame, borrowed from its sample; `publisher` identifies the sender: its
    /// bearings, then the refined estimate.
    pub fn on_frame(
        &mut self,
        header: &SonorientFrameHeader,
        payload: &[f32],
        publisher: u128,
        out: &mut Vec<Output>,
    ) {
        self.frame_bearings(header, payload, publisher, out);
        self.refine(out);
    }

    /// One frame's bearings into `out`; the estimate waits for [`Engine::refine`].
    pub fn frame_bearings(
        &mut self,
        header: &SonorientFrameHeader,
        payload: &[f32],
        publisher: u128,
        out: &mut Vec<Output>,
    ) {
        let mut restarted = false;
        match self.sequences.observe(publisher, header.sequence) {
            SequenceEvent::InOrder => {}
            SequenceEvent::Gap(n) => {
                self.status.sequence_gaps += n;
                tracing::debug!(event = "sequence_gap", lost = n, sequence = header.sequence);
            }
            SequenceEvent::Restart => {
                restarted = true;
                self.status.stream_restarts += 1;
                tracing::info!(
                    event = "stream_restart",
                    sequence = header.sequence,
                    "frame stream restarted (new or restarted publisher)"
                );
            }
        }
        if let Err(reason) = check_frame(header, payload.len(), self.config.array.channels) {
            return self.reject_frame(reason, header, "header");
        }
        let fs = header.sample_rate_hz;
        // The first frame sets the sample rate; a new stream may change it.
        let rebuild = match &self.processor {
            None => true,
            Some(_) => restarted && self.stream_rate_hz != fs,
        };
        if rebuild {
            match BearingProcessor::new(&self.config.array, &self.config.bearing, fs) {
                Ok(p) => {
                    tracing::info!(
                        event = "stream_rate",
                        sample_rate_hz = fs,
                        "bearing chain set up"
                    );
                    self.processor = Some(p);
                    self.stream_rate_hz = fs;
                }
                Err(e) => {
                    return self.reject_frame(FrameRejection::SampleRate, header, &e.to_string());
                }
            }
        }
        let Some(processor) = self.processor.as_mut() else {
            return;
        };
        let view = FrameView {
            timestamp_ns: header.timestamp_ns,
            sample_rate_hz: fs,
            channels: header.channels as usize,
            samples_per_channel: header.samples_per_channel as usize,
            samples: payload,
        };
        let discontinuities = processor.stats().discontinuities;
        self.bearings.clear();
        if let Err(e) = processor.process(&view, &mut self.bearings) {
            let reason = match e {
                FrameError::Channels { .. } => FrameRejection::Channels,
                FrameError::SampleRate { .. } => FrameRejection::SampleRate,
                FrameError::NonFinite { .. } => FrameRejection::NonFinite,
                FrameError::Length { .. } => FrameRejection::Malformed,
            };
            return self.reject_frame(reason, header, &e.to_string());
        }
        if processor.stats().discontinuities > discontinuities && !restarted {
            self.status.stream_restarts += 1;
        }
        self.fixes.observe_frame_time(header.timestamp_ns);
        self.status.frames += 1;
        self.status.last_frame_ns = header.timestamp_ns;
        let mut formed = 0;
        let bearings = std::mem::take(&mut self.bearings);
        for b in &bearings {
            let index = self
                .estimator
                .frequencies_hz()
                .iter()
                .position(|&f| f == b.frequency_hz)
                .unwrap_or(0);
            out.push(Output::Bearing(SonorientBearing::new(index as u32, b)));
            self.status.bearings += 1;
            self.newest_ns = self.newest_ns.max(b.timestamp_ns);
            formed += self.estimator.add_bearing(b);
        }
        self.bearings = bearings;
        self.refine_pending |= formed > 0;
        self.journal_records();
    }

    /// The refined estimate after new pairs, if a frame brought any: journal, refit,
    /// publish. Apart from [`Engine::frame_bearings`] so that a caller can publish the
    /// bearings first (a refit of the sine fit takes milliseconds).
    pub fn refine(&mut self, out: &mut Vec<Output>) {
        if std::mem::take(&mut self.refine_pending) {
            self.refined(out);
        }
    }

    /// One GPS fix.
    pub fn on_fix(&mut self, fix: &SonorientGpsFix, out: &mut Vec<Output>) {
        let local = match self.fixes.check(fix) {
            Ok(local) => local,
            Err(reason) => {
                let s = &mut self.status;
                match reason {
                    FixRejection::Quality => s.fixes_rejected_quality += 1,
                    FixRejection::Range => s.fixes_rejected_range += 1,
                    FixRejection::Backwards => s.fixes_rejected_backwards += 1,
                    FixRejection::Speed => s.fixes_rejected_speed += 1,
                    FixRejection::Malformed => s.fixes_rejected_malformed += 1,
                }
                if let Some(count) = self.fix_warnings[fix_index(reason)].hit(Instant::now()) {
                    tracing::warn!(
                        event = "fix_rejected",
                        reason = ?reason,
                        count,
                        timestamp_ns = fix.timestamp_ns,
                        latitude_deg = fix.latitude_deg,
                        longitude_deg = fix.longitude_deg,
                        "GPS fixes rejected ({count} since the last report of this reason)"
                    );
                }
                return;
            }
        };
        self.status.fixes += 1;
        self.status.last_fix_ns = fix.timestamp_ns;
        self.newest_ns = self.newest_ns.max(fix.timestamp_ns);
        if self.estimator.add_fix(local) > 0 {
            self.refined(out);
        }
        self.journal_records();
    }

    /// New inputs in the estimate: publish the refined estimate, journal what it made.
    fn refined(&mut self, out: &mut Vec<Output>) {
        self.status.pairs = self.estimator.input_count();
        self.estimator.estimate_into(&mut self.latest);
        if let Some(o) = self.orientation() {
            out.push(Output::Orientation(o));
        }
        self.journal_records();
    }

    /// The estimator's new journal records (the sine fit's refit too) into the journal,
    /// and into the kernel at once: a daemon killed with -9 keeps everything it took.
    fn journal_records(&mut self) {
        let Some(journal) = self.journal.as_mut() else {
            return;
        };
        self.estimator.drain_journal(&mut |r| journal.append(r));
        self.flush_journal();
    }

    fn flush_journal(&mut self) {
        let Some(journal) = self.journal.as_mut() else {
            return;
        };
        if let Err(e) = journal.flush() {
            if !self.journal_failed {
                tracing::error!(event = "journal_write_failed", error = %e, "pairs are not being journaled");
            }
            self.journal_failed = true;
        }
    }

    /// Writes and syncs the journal (nothing without one).
    pub fn sync_journal(&mut self) -> Result<(), JournalError> {
        match self.journal.as_mut() {
            Some(journal) => journal.sync(),
            None => Ok(()),
        }
    }

    pub fn journal(&self) -> Option<&Journal> {
        self.journal.as_ref()
    }

    /// Ends the stream: the partial window at the end (shorter than an update, no
    /// bearing) is counted in the bearing statistics, as an offline replay counts it.
    pub fn finish(&mut self) {
        if let Some(p) = self.processor.as_mut() {
            p.finish();
        }
    }

    /// Time per stage of the bearing chain so far (zero before the first frame).
    pub fn stage_times(&self) -> crate::bearing::StageTimes {
        self.processor
            .as_ref()
            .map(|p| *p.stage_times())
            .unwrap_or_default()
    }

    /// The bearing chain's counters (of the current stream's sample rate), once a frame
    /// set it up.
    pub fn bearing_stats(&self) -> Option<&BearingStats> {
        self.processor.as_ref().map(|p| p.stats())
    }

    /// The estimator's counters.
    pub fn pairing_stats(&self) -> &EstimatorStats {
        self.estimator.stats()
    }

    /// The estimator (its surfaces, for `replay --report`).
    pub fn estimator(&self) -> &dyn Estimator {
        &*self.estimator
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequences_count_gaps_and_restarts_per_publisher() {
        let mut t = SequenceTracker::default();
        assert_eq!(t.observe(7, 100), SequenceEvent::InOrder);
        assert_eq!(t.observe(7, 101), SequenceEvent::InOrder);
        assert_eq!(t.observe(7, 105), SequenceEvent::Gap(3));
        // Backwards or repeated: the publisher restarted.
        assert_eq!(t.observe(7, 105), SequenceEvent::Restart);
        assert_eq!(t.observe(7, 0), SequenceEvent::Restart);
        assert_eq!(t.observe(7, 1), SequenceEvent::InOrder);
        // A new publisher id, whatever its sequence.
        assert_eq!(t.observe(9, 2), SequenceEvent::Restart);
        assert_eq!(t.observe(9, 4), SequenceEvent::Gap(1));
        // Back to the first publisher: a switch of stream.
        assert_eq!(t.observe(7, 2), SequenceEvent::Restart);
    }

    #[test]
    fn frame_headers_are_checked_by_reason() {
        let good = SonorientFrameHeader {
            channels: 8,
            samples_per_channel: 256,
            sample_rate_hz: 2048.0,
            ..Default::default()
        };
        assert_eq!(check_frame(&good, 2048, 8), Ok(()));
        let bad_layout = SonorientFrameHeader {
            layout_version: 2,
            ..good
        };
        assert_eq!(
            check_frame(&bad_layout, 2048, 8),
            Err(FrameRejection::Malformed)
        );
        assert_eq!(check_frame(&good, 2047, 8), Err(FrameRejection::Malformed));
        assert_eq!(check_frame(&good, 0, 8), Err(FrameRejection::Empty));
        let no_samples = SonorientFrameHeader {
            samples_per_channel: 0,
            ..good
        };
        assert_eq!(
            check_frame(&no_samples, 2048, 8),
            Err(FrameRejection::Empty)
        );
        assert_eq!(check_frame(&good, 2048, 16), Err(FrameRejection::Channels));
        let nan_rate = SonorientFrameHeader {
            sample_rate_hz: f64::NAN,
            ..good
        };
        assert_eq!(
            check_frame(&nan_rate, 2048, 8),
            Err(FrameRejection::SampleRate)
        );
        // Overflowing channels x samples is a mismatch, not a panic.
        let huge = SonorientFrameHeader {
            channels: u32::MAX,
            samples_per_channel: u32::MAX,
            ..good
        };
        assert!(check_frame(&huge, 2048, 8).is_err());
    }

    #[test]
    fn throttle_logs_first_then_every_ten_seconds_with_counts() {
        let mut t = Throttle::default();
        let t0 = Instant::now();
        assert_eq!(t.hit(t0), Some(1));
        assert_eq!(t.hit(t0 + Duration::from_secs(1)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(9)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(10)), Some(3));
        assert_eq!(t.hit(t0 + Duration::from_secs(11)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(25)), Some(2));
    }
}
