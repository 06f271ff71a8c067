//! NMEA 0183 ship-track logs read into [`Fix`]es (INTERFACE.md section 5).
//!
//! The framing (start character, checksum, header) is checked here, because the `nmea`
//! crate insists on a `*hh` checksum and a log may legitimately omit it; the fields of
//! RMC and GGA are then parsed by the crate's own sentence parsers. A sentence that fails
//! is skipped and counted by reason, never fatal.

use std::fmt;
use std::path::{Path, PathBuf};

use chrono::{NaiveDate, NaiveTime};
use nmea::sentences::rmc::RmcStatusOfFix;
use nmea::sentences::{parse_gga, parse_rmc, FixType};
use nmea::{NmeaSentence, SentenceType};

use crate::base::fix::Fix;
use crate::formats::lines::{read_text_log, TextLogError};

/// A fix whose time of day is more than this far from the last RMC's is taken to lie on
/// the neighbouring day (a GGA just after midnight following an RMC from before it).
const HALF_DAY_NS: i64 = 12 * 3600 * 1_000_000_000;

/// What happened to the lines of a log. Every non-blank line lands in exactly one of
/// `rmc`, `gga`, `bad_checksum`, `unparsable`, `no_date`, `ignored`, or (for a sentence
/// reporting no fix and carrying no time either) `invalid_quality`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct NmeaStats {
    /// Non-blank lines.
    pub lines: u64,
    /// RMC sentences accepted (with time and date).
    pub rmc: u64,
    /// GGA sentences accepted (with time, dated by the last RMC).
    pub gga: u64,
    /// Fixes made of an RMC and a GGA of the same epoch.
    pub merged: u64,
    /// Sentences whose checksum did not match.
    pub bad_checksum: u64,
    /// Lines that are not a well-formed RMC/GGA (garbage, truncated, bad fields).
    pub unparsable: u64,
    /// RMC without a date, or GGA before any dated RMC.
    pub no_date: u64,
    /// Fixes with quality 0 (RMC status V / GGA quality 0), dropped.
    pub invalid_quality: u64,
    /// Well-framed sentences of other types (GSV, VTG, proprietary, ...).
    pub ignored: u64,
}

impl fmt::Display for NmeaStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} lines: {} RMC, {} GGA ({} merged), {} bad checksum, {} unparsable, \
             {} without date, {} invalid quality, {} other sentences ignored",
            self.lines,
            self.rmc,
            self.gga,
            self.merged,
            self.bad_checksum,
            self.unparsable,
            self.no_date,
            self.invalid_quality,
            self.ignored
        )
    }
}

/// The fixes of a log, in the file's order, and what was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct NmeaLog {
    pub fixes: Vec<Fix>,
    pub stats: NmeaStats,
}

#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error("cannot read NMEA log {}: {source}", .path.display())]
    Unreadable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("NMEA log {} is not text: {reason}", .path.display())]
    NotText { path: PathBuf, reason: String },
    #[error("NMEA log {} is larger than {limit} bytes; no ship track is that long", .path.display())]
    TooLarge { path: PathBuf, limit: u64 },
    #[error("NMEA log {} has no valid fix ({stats})", .path.display())]
    NoValidFix { path: PathBuf, stats: NmeaStats },
}

/// The largest NMEA log read: a month of 10 Hz RMC and GGA is about 4 GB, so 8 GiB
/// covers any real log and stops a device that never ends (`/dev/zero`, a pipe of noise).
pub const MAX_LOG_BYTES: u64 = 8 << 30;
/// The longest line kept for parsing; NMEA allows 82 characters, a few receivers write a
/// little more. Longer lines are counted unparsable without being held in memory.
const MAX_LINE_BYTES: usize = 1024;

/// Reads and parses an NMEA log; an error if it cannot be read, is binary, is larger than
/// [`MAX_LOG_BYTES`], or yields no valid fix at all. Streams the file: memory is the
/// fixes, not the file.
pub fn read_nmea_file(path: &Path) -> Result<NmeaLog, TrackError> {
    let file = std::fs::File::open(path).map_err(|source| TrackError::Unreadable {
        path: path.to_path_buf(),
        source,
    })?;
    read_nmea(std::io::BufReader::with_capacity(1 << 16, file), path)
}

/// [`read_nmea_file`] on any byte stream; `path` names it in errors.
pub fn read_nmea(input: impl std::io::BufRead, path: &Path) -> Result<NmeaLog, TrackError> {
    read_nmea_limited(input, path, MAX_LOG_BYTES)
}

