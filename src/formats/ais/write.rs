//! AIS messages encoded for the simulator and the tests, from the field tables of
//! ITU-R M.1371-5 (Annex 8, sections 3.1, 3.3, 3.18, 3.23, 3.27): bit-exact payloads,
//! 6-bit armour with fill bits, VDM sentences (split at 60 payload characters, a
//! sentence within NMEA's 82) and TAG blocks. Fields sonorient does not read (navigation
//! status, rate of turn, radio state, ETA, ...) are sent as "not available" or 0.

use crate::formats::nmea::write::checksum;

/// Bits of a payload, most significant first.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BitWriter {
    bits: Vec<bool>,
}

impl BitWriter {
    /// The low `width` bits of `value` (two's complement for negative values).
    pub fn int(&mut self, value: i64, width: usize) -> &mut Self {
        for k in (0..width).rev() {
            self.bits.push((value >> k) & 1 == 1);
        }
        self
    }

    /// `text` in AIS 6-bit characters, `chars` of them: upper-cased, padded with `@`,
    /// characters outside the set (`@`, `A`-`Z`, `[\]^_`, space to `?`) sent as `?`.
    pub fn text(&mut self, text: &str, chars: usize) -> &mut Self {
        let mut codes = text.chars().map(|c| match c.to_ascii_uppercase() {
            c @ '@'..='_' => c as i64 - 64,
            c @ ' '..='?' => c as i64,
            _ => '?' as i64,
        });
        for _ in 0..chars {
            self.int(codes.next().unwrap_or(0), 6);
        }
        self
    }

    pub fn len(&self) -> usize {
        self.bits.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bits.is_empty()
    }
}

/// An armoured payload and the fill bits that pad it to whole characters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Armoured {
    pub payload: String,
    pub fill_bits: u8,
}

/// 6-bit ASCII armour: each 6 bits v as the character v + 48, plus 8 more above 39
/// (`0`..`W`, then `` ` ``..`w`); the last character padded with zero fill bits.
pub fn armour(bits: &BitWriter) -> Armoured {
    let fill_bits = (6 - bits.len() % 6) % 6;
    let mut payload = String::with_capacity(bits.len().div_ceil(6));
    for chunk in bits.bits.chunks(6) {
        let v = (0..6).fold(0u8, |v, k| (v << 1) | u8::from(chunk.get(k) == Some(&true)));
        payload.push(char::from(if v < 40 { v + 48 } else { v + 56 }));
    }
    Armoured {
        payload,
        fill_bits: fill_bits as u8,
    }
}

/// What a position report says; None fields are sent as "not available".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFields {
    pub mmsi: u32,
    /// WGS84; NaN sends "not available" (91 / 181).
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub sog_knots: Option<f64>,
    pub cog_deg: Option<f64>,
    pub heading_deg: Option<f64>,
    /// The time stamp field: the UTC second 0..=59, or 60..=63.
    pub second: u8,
}

/// Static data of a ship, for types 5 and 24.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticFields {
    pub mmsi: u32,
    /// At most 20 characters are sent.
    pub name: String,
    /// At most 7 characters are sent.
    pub call_sign: String,
    /// Ship and cargo type, 0 = not available.
    pub ship_type: u8,
    /// Metres from the antenna to bow, stern (0..=511), port, starboard (0..=63).
    pub dimensions_m: [u16; 4],
}

/// Degrees in 1/`per_degree` units, or the "not available" value.
fn coordinate(deg: f64, per_degree: f64, unavailable: f64) -> i64 {
    let deg = if deg.is_finite() { deg } else { unavailable };
    (deg * per_degree).round() as i64
}

/// The common start: message type, repeat indicator 0, MMSI (bits 0-37).
fn header(message_type: u8, mmsi: u32) -> BitWriter {
    let mut w = BitWriter::default();
    w.int(message_type.into(), 6).int(0, 2).int(mmsi.into(), 30);
    w
}

