//! The traffic driver: what `pipeline::Pipeline` is for a configured tonal list, for
//! ships of opportunity. Frames (the same checks and counts as the pipeline's) through
//! the line chain (`lines`), positions and statics from AIS and fixes of a ship with its
//! own GPS into the fleet, the traffic estimate refined every [`ESTIMATE_EVERY_S`] of the
//! acquisition clock while bearings come; outputs through a [`TrafficSink`]. The daemon
//! and `replay --ais` both feed it, so what is computed does not depend on where the
//! inputs come from. No I/O of its own.

use std::time::Instant;

use serde::Serialize;

use super::{TrafficEstimate, TrafficEstimator, TrafficStats};
use crate::base::events;
use crate::base::fix::Fix;
use crate::config::Config;
use crate::formats::ais::{AisClass, AisPosition, AisStatic};
use crate::lines::{LineBearing, LineBearings};
use crate::orientation::{HistoryRecord, JournalRecord, OrientationError, TrafficRecord};
use crate::pipeline::intake::set_up_chain;
use crate::pipeline::{
    check_frame, Counts, FixRejection, FrameInput, FrameIntake, FrameRejection, Refine, Throttle,
};
use crate::ships::{velocity_from_sog_cog, Refusal, ShipClass};

/// Acquisition-clock seconds between refinements of the estimate while bearings come (a
/// refit of every ship's fit costs milliseconds; the estimate moves over minutes).
pub const ESTIMATE_EVERY_S: f64 = 10.0;
/// Acquisition-clock seconds between the published estimates the journal keeps as the
/// history (and at every pass ended, and at the stop): a year of traffic is some 50 MB.
pub const HISTORY_EVERY_S: f64 = 60.0;

/// Where the traffic driver's outputs go; every method has a default that drops it.
pub trait TrafficSink {
    /// A bearing of a line, as soon as its frame is processed.
    fn line_bearing(&mut self, _bearing: &LineBearing) {}
    /// The refined estimate with what stands behind it; `timestamp_ns` is the newest
    /// input's time and `sequence` counts the estimates published.
    fn traffic_estimate(
        &mut self,
        _estimate: &TrafficEstimate,
        _summary: &TrafficSummary,
        _timestamp_ns: i64,
        _sequence: u64,
    ) {
    }
    /// Journal records (ended passes, the published estimates) in order.
    fn traffic_journal(&mut self, _records: &[JournalRecord]) {}
    /// The counters, when the driver is asked for them.
    fn traffic_counts(&mut self, _counts: &Counts) {}
}

/// The counts beside an estimate (the `/traffic` message carries them).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct TrafficSummary {
    pub stats: TrafficStats,
    pub ais: AisCounts,
    /// Ships in the fleet.
    pub ships_heard: usize,
}

