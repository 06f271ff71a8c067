//! Bearings: per update window and frequency, the MUSIC estimate of xi.

/// One bearing (INTERFACE.md sections 1 and 3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bearing {
    /// UTC ns of the centre of the update window it was computed from.
    pub timestamp_ns: i64,
    /// The configured frequency, Hz.
    pub frequency_hz: f64,
    /// Sine of the arrival azimuth from broadside; > 0 towards higher sensor numbers.
    pub xi: f64,
    /// MUSIC pseudospectrum peak over its median across the scan, dB.
    pub peak_over_floor_db: f64,
    /// Largest covariance eigenvalue over the mean of the noise eigenvalues, dB.
    pub eigen_ratio_db: f64,
    /// Snapshots of the update window in its covariance (the snapshot gate may leave
    /// some out).
    pub snapshots: u32,
    /// The tonal's power per sensor in this update's own snapshots (before the memory):
    /// trace(Rhat) / M less the noise power, >= 0. The remembered covariance weighs each
    /// update's direction by it, which the sine method's model of the memory needs.
    pub signal_power: f64,
    /// Weaker MUSIC peaks of the same update (another ship), strongest first: every lobe
    /// of the pseudospectrum besides the highest, each with its own power; there are none
    /// with `bearing.sources = 1` (or where "auto" finds one source), where MUSIC shows
    /// one lobe.
    pub other_peaks: OtherPeaks,
}

impl Bearing {
    /// A bearing of good quality (30 dB peak and eigen ratio, 16 snapshots, unit power, no
    /// other peaks) at `xi`: what estimator tests and benches feed when only the direction
    /// matters.
    pub fn clean(timestamp_ns: i64, frequency_hz: f64, xi: f64) -> Bearing {
        Bearing {
            timestamp_ns,
            frequency_hz,
            xi,
            peak_over_floor_db: 30.0,
            eigen_ratio_db: 30.0,
            snapshots: 16,
            signal_power: 1.0,
            other_peaks: OtherPeaks::default(),
        }
    }
}

/// Up to [`MAX_OTHER_PEAKS`] peaks, in a fixed array (a bearing stays `Copy` and the chain
/// allocates nothing).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct OtherPeaks {
    peaks: [Peak; MAX_OTHER_PEAKS],
    len: u8,
}

impl OtherPeaks {
    /// The first `MAX_OTHER_PEAKS` of `peaks`.
    pub fn from_slice(peaks: &[Peak]) -> Self {
        let mut out = OtherPeaks::default();
        for (slot, p) in out.peaks.iter_mut().zip(peaks) {
            *slot = *p;
            out.len += 1;
        }
        out
    }

    pub fn as_slice(&self) -> &[Peak] {
        &self.peaks[..usize::from(self.len).min(MAX_OTHER_PEAKS)]
    }
}

pub mod snapshot_gate;

use std::time::Instant;

use serde::Serialize;

use snapshot_gate::{mean_square, SnapshotGate};

use crate::base::events;
use crate::base::frame::FrameView;
use crate::config::{ArrayConfig, BearingConfig, Sources, MAX_AUTO_SOURCES};
use crate::dsp::covariance::{CovarianceError, CovarianceStage};
use crate::dsp::music::{MusicError, MusicScanner, SourceOrder};
pub use crate::dsp::music::{Peak, MAX_OTHER_PEAKS};
use crate::dsp::spectrum::{SnapshotSpectrum, SpectrumError};
use crate::dsp::C64;

/// A frame whose timestamp differs from the one continuity predicts by more than this
/// starts a new stream: the partial window is dropped and the covariance memory reset.
pub const DISCONTINUITY_TOLERANCE_NS: i64 = 1_000_000;

