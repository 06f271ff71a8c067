//! `sonorient replay --recording DIR`: a recording (`record::source`) fed to the
//! pipeline as the daemon runs it, so that the bearings and the estimate are the
//! daemon's to the bit. Everything is checked before the first input, and a
//! disagreement names the file: a missing chunk, a manifest key, a row of the index, a
//! chunk shorter than the index.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::bearing::{Bearing, BearingStats};
use crate::config::Config;
use crate::formats::nmea::read::NmeaStats;
use crate::orientation::{Estimate, EstimatorStats};
use crate::pipeline::{Counts, Pipeline, PipelineOptions, Sink};
use crate::record::manifest::Manifest;
use crate::record::source::RecordingSource;
use crate::record::RecordingError;
use crate::report::{BearingPoint, ReportData, SurfaceGrid};
use crate::sources::drive;
use crate::wire::SonorientBearing;

#[derive(Debug, Clone, Default)]
pub struct RecordingReplayOptions {
    /// Write every bearing here, one JSON object a line, as the daemon published it.
    pub bearings: Option<PathBuf>,
}

/// The outcome: the fields of the file replay's report where they apply.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingReplayReport {
    #[serde(flatten)]
    pub estimate: Estimate,
    pub bearings: u64,
    /// Frames fed to the pipeline (every row of frames.csv, skipped ones included).
    pub frames: u64,
    /// Fixes fed to the pipeline.
    pub fixes: u64,
    pub recording: RecordingSummary,
    /// The pipeline's counters, as the daemon's status carries them.
    /// The pipeline's counters, as the daemon's status carries them.
    pub ingest: Counts,
    pub bearing_stats: Option<BearingStats>,
    pub pairing: EstimatorStats,
    /// Only when the fixes came from fixes.nmea.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nmea: Option<NmeaStats>,
    /// Every bearing, in the order computed.
    #[serde(skip)]
    pub bearing_track: Vec<SonorientBearing>,
    /// Where the time went (`sonorient bench --recording`); `estimator_ns` is everything
    /// the pipeline did besides the bearing chain (checks, fix gate, estimator).
    pub timing: crate::replay::ReplayTiming,
}

#[derive(Debug, Clone, Serialize)]
pub struct RecordingSummary {
    pub dir: PathBuf,
    pub format: String,
    pub complete: bool,
    pub chunks: usize,
    pub channels: Vec<u32>,
    pub sample_rates_hz: Vec<f64>,
    pub samples_per_channel: u64,
    pub start_utc: String,
    pub duration_s: f64,
    pub frames_lost: u64,
    pub frames_skipped: u64,
    /// `fixes.csv` (exact), or `fixes.nmea` (rounded, arrival order rebuilt from times).
    pub fixes_from: String,
}

/// A line of the `--bearings` file: the published bearing (serde_json prints floats
/// shortest round-trip, so `xi` parses back to the same bits).
#[derive(Debug, Serialize)]
struct BearingLine {
    timestamp_ns: i64,
    frequency_index: u32,
    frequency_hz: f64,
    xi: f64,
    peak_over_floor_db: f32,
    eigen_ratio_db: f32,
    snapshots: u32,
}

impl From<&SonorientBearing> for BearingLine {
    fn from(b: &SonorientBearing) -> Self {
        BearingLine {
            timestamp_ns: b.timestamp_ns,
            frequency_index: b.frequency_index,
            frequency_hz: b.frequency_hz,
            xi: b.xi,
            peak_over_floor_db: b.peak_over_floor_db,
            eigen_ratio_db: b.eigen_ratio_db,
            snapshots: b.snapshots,
        }
    }
}

