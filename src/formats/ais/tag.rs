//! NMEA 4.10 TAG blocks before a sentence: `\c:1700000000*hh\`, or with other fields,
//! comma-separated (`\s:rcv1,c:1700000000.5*hh\`). The checksum is the XOR of the bytes
//! between the opening `\` and the `*`. Only `c:` (UNIX time of reception) is used; `s:`
//! (source), `g:` (grouping), `n:`, `r:`, `t:` and the rest are passed over.

/// Why a line's TAG block was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum TagError {
    BadChecksum,
    /// No closing `\`, no `*hh`, or a `c:` that is not a time.
    Malformed,
}

/// Seconds with more digits than this are milliseconds: 1e11 s is the year 5138, while
/// 1e11 ms is 1973. Some relays write `c:` in milliseconds (13 digits) against the
/// standard; both occur in the wild.
const MILLISECONDS_ABOVE: u64 = 100_000_000_000;

/// Splits the TAG blocks off the front of `line`: the receive time of the first `c:`
/// (UTC ns) if any, and the rest of the line (the sentence).
pub(super) fn split_tag(line: &[u8]) -> Result<(Option<i64>, &[u8]), TagError> {
    let mut rest = line;
    let mut time = None;
    while let Some(after) = rest.strip_prefix(b"\\") {
        let end = after
            .iter()
            .position(|&b| b == b'\\')
            .ok_or(TagError::Malformed)?;
        let block = &after[..end];
        rest = &after[end + 1..];
        let star = block
            .iter()
            .rposition(|&b| b == b'*')
            .ok_or(TagError::Malformed)?;
        let (body, hex) = (&block[..star], &block[star + 1..]);
        let given = parse_hex_byte(hex).ok_or(TagError::Malformed)?;
        if body.iter().fold(0u8, |x, &b| x ^ b) != given {
            return Err(TagError::BadChecksum);
        }
        for field in body.split(|&b| b == b',') {
            if let Some(value) = field.strip_prefix(b"c:") {
                let t = parse_unix_time(value).ok_or(TagError::Malformed)?;
                time = time.or(Some(t));
            }
        }
    }
    Ok((time, rest))
}

/// Two hex digits, either case.
pub(super) fn parse_hex_byte(hex: &[u8]) -> Option<u8> {
    match hex {
        [h, l] => Some(hex_digit(*h)? << 4 | hex_digit(*l)?),
        _ => None,
    }
}

fn hex_digit(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// UNIX seconds, integer or decimal, to ns, exactly (an f64 would lose the last few
/// hundred ns of a present-day time). Values above [`MILLISECONDS_ABOVE`] are ms.
fn parse_unix_time(value: &[u8]) -> Option<i64> {
    let (whole, fraction) = match value.iter().position(|&b| b == b'.') {
        Some(dot) => (&value[..dot], &value[dot + 1..]),
        None => (value, &[][..]),
    };
    // 16 digits: ms up to the year 2286 and beyond; anything longer is not a time.
    if whole.is_empty() || whole.len() > 16 || !whole.iter().all(u8::is_ascii_digit) {
        return None;
    }
    if !fraction.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let whole: u64 = whole
        .iter()
        .fold(0u64, |n, &d| n * 10 + u64::from(d - b'0'));
    let (unit_ns, digits) = if whole > MILLISECONDS_ABOVE {
        (1_000_000u64, 6)
    } else {
        (1_000_000_000u64, 9)
    };
    // The fraction in ns, its digits beyond the ns truncated.
    let mut fraction_ns = 0u64;
    let mut scale = unit_ns;
    for &d in fraction.iter().take(digits) {
        scale /= 10;
        fraction_ns += u64::from(d - b'0') * scale;
    }
    let ns = u128::from(whole) * u128::from(unit_ns) + u128::from(fraction_ns);
    i64::try_from(ns).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The TAG checksum computed by hand for `c:1700000000`: XOR of its 12 bytes.
    /// 'c'^':' = 0x63^0x3a = 0x59; ^'1' (0x31) = 0x68; ^'7' (0x37) = 0x5f; ^'0' = 0x6f;
    /// seven more '0' (0x30) toggle it an odd number of times: 0x5f.
    #[test]
    fn a_hand_checked_tag_block() {
        let line = b"\\c:1700000000*5F\\!AIVDM,1,1,,A,x,0*00";
        let (t, rest) = split_tag(line).unwrap();
        assert_eq!(t, Some(1_700_000_000_000_000_000));
        assert_eq!(rest, b"!AIVDM,1,1,,A,x,0*00");
        // Lower-case hex is accepted too.
        assert_eq!(split_tag(b"\\c:1700000000*5f\\!").unwrap().0, t);
    }

    fn tagged(body: &str) -> String {
        let x = body.bytes().fold(0u8, |x, b| x ^ b);
        format!("\\{body}*{x:02X}\\!AIVDM")
    }

    #[test]
    fn decimal_and_millisecond_times_and_other_fields() {
        let t = |body: &str| split_tag(tagged(body).as_bytes()).unwrap().0;
        assert_eq!(t("c:1700000000.5"), Some(1_700_000_000_500_000_000));
        assert_eq!(t("s:rcv1,c:1700000000.5"), Some(1_700_000_000_500_000_000));
        assert_eq!(
            t("c:1700000000.123456789123"),
            Some(1_700_000_000_123_456_789)
        );
        // 13 digits: milliseconds.
        assert_eq!(t("c:1700000000250"), Some(1_700_000_000_250_000_000));
        assert_eq!(t("c:1700000000250.5"), Some(1_700_000_000_250_500_000));
        // One more than 1e11 is ms (1973); exactly 1e11 is seconds, beyond i64 ns (2262).
        assert_eq!(t("c:100000000001"), Some(100_000_000_001_000_000));
        assert_eq!(
            split_tag(tagged("c:100000000000").as_bytes()),
            Err(TagError::Malformed)
        );
        assert_eq!(t("s:rcv1,g:1-2-73"), None);
        assert_eq!(t("c:0"), Some(0));
    }

    #[test]
    fn bad_checksums_and_malformed_blocks() {
        assert_eq!(
            split_tag(b"\\c:1700000000*5E\\!AIVDM"),
            Err(TagError::BadChecksum)
        );
        for bad in [
            &b"\\c:1700000000*5F!AIVDM"[..],
            b"\\c:1700000000\\!AIVDM",
            b"\\c:1700000000*5\\!AIVDM",
            b"\\c:1700000000*5G\\!AIVDM",
        ] {
            assert_eq!(split_tag(bad), Err(TagError::Malformed), "{bad:?}");
        }
        for value in ["c:", "c:-5", "c:17e8", "c:1.2.3", "c:12345678901234567"] {
            assert_eq!(
                split_tag(tagged(value).as_bytes()),
                Err(TagError::Malformed),
                "{value}"
            );
        }
    }

    #[test]
    fn no_tag_block_leaves_the_line() {
        assert_eq!(split_tag(b"!AIVDM,1"), Ok((None, &b"!AIVDM,1"[..])));
    }
}
