//! The encoder read back by the reader: positions to the field's resolution (1e-4
//! minute, 1/10 minute for type 27), speeds and courses to 0.1, names and dimensions
//! exactly. (The encoder itself is checked against pyais in tests/integration/ais_pyais.rs.)

use super::{parse, NOON_S, S};
use crate::formats::ais::write::{self, armour, BitWriter, PositionFields, StaticFields};
use crate::formats::ais::{AisClass, AisStatic, TimeFrom};

fn fields(mmsi: u32, lat: f64, lon: f64, second: u8) -> PositionFields {
    PositionFields {
        mmsi,
        latitude_deg: lat,
        longitude_deg: lon,
        sog_knots: Some(12.3),
        cog_deg: Some(359.9),
        heading_deg: Some(0.0),
        second,
    }
}

fn lines(unix_s: i64, a: &write::Armoured, sequence_id: u8) -> String {
    write::tagged_lines(unix_s as f64, a, 'B', sequence_id)
        .into_iter()
        .map(|l| l + "\r\n")
        .collect()
}

/// Coordinates from all four quadrants, the poles, the antimeridian and a value that
/// is not on the 1e-4 minute grid.
const PLACES: [(f64, f64); 7] = [
    (54.612345, 18.8),
    (-33.9, -70.25),
    (90.0, 180.0),
    (-90.0, -180.0),
    (0.0, 0.0),
    (47.582833, -122.345833),
    (12.345678901, -98.765432109),
];

#[test]
fn positions_of_types_1_2_3_18_to_the_field_resolution() {
    for message_type in [1, 2, 3, 18] {
        for (k, &(lat, lon)) in PLACES.iter().enumerate() {
            let mmsi = 200_000_000 + k as u32;
            let p = fields(mmsi, lat, lon, 30);
            let a = match message_type {
                18 => write::class_b_position(&p),
                t => write::class_a_position(t, &p),
            };
            assert_eq!((a.payload.len(), a.fill_bits), (28, 0), "168 bits");
            let log = parse(&lines(NOON_S + 31, &a, 0));
            assert_eq!(log.positions.len(), 1, "{}", log.stats);
            let got = &log.positions[0];
            // Exactly the nearest 1/10000 minute.
            assert_eq!(got.latitude_deg, (lat * 6e5).round() / 6e5, "{lat}");
            assert_eq!(got.longitude_deg, (lon * 6e5).round() / 6e5, "{lon}");
            assert!((got.latitude_deg - lat).abs() * 6e5 <= 0.5 + 1e-6);
            assert_eq!((got.mmsi, got.message_type), (mmsi, message_type));
            assert_eq!(
                (got.sog_knots, got.cog_deg, got.heading_deg),
                (Some(12.3), Some(359.9), Some(0.0))
            );
            let class = if message_type == 18 {
                AisClass::B
            } else {
                AisClass::A
            };
            assert_eq!((got.class, got.time_from), (class, TimeFrom::ReportSecond));
            assert_eq!(got.timestamp_ns, (NOON_S + 30) * S);
        }
    }
}

#[test]
fn type_27_to_a_tenth_of_a_minute_at_the_receive_time() {
    for &(lat, lon) in &PLACES {
        let p = PositionFields {
            sog_knots: Some(14.4),
            cog_deg: Some(-10.4),
            ..fields(1, lat, lon, 0)
        };
        let a = write::long_range_position(&p);
        assert_eq!((a.payload.len(), a.fill_bits), (16, 0), "96 bits");
        let log = parse(&lines(NOON_S, &a, 0));
        let got = &log.positions[0];
        assert_eq!(got.latitude_deg, (lat * 600.0).round() / 600.0);
        assert_eq!(got.longitude_deg, (lon * 600.0).round() / 600.0);
        // Whole knots and degrees; -10.4 degrees is 350.
        assert_eq!(
            (got.sog_knots, got.cog_deg, got.heading_deg),
            (Some(14.0), Some(350.0), None)
        );
        assert_eq!(
            (got.timestamp_ns, got.time_from),
            (NOON_S * S, TimeFrom::ReceiveTime)
        );
    }
}

