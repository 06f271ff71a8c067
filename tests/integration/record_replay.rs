//! The recorder beside the live daemon: `sonorient run` and `sonorient record` on the
//! same services (a unique root), fed by `sonorient simulate --live --speed 30`; the test
//! subscribes to the daemon's bearings, orientation and status itself. The recording
//! must have lost nothing, and `sonorient replay --recording` must give the daemon's
//! bearings bit for bit, and its final estimate: bit for bit under the paper method, to
//! the fit's own resolution under the default (sine) method.

use crate::common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde_json::Value;

use sonorient::config::{Config, Method};
use sonorient::simulate::Scenario;
use sonorient::wire::{SonorientBearing, SonorientOrientation, SonorientStatus};

use common::{bin, ChildGuard};

/// The run, seconds of acquisition time (2 s of wall time at 30x).
const DURATION_S: f64 = 60.0;
const CHUNK_S: f64 = 10.0;

/// The daemon's outputs as a client sees them.
struct Outputs {
    bearings: Subscriber<ipc::Service, SonorientBearing, ()>,
    orientation: Subscriber<ipc::Service, SonorientOrientation, ()>,
    status: Subscriber<ipc::Service, SonorientStatus, ()>,
    all_bearings: Vec<SonorientBearing>,
    last_orientation: Option<SonorientOrientation>,
    last_status: Option<SonorientStatus>,
    _node: Node<ipc::Service>,
}

impl Outputs {
    /// Opens the daemon's services (it made them before it logged `listening`).
    fn open(root: &str) -> Outputs {
        // iceoryx2's log level is the process's: every test of the binary from here on.
        set_log_level_from_env_or(LogLevel::Error);
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let name = |leaf: &str| ServiceName::new(&format!("{root}/{leaf}")).unwrap();
        let bearings = node
            .service_builder(&name("bearings"))
            .publish_subscribe::<SonorientBearing>()
            .open()
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let orientation = node
            .service_builder(&name("orientation"))
            .publish_subscribe::<SonorientOrientation>()
            .open()
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let status = node
            .service_builder(&name("status"))
            .publish_subscribe::<SonorientStatus>()
            .open()
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        Outputs {
            bearings,
            orientation,
            status,
            all_bearings: Vec::new(),
            last_orientation: None,
            last_status: None,
            _node: node,
        }
    }

    fn poll(&mut self) {
        while let Some(b) = self.bearings.receive().unwrap() {
            self.all_bearings.push(*b);
        }
        while let Some(o) = self.orientation.receive().unwrap() {
            self.last_orientation = Some(*o);
        }
        while let Some(s) = self.status.receive().unwrap() {
            self.last_status = Some(*s);
        }
    }

