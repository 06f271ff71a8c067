//! Placement through the whole reader, reassembly of real lines, and what is skipped,
//! counted exactly; property tests: nothing panics, every line is counted once.

use proptest::prelude::*;

use super::{parse, tagged, NOON_S, S};
use crate::formats::ais::write::{self, PositionFields, StaticFields};
use crate::formats::ais::{AisStats, AisStream, TimeFrom, MAX_LINE_BYTES};
use crate::formats::nmea::write::checksum;

fn position(mmsi: u32, second: u8) -> write::Armoured {
    write::class_a_position(
        1,
        &PositionFields {
            mmsi,
            latitude_deg: 54.5,
            longitude_deg: 18.5,
            sog_knots: Some(8.0),
            cog_deg: Some(45.0),
            heading_deg: Some(44.0),
            second,
        },
    )
}

fn type_5(mmsi: u32, channel: char, id: u8) -> Vec<String> {
    let s = StaticFields {
        mmsi,
        name: format!("SHIP {mmsi}"),
        call_sign: "ABC".into(),
        ship_type: 80,
        dimensions_m: [100, 20, 5, 10],
    };
    write::sentences(&write::static_and_voyage(&s), channel, id)
}

#[test]
fn a_report_is_placed_at_its_second_in_the_nearest_minute() {
    let text = tagged(
        NOON_S + 62,
        &[&write::sentences(&position(1, 59), 'A', 0)[0]],
    ) + &tagged(
        NOON_S + 62,
        &[&write::sentences(&position(2, 60), 'A', 0)[0]],
    ) + &tagged(
        NOON_S + 62,
        &[&write::sentences(&position(3, 3), 'A', 0)[0]],
    );
    let log = parse(&text);
    let placed: Vec<_> = log
        .positions
        .iter()
        .map(|p| (p.timestamp_ns - NOON_S * S, p.time_from))
        .collect();
    assert_eq!(
        placed,
        [
            (59 * S, TimeFrom::ReportSecond), // :59 received 12:01:02 -> 12:00:59
            (62 * S, TimeFrom::ReceiveTime),  // 60: not available
            (63 * S, TimeFrom::ReportSecond), // :03 -> 12:01:03, a second after receipt
        ]
    );
    assert_eq!(log.stats.timestamp_unavailable, 1);
}

#[test]
fn reassembly_of_interleaved_missing_and_repeated_fragments() {
    let (a, b, c) = (type_5(1, 'A', 1), type_5(2, 'B', 1), type_5(3, 'A', 2));
    let text = tagged(
        NOON_S,
        &[
            &a[0], &b[0], &a[1], &b[1], // interleaved on two channels: both complete
            &c[0], &c[0], &c[1], // the first fragment twice: one group lost, one complete
            &a[1], // a second fragment whose first is gone: a fragment
            &b[0], // pending at the end of the log: lost
        ],
    );
    let log = parse(&text);
    let mmsis: Vec<u32> = log.statics.iter().map(|s| s.mmsi).collect();
    assert_eq!(mmsis, [1, 2, 3]);
    let st = log.stats;
    assert_eq!(
        (st.lines, st.statics, st.fragments, st.incomplete),
        (9, 3, 6, 2),
        "{st}"
    );
}

#[test]
fn groups_age_out_and_take_the_first_fragments_time() {
    let a = type_5(1, 'A', 1);
    // The second fragment 6 s after the first: the group aged out (5 s) first.
    let late = tagged(NOON_S, &[&a[0]]) + &tagged(NOON_S + 6, &[&a[1]]);
    let st = parse(&late).stats;
    assert_eq!((st.statics, st.fragments, st.incomplete), (0, 2, 1), "{st}");
    // A second fragment without a TAG block belongs to its timed first one.
    let log = parse(&(tagged(NOON_S, &[&a[0]]) + &a[1] + "\n"));
    assert_eq!(log.statics.len(), 1, "{}", log.stats);
    assert_eq!(log.statics[0].receive_ns, NOON_S * S);
    // Neither timed: the message is untimed, counted on its last line.
    let st = parse(&format!("{}\n{}\n", a[0], a[1])).stats;
    assert_eq!(
        (st.lines, st.fragments, st.untimed, st.statics),
        (2, 1, 1, 0),
        "{st}"
    );
}

#[test]
fn skipped_lines_are_counted_by_reason() {
    let good = &write::sentences(&position(9, 1), 'A', 0)[0];
    let tag = write::tag_block(NOON_S as f64);
    let bad_sentence = good.replace("*", "0*"); // payload changed, checksum not
    let bad_tag = tag.replace("*", "1*");
    let gga = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
    let text = [
        format!("{tag}{good}"),         // position
        good.to_string(),               // untimed
        format!("{tag}{bad_sentence}"), // bad checksum
        format!("{bad_tag}{good}"),     // bad checksum (the TAG's)
        format!("{tag}{gga}"),          // unsupported sentence
        format!("\\c:1*00{good}"),      // garbage: TAG never closed
        "garbage \u{7}\u{1b}[0m".to_string(),
        "x".repeat(MAX_LINE_BYTES + 1), // overlong
        "   ".to_string(),              // blank: not a line
    ]
    .join("\n");
    let st = parse(&text).stats;
    let want = AisStats {
        lines: 8,
        positions: 1,
        untimed: 1,
        bad_checksum: 2,
        unsupported: 1,
        garbage: 2,
        overlong: 1,
        ..AisStats::default()
    };
    assert_eq!(st, want, "{st}");
}

