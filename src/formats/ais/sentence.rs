//! The framing of one VDM/VDO sentence (after its TAG block):
//! `!AIVDM,<count>,<number>,<sequence id>,<channel>,<payload>,<fill bits>*hh`, any talker
//! (`!AIVDM`, `!BSVDM`, `!ABVDO`, ...). The checksum is the XOR of the bytes between `!`
//! and `*` and is required: every AIS receiver writes it. Text after the checksum that
//! starts with a comma (the USCG's receiver metadata, `,s28089,d-103,...`) is ignored.

use super::tag::parse_hex_byte;

/// One fragment of an AIS message, borrowed from its line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Fragment<'a> {
    /// Fragments in the message, 1..=9.
    pub count: u8,
    /// This fragment's number, 1..=count.
    pub number: u8,
    /// The sequential message id (0..=9) shared by the fragments of one message; None
    /// (an empty field) on most single-fragment messages.
    pub sequence_id: Option<u8>,
    /// The radio channel (`A`, `B`, `1`, `2`), 0 where the field is empty.
    pub channel: u8,
    /// 6-bit armoured payload characters, all valid (`0`..=`W`, `` ` ``..=`w`).
    pub payload: &'a [u8],
    /// Bits of padding at the end of the payload, 0..=5.
    pub fill_bits: u8,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SentenceError {
    BadChecksum,
    /// Not an NMEA sentence, or a VDM/VDO with bad fields.
    Garbage,
    /// A well-formed sentence of another kind (`$GPRMC`, `!AIALR`, ...).
    Unsupported,
}

/// Whether `b` is a character of the 6-bit payload armour.
pub(super) fn is_armour(b: u8) -> bool {
    matches!(b, b'0'..=b'W' | b'`'..=b'w')
}

/// Parses one sentence; see the module documentation.
pub(super) fn parse_sentence(s: &[u8]) -> Result<Fragment<'_>, SentenceError> {
    use SentenceError::*;
    let (&start, after_start) = s.split_first().ok_or(Garbage)?;
    if !matches!(start, b'!' | b'$') || !s.iter().all(|b| (0x20..0x7f).contains(b)) {
        return Err(Garbage);
    }
    let star = after_start.iter().position(|&b| b == b'*').ok_or(Garbage)?;
    let body = &after_start[..star];
    let tail = &after_start[star + 1..];
    let given = tail.get(..2).and_then(parse_hex_byte).ok_or(Garbage)?;
    if tail.len() > 2 && tail[2] != b',' {
        return Err(Garbage);
    }
    if body.iter().fold(0u8, |x, &b| x ^ b) != given {
        return Err(BadChecksum);
    }
    let mut fields = body.split(|&b| b == b',');
    let address = fields.next().unwrap_or_default();
    match address {
        [t1, t2, b'V', b'D', b'M' | b'O']
            if start == b'!' && t1.is_ascii_alphanumeric() && t2.is_ascii_alphanumeric() => {}
        _ if !address.is_empty()
            && address.len() <= 6
            && address.iter().all(u8::is_ascii_alphanumeric) =>
        {
            return Err(Unsupported)
        }
        _ => return Err(Garbage),
    }
    let mut next = || fields.next().ok_or(Garbage);
    let (count, number, sequence_id, channel, payload, fill) =
        (next()?, next()?, next()?, next()?, next()?, next()?);
    if fields.next().is_some() {
        return Err(Garbage);
    }
    let count = digit(count)
        .filter(|c| (1..=9).contains(c))
        .ok_or(Garbage)?;
    let number = digit(number)
        .filter(|n| (1..=count).contains(n))
        .ok_or(Garbage)?;
    let sequence_id = match sequence_id {
        [] => None,
        id => Some(digit(id).ok_or(Garbage)?),
    };
    let channel = match channel {
        [] => 0,
        [c] if c.is_ascii_alphanumeric() => *c,
        _ => return Err(Garbage),
    };
    if payload.is_empty() || !payload.iter().all(|&b| is_armour(b)) {
        return Err(Garbage);
    }
    let fill_bits = digit(fill).filter(|f| *f <= 5).ok_or(Garbage)?;
    Ok(Fragment {
        count,
        number,
        sequence_id,
        channel,
        payload,
        fill_bits,
    })
}

