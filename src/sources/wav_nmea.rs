//! A WAV of frames (with the UTC time of its first sample) and an NMEA log of the ship as
//! a source: blocks of the WAV read ahead on a second core, and the fixes in time order,
//! each entering before the first frame that ends after it, as they would arrive live.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::time::Instant;

use super::{ns_since, Source};
use crate::base::fix::Fix;
use crate::base::frame::FrameView;
use crate::base::time::{format_rfc3339_ns, sample_time_ns};
use crate::bearing::BearingProcessor;
use crate::config::Config;
use crate::formats::nmea::read::{read_nmea_file, NmeaStats};
use crate::formats::wav::{WavError, WavFrames};
use crate::pipeline::{Arrival, FrameInput};

/// Samples per channel read at a time: a quarter second at 4096 Hz. Frames of any length
/// give the same bearings, so this only trades memory against call overhead.
const READ_BLOCK: usize = 1024;
/// Blocks in flight between the reading thread and the chain.
const BUFFERS: usize = 4;
/// The publisher id of a file's frames (one stream, never restarted).
pub const FILE_PUBLISHER: u128 = 0;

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
        "{wav} with {gps}: no estimate ({bearings} bearings, {fixes} fixes accepted, \
         {pairs} inputs in the estimator): {reason}"
    )]
    NoPairs {
        wav: PathBuf,
        gps: PathBuf,
        bearings: u64,
        fixes: u64,
        pairs: u64,
        reason: String,
    },
    #[error(
        "--start {start}: a recording of {duration_s} s with the config's lags comes \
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

type Block = Result<(usize, Vec<f32>, u64), WavError>;

/// The source; see the module documentation.
pub struct WavNmeaSource {
    /// The log's fixes in time order.
    fixes: Vec<Fix>,
    next_fix: usize,
    nmea: NmeaStats,
    full_rx: Receiver<Block>,
    empty_tx: SyncSender<Vec<f32>>,
    /// The next block read, not yet handed out (its fixes go first).
    next: Option<(usize, Vec<f32>)>,
    /// The block handed out last, back to the reader at the next call.
    handed: Option<Vec<f32>>,
    ended: bool,
    start_ns: i64,
    sample_rate_hz: f64,
    channels: usize,
    format: String,
    total: u64,
    done: u64,
    frames: u64,
    read_ns: u64,
}

impl WavNmeaSource {
    /// Opens both files and checks them against `config`: the channel count, the time
    /// span (with the config's widest lag) inside the i64 time base, a sample rate the
    /// bearing chain takes, a track that can meet the recording at some lag.
    pub fn open(config: &Config, input: &ReplayInput) -> Result<WavNmeaSource, ReplayError> {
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
        let margin_ns = config.lag_reach_ns();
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
        let mut fixes = log.fixes;
        // A file holds its whole log, in whatever line order; live, fixes arrive in time
        // order. Stable: duplicates stay together (the fix gate refuses the second).
        fixes.sort_by_key(|f| f.timestamp_ns);
        check_overlap(config, input, &fixes, rec_end_ns)?;
        // The pipeline would refuse every frame at a rate the chain cannot take: say so.
        BearingProcessor::new(&config.array, &config.bearing, fs).map_err(|source| {
            ReplayError::Bearing {
                wav: input.wav.clone(),
                sample_rate_hz: fs,
                source,
            }
        })?;

        let channels = wav.channels();
        let format = wav.format().to_string();
        // Reading and decoding run ahead on a second core, in recycled buffers: the WAV
        // is about half the work of a replay, and the blocks arrive in order.
        let (full_tx, full_rx) = mpsc::sync_channel::<Block>(BUFFERS);
        let (empty_tx, empty_rx) = mpsc::sync_channel::<Vec<f32>>(BUFFERS);
        for _ in 0..BUFFERS {
            let _ = empty_tx.send(Vec::with_capacity(READ_BLOCK * channels));
        }
        std::thread::spawn(move || {
            while let Ok(mut block) = empty_rx.recv() {
                let t0 = Instant::now();
                let read = wav.read_frame(READ_BLOCK, &mut block);
                let read_ns = ns_since(t0);
                let more = matches!(read, Ok(n) if n > 0);
                // A closed channel means the source is gone: stop too.
                if full_tx.send(read.map(|n| (n, block, read_ns))).is_err() || !more {
                    break;
                }
            }
        });
        Ok(WavNmeaSource {
            fixes,
            next_fix: 0,
            nmea: log.stats,
            full_rx,
            empty_tx,
            next: None,
            handed: None,
            ended: false,
            start_ns: input.start_ns,
            sample_rate_hz: fs,
            channels,
            format,
            total,
            done: 0,
            frames: 0,
            read_ns: 0,
        })
    }

