//! `sonorient replay --recording DIR`: a recording fed to the daemon's own [`Engine`], so
//! that the bearings and the estimate are the daemon's to the bit. Every frame is rebuilt
//! as it arrived: its header from `frames.csv` (publisher id, sequence, timestamp, rate),
//! its payload read back from its WAV chunk at the recorded boundaries (float samples
//! exactly as received); a frame the recorder could not put into a WAV is fed with its
//! header and a zero payload of the received length, which the engine refuses for the
//! same reason the daemon did. The fixes come from `fixes.csv` in arrival order, each
//! before the frame it preceded.
//!
//! Everything is checked before the engine starts, and a disagreement names the file:
//! a missing chunk, a manifest key, a row of the index, a chunk shorter than the index.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::check::{check, Checked};
use super::index::{Placement, FRAMES_FILE};
use super::manifest::Manifest;
use super::RecordingError;
use crate::base::fix::LocalFix;
use crate::base::geo::EnuFrame;
use crate::bearing::BearingStats;
use crate::config::Config;
use crate::formats::nmea::read::NmeaStats;
use crate::formats::wav::WavFrames;
use crate::orientation::{Estimate, EstimatorStats};
use crate::pipeline::engine::{Engine, Output};
use crate::report::{BearingPoint, ReportData, SurfaceGrid};
use crate::wire::{SonorientBearing, SonorientGpsFix, SonorientStatus};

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
    /// Frames fed to the engine (every row of frames.csv, skipped ones included).
    pub frames: u64,
    /// Fixes fed to the engine.
    pub fixes: u64,
    pub recording: RecordingSummary,
    /// The engine's counters, as the daemon's status carries them.
    pub ingest: IngestCounts,
    pub bearing_stats: Option<BearingStats>,
    pub pairing: EstimatorStats,
    /// Only when the fixes came from fixes.nmea.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nmea: Option<NmeaStats>,
    /// Every bearing, in the order computed.
    #[serde(skip)]
    pub bearing_track: Vec<SonorientBearing>,
    /// Where the time went (`sonorient bench --recording`); `estimator_ns` is everything
    /// the engine did besides the bearing chain (checks, fix filter, estimator).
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

/// The daemon's status counters after the replay.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct IngestCounts {
    pub frames: u64,
    pub frames_rejected_channels: u64,
    pub frames_rejected_sample_rate: u64,
    pub frames_rejected_non_finite: u64,
    pub frames_rejected_empty: u64,
    pub frames_rejected_malformed: u64,
    pub fixes: u64,
    pub fixes_rejected_quality: u64,
    pub fixes_rejected_range: u64,
    pub fixes_rejected_backwards: u64,
    pub fixes_rejected_speed: u64,
    pub fixes_rejected_malformed: u64,
    pub sequence_gaps: u64,
    pub stream_restarts: u64,
    pub bearings: u64,
    pub pairs: u64,
}

impl From<&SonorientStatus> for IngestCounts {
    fn from(s: &SonorientStatus) -> Self {
        IngestCounts {
            frames: s.frames,
            frames_rejected_channels: s.frames_rejected_channels,
            frames_rejected_sample_rate: s.frames_rejected_sample_rate,
            frames_rejected_non_finite: s.frames_rejected_non_finite,
            frames_rejected_empty: s.frames_rejected_empty,
            frames_rejected_malformed: s.frames_rejected_malformed,
            fixes: s.fixes,
            fixes_rejected_quality: s.fixes_rejected_quality,
            fixes_rejected_range: s.fixes_rejected_range,
            fixes_rejected_backwards: s.fixes_rejected_backwards,
            fixes_rejected_speed: s.fixes_rejected_speed,
            fixes_rejected_malformed: s.fixes_rejected_malformed,
            sequence_gaps: s.sequence_gaps,
            stream_restarts: s.stream_restarts,
            bearings: s.bearings,
            pairs: s.pairs,
        }
    }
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

/// [`replay_recording`], also collecting what `--report` draws: the fixes the engine
/// accepted (in the local frame), every bearing and the engine's surfaces.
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
    })?;
    Ok((report, data))
}

