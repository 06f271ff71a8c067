//! The long-integration spectrum of the subarray (LOFAR): per sensor, Hann-windowed
//! segments of `bearing.lofar_segment_s` taken every half segment, two sensors to one
//! complex FFT; their powers averaged over the sensors and over `bearing.lofar_integration_s`; once
//! per integration period the lines in `bearing.band_hz` ([`super::peaks`]).
//!
//! Segments tile each period from its start (the samples after the last whole segment
//! are not used), so that periods are exactly `lofar_integration_s` apart and a line's
//! detection is stamped at the centre of the period.

use std::ops::Range;
use std::sync::Arc;

use num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use serde::Serialize;

use super::peaks::{PeakFinder, BACKGROUND_BINS, GUARD_BINS};
use super::stream::Continuity;
use super::{LineDetection, LinesError};
use crate::base::frame::FrameView;
use crate::bearing::{check_frame, FrameError};
use crate::config::{ArrayConfig, BearingConfig};

/// The most samples per sensor of a segment: 20 s at 48 kHz (config holds the segment
/// to 20 s).
pub const MAX_SEGMENT_SAMPLES: usize = 1 << 20;

/// What the stage needs of the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct LofarSettings {
    /// Segment length, seconds: bins 1 / segment_s apart.
    pub segment_s: f64,
    /// Integration period, seconds (at least a segment).
    pub integration_s: f64,
    /// Where lines are looked for, [lowest, highest] Hz.
    pub band_hz: [f64; 2],
    /// Detection threshold: 10 log10 of the z-score.
    pub snr_db: f64,
    /// The most detections of one period (the strongest).
    pub max_detections: usize,
}

impl LofarSettings {
    /// The `[bearing]` keys of lines; at most `max_detections` lines a period.
    pub fn from_config(bearing: &BearingConfig, max_detections: usize) -> Self {
        LofarSettings {
            segment_s: bearing.lofar_segment_s,
            integration_s: bearing.lofar_integration_s,
            band_hz: bearing.band_hz,
            snr_db: bearing.line_snr_db,
            max_detections,
        }
    }
}

/// Counters of the stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LofarStats {
    pub frames: u64,
    /// Frames refused (FrameError).
    pub frames_dropped: u64,
    pub segments: u64,
    /// Integration periods completed.
    pub periods: u64,
    /// Line detections over all periods.
    pub detections: u64,
    /// Timestamp jumps that dropped the partial period.
    pub discontinuities: u64,
}

/// The LOFAR stage, built once: the complex FFT planned, every buffer sized; a frame
/// allocates nothing.
pub struct LofarSpectrum {
    sample_rate_hz: f64,
    channels: usize,
    first_channel: usize,
    sensors: usize,
    /// Samples per segment, between segment starts, per period.
    segment: usize,
    hop: usize,
    period: usize,
    /// A complex FFT of a segment, in place: two sensors at once (`transform_segment`).
    fft: Arc<dyn Fft<f32>>,
    buffer: Vec<Complex32>,
    scratch: Vec<Complex32>,
    /// Periodic Hann window of a segment.
    window: Vec<f32>,
    /// The last `segment` samples of each sensor, sensor-major, circular from `ring_at`.
    ring: Vec<f32>,
    ring_at: usize,
    /// Samples of the current period taken.
    filled: usize,
    period_start_ns: i64,
    /// Summed power of bins `first_bin..first_bin + power.len()` over the period's
    /// segments and the sensors.
    power: Vec<f64>,
    first_bin: usize,
    segments_in_period: u32,
    /// The last completed period's `power`, averaged (`period_power`).
    period_mean: Vec<f64>,
    peaks: PeakFinder,
    max_detections: usize,
    detections: Vec<LineDetection>,
    continuity: Continuity,
    stats: LofarStats,
}

