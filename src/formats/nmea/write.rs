//! Fixes written as NMEA 0183 RMC and GGA sentences (talker GP), as the simulator logs the
//! ship's track. Positions carry six decimals of minutes (~2 mm), time milliseconds.

use chrono::{DateTime, Datelike, Timelike, Utc};

use crate::base::fix::Fix;

/// The NMEA checksum: XOR of every byte between `$` and `*`.
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |acc, b| acc ^ b)
}

/// `$body*HH`, without CRLF.
fn finish(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body))
}

/// The fix time rounded to the millisecond (so that the date and time fields agree when
/// rounding crosses midnight). Out-of-range timestamps fall back to the epoch.
fn utc(fix: &Fix) -> DateTime<Utc> {
    let ms = fix.timestamp_ns.div_euclid(1_000_000)
        + i64::from(fix.timestamp_ns.rem_euclid(1_000_000) >= 500_000);
    DateTime::from_timestamp_millis(ms).unwrap_or_default()
}

fn hhmmss(t: &DateTime<Utc>) -> String {
    format!(
        "{:02}{:02}{:02}.{:03}",
        t.hour(),
        t.minute(),
        t.second(),
        t.timestamp_subsec_millis().min(999)
    )
}

/// `deg` as degrees and minutes with six decimals, `width` digits of degrees, and the
/// hemisphere letter. Rounded in integer micro-minutes so minutes never print as 60.
fn degrees_minutes(deg: f64, width: usize, positive: char, negative: char) -> String {
    let hemisphere = if deg < 0.0 { negative } else { positive };
    let micro_minutes = (deg.abs() * 60.0e6).round() as u64;
    let whole = micro_minutes / 60_000_000;
    let rest = micro_minutes % 60_000_000;
    format!(
        "{whole:0width$}{:02}.{:06},{hemisphere}",
        rest / 1_000_000,
        rest % 1_000_000
    )
}

fn lat_lon(fix: &Fix) -> String {
    format!(
        "{},{}",
        degrees_minutes(fix.latitude_deg, 2, 'N', 'S'),
        degrees_minutes(fix.longitude_deg, 3, 'E', 'W')
    )
}

/// RMC without speed or course.
pub fn rmc_sentence(fix: &Fix) -> String {
    rmc_sentence_with_motion(fix, None, None)
}

/// RMC with optional speed over ground (knots) and course over ground (degrees true).
/// Status A and mode A for a fix of quality >= 1 (D and D for quality 2), V and N for 0.
pub fn rmc_sentence_with_motion(
    fix: &Fix,
    speed_knots: Option<f64>,
    course_deg: Option<f64>,
) -> String {
    let t = utc(fix);
    let (status, mode) = match fix.quality {
        0 => ('V', 'N'),
        2 => ('D', 'D'),
        _ => ('A', 'A'),
    };
    let speed = speed_knots
        .filter(|s| s.is_finite())
        .map(|s| format!("{s:.2}"))
        .unwrap_or_default();
    let course = course_deg
        .filter(|c| c.is_finite())
        .map(|c| format!("{:.2}", c.rem_euclid(360.0)))
        .unwrap_or_default();
    let body = format!(
        "GPRMC,{},{status},{},{speed},{course},{:02}{:02}{:02},,,{mode}",
        hhmmss(&t),
        lat_lon(fix),
        t.day(),
        t.month(),
        t.year().rem_euclid(100)
    );
    finish(&body)
}

/// GGA: quality from the fix, satellites unknown (empty), hdop (empty when NaN), no
/// altitude or geoid separation (the ship is at the sea surface; sonorient ignores them).
/// What the recorder writes: it knows no more of the fix than that.
pub fn gga_sentence(fix: &Fix) -> String {
    gga_with(fix, "", "")
}

/// GGA as a receiver writes it, for the simulator: `satellites` in use and the antenna
/// at 0.0 m (the sea surface). gpsd takes a GGA without satellites for no fix, and one
/// without altitude for a 2-D fix; sonorient's reader ignores both fields.
pub fn gga_sentence_of_receiver(fix: &Fix, satellites: u32) -> String {
    gga_with(fix, &format!("{satellites:02}"), "0.0")
}

