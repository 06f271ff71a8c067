//! Frames to bearings per line: the LOFAR stage and the tracker find and follow the lines;
//! each of `bearing.max_lines` slots is the fixed-frequency chain's per-frequency stages
//! (snapshot spectrum bin, remembered covariance, MUSIC) at the snapshot bin nearest its
//! line, scanning at the line's frequency.
//!
//! A slot given a new line, or whose line has drifted to another bin, forgets its
//! covariance memory (that slot's only) and starts taking snapshots at the next update
//! window, so every bearing comes from whole windows of its line. A line moves to
//! another bin only once [`BIN_HYSTERESIS`] past the bin's edge, so that one drifting
//! along an edge does not lose its memory at every period.

use super::lofar::{LofarSettings, LofarSpectrum};
use super::slots::Slot;
use super::stream::Continuity;
use super::tracker::{LineEvent, LineTracker, TrackerSettings};
use super::{Line, LineBearing, LineBearingStats, LinesError};
use crate::base::events;
use crate::base::frame::FrameView;
use crate::bearing::snapshot_gate::{mean_square, SnapshotGate};
use crate::bearing::{check_frame, BearingError, FrameError, MAX_SNAPSHOT_SAMPLES};
use crate::config::{ArrayConfig, BearingConfig};
use crate::dsp::spectrum::{SnapshotSpectrum, SpectrumError};
use crate::dsp::C64;

/// A line stays at its snapshot bin until this many bins beyond the bin's edge (1 Hz of
/// the default 8 Hz bins): the Hann bin's response there, 0.625 bins off, is 2.2 dB below
/// its peak (1.4 dB at the edge).
pub const BIN_HYSTERESIS: f64 = 0.125;

/// The line chain, built once; `process` allocates nothing.
pub struct LineBearings {
    lofar: LofarSpectrum,
    tracker: LineTracker,
    sample_rate_hz: f64,
    channels: usize,
    first_channel: usize,
    sensors: usize,
    update_samples: usize,
    snapshot_samples: usize,
    snapshots: usize,
    spectrum: SnapshotSpectrum,
    slots: Vec<Slot>,
    /// Samples per channel of the current update window taken, and its start.
    filled: usize,
    window_start_ns: i64,
    continuity: Continuity,
    /// The current snapshot, sensor-major, and its spectra per slot.
    snapshot: Vec<f32>,
    amplitudes: Vec<C64>,
    gate: SnapshotGate,
    window_taken: u32,
    stats: LineBearingStats,
}

