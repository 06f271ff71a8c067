//! GPS fixes: as the receiver gives them (geodetic) and placed in the array's local
//! East-North frame.

/// A GPS fix in geodetic coordinates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fix {
    /// UTC ns of the fix.
    pub timestamp_ns: i64,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    /// GGA fix quality (0 = invalid); RMC status A is reported as 1.
    pub quality: u32,
    /// Horizontal dilution of precision; NaN when unknown.
    pub hdop: f32,
    /// Which ship; 0 where there is one.
    pub source_id: u32,
}

/// A fix in the array's local frame: x East, y North, metres from subarray sensor 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LocalFix {
    pub timestamp_ns: i64,
    pub x_m: f64,
    pub y_m: f64,
}
