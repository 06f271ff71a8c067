//! Replay: the whole chain on a recording made elsewhere (a WAV of frames, its start time
//! and an NMEA log of the ship): frames to bearings, fixes to the local frame, pairs, and
//! the orientation estimate, exactly as the live daemon would compute them.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::base::frame::FrameView;
use crate::base::geo::EnuFrame;
use crate::base::time::{format_rfc3339_ns, sample_time_ns};
use crate::bearing::{BearingProcessor, BearingStats, StageTimes};
use crate::config::Config;
use crate::formats::nmea::read::{read_nmea_file, NmeaStats};
use crate::formats::wav::WavFrames;
use crate::orientation::{Estimate, EstimatorStats};
use crate::report::{BearingPoint, ReportData, SurfaceGrid};

/// Samples per channel read at a time: a quarter second at 4096 Hz. Frames of any length
/// give the same bearings, so this only trades memory against call overhead.
const READ_BLOCK: usize = 1024;
/// Blocks in flight between the reading thread and the chain.
const BUFFERS: usize = 4;

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Wav(#[from] crate::formats::wav::WavError),
    #[error(transparent)]
    Track(#[from] crate::formats::nmea::read::TrackError),
    #[error(
        "{wav}: {found} channels, but the config's array.channels is {expected}; \
         set array.channels to the recording's channel count"
    )]
    ChannelCount {
        wav: PathBuf,
        expected: usize,
        found: usize,
    },
    #[error("{wav}: cannot compute bearings at {sample_rate_hz} Hz: {source}")]
    Bearing {
        wav: PathBuf,
        sample_rate_hz: f64,
        source: crate::bearing::BearingError,
    },
    #[error(transparent)]
    Orientation(#[from] crate::orientation::OrientationError),
    #[error(
        "{gps}: the track ({track_start} .. {track_end}) never overlaps the recording \
         ({rec_start} .. {rec_end}) allowing for lags of {lag_min_s} .. {lag_max_s} s; \
         check --start and the clocks"
    )]
    NoOverlap {
        gps: PathBuf,
        track_start: String,
        track_end: String,
        rec_start: String,
        rec_end: String,
        lag_min_s: f64,
        lag_max_s: f64,
    },
    #[error(
        "{wav} with {gps}: no frequency has the two pairs an estimate needs ({bearings} \
         bearings, {fixes} fixes, {pairs} pairs): the recording is shorter than a few \
         updates or the track misses it"
    )]
    NoPairs {
        wav: PathBuf,
        gps: PathBuf,
        bearings: u64,
        fixes: usize,
        pairs: u64,
    },
    #[error(
        "--start {start}: a recording of {duration_s} s with the lags config allows comes \
         too close to the ends of the i64 nanosecond time base (years 1677..2262)"
    )]
    StartOutOfRange { start: String, duration_s: f64 },
}

/// What to replay.
#[derive(Debug, Clone)]
pub struct ReplayInput {
    pub wav: PathBuf,
    /// UTC ns of the WAV's first sample.
    pub start_ns: i64,
    pub gps: PathBuf,
}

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