    /// Polls until the latest status satisfies `done`.
    fn until(&mut self, what: &str, daemon: &ChildGuard, done: impl Fn(&SonorientStatus) -> bool) {
        let start = Instant::now();
        loop {
            self.poll();
            if self.last_status.as_ref().is_some_and(&done) {
                return;
            }
            assert!(
                start.elapsed() < Duration::from_secs(40),
                "timed out waiting for {what}; last status {:?}; daemon log:\n{}",
                self.last_status,
                daemon.log()
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

fn setup(dir: &Path, method: Method) -> (Config, PathBuf, PathBuf) {
    let mut config = Config::default();
    // A small array (6 channels, subarray sensor 0 on channel 1), as the player tests.
    common::small_array(&mut config);
    config.record.chunk_s = CHUNK_S;
    config.orientation.method = method;
    // A short run: over the sine method's default -30 to +30 s window its lag is not
    // determined (issue 12: measured lags of +7.0, -20.6 and -18.6 s, 42 bearings in the
    // fit); the scene's clock is 2.1 s, so a window known to hold it.
    config.orientation.lag_window_s = [0.0, 12.0];
    common::isolate(&mut config, dir, "record");
    let config_path = common::write_config(dir, &config);
    let scenario = Scenario {
        duration_s: DURATION_S,
        ..Scenario::default()
    };
    let scenario_path = dir.join("scenario.toml");
    std::fs::write(&scenario_path, toml::to_string(&scenario).unwrap()).unwrap();
    (config, config_path, scenario_path)
}

/// "played N frames (...) on S and M fixes on S".
fn played(stdout: &str) -> (u64, u64) {
    let words: Vec<&str> = stdout.split_whitespace().collect();
    let and = words.iter().position(|w| *w == "and").unwrap();
    (words[1].parse().unwrap(), words[and + 1].parse().unwrap())
}

fn bits(v: &Value) -> u64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{v} is no number"))
        .to_bits()
}

/// What the daemon published live, and what the replay and bench of the recording said.
struct Recorded {
    live: SonorientOrientation,
    report: Value,
    bench: Value,
}

/// Runs the daemon, the recorder and the player under `method`, checks the recording and
/// that its replay gives every bearing the daemon published, bit for bit (bearings do not
/// depend on the method), and returns both estimates.
fn record_and_replay(method: Method) -> Recorded {
    let started = Instant::now();
    let dir = common::scratch();
    let (config, config_path, scenario_path) = setup(dir.path(), method);
    let cfg = config_path.to_str().unwrap();
    let rec = dir.path().join("rec");
    let rec_arg = rec.to_str().unwrap();

    let mut daemon = ChildGuard::spawn_logged(dir.path(), "daemon", &["run", "--config", cfg]);
    daemon.wait_for_event("listening");
    let mut recorder = ChildGuard::spawn_logged(
        dir.path(),
        "recorder",
        &["record", "--out", rec_arg, "--config", cfg],
    );
    recorder.wait_for_event("listening");
    let mut outputs = Outputs::open(&config.live.service_root);

    let play = common::live::play(
        cfg,
        &[
            "--speed",
            "30",
            "--scenario",
            scenario_path.to_str().unwrap(),
        ],
    );
    let (frames, fixes) = played(&String::from_utf8_lossy(&play.stdout));
    assert_eq!(frames, (DURATION_S * 4096.0 / 1024.0) as u64);

    outputs.until("every frame and fix", &daemon, |s| {
        let rejected = s.fixes_rejected_quality
            + s.fixes_rejected_range
            + s.fixes_rejected_backwards
            + s.fixes_rejected_speed
            + s.fixes_rejected_malformed;
        s.frames == frames && s.fixes + rejected == fixes
    });
    // Stopped, the daemon publishes what it has queued, then a last status (state 1).
    let exit = daemon.terminate(Duration::from_secs(15));
    assert!(exit.success(), "{exit:?}: {}", daemon.log());
    outputs.until("the final status", &daemon, |s| s.state == 1);
    outputs.poll();
    let exit = recorder.terminate(Duration::from_secs(15));
    assert!(exit.success(), "{exit:?}: {}", recorder.log());
    assert!(
        !recorder.log().contains("frames_lost"),
        "{}",
        recorder.log()
    );

    // The manifest: every frame and fix, nothing lost or skipped, 10 s chunks.
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(rec.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["format"], "sonorient-recording");
    assert_eq!(manifest["version"], 1);
    assert_eq!(manifest["complete"], true);
    let counts = &manifest["counts"];
    assert_eq!(
        counts["frames_received"].as_u64(),
        Some(frames),
        "{manifest}"
    );
    assert_eq!(
        counts["frames_written"].as_u64(),
        Some(frames),
        "{manifest}"
    );
    assert_eq!(counts["frames_lost"].as_u64(), Some(0), "{manifest}");
    assert_eq!(counts["frames_skipped"].as_u64(), Some(0), "{manifest}");
    assert_eq!(counts["fixes_received"].as_u64(), Some(fixes), "{manifest}");
    assert_eq!(manifest["gaps"].as_array().unwrap().len(), 0, "{manifest}");
    let chunks = manifest["chunks"].as_array().unwrap();
    assert_eq!(chunks.len(), (DURATION_S / CHUNK_S) as usize, "{manifest}");
    assert_eq!(chunks[0]["first_sample_utc"], "2026-06-01T10:00:00Z");

    // The replay through the daemon's engine.
    let bearings_path = dir.path().join("bearings.jsonl");
    let o = bin()
        .args(["replay", "--recording", rec_arg, "--json", "--config", cfg])
        .args(["--bearings", bearings_path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value = serde_json::from_str(&String::from_utf8_lossy(&o.stdout)).unwrap();
    assert_eq!(report["frames"].as_u64(), Some(frames));
    assert_eq!(report["fixes"].as_u64(), Some(fixes));

    // Every bearing the daemon published, in order, bit for bit.
    let replayed: Vec<Value> = std::fs::read_to_string(&bearings_path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let live = &outputs.all_bearings;
    assert!(live.len() >= 80, "{} bearings", live.len());
    assert_eq!(replayed.len(), live.len());
    for (r, b) in replayed.iter().zip(live) {
        assert_eq!(r["timestamp_ns"].as_i64(), Some(b.timestamp_ns));
        assert_eq!(
            r["frequency_index"].as_u64(),
            Some(u64::from(b.frequency_index))
        );
        assert_eq!(bits(&r["frequency_hz"]), b.frequency_hz.to_bits());
        assert_eq!(bits(&r["xi"]), b.xi.to_bits(), "{r} vs {b:?}");
        assert_eq!(r["snapshots"].as_u64(), Some(u64::from(b.snapshots)));
    }
    assert_eq!(report["bearings"].as_u64(), Some(live.len() as u64));

    let o = outputs
        .last_orientation
        .expect("the daemon published an estimate");
    assert!(o.pairs >= 60, "{o:?}");

    // `sonorient bench --recording`: the same replay, timed; the same estimate.
    let b = bin()
        .args(["bench", "--recording", rec_arg, "--json", "--config", cfg])
        .output()
        .unwrap();
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let bench: Value = serde_json::from_slice(&b.stdout).unwrap();
    assert_eq!(bench["frames"].as_u64(), Some(frames));
    assert_eq!(bench["bearings"].as_u64(), Some(live.len() as u64));
    assert!(bench["realtime_factor"].as_f64().unwrap() > 1.0, "{bench}");
    assert!((bench["data_s"].as_f64().unwrap() - DURATION_S).abs() < 1e-9);
    eprintln!(
        "record/replay: {frames} frames, {fixes} fixes, {} bearings, {} pairs, {:.1} s",
        live.len(),
        o.pairs,
        started.elapsed().as_secs_f64()
    );
    Recorded {
        live: o,
        report,
        bench,
    }
}

#[test]
fn a_recording_replays_to_the_daemons_bearings_and_estimate_bit_for_bit() {
    // Paper-specific: the paper estimate is a function of the pairs alone, so it replays
    // bit for bit. The sine fit refits once per update starting from its last solution,
    // so its estimate also depends on where the fixes fell among the frames, which the
    // recorder and the daemon each see for themselves (the default-method test below).
    let Recorded {
        live: o,
        report,
        bench,
        ..
    } = record_and_replay(Method::Paper);
    // The daemon's final estimate, bit for bit.
    assert_eq!(
        bits(&report["orientation_deg"]),
        o.orientation_deg.to_bits()
    );
    assert_eq!(bits(&report["eta"]), o.eta.to_bits());
    assert_eq!(bits(&report["lag_s"]), o.lag_s.to_bits());
    assert_eq!(bits(&report["delta_deg"]), o.delta_deg.to_bits());
    assert_eq!(report["pairs"].as_u64(), Some(o.pairs));
    let per = report["per_frequency"].as_array().unwrap();
    assert_eq!(per.len(), o.frequencies().len());
    for (r, f) in per.iter().zip(o.frequencies()) {
        assert_eq!(bits(&r["orientation_deg"]), f.orientation_deg.to_bits());
        assert_eq!(bits(&r["eta"]), f.eta.to_bits());
        assert_eq!(bits(&r["lag_s"]), f.lag_s.to_bits());
        assert_eq!(r["pairs"].as_u64(), Some(f.pairs));
    }

    assert_eq!(
        bits(&bench["estimate"]["orientation_deg"]),
        o.orientation_deg.to_bits()
    );
}

#[test]
fn a_recording_replays_to_the_daemons_estimate_under_the_default_method() {
    let Recorded {
        live: o,
        report,
        bench,
        ..
    } = record_and_replay(Method::Sine);
    assert_eq!(report["method"], "sine");
    let replayed = report["orientation_deg"].as_f64().unwrap();
    let benched = bench["estimate"]["orientation_deg"].as_f64().unwrap();
    // Measured: equal to the last bit in this run, 1e-4 deg apart in others (where the
    // fixes fell among the frames); the bound is 3x that.
    assert!(
        (replayed - o.orientation_deg).abs() < 3e-4,
        "replay {replayed} vs live {}",
        o.orientation_deg
    );
    assert!(
        (benched - replayed).abs() < 3e-4,
        "bench {benched} vs replay {replayed}"
    );
    assert!((report["eta"].as_f64().unwrap() - o.eta).abs() < 1e-4);
    assert!((report["lag_s"].as_f64().unwrap() - o.lag_s).abs() < 1e-2);
    assert_eq!(report["pairs"].as_u64(), Some(o.pairs));
}

#[test]
fn record_refuses_a_directory_that_holds_a_recording() {
    let dir = common::scratch();
    let rec = dir.path().join("rec");
    std::fs::create_dir_all(&rec).unwrap();
    std::fs::write(rec.join("manifest.json"), "{}").unwrap();
    let o = bin()
        .args(["record", "--out", rec.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("already holds a recording"), "{err}");
    assert_eq!(
        std::fs::read_to_string(rec.join("manifest.json")).unwrap(),
        "{}"
    );
}
