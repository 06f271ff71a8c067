//! The AIS encoder (formats::ais::write) against pyais, an independent decoder: a log of
//! several ships (types 1, 3, 18, 27 positions, type 5 in two fragments, type 24 A and
//! B, TAG-timed) is written, pyais reads it back, and every field it decodes is compared
//! with what was encoded; sonorient's own reader must agree with both. pyais also checks
//! every sentence's and TAG block's checksum.
//!
//! The Python is the virtual environment .ci/run sets up (SONORIENT_TEST_PYTHON, default
//! `.venv/bin/python` in the crate) with tests/python/requirements.txt installed;
//! without it the test fails, never skips.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use sonorient::formats::ais::write::{self, PositionFields, StaticFields};
use sonorient::formats::ais::{read_ais_file, AisStatic};

/// 2026-06-01T12:00:00Z.
const NOON_S: f64 = 1_780_315_200.0;

const DECODE: &str = r#"
import enum, json, sys
import pyais
from pyais.messages import NMEASentenceFactory
from pyais.stream import FileReaderStream
path = sys.argv[1]
plain = lambda v: v.value if isinstance(v, enum.Enum) else v
lines = []
with open(path, "rb") as f:
    for raw in f:
        s = NMEASentenceFactory.produce(raw)
        s.tag_block.init()
        lines.append([s.is_valid, s.tag_block.is_valid])
messages = []
for m in FileReaderStream(path):
    m.tag_block.init()
    d = {k: plain(v) for k, v in m.decode().asdict().items()}
    d["c"] = m.tag_block.receiver_timestamp
    messages.append(d)
json.dump({"version": pyais.__version__, "lines": lines, "messages": messages}, sys.stdout, default=str)
"#;

/// The Python with pyais at the version tests/python/requirements.txt pins.
fn python_with_pyais() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = std::env::var_os("SONORIENT_TEST_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join(".venv/bin/python"));
    let requirements = std::fs::read_to_string(root.join("tests/python/requirements.txt")).unwrap();
    let pinned = requirements
        .lines()
        .find_map(|l| l.trim().strip_prefix("pyais=="))
        .expect("tests/python/requirements.txt pins pyais");
    let setup = "run the venv setup of .ci/run (python3 -m venv .venv && .venv/bin/python -m pip \
                 install -r tests/python/requirements.txt) or point SONORIENT_TEST_PYTHON at a \
                 python with that pyais";
    assert!(
        python.exists(),
        "{} does not exist: {setup}",
        python.display()
    );
    let o = Command::new(&python)
        .args(["-c", "import pyais; print(pyais.__version__)"])
        .output()
        .unwrap_or_else(|e| panic!("{} does not run ({e}): {setup}", python.display()));
    let version = String::from_utf8_lossy(&o.stdout).trim().to_string();
    assert!(
        o.status.success() && version == pinned,
        "{} has no pyais {pinned} (found {version:?}; {}): {setup}",
        python.display(),
        String::from_utf8_lossy(&o.stderr).trim()
    );
    python
}

/// What one message said, as encoded.
enum Sent {
    Position { message_type: u8, p: PositionFields },
    Static5(StaticFields),
    Static24A { mmsi: u32, name: String },
    Static24B(StaticFields),
}

struct Ship {
    message_type: u8,
    mmsi: u32,
    start: (f64, f64),
    statics: StaticFields,
}

fn ships() -> Vec<Ship> {
    let s = |mmsi, name: &str, call_sign: &str, ship_type, dimensions_m| StaticFields {
        mmsi,
        name: name.into(),
        call_sign: call_sign.into(),
        ship_type,
        dimensions_m,
    };
    vec![
        Ship {
            message_type: 1,
            mmsi: 261_000_001,
            start: (54.551234, 18.701234),
            statics: s(261_000_001, "NORDIC STAR", "SPQR1", 70, [150, 40, 12, 20]),
        },
        Ship {
            message_type: 3,
            mmsi: 230_000_003,
            start: (-33.912345, -70.254321),
            statics: s(
                230_000_003,
                "ms Baltic Carrier II",
                "OJ2X",
                80,
                [511, 511, 63, 63],
            ),
        },
        Ship {
            message_type: 18,
            mmsi: 244_000_018,
            start: (54.6, 18.8),
            statics: s(244_000_018, "SAILOR", "PD1234", 37, [8, 4, 2, 2]),
        },
        Ship {
            message_type: 27,
            mmsi: 257_000_027,
            start: (70.123456, -150.5),
            statics: s(257_000_027, "", "", 0, [0; 4]),
        },
    ]
}

