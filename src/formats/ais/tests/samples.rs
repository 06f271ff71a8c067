//! Published sentences with their published decodes. Sources:
//! - gpsd's "AIVDM/AIVDO protocol decoding" (https://gpsd.gitlab.io/gpsd/AIVDM.html), the
//!   worked type 1 example;
//! - gpsd's test/sample.aivdm (from Kurt Schwehr, Mike Greene, Nirgal; "checked with the
//!   noaadata tools" / "the Maritec decoder"): types 1, 2, 3, 5, 18, 19, 24 A and B;
//! - type 27: the two samples of the same file carry no decode there; their values here
//!   are pyais 3.3.1's (an independent decoder), run on these sentences.
//!
//! Coordinates: the published figure must lie within the field's resolution (1e-4
//! minute, 1/10 minute for type 27) of ours, and ours must be an exact multiple of it.

use super::{parse, tagged, NOON_S, S};
use crate::formats::ais::{AisClass, AisPosition, AisStatic, TimeFrom};

/// Published values of a position report.
struct Published {
    mmsi: u32,
    message_type: u8,
    lat: f64,
    lon: f64,
    sog: Option<f64>,
    cog: Option<f64>,
    heading: Option<f64>,
    second: Option<i64>,
}

fn one_position(sentence: &str, receive_s: i64) -> AisPosition {
    let log = parse(&tagged(receive_s, &[sentence]));
    assert_eq!(log.positions.len(), 1, "{sentence}: {}", log.stats);
    log.positions[0].clone()
}

fn check(sentence: &str, want: Published) {
    // Received at the report's second of the noon minute (at noon for type 27).
    let receive_s = NOON_S + want.second.unwrap_or(0);
    let p = one_position(sentence, receive_s);
    let units = if want.message_type == 27 {
        600.0
    } else {
        600_000.0
    };
    for (ours, published) in [(p.latitude_deg, want.lat), (p.longitude_deg, want.lon)] {
        let raw = ours * units;
        assert!((raw - raw.round()).abs() < 1e-6, "{sentence}: {ours}");
        assert!(
            (ours - published).abs() * units <= 1.0,
            "{sentence}: {ours} vs {published}"
        );
    }
    assert_eq!(p.mmsi, want.mmsi, "{sentence}");
    assert_eq!(p.message_type, want.message_type);
    assert_eq!(
        (p.sog_knots, p.cog_deg, p.heading_deg),
        (want.sog, want.cog, want.heading),
        "{sentence}"
    );
    assert_eq!(p.receive_ns, receive_s * S);
    match want.second {
        Some(_) => assert_eq!(
            (p.timestamp_ns, p.time_from),
            (receive_s * S, TimeFrom::ReportSecond)
        ),
        None => assert_eq!(
            (p.timestamp_ns, p.time_from),
            (p.receive_ns, TimeFrom::ReceiveTime)
        ),
    }
}

#[test]
fn gpsd_documentation_type_1() {
    // Published: MMSI 477553000, lat 47.582833, lon -122.345832, SOG 0, COG 51, heading
    // 181, second 15. The raw longitude is -73407500 (-122.3458333); the page's figure
    // is within the field's resolution of it (an f32 printed and cut, it seems).
    let s = "!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5C";
    check(
        s,
        Published {
            mmsi: 477553000,
            message_type: 1,
            lat: 47.582833,
            lon: -122.345832,
            sog: Some(0.0),
            cog: Some(51.0),
            heading: Some(181.0),
            second: Some(15),
        },
    );
    let p = one_position(s, NOON_S);
    assert_eq!(
        ((p.longitude_deg * 6e5).round(), p.class),
        (-73_407_500.0, AisClass::A)
    );
}

#[test]
fn gpsd_sample_class_a_types_1_2_3() {
    check(
        "!AIVDM,1,1,,A,15RTgt0PAso;90TKcjM8h6g208CQ,0*4A",
        Published {
            mmsi: 371798000,
            message_type: 1,
            lat: 48.38163333333,
            lon: -123.395383333,
            sog: Some(12.3),
            cog: Some(224.0),
            heading: Some(215.0),
            second: Some(33),
        },
    );
    check(
        "!AIVDM,1,1,,A,16SteH0P00Jt63hHaa6SagvJ087r,0*42",
        Published {
            mmsi: 440348000,
            message_type: 1,
            lat: 43.08015,
            lon: -70.7582,
            sog: Some(0.0),
            cog: Some(93.4),
            heading: None,
            second: Some(13),
        },
    );
    check(
        "!AIVDM,1,1,,B,25Cjtd0Oj;Jp7ilG7=UkKBoB0<06,0*60",
        Published {
            mmsi: 356302000,
            message_type: 2,
            lat: 40.39235833333,
            lon: -71.62614333333,
            sog: Some(13.9),
            cog: Some(87.7),
            heading: Some(91.0),
            second: Some(41),
        },
    );
    check(
        "!AIVDM,1,1,,A,38Id705000rRVJhE7cl9n;160000,0*40",
        Published {
            mmsi: 563808000,
            message_type: 3,
            lat: 36.91,
            lon: -76.32753333333,
            sog: Some(0.0),
            cog: Some(252.0),
            heading: Some(352.0),
            second: Some(35),
        },
    );
}

