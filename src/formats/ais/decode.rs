//! A whole message's payload decoded into a position report or static data.
//!
//! The 6-bit armour is removed here (the `ais` crate's `unarmor` indexes out of bounds on
//! some fill-bit and length combinations); the message is then parsed by the `ais`
//! crate, which checks the length and the layout of every field. Only the types sonorient
//! uses are handed to it. Latitude and longitude are read here from their bits: the
//! crate makes them f32, 4.3e-4 minute (0.8 m) off on gpsd's documentation example, more
//! than the field's 1e-4 minute resolution.

use ais::messages::static_data_report::MessagePart;
use ais::messages::AisMessage;

use super::{AisClass, AisStatic};

/// The fields of a position report, before it is placed in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Report {
    pub mmsi: u32,
    pub message_type: u8,
    pub class: AisClass,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub sog_knots: Option<f64>,
    pub cog_deg: Option<f64>,
    pub heading_deg: Option<f64>,
    /// The time stamp field (UTC second, 0..=63); None for type 27, which has none.
    pub second: Option<u8>,
}

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Decoded {
    Position(Report),
    /// `receive_ns` left 0, for the caller to set.
    Static(AisStatic),
    /// Another message type.
    Unsupported,
    /// A position report without a position (latitude 91 or longitude 181).
    Unavailable,
    /// Too short, bad armour, invalid fields, coordinates out of range.
    Garbage,
}

/// Message types whose payload is decoded.
fn supported(message_type: u8) -> bool {
    matches!(message_type, 1..=3 | 5 | 18 | 19 | 24 | 27)
}

/// Removes the armour of `payload` (valid armour characters) into `bits`, the last
/// `fill_bits` cleared; returns the number of payload bits.
pub(super) fn unarmour(payload: &[u8], fill_bits: u8, bits: &mut Vec<u8>) -> usize {
    bits.clear();
    bits.resize((payload.len() * 6).div_ceil(8), 0);
    for (k, &c) in payload.iter().enumerate() {
        // '0'..='W' are 0..=39, '`'..='w' are 40..=63.
        let v = c.wrapping_sub(48);
        let v = (if v >= 48 { v - 8 } else { v }) & 0x3f;
        for j in 0..6 {
            if v & (0x20 >> j) != 0 {
                let bit = k * 6 + j;
                bits[bit / 8] |= 0x80 >> (bit % 8);
            }
        }
    }
    let n = (payload.len() * 6).saturating_sub(usize::from(fill_bits));
    for bit in n..payload.len() * 6 {
        bits[bit / 8] &= !(0x80 >> (bit % 8));
    }
    n
}

/// `width` bits from bit `start` (0 = the first), most significant first; zeros past
/// the end.
fn field(bits: &[u8], start: usize, width: usize) -> u32 {
    (start..start + width).fold(0, |v, bit| {
        let b = bits
            .get(bit / 8)
            .is_some_and(|byte| byte & (0x80 >> (bit % 8)) != 0);
        (v << 1) | u32::from(b)
    })
}

/// A two's complement field.
fn signed_field(bits: &[u8], start: usize, width: usize) -> i32 {
    let v = field(bits, start, width);
    ((v << (32 - width)) as i32) >> (32 - width)
}