fn replay_inner(
    config: &Config,
    input: &ReplayInput,
    progress: &mut dyn FnMut(u64, u64),
    collect: bool,
) -> Result<(ReplayReport, Option<ReportData>), ReplayError> {
    let mut wav = WavFrames::open(&input.wav)?;
    if wav.channels() != config.array.channels {
        return Err(ReplayError::ChannelCount {
            wav: input.wav.clone(),
            expected: config.array.channels,
            found: wav.channels(),
        });
    }
    let fs = wav.sample_rate_hz();
    let total = wav.samples_per_channel();
    // The span, with the widest lag margin config allows (1e5 updates of 1 h), must fit.
    let margin_ns: i64 = 400_000_000_000_000_000;
    let duration_ns = (total as f64 / fs * 1e9).round() as i64;
    if input
        .start_ns
        .checked_add(duration_ns.saturating_add(margin_ns))
        .and_then(|_| input.start_ns.checked_sub(margin_ns))
        .is_none()
    {
        return Err(ReplayError::StartOutOfRange {
            start: format_rfc3339_ns(input.start_ns),
            duration_s: total as f64 / fs,
        });
    }
    let rec_end_ns = sample_time_ns(input.start_ns, total, fs);

    let log = read_nmea_file(&input.gps)?;
    let origin = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    let mut fixes: Vec<LocalFix> = log
        .fixes
        .iter()
        .map(|f| {
            let [x_m, y_m, _] = origin.to_enu(f.latitude_deg, f.longitude_deg, 0.0);
            LocalFix {
                timestamp_ns: f.timestamp_ns,
                x_m,
                y_m,
            }
        })
        .collect();
    // A recording has its whole log: feed the fixes in time order, so that one glitch
    // (a fix stamped a day late, say) cannot hold back the rest. Stable: duplicates stay
    // together and are counted as such by the estimator.
    fixes.sort_by_key(|f| f.timestamp_ns);
    check_overlap(config, input, &fixes, rec_end_ns)?;

    let mut processor =
        BearingProcessor::new(&config.array, &config.bearing, fs).map_err(|source| {
            ReplayError::Bearing {
                wav: input.wav.clone(),
                sample_rate_hz: fs,
                source,
            }
        })?;
    let mut estimator = crate::orientation::from_config(config)?;

    let (channels, format) = (wav.channels(), wav.format());
    let mut new_bearings = Vec::with_capacity(config.bearing.frequencies_hz.len() * 2);
    let mut next_fix = 0;
    let mut done: u64 = 0;
    let mut frames: u64 = 0;
    let mut timing = ReplayTiming::default();
    let mut collected: Option<Vec<BearingPoint>> = collect.then(Vec::new);
    let started = Instant::now();
    std::thread::scope(|scope| -> Result<(), ReplayError> {
        // Reading and decoding run ahead on a second core, in recycled buffers: the WAV
        // is about half the work of a replay, and the blocks arrive in order.
        let (full_tx, full_rx) = mpsc::sync_channel::<Result<(usize, Vec<f32>, u64), _>>(BUFFERS);
        let (empty_tx, empty_rx) = mpsc::sync_channel::<Vec<f32>>(BUFFERS);
        for _ in 0..BUFFERS {
            let _ = empty_tx.send(Vec::with_capacity(READ_BLOCK * channels));
        }
        scope.spawn(move || {
            while let Ok(mut block) = empty_rx.recv() {
                let t0 = Instant::now();
                let read = wav.read_frame(READ_BLOCK, &mut block);
                let read_ns = ns_since(t0);
                let more = matches!(read, Ok(n) if n > 0);
                // A closed channel means the replay stopped (an error): stop too.
                if full_tx.send(read.map(|n| (n, block, read_ns))).is_err() || !more {
                    break;
                }
            }
        });
        while let Ok(read) = full_rx.recv() {
            let (n, block, read_ns) = read?;
            timing.read_ns += read_ns;
            if n == 0 {
                break;
            }
            let timestamp_ns = sample_time_ns(input.start_ns, done, fs);
            // Fixes enter in time order up to the end of this frame, as they would live.
            let frame_end_ns = sample_time_ns(input.start_ns, done + n as u64, fs);
            let t1 = Instant::now();
            while next_fix < fixes.len() && fixes[next_fix].timestamp_ns <= frame_end_ns {
                estimator.add_fix(fixes[next_fix]);
                next_fix += 1;
            }
            timing.estimator_ns += ns_since(t1);
            let frame = FrameView {
                timestamp_ns,
                sample_rate_hz: fs,
                channels,
                samples_per_channel: n,
                samples: &block,
            };
            new_bearings.clear();
            if let Err(error) = processor.process(&frame, &mut new_bearings) {
                // A bad block (a NaN, say) is skipped and counted; the window it broke is
                // restarted by the processor's continuity check.
                tracing::warn!(
                    event = "frame_dropped",
                    wav = %input.wav.display(),
                    sample = done,
                    %error,
                    "skipping a block of the recording"
                );
            }
            let t2 = Instant::now();
            for b in &new_bearings {
                estimator.add_bearing(b);
            }
            if let Some(all) = collected.as_mut() {
                all.extend(new_bearings.iter().map(BearingPoint::from));
            }
            timing.estimator_ns += ns_since(t2);
            done += n as u64;
            frames += 1;
            progress(done, total);
            let _ = empty_tx.send(block);
        }
        Ok(())
    })?;
    for fix in &fixes[next_fix..] {
        estimator.add_fix(*fix);
    }
    // The tail shorter than an update gives no bearing; count it.
    processor.finish();
    timing.stages = *processor.stage_times();

    let bearings = processor.stats().bearings;
    let t3 = Instant::now();
    let estimate = estimator.estimate();
    timing.estimator_ns += ns_since(t3);
    timing.wall_ns = ns_since(started);
    let estimate = estimate.ok_or_else(|| ReplayError::NoPairs {
        wav: input.wav.clone(),
        gps: input.gps.clone(),
        bearings,
        fixes: fixes.len(),
        pairs: estimator.stats().inputs,
    })?;
    let data = collected.map(|bearings| ReportData {
        source: input.wav.display().to_string(),
        start_ns: input.start_ns,
        update_s: config.bearing.update_s,
        bearing_origin_m: config.bearing_origin_m(),
        frequencies_hz: config.bearing.frequencies_hz.clone(),
        track: fixes.clone(),
        bearings,
        estimate: estimate.clone(),
        surfaces: SurfaceGrid::of_estimator(estimator.as_ref(), config.bearing.update_s),
        fitted: crate::report::fitted_of(estimator.as_ref()),
    });
    let report = ReplayReport {
        estimate,
        bearings,
        frames,
        fixes: fixes.len(),
        recording: RecordingInfo {
            wav: input.wav.clone(),
            format: format.to_string(),
            channels,
            sample_rate_hz: fs,
            samples_per_channel: total,
            start_utc: format_rfc3339_ns(input.start_ns),
            duration_s: total as f64 / fs,
        },
        nmea: log.stats,
        bearing_stats: processor.stats().clone(),
        pairing: estimator.stats().clone(),
        timing,
    };
    Ok((report, data))
}

