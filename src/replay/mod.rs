//! `sonorient replay`: the whole chain on a recording made elsewhere, a WAV of frames,
//! its start time and an NMEA log of the ship (this module), or a recording of the live
//! inputs made by `sonorient record` (`recording`). Both feed the pipeline every command
//! feeds (fix gate, bearing chain, estimator), so they compute what the daemon would.
//! With an AIS log (`traffic`), ships of opportunity instead: lines found, not
//! configured, tied to the ships and fitted by the traffic estimator.

pub mod recording;
pub mod traffic;

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::base::time::format_rfc3339_ns;
use crate::bearing::{Bearing, BearingStats, StageTimes};
use crate::config::Config;
use crate::formats::nmea::read::NmeaStats;
use crate::orientation::{Estimate, EstimatorStats};
use crate::pipeline::{FixFilterStats, Pipeline, PipelineOptions, Refine, Sink};
use crate::report::{BearingPoint, ReportData, SurfaceGrid};
use crate::sources::drive;
use crate::sources::wav_nmea::WavNmeaSource;

pub use crate::sources::wav_nmea::{ReplayError, ReplayInput};

/// The outcome of a replay: the final estimate and how the data flowed.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    #[serde(flatten)]
    pub estimate: Estimate,
    pub bearings: u64,
    pub frames: u64,
    pub fixes: usize,
    pub recording: RecordingInfo,
    pub nmea: NmeaStats,
    pub bearing_stats: BearingStats,
    /// The fix gate's counts (the log's fixes, sorted by time, as the daemon judges them).
    pub fix_gate: FixFilterStats,
    pub pairing: EstimatorStats,
    pub timing: ReplayTiming,
}

/// Where the replay's time went (`sonorient bench`).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ReplayTiming {
    /// Reading and decoding the WAV (on its own thread, overlapping the rest).
    pub read_ns: u64,
    pub stages: StageTimes,
    /// Fixes and bearings into the estimator, and the estimate.
    pub estimator_ns: u64,
    /// Of which the estimate at the end of the run (one refit over every bearing).
    pub final_estimate_ns: u64,
    pub wall_ns: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct RecordingInfo {
    pub wav: PathBuf,
    pub format: String,
    pub channels: usize,
    pub sample_rate_hz: f64,
    pub samples_per_channel: u64,
    pub start_utc: String,
    pub duration_s: f64,
}

/// Replays a recording; `progress(done, total)` is called with samples per channel.
pub fn replay(
    config: &Config,
    input: &ReplayInput,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<ReplayReport, ReplayError> {
    replay_inner(config, input, progress, false).map(|(report, _)| report)
}

/// [`replay`], also collecting what `--report` draws (every bearing, the track, the
/// surfaces).
pub fn replay_for_report(
    config: &Config,
    input: &ReplayInput,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(ReplayReport, ReportData), ReplayError> {
    let (report, data) = replay_inner(config, input, progress, true)?;
    let data = data.ok_or_else(|| ReplayError::NoPairs {
        wav: input.wav.clone(),
        gps: input.gps.clone(),
        bearings: report.bearings,
        fixes: report.fix_gate.accepted,
        pairs: report.estimate.pairs,
        reason: "the replay kept no report data".to_string(),
    })?;
    Ok((report, data))
}

/// What the WAV replay keeps of the outputs: for `--report`, every bearing and the
/// fixes the gate let through.
#[derive(Default)]
struct ReportSink {
    bearings: Vec<BearingPoint>,
    track: Vec<LocalFix>,
}

impl Sink for ReportSink {
    fn bearing(&mut self, _frequency_index: u32, bearing: &Bearing) {
        self.bearings.push(BearingPoint::from(bearing));
    }
    fn accepted_fix(&mut self, fix: &LocalFix) {
        self.track.push(*fix);
    }
}

fn replay_inner(
    config: &Config,
    input: &ReplayInput,
    progress: &mut dyn FnMut(u64, u64),
    collect: bool,
) -> Result<(ReplayReport, Option<ReportData>), ReplayError> {
    let mut source = WavNmeaSource::open(config, input)?;
    // Only the end state is reported: refine once, at the end.
    let options = PipelineOptions {
        refine: Refine::AtEnd,
        journal: false,
    };
    let mut pipeline = Pipeline::new(config, options)?;
    let mut kept = ReportSink::default();
    let mut discard = crate::pipeline::Discard;
    let sink: &mut dyn Sink = if collect { &mut kept } else { &mut discard };
    let started = Instant::now();
    let driven = drive(&mut source, &mut pipeline, sink, progress)?;
    let wall_ns = crate::sources::ns_since(started);
    let stages = pipeline.stage_times();
    let chain = stages.spectrum_ns + stages.covariance_ns + stages.music_ns;
    let timing = ReplayTiming {
        read_ns: source.read_ns(),
        stages,
        estimator_ns: driven.pipeline_ns.saturating_sub(chain),
        final_estimate_ns: driven.finish_ns,
        wall_ns,
    };
    let bearing_stats = pipeline.bearing_stats().cloned().unwrap_or_default();
    let fixes = source.fixes().len();
    let estimate = pipeline
        .estimate()
        .cloned()
        .ok_or_else(|| ReplayError::NoPairs {
            wav: input.wav.clone(),
            gps: input.gps.clone(),
            bearings: bearing_stats.bearings,
            fixes: pipeline.counts().fixes,
            pairs: pipeline.pairing_stats().inputs,
            reason: pipeline.no_estimate_reason(),
        })?;
    let data = collect.then(|| ReportData {
        source: input.wav.display().to_string(),
        start_ns: input.start_ns,
        update_s: config.bearing.update_s,
        bearing_origin_m: config.bearing_origin_m(),
        frequencies_hz: config.bearing.frequencies_hz.to_vec(),
        track: std::mem::take(&mut kept.track),
        bearings: std::mem::take(&mut kept.bearings),
        estimate: estimate.clone(),
        surfaces: SurfaceGrid::of_estimator(pipeline.estimator(), config.bearing.update_s),
        fitted: crate::report::fitted_of(pipeline.estimator()),
    });
    let (fs, total) = (source.sample_rate_hz(), source.samples_per_channel());
    let report = ReplayReport {
        estimate,
        bearings: bearing_stats.bearings,
        frames: source.frames(),
        fixes,
        recording: RecordingInfo {
            wav: input.wav.clone(),
            format: source.format().to_string(),
            channels: source.channels(),
            sample_rate_hz: fs,
            samples_per_channel: total,
            start_utc: format_rfc3339_ns(input.start_ns),
            duration_s: total as f64 / fs,
        },
        nmea: *source.nmea_stats(),
        bearing_stats,
        fix_gate: *pipeline.fix_gate_stats(),
        pairing: pipeline.pairing_stats().clone(),
        timing,
    };
    Ok((report, data))
}

#[cfg(test)]
mod bit_exact_tests;
