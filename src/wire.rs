//! The iceoryx2 message types (INTERFACE.md section 6), the one home of every layout that
//! crosses a process boundary. `deploy/include/sonorient.h` declares the same types for C
//! and C++ clients; `tests/integration/wire_header.rs` checks the two against each other.
//!
//! All `#[repr(C)]`, little-endian host order, no padding (fields ordered so that none is
//! needed), each with its iceoryx2 type name. Inputs (frames, fixes) are fixed by the
//! conventions; outputs (bearings, orientation) are sonorient's own.

use iceoryx2::prelude::ZeroCopySend;

/// `layout_version` of every message type here.
pub const LAYOUT_VERSION: u32 = 1;
/// `layout_version` of [`SonorientEstimateDetail`]: 2 since it carries the next leg
/// (issue 17).
pub const ESTIMATE_DETAIL_LAYOUT_VERSION: u32 = 2;
/// Per-frequency slots in [`SonorientOrientation`]; `bearing.frequencies_hz` may list no
/// more for the live daemon.
pub const MAX_FREQUENCIES: usize = 16;

/// User header of a frame on `sonorient/frames`; the payload is `[f32]`, channel-major
/// (sample s of channel c at c * samples_per_channel + s).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("SonorientFrameHeader")]
pub struct SonorientFrameHeader {
    pub layout_version: u32,
    pub channels: u32,
    pub samples_per_channel: u32,
    /// 0; reserved.
    pub flags: u32,
    /// +1 per frame from one publisher; a restarted publisher may start anywhere.
    pub sequence: u64,
    /// UTC ns of the first sample.
    pub timestamp_ns: i64,
    pub sample_rate_hz: f64,
}

impl Default for SonorientFrameHeader {
    fn default() -> Self {
        SonorientFrameHeader {
            layout_version: LAYOUT_VERSION,
            channels: 0,
            samples_per_channel: 0,
            flags: 0,
            sequence: 0,
            timestamp_ns: 0,
            sample_rate_hz: 0.0,
        }
    }
}

/// A GPS fix on `sonorient/gps`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("SonorientGpsFix")]
pub struct SonorientGpsFix {
    pub layout_version: u32,
    /// GGA fix quality (0 = invalid).
    pub quality: u32,
    pub timestamp_ns: i64,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    /// NaN when unknown.
    pub hdop: f32,
    /// Which ship; 0 where there is one.
    pub source_id: u32,
}

/// A bearing on `sonorient/bearings`: one per update window and frequency.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("SonorientBearing")]
pub struct SonorientBearing {
    pub layout_version: u32,
    /// Index of the frequency in `bearing.frequencies_hz`.
    pub frequency_index: u32,
    /// UTC ns of the centre of the update window.
    pub timestamp_ns: i64,
    pub frequency_hz: f64,
    /// Sine of the arrival azimuth from broadside; > 0 towards higher sensor numbers.
    pub xi: f64,
    /// MUSIC peak over the pseudospectrum's median, dB.
    pub peak_over_floor_db: f32,
    /// Largest covariance eigenvalue over the noise eigenvalues' mean, dB.
    pub eigen_ratio_db: f32,
    pub snapshots: u32,
    /// 0; reserved.
    pub flags: u32,
}

/// The best cell of one frequency, inside [`SonorientOrientation`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("SonorientFrequencyEstimate")]
pub struct SonorientFrequencyEstimate {
    pub frequency_hz: f64,
    /// Degrees clockwise from North of the array axis n, in (-180, 180].
    pub orientation_deg: f64,
    pub lag_s: f64,
    pub eta: f64,
    /// The fit's residual as an angle, degrees: paper 2 asin(Delta / 2) of the best cell;
    /// sine asin of the weighted RMS xi residual.
    pub delta_deg: f64,
    /// Inputs in the estimate: paper the pairs of the best cell; sine the bearings used.
    pub pairs: u64,
    /// 95% interval of orientation_deg, degrees; NaN when there is none (the paper's
    /// per-frequency cells).
    pub ci95_lo_deg: f64,
    pub ci95_hi_deg: f64,
}