fn replay_inner(
    config: &Config,
    dir: &Path,
    options: &RecordingReplayOptions,
    progress: &mut dyn FnMut(u64, u64),
    collect: bool,
) -> Result<(RecordingReplayReport, Option<ReportData>), RecordingError> {
    let checked = check(config, dir)?;
    let mut bearings_out = match &options.bearings {
        Some(path) => Some((
            path.clone(),
            BufWriter::new(
                std::fs::File::create(path).map_err(RecordingError::io(path, "create it"))?,
            ),
        )),
        None => None,
    };
    let Checked {
        manifest,
        rows,
        fixes,
        fixes_from,
        nmea,
    } = checked;

    let mut engine = Engine::new(config)?;
    let mut out = Vec::new();
    let mut track_of_bearings = Vec::new();
    let mut sink = |out: &mut Vec<Output>| -> Result<(), RecordingError> {
        for o in out.drain(..) {
            if let Output::Bearing(b) = o {
                if let Some((path, file)) = bearings_out.as_mut() {
                    let line = serde_json::to_string(&BearingLine::from(&b))
                        .map_err(|e| RecordingError::io(path, "write it")(e.into()))?;
                    writeln!(file, "{line}").map_err(RecordingError::io(path, "write it"))?;
                }
                track_of_bearings.push(b);
            }
        }
        Ok(())
    };
    let total = rows.len() as u64;
    let mut timing = crate::replay::ReplayTiming::default();
    let (started, mut engine_ns) = (Instant::now(), 0u64);
    let mut next_fix = 0;
    // The fixes the engine accepted, in the local frame, for --report.
    let origin = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    let mut accepted: Option<Vec<LocalFix>> = collect.then(Vec::new);
    let mut on_fix = |engine: &mut Engine, fix: &SonorientGpsFix, out: &mut Vec<Output>| {
        let before = engine.status().fixes;
        engine.on_fix(fix, out);
        if let Some(a) = accepted.as_mut().filter(|_| engine.status().fixes > before) {
            let [x_m, y_m, _] = origin.to_enu(fix.latitude_deg, fix.longitude_deg, 0.0);
            a.push(LocalFix {
                timestamp_ns: fix.timestamp_ns,
                x_m,
                y_m,
            });
        }
    };
    let mut chunk: Option<(usize, WavFrames)> = None;
    let mut block = Vec::new();
    let mut zeros = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        while next_fix < fixes.len() && fixes[next_fix].after_frames <= i as u64 {
            let t = Instant::now();
            on_fix(&mut engine, &fixes[next_fix].fix, &mut out);
            engine_ns += t.elapsed().as_nanos() as u64;
            sink(&mut out)?;
            next_fix += 1;
        }
        let spc = row.header.samples_per_channel as usize;
        match row.placement {
            Placement::Chunk(k) => {
                if chunk.as_ref().is_none_or(|(open, _)| *open != k) {
                    chunk = Some((k, WavFrames::open(&dir.join(&manifest.chunks[k].file))?));
                }
                let Some((_, wav)) = chunk.as_mut() else {
                    continue;
                };
                let t = Instant::now();
                let got = wav.read_frame(spc, &mut block)?;
                timing.read_ns += t.elapsed().as_nanos() as u64;
                if got != spc {
                    return Err(RecordingError::Inconsistent {
                        path: dir.join(&manifest.chunks[k].file),
                        message: format!(
                            "ends inside the frame of {FRAMES_FILE} line {}: {got} of its {spc} \
                             samples per channel are there",
                            i + 2
                        ),
                    });
                }
                let t = Instant::now();
                engine.on_frame(&row.header, &block, row.publisher, &mut out);
                engine_ns += t.elapsed().as_nanos() as u64;
            }
            Placement::Skipped(_) => {
                zeros.clear();
                zeros.resize(row.payload_len as usize, 0.0f32);
                engine.on_frame(&row.header, &zeros, row.publisher, &mut out);
            }
        }
        sink(&mut out)?;
        progress(i as u64 + 1, total);
    }
    for f in &fixes[next_fix..] {
        on_fix(&mut engine, &f.fix, &mut out);
        sink(&mut out)?;
    }
    if let Some((path, file)) = bearings_out.as_mut() {
        file.flush().map_err(RecordingError::io(path, "write it"))?;
    }
    engine.finish();
    timing.stages = engine.stage_times();
    let chain = timing.stages.spectrum_ns + timing.stages.covariance_ns + timing.stages.music_ns;
    timing.estimator_ns = engine_ns.saturating_sub(chain);
    timing.wall_ns = started.elapsed().as_nanos() as u64;

    let status = engine.status();
    let estimate = engine
        .estimate()
        .cloned()
        .ok_or_else(|| RecordingError::NoPairs {
            dir: dir.to_path_buf(),
            frames: status.frames,
            bearings: status.bearings,
            fixes: status.fixes,
            pairs: status.pairs,
        })?;
    let data = accepted.map(|track| ReportData {
        source: dir.display().to_string(),
        start_ns: manifest
            .chunks
            .first()
            .map(|c| c.first_sample_ns)
            .or_else(|| track.first().map(|f| f.timestamp_ns))
            .unwrap_or(0),
        update_s: config.bearing.update_s,
        bearing_origin_m: config.bearing_origin_m(),
        frequencies_hz: config.bearing.frequencies_hz.clone(),
        bearings: track_points(&track_of_bearings),
        track,
        estimate: estimate.clone(),
        surfaces: SurfaceGrid::of_estimator(engine.estimator(), config.bearing.update_s),
        fitted: crate::report::fitted_of(engine.estimator()),
    });
    let summary = summarise(dir, &manifest, fixes_from);
    let report = RecordingReplayReport {
        estimate,
        bearings: status.bearings,
        frames: total,
        fixes: fixes.len() as u64,
        recording: summary,
        ingest: IngestCounts::from(&status),
        bearing_stats: engine.bearing_stats().cloned(),
        timing,
        pairing: engine.pairing_stats().clone(),
        nmea,
        bearing_track: track_of_bearings,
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

/// A summary a person reads.
pub fn summary(r: &RecordingReplayReport) -> String {
    use std::fmt::Write;
    let e = &r.estimate;
    let rec = &r.recording;
    let i = &r.ingest;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "recording  {} ({} chunks, {:?} ch, {:?} Hz, {:.1} s from {}{})",
        rec.dir.display(),
        rec.chunks,
        rec.channels,
        rec.sample_rates_hz,
        rec.duration_s,
        rec.start_utc,
        if rec.complete { "" } else { ", not finalised" }
    );
    let _ = writeln!(
        s,
        "data       {} frames ({} lost, {} skipped by the recorder), {} bearings, {} fixes \
         from {}, {} pairs",
        r.frames, rec.frames_lost, rec.frames_skipped, r.bearings, r.fixes, rec.fixes_from, e.pairs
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
    let rejected_frames = i.frames_rejected_channels
        + i.frames_rejected_sample_rate
        + i.frames_rejected_non_finite
        + i.frames_rejected_empty
        + i.frames_rejected_malformed;
    let rejected_fixes = i.fixes_rejected_quality
        + i.fixes_rejected_range
        + i.fixes_rejected_backwards
        + i.fixes_rejected_speed
        + i.fixes_rejected_malformed;
    let _ = writeln!(
        s,
        "engine     {} frames and {} fixes accepted, {rejected_frames} frames and \
         {rejected_fixes} fixes rejected, {} sequence gaps, {} stream restarts",
        i.frames, i.fixes, i.sequence_gaps, i.stream_restarts
    );
    let _ = writeln!(s, "per frequency:");
    s.push_str(&crate::replay::frequency_lines(e));
    s
}