/// Decodes a message's payload (valid armour, as the sentence parser checked).
pub(super) fn decode(payload: &[u8], fill_bits: u8, bits: &mut Vec<u8>) -> Decoded {
    let n = unarmour(payload, fill_bits, bits);
    if n < 38 {
        return Decoded::Garbage;
    }
    let message_type = field(bits, 0, 6) as u8;
    if !supported(message_type) {
        return Decoded::Unsupported;
    }
    let Ok(message) = ais::messages::parse(bits) else {
        return Decoded::Garbage;
    };
    match message {
        AisMessage::PositionReport(r) => {
            let motion = (r.speed_over_ground, r.course_over_ground, r.true_heading);
            position(bits, message_type, r.mmsi, motion, Some(r.timestamp), 61)
        }
        AisMessage::StandardClassBPositionReport(r) => {
            let motion = (r.speed_over_ground, r.course_over_ground, r.true_heading);
            position(bits, message_type, r.mmsi, motion, Some(r.timestamp), 57)
        }
        AisMessage::ExtendedClassBPositionReport(r) => {
            let motion = (r.speed_over_ground, r.course_over_ground, r.true_heading);
            position(bits, message_type, r.mmsi, motion, Some(r.timestamp), 57)
        }
        AisMessage::LongRangeAisBroadcastMessage(r) => {
            let motion = (r.speed_over_ground, r.course_over_ground, None);
            position(bits, message_type, r.mmsi, motion, None, 44)
        }
        AisMessage::StaticAndVoyageRelatedData(s) => Decoded::Static(AisStatic {
            mmsi: s.mmsi,
            receive_ns: 0,
            name: text(&s.vessel_name),
            ship_type: s.ship_type.map(u8::from),
            dimensions_m: dimensions([
                s.dimension_to_bow,
                s.dimension_to_stern,
                s.dimension_to_port,
                s.dimension_to_starboard,
            ]),
        }),
        AisMessage::StaticDataReport(s) => match s.message_part {
            MessagePart::PartA { vessel_name } => Decoded::Static(AisStatic {
                mmsi: s.mmsi,
                receive_ns: 0,
                name: text(&vessel_name),
                ship_type: None,
                dimensions_m: None,
            }),
            MessagePart::PartB {
                ship_type,
                dimension_to_bow,
                dimension_to_stern,
                dimension_to_port,
                dimension_to_starboard,
                ..
            } => Decoded::Static(AisStatic {
                mmsi: s.mmsi,
                receive_ns: 0,
                name: None,
                ship_type: ship_type.map(u8::from),
                // An auxiliary craft (MMSI 98MIDXXXX) sends its mother ship's MMSI in
                // these 30 bits instead.
                dimensions_m: if s.mmsi / 10_000_000 == 98 {
                    None
                } else {
                    dimensions([
                        dimension_to_bow,
                        dimension_to_stern,
                        dimension_to_port,
                        dimension_to_starboard,
                    ])
                },
            }),
            MessagePart::Unknown(_) => Decoded::Garbage,
        },
        _ => Decoded::Unsupported,
    }
}

type Motion = (Option<f32>, Option<f32>, Option<u16>);

/// A position report from the crate's motion fields and this module's coordinates,
/// longitude at bit `lon_bit` and latitude right after it.
fn position(
    bits: &[u8],
    message_type: u8,
    mmsi: u32,
    (sog, cog, heading): Motion,
    second: Option<u8>,
    lon_bit: usize,
) -> Decoded {
    // Type 27: 18 + 17 bits in 1/10 minute; the others 28 + 27 bits in 1/10000 minute.
    let (lon_width, lat_width, per_degree) = if message_type == 27 {
        (18, 17, 600.0)
    } else {
        (28, 27, 600_000.0)
    };
    let lon = signed_field(bits, lon_bit, lon_width);
    let lat = signed_field(bits, lon_bit + lon_width, lat_width);
    let (lon, lat) = (f64::from(lon) / per_degree, f64::from(lat) / per_degree);
    if lat == 91.0 || lon == 181.0 {
        return Decoded::Unavailable;
    }
    if lat.abs() > 90.0 || lon.abs() > 180.0 {
        return Decoded::Garbage;
    }
    // Type 27: whole knots and degrees; the others tenths. The f32 the crate gives is
    // rounded back to the field's resolution, which it represents exactly.
    let tenths = message_type != 27;
    let resolution = |v: f32| {
        if tenths {
            (f64::from(v) * 10.0).round() / 10.0
        } else {
            f64::from(v).round()
        }
    };
    let class = match message_type {
        1..=3 => AisClass::A,
        18 | 19 => AisClass::B,
        _ => AisClass::LongRange,
    };
    Decoded::Position(Report {
        mmsi,
        message_type,
        class,
        latitude_deg: lat,
        longitude_deg: lon,
        sog_knots: sog.map(resolution),
        // 360.0 and above are "not available" (3600) or invalid.
        cog_deg: cog.map(resolution).filter(|c| *c < 360.0),
        // 0..=359; 511 is "not available" (None from the crate), 360..=510 invalid.
        heading_deg: heading.filter(|h| *h < 360).map(f64::from),
        second,
    })
}

