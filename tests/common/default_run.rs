//! The shipped default scenario simulated once for the whole test binary: `simulate
//! --out` takes some 18 s in the test profile, and some twenty tests of eight files want
//! the same run. Read-only: a test writes what it derives from it in its own scratch
//! directory.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::Value;

use super::process::{sonorient, stderr};

/// The run: `frames.wav`, `track.nmea` and `truth.json` in `path`.
pub struct DefaultRun {
    pub path: PathBuf,
    pub truth: Value,
    /// The run's start, RFC 3339 (`truth.json`'s `start_utc`).
    pub start_utc: String,
}

impl DefaultRun {
    pub fn wav(&self) -> PathBuf {
        self.path.join("frames.wav")
    }

    pub fn nmea(&self) -> PathBuf {
        self.path.join("track.nmea")
    }
}

/// The default run, simulated on first use (under `CARGO_TARGET_TMPDIR/default-run/PID`;
/// the runs of test processes no longer alive are removed then: a static is never
/// dropped, so nothing else would).
pub fn default_run() -> &'static DefaultRun {
    static RUN: OnceLock<DefaultRun> = OnceLock::new();
    RUN.get_or_init(|| {
        let parent = Path::new(env!("CARGO_TARGET_TMPDIR")).join("default-run");
        remove_dead_runs(&parent);
        let path = parent.join(std::process::id().to_string());
        let _ = std::fs::remove_dir_all(&path);
        let o = sonorient(&["simulate", "--out", path.to_str().expect("a UTF-8 path")]);
        assert!(o.status.success(), "simulate failed: {}", stderr(&o));
        let text = std::fs::read_to_string(path.join("truth.json")).expect("truth.json");
        let truth: Value = serde_json::from_str(&text).expect("truth.json is JSON");
        let start_utc = truth["start_utc"]
            .as_str()
            .expect("truth.json has start_utc")
            .to_string();
        DefaultRun {
            path,
            truth,
            start_utc,
        }
    })
}

/// Removes the runs under `parent` of processes that have exited.
fn remove_dead_runs(parent: &Path) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let alive = name
            .to_str()
            .and_then(|n| n.parse::<u32>().ok())
            .is_some_and(|pid| Path::new("/proc").join(pid.to_string()).exists());
        if !alive {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}
