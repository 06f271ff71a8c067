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
/// Measured: 188 AIS messages, 3 passes, alpha -35.265, 95% [-35.444, -35.087] against
/// -35.2 (error -0.065; the offline replay of the same scene: -0.073).
#[test]
fn ais_over_udp_and_frames_over_iceoryx2_give_the_orientation() {
    let dir = common::scratch();
    let cfg = traffic_config(dir.path());
    let daemon = start_daemon(dir.path(), &cfg);
    daemon.wait_for_event("ais_input_listening");
    let (web, address) = start_web(dir.path(), &cfg);
    let played = play(&cfg, &["--scenario", TRAFFIC, "--speed", "20"]);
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