fn read_nmea_limited(
    input: impl std::io::BufRead,
    path: &Path,
    limit: u64,
) -> Result<NmeaLog, TrackError> {
    let mut parser = LogParser::default();
    let mut line: Vec<u8> = Vec::with_capacity(MAX_LINE_BYTES);
    let mut overlong = false;
    let mut take = |buf: &[u8]| {
        for &b in buf {
            if b == b'\n' {
                parser.line_bytes(&line, overlong);
                line.clear();
                overlong = false;
            } else if line.len() < MAX_LINE_BYTES {
                line.push(b);
            } else {
                overlong = true;
            }
        }
    };
    read_text_log(input, limit, &mut take).map_err(|e| match e {
        TextLogError::Io(source) => TrackError::Unreadable {
            path: path.to_path_buf(),
            source,
        },
        // Serial noise may put a few stray bytes into a text log (those lines are
        // counted unparsable); many control bytes are binary (a WAV or UBX by mistake).
        TextLogError::NotText { control, total } => TrackError::NotText {
            path: path.to_path_buf(),
            reason: format!("{control} of its first {total} bytes are control bytes"),
        },
        TextLogError::TooLarge => TrackError::TooLarge {
            path: path.to_path_buf(),
            limit,
        },
    })?;
    if !line.is_empty() || overlong {
        parser.line_bytes(&line, overlong);
    }
    parser.flush();
    let log = NmeaLog {
        fixes: parser.fixes,
        stats: parser.stats,
    };
    if log.fixes.is_empty() {
        return Err(TrackError::NoValidFix {
            path: path.to_path_buf(),
            stats: log.stats,
        });
    }
    Ok(log)
}