/// The current estimate on `sonorient/orientation` (history 1: a late subscriber gets it).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("SonorientOrientation")]
pub struct SonorientOrientation {
    pub layout_version: u32,
    /// Valid entries at the front of `per_frequency`.
    pub frequencies: u32,
    /// UTC ns of the newest bearing or fix the estimate has seen.
    pub timestamp_ns: i64,
    /// The circular mean of the per-frequency orientations, degrees (-180, 180].
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    pub lag_s: f64,
    pub eta: f64,
    pub delta_deg: f64,
    pub pairs: u64,
    /// +1 per estimate published by one daemon run.
    pub sequence: u64,
    /// 95% interval of orientation_deg, degrees; NaN when there is none.
    pub ci95_lo_deg: f64,
    pub ci95_hi_deg: f64,
    /// What is wrong with the estimate, one bit per code (`orientation::warnings::CODES`:
    /// 1 eta out of range, 2 interval wider than 10 deg); 0 for a sound estimate.
    pub warnings: u32,
    /// Where the run stands (`orientation::progress`): bit 4 assessed (the sine method; 0
    /// for the paper's), bit 1 the lag determined, bit 2 the target met (the lag
    /// determined and the half-width within `orientation.target_ci_deg`).
    pub progress: u32,
    pub per_frequency: [SonorientFrequencyEstimate; MAX_FREQUENCIES],
}

impl SonorientOrientation {
    /// The valid per-frequency entries.
    pub fn frequencies(&self) -> &[SonorientFrequencyEstimate] {
        &self.per_frequency[..(self.frequencies as usize).min(MAX_FREQUENCIES)]
    }
}

/// One frequency's part in the estimate, beside its `SonorientFrequencyEstimate`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("SonorientFrequencyDetail")]
pub struct SonorientFrequencyDetail {
    /// `FREQUENCY_KEPT` (in the combined estimate) or `FREQUENCY_DISAGREES` (left out).
    pub state: u32,
    /// 1 when eta lies within [orientation.eta_min, eta_max].
    pub eta_in_range: u32,
    /// +1 the ship on the right of n, -1 on the left, 0 mixed.
    pub side: i32,
    pub reserved: u32,
    /// Inputs in its estimate (paper pairs of the best cell, sine bearings used).
    pub inputs_used: u64,
    /// Inputs left out or given less than half their weight (paper: pairs of the best lag
    /// with |xi / eta| > 1; sine: downweighted by the robust loss).
    pub inputs_excluded: u64,
}

/// The frequency is in the combined estimate.
pub const FREQUENCY_KEPT: u32 = 1;
/// Left out of the combination: it disagrees with the others beyond chi-square(1) 99.9%.
pub const FREQUENCY_DISAGREES: u32 = 2;

/// On `{service_root}/estimate_detail` (history 1), after each `SonorientOrientation` of
/// the same `sequence`: what a person reads beside the numbers (which frequencies were
/// combined, the method), for `sonorient web` and tools.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("SonorientEstimateDetail")]
pub struct SonorientEstimateDetail {
    pub layout_version: u32,
    /// Valid entries at the front of `per_frequency`.
    pub frequencies: u32,
    /// The `sequence` of the orientation message it belongs to.
    pub sequence: u64,
    /// `METHOD_PAPER` or `METHOD_SINE`.
    pub method: u32,
    pub reserved: u32,
    pub per_frequency: [SonorientFrequencyDetail; MAX_FREQUENCIES],
    /// The course for the next leg that shrinks the interval most (degrees clockwise from
    /// North, [0, 360)), its duration (s) and the orientation's 95% half-width predicted
    /// after it (degrees); NaN when none is planned (the paper method, traffic, no track).
    pub next_leg_course_deg: f64,
    pub next_leg_duration_s: f64,
    pub next_leg_half_width_deg: f64,
}

pub const METHOD_PAPER: u32 = 1;
pub const METHOD_SINE: u32 = 2;
/// Ships of opportunity (`bearing.frequencies_hz = "auto"` with AIS): no per-frequency
/// entries; the ships are on `{service_root}/traffic`.
pub const METHOD_TRAFFIC: u32 = 3;

impl SonorientEstimateDetail {
    /// The valid per-frequency entries.
    pub fn frequencies(&self) -> &[SonorientFrequencyDetail] {
        &self.per_frequency[..(self.frequencies as usize).min(MAX_FREQUENCIES)]
    }
}

