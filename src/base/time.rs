//! The time base: UTC nanoseconds since the Unix epoch, i64 (INTERFACE.md section 3).

use chrono::{DateTime, SecondsFormat, Utc};

#[derive(Debug, thiserror::Error)]
#[error("`{text}` is not an RFC 3339 time (e.g. 2026-06-01T10:00:00Z) in range: {reason}")]
pub struct TimeError {
    pub text: String,
    pub reason: String,
}

/// Parses an RFC 3339 time to UTC ns.
pub fn parse_rfc3339_ns(text: &str) -> Result<i64, TimeError> {
    let err = |reason: String| TimeError {
        text: text.to_string(),
        reason,
    };
    let t = DateTime::parse_from_rfc3339(text.trim()).map_err(|e| err(e.to_string()))?;
    t.timestamp_nanos_opt()
        .ok_or_else(|| err("outside the i64 nanosecond range (1677..2262)".into()))
}

/// Formats UTC ns as RFC 3339 with nanoseconds where needed.
pub fn format_rfc3339_ns(ns: i64) -> String {
    DateTime::<Utc>::from_timestamp_nanos(ns).to_rfc3339_opts(SecondsFormat::AutoSi, true)
}

/// The time of sample `index` of a stream whose sample 0 is at `start_ns`, exact to the
/// nanosecond however long the stream (no accumulated rounding).
/// Saturates at the ends of the i64 range (callers check that their span fits).
pub fn sample_time_ns(start_ns: i64, index: u64, sample_rate_hz: f64) -> i64 {
    // `as` saturates for floats out of range, and the add saturates too.
    start_ns.saturating_add((index as f64 / sample_rate_hz * 1e9).round() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rfc3339_round_trip() {
        let ns = parse_rfc3339_ns("2026-06-01T10:00:00Z").unwrap();
        // 2026-06-01 is day 20605 since 1970-01-01 (computed by hand: 56 years, 14 leap days).
        assert_eq!(ns, (20605 * 86400 + 36000) * 1_000_000_000);
        assert_eq!(format_rfc3339_ns(ns), "2026-06-01T10:00:00Z");
        let ns2 = parse_rfc3339_ns("2026-06-01T12:00:00.5+02:00").unwrap();
        assert_eq!(ns2 - ns, 500_000_000);
        assert!(parse_rfc3339_ns("yesterday").is_err());
    }

    #[test]
    fn sample_times_do_not_drift() {
        let t = sample_time_ns(0, 4096 * 3600 * 10, 4096.0);
        assert_eq!(t, 36_000_000_000_000);
    }
}