/// Parses a log, one sentence a line (LF or CRLF).
pub fn parse_nmea_log(text: &str) -> NmeaLog {
    let mut parser = LogParser::default();
    for line in text.lines() {
        parser.line(line);
    }
    parser.flush();
    NmeaLog {
        fixes: parser.fixes,
        stats: parser.stats,
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Rmc,
    Gga,
}

/// Why a line was skipped.
enum Skip {
    BadChecksum,
    Unparsable,
    Ignored,
    NoDate,
    /// A no-fix report without even a time of day.
    NoFixUntimed,
}

/// One sentence's contribution to an epoch.
#[derive(Debug, Clone, Copy)]
struct Epoch {
    timestamp_ns: i64,
    position: Option<(f64, f64)>,
    quality: u32,
    hdop: f32,
    has_rmc: bool,
    has_gga: bool,
}

#[derive(Default)]
pub(super) struct LogParser {
    fixes: Vec<Fix>,
    pub(super) stats: NmeaStats,
    /// Date and time of day of the last dated RMC, for dating GGAs.
    last_rmc: Option<(NaiveDate, NaiveTime)>,
    /// The epoch being assembled; RMC and GGA of the same time are merged into it.
    pending: Option<Epoch>,
}

impl LogParser {
    /// The fixes complete so far, moved to `out` (a live stream: an epoch with both its
    /// RMC and GGA is complete now, not at the next epoch).
    pub(super) fn complete_fixes(&mut self, out: &mut Vec<Fix>) {
        if self.pending.is_some_and(|p| p.has_rmc && p.has_gga) {
            self.flush();
        }
        out.append(&mut self.fixes);
    }

    /// A line of a byte stream (its newline removed); `overlong` when it was cut at
    /// [`MAX_LINE_BYTES`], which no sentence reaches.
    pub(super) fn line_bytes(&mut self, line: &[u8], overlong: bool) {
        if overlong {
            self.stats.lines += 1;
            self.stats.unparsable += 1;
            return;
        }
        self.line(&String::from_utf8_lossy(line));
    }

    fn line(&mut self, line: &str) {
        let line = line.trim();
        if line.is_empty() {
            return;
        }
        self.stats.lines += 1;
        match self.sentence(line) {
            Ok((kind, epoch)) => {
                match kind {
                    Kind::Rmc => self.stats.rmc += 1,
                    Kind::Gga => self.stats.gga += 1,
                }
                self.add(epoch);
            }
            Err(Skip::BadChecksum) => self.stats.bad_checksum += 1,
            Err(Skip::Unparsable) => self.stats.unparsable += 1,
            Err(Skip::Ignored) => self.stats.ignored += 1,
            Err(Skip::NoDate) => self.stats.no_date += 1,
            Err(Skip::NoFixUntimed) => self.stats.invalid_quality += 1,
        }
    }

    fn sentence(&mut self, line: &str) -> Result<(Kind, Epoch), Skip> {
        let (header, data, checksum) = frame(line)?;
        let (talker_id, kind) = match header.as_bytes() {
            [_, _, b'R', b'M', b'C'] => (&header[..2], Kind::Rmc),
            [_, _, b'G', b'G', b'A'] => (&header[..2], Kind::Gga),
            _ => return Err(Skip::Ignored),
        };
        let message_id = match kind {
            Kind::Rmc => SentenceType::RMC,
            Kind::Gga => SentenceType::GGA,
        };
        let sentence = NmeaSentence {
            talker_id,
            message_id,
            data,
            checksum,
        };
        match kind {
            Kind::Rmc => {
                // RMC: time, status, lat, N/S, lon, E/W, ...
                check_coordinates(data, 2)?;
                let rmc = parse_rmc(sentence).map_err(|_| Skip::Unparsable)?;
                let quality = match rmc.status_of_fix {
                    RmcStatusOfFix::Autonomous => 1,
                    RmcStatusOfFix::Differential => 2,
                    RmcStatusOfFix::Invalid => 0,
                };
                let position = position(rmc.lat, rmc.lon, quality)?;
                let time = fix_time(rmc.fix_time, quality)?;
                let date = rmc.fix_date.ok_or(Skip::NoDate)?;
                self.last_rmc = Some((date, time));
                let epoch = Epoch {
                    timestamp_ns: timestamp_ns(date, time)?,
                    position,
                    quality,
                    hdop: f32::NAN,
                    has_rmc: true,
                    has_gga: false,
                };
                Ok((kind, epoch))
            }
            Kind::Gga => {
                // GGA: time, lat, N/S, lon, E/W, ...
                check_coordinates(data, 1)?;
                let gga = parse_gga(sentence).map_err(|_| Skip::Unparsable)?;
                let quality = gga.fix_type.map_or(0, quality_of);
                let position = position(gga.latitude, gga.longitude, quality)?;
                let time = fix_time(gga.fix_time, quality)?;
                let (rmc_date, rmc_time) = self.last_rmc.ok_or(Skip::NoDate)?;
                let mut timestamp = timestamp_ns(rmc_date, time)?;
                let rmc_timestamp = timestamp_ns(rmc_date, rmc_time)?;
                if timestamp - rmc_timestamp < -HALF_DAY_NS {
                    timestamp += 2 * HALF_DAY_NS; // the day after the RMC's
                } else if timestamp - rmc_timestamp > HALF_DAY_NS {
                    timestamp -= 2 * HALF_DAY_NS; // late GGA of the day before
                }
                let epoch = Epoch {
                    timestamp_ns: timestamp,
                    position,
                    quality,
                    hdop: gga.hdop.unwrap_or(f32::NAN),
                    has_rmc: false,
                    has_gga: true,
                };
                Ok((kind, epoch))
            }
        }
    }

    /// Merges `epoch` into the pending one when it is the other sentence of the same
    /// time; otherwise the pending epoch is complete.
    fn add(&mut self, epoch: Epoch) {
        if let Some(pending) = &mut self.pending {
            let other_kind =
                (epoch.has_gga && !pending.has_gga) || (epoch.has_rmc && !pending.has_rmc);
            if pending.timestamp_ns == epoch.timestamp_ns && other_kind {
                self.stats.merged += 1;
                // Either sentence saying "no fix" (RMC status V, GGA quality 0) makes
                // the epoch invalid; otherwise GGA rules quality, hdop and position and
                // RMC only lent the date.
                let invalid = epoch.quality == 0 || pending.quality == 0;
                if epoch.has_gga {
                    pending.quality = epoch.quality;
                    pending.hdop = epoch.hdop;
                    pending.position = epoch.position.or(pending.position);
                } else {
                    pending.position = pending.position.or(epoch.position);
                }
                if invalid {
                    pending.quality = 0;
                }
                pending.has_rmc = true;
                pending.has_gga = true;
                return;
            }
        }
        self.flush();
        self.pending = Some(epoch);
    }

    /// Forgets the last RMC's date: after a break in a live stream, a GGA must wait for
    /// an RMC again rather than take a date from before the break.
    pub(super) fn forget_date(&mut self) {
        self.last_rmc = None;
    }

    pub(super) fn flush(&mut self) {
        let Some(epoch) = self.pending.take() else {
            return;
        };
        match epoch.position {
            Some((latitude_deg, longitude_deg)) if epoch.quality > 0 => self.fixes.push(Fix {
                timestamp_ns: epoch.timestamp_ns,
                latitude_deg,
                longitude_deg,
                quality: epoch.quality,
                hdop: epoch.hdop,
                source_id: 0,
            }),
            _ => self.stats.invalid_quality += 1,
        }
    }
}

/// Splits `$HEADER,data*hh` into header and data, verifying the checksum when present.
/// Returns the checksum computed over the body.
fn frame(line: &str) -> Result<(&str, &str, u8), Skip> {
    if !line.is_ascii() || line.len() > nmea::SENTENCE_MAX_LEN {
        return Err(Skip::Unparsable);
    }
    let body = line
        .strip_prefix('$')
        .or_else(|| line.strip_prefix('!'))
        .ok_or(Skip::Unparsable)?;
    let (body, given) = match body.split_once('*') {
        Some((body, hex)) => {
            // Exactly two hex digits: a cut-off checksum means a truncated line.
            if hex.len() != 2 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
                return Err(Skip::Unparsable);
            }
            (body, u8::from_str_radix(hex, 16).ok())
        }
        None => (body, None),
    };
    let computed = body.bytes().fold(0u8, |acc, b| acc ^ b);
    if given.is_some_and(|given| given != computed) {
        return Err(Skip::BadChecksum);
    }
    let (header, data) = body.split_once(',').ok_or(Skip::Unparsable)?;
    if header.is_empty() || !header.bytes().all(|b| b.is_ascii_alphanumeric()) {
        return Err(Skip::Unparsable);
    }
    Ok((header, data, computed))
}