fn gga_with(fix: &Fix, satellites: &str, altitude: &str) -> String {
    let t = utc(fix);
    let hdop = if fix.hdop.is_finite() {
        format!("{:.1}", fix.hdop)
    } else {
        String::new()
    };
    let body = format!(
        "GPGGA,{},{},{},{satellites},{hdop},{altitude},M,,M,,",
        hhmmss(&t),
        lat_lon(fix),
        fix.quality
    );
    finish(&body)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Independent checksum: XOR of the bytes between `$` and `*`, compared with the hex
    /// after `*`.
    fn checksum_ok(sentence: &str) -> bool {
        let Some(star) = sentence.rfind('*') else {
            return false;
        };
        let mut x = 0u8;
        for b in sentence[1..star].bytes() {
            x ^= b;
        }
        u8::from_str_radix(&sentence[star + 1..], 16) == Ok(x)
    }

    fn fix(lat: f64, lon: f64, ns: i64) -> Fix {
        Fix {
            timestamp_ns: ns,
            latitude_deg: lat,
            longitude_deg: lon,
            quality: 1,
            hdop: 0.9,
            source_id: 0,
        }
    }

    /// 2026-06-01T10:00:07.25Z as Unix ns: 20605 days to 2026-06-01 (independently:
    /// 56 years of which 14 leap days to 2026-01-01 = 20454 days, plus 151 days Jan-May).
    const T: i64 = (20_605 * 86_400 + 10 * 3600 + 7) * 1_000_000_000 + 250_000_000;

    #[test]
    fn checksum_of_a_known_real_sentence() {
        let s = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
        assert!(checksum_ok(s));
        assert_eq!(checksum(&s[1..s.len() - 3]), 0x47);
        assert_eq!(finish(&s[1..s.len() - 3]), s);
    }

    #[test]
    fn gga_fields_parse_back() {
        let s = gga_sentence(&fix(54.612345678, 18.8, T));
        assert!(checksum_ok(&s), "{s}");
        assert!(!s.contains('\r') && !s.contains('\n'));
        let f: Vec<&str> = s[1..s.rfind('*').unwrap()].split(',').collect();
        assert_eq!(f[0], "GPGGA");
        assert_eq!(f[1], "100007.250");
        // 0.612345678 deg = 36.74074068 min.
        assert_eq!((f[2], f[3]), ("5436.740741", "N"));
        assert_eq!((f[4], f[5]), ("01848.000000", "E"));
        assert_eq!(f[6], "1");
        assert_eq!(f[8], "0.9");
        assert_eq!(f.len(), 15);
        let lat = f[2][..2].parse::<f64>().unwrap() + f[2][2..].parse::<f64>().unwrap() / 60.0;
        assert!((lat - 54.612345678).abs() < 1e-8);
    }

    #[test]
    fn southern_western_fix_and_unknown_hdop() {
        let mut x = fix(-33.5, -70.25, T);
        x.hdop = f32::NAN;
        x.quality = 2;
        let s = gga_sentence(&x);
        let f: Vec<&str> = s[1..s.rfind('*').unwrap()].split(',').collect();
        assert_eq!((f[2], f[3]), ("3330.000000", "S"));
        assert_eq!((f[4], f[5]), ("07015.000000", "W"));
        assert_eq!((f[6], f[8]), ("2", ""));
        let r = rmc_sentence(&x);
        assert!(checksum_ok(&r), "{r}");
        let g: Vec<&str> = r[1..r.rfind('*').unwrap()].split(',').collect();
        assert_eq!(g[0], "GPRMC");
        assert_eq!(
            (g[3], g[4], g[5], g[6]),
            ("3330.000000", "S", "07015.000000", "W")
        );
        assert_eq!(g[2], "D");
    }

    #[test]
    fn rmc_fields_parse_back() {
        let s = rmc_sentence_with_motion(&fix(54.6, 18.8, T), Some(13.6), Some(-10.0));
        assert!(checksum_ok(&s), "{s}");
        let f: Vec<&str> = s[1..s.rfind('*').unwrap()].split(',').collect();
        assert_eq!(f[1], "100007.250");
        assert_eq!(f[2], "A");
        assert_eq!((f[3], f[5]), ("5436.000000", "01848.000000"));
        assert_eq!((f[7], f[8]), ("13.60", "350.00"));
        assert_eq!(f[9], "010626");
        assert_eq!(f[12], "A");
        let empty = rmc_sentence(&fix(54.6, 18.8, T));
        let g: Vec<&str> = empty.split(',').collect();
        assert_eq!((g[7], g[8]), ("", ""));
    }

    #[test]
    fn minutes_never_round_up_to_sixty() {
        // 0.999999999 deg is 59.99999994 min: rounds to 1 deg 00.000000 min.
        let s = gga_sentence(&fix(0.999_999_999, 179.999_999_999, T));
        let f: Vec<&str> = s.split(',').collect();
        assert_eq!((f[2], f[4]), ("0100.000000", "18000.000000"));
    }

    #[test]
    fn time_rounding_carries_into_the_date() {
        // 23:59:59.9996 on 2026-06-01 rounds to 00:00:00.000 on 2026-06-02.
        let ns = (20_605 * 86_400 + 86_399) * 1_000_000_000 + 999_600_000;
        let s = rmc_sentence(&fix(1.0, 1.0, ns));
        let f: Vec<&str> = s.split(',').collect();
        assert_eq!((f[1], f[9]), ("000000.000", "020626"));
    }

    #[test]
    fn the_nmea_crate_reads_what_we_write() {
        // A second, independent parser.
        let x = fix(-54.6, -18.8, T);
        for s in [gga_sentence(&x), rmc_sentence(&x)] {
            match nmea::parse_str(&s) {
                Ok(nmea::ParseResult::GGA(g)) => {
                    assert!((g.latitude.unwrap() + 54.6).abs() < 1e-8);
                    assert!((g.longitude.unwrap() + 18.8).abs() < 1e-8);
                }
                Ok(nmea::ParseResult::RMC(r)) => {
                    assert!((r.lat.unwrap() + 54.6).abs() < 1e-8);
                    assert_eq!(r.fix_date.unwrap().to_string(), "2026-06-01");
                }
                other => panic!("{s}: {other:?}"),
            }
        }
    }
}