/// The snapshot count the source-count estimate (MDL) is given, per effective snapshot of
/// the remembered covariance (`CovarianceStage::effective_snapshots`: S (1 + lambda) /
/// (1 - lambda) in the steady state, 37 by default). Forward-backward averaging and
/// smoothing average the same snapshots again, so they add none: counting their 2L copies
/// would make the noise eigenvalues' spread look significant. On the default time-domain
/// run MDL with this count finds one source in 30% of the updates and two in 64% (the
/// ship's lobe split by its motion through the memory, merged afterwards:
/// `dsp::music::RESOLVED_BEAMS`), so the count is not what limits it.
pub const ORDER_SNAPSHOT_FACTOR: f64 = 1.0;

/// Samples (all sensors) of the largest snapshot held: 2 GiB of f64.
pub const MAX_SNAPSHOT_SAMPLES: usize = 1 << 28;

/// The bearing chain cannot be built with this configuration at this sample rate; names
/// the key to change. Fatal for the stream.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BearingError {
    #[error("config key `{key}`: {source}")]
    Spectrum {
        key: &'static str,
        source: SpectrumError,
    },
    #[error("config key `{key}`: {source}")]
    Covariance {
        key: &'static str,
        source: CovarianceError,
    },
    #[error("config key `{key}`: {source}")]
    Music {
        key: &'static str,
        source: MusicError,
    },
    #[error(
        "config key `bearing.snapshot_s`: a snapshot of {samples} samples (all sensors) \
         at {sample_rate_hz} Hz exceeds {MAX_SNAPSHOT_SAMPLES}"
    )]
    SnapshotTooLarge { samples: usize, sample_rate_hz: f64 },
    #[error(
        "config key `bearing.frequencies_hz`: {}",
        crate::config::FREQUENCIES_AUTO_REFUSED
    )]
    FrequenciesAuto,
    #[error("config key `array.channels`: subarray channels {first}..{end} exceed the {channels} channels")]
    Subarray {
        first: usize,
        end: usize,
        channels: usize,
    },
}

/// One frequency's remembered covariance and MUSIC scanner at `frequency_hz`, for the
/// configured tonals' chain and the line chain's slots alike; `frequency_key` names the
/// key a frequency MUSIC refuses comes from.
pub(crate) fn frequency_stages(
    array: &ArrayConfig,
    bearing: &BearingConfig,
    frequency_hz: f64,
    frequency_key: &'static str,
) -> Result<(CovarianceStage, MusicScanner), BearingError> {
    let stage = CovarianceStage::new(
        array.sensors,
        bearing.remembering_factor,
        bearing.smoothing_subarrays,
        bearing.forward_backward,
    )
    .map_err(|source| BearingError::Covariance {
        key: match source {
            CovarianceError::RememberingFactor(_) => "bearing.remembering_factor",
            CovarianceError::Sensors(_) => "array.sensors",
            _ => "bearing.smoothing_subarrays",
        },
        source,
    })?;
    let order = match bearing.sources {
        Sources::Fixed(n) => SourceOrder::Fixed(n),
        Sources::Auto => SourceOrder::Mdl {
            cap: bearing.max_sources(array.sensors),
        },
    };
    let scanner = MusicScanner::with_order(
        stage.smoothed_size(),
        order,
        frequency_hz,
        array.spacing_m,
        array.sound_speed_mps,
        bearing.scan_step,
        bearing.refine_tolerance,
    )
    .map_err(|source| BearingError::Music {
        key: match source {
            MusicError::ScanStep(_) => "bearing.scan_step",
            MusicError::RefineTolerance(_) => "bearing.refine_tolerance",
            MusicError::Sources { .. } => "bearing.sources",
            _ => frequency_key,
        },
        source,
    })?;
    Ok((stage, scanner))
}

/// A frame that cannot be used; drop it (the stream's continuity logic copes).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    #[error("frame has {found} channels, the array has {expected} (array.channels)")]
    Channels { expected: usize, found: usize },
    #[error("frame sample rate {found} Hz differs from the stream's {expected} Hz")]
    SampleRate { expected: f64, found: f64 },
    #[error("frame declares {channels} x {samples_per_channel} samples but carries {found}")]
    Length {
        channels: usize,
        samples_per_channel: usize,
        found: usize,
    },
    #[error("frame sample {sample} of channel {channel} is not finite")]
    NonFinite { channel: usize, sample: usize },
    #[error("frame holds channels {held_first}..{held_end}, not the subarray's {first}..{end}")]
    SubarrayNotHeld {
        first: usize,
        end: usize,
        held_first: usize,
        held_end: usize,
    },
}

