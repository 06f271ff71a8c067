//! gpsd's JSON protocol (<https://gpsd.gitlab.io/gpsd/gpsd_json.html>) as a client reads it:
//! one JSON object a line; TPV reports become fixes, every other class is counted and left
//! (AIS reports are for the AIS reader). The fix time is the report's `time`, the UTC of
//! the fix, never the time it arrived.

use serde::Deserialize;

use crate::base::fix::Fix;
use crate::base::time::parse_rfc3339_ns;

/// What a client sends to have gpsd stream JSON reports.
pub const WATCH_JSON: &[u8] = b"?WATCH={\"enable\":true,\"json\":true};\n";

/// The longest report line kept (gpsd's own limit for a JSON report is 10240 bytes).
pub const MAX_LINE_BYTES: usize = 16 * 1024;

/// What happened to the lines of a gpsd stream. Every line lands in exactly one field.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct GpsdStats {
    pub lines: u64,
    /// TPV reports with a fix, a time and a position.
    pub fixes: u64,
    /// TPV reports without a fix (mode 0 or 1) or without time or position.
    pub no_fix: u64,
    /// Lines that are not a JSON object with a `class`, or a TPV with bad fields.
    pub unparsable: u64,
    /// Other classes (VERSION, DEVICES, WATCH, SKY, AIS, ...).
    pub other: u64,
}

#[derive(Deserialize)]
struct Report<'a> {
    class: &'a str,
}

/// The TPV fields a fix needs (gpsd 3.x). `status` is 1 unless the receiver says more.
#[derive(Deserialize)]
struct Tpv<'a> {
    #[serde(default)]
    mode: u32,
    #[serde(default)]
    status: Option<u32>,
    time: Option<&'a str>,
    lat: Option<f64>,
    lon: Option<f64>,
}

/// GGA fix quality of a TPV: mode 2 or 3 is a fix; gpsd's status says what kind
/// (2 DGPS, 3 RTK fixed, 4 RTK float, 5/6 dead reckoning, 8 simulated); 0 without a fix.
fn quality(mode: u32, status: Option<u32>) -> u32 {
    if mode < 2 {
        return 0;
    }
    match status {
        Some(2) => 2,
        Some(3) => 4,
        Some(4) => 5,
        Some(5) | Some(6) => 6,
        Some(8) => 8, // simulated, as GGA says it
        _ => 1,
    }
}

/// A gpsd report stream's parser; `source_id` goes into every fix.
#[derive(Debug, Clone, Default)]
pub struct GpsdReader {
    pub source_id: u32,
    stats: GpsdStats,
}

impl GpsdReader {
    pub fn new(source_id: u32) -> Self {
        GpsdReader {
            source_id,
            stats: GpsdStats::default(),
        }
    }

    pub fn stats(&self) -> &GpsdStats {
        &self.stats
    }

    /// One line (`None`: longer than [`MAX_LINE_BYTES`]); the fix of a TPV report with one.
    pub fn line(&mut self, line: Option<&[u8]>) -> Option<Fix> {
        let Some(line) = line else {
            self.stats.lines += 1;
            self.stats.unparsable += 1;
            return None;
        };
        let text = String::from_utf8_lossy(line);
        let text = text.trim();
        if text.is_empty() {
            return None;
        }
        self.stats.lines += 1;
        let Ok(report) = serde_json::from_str::<Report<'_>>(text) else {
            self.stats.unparsable += 1;
            return None;
        };
        if report.class != "TPV" {
            self.stats.other += 1;
            return None;
        }
        let Ok(tpv) = serde_json::from_str::<Tpv<'_>>(text) else {
            self.stats.unparsable += 1;
            return None;
        };
        let quality = quality(tpv.mode, tpv.status);
        let (Some(time), Some(lat), Some(lon)) = (tpv.time, tpv.lat, tpv.lon) else {
            self.stats.no_fix += 1;
            return None;
        };
        if quality == 0 {
            self.stats.no_fix += 1;
            return None;
        }
        let in_range =
            lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0;
        let Ok(timestamp_ns) = parse_rfc3339_ns(time) else {
            self.stats.unparsable += 1;
            return None;
        };
        if !in_range {
            self.stats.unparsable += 1;
            return None;
        }
        self.stats.fixes += 1;
        Some(Fix {
            timestamp_ns,
            latitude_deg: lat,
            longitude_deg: lon,
            quality,
            hdop: f32::NAN,
            source_id: self.source_id,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lines as gpsd 3.22 writes them.
    #[test]
    fn tpv_reports_become_fixes_and_the_rest_is_counted() {
        let mut r = GpsdReader::new(7);
        let lines: [&[u8]; 7] = [
            br#"{"class":"VERSION","release":"3.22","rev":"3.22","proto_major":3,"proto_minor":14}"#,
            br#"{"class":"TPV","device":"/dev/pts/3","mode":1}"#,
            br#"{"class":"TPV","device":"/dev/pts/3","status":2,"mode":3,"time":"2026-06-01T10:00:01.000Z","ept":0.005,"lat":54.600000000,"lon":18.800050000,"alt":0.000}"#,
            br#"{"class":"TPV","mode":2,"time":"yesterday","lat":1.0,"lon":2.0}"#,
            br#"{"class":"TPV","mode":2,"time":"2026-06-01T10:00:02Z","lat":91.0,"lon":2.0}"#,
            b"not json at all",
            br#"{"class":"AIS","type":1,"mmsi":244000000}"#,
        ];
        let fixes: Vec<Fix> = lines.iter().filter_map(|l| r.line(Some(l))).collect();
        assert_eq!(fixes.len(), 1);
        let f = fixes[0];
        assert_eq!(f.timestamp_ns, 1_780_308_001_000_000_000);
        assert_eq!((f.latitude_deg, f.longitude_deg), (54.6, 18.80005));
        assert_eq!((f.quality, f.source_id), (2, 7));
        assert_eq!(
            *r.stats(),
            GpsdStats {
                lines: 7,
                fixes: 1,
                no_fix: 1,
                unparsable: 3,
                other: 2,
            }
        );
        assert!(r.line(None).is_none());
        assert_eq!(r.stats().unparsable, 4);
    }
}
