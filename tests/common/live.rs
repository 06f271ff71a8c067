//! The daemon as the live tests run it: started and waited for, and its estimate read
//! back with `sonorient watch --json` once it stops changing.

use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;

use super::process::{bin, ChildGuard};

/// Starts `sonorient run --config cfg` (log under `dir`) and returns once it listens.
pub fn start_daemon(dir: &Path, cfg: &str) -> ChildGuard {
    let daemon = ChildGuard::spawn_logged(dir, "daemon", &["run", "--config", cfg]);
    daemon.wait_for_event("listening");
    daemon
}

/// The daemon's current estimate (a `watch --json` line) once its pair count stops
/// growing; at most a minute.
pub fn settled_estimate(cfg: &str) -> Value {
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

/// Stops `child` with SIGTERM, asserts a clean exit, and returns its log.
pub fn stop(mut child: ChildGuard) -> String {
    let status = child.terminate(Duration::from_secs(15));
    assert!(status.success(), "exit {status:?}: {}", child.log());
    child.log()
}

/// `sonorient simulate --live --config cfg EXTRA` run to its end, asserted to succeed.
pub fn play(cfg: &str, extra: &[&str]) -> std::process::Output {
    let play = bin()
        .args(["simulate", "--live", "--config", cfg])
        .args(extra)
        .output()
        .unwrap();
    assert!(
        play.status.success(),
        "{}",
        String::from_utf8_lossy(&play.stderr)
    );
    play
}