/// Counters of the bearing chain, for status and the replay report.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct BearingStats {
    /// Frames accepted.
    pub frames: u64,
    /// Samples per channel accepted.
    pub samples: u64,
    /// Frames refused (FrameError), not counted in `frames`.
    pub frames_dropped: u64,
    /// Update windows completed.
    pub updates: u64,
    /// Bearings produced (updates times frequencies, less failures).
    pub bearings: u64,
    /// Frequency updates that gave no bearing (silent or non-finite covariance).
    pub bearings_failed: u64,
    /// Timestamp jumps that restarted the window and reset the covariance memory.
    pub discontinuities: u64,
    /// Samples per channel of partial windows dropped at discontinuities.
    pub samples_discarded: u64,
    /// Snapshots left out of the covariance by the snapshot gate (spikes, dropouts,
    /// transients: `bearing::snapshot_gate`).
    pub snapshots_rejected: u64,
    /// Bearings by the source count MUSIC used: element k counts those where the
    /// estimate (`bearing.sources = "auto"`: MDL, then lobes closer than half a beam
    /// taken as one source, `dsp::music::RESOLVED_BEAMS`) found k sources (0: noise
    /// alone, then scanned with one), or the fixed count was k.
    pub sources_found: [u64; MAX_AUTO_SOURCES + 1],
}

/// Time spent in each stage of the chain, for `sonorient bench` and the replay report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// Snapshot spectra (DFT or FFT of every sensor).
    pub spectrum_ns: u64,
    /// Sample covariance, remembering factor, forward-backward averaging and smoothing.
    pub covariance_ns: u64,
    /// Eigendecomposition, scan and refinement.
    pub music_ns: u64,
}

/// Nanoseconds from `start` to `end`, saturating.
fn ns_between(start: Instant, end: Instant) -> u64 {
    u64::try_from(end.duration_since(start).as_nanos()).unwrap_or(u64::MAX)
}

/// Frames to bearings (paper sections 3-4): frames of any length are cut into update
/// windows of `update_s`, each window into snapshots; per frequency, the snapshot spectra
/// feed a covariance stage and a MUSIC scanner. Samples stream into one snapshot buffer
/// (a window is never held whole: memory is one snapshot, whatever `update_s`). Every
/// buffer is sized here; `process` does not allocate.
pub struct BearingProcessor {
    sample_rate_hz: f64,
    channels: usize,
    first_channel: usize,
    sensors: usize,
    frequencies_hz: Vec<f64>,
    update_samples: usize,
    snapshot_samples: usize,
    snapshots: usize,
    spectrum: SnapshotSpectrum,
    covariances: Vec<CovarianceStage>,
    scanners: Vec<MusicScanner>,
    /// Samples per channel of the current update window taken so far.
    filled: usize,
    /// Time of the window's first sample.
    window_start_ns: i64,
    /// Continuity anchor: the time of a sample and the samples accepted since.
    anchor_ns: i64,
    since_anchor: u64,
    started: bool,
    /// The current snapshot, sensor-major, as received (f32).
    snapshot: Vec<f32>,
    amplitudes: Vec<C64>,
    gate: SnapshotGate,
    /// Snapshots of the current window that entered the covariance, and that the gate
    /// left out.
    window_taken: u32,
    window_rejected: u32,
    stats: BearingStats,
    times: StageTimes,
}