/// Replays the recording in `dir`; `progress(frames_done, frames_total)`.
pub fn replay_recording(
    config: &Config,
    dir: &Path,
    options: &RecordingReplayOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RecordingReplayReport, RecordingError> {
    replay_inner(config, dir, options, progress, false).map(|(report, _)| report)
}

/// [`replay_recording`], also collecting what `--report` draws: the fixes the fix gate
/// accepted (in the local frame), every bearing and the estimator's surfaces.
pub fn replay_recording_for_report(
    config: &Config,
    dir: &Path,
    options: &RecordingReplayOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(RecordingReplayReport, ReportData), RecordingError> {
    let (report, data) = replay_inner(config, dir, options, progress, true)?;
    let data = data.ok_or_else(|| RecordingError::NoPairs {
        dir: dir.to_path_buf(),
        frames: report.ingest.frames,
        bearings: report.bearings,
        fixes: report.ingest.fixes,
        pairs: report.ingest.pairs,
        reason: "the replay kept no report data".to_string(),
    })?;
    Ok((report, data))
}

/// What the recording replay keeps of the outputs: every bearing as the daemon published
/// it (and into the `--bearings` file), and for `--report` the fixes the gate let through.
struct RecordingSink {
    bearings_out: Option<(PathBuf, BufWriter<std::fs::File>)>,
    /// The first write error; the file's later lines are not written.
    write_error: Option<RecordingError>,
    bearing_track: Vec<SonorientBearing>,
    accepted: Option<Vec<LocalFix>>,
}

impl RecordingSink {
    fn write(&mut self, b: &SonorientBearing) -> Result<(), RecordingError> {
        if let Some((path, file)) = self.bearings_out.as_mut() {
            let line = serde_json::to_string(&BearingLine::from(b))
                .map_err(|e| RecordingError::io(path, "write it")(e.into()))?;
            writeln!(file, "{line}").map_err(RecordingError::io(path, "write it"))?;
        }
        Ok(())
    }
}

impl Sink for RecordingSink {
    fn bearing(&mut self, frequency_index: u32, bearing: &Bearing) {
        let b = SonorientBearing::new(frequency_index, bearing);
        if self.write_error.is_none() {
            if let Err(e) = self.write(&b) {
                self.write_error = Some(e);
            }
        }
        self.bearing_track.push(b);
    }
    fn accepted_fix(&mut self, fix: &LocalFix) {
        if let Some(a) = self.accepted.as_mut() {
            a.push(*fix);
        }
    }
}

fn replay_inner(
    config: &Config,
    dir: &Path,
    options: &RecordingReplayOptions,
    progress: &mut dyn FnMut(u64, u64),
    collect: bool,
) -> Result<(RecordingReplayReport, Option<ReportData>), RecordingError> {
    let mut source = RecordingSource::open(config, dir)?;
    let bearings_out = match &options.bearings {
        Some(path) => Some((
            path.clone(),
            BufWriter::new(
                std::fs::File::create(path).map_err(RecordingError::io(path, "create it"))?,
            ),
        )),
        None => None,
    };
    let mut sink = RecordingSink {
        bearings_out,
        write_error: None,
        bearing_track: Vec::new(),
        accepted: collect.then(Vec::new),
    };
    // As the daemon runs it (without a journal: nothing to continue, nothing to keep).
    let mut pipeline = Pipeline::new(config, PipelineOptions::default())?;
    let started = Instant::now();
    let driven = drive(&mut source, &mut pipeline, &mut sink, progress)?;
    if let Some(e) = sink.write_error.take() {
        return Err(e);
    }
    if let Some((path, file)) = sink.bearings_out.as_mut() {
        file.flush().map_err(RecordingError::io(path, "write it"))?;
    }
    let stages = pipeline.stage_times();
    let chain = stages.spectrum_ns + stages.covariance_ns + stages.music_ns;
    let timing = crate::replay::ReplayTiming {
        read_ns: source.read_ns(),
        stages,
        estimator_ns: driven.pipeline_ns.saturating_sub(chain),
        final_estimate_ns: driven.finish_ns,
        wall_ns: crate::sources::ns_since(started),
    };

    let counts = pipeline.counts();
    let estimate = pipeline
        .estimate()
        .cloned()
        .ok_or_else(|| RecordingError::NoPairs {
            dir: dir.to_path_buf(),
            frames: counts.frames,
            bearings: counts.bearings,
            fixes: counts.fixes,
            pairs: counts.pairs,
            reason: pipeline.no_estimate_reason(),
        })?;
    let manifest = source.manifest();
    let data = sink.accepted.take().map(|track| ReportData {
        source: dir.display().to_string(),
        start_ns: manifest
            .chunks
            .first()
            .map(|c| c.first_sample_ns)
            .or_else(|| track.first().map(|f| f.timestamp_ns))
            .unwrap_or(0),
        update_s: config.bearing.update_s,
        bearing_origin_m: config.bearing_origin_m(),
        frequencies_hz: config.bearing.frequencies_hz.to_vec(),
        bearings: track_points(&sink.bearing_track),
        track,
        estimate: estimate.clone(),
        surfaces: SurfaceGrid::of_estimator(pipeline.estimator(), config.bearing.update_s),
        fitted: crate::report::fitted_of(pipeline.estimator()),
    });
    let summary = summarise(dir, manifest, source.fixes_from().to_string());
    let report = RecordingReplayReport {
        estimate,
        bearings: counts.bearings,
        frames: source.frames(),
        fixes: source.fixes(),
        recording: summary,
        ingest: counts,
        bearing_stats: pipeline.bearing_stats().cloned(),
        timing,
        pairing: pipeline.pairing_stats().clone(),
        nmea: source.nmea_stats().cloned(),
        bearing_track: sink.bearing_track,
    };
    Ok((report, data))
}

fn track_points(bearings: &[SonorientBearing]) -> Vec<BearingPoint> {
    bearings
        .iter()
        .map(|b| BearingPoint {
            timestamp_ns: b.timestamp_ns,
            frequency_hz: b.frequency_hz,
            xi: b.xi,
        })
        .collect()
}

fn summarise(dir: &Path, m: &Manifest, fixes_from: String) -> RecordingSummary {
    let mut channels: Vec<u32> = m.chunks.iter().map(|c| c.channels).collect();
    channels.dedup();
    let mut sample_rates_hz: Vec<f64> = m.chunks.iter().map(|c| c.sample_rate_hz).collect();
    sample_rates_hz.dedup();
    let duration_s = m
        .chunks
        .iter()
        .map(|c| c.samples as f64 / c.sample_rate_hz)
        .sum();
    RecordingSummary {
        dir: dir.to_path_buf(),
        format: "32-bit float WAV chunks".into(),
        complete: m.complete,
        chunks: m.chunks.len(),
        channels,
        sample_rates_hz,
        samples_per_channel: m.samples(),
        start_utc: m
            .chunks
            .first()
            .map(|c| c.first_sample_utc.clone())
            .unwrap_or_default(),
        duration_s,
        frames_lost: m.counts.frames_lost,
        frames_skipped: m.counts.frames_skipped,
        fixes_from,
    }
}