/// A sentence with the payload given and a correct checksum, TAG-timed.
fn framed(payload: &str, fill: u8) -> String {
    let body = format!("AIVDM,1,1,,A,{payload},{fill}");
    format!(
        "{}!{body}*{:02X}",
        write::tag_block(NOON_S as f64),
        checksum(&body)
    )
}

fn armour_char() -> impl Strategy<Value = char> {
    prop_oneof![
        (b'0'..=b'W').prop_map(char::from),
        (b'`'..=b'w').prop_map(char::from)
    ]
}

/// Real lines of every kind the encoder writes, to be cut and mutated.
fn real_lines() -> Vec<String> {
    let mut lines = Vec::new();
    lines.extend(write::tagged_lines(NOON_S as f64, &position(5, 5), 'A', 0));
    lines.extend(write::tagged_lines(
        NOON_S as f64,
        &write::class_b_position(&PositionFields {
            mmsi: 6,
            latitude_deg: -1.0,
            longitude_deg: -2.0,
            sog_knots: None,
            cog_deg: None,
            heading_deg: None,
            second: 63,
        }),
        'B',
        0,
    ));
    for l in type_5(7, 'A', 4) {
        lines.push(format!("{}{l}", write::tag_block(NOON_S as f64)));
    }
    lines.push(framed("H42O55i18tMET00000000000000", 2));
    lines.push(framed("KCQ9r=hrFUnH7P00", 0));
    lines
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// The decoder crate on random payloads of every supported type: no panic, and each
    /// line lands in one counter.
    #[test]
    fn random_payloads_never_panic(
        first in prop::sample::select(vec!['1', '2', '3', '5', 'B', 'C', 'H', 'K']),
        rest in prop::collection::vec(armour_char(), 0..90),
        fill in 0u8..=5,
    ) {
        let payload: String = std::iter::once(first).chain(rest).collect();
        let log = super::parse_ais_log(&framed(&payload, fill));
        prop_assert_eq!(log.stats.lines, 1);
        prop_assert_eq!(log.stats.accounted(), 1);
        prop_assert_eq!(log.positions.len() as u64, log.stats.positions);
        prop_assert_eq!(log.statics.len() as u64, log.stats.statics);
        for p in &log.positions {
            prop_assert!(p.latitude_deg.abs() <= 90.0 && p.longitude_deg.abs() <= 180.0);
        }
    }
}

proptest! {
    /// Arbitrary bytes, as datagrams and as a log: no panic, every line counted once.
    #[test]
    fn arbitrary_bytes_are_counted(
        datagrams in prop::collection::vec(
            prop::collection::vec(prop_oneof![any::<u8>(), Just(b'\n'), Just(b'\\'), Just(b'!'), Just(b',')], 0..300),
            0..8,
        ),
    ) {
        let mut s = AisStream::default();
        let (mut positions, mut statics) = (Vec::new(), Vec::new());
        for (k, d) in datagrams.iter().enumerate() {
            s.push_datagram(d, k as i64 * S, &mut positions, &mut statics);
        }
        prop_assert_eq!(s.stats().accounted(), s.stats().lines);
        let all: Vec<u8> = datagrams.concat();
        let log = super::parse_ais_log(&String::from_utf8_lossy(&all));
        prop_assert_eq!(log.stats.accounted(), log.stats.lines);
    }

    /// Real lines cut, mutated, repeated and shuffled: still one counter per line, and
    /// the reports decoded are as many as counted.
    #[test]
    fn mutated_real_lines_are_counted(
        picks in prop::collection::vec((0usize..7, 0usize..100, any::<u8>(), 0u8..4), 1..40),
    ) {
        let real = real_lines();
        let mut text = String::new();
        for (which, at, byte, how) in picks {
            let mut line = real[which % real.len()].clone().into_bytes();
            let at = at % line.len();
            match how {
                0 => {}
                1 => line[at] = byte,
                2 => line.truncate(at),
                _ => line.insert(at, byte),
            }
            text += &String::from_utf8_lossy(&line);
            text.push('\n');
        }
        let log = super::parse_ais_log(&text);
        prop_assert_eq!(log.stats.accounted(), log.stats.lines);
        prop_assert_eq!(log.positions.len() as u64, log.stats.positions);
        prop_assert_eq!(log.statics.len() as u64, log.stats.statics);
    }
}
