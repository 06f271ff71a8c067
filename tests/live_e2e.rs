//! The live pipeline end to end: `sonorient run` fed by `sonorient simulate --live`, read
//! back by `sonorient watch --json`, against the default scenario's truth.

use std::path::Path;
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
    let daemon = Guard(
        bin()
            .args(["run", "--config", cfg])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // The player waits for nobody: give the daemon a moment to open its services.
    std::thread::sleep(Duration::from_millis(500));
    let play = bin()
        .args(["simulate", "--live", "--speed", "0", "--config", cfg])
        .output()
        .unwrap();
    assert!(
        play.status.success(),
        "{}",
        String::from_utf8_lossy(&play.stderr)
    );
    let truth = sonorient::simulate::Scenario::default();
    // The daemon may still be working through its buffer: wait for the final pair count.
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
    let v = last.expect("an estimate");
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let err = (alpha - truth.orientation_deg + 540.0).rem_euclid(360.0) - 180.0;
    assert!(
        err.abs() < 0.2,
        "alpha {alpha} vs {}",
        truth.orientation_deg
    );
    assert!((v["eta"].as_f64().unwrap() - truth.elevation_deg.to_radians().cos()).abs() < 0.01);
    assert!(v["pairs"].as_u64().unwrap() >= 250, "{v}");
    signal(&daemon.0, "-TERM");
    let mut daemon = daemon;
    let status = daemon.0.wait().unwrap();
    assert!(status.success(), "daemon exit {status:?}");
}