/// SOG 1/10 kn (1023 n/a, 1022 = 102.2 kn or more), longitude and latitude in 1/10000
/// minute (28 and 27 bits), COG 1/10 degree (3600 n/a), true heading (511 n/a),
/// time stamp, as types 1-3 and 18 carry them (with the position accuracy bit between
/// SOG and longitude).
fn motion(w: &mut BitWriter, p: &PositionFields) {
    let sog = p
        .sog_knots
        .map_or(1023, |s| (s * 10.0).round().clamp(0.0, 1022.0) as i64);
    let cog = p
        .cog_deg
        .map_or(3600, |c| ((c * 10.0).round() as i64).rem_euclid(3600));
    let heading = p
        .heading_deg
        .map_or(511, |h| (h.round() as i64).rem_euclid(360));
    w.int(sog, 10)
        .int(0, 1) // position accuracy: low
        .int(coordinate(p.longitude_deg, 600_000.0, 181.0), 28)
        .int(coordinate(p.latitude_deg, 600_000.0, 91.0), 27)
        .int(cog, 12)
        .int(heading, 9)
        .int(p.second.into(), 6);
}

/// Type 1, 2 or 3: class A position report, 168 bits (M.1371-5 Annex 8, 3.1).
pub fn class_a_position(message_type: u8, p: &PositionFields) -> Armoured {
    let mut w = header(message_type, p.mmsi);
    w.int(15, 4) // navigation status: not defined
        .int(-128, 8); // rate of turn: not available
    motion(&mut w, p);
    w.int(0, 2) // special manoeuvre: not available
        .int(0, 3) // spare
        .int(0, 1) // RAIM
        .int(0, 19); // radio status (SOTDMA, UTC direct, slot 0)
    debug_assert_eq!(w.len(), 168);
    armour(&w)
}

/// Type 18: class B position report, 168 bits (3.17).
pub fn class_b_position(p: &PositionFields) -> Armoured {
    let mut w = header(18, p.mmsi);
    w.int(0, 8); // regional reserved
    motion(&mut w, p);
    w.int(0, 2) // regional reserved
        .int(1, 1) // class B unit: carrier sense
        .int(0, 1) // display
        .int(0, 1) // DSC
        .int(1, 1) // whole band
        .int(0, 1) // message 22
        .int(0, 1) // assigned mode: autonomous
        .int(0, 1) // RAIM
        .int(1, 1) // communication state: ITDMA
        .int(0b11 << 17 | 6, 19); // ITDMA state as commonly sent
    debug_assert_eq!(w.len(), 168);
    armour(&w)
}

/// Type 27: long-range broadcast, 96 bits (3.26): positions in 1/10 minute (18 and 17
/// bits), SOG whole knots (63 n/a), COG whole degrees (511 n/a), no heading or second.
pub fn long_range_position(p: &PositionFields) -> Armoured {
    let sog = p
        .sog_knots
        .map_or(63, |s| s.round().clamp(0.0, 62.0) as i64);
    let cog = p
        .cog_deg
        .map_or(511, |c| (c.round() as i64).rem_euclid(360));
    let mut w = header(27, p.mmsi);
    w.int(0, 1) // position accuracy
        .int(0, 1) // RAIM
        .int(15, 4) // navigation status: not defined
        .int(coordinate(p.longitude_deg, 600.0, 181.0), 18)
        .int(coordinate(p.latitude_deg, 600.0, 91.0), 17)
        .int(sog, 6)
        .int(cog, 9)
        .int(0, 1) // position latency: current
        .int(0, 1); // spare
    debug_assert_eq!(w.len(), 96);
    armour(&w)
}

fn dimensions(w: &mut BitWriter, d: [u16; 4]) {
    w.int(d[0].min(511).into(), 9)
        .int(d[1].min(511).into(), 9)
        .int(d[2].min(63).into(), 6)
        .int(d[3].min(63).into(), 6);
}