fn ns_since(start: Instant) -> u64 {
    u64::try_from(start.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

/// A track that cannot meet any bearing, whatever the lag, is a clock or file mistake:
/// say so instead of returning an empty estimate.
fn check_overlap(
    config: &Config,
    input: &ReplayInput,
    fixes: &[LocalFix],
    rec_end_ns: i64,
) -> Result<(), ReplayError> {
    let (Some(first), Some(last)) = (fixes.first(), fixes.last()) else {
        return Ok(()); // read_nmea_file already refuses a log without fixes
    };
    let u = config.bearing.update_s;
    let lag_min_s = config.orientation.lag_min_updates as f64 * u;
    let lag_max_s = config.orientation.lag_max_updates as f64 * u;
    // A fix at t meets bearings stamped t + lag; bearings lie within the recording.
    let s_to_ns = |s: f64| (s * 1e9) as i64;
    let earliest = input.start_ns.saturating_sub(s_to_ns(lag_max_s + u));
    let latest = rec_end_ns.saturating_sub(s_to_ns(lag_min_s - u));
    let track_start = fixes
        .iter()
        .map(|f| f.timestamp_ns)
        .min()
        .unwrap_or(first.timestamp_ns);
    let track_end = fixes
        .iter()
        .map(|f| f.timestamp_ns)
        .max()
        .unwrap_or(last.timestamp_ns);
    if track_end < earliest || track_start > latest {
        return Err(ReplayError::NoOverlap {
            gps: input.gps.clone(),
            track_start: format_rfc3339_ns(track_start),
            track_end: format_rfc3339_ns(track_end),
            rec_start: format_rfc3339_ns(input.start_ns),
            rec_end: format_rfc3339_ns(rec_end_ns),
            lag_min_s,
            lag_max_s,
        });
    }
    Ok(())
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
    let per_frequency = p.pairing().map_or(&[][..], |s| &s.per_frequency[..]);
    let tied: u64 = per_frequency.iter().map(|f| f.cells_tied).sum();
    let without: u64 = per_frequency.iter().map(|f| f.cells_without_bearing).sum();
    let n = &report.nmea;
    let _ = writeln!(
        s,
        "skipped    {} NMEA lines (bad checksum {}, unparsable {}), {} fixes out of order or \
         duplicate, {} frames; {} cells tied between two bearings, {} without a bearing",
        n.bad_checksum + n.unparsable + n.no_date + n.invalid_quality,
        n.bad_checksum,
        n.unparsable,
        p.fixes_out_of_order + p.fixes_duplicate + p.fixes_invalid,
        report.bearing_stats.frames_dropped,
        tied,
        without
    );
    let _ = writeln!(s, "per frequency:");
    s.push_str(&frequency_lines(e));
    s
}
