//! The driver: frames and fixes in arrival order (domain values: a [`FrameInput`] with its
//! publisher and sequence, a [`Fix`]) through the frame checks, the fix gate and the
//! bearing chain to the estimator; bearings and refined estimates out through a
//! [`Sink`]. Every command feeds it (the daemon, both replays, the bench, the demo), so
//! that what is computed does not depend on where the inputs come from. No I/O of its
//! own: the journal is a sink ([`Sink::journal`]).

use std::time::Instant;

use super::fix_gate::{FixFilter, FixFilterStats, FixRejection};
use super::intake::{set_up_chain, FrameIntake};
use super::sequence::Throttle;
use super::sink::{Arrival, Counts, FrameInput, Sink};
use crate::base::events;
use crate::base::fix::Fix;
use crate::base::frame::FrameView;
use crate::base::geo::EnuFrame;
use crate::bearing::{Bearing, BearingProcessor, BearingStats, StageTimes};
use crate::config::Config;
use crate::orientation::{Estimate, Estimator, EstimatorStats, JournalRecord, OrientationError};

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
    pub(super) fn index(self) -> usize {
        self as usize
    }
    pub(super) fn name(self) -> &'static str {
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

/// When the estimate is refined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Refine {
    /// After every input that formed pairs, published at once (the daemon, the
    /// recording replay, the bench).
    #[default]
    AfterNewPairs,
    /// Once, at [`Pipeline::finish`] (the WAV replay: only the end state is reported).
    AtEnd,
}

/// How a pipeline runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct PipelineOptions {
    pub refine: Refine,
    /// Hand every new pair to [`Sink::new_pairs`] (the daemon's journal).
    pub journal: bool,
}

/// The frame checks the bearing chain does not make, on the frame as received.
pub fn check_frame(frame: &FrameView, channels: usize) -> Result<(), FrameRejection> {
    if frame.samples.is_empty() || frame.channels == 0 || frame.samples_per_channel == 0 {
        return Err(FrameRejection::Empty);
    }
    if frame.held_channels().is_none() {
        return Err(FrameRejection::Malformed);
    }
    if frame.channels != channels {
        return Err(FrameRejection::Channels);
    }
    if !(frame.sample_rate_hz.is_finite() && frame.sample_rate_hz > 0.0) {
        return Err(FrameRejection::SampleRate);
    }
    Ok(())
}

/// The pipeline of one config: its chain, estimator and counters.
pub struct Pipeline {
    config: Config,
    options: PipelineOptions,
    processor: Option<BearingProcessor>,
    /// The sample rate `processor` was built for.
    stream_rate_hz: f64,
    estimator: Box<dyn Estimator + Send>,
    /// The estimate of the last refinement.
    latest: Option<Estimate>,
    fixes: FixFilter,
    intake: FrameIntake,
    counts: Counts,
    newest_ns: i64,
    estimate_sequence: u64,
    fix_warnings: [Throttle; 5],
    bearings: Vec<Bearing>,
    /// The estimator's journal records since the last input, for the sink.
    journal: Vec<JournalRecord>,
    /// The accepted fix nearest the array, metres (infinite before the first): a track
    /// hundreds of km away is a wrong array position, not a short run.
    nearest_fix_m: f64,
    /// What the journal already held at a restart (issue 11 item 12).
    resumed: ResumeHorizon,
    duplicate_warning: Throttle,
}

/// The newest inputs the journal held at a restart: a fix at or before `fix_ns`, or a
/// bearing at or before its frequency's `bearing_ns`, is the same run fed again (a
/// replayed source, a recorder played twice) and is skipped and counted, not added twice.
#[derive(Debug, Clone, Default)]
struct ResumeHorizon {
    fix_ns: Option<i64>,
    bearing_ns: Vec<Option<i64>>,
}

impl ResumeHorizon {
    fn see_fix(&mut self, t: i64) {
        self.fix_ns = Some(self.fix_ns.map_or(t, |n| n.max(t)));
    }

    fn see_bearing(&mut self, frequency_index: usize, t: i64) {
        if self.bearing_ns.len() <= frequency_index {
            self.bearing_ns.resize(frequency_index + 1, None);
        }
        let slot = &mut self.bearing_ns[frequency_index];
        *slot = Some(slot.map_or(t, |n| n.max(t)));
    }

