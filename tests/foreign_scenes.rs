//! Issue 12: scenes unlike the shipped scenario, as a user meets them. Each is simulated in
//! the time domain by `sonorient simulate` (every sensor hears the ship at its own retarded
//! time over its own 3-D distance) and replayed with the shipped config changed only in
//! `[array]` and, where the user knows it, `source_offset_m`: a clock behind GPS, a seafloor
//! array under a surface ship (the source at a fixed height, the elevation changing with
//! range), a pass on the left side across endfire, and another ship louder than the
//! calibration ship on one frequency.

mod common;

use std::path::Path;

use serde_json::Value;

use common::{angle_error_deg, sonorient, stderr};

/// The shipped config on a 23-channel array (the subarray alone, as the simulator makes it).
fn config_text(source_offset_m: [f64; 2]) -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml"))
        .expect("the shipped config");
    text.replace("channels = 32", "channels = 23").replace(
        "source_offset_m = [0.0, 0.0]",
        &format!(
            "source_offset_m = [{:.1}, {:.1}]",
            source_offset_m[0], source_offset_m[1]
        ),
    )
}

/// A scene: what differs from the default scenario.
struct Scene {
    seed: u64,
    duration_s: f64,
    orientation_deg: f64,
    /// `elevation_deg = ...` or `source_height_m = ...` with `elevation_deg = 0`.
    elevation: &'static str,
    clock_offset_s: f64,
    route_m: &'static str,
    snr_db: [f64; 3],
    /// `[ship]` lines beyond speed and route (the lever arm).
    ship_extra: &'static str,
    /// Whole tables appended (interferers).
    extra: String,
}

impl Scene {
    fn toml(&self) -> String {
        let tonals: String = [444.0, 666.0, 702.0]
            .iter()
            .zip(self.snr_db)
            .map(|(f, snr)| format!("[[tonals]]\nfrequency_hz = {f}\nsnr_db_at_1km = {snr}\n\n"))
            .collect();
        format!(
            "seed = {}\nstart_utc = \"2026-06-01T10:00:00Z\"\nduration_s = {}\n\
             sample_rate_hz = 2048.0\norientation_deg = {}\n{}\nclock_offset_s = {}\n\
             noise_rms = 0.01\nfix_interval_s = 1.0\ngps_noise_m = 1.0\n\n\
             [ship]\nspeed_mps = 7.0\nroute_m = {}\n{}\n\n{}{}",
            self.seed,
            self.duration_s,
            self.orientation_deg,
            self.elevation,
            self.clock_offset_s,
            self.route_m,
            self.ship_extra,
            tonals,
            self.extra
        )
    }
}

/// Simulates `scene` and replays it with the shipped config (23 channels, the lever arm
/// `offset` configured): the replay's JSON and the truth.
fn run(dir: &Path, scene: &Scene, offset: [f64; 2]) -> (Value, Value) {
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, scene.toml()).unwrap();
    let config = dir.join("config.toml");
    std::fs::write(&config, config_text(offset)).unwrap();
    let out = dir.join("run");
    let (s, c, o) = (
        scenario.to_str().unwrap(),
        config.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let r = sonorient(&["simulate", "--scenario", s, "--config", c, "--out", o]);
    assert!(r.status.success(), "simulate: {}", stderr(&r));
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("truth.json")).unwrap()).unwrap();
    let start = truth["start_utc"].as_str().unwrap().to_string();
    let r = common::replay_run(&out, &start, &["--json", "--config", c]);
    assert!(r.status.success(), "replay: {}", stderr(&r));
    (serde_json::from_slice(&r.stdout).unwrap(), truth)
}

/// a - b wrapped into (-180, 180].
fn signed_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 {
        d - 360.0
    } else {
        d
    }
}

/// What a replay says against the truth.
#[derive(Debug)]
struct Score {
    error_deg: f64,
    holds: bool,
    half_width_deg: f64,
    lag_s: f64,
}

fn score(v: &Value, truth: &Value) -> Score {
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let alpha_true = truth["orientation_deg"].as_f64().unwrap();
    let ci = v["ci95_deg"].as_array().unwrap();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    let s = Score {
        error_deg: signed_deg(alpha, alpha_true),
        holds: signed_deg(alpha_true, lo) >= 0.0 && signed_deg(hi, alpha_true) >= 0.0,
        half_width_deg: 0.5 * signed_deg(hi, lo),
        lag_s: v["lag_s"].as_f64().unwrap(),
    };
    eprintln!("{s:?}\n{}", serde_json::to_string(&v["detail"]).unwrap());
    assert!(angle_error_deg(alpha, alpha_true) == s.error_deg.abs());
    s
}

/// Ranges 380 m to 1270 m from the array with two turns (the track crosses the axis line).
const SEAFLOOR_ROUTE: &str = "[[-900.0, 500.0], [300.0, 350.0], [700.0, -300.0], [1200.0, -400.0]]";

fn scene(seed: u64, elevation: &'static str, clock_offset_s: f64) -> Scene {
    Scene {
        seed,
        duration_s: 360.0,
        orientation_deg: 20.0,
        elevation,
        clock_offset_s,
        route_m: SEAFLOOR_ROUTE,
        snr_db: [0.0, 0.0, 0.0],
        ship_extra: "",
        extra: String::new(),
    }
}
