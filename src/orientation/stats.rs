//! The counts of every method (fixes taken or skipped, bearings of no configured
//! frequency) and each method's own, as plain data below both methods (each method fills
//! its own; the neutral [`EstimatorStats`] names them all without importing a method).

use serde::{Deserialize, Serialize};

use crate::base::fix::LocalFix;

/// The counts of every method: fixes taken or skipped, bearings of no configured
/// frequency, and the method's own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimatorStats {
    /// Fixes accepted.
    pub fixes: u64,
    /// Fixes skipped: older than the previous fix.
    pub fixes_out_of_order: u64,
    /// Fixes skipped: same timestamp as the previous fix.
    pub fixes_duplicate: u64,
    /// Fixes skipped: non-finite position.
    pub fixes_invalid: u64,
    /// Bearings of a frequency that is not configured.
    pub bearings_unknown_frequency: u64,
    /// Inputs the estimate is made of, taken here (not restored): paper pairs formed,
    /// sine bearings accepted.
    pub inputs: u64,
    pub detail: StatsDetail,
}

/// The counts only one method has.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StatsDetail {
    Paper(PairingStats),
    Sine(SineStats),
}

impl EstimatorStats {
    pub fn new(detail: StatsDetail) -> EstimatorStats {
        EstimatorStats {
            fixes: 0,
            fixes_out_of_order: 0,
            fixes_duplicate: 0,
            fixes_invalid: 0,
            bearings_unknown_frequency: 0,
            inputs: 0,
            detail,
        }
    }

    /// The sine fit's counts (none under another method).
    pub fn sine(&self) -> Option<&SineStats> {
        match &self.detail {
            StatsDetail::Sine(s) => Some(s),
            StatsDetail::Paper(_) => None,
        }
    }

    /// The paper's pairing counts, per frequency (none under another method).
    pub fn pairing(&self) -> Option<&PairingStats> {
        match &self.detail {
            StatsDetail::Paper(p) => Some(p),
            StatsDetail::Sine(_) => None,
        }
    }
}

/// The order check both methods apply to fixes: time order, no repeats, finite
/// positions; what it skips is counted in `stats`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FixOrder {
    last_ns: Option<i64>,
}

impl FixOrder {
    /// Whether `fix` is taken (counted as accepted) or skipped (counted by reason).
    pub fn accept(&mut self, fix: &LocalFix, stats: &mut EstimatorStats) -> bool {
        if !(fix.x_m.is_finite() && fix.y_m.is_finite()) {
            stats.fixes_invalid += 1;
            return false;
        }
        match self.last_ns {
            Some(last) if fix.timestamp_ns < last => {
                stats.fixes_out_of_order += 1;
                return false;
            }
            Some(last) if fix.timestamp_ns == last => {
                stats.fixes_duplicate += 1;
                return false;
            }
            _ => {}
        }
        self.last_ns = Some(fix.timestamp_ns);
        stats.fixes += 1;
        true
    }
}

/// The paper method's own counts.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PairingStats {
    /// Fixes that came after some of the bearings they needed had left the buffer (the
    /// lost cells are counted per frequency in `cells_too_late`).
    pub fixes_too_late: u64,
    /// In config order.
    pub per_frequency: Vec<FrequencyPairingStats>,
}

/// Counts of one frequency's pairing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FrequencyPairingStats {
    pub frequency_hz: f64,
    /// Bearings accepted.
    pub bearings: u64,
    /// Bearings skipped because they were older than the previous bearing of this frequency.
    pub bearings_out_of_order: u64,
    /// Bearings skipped because they had the same timestamp as the previous one.
    pub bearings_duplicate: u64,
    /// Bearings skipped because xi was not finite.
    pub bearings_invalid: u64,
    /// Bearings dropped from the buffer once no fix could still need them (not a loss).
    pub bearings_retired: u64,
    /// (fix, lag) cells paired with a bearing.
    pub pairs: u64,
    /// (fix, lag) cells final with no bearing within half an update of t + k U.
    pub cells_without_bearing: u64,
    /// (fix, lag) cells exactly between two bearings: no nearest one, no pair.
    pub cells_tied: u64,
    /// (fix, lag) cells that could not be decided because the fix came after the bearings
    /// it needed had left the buffer.
    pub cells_too_late: u64,
    /// Times the auto-side surface was rebuilt because the better fixed side changed
    /// (kept by the estimator; 0 unless side = auto).
    pub side_rebuilds: u64,
}

/// Counts of the sine estimator's inputs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SineStats {
    pub track: TrackStats,
    /// Bearings dropped from the front to stay within `orientation.bearings_kept`.
    pub bearings_dropped_oldest: u64,
    /// Bearings older than the newest of their frequency (left out).
    pub bearings_out_of_order: u64,
    /// Bearings with a non-finite xi (left out).
    pub bearings_invalid: u64,
    /// Bearings where MUSIC's strongest peak was not the calibration ship's, so a weaker
    /// one was taken (another ship louder for a while: `sine::peak_choice`).
    pub bearings_other_peak: u64,
    /// Bearings none of whose peaks was the calibration ship's (outside the gate of the
    /// combined estimate's prediction, or agreeing with no other frequency): left out.
    #[serde(default)]
    pub bearings_no_peak: u64,
    /// Bearings whose peak was chosen by the combined estimate's prediction (the others by
    /// the agreement of the frequencies of their update).
    #[serde(default)]
    pub peaks_by_prediction: u64,
    /// Updates in which two or more frequencies agreed on a peak.
    #[serde(default)]
    pub updates_agreed: u64,
    pub refits: u64,
}

/// Counts of the track's fixes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrackStats {
    pub accepted: u64,
    /// Fixes implying an impossible speed or acceleration (GPS jumps), left out.
    pub rejected_jump: u64,
    /// Fixes not after the newest (out of order or repeated), left out.
    pub rejected_order: u64,
    /// Fixes dropped from the front to stay within `orientation.fixes_kept`.
    pub dropped_oldest: u64,
    /// Times the jump filter restarted from a fix after repeated rejections.
    pub reanchored: u64,
}