    fn see(&mut self, record: &JournalRecord) {
        use crate::orientation::journal_record::{PaperRecord, SineRecord};
        match record {
            JournalRecord::Paper(PaperRecord::Pair(p)) => {
                self.see_fix(p.pair.fix_time_ns);
                self.see_bearing(p.frequency_index, p.pair.bearing_time_ns);
            }
            JournalRecord::Paper(PaperRecord::Fix(f)) | JournalRecord::Sine(SineRecord::Fix(f)) => {
                self.see_fix(f.timestamp_ns)
            }
            JournalRecord::Paper(PaperRecord::Bearing {
                frequency_index,
                t_ns,
                ..
            }) => self.see_bearing(*frequency_index, *t_ns),
            JournalRecord::Sine(SineRecord::Bearing(b)) => {
                self.see_bearing(b.frequency_index, b.t_ns)
            }
            _ => {}
        }
    }

    fn fix_is_duplicate(&self, t: i64) -> bool {
        self.fix_ns.is_some_and(|n| t <= n)
    }

    fn bearing_is_duplicate(&self, frequency_index: usize, t: i64) -> bool {
        self.bearing_ns
            .get(frequency_index)
            .copied()
            .flatten()
            .is_some_and(|n| t <= n)
    }
}

impl Pipeline {
    /// A fresh pipeline of `config`.
    pub fn new(config: &Config, options: PipelineOptions) -> Result<Pipeline, OrientationError> {
        Pipeline::resume(config, options, std::iter::empty())
    }

