//! Ships of opportunity live (issue 15 items 1, 5 and 8): `sonorient run` in traffic mode
//! (`bearing.frequencies_hz = "auto"`, AIS on `[ais] udp_listen`) fed by `sonorient
//! simulate --live` of the shipped traffic scenario, frames and the anchored GPS ship over
//! iceoryx2 and the AIS ships' messages over UDP. The truth is the simulator's; the
//! estimate is read from the daemon's journal and from `/orientation` after a restart.

mod common;

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use common::http;
use common::live::{play, start_daemon, stop};
use common::process::{bin, ChildGuard};

const TRAFFIC: &str = "config/scenarios/traffic.toml";

/// The shipped config in traffic mode, its services and state of its own, AIS on a free
/// loopback port.
fn traffic_config(dir: &Path) -> String {
    let (path, _root) = common::default_config_file(dir, "traffic-live");
    let text = std::fs::read_to_string(&path).unwrap();
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let text = text
        .replace(
            "frequencies_hz = [444.0, 666.0, 702.0]",
            "frequencies_hz = \"auto\"",
        )
        .replace(
            "udp_listen = \"\"",
            &format!("udp_listen = \"127.0.0.1:{port}\""),
        );
    assert!(text.contains("\"auto\"") && text.contains(&port.to_string()));
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// Starts `sonorient web` on a free loopback port; it and the address it logged.
fn start_web(dir: &Path, cfg: &str) -> (ChildGuard, std::net::SocketAddr) {
    let args = ["web", "--config", cfg, "--listen", "127.0.0.1:0"];
    let web = ChildGuard::spawn_logged(dir, "web", &args);
    web.wait_for_event("web_listening");
    let log = web.log();
    let address = log
        .lines()
        .filter(|l| l.contains("event=\"web_listening\""))
        .find_map(|l| {
            l.split_whitespace()
                .find_map(|w| w.strip_prefix("address="))
        })
        .expect("the listening event names its address");
    (web, address.parse().unwrap())
}

/// The journal's records of tag `tag` (fields after the tag, CRC left off).
fn journal(dir: &Path, tag: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(dir.join("state/pairs.journal")).unwrap();
    text.lines()
        .skip(1)
        .filter_map(|l| l.strip_prefix(&format!("{tag} ")))
        .map(|l| {
            let fields: Vec<&str> = l.split(' ').collect();
            fields[..fields.len() - 1]
                .iter()
                .map(|f| f.parse().unwrap())
                .collect()
        })
        .collect()
}

/// The estimate on `/orientation` (history 1) as `watch --json` reads it.
fn published(cfg: &str) -> Value {
    let o = bin()
        .args(["watch", "--config", cfg, "--json", "--timeout", "10"])
        .args(["--until-pairs", "0"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    serde_json::from_str(out.lines().last().expect("a watch line")).unwrap()
}

/// Three AIS ships and a boat without AIS, played at 20x: every AIS ship's pass ends into
/// the journal at the clean stop, the last estimate within 0.2 deg of the truth with an
/// interval that holds (issue 15 item 6's bound), and a restarted daemon publishes that
/// estimate again from the journal's passes before any new input.
///
/// Measured (played with the exact solve, slower than 20x): 188 AIS messages, 3 passes,
/// alpha -35.180, 95% [-35.373, -34.986] against -35.2 (error +0.020; the offline replay
/// of the same scene: +0.046; the yacht's vague lag lets small differences in its fit,
/// here the order AIS and frames meet, move the joint by a few hundredths of a degree).
#[test]
fn ais_over_udp_and_frames_over_iceoryx2_give_the_orientation() {
    let dir = common::scratch();
    let cfg = traffic_config(dir.path());
    let daemon = start_daemon(dir.path(), &cfg);
    daemon.wait_for_event("ais_input_listening");
    let (web, address) = start_web(dir.path(), &cfg);
    let played = play(
        &cfg,
        // The evaluation's knots (as tests/integration/traffic.rs): the exact solve could not keep
        // up with 20x.
        &[
            "--scenario",
            TRAFFIC,
            "--speed",
            "20",
            "--knot-samples",
            "16",
        ],
    );
    let said = String::from_utf8_lossy(&played.stdout);
    assert!(said.contains("AIS messages to 127.0.0.1"), "{said}");
    // The last frames processed before the stop (a 0.25 s frame at 20x is 12 ms).
    std::thread::sleep(Duration::from_secs(2));
    // The live page's estimate carries the ships going on (the passes end at the stop).
    let (status, body) = http::get(address, "/api/estimate");
    assert_eq!(status, 200, "{body}");
    let page: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(page["detail"]["method"], "traffic", "{page}");
    let ships: Vec<u64> = page["traffic"]["ships"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["mmsi"].as_u64().unwrap())
        .collect();
    assert!(ships.contains(&261000202), "{ships:?}");
    assert!(
        page["traffic"]["lines_without_ship"].as_u64().unwrap() >= 1,
        "{page}"
    );
    let mut web = web;
    web.terminate(Duration::from_secs(10));
    let log = stop(daemon);
    assert!(log.contains("traffic_pass_ended"), "{log}");

    let truth = -35.2;
    let passes = journal(dir.path(), "TP");
    let mmsis: Vec<u64> = passes.iter().map(|p| p[0] as u64).collect();
    for ship in [261000101, 261000202] {
        assert!(mmsis.contains(&ship), "passes {mmsis:?}");
    }
    assert!(
        !mmsis.iter().any(|&m| m == 0 || m > 999_999_999),
        "{mmsis:?}"
    );
    let history = journal(dir.path(), "TH");
    assert!(history.len() >= 5, "{} estimates journaled", history.len());
    let last = history.last().unwrap();
    let (alpha, lo, hi) = (last[1], last[2], last[3]);
    eprintln!("live: the last journaled estimate {alpha:.3}, 95% [{lo:.3}, {hi:.3}]");
    assert!((alpha - truth).abs() < 0.2, "alpha {alpha}");
    assert!(lo <= truth && truth <= hi, "[{lo}, {hi}]");
    assert!(hi - lo < 1.0, "[{lo}, {hi}]");

    // A restart: the passes are the estimate, published before any input comes.
    let again = start_daemon(dir.path(), &cfg);
    let v = published(&cfg);
    let restored = v["orientation_deg"].as_f64().unwrap();
    assert!((restored - alpha).abs() < 1e-9, "{v}");
    // With the ships behind it (`/traffic`): the passes, no fit going on yet.
    let passes_held = v["traffic"]["passes"].as_u64().unwrap() as usize;
    assert_eq!(passes_held, passes.len(), "{v}");
    assert_eq!(v["traffic"]["ships"].as_array().unwrap().len(), 0, "{v}");
    let log = stop(again);
    assert!(log.contains("continues"), "{log}");
}

/// A port already taken: the daemon says which key and address, and exits non-zero
/// before it listens.
#[test]
fn a_taken_ais_port_is_a_clear_error() {
    let dir = common::scratch();
    let cfg = traffic_config(dir.path());
    let text = std::fs::read_to_string(&cfg).unwrap();
    let taken = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let start = text.find("udp_listen = \"").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let text = format!(
        "{}udp_listen = \"127.0.0.1:{port}\"{}",
        &text[..start],
        &text[end..]
    );
    std::fs::write(&cfg, text).unwrap();
    let mut daemon = ChildGuard::spawn_logged(dir.path(), "daemon", &["run", "--config", &cfg]);
    let status = daemon
        .wait_timeout(Duration::from_secs(30))
        .expect("the daemon exits");
    assert!(!status.success());
    let log = daemon.log();
    assert!(
        log.contains(&format!("ais.udp_listen = \"127.0.0.1:{port}\"")),
        "{log}"
    );
}

/// The `ais=` and `datagrams=` of the daemon's "AIS input at the stop" event.
fn ais_at_stop(log: &str) -> (u64, String) {
    let line = log
        .lines()
        .find(|l| l.contains("AIS input at the stop"))
        .unwrap_or_else(|| panic!("no AIS summary at the stop: {log}"));
    let datagrams = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix("datagrams="))
        .unwrap()
        .parse()
        .unwrap();
    let ais = line.split("ais=").nth(1).unwrap().to_string();
    (datagrams, ais)
}

/// The count before `what` in the AIS summary ("3 garbage").
fn count(summary: &str, what: &str) -> u64 {
    let at = summary
        .find(what)
        .unwrap_or_else(|| panic!("{what}: {summary}"));
    summary[..at]
        .split_whitespace()
        .last()
        .unwrap()
        .trim_start_matches('(')
        .parse()
        .unwrap()
}

/// Hostile AIS on the UDP port: binary noise in datagrams of every size (up to 65000
/// bytes), sentences with wrong checksums, first fragments whose second never comes,
/// a sentence of another kind, and one good report. Every datagram is received, the good
/// report is the one position, the rest are counted by reason, and the daemon stops
/// cleanly.
#[test]
fn hostile_ais_datagrams_are_counted_not_fatal() {
    use sonorient::formats::ais::write;
    let dir = common::scratch();
    let cfg = traffic_config(dir.path());
    let text = std::fs::read_to_string(&cfg).unwrap();
    let port: u16 = text
        .split("udp_listen = \"127.0.0.1:")
        .nth(1)
        .and_then(|t| t.split('"').next())
        .unwrap()
        .parse()
        .unwrap();
    let daemon = start_daemon(dir.path(), &cfg);
    daemon.wait_for_event("ais_input_listening");
    let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let to = ("127.0.0.1", port);
    let mut sent = 0u64;
    let mut send = |bytes: &[u8]| {
        socket.send_to(bytes, to).unwrap();
        sent += 1;
        // The kernel's buffer holds a few hundred kB: let the daemon's rounds keep up.
        if sent % 20 == 0 {
            std::thread::sleep(Duration::from_millis(60));
        }
    };
    // Noise without a newline or '!' (each datagram one garbage line, or one overlong).
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut overlong = 0;
    for k in 0..60usize {
        let len = if k == 59 { 65_000 } else { 1 + (k * 37) % 2000 };
        overlong += u64::from(len > sonorient::formats::ais::MAX_LINE_BYTES);
        let noise: Vec<u8> = (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                b"#%&()0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ"[(x % 41) as usize]
            })
            .collect();
        send(&noise);
    }
    for _ in 0..10 {
        send(b"!AIVDM,1,1,,A,13u?etPv2;0n:dDPwUM1U1Cb069D,0*00\r\n");
    }
    for _ in 0..5 {
        send(b"!AIVDM,2,1,3,B,55P5TL01VIaAL@7WKO@mBplU@<PDhh000000001S;AJ::4A80?4i@E53,0*3E\r\n");
    }
    let zda = "GPZDA,120000.00,01,06,2026,00,00";
    let checksum = zda.bytes().fold(0u8, |c, b| c ^ b);
    send(format!("${zda}*{checksum:02X}\r\n").as_bytes());
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap();
    let good = write::class_a_position(
        1,
        &write::PositionFields {
            mmsi: 261_000_999,
            latitude_deg: 54.61,
            longitude_deg: 18.8,
            sog_knots: Some(10.0),
            cog_deg: Some(90.0),
            heading_deg: Some(90.0),
            second: (now.as_secs() % 60) as u8,
        },
    );
    let line = write::tagged_lines(now.as_secs_f64(), &good, 'A', 0).remove(0);
    send(line.as_bytes());
    std::thread::sleep(Duration::from_millis(500));
    let log = stop(daemon);
    let (datagrams, summary) = ais_at_stop(&log);
    assert_eq!(datagrams, sent, "{summary}");
    assert_eq!(count(&summary, "positions"), 1, "{summary}");
    assert_eq!(count(&summary, "bad checksum"), 10, "{summary}");
    assert_eq!(count(&summary, "lines:"), 77, "{summary}");
    assert_eq!(count(&summary, "overlong"), overlong, "{summary}");
    assert_eq!(count(&summary, "garbage"), 60 - overlong, "{summary}");
    assert_eq!(count(&summary, "unsupported"), 1, "{summary}");
    assert!(count(&summary, "fragments") >= 5, "{summary}");
}
