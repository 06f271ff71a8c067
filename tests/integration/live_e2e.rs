//! The live pipeline end to end: `sonorient run` fed by `sonorient simulate --live`, read
//! back by `sonorient watch --json`, against the default scenario's truth.

use crate::common;

use std::time::Duration;

use serde_json::Value;

use common::live::{play, settled_estimate, start_daemon, stop};
use common::{angle_error_deg, bin, ChildGuard};

fn assert_truth(v: &Value) {
    let truth = sonorient::simulate::Scenario::default();
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let err = angle_error_deg(alpha, truth.orientation_deg);
    assert!(err < 0.2, "alpha {alpha} vs {}", truth.orientation_deg);
    let eta = v["eta"].as_f64().unwrap();
    assert!(
        (eta - truth.elevation_deg.to_radians().cos()).abs() < 0.01,
        "eta {eta}"
    );
    assert!(v["pairs"].as_u64().unwrap() >= 250, "{v}");
}

#[test]
fn simulator_to_daemon_to_estimate_within_0_2_deg() {
    let dir = common::scratch();
    let (config, _root) = common::default_config_file(dir.path(), "e2e");
    let cfg = config.to_str().unwrap();
    let daemon = start_daemon(dir.path(), cfg);
    play(cfg, &["--speed", "0"]);
    assert_truth(&settled_estimate(cfg));
    stop(daemon);
}

#[test]
fn the_python_client_feeds_the_daemon_to_the_estimate() {
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "e2e-py");
    let cfg = config.to_str().unwrap();
    let run = &common::default_run().path;
    let python = common::checked_python();
    let daemon = start_daemon(dir.path(), cfg);
    let client = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/deploy/python/publish_recording.py"
    );
    let o = std::process::Command::new(&python)
        .arg(client)
        .args(["--wav", run.join("frames.wav").to_str().unwrap()])
        .args(["--gps", run.join("track.nmea").to_str().unwrap()])
        .args([
            "--start",
            "2026-06-01T10:00:00Z",
            "--service-root",
            &root,
            "--speed",
            "0",
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "client: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_truth(&settled_estimate(cfg));
    stop(daemon);
}

#[test]
fn a_player_killed_and_restarted_mid_run_still_converges() {
    let dir = common::scratch();
    let (config, _root) = common::default_config_file(dir.path(), "e2e-kill");
    let cfg = config.to_str().unwrap();
    let daemon = start_daemon(dir.path(), cfg);
    // 20x real time: 3 s of wall time is about a third of the run.
    let mut first = ChildGuard::spawn(
        bin()
            .args(["simulate", "--live", "--speed", "20", "--config", cfg])
            .stderr(std::process::Stdio::null()),
    );
    std::thread::sleep(Duration::from_secs(3));
    first.kill();
    // Started again: a new node and publishers, sequence from 0, the run from its start.
    let o = bin()
        .args(["simulate", "--live", "--speed", "0", "--config", cfg])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_truth(&settled_estimate(cfg));
    stop(daemon);
}