#[test]
fn gpsd_sample_class_b_types_18_19() {
    check(
        "!AIVDM,1,1,,A,B52K>;h00Fc>jpUlNV@ikwpUoP06,0*4C",
        Published {
            mmsi: 338087471,
            message_type: 18,
            lat: 40.68454,
            lon: -74.07213166667,
            sog: Some(0.1),
            cog: Some(79.6),
            heading: None,
            second: Some(49),
        },
    );
    // Published as raw fields: "Speed Over Ground: 51", "Course Over Ground: 349".
    check(
        "!AIVDM,1,1,,B,B5O6hr00<veEKmUaMFdEow`UWP06,0*4F",
        Published {
            mmsi: 368161000,
            message_type: 18,
            lat: 39.480925,
            lon: -72.2338483333,
            sog: Some(5.1),
            cog: Some(34.9),
            heading: None,
            second: Some(17),
        },
    );
    check(
        "!AIVDM,1,1,,B,C5N3SRgPEnJGEBT>NhWAwwo862PaLELTBJ:V00000000S0D:R220,0*0B",
        Published {
            mmsi: 367059850,
            message_type: 19,
            lat: 29.543695,
            lon: -88.8103916667,
            sog: Some(8.7),
            cog: Some(335.9),
            heading: None,
            second: Some(46),
        },
    );
    let p = one_position("!AIVDM,1,1,,A,B52K>;h00Fc>jpUlNV@ikwpUoP06,0*4C", NOON_S);
    assert_eq!(p.class, AisClass::B);
}

#[test]
fn type_27_long_range_as_pyais_decodes_it() {
    // 96 bits, and a 168-bit one (a full slot) of which the first 96 are the message.
    check(
        "!AIVDM,1,1,,A,KCQ9r=hrFUnH7P00,0*41",
        Published {
            mmsi: 236091959,
            message_type: 27,
            lat: 87.065,
            lon: -154.201667,
            sog: Some(0.0),
            cog: Some(0.0),
            heading: None,
            second: None,
        },
    );
    check(
        "!AIVDM,1,1,,B,KC5E2b@U19PFdLbMuc5=ROv62<7m,0*16",
        Published {
            mmsi: 206914217,
            message_type: 27,
            lat: 4.84,
            lon: 137.023333,
            sog: Some(57.0),
            cog: Some(167.0),
            heading: None,
            second: None,
        },
    );
    let p = one_position("!AIVDM,1,1,,A,KCQ9r=hrFUnH7P00,0*41", NOON_S);
    assert_eq!(p.class, AisClass::LongRange);
}

#[test]
fn gpsd_sample_type_5_in_two_fragments() {
    let log = parse(&tagged(
        NOON_S,
        &[
            "!AIVDM,2,1,1,A,55?MbV02;H;s<HtKR20EHE:0@T4@Dn2222222216L961O5Gf0NSQEp6ClRp8,0*1C",
            "!AIVDM,2,2,1,A,88888888880,2*25",
        ],
    ));
    assert_eq!(
        (log.stats.fragments, log.stats.statics),
        (1, 1),
        "{}",
        log.stats
    );
    assert_eq!(
        log.statics,
        [AisStatic {
            mmsi: 351759000,
            receive_ns: NOON_S * S,
            name: Some("EVER DIADEM".into()),
            ship_type: Some(70),
            dimensions_m: Some([225.0, 70.0, 1.0, 31.0]),
        }]
    );
}

#[test]
fn gpsd_sample_type_24_parts_a_and_b() {
    // Published: part A name PROGUY; part B ship type 60, A 0, B 15, C 0, D 5.
    let log = parse(&tagged(
        NOON_S,
        &[
            "!AIVDM,1,1,,A,H42O55i18tMET00000000000000,2*6D",
            "!AIVDM,1,1,,A,H42O55lti4hhhilD3nink000?050,0*40",
        ],
    ));
    let at = NOON_S * S;
    assert_eq!(
        log.statics,
        [
            AisStatic {
                mmsi: 271041815,
                receive_ns: at,
                name: Some("PROGUY".into()),
                ship_type: None,
                dimensions_m: None
            },
            AisStatic {
                mmsi: 271041815,
                receive_ns: at,
                name: None,
                ship_type: Some(60),
                dimensions_m: Some([0.0, 15.0, 0.0, 5.0])
            },
        ]
    );
}

#[test]
fn gpsd_sample_other_types_are_unsupported_not_garbage() {
    let log = parse(&tagged(
        NOON_S,
        &[
            "!AIVDM,1,1,,A,403OviQuMGCqWrRO9>E6fE700@GO,0*4D", // 4, base station
            "!AIVDM,1,1,,B,6B?n;be:cbapalgc;i6?Ow4,2*4A",      // 6, binary addressed
            "!AIVDM,1,1,,A,D028rqP<QNfp000000000000000,2*0C",  // 20
            "!AIVDM,2,1,5,B,E1mg=5J1T4W0h97aRh6ba84<h2d;W:Te=eLvH50```q,0*46", // 21, 2 parts
            "!AIVDM,2,2,5,B,:D44QDlp0C1DU00,2*36",
        ],
    ));
    let st = log.stats;
    assert_eq!(
        (st.lines, st.unsupported, st.fragments, st.garbage),
        (5, 4, 1, 0),
        "{st}"
    );
}
