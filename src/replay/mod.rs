//! `sonorient replay`: the whole chain on a recording made elsewhere, a WAV of frames,
//! its start time and an NMEA log of the ship (this module), or a recording of the live
//! inputs made by `sonorient record` (`recording`). Both feed the pipeline every command
//! feeds (fix gate, bearing chain, estimator), so they compute what the daemon would.

pub mod recording;

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::base::time::format_rfc3339_ns;
use crate::bearing::{Bearing, BearingStats, StageTimes};
use crate::config::Config;
use crate::formats::nmea::read::NmeaStats;
use crate::orientation::{Estimate, PairingStats};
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
    pub pairing: PairingStats,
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
        fixes: report.fixes,
        pairs: report.estimate.pairs,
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
            fixes,
            pairs: pipeline
                .pairing_stats()
                .per_frequency
                .iter()
                .map(|f| f.pairs)
                .sum(),
        })?;
    let data = collect.then(|| ReportData {
        source: input.wav.display().to_string(),
        start_ns: input.start_ns,
        update_s: config.bearing.update_s,
        bearing_origin_m: config.bearing_origin_m(),
        frequencies_hz: config.bearing.frequencies_hz.clone(),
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

/// One line per frequency's estimate, for the summaries.
pub fn frequency_lines(e: &Estimate) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for f in &e.per_frequency {
        let _ = writeln!(
            s,
            "  {:>7.1} Hz  alpha {:+8.2} deg  lag {:>5.1} s (k = {})  eta {:.3}  Delta {:.3} deg  {} pairs",
            f.frequency_hz, f.orientation_deg, f.lag_s, f.lag_updates, f.eta, f.delta_deg, f.pairs
        );
    }
    s
}

/// A summary a person reads.
pub fn summary(report: &ReplayReport) -> String {
    use std::fmt::Write;
    let e = &report.estimate;
    let r = &report.recording;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "recording  {} ({}, {} ch, {} Hz, {:.1} s from {})",
        r.wav.display(),
        r.format,
        r.channels,
        r.sample_rate_hz,
        r.duration_s,
        r.start_utc
    );
    let _ = writeln!(
        s,
        "data       {} frames, {} bearings, {} fixes ({} NMEA lines), {} pairs",
        report.frames, report.bearings, report.fixes, report.nmea.lines, e.pairs
    );
    let _ = writeln!(
        s,
        "orientation {:+.2} deg (u = {:+.4}, v = {:+.4}), {}",
        e.orientation_deg, e.u, e.v, e.combination
    );
    let _ = writeln!(
        s,
        "            mean lag {:.2} s, mean eta {:.3}, mean Delta {:.3} deg",
        e.lag_s, e.eta, e.delta_deg
    );
    let p = &report.pairing;
    let tied: u64 = p.per_frequency.iter().map(|f| f.cells_tied).sum();
    let without: u64 = p
        .per_frequency
        .iter()
        .map(|f| f.cells_without_bearing)
        .sum();
    let n = &report.nmea;
    let _ = writeln!(
        s,
        "skipped    {} NMEA lines (bad checksum {}, unparsable {}), {} fixes out of order or \
         duplicate, {} frames; {} cells tied between two bearings, {} without a bearing",
        n.bad_checksum + n.unparsable + n.no_date + n.invalid_quality,
        n.bad_checksum,
        n.unparsable,
        report.fix_gate.backwards + p.fixes_out_of_order + p.fixes_duplicate + p.fixes_invalid,
        report.bearing_stats.frames_dropped,
        tied,
        without
    );
    let _ = writeln!(s, "per frequency:");
    s.push_str(&frequency_lines(e));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::fix::Fix;
    use crate::formats::nmea::write::{gga_sentence, rmc_sentence};
    use crate::simulate::{simulate, Scenario};

    /// The WAV replay judges fixes as the daemon does: a GPS jump (5 km in half a second,
    /// far beyond `live.max_ship_speed_mps`) and a repeated time are refused by the fix
    /// gate and never reach the estimator, so the estimate is the one of the clean log.
    #[test]
    fn the_fix_gate_keeps_glitches_of_the_log_from_the_estimate() {
        let config = Config::default();
        let scenario = Scenario {
            duration_s: 60.0,
            ..Scenario::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let sim = simulate(&config, &scenario, dir.path()).unwrap();
        let input = ReplayInput {
            wav: sim.frames_path.clone(),
            start_ns: sim.truth.start_ns,
            gps: sim.track_path.clone(),
        };
        let clean = replay(&config, &input, &mut |_, _| {}).unwrap();
        assert_eq!(clean.fix_gate.accepted, clean.fixes as u64);
        assert_eq!((clean.fix_gate.speed, clean.fix_gate.backwards), (0, 0));

        // 5 km north of the array (1 deg of latitude is about 111 km) between two fixes,
        // and a second fix at the time of the first.
        let first = crate::formats::nmea::read::read_nmea_file(&sim.track_path)
            .unwrap()
            .fixes[0];
        let jump = Fix {
            timestamp_ns: sim.truth.start_ns + 30_500_000_000,
            latitude_deg: config.array.latitude_deg + 5000.0 / 111_000.0,
            longitude_deg: config.array.longitude_deg,
            ..first
        };
        let repeat = Fix {
            longitude_deg: first.longitude_deg + 1e-5,
            ..first
        };
        let mut log = std::fs::read_to_string(&sim.track_path).unwrap();
        for f in [jump, repeat] {
            log.push_str(&format!("{}\r\n{}\r\n", rmc_sentence(&f), gga_sentence(&f)));
        }
        std::fs::write(&sim.track_path, log).unwrap();
        let glitched = replay(&config, &input, &mut |_, _| {}).unwrap();
        assert_eq!(glitched.fixes, clean.fixes + 2);
        assert_eq!(
            (glitched.fix_gate.speed, glitched.fix_gate.backwards),
            (1, 1)
        );
        assert_eq!(glitched.fix_gate.accepted, clean.fix_gate.accepted);
        assert_eq!(glitched.estimate, clean.estimate);
    }
}
