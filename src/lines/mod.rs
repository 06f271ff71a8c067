//! Lines found, not configured (`bearing.frequencies_hz = "auto"`, issue 15 item 3): the
//! narrowband lines of the ships in `bearing.band_hz`, found in a long-integration spectrum
//! of the subarray (LOFAR), followed as their Doppler shift drifts, and each given the
//! bearing chain of the configured frequencies (snapshot spectra, remembered covariance
//! with forward-backward averaging and spatial smoothing, MUSIC).
//!
//! - [`lofar`]: [`LofarSpectrum`], frames to line detections once per integration period
//!   (Hann segments, one complex FFT per two sensors per segment, the sensors' powers
//!   averaged, normalised by a robust background: [`peaks`]).
//! - [`tracker`]: [`LineTracker`], detections to lines with stable ids, confirmed 3 of 4
//!   periods and ended after 3 missed, at most `bearing.max_lines` at once; each with its
//!   history of (time, frequency, SNR) for the later comparison with a ship's range rate.
//! - [`chain`]: [`LineBearings`], both, and a MUSIC chain per line slot: bearings per line.
//!
//! Imports base, config, dsp and bearing only.

pub mod chain;
pub mod line;
pub mod lofar;
pub mod peaks;
mod slots;
mod stream;
pub mod tracker;

#[cfg(test)]
mod tests;

pub use chain::LineBearings;
pub use line::{Line, LinePoint};
pub use lofar::{LofarSettings, LofarSpectrum, LofarStats};
pub use tracker::{LineEvent, LineTracker, TrackerSettings, TrackerStats};

/// One spectral line found in one integration period of the LOFAR spectrum.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LineDetection {
    /// UTC ns of the centre of the integration period.
    pub time_ns: i64,
    /// The peak's frequency, interpolated between bins, Hz.
    pub frequency_hz: f64,
    /// The detection SNR: 10 log10 of the peak's power above the background over the
    /// background's spread (a z-score). The incoherent averaging lifts it over
    /// `bin_snr_db` by 5 log10 of the independent averages: 12.3 dB for 23 sensors of
    /// white noise and 15 half-overlapping segments (Welch: 15 / (1 + 2 (14/15) / 9) a
    /// sensor).
    pub snr_db: f64,
    /// The line's power over the noise power in its LOFAR bin, per sensor, dB (the
    /// window's scalloping between bins corrected).
    pub bin_snr_db: f64,
}

/// One bearing of one line.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LineBearing {
    /// The line's id (`Line::id`).
    pub line: u32,
    /// Its bearing; `frequency_hz` is the line's frequency at the window's centre, as
    /// tracked (the latest detection moved along the drift rate).
    pub bearing: crate::bearing::Bearing,
}

/// Counters of the chain (the LOFAR stage's and the tracker's are their own).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct LineBearingStats {
    pub frames: u64,
    /// Frames refused (FrameError), not counted in `frames`.
    pub frames_dropped: u64,
    /// Update windows completed.
    pub updates: u64,
    /// Bearings produced over all lines.
    pub bearings: u64,
    /// Line updates that gave no bearing (silent or non-finite covariance).
    pub bearings_failed: u64,
    pub discontinuities: u64,
    /// Samples per channel of partial windows dropped at discontinuities.
    pub samples_discarded: u64,
    /// Snapshots left out by the snapshot gate.
    pub snapshots_rejected: u64,
    /// Slots moved to another snapshot bin as their line drifted (memory reset).
    pub slots_moved: u64,
    /// Confirmed lines given no slot: their frequency outside the snapshot spectrum.
    pub lines_unplaced: u64,
}

/// The line chain cannot be built with this configuration at this sample rate; names the
/// key to change.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinesError {
    #[error("config key `{key}`: {message}")]
    Invalid { key: &'static str, message: String },
    #[error(transparent)]
    Chain(#[from] crate::bearing::BearingError),
}