impl LineBearings {
    pub fn new(
        array: &ArrayConfig,
        bearing: &BearingConfig,
        sample_rate_hz: f64,
    ) -> Result<Self, LinesError> {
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
            }
            .into());
        }
        let tracker = TrackerSettings::from_config(array, bearing);
        let lofar = LofarSettings::from_config(bearing, tracker.pool());
        let lofar = LofarSpectrum::new(array, &lofar, sample_rate_hz)?;
        let update_samples = bearing.update_samples(sample_rate_hz);
        let snapshots = bearing.snapshots_per_update();
        let snapshot_samples = bearing.snapshot_samples(sample_rate_hz);
        if snapshot_samples.saturating_mul(sensors) > MAX_SNAPSHOT_SAMPLES {
            return Err(BearingError::SnapshotTooLarge {
                samples: snapshot_samples.saturating_mul(sensors),
                sample_rate_hz,
            }
            .into());
        }
        // Every slot starts at the band's lowest frequency; each is moved to its line.
        let [low, high] = bearing.band_hz;
        let slots_hz = vec![low; bearing.max_lines];
        let spectrum_error = |source: SpectrumError| BearingError::Spectrum {
            key: match source {
                SpectrumError::FrequencyOutOfBand { .. } => "bearing.band_hz",
                SpectrumError::NoSensors => "array.sensors",
                SpectrumError::FftTooShort { .. } => "bearing.fft_len",
                _ => "bearing.snapshot_s",
            },
            source,
        };
        let fft_len = bearing.fft_samples(sample_rate_hz);
        let spectrum = SnapshotSpectrum::new(
            snapshot_samples,
            fft_len,
            sample_rate_hz,
            &slots_hz,
            sensors,
        )
        .map_err(spectrum_error)?;
        if spectrum.nearest_bin(high, sample_rate_hz).is_none() {
            return Err(LinesError::Invalid {
                key: "bearing.band_hz",
                message: format!(
                    "highest {high} Hz is beyond the snapshot spectrum's last bin with \
                     phase at {sample_rate_hz} Hz"
                ),
            });
        }
        let slots = (0..bearing.max_lines)
            .map(|_| Slot::new(array, bearing, low, spectrum.bins()[0]))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(LineBearings {
            lofar,
            tracker: LineTracker::new(tracker),
            sample_rate_hz,
            channels: array.channels,
            first_channel: array.first_channel,
            sensors,
            update_samples,
            snapshot_samples,
            snapshots,
            spectrum,
            slots,
            filled: 0,
            window_start_ns: 0,
            continuity: Continuity::new(sample_rate_hz),
            snapshot: vec![0.0; sensors * snapshot_samples],
            amplitudes: vec![C64::new(0.0, 0.0); bearing.max_lines * sensors],
            gate: SnapshotGate::default(),
            window_taken: 0,
            stats: LineBearingStats::default(),
        })
    }

    pub fn stats(&self) -> &LineBearingStats {
        &self.stats
    }

    pub fn lofar(&self) -> &LofarSpectrum {
        &self.lofar
    }

    pub fn tracker(&self) -> &LineTracker {
        &self.tracker
    }

    /// The confirmed lines, with their histories.
    pub fn lines(&self) -> impl Iterator<Item = &Line> {
        self.tracker.lines()
    }

    /// Takes one frame; appends a bearing per line with a slot for every update window
    /// the frame completes, in time order. A refused frame changes nothing but the
    /// `frames_dropped` count.
    pub fn process(
        &mut self,
        frame: &FrameView,
        out: &mut Vec<LineBearing>,
    ) -> Result<(), FrameError> {
        if let Err(e) = check_frame(
            frame,
            self.channels,
            self.sample_rate_hz,
            self.first_channel,
            self.sensors,
        ) {
            self.stats.frames_dropped += 1;
            return Err(e);
        }
        self.lofar.begin_frame(frame);
        let expected = self.continuity.expected_ns();
        if !self.continuity.begin(frame.timestamp_ns) {
            self.stats.discontinuities += 1;
            tracing::warn!(
                event = events::FRAME_DISCONTINUITY,
                expected_ns = expected,
                found_ns = frame.timestamp_ns,
                discarded_samples = self.filled,
                "frame timestamp jumps; restarting the line chain's update window, \
                 integration period and covariance memories"
            );
            self.restart();
        }
        // In steps that end where an integration period does: the lines it finds apply
        // to the samples after it, whatever the frames' length.
        let n = frame.samples_per_channel;
        let mut at = 0;
        while at < n {
            let end = (at + self.lofar.samples_to_period_end()).min(n);
            self.take(frame, at, end, out);
            let tracker = &mut self.tracker;
            let mut updated = false;
            self.lofar.take(frame, at..end, &mut |time_ns, found| {
                tracker.update(time_ns, found);
                updated = true;
            });
            if updated {
                self.follow_lines();
            }
            at = end;
        }
        self.stats.frames += 1;
        Ok(())
    }

    /// Forgets the partial window and every slot's memory (a new stream); the lines
    /// stay.
    fn restart(&mut self) {
        self.stats.samples_discarded += self.filled as u64;
        self.filled = 0;
        self.window_taken = 0;
        self.gate.reset();
        for slot in &mut self.slots {
            slot.forget();
        }
    }

    /// The tracker's events to the slots: ended lines free theirs, new lines take one,
    /// lines that drifted past their bin's edge move.
    fn follow_lines(&mut self) {
        let fs = self.sample_rate_hz;
        let bin_hz = fs / self.spectrum.fft_len() as f64;
        for k in 0..self.tracker.events().len() {
            let event = self.tracker.events()[k];
            match event {
                LineEvent::Ended { line, replaced } => {
                    if let Some(slot) = self.slots.iter_mut().find(|s| s.line == Some(line)) {
                        slot.line = None;
                        slot.forget();
                    }
                    tracing::info!(event = events::LINE_ENDED, line, replaced, "line ended");
                }
                LineEvent::Born { line } => {
                    let Some(f) = self.tracker.line(line).map(Line::frequency_hz) else {
                        continue;
                    };
                    let free = self.slots.iter().position(|s| s.line.is_none());
                    let bin = self.spectrum.nearest_bin(f, fs);
                    let (Some(s), Some(bin)) = (free, bin) else {
                        self.stats.lines_unplaced += 1;
                        continue;
                    };
                    self.place(s, line, bin, f);
                    tracing::info!(
                        event = events::LINE_CONFIRMED,
                        line,
                        frequency_hz = f,
                        "line confirmed"
                    );
                }
                LineEvent::Updated { line } => {
                    let Some(f) = self.tracker.line(line).map(Line::frequency_hz) else {
                        continue;
                    };
                    let Some(s) = self.slots.iter().position(|s| s.line == Some(line)) else {
                        continue;
                    };
                    let off = (f / bin_hz - self.slots[s].bin as f64).abs();
                    if off > 0.5 + BIN_HYSTERESIS {
                        if let Some(bin) = self.spectrum.nearest_bin(f, fs) {
                            self.stats.slots_moved += 1;
                            self.place(s, line, bin, f);
                        }
                    }
                }
            }
        }
    }

    /// Slot `s` to `line` at snapshot bin `bin` and `frequency_hz`, its memory forgotten.
    fn place(&mut self, s: usize, line: u32, bin: usize, frequency_hz: f64) {
        // `bin` came from `nearest_bin` and `s` is a slot: neither can be refused.
        let _ = self.spectrum.set_bin(s, bin);
        let slot = &mut self.slots[s];
        slot.line = Some(line);
        slot.bin = bin;
        slot.forget();
        let _ = slot.scanner.set_frequency(frequency_hz);
    }

    /// Samples `at..end` of a checked frame into snapshots and update windows.
    fn take(&mut self, frame: &FrameView, at: usize, end: usize, out: &mut Vec<LineBearing>) {
        let (snap, used) = (
            self.snapshot_samples,
            self.snapshots * self.snapshot_samples,
        );
        let mut taken = at;
        while taken < end {
            if self.filled == 0 {
                self.window_start_ns = self.continuity.time_at(0);
                // Slots placed during the last window take this one whole.
                for slot in &mut self.slots {
                    slot.active = slot.line.is_some();
                }
            }
            let count = if self.filled < used {
                let into = self.filled % snap;
                let count = (snap - into).min(end - taken);
                for m in 0..self.sensors {
                    // `check_frame` found every subarray channel held.
                    let held = frame.channel(self.first_channel + m).unwrap_or_default();
                    self.snapshot[m * snap + into..][..count]
                        .copy_from_slice(&held[taken..taken + count]);
                }
                if into + count == snap {
                    self.finish_snapshot();
                }
                count
            } else {
                (self.update_samples - self.filled).min(end - taken)
            };
            self.filled += count;
            taken += count;
            self.continuity.advance(count);
            if self.filled == self.update_samples {
                self.finish_window(out);
                self.filled = 0;
            }
        }
    }

    /// A full snapshot: its spectra into every active slot's covariance, unless the gate
    /// leaves it out.
    fn finish_snapshot(&mut self) {
        if !self.gate.admit(mean_square(&self.snapshot)) {
            self.stats.snapshots_rejected += 1;
            return;
        }
        if !self.slots.iter().any(|s| s.active) {
            return;
        }
        // Sizes were fixed at construction, so this cannot refuse.
        if !self.spectrum.process(&self.snapshot, &mut self.amplitudes) {
            return;
        }
        self.window_taken += 1;
        let sensors = self.sensors;
        for (s, slot) in self.slots.iter_mut().enumerate() {
            if slot.active {
                slot.covariance
                    .add_snapshot(&self.amplitudes[s * sensors..(s + 1) * sensors]);
            }
        }
    }

    fn finish_window(&mut self, out: &mut Vec<LineBearing>) {
        self.stats.updates += 1;
        let timestamp_ns = self
            .window_start_ns
            .saturating_add(self.continuity.offset_ns(self.update_samples as u64) / 2);
        let taken = std::mem::take(&mut self.window_taken);
        for slot in &mut self.slots {
            let (Some(line), true) = (slot.line, slot.active) else {
                continue;
            };
            let Some(frequency_hz) = self
                .tracker
                .line(line)
                .map(|l| l.frequency_at(timestamp_ns))
            else {
                continue;
            };
            match slot.estimate(timestamp_ns, frequency_hz, taken) {
                Some(Ok(bearing)) => {
                    self.stats.bearings += 1;
                    out.push(LineBearing { line, bearing });
                }
                Some(Err(error)) => {
                    self.stats.bearings_failed += 1;
                    tracing::warn!(
                        event = events::BEARING_FAILED,
                        line,
                        frequency_hz,
                        timestamp_ns,
                        %error,
                        "no bearing for this line's update"
                    );
                }
                None => self.stats.bearings_failed += 1,
            }
        }
    }
}
