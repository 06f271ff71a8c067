//! One journal line: its text (a tag and fields, floats in Rust's shortest round-trip
//! form) and the CRC-32 that lets a torn or damaged line be recognised.

use crate::base::fix::LocalFix;
use crate::orientation::{
    JournalRecord, JournaledPair, Pair, PaperRecord, SineBearing, SineRecord,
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
}
