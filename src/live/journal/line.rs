//! One journal line: its text (a tag and fields, floats in Rust's shortest round-trip
//! form) and the CRC-32 that lets a torn or damaged line be recognised.

use crate::base::fix::LocalFix;
use crate::orientation::{
    HistoryRecord, JournalRecord, JournaledPair, Pair, PaperRecord, PassRecord, SineBearing,
    SineRecord, TrafficRecord,
};

/// CRC-32 (IEEE 802.3, reflected, as zlib's crc32).
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xEDB8_8320 & (crc & 1).wrapping_neg());
        }
    }
    !crc
}

pub(super) fn with_crc(text: &str) -> String {
    format!("{text} {:08x}\n", crc32(text.as_bytes()))
}

/// The text of a line without its CRC, if the CRC (8 hex digits) matches.
pub(super) fn checked(line: &str) -> Option<&str> {
    let (text, crc) = line.rsplit_once(' ')?;
    if crc.len() != 8 {
        return None;
    }
    let crc = u32::from_str_radix(crc, 16).ok()?;
    (crc == crc32(text.as_bytes())).then_some(text)
}

pub(super) fn record_text(r: &JournalRecord) -> String {
    match r {
        JournalRecord::Paper(PaperRecord::Fix(f)) => {
            format!("PF {} {} {}", f.timestamp_ns, f.x_m, f.y_m)
        }
        JournalRecord::Paper(PaperRecord::Bearing {
            frequency_index,
            t_ns,
            xi,
        }) => format!("PB {frequency_index} {t_ns} {xi}"),
        JournalRecord::Paper(PaperRecord::Pair(r)) => {
            let p = &r.pair;
            format!(
                "P {} {} {} {} {} {} {} {} {}",
                r.frequency_index,
                r.lag_index,
                p.lag_updates,
                p.fix_time_ns,
                p.bearing_time_ns,
                p.x_m,
                p.y_m,
                p.xi,
                p.side
            )
        }
        JournalRecord::Sine(SineRecord::Bearing(b)) => format!(
            "B {} {} {} {} {} {}",
            b.frequency_index, b.t_ns, b.xi, b.strongest_xi, b.var, b.power
        ),
        JournalRecord::Sine(SineRecord::Fix(f)) => {
            format!("F {} {} {}", f.timestamp_ns, f.x_m, f.y_m)
        }
        JournalRecord::Sine(SineRecord::Refit) => "R".to_string(),
        JournalRecord::Traffic(TrafficRecord::Pass(p)) => format!(
            "TP {} {} {} {} {} {} {} {}",
            p.mmsi,
            p.first_ns,
            p.last_ns,
            p.orientation_deg,
            p.sigma_deg,
            p.lag_s,
            p.sigma_lag_s,
            p.slope_deg_per_s
        ),
        JournalRecord::Traffic(TrafficRecord::History(h)) => format!(
            "TH {} {} {} {} {} {} {} {}",
            h.t_ns,
            h.orientation_deg,
            h.ci95_deg[0],
            h.ci95_deg[1],
            h.lag_s,
            h.ships_used,
            h.passes,
            u8::from(h.change)
        ),
    }
}