/// Sixty seconds of reports: positions every 10 s (class B and long range every 30 s),
/// each received 0.25 s into the second after the one it is stamped with; type 5 of both
/// class A ships interleaved on two channels; type 24 A and B of the class B ship. The
/// lines in time order, and what each message said with its receive time.
fn traffic() -> (String, Vec<(f64, Sent)>) {
    // (receive time, lines, messages) of each burst.
    let mut bursts: Vec<(f64, Vec<String>, Vec<Sent>)> = Vec::new();
    let ships = ships();
    for t in (0..60).step_by(10) {
        for (k, ship) in ships.iter().enumerate() {
            if ship.message_type >= 18 && t % 30 != 0 {
                continue;
            }
            let x = f64::from(t) + k as f64;
            let p = PositionFields {
                mmsi: ship.mmsi,
                latitude_deg: ship.start.0 + 1.234e-4 * x,
                longitude_deg: ship.start.1 - 2.345e-4 * x,
                sog_knots: Some(10.0 + 0.37 * x),
                cog_deg: Some((33.3 * x).rem_euclid(360.0)),
                heading_deg: if k == 1 && t == 20 {
                    None
                } else {
                    Some((31.0 * x).rem_euclid(360.0))
                },
                second: (t + k as u32) as u8,
            };
            let a = match ship.message_type {
                18 => write::class_b_position(&p),
                27 => write::long_range_position(&p),
                n => write::class_a_position(n, &p),
            };
            let at = NOON_S + x + 1.25;
            let what = Sent::Position {
                message_type: ship.message_type,
                p,
            };
            bursts.push((at, write::tagged_lines(at, &a, 'A', 0), vec![what]));
        }
    }
    // Two type 5s interleaved: fragment 1 of each, then fragment 2 of each.
    let (f0, f1) = (&ships[0].statics, &ships[1].statics);
    let s0 = write::sentences(&write::static_and_voyage(f0), 'A', 1);
    let s1 = write::sentences(&write::static_and_voyage(f1), 'B', 2);
    let tag = write::tag_block(NOON_S + 5.5);
    let five = [&s0[0], &s1[0], &s0[1], &s1[1]].map(|l| format!("{tag}{l}"));
    bursts.push((
        NOON_S + 5.5,
        five.to_vec(),
        vec![Sent::Static5(f0.clone()), Sent::Static5(f1.clone())],
    ));
    let b = &ships[2].statics;
    let a24 = write::static_report_a(b.mmsi, &b.name);
    let part_a = Sent::Static24A {
        mmsi: b.mmsi,
        name: b.name.clone(),
    };
    bursts.push((
        NOON_S + 15.0,
        write::tagged_lines(NOON_S + 15.0, &a24, 'B', 0),
        vec![part_a],
    ));
    let b24 = write::static_report_b(b);
    bursts.push((
        NOON_S + 15.5,
        write::tagged_lines(NOON_S + 15.5, &b24, 'B', 0),
        vec![Sent::Static24B(b.clone())],
    ));
    bursts.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut text = String::new();
    let mut sent = Vec::new();
    for (at, lines, what) in bursts {
        for l in lines {
            text += &l;
            text += "\r\n";
        }
        sent.extend(what.into_iter().map(|w| (at, w)));
    }
    (text, sent)
}

fn num(d: &Value, key: &str) -> f64 {
    d[key].as_f64().unwrap_or_else(|| panic!("{key} in {d}"))
}

/// The encoded text as the 6-bit set carries it: upper case, 20 / 7 characters.
fn sixbit(s: &str, n: usize) -> String {
    s.to_uppercase()
        .chars()
        .take(n)
        .collect::<String>()
        .trim_end()
        .to_string()
}

fn check_position(d: &Value, message_type: u8, p: &PositionFields) {
    let per_degree = if message_type == 27 { 600.0 } else { 600_000.0 };
    let grid = |v: f64| (v * per_degree).round() / per_degree;
    // pyais rounds coordinates to 6 decimals (5e-7 deg); a neighbouring 1e-4 minute is
    // 1.7e-6 deg away, so this picks out the encoded one.
    assert!(
        (num(d, "lat") - grid(p.latitude_deg)).abs() <= 5e-7 + 1e-12,
        "{d}"
    );
    assert!(
        (num(d, "lon") - grid(p.longitude_deg)).abs() <= 5e-7 + 1e-12,
        "{d}"
    );
    let (speed, course) = match message_type {
        27 => (p.sog_knots.unwrap().round(), p.cog_deg.unwrap().round()),
        _ => (
            (p.sog_knots.unwrap() * 10.0).round() / 10.0,
            (p.cog_deg.unwrap() * 10.0).round() / 10.0,
        ),
    };
    assert!((num(d, "speed") - speed).abs() < 1e-9, "{d}");
    assert!((num(d, "course") - course).abs() < 1e-9, "{d}");
    if message_type != 27 {
        assert_eq!(
            num(d, "heading"),
            p.heading_deg.map_or(511.0, f64::round),
            "{d}"
        );
        assert_eq!(num(d, "second"), f64::from(p.second), "{d}");
    }
}