/// Type 5: static and voyage related data, 424 bits (3.3): two sentences.
pub fn static_and_voyage(s: &StaticFields) -> Armoured {
    let mut w = header(5, s.mmsi);
    w.int(0, 2) // AIS version
        .int(0, 30) // IMO number: not available
        .text(&s.call_sign, 7)
        .text(&s.name, 20)
        .int(s.ship_type.into(), 8);
    dimensions(&mut w, s.dimensions_m);
    w.int(1, 4) // EPFD: GPS
        .int(0, 4) // ETA month: not available
        .int(0, 5) // ETA day
        .int(24, 5) // ETA hour
        .int(60, 6) // ETA minute
        .int(0, 8) // draught
        .text("", 20) // destination
        .int(0, 1) // DTE: available
        .int(0, 1); // spare
    debug_assert_eq!(w.len(), 424);
    armour(&w)
}

/// Type 24 part A: the name, 160 bits (3.23).
pub fn static_report_a(mmsi: u32, name: &str) -> Armoured {
    let mut w = header(24, mmsi);
    w.int(0, 2).text(name, 20);
    debug_assert_eq!(w.len(), 160);
    armour(&w)
}

/// Type 24 part B: ship type, call sign and dimensions, 168 bits (3.23).
pub fn static_report_b(s: &StaticFields) -> Armoured {
    let mut w = header(24, s.mmsi);
    w.int(1, 2)
        .int(s.ship_type.into(), 8)
        .text("", 3) // vendor id
        .int(0, 4) // unit model code
        .int(0, 20) // serial number
        .text(&s.call_sign, 7);
    dimensions(&mut w, s.dimensions_m);
    w.int(1, 4) // EPFD: GPS
        .int(0, 2); // spare
    debug_assert_eq!(w.len(), 168);
    armour(&w)
}

/// Payload characters in one sentence: `!AIVDM,n,n,s,c,` + 60 + `,f*hh` is 80 <= 82.
pub const FRAGMENT_CHARS: usize = 60;

/// The `!AIVDM` sentences of a payload on `channel`: one, or fragments of at most
/// [`FRAGMENT_CHARS`] sharing the sequential message id `sequence_id` (0..=9, sent
/// only where there is more than one fragment); fill bits on the last.
pub fn sentences(a: &Armoured, channel: char, sequence_id: u8) -> Vec<String> {
    let chunks: Vec<&[u8]> = a.payload.as_bytes().chunks(FRAGMENT_CHARS).collect();
    let count = chunks.len();
    let id = if count > 1 {
        (sequence_id % 10).to_string()
    } else {
        String::new()
    };
    chunks
        .iter()
        .enumerate()
        .map(|(k, chunk)| {
            let fill = if k + 1 == count { a.fill_bits } else { 0 };
            let body = format!(
                "AIVDM,{count},{},{id},{channel},{},{fill}",
                k + 1,
                String::from_utf8_lossy(chunk)
            );
            format!("!{body}*{:02X}", checksum(&body))
        })
        .collect()
}

/// `\c:<seconds>*hh\`: whole seconds as an integer, else to the millisecond.
pub fn tag_block(unix_seconds: f64) -> String {
    let value = if unix_seconds.fract() == 0.0 {
        format!("{unix_seconds:.0}")
    } else {
        let v = format!("{unix_seconds:.3}");
        v.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let body = format!("c:{value}");
    format!("\\{body}*{:02X}\\", checksum(&body))
}

/// The lines of a message received at `unix_seconds`, each sentence with its TAG block.
pub fn tagged_lines(
    unix_seconds: f64,
    a: &Armoured,
    channel: char,
    sequence_id: u8,
) -> Vec<String> {
    let tag = tag_block(unix_seconds);
    sentences(a, channel, sequence_id)
        .into_iter()
        .map(|s| format!("{tag}{s}"))
        .collect()
}