fn text(s: &str) -> Option<String> {
    let s = s.trim_end_matches(['@', ' ']).trim();
    (!s.is_empty()).then(|| s.to_string())
}

fn dimensions(d: [u16; 4]) -> Option<[f64; 4]> {
    (d != [0; 4]).then(|| d.map(f64::from))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unarmour_by_hand() {
        let mut bits = Vec::new();
        // '1' = 1 = 000001, 'w' = 63 = 111111, '`' = 40 = 101000, 'W' = 39 = 100111.
        assert_eq!(unarmour(b"1w`W", 0, &mut bits), 24);
        assert_eq!(bits, [0b0000_0111, 0b1111_1010, 0b0010_0111]);
        // Fill bits cleared: the last 4 of 'w'.
        assert_eq!(unarmour(b"w", 4, &mut bits), 2);
        assert_eq!(bits, [0b1100_0000]);
        assert_eq!(field(&[0b0000_0111, 0b1111_1010], 5, 6), 0b111111);
        assert_eq!(signed_field(&[0b1111_1110], 0, 8), -2);
        assert_eq!(signed_field(&[0b0111_1110], 0, 4), 7);
        assert_eq!(field(&[0xff], 4, 8), 0xf0, "zeros past the end");
    }

    #[test]
    fn short_and_unsupported_payloads() {
        let mut bits = Vec::new();
        assert_eq!(decode(b"1", 0, &mut bits), Decoded::Garbage);
        // A type 1 of 60 bits.
        assert_eq!(decode(b"1234567890", 0, &mut bits), Decoded::Garbage);
        // Type 4 (base station), from gpsd's sample.aivdm.
        assert_eq!(
            decode(b"403OviQuMGCqWrRO9>E6fE700@GO", 0, &mut bits),
            Decoded::Unsupported
        );
    }

    /// The coordinates read here against the crate's own (f32) for gpsd's samples of
    /// types 1, 18, 19 and 27: the same field, the crate's within f32 rounding.
    #[test]
    fn coordinates_agree_with_the_crates_f32() {
        let mut bits = Vec::new();
        for payload in [
            &b"177KQJ5000G?tO`K>RA1wUbN0TKH"[..],
            b"15RTgt0PAso;90TKcjM8h6g208CQ",
            b"B52K>;h00Fc>jpUlNV@ikwpUoP06",
            b"C5N3SRgPEnJGEBT>NhWAwwo862PaLELTBJ:V00000000S0D:R220",
            b"KC5E2b@U19PFdLbMuc5=ROv62<7m",
        ] {
            let Decoded::Position(ours) = decode(payload, 0, &mut bits) else {
                panic!("{payload:?}");
            };
            let (lat, lon) = match ais::messages::parse(&bits).unwrap() {
                AisMessage::PositionReport(r) => (r.latitude, r.longitude),
                AisMessage::StandardClassBPositionReport(r) => (r.latitude, r.longitude),
                AisMessage::ExtendedClassBPositionReport(r) => (r.latitude, r.longitude),
                AisMessage::LongRangeAisBroadcastMessage(r) => (r.latitude, r.longitude),
                other => panic!("{other:?}"),
            };
            for (theirs, ours) in [(lat, ours.latitude_deg), (lon, ours.longitude_deg)] {
                let theirs = f64::from(theirs.unwrap());
                // The crate makes the 28-bit integer an f32 (24-bit mantissa) before it
                // divides: 7.1e-6 deg (4.3e-4 minute) off at worst here, on gpsd's
                // documentation example.
                assert!((theirs - ours).abs() <= 1e-5, "{theirs} vs {ours}");
            }
        }
    }
}