impl BearingProcessor {
    pub fn new(
        array: &ArrayConfig,
        bearing: &BearingConfig,
        sample_rate_hz: f64,
    ) -> Result<Self, BearingError> {
        if bearing.frequencies_hz.is_auto() {
            return Err(BearingError::FrequenciesAuto);
        }
        let sensors = array.sensors;
        if array
            .first_channel
            .checked_add(sensors)
            .is_none_or(|end| end > array.channels)
        {
            return Err(BearingError::Subarray {
                first: array.first_channel,
                end: array.first_channel.saturating_add(sensors),
                channels: array.channels,
            });
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(BearingError::Spectrum {
                key: "bearing.snapshot_s",
                source: SpectrumError::SampleRate(sample_rate_hz),
            });
        }
        let update_samples = bearing.update_samples(sample_rate_hz);
        let snapshots = bearing.snapshots_per_update();
        let snapshot_samples = bearing.snapshot_samples(sample_rate_hz);
        // The snapshot buffer is allocated whole: refuse what cannot sensibly be held.
        if snapshot_samples.saturating_mul(sensors) > MAX_SNAPSHOT_SAMPLES {
            return Err(BearingError::SnapshotTooLarge {
                samples: snapshot_samples.saturating_mul(sensors),
                sample_rate_hz,
            });
        }
        let spectrum = SnapshotSpectrum::new(
            snapshot_samples,
            bearing.fft_samples(sample_rate_hz),
            sample_rate_hz,
            &bearing.frequencies_hz,
            sensors,
        )
        .map_err(|source| BearingError::Spectrum {
            key: match source {
                SpectrumError::FrequencyOutOfBand { .. } => "bearing.frequencies_hz",
                SpectrumError::NoSensors => "array.sensors",
                SpectrumError::FftTooShort { .. } => "bearing.fft_len",
                _ => "bearing.snapshot_s",
            },
            source,
        })?;
        let mut covariances = Vec::new();
        let mut scanners = Vec::new();
        for &f in &bearing.frequencies_hz {
            let (stage, scanner) = frequency_stages(array, bearing, f, "bearing.frequencies_hz")?;
            covariances.push(stage);
            scanners.push(scanner);
        }
        Ok(BearingProcessor {
            sample_rate_hz,
            channels: array.channels,
            first_channel: array.first_channel,
            sensors,
            frequencies_hz: bearing.frequencies_hz.to_vec(),
            update_samples,
            snapshot_samples,
            snapshots,
            spectrum,
            covariances,
            scanners,
            filled: 0,
            window_start_ns: 0,
            anchor_ns: 0,
            since_anchor: 0,
            started: false,
            snapshot: vec![0.0f32; sensors * snapshot_samples],
            amplitudes: vec![C64::new(0.0, 0.0); bearing.frequencies_hz.len() * sensors],
            gate: SnapshotGate::default(),
            window_taken: 0,
            window_rejected: 0,
            stats: BearingStats::default(),
            times: StageTimes::default(),
        })
    }

    pub fn stats(&self) -> &BearingStats {
        &self.stats
    }

    /// Time spent per stage so far (a clock read costs ~25 ns; a few per snapshot).
    pub fn stage_times(&self) -> &StageTimes {
        &self.times
    }

    /// Samples per channel in one update window.
    pub fn update_samples(&self) -> usize {
        self.update_samples
    }

    /// Ends the stream: the partial window (shorter than an update, so no bearing) is
    /// counted in `samples_discarded`.
    pub fn finish(&mut self) {
        self.reset();
    }

    /// Forgets the partial window and the covariance memory (a new stream).
    pub fn reset(&mut self) {
        self.stats.samples_discarded += self.filled as u64;
        self.filled = 0;
        self.started = false;
        self.gate.reset();
        self.window_taken = 0;
        self.window_rejected = 0;
        for c in &mut self.covariances {
            c.reset();
        }
    }

