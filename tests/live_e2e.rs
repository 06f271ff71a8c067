//! The live pipeline end to end: `sonorient run` fed by `sonorient simulate --live`, read
//! back by `sonorient watch --json`, against the default scenario's truth.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sonorient"))
}

/// Kills the child when the test ends, however it ends.
struct Guard(Child);
impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn write_config(dir: &Path, root: &str) -> std::path::PathBuf {
    let text = sonorient::config::DEFAULT_CONFIG_TOML
        .replace(
            "service_root = \"sonorient\"",
            &format!("service_root = \"{root}\""),
        )
        .replace(
            "state_dir = \"/var/lib/sonorient\"",
            &format!("state_dir = \"{}\"", dir.join("state").display()),
        );
    let path = dir.join("sonorient.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Starts `sonorient run` and returns once it listens (its "listening" log event).
fn start_daemon(cfg: &str) -> Guard {
    let mut child = bin()
        .args(["--log", "info", "run", "--config", cfg])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // Keep draining stderr so the daemon never blocks on a full pipe.
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("listening") {
                let _ = tx.send(());
            }
        }
    });
    let guard = Guard(child);
    rx.recv_timeout(Duration::from_secs(30))
        .expect("the daemon logs `listening` within 30 s");
    guard
}

/// The daemon's current estimate once its pair count stops growing.
fn settled_estimate(cfg: &str) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut last: Option<Value> = None;
    while Instant::now() < deadline {
        let o = bin()
            .args([
                "watch",
                "--config",
                cfg,
                "--json",
                "--until-pairs",
                "1",
                "--timeout",
                "10",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let line = String::from_utf8_lossy(&o.stdout)
            .lines()
            .last()
            .unwrap()
            .to_string();
        let v: Value = serde_json::from_str(&line).unwrap();
        let settled = last.as_ref().is_some_and(|l| l["pairs"] == v["pairs"]);
        last = Some(v);
        if settled {
            break;
        }
        std::thread::sleep(Duration::from_millis(700));
    }
    last.expect("an estimate")
}

fn assert_truth(v: &Value) {
    let truth = sonorient::simulate::Scenario::default();
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let err = (alpha - truth.orientation_deg + 540.0).rem_euclid(360.0) - 180.0;
    assert!(
        err.abs() < 0.2,
        "alpha {alpha} vs {}",
        truth.orientation_deg
    );
    let eta = v["eta"].as_f64().unwrap();
    assert!(
        (eta - truth.elevation_deg.to_radians().cos()).abs() < 0.01,
        "eta {eta}"
    );
    assert!(v["pairs"].as_u64().unwrap() >= 250, "{v}");
}

fn stop(mut daemon: Guard) {
    signal(&daemon.0, "-TERM");
    let status = daemon.0.wait().unwrap();
    assert!(status.success(), "daemon exit {status:?}");
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

#[test]
fn simulator_to_daemon_to_estimate_within_0_2_deg() {
    let dir = tempfile::tempdir().unwrap();
    let root = format!("sonorient-e2e-{}", std::process::id());
    let config = write_config(dir.path(), &root);
    let cfg = config.to_str().unwrap();
    let daemon = start_daemon(cfg);
    let play = bin()
        .args(["simulate", "--live", "--speed", "0", "--config", cfg])
        .output()
        .unwrap();
    assert!(
        play.status.success(),
        "{}",
        String::from_utf8_lossy(&play.stderr)
    );
    assert_truth(&settled_estimate(cfg));
    stop(daemon);
}

#[test]
fn the_python_client_feeds_the_daemon_to_the_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let root = format!("sonorient-e2e-py-{}", std::process::id());
    let config = write_config(dir.path(), &root);
    let cfg = config.to_str().unwrap();
    let run = dir.path().join("run");
    let o = bin()
        .args(["simulate", "--out", run.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let python: PathBuf = std::env::var_os("SONORIENT_TEST_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    assert!(
        python.exists(),
        "{}: run .ci/run's venv setup",
        python.display()
    );
    let daemon = start_daemon(cfg);
    let client = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/deploy/python/publish_recording.py"
    );
    let o = Command::new(&python)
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
    let dir = tempfile::tempdir().unwrap();
    let root = format!("sonorient-e2e-kill-{}", std::process::id());
    let config = write_config(dir.path(), &root);
    let cfg = config.to_str().unwrap();
    let daemon = start_daemon(cfg);
    // 20x real time: 3 s of wall time is about a third of the run.
    let first = bin()
        .args(["simulate", "--live", "--speed", "20", "--config", cfg])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut first = Guard(first);
    std::thread::sleep(Duration::from_secs(3));
    signal(&first.0, "-KILL");
    let _ = first.0.wait();
    // Started again: a new node and publishers, sequence from 0, the run from its start.
    let o = bin()
        .args(["simulate", "--live", "--speed", "0", "--config", cfg])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_truth(&settled_estimate(cfg));
    stop(daemon);
}
