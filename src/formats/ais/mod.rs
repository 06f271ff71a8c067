//! AIS, ships of opportunity (CONVENTIONS.md section 5): NMEA 0183 `!AIVDM`/`!AIVDO`
//! sentences (ITU-R M.1371), any talker, one a line, timed by an NMEA 4.10 TAG block
//! `\c:<UNIX seconds>*hh\` before the sentence.
//!
//! The layers, each its own file: `tag` (TAG blocks and their checksum), `sentence` (the
//! framing, checksum and fragment fields of a VDM/VDO), `assemble` (multi-fragment
//! messages put back together, bounded), `decode` (the payload, through the `ais` crate,
//! into [`AisPosition`] and [`AisStatic`]), `placement` (a report at its own UTC second),
//! `parse` (one line through all of these, every line counted once in [`AisStats`]),
//! `read` (log files) and `stream` (UDP datagrams and byte streams, live). `write` is the
//! encoder the simulator and the tests use, written from the ITU-R M.1371 field tables.
//!
//! Positions come from message types 1, 2, 3 (class A), 18, 19 (class B) and 27 (long
//! range); static data (name, ship type, the antenna's distances to bow, stern, port and
//! starboard) from types 5 and 24 (part A: the name; part B: type and dimensions).

mod assemble;
mod decode;
mod parse;
mod placement;
pub mod read;
mod sentence;
pub mod stream;
mod tag;
pub mod write;

#[cfg(test)]
mod tests;

pub use read::{parse_ais_log, read_ais, read_ais_file, AisError, AisLog};
pub use stream::AisStream;

use std::fmt;

/// Which kind of station sent a position report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum AisClass {
    /// Types 1, 2, 3: class A (SOLAS ships), every 2 to 10 s under way.
    A,
    /// Types 18, 19: class B (small craft), every 30 s or less often.
    B,
    /// Type 27: long-range broadcast (satellite reception), positions to 1/10 minute.
    LongRange,
}

/// Where a position's `timestamp_ns` came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum TimeFrom {
    /// The report's own UTC second, in the minute of its receive time.
    ReportSecond,
    /// The receive time: the report's second said "not available" (60..=63), or the
    /// message has none (type 27).
    ReceiveTime,
}

/// One position report of one ship (a ship is its MMSI).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AisPosition {
    pub mmsi: u32,
    /// When the message was received: its TAG block's `c:`, or live its arrival.
    pub receive_ns: i64,
    /// When the ship was at this position (see [`TimeFrom`]).
    pub timestamp_ns: i64,
    /// WGS84, resolution 1/10000 minute (1/10 minute for type 27).
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    /// Speed over ground, knots; None where not available.
    pub sog_knots: Option<f64>,
    /// Course over ground, degrees true; None where not available.
    pub cog_deg: Option<f64>,
    /// True heading, degrees; None where not available (and always for type 27).
    pub heading_deg: Option<f64>,
    /// The ITU-R M.1371 message type (1, 2, 3, 18, 19 or 27).
    pub message_type: u8,
    pub class: AisClass,
    pub time_from: TimeFrom,
}

/// Static data of one ship: type 5 carries all of it; type 24 part A the name only, part
/// B the ship type and dimensions only.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AisStatic {
    pub mmsi: u32,
    pub receive_ns: i64,
    /// Vessel name, trailing `@` padding and spaces removed; None when empty.
    pub name: Option<String>,
    /// Ship and cargo type, 1..=99; None where not available (0) or out of range.
    pub ship_type: Option<u8>,
    /// Metres from the GPS antenna to bow (A), stern (B), port (C) and starboard (D);
    /// None where all four are 0 (not available), and for an auxiliary craft's type 24 B,
    /// whose same bits hold the mother ship's MMSI.
    pub dimensions_m: Option<[f64; 4]>,
}

/// What happened to the lines of an AIS log or stream. Every non-blank line lands in
/// exactly one of `positions`, `statics`, `fragments`, `bad_checksum`, `untimed`,
/// `unsupported`, `unavailable_position`, `garbage` and `overlong`: their sum,
/// [`AisStats::accounted`], equals `lines`. A message of several fragments is counted on
/// its last line, the others as `fragments`. `incomplete` counts groups of fragments,
/// not lines, and `timestamp_unavailable` is a part of `positions`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct AisStats {
    /// Non-blank lines.
    pub lines: u64,
    /// Position reports decoded (types 1, 2, 3, 18, 19, 27).
    pub positions: u64,
    /// Static data decoded (types 5 and 24).
    pub statics: u64,
    /// Fragments of multi-sentence messages other than the one that completed a message:
    /// held for reassembly, or belonging to a group that was dropped.
    pub fragments: u64,
    /// Sentences, or the TAG blocks before them, whose checksum did not match.
    pub bad_checksum: u64,
    /// Messages without a receive time (in a file: no TAG block with `c:`).
    pub untimed: u64,
    /// Groups of fragments dropped before they were complete: a fragment missing, a new
    /// group with the same key, older than [`MAX_GROUP_AGE_NS`], more than
    /// [`MAX_PENDING_GROUPS`] pending, or pending at the end of a log. Not a line count:
    /// the lines of these groups are in `fragments`, as are later fragments whose group
    /// never started (its first fragment skipped for a counted reason).
    pub incomplete: u64,
    /// Well-formed sentences other than VDM/VDO, and AIS message types other than the
    /// position and static ones above.
    pub unsupported: u64,
    /// Position reports saying the position is not available (latitude 91, longitude 181).
    pub unavailable_position: u64,
    /// Lines that are not an NMEA sentence, malformed fields, payloads the decoder
    /// rejects (too short, invalid values), coordinates out of range.
    pub garbage: u64,
    /// Lines longer than [`MAX_LINE_BYTES`], dropped unread.
    pub overlong: u64,
    /// Of `positions`: those placed at the receive time because the report's second was
    /// 60..=63 (not available, manual input, dead reckoning, inoperative).
    pub timestamp_unavailable: u64,
}

impl AisStats {
    /// The sum of the per-line counters; equals `lines`.
    pub fn accounted(&self) -> u64 {
        self.positions
            + self.statics
            + self.fragments
            + self.bad_checksum
            + self.untimed
            + self.unsupported
            + self.unavailable_position
            + self.garbage
            + self.overlong
    }
}

impl fmt::Display for AisStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} lines: {} positions ({} at the receive time), {} static, {} fragments \
             ({} groups incomplete), {} bad checksum, {} untimed, {} unsupported, \
             {} without position, {} garbage, {} overlong",
            self.lines,
            self.positions,
            self.timestamp_unavailable,
            self.statics,
            self.fragments,
            self.incomplete,
            self.bad_checksum,
            self.untimed,
            self.unsupported,
            self.unavailable_position,
            self.garbage,
            self.overlong
        )
    }
}

/// The longest line kept. A sentence is at most 82 characters, a TAG block adds a few
/// dozen; longer lines are counted `overlong` without being held.
pub const MAX_LINE_BYTES: usize = 1024;
pub use assemble::{MAX_GROUP_AGE_NS, MAX_PENDING_GROUPS};