fn elapsed_ns(since: Instant) -> u64 {
    u64::try_from(since.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// A sink that drops everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct DiscardTraffic;

impl TrafficSink for DiscardTraffic {}

/// What the driver did with AIS and the journal.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct AisCounts {
    pub positions: u64,
    pub statics: u64,
    /// Positions of MMSI 0 (no ship's: the GPS ship is source 0 of `sonorient/gps`).
    pub positions_mmsi_zero: u64,
    /// Positions the fleet refused (glitch gate, beyond `ais.max_range_m`, fleet full).
    pub positions_refused: u64,
    /// Passes and published estimates restored from the journal at the start.
    pub passes_restored: u64,
    pub history_restored: u64,
    /// Journal records of another method, skipped.
    pub records_refused: u64,
}

/// See the module documentation.
pub struct TrafficDriver {
    config: Config,
    refine: Refine,
    chain: Option<LineBearings>,
    /// The sample rate `chain` was built for.
    stream_rate_hz: f64,
    estimator: TrafficEstimator,
    intake: FrameIntake,
    counts: Counts,
    ais: AisCounts,
    out: Vec<LineBearing>,
    history: Vec<(i64, f64)>,
    journal: Vec<JournalRecord>,
    /// `estimator.stats().passes` when passes were last journaled.
    journaled_passes: u64,
    /// `bearings_fitted` and `passes` at the last refinement, and its acquisition time.
    fitted_at_estimate: u64,
    passes_at_estimate: u64,
    last_estimate_ns: Option<i64>,
    /// The last history record journaled: its time and the passes then.
    last_history: Option<(i64, u64)>,
    estimate_sequence: u64,
    latest: Option<TrafficEstimate>,
    newest_ns: i64,
    fix_warning: Throttle,
    /// Wall time in the line chain and in feeding the estimator, ns (the bench's split).
    chain_ns: u64,
    estimator_ns: u64,
}

impl TrafficDriver {
    /// A fresh driver of `config` (`bearing.frequencies_hz = "auto"`, an `[ais]` table or
    /// its defaults).
    pub fn new(config: &Config) -> Result<TrafficDriver, OrientationError> {
        TrafficDriver::resume(config, std::iter::empty())
    }

    /// A driver continuing a run: the journal's passes restored (its published
    /// estimates counted); records of another method are skipped and counted.
    pub fn resume<'r>(
        config: &Config,
        records: impl IntoIterator<Item = &'r JournalRecord>,
    ) -> Result<TrafficDriver, OrientationError> {
        let mut estimator = TrafficEstimator::from_config(config)?;
        let mut ais = AisCounts::default();
        for record in records {
            match record {
                JournalRecord::Traffic(TrafficRecord::Pass(p)) => {
                    estimator.restore_pass(p);
                    ais.passes_restored += 1;
                }
                JournalRecord::Traffic(TrafficRecord::History(_)) => ais.history_restored += 1,
                _ => ais.records_refused += 1,
            }
        }
        if ais.records_refused > 0 {
            tracing::warn!(
                event = events::JOURNAL_RECORDS_REFUSED,
                refused = ais.records_refused,
                "journal records of another method were skipped"
            );
        }
        let journaled_passes = estimator.stats().passes;
        let latest = estimator.estimate();
        Ok(TrafficDriver {
            config: config.clone(),
            refine: Refine::AfterNewPairs,
            chain: None,
            stream_rate_hz: 0.0,
            estimator,
            intake: FrameIntake::default(),
            counts: Counts::default(),
            ais,
            out: Vec::with_capacity(2 * config.bearing.max_lines),
            history: Vec::new(),
            journal: Vec::new(),
            journaled_passes,
            fitted_at_estimate: 0,
            passes_at_estimate: journaled_passes,
            last_estimate_ns: None,
            last_history: None,
            estimate_sequence: 0,
            latest,
            newest_ns: 0,
            fix_warning: Throttle::default(),
            chain_ns: 0,
            estimator_ns: 0,
        })
    }

    /// When the estimate is refined: every [`ESTIMATE_EVERY_S`] while bearings come (the
    /// default, the daemon), or only at [`Self::finish`] (a replay reporting the end).
    pub fn set_refine(&mut self, refine: Refine) {
        self.refine = refine;
    }

    pub fn estimator(&self) -> &TrafficEstimator {
        &self.estimator
    }

    /// The line chain, once the first frame has set the sample rate.
    pub fn chain(&self) -> Option<&LineBearings> {
        self.chain.as_ref()
    }

    /// The estimate last refined (or restored).
    pub fn estimate(&self) -> Option<&TrafficEstimate> {
        self.latest.as_ref()
    }

    /// The counters: frames and fixes as the pipeline counts them; `bearings` the lines'
    /// bearings; `pairs` the bearings given to ships' fits.
    pub fn counts(&self) -> Counts {
        let mut c = self.counts;
        c.pairs = self.estimator.stats().bearings_fitted;
        c
    }

    /// Wall time so far in the line chain and in feeding the estimator (the refinements
    /// not included), ns.
    pub fn frame_times_ns(&self) -> (u64, u64) {
        (self.chain_ns, self.estimator_ns)
    }

    pub fn ais_counts(&self) -> &AisCounts {
        &self.ais
    }

    pub fn summary(&self) -> TrafficSummary {
        TrafficSummary {
            stats: *self.estimator.stats(),
            ais: self.ais,
            ships_heard: self.estimator.fleet().ships().len(),
        }
    }

    pub fn report_counts(&self, sink: &mut dyn TrafficSink) {
        sink.traffic_counts(&self.counts());
    }

    /// One frame: its lines' bearings to `sink`, then (every [`ESTIMATE_EVERY_S`]) the
    /// refined estimate.
    pub fn on_frame(&mut self, frame: &FrameInput, sink: &mut dyn TrafficSink) {
        let view = &frame.view;
        let restarted = self.observe_sequence(frame.publisher, frame.sequence);
        if let Err(reason) = check_frame(view, self.config.array.channels) {
            return self.reject_frame(reason, frame.sequence, view.timestamp_ns, "header");
        }
        let rate = view.sample_rate_hz;
        let (array, bearing) = (&self.config.array, &self.config.bearing);
        let built = set_up_chain(
            &mut self.chain,
            &mut self.stream_rate_hz,
            rate,
            restarted,
            "line chain",
            |fs| LineBearings::new(array, bearing, fs),
        );
        if let Err(detail) = built {
            let (sequence, t) = (frame.sequence, view.timestamp_ns);
            return self.reject_frame(FrameRejection::SampleRate, sequence, t, &detail);
        }
        let Some(chain) = self.chain.as_mut() else {
            return;
        };
        self.out.clear();
        let started = Instant::now();
        let processed = chain.process(view, &mut self.out);
        self.chain_ns += elapsed_ns(started);
        if let Err(e) = processed {
            let reason = FrameRejection::of(&e);
            return self.reject_frame(reason, frame.sequence, view.timestamp_ns, &e.to_string());
        }
        self.counts.frames += 1;
        self.counts.last_frame_ns = view.timestamp_ns;
        self.newest_ns = self.newest_ns.max(view.timestamp_ns);
        let started = Instant::now();
        self.estimator.observe_frame_time(view.timestamp_ns);
        for lb in &self.out {
            sink.line_bearing(lb);
            self.counts.bearings += 1;
            self.history.clear();
            if let Some(line) = chain.lines().find(|l| l.id() == lb.line) {
                let h = line.history().iter().map(|p| (p.time_ns, p.frequency_hz));
                self.history.extend(h);
            }
            self.estimator
                .add_line_bearing(lb.line, &lb.bearing, &self.history);
        }
        self.estimator_ns += elapsed_ns(started);
        self.journal_passes(sink);
        let due = self.refine == Refine::AfterNewPairs
            && self
                .last_estimate_ns
                .is_none_or(|t| view.timestamp_ns - t >= (ESTIMATE_EVERY_S * 1e9) as i64);
        if due && self.changed() {
            self.last_estimate_ns = Some(view.timestamp_ns);
            self.refine(sink, false);
        }
    }

    /// A fix of a ship with its own GPS (`sonorient/gps`, `--gps`).
    pub fn on_fix(&mut self, fix: &Fix) {
        if fix.quality == 0 {
            self.counts.fixes_rejected_quality += 1;
            return self.warn_fix("quality 0 (invalid)", fix);
        }
        match self.estimator.fleet_add_report(ShipClass::Gps, fix, None) {
            Ok(()) => {
                self.counts.fixes += 1;
                self.counts.last_fix_ns = fix.timestamp_ns;
            }
            Err(refusal) => {
                match refusal {
                    Refusal::Gate(FixRejection::Quality) => self.counts.fixes_rejected_quality += 1,
                    Refusal::Gate(FixRejection::Range) | Refusal::Far => {
                        self.counts.fixes_rejected_range += 1
                    }
                    Refusal::Gate(FixRejection::Backwards) => {
                        self.counts.fixes_rejected_backwards += 1
                    }
                    Refusal::Gate(FixRejection::Speed) => self.counts.fixes_rejected_speed += 1,
                    Refusal::Gate(FixRejection::Malformed) | Refusal::Full => {
                        self.counts.fixes_rejected_malformed += 1
                    }
                }
                self.warn_fix("refused by the fleet's gate", fix);
            }
        }
    }

    /// A fix message the edge could not read.
    pub fn on_malformed_fix(&mut self, fix: &Fix) {
        self.counts.fixes_rejected_malformed += 1;
        self.warn_fix("malformed", fix);
    }

    /// A frame message the edge could not read: its sequence counts, the frame does not.
    pub fn on_malformed_frame(&mut self, publisher: u128, sequence: u64, timestamp_ns: i64) {
        self.observe_sequence(publisher, sequence);
        self.reject_frame(FrameRejection::Malformed, sequence, timestamp_ns, "header");
    }

    /// An AIS position report (MMSI 0 is no ship's, and is counted and left).
    pub fn on_ais_position(&mut self, p: &AisPosition) {
        if p.mmsi == 0 {
            self.ais.positions_mmsi_zero += 1;
            return;
        }
        let class = match p.class {
            AisClass::A => ShipClass::A,
            AisClass::B => ShipClass::B,
            AisClass::LongRange => ShipClass::LongRange,
        };
        let fix = Fix {
            timestamp_ns: p.timestamp_ns,
            latitude_deg: p.latitude_deg,
            longitude_deg: p.longitude_deg,
            quality: 1,
            hdop: f32::NAN,
            source_id: p.mmsi,
        };
        let velocity = p
            .sog_knots
            .zip(p.cog_deg)
            .map(|(sog, cog)| velocity_from_sog_cog(sog, cog));
        self.ais.positions += 1;
        if self
            .estimator
            .fleet_add_report(class, &fix, velocity)
            .is_err()
        {
            self.ais.positions_refused += 1;
        }
    }

    pub fn on_ais_static(&mut self, s: &AisStatic) {
        self.ais.statics += 1;
        self.estimator
            .add_static(s.mmsi, s.name.as_deref(), s.dimensions_m);
    }

    /// The estimate as it stands now, refined if anything changed since the last one.
    pub fn finish(&mut self, sink: &mut dyn TrafficSink) {
        self.journal_passes(sink);
        if self.changed() || self.latest.is_none() {
            self.refine(sink, false);
        }
    }

    /// A clean stop: every fit going on ends into its pass (journaled), then the estimate
    /// of the passes alone is published, so that the restarted daemon starts from it.
    pub fn stop(&mut self, sink: &mut dyn TrafficSink) {
        self.estimator.end_all_fits();
        self.journal_passes(sink);
        self.refine(sink, true);
    }

    /// A continued run's estimate, for late subscribers (nothing if none).
    pub fn publish_current_estimate(&mut self, sink: &mut dyn TrafficSink) {
        let summary = self.summary();
        if let Some(e) = &self.latest {
            self.estimate_sequence += 1;
            sink.traffic_estimate(e, &summary, self.newest_ns, self.estimate_sequence);
        }
    }

    /// Whether anything the estimate rests on changed since it was last refined.
    fn changed(&self) -> bool {
        let s = self.estimator.stats();
        s.bearings_fitted != self.fitted_at_estimate || s.passes != self.passes_at_estimate
    }

    /// Refines and publishes the estimate; `always_journal`: into the journal's history
    /// whatever the time since the last (the stop).
    fn refine(&mut self, sink: &mut dyn TrafficSink, always_journal: bool) {
        let s = *self.estimator.stats();
        self.fitted_at_estimate = s.bearings_fitted;
        self.passes_at_estimate = s.passes;
        let Some(e) = self.estimator.estimate() else {
            return;
        };
        self.estimate_sequence += 1;
        let journal = always_journal
            || self.last_history.is_none_or(|(t, passes)| {
                passes != s.passes || self.newest_ns - t >= (HISTORY_EVERY_S * 1e9) as i64
            });
        if journal {
            self.last_history = Some((self.newest_ns, s.passes));
            self.journal_history(sink, &e);
        }
        sink.traffic_estimate(&e, &self.summary(), self.newest_ns, self.estimate_sequence);
        self.latest = Some(e);
    }

    fn journal_history(&self, sink: &mut dyn TrafficSink, e: &TrafficEstimate) {
        let record = JournalRecord::Traffic(TrafficRecord::History(HistoryRecord {
            t_ns: self.newest_ns,
            orientation_deg: e.orientation_deg,
            ci95_deg: e.ci95_deg,
            lag_s: e.lag_s,
            ships_used: e.ships_used as u32,
            passes: e.passes as u32,
            change: e.change.is_some(),
        }));
        sink.traffic_journal(&[record]);
    }

    /// Passes ended since the last call, to the journal (and said: a pass is an event an
    /// operator follows).
    fn journal_passes(&mut self, sink: &mut dyn TrafficSink) {
        let passes = self.estimator.stats().passes;
        if passes == self.journaled_passes {
            return;
        }
        self.journal.clear();
        for p in self.estimator.pass_records_since(self.journaled_passes) {
            tracing::info!(
                event = events::TRAFFIC_PASS_ENDED,
                mmsi = p.mmsi,
                orientation_deg = p.orientation_deg,
                sigma_deg = p.sigma_deg,
                lag_s = p.lag_s,
                duration_s = (p.last_ns - p.first_ns) as f64 * 1e-9,
                "a ship's pass ended"
            );
            self.journal
                .push(JournalRecord::Traffic(TrafficRecord::Pass(p)));
        }
        self.journaled_passes = passes;
        sink.traffic_journal(&self.journal);
    }

    fn observe_sequence(&mut self, publisher: u128, sequence: u64) -> bool {
        self.intake
            .observe_sequence(&mut self.counts, publisher, sequence)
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

    fn warn_fix(&mut self, why: &'static str, fix: &Fix) {
        if let Some(count) = self.fix_warning.hit(Instant::now()) {
            tracing::warn!(
                event = events::FIX_REJECTED,
                why,
                timestamp_ns = fix.timestamp_ns,
                count,
                "GPS fixes rejected ({count} since the last report)"
            );
        }
    }
}