fn check_static(d: &Value, s: &StaticFields, name: bool, rest: bool) {
    if name {
        assert_eq!(d["shipname"], sixbit(&s.name, 20).as_str(), "{d}");
    }
    if rest {
        assert_eq!(d["callsign"], sixbit(&s.call_sign, 7).as_str(), "{d}");
        assert_eq!(num(d, "ship_type"), f64::from(s.ship_type), "{d}");
        let dims: Vec<f64> = ["to_bow", "to_stern", "to_port", "to_starboard"]
            .iter()
            .map(|k| num(d, k))
            .collect();
        assert_eq!(dims, s.dimensions_m.map(f64::from), "{d}");
    }
}

#[test]
fn pyais_decodes_what_the_encoder_writes() {
    let python = python_with_pyais();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ais.nmea");
    let (text, sent) = traffic();
    std::fs::write(&path, &text).unwrap();

    let o = Command::new(&python)
        .arg("-c")
        .arg(DECODE)
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "pyais failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out: Value = serde_json::from_slice(&o.stdout).unwrap();
    let lines = out["lines"].as_array().unwrap();
    assert_eq!(lines.len(), text.lines().count());
    assert!(
        lines.iter().all(|l| l == &serde_json::json!([true, true])),
        "checksums: {lines:?}"
    );
    let messages = out["messages"].as_array().unwrap();
    // pyais yields a message when its last fragment is in: the two type 5s at their
    // second fragments, in the order of those.
    assert_eq!(messages.len(), sent.len());
    for ((at, what), d) in sent.iter().zip(messages) {
        assert_eq!(
            d["c"],
            write::tag_block(*at)[3..].split('*').next().unwrap(),
            "{d}"
        );
        match what {
            Sent::Position { message_type, p } => {
                assert_eq!(
                    (num(d, "msg_type"), num(d, "mmsi")),
                    (f64::from(*message_type), f64::from(p.mmsi))
                );
                check_position(d, *message_type, p);
            }
            Sent::Static5(s) => {
                assert_eq!(
                    (num(d, "msg_type"), num(d, "mmsi")),
                    (5.0, f64::from(s.mmsi))
                );
                check_static(d, s, true, true);
            }
            Sent::Static24A { mmsi, name } => {
                assert_eq!(
                    (num(d, "msg_type"), num(d, "partno"), num(d, "mmsi")),
                    (24.0, 0.0, f64::from(*mmsi))
                );
                assert_eq!(d["shipname"], sixbit(name, 20).as_str());
            }
            Sent::Static24B(s) => {
                assert_eq!(
                    (num(d, "msg_type"), num(d, "partno"), num(d, "mmsi")),
                    (24.0, 1.0, f64::from(s.mmsi))
                );
                check_static(d, s, false, true);
            }
        }
    }

    // sonorient's reader: the same reports, the same values as pyais's (to its 6
    // decimals), each received at its TAG time.
    let log = read_ais_file(&path).unwrap();
    let st = log.stats;
    assert_eq!(
        (st.lines, st.positions, st.statics, st.fragments),
        (22, 16, 4, 2),
        "{st}"
    );
    assert_eq!(st.accounted(), st.lines);
    let pyais_positions = messages
        .iter()
        .filter(|d| ![5.0, 24.0].contains(&num(d, "msg_type")));
    for (p, d) in log.positions.iter().zip(pyais_positions) {
        assert_eq!(f64::from(p.mmsi), num(d, "mmsi"));
        assert!((p.latitude_deg - num(d, "lat")).abs() <= 5e-7 + 1e-12);
        assert!((p.longitude_deg - num(d, "lon")).abs() <= 5e-7 + 1e-12);
        assert_eq!(p.sog_knots, Some(num(d, "speed")));
        assert_eq!(p.cog_deg, Some(num(d, "course")));
    }
    let statics: Vec<(u32, Option<String>, Option<u8>)> = log
        .statics
        .iter()
        .map(|s: &AisStatic| (s.mmsi, s.name.clone(), s.ship_type))
        .collect();
    assert_eq!(
        statics,
        [
            (261_000_001, Some("NORDIC STAR".into()), Some(70)),
            (230_000_003, Some("MS BALTIC CARRIER II".into()), Some(80)),
            (244_000_018, Some("SAILOR".into()), None),
            (244_000_018, None, Some(37)),
        ]
    );
    assert_eq!(
        log.statics[1].dimensions_m,
        Some([511.0, 511.0, 63.0, 63.0])
    );
}