pub(super) fn parse_record(text: &str) -> Option<JournalRecord> {
    let mut f = text.split(' ');
    let record = match f.next()? {
        "P" => parse_pair(&mut f)?,
        "PF" => {
            let mut next = || f.next();
            JournalRecord::Paper(PaperRecord::Fix(LocalFix {
                timestamp_ns: next()?.parse().ok()?,
                x_m: next()?.parse().ok()?,
                y_m: next()?.parse().ok()?,
            }))
        }
        "PB" => {
            let mut next = || f.next();
            JournalRecord::Paper(PaperRecord::Bearing {
                frequency_index: next()?.parse().ok()?,
                t_ns: next()?.parse().ok()?,
                xi: next()?.parse().ok()?,
            })
        }
        "B" => {
            let mut next = || f.next();
            JournalRecord::Sine(SineRecord::Bearing(SineBearing {
                frequency_index: next()?.parse().ok()?,
                t_ns: next()?.parse().ok()?,
                xi: next()?.parse().ok()?,
                strongest_xi: next()?.parse().ok()?,
                var: next()?.parse().ok()?,
                power: next()?.parse().ok()?,
            }))
        }
        "F" => {
            let mut next = || f.next();
            JournalRecord::Sine(SineRecord::Fix(LocalFix {
                timestamp_ns: next()?.parse().ok()?,
                x_m: next()?.parse().ok()?,
                y_m: next()?.parse().ok()?,
            }))
        }
        "R" => JournalRecord::Sine(SineRecord::Refit),
        "TP" => {
            let mut next = || f.next();
            JournalRecord::Traffic(TrafficRecord::Pass(PassRecord {
                mmsi: next()?.parse().ok()?,
                first_ns: next()?.parse().ok()?,
                last_ns: next()?.parse().ok()?,
                orientation_deg: next()?.parse().ok()?,
                sigma_deg: next()?.parse().ok()?,
                lag_s: next()?.parse().ok()?,
                sigma_lag_s: next()?.parse().ok()?,
                slope_deg_per_s: next()?.parse().ok()?,
            }))
        }
        "TH" => {
            let mut next = || f.next();
            JournalRecord::Traffic(TrafficRecord::History(HistoryRecord {
                t_ns: next()?.parse().ok()?,
                orientation_deg: next()?.parse().ok()?,
                ci95_deg: [next()?.parse().ok()?, next()?.parse().ok()?],
                lag_s: next()?.parse().ok()?,
                ships_used: next()?.parse().ok()?,
                passes: next()?.parse().ok()?,
                change: match next()? {
                    "0" => false,
                    "1" => true,
                    _ => return None,
                },
            }))
        }
        _ => return None,
    };
    f.next().is_none().then_some(record)
}

fn parse_pair<'a>(f: &mut impl Iterator<Item = &'a str>) -> Option<JournalRecord> {
    let mut next = || f.next();
    let frequency_index = next()?.parse().ok()?;
    let lag_index = next()?.parse().ok()?;
    let lag_updates = next()?.parse().ok()?;
    let fix_time_ns = next()?.parse().ok()?;
    let bearing_time_ns = next()?.parse().ok()?;
    let x_m = next()?.parse().ok()?;
    let y_m = next()?.parse().ok()?;
    let xi = next()?.parse().ok()?;
    let side = next()?.parse().ok()?;
    Some(JournalRecord::Paper(PaperRecord::Pair(JournaledPair {
        frequency_index,
        lag_index,
        pair: Pair {
            fix_time_ns,
            bearing_time_ns,
            lag_updates,
            x_m,
            y_m,
            xi,
            side,
        },
    })))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn a_line_with_a_wrong_or_missing_crc_is_refused() {
        let line = with_crc("R");
        assert_eq!(checked(line.trim_end()), Some("R"));
        assert_eq!(checked("R 00000000"), None);
        assert_eq!(checked("R"), None);
        assert_eq!(parse_record("R 1"), None);
        assert_eq!(parse_record("Q"), None);
    }

    #[test]
    fn traffic_records_read_back_exactly() {
        let pass = JournalRecord::Traffic(TrafficRecord::Pass(PassRecord {
            mmsi: 261000101,
            first_ns: 1_780_000_000_123_456_789,
            last_ns: 1_780_000_600_000_000_001,
            orientation_deg: -35.27312345678901,
            sigma_deg: 0.1,
            lag_s: 2.1,
            sigma_lag_s: 1.0 / 3.0,
            slope_deg_per_s: -0.017,
        }));
        let history = JournalRecord::Traffic(TrafficRecord::History(HistoryRecord {
            t_ns: -5,
            orientation_deg: 179.99999999999997,
            ci95_deg: [179.5, f64::INFINITY],
            lag_s: -0.0,
            ships_used: 3,
            passes: 12,
            change: true,
        }));
        for r in [pass, history] {
            let line = with_crc(&record_text(&r));
            let text = checked(line.trim_end()).unwrap();
            assert_eq!(parse_record(text), Some(r), "{line}");
        }
        assert_eq!(parse_record("TH 1 2 3 4 5 6 7 2"), None);
        assert_eq!(parse_record("TP 1 2 3 4 5 6 7"), None);
    }
}