    /// The log's fixes in time order.
    pub fn fixes(&self) -> &[Fix] {
        &self.fixes
    }
    pub fn nmea_stats(&self) -> &NmeaStats {
        &self.nmea
    }
    /// Blocks handed out so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }
    /// Time the reading thread spent reading and decoding, ns.
    pub fn read_ns(&self) -> u64 {
        self.read_ns
    }
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// The WAV's sample format, for a person.
    pub fn format(&self) -> &str {
        &self.format
    }
    pub fn samples_per_channel(&self) -> u64 {
        self.total
    }
}

impl Source for WavNmeaSource {
    type Error = ReplayError;

    fn next_arrival(&mut self) -> Result<Option<Arrival<'_>>, ReplayError> {
        if let Some(block) = self.handed.take() {
            let _ = self.empty_tx.send(block);
        }
        if self.next.is_none() && !self.ended {
            match self.full_rx.recv() {
                Ok(read) => {
                    let (n, block, read_ns) = read?;
                    self.read_ns += read_ns;
                    if n == 0 {
                        self.ended = true;
                    } else {
                        self.next = Some((n, block));
                    }
                }
                Err(_) => self.ended = true,
            }
        }
        // Fixes enter in time order up to the end of the next frame, as they would live.
        let next_end_ns = self.next.as_ref().map(|(n, _)| {
            sample_time_ns(self.start_ns, self.done + *n as u64, self.sample_rate_hz)
        });
        if let Some(fix) = self.fixes.get(self.next_fix) {
            if next_end_ns.is_none_or(|end| fix.timestamp_ns <= end) {
                self.next_fix += 1;
                return Ok(Some(Arrival::Fix(*fix)));
            }
        }
        let Some((n, block)) = self.next.take() else {
            return Ok(None);
        };
        let timestamp_ns = sample_time_ns(self.start_ns, self.done, self.sample_rate_hz);
        let sequence = self.frames;
        self.done += n as u64;
        self.frames += 1;
        let samples: &[f32] = self.handed.insert(block);
        Ok(Some(Arrival::Frame(FrameInput {
            view: FrameView {
                timestamp_ns,
                sample_rate_hz: self.sample_rate_hz,
                channels: self.channels,
                samples_per_channel: n,
                samples,
            },
            publisher: FILE_PUBLISHER,
            sequence,
        })))
    }

    fn progress(&self) -> (u64, u64) {
        (self.done, self.total)
    }
}

/// A track that cannot meet any bearing, whatever the lag, is a clock or file mistake:
/// say so instead of returning an empty estimate. `fixes` in time order.
fn check_overlap(
    config: &Config,
    input: &ReplayInput,
    fixes: &[Fix],
    rec_end_ns: i64,
) -> Result<(), ReplayError> {
    let (Some(first), Some(last)) = (fixes.first(), fixes.last()) else {
        return Ok(()); // read_nmea_file already refuses a log without fixes
    };
    let u = config.bearing.update_s;
    let [lag_min_s, lag_max_s] = config.lag_range_s();
    // A fix at t meets bearings stamped t + lag; bearings lie within the recording.
    let s_to_ns = |s: f64| (s * 1e9) as i64;
    let earliest = input.start_ns.saturating_sub(s_to_ns(lag_max_s + u));
    let latest = rec_end_ns.saturating_sub(s_to_ns(lag_min_s - u));
    let (track_start, track_end) = (first.timestamp_ns, last.timestamp_ns);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{simulate, Scenario};

    /// The span checked against the ends of the i64 time base is the recording plus the
    /// config's widest lag and one update (default: the sine method's lags -30..=30 s and
    /// updates of 2 s, so 32 s), not the widest lag any config could hold.
    #[test]
    fn the_start_is_checked_with_the_configs_own_lags() {
        let config = Config::default();
        assert_eq!(config.lag_reach_ns(), 32_000_000_000);
        let scenario = Scenario {
            duration_s: 4.0,
            ..Scenario::default()
        };
        let dir = tempfile::tempdir().unwrap();
        let sim = simulate(&config, &scenario, dir.path()).unwrap();
        let at = |start_ns: i64| ReplayInput {
            wav: sim.frames_path.clone(),
            start_ns,
            gps: sim.track_path.clone(),
        };
        let span_ns = 4_000_000_000 + 32_000_000_000;
        // Just fits: refused later, for the track far away in time, not for the range.
        let fits = WavNmeaSource::open(&config, &at(i64::MAX - span_ns));
        assert!(matches!(fits, Err(ReplayError::NoOverlap { .. })));
        let late = WavNmeaSource::open(&config, &at(i64::MAX - span_ns + 1_000_000_000));
        assert!(matches!(late, Err(ReplayError::StartOutOfRange { .. })));
        let early = WavNmeaSource::open(&config, &at(i64::MIN + 31_000_000_000));
        assert!(matches!(early, Err(ReplayError::StartOutOfRange { .. })));
    }
}
