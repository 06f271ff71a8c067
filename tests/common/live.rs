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

/// The daemon's current estimate (a `watch --json` line) once its pair count has not
/// grown for `SETTLE`; at most two minutes.
pub fn settled_estimate(cfg: &str) -> Value {
    // Two equal reads 0.7 s apart were once taken for settled while a loaded CI machine's
    // daemon was still a tenth into a run fed at full speed (alpha -35.94, the estimate
    // at 10% of the default run): it had published nothing new for that long.
    const SETTLE: Duration = Duration::from_secs(5);
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut last: Option<Value> = None;
    let mut changed = Instant::now();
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
        if last.as_ref().is_none_or(|l| l["pairs"] != v["pairs"]) {
            changed = Instant::now();
        } else if changed.elapsed() >= SETTLE {
            return v;
        }
        last = Some(v);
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