    /// Takes one frame; appends to `out` a bearing per frequency for every update window
    /// the frame completes, in time order. A refused frame changes nothing but the
    /// `frames_dropped` count.
    pub fn process(&mut self, frame: &FrameView, out: &mut Vec<Bearing>) -> Result<(), FrameError> {
        if let Err(e) = self.check(frame) {
            self.stats.frames_dropped += 1;
            return Err(e);
        }
        let n = frame.samples_per_channel;
        if self.started {
            // Saturating and i128: timestamps are data and may sit at the ends of i64.
            let expected = self
                .anchor_ns
                .saturating_add(self.offset_ns(self.since_anchor));
            if (i128::from(frame.timestamp_ns) - i128::from(expected)).abs()
                > i128::from(DISCONTINUITY_TOLERANCE_NS)
            {
                self.stats.discontinuities += 1;
                tracing::warn!(
                    event = events::FRAME_DISCONTINUITY,
                    expected_ns = expected,
                    found_ns = frame.timestamp_ns,
                    discarded_samples = self.filled,
                    "frame timestamp jumps; restarting the update window and covariance memory"
                );
                self.reset();
            }
        }
        if !self.started {
            self.started = true;
            self.anchor_ns = frame.timestamp_ns;
            self.since_anchor = 0;
            self.window_start_ns = frame.timestamp_ns;
            self.filled = 0;
        }
        // Snapshots tile the start of the window; samples after the last one are skipped
        // (update_s need not be a multiple of snapshot_s).
        let (snap, used) = (
            self.snapshot_samples,
            self.snapshots * self.snapshot_samples,
        );
        let mut taken = 0;
        while taken < n {
            if self.filled == 0 {
                self.window_start_ns = self
                    .anchor_ns
                    .saturating_add(self.offset_ns(self.since_anchor));
            }
            let count = if self.filled < used {
                let at = self.filled % snap;
                let count = (snap - at).min(n - taken);
                for m in 0..self.sensors {
                    // `check` found every subarray channel held.
                    let held = frame.channel(self.first_channel + m).unwrap_or_default();
                    let dst = &mut self.snapshot[m * snap + at..][..count];
                    dst.copy_from_slice(&held[taken..taken + count]);
                }
                if at + count == snap {
                    self.finish_snapshot();
                }
                count
            } else {
                (self.update_samples - self.filled).min(n - taken)
            };
            self.filled += count;
            taken += count;
            self.since_anchor += count as u64;
            if self.filled == self.update_samples {
                self.finish_window(out);
                self.filled = 0;
            }
        }
        self.stats.frames += 1;
        self.stats.samples += n as u64;
        Ok(())
    }

    fn offset_ns(&self, samples: u64) -> i64 {
        (samples as f64 * 1e9 / self.sample_rate_hz).round() as i64
    }

    fn check(&self, frame: &FrameView) -> Result<(), FrameError> {
        check_frame(
            frame,
            self.channels,
            self.sample_rate_hz,
            self.first_channel,
            self.sensors,
        )
    }

    /// A full snapshot: its spectra into every frequency's covariance, unless the gate
    /// leaves it out.
    fn finish_snapshot(&mut self) {
        let sensors = self.sensors;
        let start = Instant::now();
        if !self.gate.admit(mean_square(&self.snapshot)) {
            self.stats.snapshots_rejected += 1;
            self.window_rejected += 1;
            return;
        }
        // Sizes were fixed at construction, so this cannot refuse.
        let transformed = self.spectrum.process(&self.snapshot, &mut self.amplitudes);
        let transformed_at = Instant::now();
        self.times.spectrum_ns += ns_between(start, transformed_at);
        if !transformed {
            return;
        }
        self.window_taken += 1;
        for (f, stage) in self.covariances.iter_mut().enumerate() {
            stage.add_snapshot(&self.amplitudes[f * sensors..(f + 1) * sensors]);
        }
        self.times.covariance_ns += ns_between(transformed_at, Instant::now());
    }