#[test]
fn not_available_fields_and_seconds() {
    let none = PositionFields {
        sog_knots: None,
        cog_deg: None,
        heading_deg: None,
        ..fields(7, 1.0, 2.0, 0)
    };
    let mut text = String::new();
    for second in 60..=63 {
        text += &lines(
            NOON_S,
            &write::class_a_position(1, &PositionFields { second, ..none }),
            0,
        );
    }
    text += &lines(
        NOON_S,
        &write::class_b_position(&PositionFields {
            latitude_deg: f64::NAN,
            ..none
        }),
        0,
    );
    text += &lines(
        NOON_S,
        &write::class_a_position(
            3,
            &PositionFields {
                longitude_deg: f64::NAN,
                ..none
            },
        ),
        0,
    );
    let log = parse(&text);
    let st = log.stats;
    assert_eq!(
        (
            st.positions,
            st.timestamp_unavailable,
            st.unavailable_position
        ),
        (4, 4, 2),
        "{st}"
    );
    for p in &log.positions {
        assert_eq!((p.sog_knots, p.cog_deg, p.heading_deg), (None, None, None));
        assert_eq!(
            (p.timestamp_ns, p.time_from),
            (NOON_S * S, TimeFrom::ReceiveTime)
        );
    }
}

fn ship(mmsi: u32) -> StaticFields {
    StaticFields {
        mmsi,
        name: "Nordic Star 7".into(),
        call_sign: "SPQR1".into(),
        ship_type: 70,
        dimensions_m: [150, 40, 12, 20],
    }
}

#[test]
fn type_5_in_two_fragments_and_type_24_a_and_b() {
    let s = ship(261_000_123);
    let five = write::static_and_voyage(&s);
    // 424 bits: 71 characters, 2 fill bits; 60 + 11 in two sentences.
    assert_eq!((five.payload.len(), five.fill_bits), (71, 2));
    let sentences = write::sentences(&five, 'A', 3);
    assert!(sentences[0].starts_with("!AIVDM,2,1,3,A,") && sentences[0].contains(",0*"));
    assert_eq!(sentences[0].len(), 80);
    assert!(sentences[1].starts_with("!AIVDM,2,2,3,A,") && sentences[1].contains(",2*"));
    let text = lines(NOON_S, &five, 3)
        + &lines(NOON_S + 1, &write::static_report_a(s.mmsi, "a name longer than twenty"), 0)
        + &lines(NOON_S + 2, &write::static_report_b(&s), 0)
        + &lines(NOON_S + 3, &write::static_report_b(&StaticFields { dimensions_m: [0; 4], ship_type: 0, ..ship(5) }), 0)
        // An auxiliary craft: the dimension bits are its mother ship's MMSI.
        + &lines(NOON_S + 4, &write::static_report_b(&ship(982_610_001)), 0);
    let log = parse(&text);
    assert_eq!(
        (log.stats.statics, log.stats.fragments, log.stats.lines),
        (5, 1, 6),
        "{}",
        log.stats
    );
    let at = |k: i64| (NOON_S + k) * S;
    let dims = Some([150.0, 40.0, 12.0, 20.0]);
    assert_eq!(
        log.statics,
        [
            AisStatic {
                mmsi: s.mmsi,
                receive_ns: at(0),
                name: Some("NORDIC STAR 7".into()),
                ship_type: Some(70),
                dimensions_m: dims
            },
            AisStatic {
                mmsi: s.mmsi,
                receive_ns: at(1),
                name: Some("A NAME LONGER THAN T".into()),
                ship_type: None,
                dimensions_m: None
            },
            AisStatic {
                mmsi: s.mmsi,
                receive_ns: at(2),
                name: None,
                ship_type: Some(70),
                dimensions_m: dims
            },
            AisStatic {
                mmsi: 5,
                receive_ns: at(3),
                name: None,
                ship_type: None,
                dimensions_m: None
            },
            AisStatic {
                mmsi: 982_610_001,
                receive_ns: at(4),
                name: None,
                ship_type: Some(70),
                dimensions_m: None
            },
        ]
    );
}

#[test]
fn armour_and_tag_blocks_by_hand() {
    let mut w = BitWriter::default();
    w.int(1, 6).int(39, 6).int(40, 6).int(63, 6).int(0b11, 2);
    // 1 -> '1', 39 -> 'W', 40 -> '`', 63 -> 'w'; 2 bits left: "11" + 4 fill -> 48 -> 'h'.
    assert_eq!(
        armour(&w),
        write::Armoured {
            payload: "1W`wh".into(),
            fill_bits: 4
        }
    );
    // 'A' is 1, ' ' is 32, '@' (padding) 0; lower case is sent upper case.
    let mut t = BitWriter::default();
    t.text("a ", 3);
    assert_eq!(armour(&t).payload, "1P0");
    // The checksum of "c:1700000000" worked out by hand in tag.rs: 5F.
    assert_eq!(write::tag_block(1_700_000_000.0), "\\c:1700000000*5F\\");
    assert!(write::tag_block(1_700_000_000.5).starts_with("\\c:1700000000.5*"));
    assert!(write::tag_block(1_700_000_000.000_4).starts_with("\\c:1700000000*"));
}