    /// A pipeline continuing a run: the journal's `records` re-applied to the estimator
    /// in their order (each method restores exactly its own state); records outside the
    /// config are skipped and counted.
    pub fn resume<'r>(
        config: &Config,
        options: PipelineOptions,
        records: impl IntoIterator<Item = &'r JournalRecord>,
    ) -> Result<Pipeline, OrientationError> {
        // The estimator calls of the restart, in one place.
        let mut estimator = crate::orientation::from_config(config)?;
        // One refit at the end, when the reading thread's core is free.
        estimator.set_parallel_refit(options.refine == Refine::AtEnd);
        let mut refused = 0u64;
        let mut resumed = ResumeHorizon::default();
        for record in records {
            resumed.see(record);
            if estimator.restore(record).is_err() {
                refused += 1;
            }
        }
        if refused > 0 {
            tracing::warn!(
                event = events::JOURNAL_RECORDS_REFUSED,
                refused,
                "journal records outside the config were skipped"
            );
        }
        // Records made from here on go to the journal.
        if options.journal {
            estimator.start_journal();
        }
        let origin = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
        let counts = Counts {
            pairs: estimator.input_count(),
            ..Default::default()
        };
        Ok(Pipeline {
            config: config.clone(),
            options,
            processor: None,
            stream_rate_hz: 0.0,
            estimator,
            latest: None,
            fixes: FixFilter::new(
                origin,
                config.live.max_ship_speed_mps,
                config.orientation.gps_sigma_m,
            ),
            intake: FrameIntake::default(),
            counts,
            newest_ns: 0,
            estimate_sequence: 0,
            fix_warnings: Default::default(),
            bearings: Vec::with_capacity(2 * config.bearing.frequencies_hz.len()),
            journal: Vec::new(),
            nearest_fix_m: f64::INFINITY,
            resumed,
            duplicate_warning: Throttle::default(),
        })
    }

    /// One input, whatever its kind.
    pub fn on_arrival(&mut self, arrival: &Arrival, sink: &mut dyn Sink) {
        match arrival {
            Arrival::Frame(frame) => self.on_frame(frame, sink),
            Arrival::MalformedFrame {
                publisher,
                sequence,
                timestamp_ns,
            } => self.on_malformed_frame(*publisher, *sequence, *timestamp_ns),
            Arrival::Fix(fix) => self.on_fix(fix, sink),
            Arrival::MalformedFix(fix) => {
                let reason = self.fixes.refuse_malformed();
                self.reject_fix(reason, fix);
            }
        }
    }

    /// Why there is no estimate yet, in words an operator can act on (issue 11, item 13:
    /// "the recording is shorter than a few updates or the track misses it" was said
    /// whatever the cause).
    pub fn no_estimate_reason(&self) -> String {
        let c = &self.counts;
        let g = self.fixes.stats();
        if c.bearings == 0 {
            return format!(
                "no bearing was computed ({} frames accepted, {} refused): the frames are \
                 shorter than one update (bearing.update_s) or were refused",
                c.frames,
                c.frames_rejected()
            );
        }
        if c.fixes == 0 {
            return format!(
                "no fix passed the fix gate ({} refused: quality {}, out of range {}, \
                 backwards {}, too fast {})",
                c.fixes_rejected(),
                g.quality,
                g.range,
                g.backwards,
                g.speed
            );
        }
        if self.nearest_fix_m > 100e3 {
            return format!(
                "the track comes no nearer than {:.0} km to the array: check \
                 array.latitude_deg and array.longitude_deg against the track",
                self.nearest_fix_m / 1e3
            );
        }
        let inputs = self.estimator.input_count();
        if inputs == 0 {
            return "the track never meets the bearings at a lag the config allows: check \
                    --start, the clocks and orientation.lag_window_s (sine) or \
                    lag_min_updates .. lag_max_updates (paper)"
                .to_string();
        }
        format!(
            "{inputs} inputs reached the {:?} estimator but no frequency's fit has a \
             solution: the bearings do not move along the track (a ship holding station, \
             a remembering factor near 1), or eta falls outside orientation.eta_min .. \
             eta_max",
            self.estimator.method()
        )
    }

    /// The counters.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Hands the counters to `sink`.
    pub fn report_counts(&self, sink: &mut dyn Sink) {
        sink.counts(&self.counts);
    }

    /// The estimate of the last refinement (not computed again here).
    pub fn estimate(&self) -> Option<&Estimate> {
        self.latest.as_ref()
    }

    /// Refines the estimate now and hands it to `sink`, if there is one.
    pub fn publish_estimate(&mut self, sink: &mut dyn Sink) {
        self.estimator.estimate_into(&mut self.latest);
        // The refinement may refit (sine): its inputs are those counted.
        self.counts.pairs = self.estimator.input_count();
        self.hand_estimate(sink);
        // The sine fit journals its refits: they are its state.
        self.journal_records(sink);
    }

    /// Hands the estimate of the estimator's current state to `sink`, refitting nothing: a
    /// continued run publishes its estimate at once, for late subscribers (a refit here
    /// would be one the uninterrupted run never made).
    pub fn publish_current_estimate(&mut self, sink: &mut dyn Sink) {
        self.estimator.current_estimate_into(&mut self.latest);
        self.hand_estimate(sink);
    }

    fn hand_estimate(&mut self, sink: &mut dyn Sink) {
        if let Some(e) = self.latest.as_ref() {
            self.estimate_sequence += 1;
            sink.estimate(e, self.newest_ns, self.estimate_sequence);
        }
    }

    /// The estimator's new journal records to `sink` (when the pipeline journals), in
    /// their order, before the estimate they lead to.
    fn journal_records(&mut self, sink: &mut dyn Sink) {
        if !self.options.journal {
            return;
        }
        self.journal.clear();
        let journal = &mut self.journal;
        self.estimator.drain_journal(&mut |r| journal.push(*r));
        if !self.journal.is_empty() {
            sink.journal(&self.journal);
        }
    }

    fn reject_frame(
        &mut self,
        reason: FrameRejection,
        sequence: u64,
        timestamp_ns: i64,
        detail: &str,
    ) {
        self.intake
            .reject(&mut self.counts, reason, sequence, timestamp_ns, detail);
    }

    /// The sequence of a frame from `publisher`: true if the stream restarted.
    fn observe_sequence(&mut self, publisher: u128, sequence: u64) -> bool {
        self.intake
            .observe_sequence(&mut self.counts, publisher, sequence)
    }

    /// A frame the edge could not read: its sequence counts, the frame does not.
    pub fn on_malformed_frame(&mut self, publisher: u128, sequence: u64, timestamp_ns: i64) {
        self.observe_sequence(publisher, sequence);
        self.reject_frame(FrameRejection::Malformed, sequence, timestamp_ns, "header");
    }

    /// One frame: its bearings to `sink`, then (after new pairs) the refined estimate.
    pub fn on_frame(&mut self, frame: &FrameInput, sink: &mut dyn Sink) {
        let view = &frame.view;
        let (sequence, timestamp_ns) = (frame.sequence, view.timestamp_ns);
        let restarted = self.observe_sequence(frame.publisher, sequence);
        if let Err(reason) = check_frame(view, self.config.array.channels) {
            return self.reject_frame(reason, sequence, timestamp_ns, "header");
        }
        let fs = view.sample_rate_hz;
        // The first frame sets the sample rate; a new stream may change it.
        let (array, bearing) = (&self.config.array, &self.config.bearing);
        let built = set_up_chain(
            &mut self.processor,
            &mut self.stream_rate_hz,
            fs,
            restarted,
            "bearing chain",
            |fs| BearingProcessor::new(array, bearing, fs),
        );
        if let Err(detail) = built {
            return self.reject_frame(FrameRejection::SampleRate, sequence, timestamp_ns, &detail);
        }
        let Some(processor) = self.processor.as_mut() else {
            return;
        };
        let discontinuities = processor.stats().discontinuities;
        self.bearings.clear();
        if let Err(e) = processor.process(view, &mut self.bearings) {
            let reason = FrameRejection::of(&e);
            return self.reject_frame(reason, sequence, timestamp_ns, &e.to_string());
        }
        if processor.stats().discontinuities > discontinuities && !restarted {
            self.counts.stream_restarts += 1;
        }
        self.fixes.observe_frame_time(timestamp_ns);
        self.counts.frames += 1;
        self.counts.last_frame_ns = timestamp_ns;
        let mut formed = 0;
        let bearings = std::mem::take(&mut self.bearings);
        for b in &bearings {
            let index = self
                .estimator
                .frequencies_hz()
                .iter()
                .position(|&f| f == b.frequency_hz)
                .unwrap_or(0);
            sink.bearing(index as u32, b);
            self.counts.bearings += 1;
            self.newest_ns = self.newest_ns.max(b.timestamp_ns);
            if self.resumed.bearing_is_duplicate(index, b.timestamp_ns) {
                self.counts.bearings_duplicate += 1;
                self.warn_duplicate("bearing", b.timestamp_ns);
                continue;
            }
            formed += self.estimator.add_bearing(b);
        }
        self.bearings = bearings;
        self.journal_records(sink);
        if formed > 0 {
            self.refined(sink);
        }
    }

    /// An input the journal already held at the restart: counted, logged throttled.
    fn warn_duplicate(&mut self, kind: &'static str, timestamp_ns: i64) {
        if let Some(count) = self.duplicate_warning.hit(Instant::now()) {
            tracing::warn!(
                event = events::INPUT_DUPLICATE,
                kind,
                count,
                timestamp_ns,
                fixes = self.counts.fixes_duplicate,
                bearings = self.counts.bearings_duplicate,
                "inputs not newer than the journal's at the restart skipped (the same run fed \
                 again?): {count} since the last report"
            );
        }
    }

    fn reject_fix(&mut self, reason: FixRejection, fix: &Fix) {
        let c = &mut self.counts;
        match reason {
            FixRejection::Quality => c.fixes_rejected_quality += 1,
            FixRejection::Range => c.fixes_rejected_range += 1,
            FixRejection::Backwards => c.fixes_rejected_backwards += 1,
            FixRejection::Speed => c.fixes_rejected_speed += 1,
            FixRejection::Malformed => c.fixes_rejected_malformed += 1,
        }
        if let Some(count) = self.fix_warnings[fix_index(reason)].hit(Instant::now()) {
            tracing::warn!(
                event = events::FIX_REJECTED,
                reason = ?reason,
                count,
                timestamp_ns = fix.timestamp_ns,
                latitude_deg = fix.latitude_deg,
                longitude_deg = fix.longitude_deg,
                "GPS fixes rejected ({count} since the last report of this reason)"
            );
        }
    }

    /// One GPS fix, through the fix gate; the refined estimate if it formed pairs.
    pub fn on_fix(&mut self, fix: &Fix, sink: &mut dyn Sink) {
        if self.resumed.fix_is_duplicate(fix.timestamp_ns) {
            self.counts.fixes_duplicate += 1;
            return self.warn_duplicate("fix", fix.timestamp_ns);
        }
        let local = match self.fixes.check(fix) {
            Ok(local) => local,
            Err(reason) => return self.reject_fix(reason, fix),
        };
        sink.accepted_fix(&local);
        self.nearest_fix_m = self.nearest_fix_m.min(local.x_m.hypot(local.y_m));
        self.counts.fixes += 1;
        self.counts.last_fix_ns = fix.timestamp_ns;
        self.newest_ns = self.newest_ns.max(fix.timestamp_ns);
        let formed = self.estimator.add_fix(local);
        self.journal_records(sink);
        if formed > 0 {
            self.refined(sink);
        }
    }

    /// New inputs in the estimate (journaled already): the refined estimate, unless
    /// refined at the end.
    fn refined(&mut self, sink: &mut dyn Sink) {
        self.counts.pairs = self.estimator.input_count();
        if self.options.refine == Refine::AfterNewPairs {
            self.publish_estimate(sink);
        }
    }

    /// Ends the stream: the partial window at the end (shorter than an update, no
    /// bearing) is counted in the bearing statistics; under [`Refine::AtEnd`] the estimate
    /// is refined and handed to `sink`.
    pub fn finish(&mut self, sink: &mut dyn Sink) {
        if let Some(p) = self.processor.as_mut() {
            p.finish();
        }
        self.counts.pairs = self.estimator.input_count();
        if self.options.refine == Refine::AtEnd {
            self.publish_estimate(sink);
        }
    }

    /// Time per stage of the bearing chain so far (zero before the first frame).
    pub fn stage_times(&self) -> StageTimes {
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

    /// The fix gate's counters.
    pub fn fix_gate_stats(&self) -> &FixFilterStats {
        self.fixes.stats()
    }

    /// The estimator (its surfaces and predictions, for `replay --report`).
    pub fn estimator(&self) -> &dyn Estimator {
        &*self.estimator
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_checked_by_reason() {
        let samples = vec![0f32; 2048];
        let good = FrameView {
            timestamp_ns: 0,
            sample_rate_hz: 2048.0,
            channels: 8,
            first_channel: 0,
            samples_per_channel: 256,
            samples: &samples,
        };
        assert_eq!(check_frame(&good, 8), Ok(()));
        let short = FrameView {
            samples: &samples[..2047],
            ..good
        };
        assert_eq!(check_frame(&short, 8), Err(FrameRejection::Malformed));
        let none = FrameView {
            samples: &[],
            ..good
        };
        assert_eq!(check_frame(&none, 8), Err(FrameRejection::Empty));
        let no_samples = FrameView {
            samples_per_channel: 0,
            ..good
        };
        assert_eq!(check_frame(&no_samples, 8), Err(FrameRejection::Empty));
        assert_eq!(check_frame(&good, 16), Err(FrameRejection::Channels));
        let nan_rate = FrameView {
            sample_rate_hz: f64::NAN,
            ..good
        };
        assert_eq!(check_frame(&nan_rate, 8), Err(FrameRejection::SampleRate));
        // Overflowing channels x samples is a mismatch, not a panic.
        let huge = FrameView {
            channels: usize::MAX,
            samples_per_channel: usize::MAX,
            ..good
        };
        assert!(check_frame(&huge, 8).is_err());
        // Channels 2..6 of 8 alone are a frame; 6..10 of 8 are not.
        let part = FrameView {
            first_channel: 2,
            samples: &samples[..1024],
            ..good
        };
        assert_eq!(check_frame(&part, 8), Ok(()));
        let past_end = FrameView {
            first_channel: 6,
            ..part
        };
        assert_eq!(check_frame(&past_end, 8), Err(FrameRejection::Malformed));
    }
}