/// The latitude and longitude fields from field `lat_field` on (`ddmm.mmmm`, N/S,
/// `dddmm.mmmm`, E/W) are well-formed: whole degrees in range and minutes below 60. The
/// `nmea` crate accepts `5475.0` as 54 degrees 75 minutes; a receiver never writes it.
fn check_coordinates(data: &str, lat_field: usize) -> Result<(), Skip> {
    let mut fields = data.split(',').skip(lat_field);
    let (lat, _, lon) = (fields.next(), fields.next(), fields.next());
    for (field, degree_digits, max_deg) in [(lat, 2, 90), (lon, 3, 180)] {
        let Some(field) = field.filter(|f| !f.is_empty()) else {
            continue; // an empty position is the sentence parser's to judge
        };
        // Degrees padded to 2 (3) digits, then two digits of whole minutes: the `nmea`
        // crate reads the degrees by position, so an unpadded field would be misread.
        let (whole, _) = field.split_once('.').unwrap_or((field, ""));
        if whole.len() != degree_digits + 2 || !whole.bytes().all(|b| b.is_ascii_digit()) {
            return Err(Skip::Unparsable);
        }
        let degrees: u32 = whole[..degree_digits]
            .parse()
            .map_err(|_| Skip::Unparsable)?;
        let minutes: f64 = field[degree_digits..]
            .parse()
            .map_err(|_| Skip::Unparsable)?;
        if !(minutes < 60.0) || degrees > max_deg || (degrees == max_deg && minutes > 0.0) {
            return Err(Skip::Unparsable);
        }
    }
    Ok(())
}

fn quality_of(fix_type: FixType) -> u32 {
    match fix_type {
        FixType::Invalid => 0,
        FixType::Gps => 1,
        FixType::DGps => 2,
        FixType::Pps => 3,
        FixType::Rtk => 4,
        FixType::FloatRtk => 5,
        FixType::Estimated => 6,
        FixType::Manual => 7,
        FixType::Simulation => 8,
    }
}

/// A fix's position; a valid fix without one, or with one off the globe, is unparsable.
fn position(lat: Option<f64>, lon: Option<f64>, quality: u32) -> Result<Option<(f64, f64)>, Skip> {
    match (lat, lon) {
        (Some(lat), Some(lon)) if lat.abs() <= 90.0 && lon.abs() <= 180.0 => Ok(Some((lat, lon))),
        (None, None) if quality == 0 => Ok(None),
        _ => Err(Skip::Unparsable),
    }
}

/// A sentence's time of day; a no-fix report may lack one.
fn fix_time(time: Option<NaiveTime>, quality: u32) -> Result<NaiveTime, Skip> {
    match time {
        Some(time) => Ok(time),
        None if quality == 0 => Err(Skip::NoFixUntimed),
        None => Err(Skip::Unparsable),
    }
}