impl LofarSpectrum {
    /// The stage for the subarray of `array` at `sample_rate_hz`. Errors name the key.
    pub fn new(
        array: &ArrayConfig,
        settings: &LofarSettings,
        sample_rate_hz: f64,
    ) -> Result<Self, LinesError> {
        let invalid = |key, message| LinesError::Invalid { key, message };
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(invalid(
                "bearing.lofar_segment_s",
                format!("sample rate {sample_rate_hz} Hz is not a positive finite rate"),
            ));
        }
        if array.sensors == 0
            || array
                .first_channel
                .checked_add(array.sensors)
                .is_none_or(|end| end > array.channels)
        {
            return Err(invalid(
                "array.sensors",
                format!(
                    "subarray of {} sensors from channel {} in {} channels",
                    array.sensors, array.first_channel, array.channels
                ),
            ));
        }
        let segment = (settings.segment_s * sample_rate_hz).round();
        if !(segment >= 16.0 && segment <= MAX_SEGMENT_SAMPLES as f64) {
            return Err(invalid(
                "bearing.lofar_segment_s",
                format!(
                    "{} s is {segment} samples at {sample_rate_hz} Hz, not 16 to \
                     {MAX_SEGMENT_SAMPLES}",
                    settings.segment_s
                ),
            ));
        }
        let segment = segment as usize;
        let hop = segment / 2;
        let period = (settings.integration_s * sample_rate_hz).round();
        if !(period >= segment as f64 && period < 1e12) {
            return Err(invalid(
                "bearing.lofar_integration_s",
                format!(
                    "{} s is shorter than one segment ({} s)",
                    settings.integration_s, settings.segment_s
                ),
            ));
        }
        let period = period as usize;
        let bin_hz = sample_rate_hz / segment as f64;
        let [low, high] = settings.band_hz;
        let (low_bin, high_bin) = ((low / bin_hz).ceil(), (high / bin_hz).floor());
        // Interpolation needs a bin either side, all within (0, segment / 2).
        let top = (segment / 2) as f64 - 2.0;
        if !(low_bin >= 2.0 && high_bin <= top && high_bin >= low_bin) {
            return Err(invalid(
                "bearing.band_hz",
                format!(
                    "[{low}, {high}] Hz is not within bins 2 to {top} of {bin_hz} Hz at \
                     {sample_rate_hz} Hz (below the Nyquist frequency {} Hz)",
                    sample_rate_hz / 2.0
                ),
            ));
        }
        let (low_bin, high_bin) = (low_bin as usize, high_bin as usize);
        // The background windows reach beyond the band, within bins 1..segment / 2.
        let reach = GUARD_BINS + BACKGROUND_BINS;
        let first_bin = low_bin.saturating_sub(reach).max(1);
        let last_bin = (high_bin + reach).min(segment / 2 - 1);
        let band: Range<usize> = (low_bin - first_bin)..(high_bin - first_bin + 1);
        let fft = FftPlanner::<f32>::new().plan_fft_forward(segment);
        let window = (0..segment)
            .map(|t| {
                let phase = 2.0 * std::f64::consts::PI * t as f64 / segment as f64;
                (0.5 * (1.0 - phase.cos())) as f32
            })
            .collect();
        Ok(LofarSpectrum {
            sample_rate_hz,
            channels: array.channels,
            first_channel: array.first_channel,
            sensors: array.sensors,
            segment,
            hop,
            period,
            buffer: vec![Complex32::new(0.0, 0.0); segment],
            scratch: vec![Complex32::new(0.0, 0.0); fft.get_inplace_scratch_len()],
            fft,
            window,
            ring: vec![0.0; array.sensors * segment],
            ring_at: 0,
            filled: 0,
            period_start_ns: 0,
            power: vec![0.0; last_bin - first_bin + 1],
            first_bin,
            segments_in_period: 0,
            period_mean: vec![0.0; last_bin - first_bin + 1],
            peaks: PeakFinder::new(band, settings.snr_db),
            max_detections: settings.max_detections,
            detections: Vec::with_capacity(settings.max_detections),
            continuity: Continuity::new(sample_rate_hz),
            stats: LofarStats::default(),
        })
    }

    pub fn stats(&self) -> &LofarStats {
        &self.stats
    }

    /// Bin spacing, Hz.
    pub fn bin_hz(&self) -> f64 {
        self.sample_rate_hz / self.segment as f64
    }

    /// Segments averaged in a period.
    pub fn segments_per_period(&self) -> usize {
        (self.period - self.segment) / self.hop.max(1) + 1
    }

    /// The integration period, ns.
    pub fn period_ns(&self) -> i64 {
        self.continuity.offset_ns(self.period as u64)
    }

    /// Takes a frame; appends the detections of every integration period it completes,
    /// in time order. A refused frame changes nothing but `frames_dropped`.
    pub fn process(
        &mut self,
        frame: &FrameView,
        out: &mut Vec<LineDetection>,
    ) -> Result<(), FrameError> {
        self.process_with(frame, &mut |_, found| out.extend_from_slice(found))
    }

    /// As [`Self::process`], calling `on_period(centre_ns, detections)` at the end of
    /// every integration period, with or without detections (a tracker counts the
    /// periods a line was missed in).
    pub fn process_with(
        &mut self,
        frame: &FrameView,
        on_period: &mut dyn FnMut(i64, &[LineDetection]),
    ) -> Result<(), FrameError> {
        if let Err(e) = self.check(frame) {
            self.stats.frames_dropped += 1;
            return Err(e);
        }
        self.begin_frame(frame);
        self.take(frame, 0..frame.samples_per_channel, on_period);
        Ok(())
    }

    pub(crate) fn check(&self, frame: &FrameView) -> Result<(), FrameError> {
        check_frame(
            frame,
            self.channels,
            self.sample_rate_hz,
            self.first_channel,
            self.sensors,
        )
    }

    /// Starts a checked frame: a timestamp jump drops the partial period (false).
    pub(crate) fn begin_frame(&mut self, frame: &FrameView) -> bool {
        self.stats.frames += 1;
        let continues = self.continuity.begin(frame.timestamp_ns);
        if !continues {
            self.stats.discontinuities += 1;
            self.restart_period();
        }
        continues
    }

    /// Samples until the current period ends.
    pub(crate) fn samples_to_period_end(&self) -> usize {
        self.period - self.filled
    }

    /// Takes the samples `range` of every subarray channel of a checked frame.
    pub(crate) fn take(
        &mut self,
        frame: &FrameView,
        range: Range<usize>,
        on_period: &mut dyn FnMut(i64, &[LineDetection]),
    ) {
        let mut at = range.start;
        while at < range.end {
            if self.filled == 0 {
                self.period_start_ns = self.continuity.time_at(0);
            }
            // The next segment end (segments end at segment + j hop), or the period's.
            let next = if self.filled < self.segment {
                self.segment
            } else {
                self.segment + ((self.filled - self.segment) / self.hop + 1) * self.hop
            };
            let event = next.min(self.period);
            let count = (event - self.filled).min(range.end - at);
            for m in 0..self.sensors {
                // `check` found every subarray channel held.
                let held = frame.channel(self.first_channel + m).unwrap_or_default();
                let src = &held[at..at + count];
                let ring = &mut self.ring[m * self.segment..(m + 1) * self.segment];
                let first = (self.segment - self.ring_at).min(count);
                ring[self.ring_at..self.ring_at + first].copy_from_slice(&src[..first]);
                ring[..count - first].copy_from_slice(&src[first..]);
            }
            self.ring_at = (self.ring_at + count) % self.segment;
            self.filled += count;
            at += count;
            self.continuity.advance(count);
            if self.filled == next && next <= self.period {
                self.transform_segment();
            }
            if self.filled == self.period {
                self.finish_period(on_period);
            }
        }
    }

    /// The last `segment` samples of every sensor: windowed, transformed, their powers
    /// added. Two sensors share one complex FFT, `a + i b`: for bins 0 < k < n / 2,
    /// |A_k|^2 + |B_k|^2 = (|Z_k|^2 + |Z_{n-k}|^2) / 2, with no separation of the two
    /// spectra (a real FFT per sensor spent half its time untangling every bin: 11.5% of
    /// the 20-line chain's profile against 11.8% in its complex FFT). An odd
    /// last sensor goes alone with b = 0, where the same sum is |A_k|^2.
    fn transform_segment(&mut self) {
        let (n, at) = (self.segment, self.ring_at);
        for m in (0..self.sensors).step_by(2) {
            let a = &self.ring[m * n..(m + 1) * n];
            // Oldest first: ring[at..], then ring[..at] (plain loops: they vectorise).
            let (a_newest, a_oldest) = a.split_at(at);
            let (head, tail) = self.buffer.split_at_mut(n - at);
            let (w_head, w_tail) = self.window.split_at(n - at);
            if m + 1 < self.sensors {
                let b = &self.ring[(m + 1) * n..(m + 2) * n];
                let (b_newest, b_oldest) = b.split_at(at);
                for (((z, &x), &y), &w) in head.iter_mut().zip(a_oldest).zip(b_oldest).zip(w_head) {
                    *z = Complex32::new(x * w, y * w);
                }
                for (((z, &x), &y), &w) in tail.iter_mut().zip(a_newest).zip(b_newest).zip(w_tail) {
                    *z = Complex32::new(x * w, y * w);
                }
            } else {
                for ((z, &x), &w) in head.iter_mut().zip(a_oldest).zip(w_head) {
                    *z = Complex32::new(x * w, 0.0);
                }
                for ((z, &x), &w) in tail.iter_mut().zip(a_newest).zip(w_tail) {
                    *z = Complex32::new(x * w, 0.0);
                }
            }
            self.fft
                .process_with_scratch(&mut self.buffer, &mut self.scratch);
            let (first, len) = (self.first_bin, self.power.len());
            let up = &self.buffer[first..first + len];
            // Bins n - k for k = first.., in falling order; first >= 1, so within 1..n.
            let down = self.buffer[n - (first + len - 1)..n - first + 1]
                .iter()
                .rev();
            for ((p, zk), zn) in self.power.iter_mut().zip(up).zip(down) {
                *p += 0.5 * (f64::from(zk.norm_sqr()) + f64::from(zn.norm_sqr()));
            }
        }
        self.segments_in_period += 1;
        self.stats.segments += 1;
    }

    /// Each bin's power of the last completed period, averaged over its segments and the
    /// sensors (what its lines were found in), from bin `.0`; empty before the first
    /// period.
    pub fn period_power(&self) -> (usize, &[f64]) {
        if self.stats.periods == 0 {
            return (self.first_bin, &[]);
        }
        (self.first_bin, &self.period_mean)
    }

    fn finish_period(&mut self, on_period: &mut dyn FnMut(i64, &[LineDetection])) {
        let centre_ns = self
            .period_start_ns
            .saturating_add(self.continuity.offset_ns(self.period as u64) / 2);
        let scale = 1.0 / (f64::from(self.segments_in_period.max(1)) * self.sensors as f64);
        for p in &mut self.power {
            *p *= scale;
        }
        self.detections.clear();
        self.peaks.find(
            &self.power,
            self.first_bin,
            self.bin_hz(),
            centre_ns,
            self.max_detections,
            &mut self.detections,
        );
        self.period_mean.copy_from_slice(&self.power);
        self.stats.periods += 1;
        self.stats.detections += self.detections.len() as u64;
        on_period(centre_ns, &self.detections);
        self.restart_period();
    }

    /// Forgets the partial period.
    fn restart_period(&mut self) {
        self.filled = 0;
        self.ring_at = 0;
        self.segments_in_period = 0;
        self.power.fill(0.0);
    }
}
