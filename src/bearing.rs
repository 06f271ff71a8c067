//! Bearings: per update window and frequency, the MUSIC estimate of xi.

/// One bearing (CONVENTIONS sections 1 and 3).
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
    /// Snapshots in the update window.
    pub snapshots: u32,
}