/// Ingest health on `{service_root}/status`, published by the daemon about once a second
/// (history 1) for `sonorient watch` and monitoring.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("SonorientStatus")]
pub struct SonorientStatus {
    pub layout_version: u32,
    /// 0 running, 1 stopping.
    pub state: u32,
    /// UTC ns when this status was made.
    pub timestamp_ns: i64,
    /// UTC ns of the last frame's first sample and of the last fix accepted; 0 if none.
    pub last_frame_ns: i64,
    pub last_fix_ns: i64,
    /// Frames per second received over the last status interval.
    pub frame_rate_hz: f64,
    pub frames: u64,
    /// Frames lost between sequence numbers of one publisher.
    pub sequence_gaps: u64,
    /// Frames rejected, by reason.
    pub frames_rejected_channels: u64,
    pub frames_rejected_sample_rate: u64,
    pub frames_rejected_non_finite: u64,
    pub frames_rejected_empty: u64,
    /// Header and payload disagree, or a layout_version the daemon does not know.
    pub frames_rejected_malformed: u64,
    pub fixes: u64,
    /// Fixes rejected, by reason.
    pub fixes_rejected_quality: u64,
    pub fixes_rejected_range: u64,
    pub fixes_rejected_backwards: u64,
    pub fixes_rejected_speed: u64,
    pub fixes_rejected_malformed: u64,
    pub bearings: u64,
    /// Inputs of this calibration run, including those reloaded from the journal: paper
    /// the pairs joined; sine the bearings taken.
    pub pairs: u64,
    /// Times the frame stream restarted (timestamp jump or a new publisher).
    pub stream_restarts: u64,
    /// Frame arrival (received by the ingest thread) to bearing published, over the last
    /// `latency_bearings` bearings (at most 1024): median and 99th percentile,
    /// microseconds; both 0 while `latency_bearings` is 0.
    pub latency_median_us: f64,
    pub latency_p99_us: f64,
    pub latency_bearings: u64,
}

/// Ship slots in [`SonorientTraffic`]: the ships whose fits go on (more are fitted, the
/// message carries the first).
pub const MAX_TRAFFIC_SHIPS: usize = 16;

/// One ship's fit going on, inside [`SonorientTraffic`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, serde::Serialize)]
#[type_name("SonorientTrafficShip")]
pub struct SonorientTrafficShip {
    pub mmsi: u32,
    /// Lines tied to it and fitted.
    pub lines: u32,
    /// 1 in the joint estimate; 0 left out (at odds with the other ships).
    pub in_combination: u32,
    pub reserved: u32,
    /// Its own fit: orientation, 95% interval (NaN when none), its own lag.
    pub orientation_deg: f64,
    pub ci95_lo_deg: f64,
    pub ci95_hi_deg: f64,
    pub lag_s: f64,
    /// Its orientation at the lag all ships share, degrees.
    pub orientation_at_common_lag_deg: f64,
    /// Bearings its fit used.
    pub bearings: u64,
}

/// On `{service_root}/traffic` (history 1), after each `SonorientOrientation` of the
/// traffic estimate, same `sequence`: the ships behind it, the passes held and a turn of
/// the array if the passes show one.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("SonorientTraffic")]
pub struct SonorientTraffic {
    pub layout_version: u32,
    /// Valid entries at the front of `ship`.
    pub ships: u32,
    /// The `sequence` of the orientation message it belongs to.
    pub sequence: u64,
    /// Fits and passes in the joint estimate.
    pub ships_used: u32,
    /// Ended passes held.
    pub passes: u32,
    /// 1 when the passes show a turn of the array (the estimate is then the array's since).
    pub change: u32,
    /// Ships in the fleet (reporting within `ais.max_range_m`).
    pub ships_heard: u32,
    /// The turn lies between these, acquisition-clock ns (0 without a change).
    pub change_after_ns: i64,
    pub change_before_ns: i64,
    /// The orientation before and after the turn, with 1 sigma, degrees (NaN without).
    pub before_deg: f64,
    pub before_sigma_deg: f64,
    pub after_deg: f64,
    pub after_sigma_deg: f64,
    /// 95% half-width of the shared lag, seconds.
    pub lag_ci95_s: f64,
    /// Lines that gave a bearing, tied to a ship, following no AIS ship, ambiguous.
    pub lines: u64,
    pub lines_associated: u64,
    pub lines_without_ship: u64,
    pub lines_ambiguous: u64,
    /// AIS positions taken in, and refused by the fleet (glitch, range, full).
    pub ais_positions: u64,
    pub ais_refused: u64,
    pub ship: [SonorientTrafficShip; MAX_TRAFFIC_SHIPS],
}

impl SonorientTraffic {
    /// The valid ship entries.
    pub fn ships(&self) -> &[SonorientTrafficShip] {
        &self.ship[..(self.ships as usize).min(MAX_TRAFFIC_SHIPS)]
    }
}
