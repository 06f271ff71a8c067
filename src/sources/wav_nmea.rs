//! A WAV of frames (with the UTC time of its first sample) and an NMEA log of the ship as
//! a source: frames of the subarray's channels read and decoded ahead on a second core,
//! and the fixes in time order, each entering before the first frame that ends after it,
//! as they would arrive live.

use std::ops::Range;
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

/// Samples per channel of a frame: a quarter second at 4096 Hz. Frames of any length
/// give the same bearings; the fixes enter between frames, so the length is kept.
const READ_BLOCK: usize = 1024;
/// Frames decoded into one buffer and handed across at once: one wake-up of each thread
/// per batch, not per frame (the hand-off cost more than the decoding at 1024 samples).
const BATCH_FRAMES: usize = 8;
/// Seconds of the recording whose pages are mapped ahead of the reader.
const PAGE_AHEAD_S: f64 = 2.0;
/// Batches in flight between the reading thread and the chain.
const BUFFERS: usize = 3;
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
    #[error(transparent)]
    Ais(#[from] crate::formats::ais::AisError),
    #[error("{wav}: cannot find lines at {sample_rate_hz} Hz: {source}")]
    Lines {
        wav: PathBuf,
        sample_rate_hz: f64,
        source: crate::lines::LinesError,
    },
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

/// Frames of the subarray's channels decoded on the reading thread: `lens[k]` samples
/// per channel in frame k, each frame `READ_BLOCK * held` samples after the last.
struct Batch {
    samples: Vec<f32>,
    lens: Vec<usize>,
    /// Time spent reading and decoding it, ns.
    read_ns: u64,
}

/// What the reading thread sends: a batch (the last one shorter, or empty at the end),
/// or the error that stopped it, after the frames read before it.
type Read = Result<Batch, WavError>;

/// The source; see the module documentation.
pub struct WavNmeaSource {
    /// The log's fixes in time order.
    fixes: Vec<Fix>,
    next_fix: usize,
    nmea: NmeaStats,
    full_rx: Receiver<Read>,
    empty_tx: SyncSender<Batch>,
    /// The batch being handed out, and its next frame (whose fixes go first). Back to
    /// the reader once every frame is out and the pipeline is done with the last.
    batch: Option<Batch>,
    in_batch: usize,
    ended: bool,
    start_ns: i64,
    sample_rate_hz: f64,
    channels: usize,
    /// The channels decoded: the subarray's (the bearing chain reads no others).
    held: Range<usize>,
    format: String,
    total: u64,
    done: u64,
    frames: u64,
    read_ns: u64,
}

/// Opens a WAV of frames for `config`'s array: refused, naming the key, when its channel
/// count is not `array.channels`.
pub(crate) fn open_wav(config: &Config, path: &std::path::Path) -> Result<WavFrames, ReplayError> {
    let wav = WavFrames::open(path)?;
    if wav.channels() != config.array.channels {
        return Err(ReplayError::ChannelCount {
            wav: path.to_path_buf(),
            expected: config.array.channels,
            found: wav.channels(),
        });
    }
    Ok(wav)
}

impl WavNmeaSource {
    /// Opens both files and checks them against `config`: the channel count, the time
    /// span (with the config's widest lag) inside the i64 time base, a sample rate the
    /// bearing chain takes, a track that can meet the recording at some lag.
    pub fn open(config: &Config, input: &ReplayInput) -> Result<WavNmeaSource, ReplayError> {
        let mut wav = open_wav(config, &input.wav)?;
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
        let first = config.array.first_channel;
        let held = first..first + config.array.sensors;
        // Reading and decoding run ahead on a second core, in recycled buffers, and the
        // batches arrive in order.
        let (full_tx, full_rx) = mpsc::sync_channel::<Read>(BUFFERS);
        let (empty_tx, empty_rx) = mpsc::sync_channel::<Batch>(BUFFERS);
        let frame_len = READ_BLOCK * held.len();
        for _ in 0..BUFFERS {
            let _ = empty_tx.send(Batch {
                samples: vec![0.0; BATCH_FRAMES * frame_len],
                lens: Vec::with_capacity(BATCH_FRAMES),
                read_ns: 0,
            });
        }
        let decoded = held.clone();
        // A third thread maps the file's pages ahead of the reader, in the time the chain
        // waits for frames: the reader is then left the decoding alone.
        let (position_tx, position_rx) = mpsc::sync_channel::<u64>(BUFFERS);
        if let Some(pages) = wav.page_ahead() {
            let ahead = (PAGE_AHEAD_S * fs).ceil() as u64;
            std::thread::spawn(move || {
                let mut mapped = 0;
                while let Ok(read) = position_rx.recv() {
                    let target = read + ahead;
                    if target > mapped {
                        pages.map_samples(mapped, target);
                        mapped = target;
                    }
                }
            });
        }
        let _ = position_tx.try_send(0);
        std::thread::spawn(move || {
            let mut position = 0u64;
            while let Ok(mut batch) = empty_rx.recv() {
                let t0 = Instant::now();
                batch.lens.clear();
                let mut failed = None;
                for out in batch.samples.chunks_exact_mut(frame_len) {
                    match wav.read_channels_into(READ_BLOCK, decoded.clone(), out) {
                        Ok(0) => break,
                        Ok(n) => {
                            batch.lens.push(n);
                            position += n as u64;
                        }
                        Err(e) => {
                            failed = Some(e);
                            break;
                        }
                    }
                }
                batch.read_ns = ns_since(t0);
                // Full: the page-ahead thread is behind, and catches up at the next.
                let _ = position_tx.try_send(position);
                let more = failed.is_none() && batch.lens.len() == BATCH_FRAMES;
                // A closed channel means the source is gone: stop too.
                let sent = if batch.lens.is_empty() && failed.is_some() {
                    Ok(())
                } else {
                    full_tx.send(Ok(batch))
                };
                if let Some(e) = failed {
                    let _ = full_tx.send(Err(e));
                    break;
                }
                if sent.is_err() || !more {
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
            batch: None,
            in_batch: 0,
            ended: false,
            start_ns: input.start_ns,
            sample_rate_hz: fs,
            channels,
            held,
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
        // The last frame handed out is done with: a spent batch goes back to the reader.
        if self
            .batch
            .as_ref()
            .is_some_and(|b| self.in_batch >= b.lens.len())
        {
            if let Some(spent) = self.batch.take() {
                let _ = self.empty_tx.send(spent);
            }
        }
        if self.batch.is_none() && !self.ended {
            match self.full_rx.recv() {
                Ok(Ok(batch)) => {
                    self.read_ns += batch.read_ns;
                    if batch.lens.is_empty() {
                        self.ended = true;
                    } else {
                        self.batch = Some(batch);
                        self.in_batch = 0;
                    }
                }
                Ok(Err(e)) => {
                    self.ended = true;
                    return Err(e.into());
                }
                Err(_) => self.ended = true,
            }
        }
        let next_len = self.batch.as_ref().map(|b| b.lens[self.in_batch]);
        // Fixes enter in time order up to the end of the next frame, as they would live.
        let next_end_ns = next_len
            .map(|n| sample_time_ns(self.start_ns, self.done + n as u64, self.sample_rate_hz));
        if let Some(fix) = self.fixes.get(self.next_fix) {
            if next_end_ns.is_none_or(|end| fix.timestamp_ns <= end) {
                self.next_fix += 1;
                return Ok(Some(Arrival::Fix(*fix)));
            }
        }
        let (Some(n), Some(batch)) = (next_len, self.batch.as_ref()) else {
            return Ok(None);
        };
        let frame_len = READ_BLOCK * self.held.len();
        let samples = &batch.samples[self.in_batch * frame_len..][..n * self.held.len()];
        let timestamp_ns = sample_time_ns(self.start_ns, self.done, self.sample_rate_hz);
        let sequence = self.frames;
        self.in_batch += 1;
        self.done += n as u64;
        self.frames += 1;
        Ok(Some(Arrival::Frame(FrameInput {
            view: FrameView {
                timestamp_ns,
                sample_rate_hz: self.sample_rate_hz,
                channels: self.channels,
                first_channel: self.held.start,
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