fn digit(field: &[u8]) -> Option<u8> {
    match field {
        [d @ b'0'..=b'9'] => Some(d - b'0'),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_of_published_sentences() {
        // gpsd's AIVDM documentation, the type 1 example.
        let f = parse_sentence(b"!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5C").unwrap();
        assert_eq!(
            (f.count, f.number, f.sequence_id, f.channel),
            (1, 1, None, b'B')
        );
        assert_eq!(f.payload, b"177KQJ5000G?tO`K>RA1wUbN0TKH");
        assert_eq!(f.fill_bits, 0);
        // gpsd's test/sample.aivdm, the second fragment of its type 5.
        let f = parse_sentence(b"!AIVDM,2,2,1,A,88888888880,2*25").unwrap();
        assert_eq!(
            (f.count, f.number, f.sequence_id, f.channel),
            (2, 2, Some(1), b'A')
        );
        assert_eq!(f.fill_bits, 2);
        // USCG metadata after the checksum (gpsd's sample, a type 10).
        let f = parse_sentence(b"!AIVDM,1,1,,B,:6TMCD1GOS60,0*5B,s36310,d-081,T59.01777335");
        assert_eq!(f.unwrap().payload, b":6TMCD1GOS60");
    }

    /// The checksum of a sentence whose body is given, computed independently in the
    /// test: the NMEA writer's function.
    fn framed(body: &str) -> String {
        format!(
            "!{body}*{:02X}",
            crate::formats::nmea::write::checksum(body)
        )
    }

    #[test]
    fn any_talker_and_vdo() {
        for talker in ["AI", "BS", "AB", "SA"] {
            for kind in ["VDM", "VDO"] {
                let s = framed(&format!(
                    "{talker}{kind},1,1,,A,15M67FC000G?ufbE`FepT@3n00Sa,0"
                ));
                assert!(parse_sentence(s.as_bytes()).is_ok(), "{s}");
            }
        }
    }

    #[test]
    fn what_is_rejected_and_how() {
        use SentenceError::*;
        let cases = [
            (
                "!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5D",
                BadChecksum,
            ),
            ("!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0", Garbage),
            ("!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5CX", Garbage),
            ("AIVDM,2,2,1,B,00000000000,2*26", Garbage),
            ("hello", Garbage),
            ("", Garbage),
        ];
        for (line, want) in cases {
            assert_eq!(parse_sentence(line.as_bytes()), Err(want), "{line}");
        }
        let framed_cases = [
            (
                "GPRMC,123519,A,4807.038,N,01131.000,E,,,230394,,",
                Unsupported,
            ),
            ("AIALR,000000.00,007,A,V,AIS: UTC Lost", Unsupported),
            ("AIVDM,0,1,,A,1,0", Garbage),
            ("AIVDM,1,2,,A,1,0", Garbage),
            ("AIVDM,10,1,,A,1,0", Garbage),
            ("AIVDM,1,1,12,A,1,0", Garbage),
            ("AIVDM,1,1,,AB,1,0", Garbage),
            ("AIVDM,1,1,,A,,0", Garbage),
            ("AIVDM,1,1,,A,1x,0", Garbage),
            ("AIVDM,1,1,,A,1,6", Garbage),
            ("AIVDM,1,1,,A,1,", Garbage),
            ("AIVDM,1,1,,A,1", Garbage),
            ("AIVDM,1,1,,A,1,0,0", Garbage),
            ("A!VDM,1,1,,A,1,0", Garbage),
        ];
        for (body, want) in framed_cases {
            let s = framed(body);
            assert_eq!(parse_sentence(s.as_bytes()), Err(want), "{s}");
        }
        // `$` with VDM is not AIS (AIS encapsulation uses `!`).
        let s = format!("${}", &framed("AIVDM,1,1,,A,1,0")[1..]);
        assert_eq!(parse_sentence(s.as_bytes()), Err(Unsupported));
        // Non-ASCII bytes.
        assert_eq!(
            parse_sentence("!AIVDM,1,1,,A,é,0*00".as_bytes()),
            Err(Garbage)
        );
    }
}