    fn finish_window(&mut self, out: &mut Vec<Bearing>) {
        let upd = self.update_samples;
        self.stats.updates += 1;
        // The window centre (INTERFACE.md section 3).
        let timestamp_ns = self
            .window_start_ns
            .saturating_add(self.offset_ns(upd as u64) / 2);
        let (taken, rejected) = (self.window_taken, self.window_rejected);
        (self.window_taken, self.window_rejected) = (0, 0);
        if rejected > 0 {
            tracing::warn!(
                event = events::SNAPSHOTS_REJECTED,
                timestamp_ns,
                rejected,
                taken,
                "snapshots far from the recent power level (spike, dropout) left out of \
                 this update"
            );
        }
        for (f, (stage, scanner)) in self
            .covariances
            .iter_mut()
            .zip(&mut self.scanners)
            .enumerate()
        {
            let start = Instant::now();
            let updated = stage.finish_update();
            let updated_at = Instant::now();
            self.times.covariance_ns += ns_between(start, updated_at);
            if !updated {
                continue;
            }
            let estimate = scanner.estimate_with_snapshots(
                stage.smoothed(),
                stage.effective_snapshots() * ORDER_SNAPSHOT_FACTOR,
            );
            let update_power = stage.update_power();
            self.times.music_ns += ns_between(updated_at, Instant::now());
            match estimate {
                Ok(e) => {
                    self.stats.bearings += 1;
                    let found = if e.order == 0 { 0 } else { e.sources };
                    let found = found.min(MAX_AUTO_SOURCES);
                    self.stats.sources_found[found] += 1;
                    out.push(Bearing {
                        timestamp_ns,
                        frequency_hz: self.frequencies_hz[f],
                        xi: e.xi,
                        peak_over_floor_db: e.peak_over_floor_db,
                        eigen_ratio_db: e.eigen_ratio_db,
                        snapshots: taken,
                        signal_power: (update_power - e.noise_power).max(0.0),
                        other_peaks: OtherPeaks::from_slice(&e.other_peaks[..e.other_peaks_len]),
                    });
                }
                Err(error) => {
                    self.stats.bearings_failed += 1;
                    tracing::warn!(
                        event = events::BEARING_FAILED,
                        frequency_hz = self.frequencies_hz[f],
                        timestamp_ns,
                        %error,
                        "no bearing for this update"
                    );
                }
            }
        }
    }
}

/// Whether `frame` can be used by a chain of `sensors` sensors from `first_channel` of
/// `channels` at `sample_rate_hz`: its shape, its rate, the subarray's channels held and
/// finite (only they are used, so only they must be).
pub(crate) fn check_frame(
    frame: &FrameView,
    channels: usize,
    sample_rate_hz: f64,
    first_channel: usize,
    sensors: usize,
) -> Result<(), FrameError> {
    if frame.channels != channels {
        return Err(FrameError::Channels {
            expected: channels,
            found: frame.channels,
        });
    }
    if frame.sample_rate_hz != sample_rate_hz {
        return Err(FrameError::SampleRate {
            expected: sample_rate_hz,
            found: frame.sample_rate_hz,
        });
    }
    let Some(held) = frame.held_channels() else {
        return Err(FrameError::Length {
            channels: frame.channels,
            samples_per_channel: frame.samples_per_channel,
            found: frame.samples.len(),
        });
    };
    let (first, end) = (first_channel, first_channel + sensors);
    if held.start > first || held.end < end {
        return Err(FrameError::SubarrayNotHeld {
            first,
            end,
            held_first: held.start,
            held_end: held.end,
        });
    }
    for channel in first..end {
        let samples = frame.channel(channel).unwrap_or_default();
        if !all_finite(samples) {
            let sample = samples.iter().position(|s| !s.is_finite()).unwrap_or(0);
            return Err(FrameError::NonFinite { channel, sample });
        }
    }
    Ok(())
}

/// Whether every sample is finite, without an early exit so that the check vectorises
/// (a search that stops at the first bad sample runs one sample at a time, and this runs
/// on every sample of every frame).
fn all_finite(samples: &[f32]) -> bool {
    const EXPONENT: u32 = 0x7f80_0000;
    let chunks = samples.chunks_exact(16);
    let tail = chunks.remainder().iter().all(|s| s.is_finite());
    tail && chunks.fold(true, |ok, c| {
        ok & c
            .iter()
            .fold(true, |ok, s| ok & (s.to_bits() & EXPONENT != EXPONENT))
    })
}

#[cfg(test)]
mod tests;

// Time-domain runs with a second ship (the interferer's samples added to the frames).
#[cfg(test)]
mod scene_tests;