fn timestamp_ns(date: NaiveDate, time: NaiveTime) -> Result<i64, Skip> {
    date.and_time(time)
        .and_utc()
        .timestamp_nanos_opt()
        .ok_or(Skip::Unparsable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    // Well-known sentences with their published checksums (NMEA references, u-blox
    // manuals, gpsd-style receiver logs); `known_sentences_checksums` verifies them.
    const RMC_1994: &str = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A";
    const GGA_1994: &str = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
    const RMC_2011: &str = "$GPRMC,092750.000,A,5321.6802,N,00630.3372,W,0.02,31.66,280511,,,A*43";
    const GGA_2011: &str = "$GPGGA,092750.000,5321.6802,N,00630.3372,W,1,8,1.03,61.7,M,55.2,M,,*76";
    const GNRMC_2020: &str =
        "$GNRMC,103309.000,A,4935.780351,N,00700.812390,E,0.01,58.03,271020,,,D*41";
    const GNGGA_2020: &str =
        "$GNGGA,103309.000,4935.780351,N,00700.812390,E,2,17,0.72,465.352,M,47.791,M,,*70";
    const GNGGA_NO_FIX: &str = "$GNGGA,,,,,,0,00,25.5,,,,,,*64";
    const GNRMC_NO_FIX: &str = "$GNRMC,,V,,,,,,,,,,N,V*37";
    const GSV: &str = "$GPGSV,2,1,08,01,40,083,46,02,17,308,41,12,07,344,39,14,22,228,45*75";
    const PGRME: &str = "$PGRME,15.0,M,45.0,M,25.0,M*1C";
    const GSA: &str = "$GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1*39";
    const VTG: &str = "$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48";

    /// XOR of the characters between '$' and '*', written independently of `frame`.
    fn xor_checksum(sentence: &str) -> u8 {
        let mut sum = 0u8;
        for c in sentence.chars().skip(1).take_while(|&c| c != '*') {
            sum ^= c as u8;
        }
        sum
    }

    /// `$body*hh` with the correct checksum.
    fn with_checksum(body: &str) -> String {
        let s = format!("${body}");
        format!("{s}*{:02X}", xor_checksum(&s))
    }

    fn deg(degrees: f64, minutes: f64) -> f64 {
        degrees + minutes / 60.0
    }

    fn assert_fix(fix: &Fix, timestamp_ns: i64, lat: f64, lon: f64, quality: u32) {
        assert_eq!(fix.timestamp_ns, timestamp_ns);
        assert!(
            (fix.latitude_deg - lat).abs() < 1e-9,
            "{} vs {lat}",
            fix.latitude_deg
        );
        assert!(
            (fix.longitude_deg - lon).abs() < 1e-9,
            "{} vs {lon}",
            fix.longitude_deg
        );
        assert_eq!(fix.quality, quality);
    }

    const S: i64 = 1_000_000_000;

    #[test]
    fn known_sentences_checksums() {
        for s in [
            RMC_1994,
            GGA_1994,
            RMC_2011,
            GGA_2011,
            GNRMC_2020,
            GNGGA_2020,
            GNGGA_NO_FIX,
            GNRMC_NO_FIX,
            GSV,
            PGRME,
            GSA,
            VTG,
        ] {
            let given = u8::from_str_radix(&s[s.len() - 2..], 16).unwrap();
            assert_eq!(xor_checksum(s), given, "{s}");
        }
    }

    #[test]
    fn rmc_and_gga_of_one_epoch_merge() {
        let log = parse_nmea_log(&[RMC_1994, GSA, GGA_1994].join("\n"));
        assert_eq!(log.fixes.len(), 1);
        // 1994-03-23T12:35:19Z = 764426119 s (calendar.timegm).
        assert_fix(
            &log.fixes[0],
            764_426_119 * S,
            deg(48.0, 7.038),
            deg(11.0, 31.0),
            1,
        );
        assert_eq!(log.fixes[0].hdop, 0.9);
        let st = log.stats;
        assert_eq!(
            (st.lines, st.rmc, st.gga, st.merged, st.ignored),
            (3, 1, 1, 1, 1)
        );
    }

    #[test]
    fn west_longitude_and_fractional_seconds() {
        let rmc =
            with_checksum("GPRMC,092750.250,A,5321.6802,N,00630.3372,W,0.02,31.66,280511,,,A");
        let log = parse_nmea_log(&[RMC_2011, GGA_2011, &rmc].join("\n"));
        assert_eq!(log.fixes.len(), 2);
        // 2011-05-28T09:27:50Z = 1306574870 s.
        let (lat, lon) = (deg(53.0, 21.6802), -deg(6.0, 30.3372));
        assert_fix(&log.fixes[0], 1_306_574_870 * S, lat, lon, 1);
        assert_eq!(log.fixes[0].hdop, 1.03);
        assert_fix(&log.fixes[1], 1_306_574_870 * S + 250_000_000, lat, lon, 1);
        assert!(log.fixes[1].hdop.is_nan(), "RMC alone has no hdop");
    }

    #[test]
    fn gn_and_gl_talkers() {
        let glrmc =
            with_checksum("GLRMC,103310.000,A,4935.780351,N,00700.812390,E,0.01,58.03,271020,,,A");
        let log = parse_nmea_log(&[GNRMC_2020, GNGGA_2020, &glrmc].join("\n"));
        assert_eq!(log.fixes.len(), 2);
        // 2020-10-27T10:33:09Z = 1603794789 s; GGA quality 2 and hdop win the merge.
        let (lat, lon) = (deg(49.0, 35.780351), deg(7.0, 0.812390));
        assert_fix(&log.fixes[0], 1_603_794_789 * S, lat, lon, 2);
        assert_eq!(log.fixes[0].hdop, 0.72);
        assert_fix(&log.fixes[1], 1_603_794_790 * S, lat, lon, 1);
    }

    #[test]
    fn corrupted_checksum_is_skipped() {
        let wrong_sum = RMC_1994.replace("*6A", "*6B");
        let wrong_body = GGA_1994.replace("545.4", "545.5");
        let log = parse_nmea_log(&[wrong_sum.as_str(), &wrong_body].join("\n"));
        assert!(log.fixes.is_empty());
        assert_eq!(log.stats.bad_checksum, 2);
        assert_eq!(log.stats.lines, 2);
    }

    #[test]
    fn sentence_without_checksum_is_accepted() {
        let rmc = &RMC_1994[..RMC_1994.len() - 3];
        let gga = &GGA_1994[..GGA_1994.len() - 3];
        assert!(!rmc.contains('*') && !gga.contains('*'));
        let log = parse_nmea_log(&[rmc, gga].join("\n"));
        assert_eq!(log.fixes.len(), 1);
        assert_fix(
            &log.fixes[0],
            764_426_119 * S,
            deg(48.0, 7.038),
            deg(11.0, 31.0),
            1,
        );
        assert_eq!(log.fixes[0].hdop, 0.9);
        assert_eq!(log.stats.merged, 1);
    }

    #[test]
    fn gga_before_any_rmc_has_no_date() {
        let gga_next =
            with_checksum("GPGGA,123520,4807.038,N,01131.000,E,1,08,1.5,545.4,M,46.9,M,,");
        let log = parse_nmea_log(&[GGA_1994, RMC_1994, &gga_next].join("\n"));
        assert_eq!(log.stats.no_date, 1);
        assert_eq!((log.stats.rmc, log.stats.gga, log.stats.merged), (1, 1, 0));
        assert_eq!(log.fixes.len(), 2);
        assert_fix(
            &log.fixes[0],
            764_426_119 * S,
            deg(48.0, 7.038),
            deg(11.0, 31.0),
            1,
        );
        assert!(log.fixes[0].hdop.is_nan());
        assert_eq!(log.fixes[1].timestamp_ns, 764_426_120 * S);
        assert_eq!(log.fixes[1].hdop, 1.5);
    }

    #[test]
    fn gga_after_midnight_takes_the_next_day() {
        let pos = "4807.038,N,01131.000,E";
        let lines = [
            with_checksum(&format!("GPRMC,235959,A,{pos},022.4,084.4,230394,003.1,W")),
            with_checksum(&format!("GPGGA,235959,{pos},1,08,0.9,545.4,M,46.9,M,,")),
            with_checksum(&format!("GPGGA,000000.5,{pos},1,08,0.9,545.4,M,46.9,M,,")),
            with_checksum(&format!("GPRMC,000001,A,{pos},022.4,084.4,240394,003.1,W")),
            with_checksum(&format!("GPGGA,000001,{pos},1,08,0.9,545.4,M,46.9,M,,")),
        ];
        let log = parse_nmea_log(&lines.join("\n"));
        // 1994-03-23T23:59:59Z = 764467199 s; 1994-03-24T00:00:00Z = 764467200 s.
        let times: Vec<i64> = log.fixes.iter().map(|f| f.timestamp_ns).collect();
        assert_eq!(
            times,
            [
                764_467_199 * S,
                764_467_200 * S + 500_000_000,
                764_467_201 * S
            ]
        );
        assert_eq!(log.stats.merged, 2);
    }

    #[test]
    fn garbage_and_truncated_lines_are_counted() {
        let lines = [
            "hello world",
            "$",
            "$GPRMC",
            "$GPRMC,123519,A,4807.0",        // cut mid-field, no checksum
            &RMC_1994[..RMC_1994.len() - 1], // cut inside the checksum
            "*6A",
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9", // cut before altitude
            "$GP\u{e9}MC,1*00",                              // not ASCII
            "$GPRMC,123519,A,9907.038,N,01131.000,E,022.4,084.4,230394,003.1,W", // lat 99
            GSV,
            PGRME,
            VTG,
            "",
            RMC_1994,
        ];
        let log = parse_nmea_log(&lines.join("\n"));
        assert_eq!(log.stats.lines, 13);
        assert_eq!(log.stats.unparsable, 9);
        assert_eq!(log.stats.ignored, 3);
        assert_eq!(log.stats.rmc, 1);
        assert_eq!(log.fixes.len(), 1);
    }

    #[test]
    fn crlf_gives_the_same_as_lf() {
        let lines = [RMC_2011, GSV, GGA_2011, GNRMC_2020, GNGGA_2020];
        let lf = parse_nmea_log(&lines.join("\n"));
        let crlf = parse_nmea_log(&(lines.join("\r\n") + "\r\n"));
        assert_eq!(lf, crlf);
        assert_eq!(crlf.fixes.len(), 2);
        assert_eq!(crlf.stats.unparsable, 0);
    }

    #[test]
    fn no_fix_reports_are_dropped_as_invalid() {
        let rmc_void =
            with_checksum("GPRMC,123520,V,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W");
        let gga_zero = with_checksum("GPGGA,123520,,,,,0,00,99.9,,,,,,");
        let log = parse_nmea_log(
            &[GNGGA_NO_FIX, GNRMC_NO_FIX, RMC_1994, &rmc_void, &gga_zero].join("\n"),
        );
        // Two untimed no-fix reports, and one merged epoch of quality 0.
        assert_eq!(log.stats.invalid_quality, 3);
        assert_eq!(log.stats.merged, 1);
        assert_eq!(log.fixes.len(), 1);
        assert_eq!(log.fixes[0].timestamp_ns, 764_426_119 * S);
    }

    #[test]
    fn file_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let good = dir.path().join("good.nmea");
        std::fs::write(&good, [RMC_1994, GGA_1994].join("\r\n")).unwrap();
        assert_eq!(read_nmea_file(&good).unwrap().fixes.len(), 1);

        let garbage = dir.path().join("garbage.nmea");
        std::fs::write(&garbage, "no\nfixes\nhere\n").unwrap();
        let err = read_nmea_file(&garbage).unwrap_err().to_string();
        assert!(
            err.contains("garbage.nmea") && err.contains("3 lines") && err.contains("3 unparsable"),
            "{err}"
        );

        let binary = dir.path().join("binary.nmea");
        std::fs::write(&binary, [0u8, 1, 2, 3, b'$', 0, 0, 0]).unwrap();
        let err = read_nmea_file(&binary).unwrap_err();
        assert!(
            matches!(err, TrackError::NotText { .. }) && err.to_string().contains("binary.nmea")
        );

        let missing = dir.path().join("missing.nmea");
        let err = read_nmea_file(&missing).unwrap_err();
        assert!(
            matches!(err, TrackError::Unreadable { .. })
                && err.to_string().contains("missing.nmea")
        );
    }

    /// Issue 11, item 7: minutes of 60 or more, or degrees off the globe, are not a
    /// position; `5475.000000` once gave an orientation of -89.6 deg.
    #[test]
    fn minutes_of_sixty_or_more_are_unparsable() {
        let rmc = |lat: &str, lon: &str| {
            with_checksum(&format!(
                "GPRMC,123519,A,{lat},N,{lon},E,022.4,084.4,230394,003.1,W"
            ))
        };
        let good = parse_nmea_log(&rmc("4807.038", "01131.000"));
        assert_eq!(good.fixes.len(), 1);
        assert_fix(
            &good.fixes[0],
            764_426_119 * S,
            deg(48.0, 7.038),
            deg(11.0, 31.0),
            1,
        );
        for (lat, lon) in [
            // Unpadded degrees, which the `nmea` crate would read by position as 113 deg.
            ("4807.038", "1131.000"),
            ("5475.000000", "01131.000"),
            ("4860.000", "01131.000"),
            ("4807.038", "01160.5"),
            ("9001.000", "01131.000"),
            ("4807.038", "18000.001"),
            ("4807.038", "181000.0"),
            ("48x7.038", "01131.000"),
            ("4807.038", "0113e.000"),
        ] {
            let log = parse_nmea_log(&rmc(lat, lon));
            assert!(log.fixes.is_empty(), "{lat} {lon} accepted");
            assert_eq!(log.stats.unparsable, 1, "{lat} {lon}");
        }
        let gga = with_checksum("GPGGA,123519,4875.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,");
        let log = parse_nmea_log(&[RMC_1994, gga.as_str()].join("\n"));
        assert_eq!((log.stats.rmc, log.stats.unparsable), (1, 1));
    }

    /// Issue 11, item 7: an RMC with status V is not rescued by a GGA of quality 1 of the
    /// same epoch (or the other way round): the receiver said the fix is invalid.
    #[test]
    fn an_invalid_sentence_invalidates_its_epoch() {
        let rmc_v =
            with_checksum("GPRMC,123519,V,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W");
        let gga_0 = with_checksum("GPGGA,123519,4807.038,N,01131.000,E,0,08,0.9,545.4,M,46.9,M,,");
        for text in [
            [rmc_v.as_str(), GGA_1994].join("\n"),
            [RMC_1994, gga_0.as_str()].join("\n"),
        ] {
            let log = parse_nmea_log(&text);
            assert!(log.fixes.is_empty(), "{text}");
            assert_eq!((log.stats.merged, log.stats.invalid_quality), (1, 1));
        }
        // Both valid: one fix of GGA's quality.
        let log = parse_nmea_log(&[RMC_1994, GGA_1994].join("\n"));
        assert_eq!(log.fixes.len(), 1);
    }

    /// Issue 11, item 1: a device that never ends, or a line that never ends, costs
    /// bounded memory and gives an error naming the file.
    #[test]
    fn endless_or_binary_input_is_refused_without_reading_it_all() {
        let path = Path::new("/dev/zero");
        // An endless stream of zero bytes is refused at the first sniff, not after
        // reading gigabytes.
        let err = read_nmea_file(path).unwrap_err();
        assert!(matches!(err, TrackError::NotText { .. }), "{err}");
        assert!(err.to_string().contains("/dev/zero"), "{err}");

        // 100 MB of text without a newline, then a good log: the long line is one
        // unparsable line, and the fixes after it are read.
        struct Endless(u64);
        impl std::io::Read for Endless {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                let n = (buf.len() as u64).min(self.0) as usize;
                buf[..n].fill(b'A');
                self.0 -= n as u64;
                Ok(n)
            }
        }
        let tail = format!("\n{RMC_1994}\n{GGA_1994}\n");
        let input =
            std::io::BufReader::new(std::io::Read::chain(Endless(100_000_000), tail.as_bytes()));
        let log = read_nmea(input, Path::new("long-line.nmea")).unwrap();
        assert_eq!(log.fixes.len(), 1);
        assert_eq!((log.stats.lines, log.stats.unparsable), (3, 1));

        // Good sentences that never end stop at the size bound, with an error that
        // says so.
        struct Cycle(Vec<u8>, usize);
        impl std::io::Read for Cycle {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                for b in buf.iter_mut() {
                    *b = self.0[self.1 % self.0.len()];
                    self.1 += 1;
                }
                Ok(buf.len())
            }
        }
        let epoch = format!("{RMC_1994}\n{GGA_1994}\n").into_bytes();
        let endless = std::io::BufReader::new(Cycle(epoch, 0));
        let err = read_nmea_limited(endless, Path::new("endless.nmea"), 1 << 20).unwrap_err();
        assert!(
            matches!(err, TrackError::TooLarge { limit, .. } if limit == 1 << 20),
            "{err}"
        );
        assert!(err.to_string().contains("endless.nmea"), "{err}");
    }

    fn pool() -> Vec<String> {
        let mut pool: Vec<String> = [
            RMC_1994, GGA_1994, RMC_2011, GGA_2011, GNRMC_2020, GNGGA_2020, GSV, VTG,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        pool.push(RMC_1994.replace("*6A", "*00"));
        pool.push("garbage".into());
        pool.push(with_checksum(
            "GPRMC,123520,V,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
        ));
        pool
    }

    proptest! {
        /// Every line is accounted for once, every accepted sentence ends in a fix, a
        /// merge or an invalid-quality drop; never a panic.
        #[test]
        fn every_line_is_accounted(picks in proptest::collection::vec(0usize..11, 0..40)) {
            let pool = pool();
            let text: Vec<&str> = picks.iter().map(|&i| pool[i].as_str()).collect();
            let st = parse_nmea_log(&text.join("\n")).stats;
            let log = parse_nmea_log(&text.join("\n"));
            prop_assert_eq!(st.lines, picks.len() as u64);
            prop_assert_eq!(st.lines, st.rmc + st.gga + st.bad_checksum + st.unparsable + st.no_date + st.ignored);
            prop_assert_eq!(log.fixes.len() as u64 + st.invalid_quality, st.rmc + st.gga - st.merged);
            prop_assert!(log.fixes.iter().all(|f| f.quality > 0));
        }

        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
            let log = parse_nmea_log(&text);
            prop_assert!(log.stats.lines as usize <= text.lines().count());
        }
    }
}
