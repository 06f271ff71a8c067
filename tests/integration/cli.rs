//! End-to-end tests of the real `sonorient` binary: simulate, replay, validate, demo, and
//! the bad inputs a user will feed it.

use crate::common;

use std::path::Path;
use std::process::Output;

use serde_json::Value;

use common::{angle_error_deg, default_run, sonorient, stderr};

fn replay_json(run: &Path, start: &str, extra: &[&str]) -> Output {
    let mut args = vec!["--json"];
    args.extend_from_slice(extra);
    common::replay_run(run, start, &args)
}

/// The command failed, and its message says every one of `needles` (a file, a key...).
fn assert_refused(o: &Output, needles: &[&str]) {
    assert!(
        !o.status.success(),
        "accepted: {}",
        String::from_utf8_lossy(&o.stdout)
    );
    let e = stderr(o);
    assert!(
        needles.iter().all(|n| e.contains(n)),
        "{needles:?} not all in: {e}"
    );
}

#[test]
fn simulate_then_replay_recovers_the_truth() {
    let run = default_run();
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = replay_json(&run.path, start, &[]);
    assert!(o.status.success(), "replay failed: {}", stderr(&o));
    // stdout is exactly one JSON object
    let v: Value = serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    assert!(v.is_object());
    for key in [
        "orientation_deg",
        "u",
        "v",
        "lag_s",
        "eta",
        "delta_deg",
        "pairs",
        "bearings",
        "frames",
        "per_frequency",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let alpha_true = run.truth["orientation_deg"].as_f64().unwrap();
    let eta = v["eta"].as_f64().unwrap();
    let eta_true = run.truth["eta"].as_f64().unwrap();
    assert!(
        angle_error_deg(alpha, alpha_true) < 0.2,
        "alpha {alpha} vs truth {alpha_true}"
    );
    assert!(
        (eta - eta_true).abs() < 0.01,
        "eta {eta} vs truth {eta_true}"
    );
    let u = v["u"].as_f64().unwrap();
    let vv = v["v"].as_f64().unwrap();
    assert!(
        (u - alpha.to_radians().sin()).abs() < 1e-9 && (vv - alpha.to_radians().cos()).abs() < 1e-9
    );
    // The default (sine) method models the travel time and the covariance memory, so its
    // lag is the clock offset alone (measured 2.12 s of 2.1).
    let lag = v["lag_s"].as_f64().unwrap();
    let clock = run.truth["clock_offset_s"].as_f64().unwrap();
    assert!((lag - clock).abs() <= 0.3, "lag {lag} vs {clock}");
    assert_eq!(v["method"], "sine");
    let ci = v["ci95_deg"].as_array().unwrap();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(lo <= alpha && alpha <= hi && hi - lo < 1.0, "{lo} {hi}");
    assert!(
        lo <= alpha_true && alpha_true <= hi,
        "{lo} {hi} vs {alpha_true}"
    );
    let per = v["per_frequency"].as_array().unwrap();
    assert_eq!(per.len(), 3);
    let duration = run.truth["duration_s"].as_f64().unwrap();
    // one bearing per frequency per 2 s update
    assert_eq!(
        v["bearings"].as_u64().unwrap(),
        3 * (duration / 2.0).floor() as u64
    );
    for f in per {
        for key in [
            "frequency_hz",
            "orientation_deg",
            "lag_s",
            "eta",
            "delta_deg",
            "pairs",
        ] {
            assert!(f.get(key).is_some(), "missing {key} in {f}");
        }
        let a = f["orientation_deg"].as_f64().unwrap();
        assert!(angle_error_deg(a, alpha_true) < 0.5, "{f}");
    }
}

#[test]
fn the_paper_method_replays_the_default_scenario() {
    // method = "paper": Henclik's closed form on the (k, eta) grid. Its lag is the clock
    // offset, the travel time and the covariance memory's mean delay
    // (lambda / (1 - lambda) updates) to the nearest update: 2.1 + 0.61 + 1.33 s, 4 s.
    let run = default_run();
    let dir = common::scratch();
    let cfg = dir.path().join("paper.toml");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml"))
        .unwrap()
        .replace("method = \"sine\"", "method = \"paper\"");
    std::fs::write(&cfg, text).unwrap();
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = replay_json(&run.path, start, &["--config", cfg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["method"], "paper");
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let alpha_true = run.truth["orientation_deg"].as_f64().unwrap();
    assert!(angle_error_deg(alpha, alpha_true) < 0.2, "alpha {alpha}");
    assert_eq!(v["lag_s"].as_f64().unwrap(), 4.0);
    let ci = v["ci95_deg"].as_array().unwrap();
    assert!(ci[0].as_f64().unwrap() <= alpha && alpha <= ci[1].as_f64().unwrap());
}

#[test]
fn replay_summary_is_for_people() {
    let run = default_run();
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = common::replay_run(&run.path, start, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("orientation") && text.contains("weighted by their own variances"),
        "{text}"
    );
}

#[test]
fn a_track_that_never_overlaps_is_refused() {
    let run = default_run();
    let o = replay_json(&run.path, "2026-06-02T10:00:00Z", &[]);
    assert_refused(&o, &["never overlaps", "track.nmea"]);
}

#[test]
fn a_knot_spacing_out_of_range_names_the_flag() {
    let dir = common::scratch();
    let out = dir.path().join("run");
    for n in ["0", "4097", "x"] {
        let o = common::sonorient(&[
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--knot-samples",
            n,
        ]);
        assert_refused(&o, &["--knot-samples", n]);
    }
    assert!(!out.exists(), "nothing written for a refused flag");
}

#[test]
fn a_channel_count_mismatch_names_the_file_and_key() {
    let run = default_run();
    let dir = common::scratch();
    let cfg = dir.path().join("c.toml");
    let text = sonorient::config::DEFAULT_CONFIG_TOML.replace("channels = 32", "channels = 24");
    std::fs::write(&cfg, text).unwrap();
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = replay_json(&run.path, start, &["--config", cfg.to_str().unwrap()]);
    assert_refused(&o, &["frames.wav", "array.channels"]);
}

#[test]
fn truncated_and_foreign_files_are_refused_by_name() {
    let run = default_run();
    let dir = common::scratch();
    let start = run.truth["start_utc"].as_str().unwrap();
    // a WAV cut short in its data chunk
    let bytes = std::fs::read(run.path.join("frames.wav")).unwrap();
    std::fs::write(dir.path().join("frames.wav"), &bytes[..bytes.len() / 3]).unwrap();
    std::fs::copy(run.path.join("track.nmea"), dir.path().join("track.nmea")).unwrap();
    assert_refused(
        &replay_json(dir.path(), start, &[]),
        &["frames.wav", "truncated"],
    );
    // not a WAV at all
    std::fs::write(dir.path().join("frames.wav"), "this is not a recording\n").unwrap();
    assert_refused(&replay_json(dir.path(), start, &[]), &["frames.wav"]);
    // an empty NMEA log
    std::fs::copy(run.path.join("frames.wav"), dir.path().join("frames.wav")).unwrap();
    std::fs::write(dir.path().join("track.nmea"), "").unwrap();
    assert_refused(&replay_json(dir.path(), start, &[]), &["track.nmea"]);
    // a bad start time
    assert_refused(&replay_json(&run.path, "noon", &[]), &["--start"]);
}

#[test]
fn bad_nmea_sentences_are_counted_not_fatal() {
    let run = default_run();
    let dir = common::scratch();
    std::fs::copy(run.path.join("frames.wav"), dir.path().join("frames.wav")).unwrap();
    let text = std::fs::read_to_string(run.path.join("track.nmea")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let good = lines.len();
    // corrupt every 10th line's checksum and add garbage
    for l in lines.iter_mut().step_by(10) {
        let n = l.len();
        l.replace_range(n - 2.., if l.ends_with("00") { "11" } else { "00" });
    }
    lines.push("garbage line".into());
    std::fs::write(dir.path().join("track.nmea"), lines.join("\r\n")).unwrap();
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = replay_json(dir.path(), start, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["nmea"]["lines"].as_u64().unwrap() as usize, good + 1);
    assert_eq!(
        v["nmea"]["bad_checksum"].as_u64().unwrap() as usize,
        good.div_ceil(10)
    );
}

#[test]
fn validate_accepts_the_shipped_config_and_names_bad_keys() {
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml");
    let o = sonorient(&["validate", "--config", shipped]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dir = common::scratch();
    let cfg = dir.path().join("bad.toml");
    let text = sonorient::config::DEFAULT_CONFIG_TOML
        .replace("[orientation]", "[orientation]\nlag_max = 3");
    std::fs::write(&cfg, text).unwrap();
    let o = sonorient(&["validate", "--config", cfg.to_str().unwrap()]);
    assert_refused(&o, &["lag_max", "bad.toml"]);
    let text =
        sonorient::config::DEFAULT_CONFIG_TOML.replace("eta_step = 0.001", "eta_step = -0.001");
    std::fs::write(&cfg, text).unwrap();
    let o = sonorient(&["validate", "--config", cfg.to_str().unwrap()]);
    assert_refused(&o, &["orientation.eta_step"]);
    let o = sonorient(&["validate", "--config", "/nonexistent/sonorient.toml"]);
    assert_refused(&o, &["/nonexistent/sonorient.toml"]);
}

#[test]
fn demo_prints_the_estimate_beside_the_truth() {
    // The live pipeline (daemon, player, iceoryx2), and the offline replay of files.
    for args in [&["demo", "--speed", "40"][..], &["demo", "--offline"][..]] {
        demo_within_0_2_deg(args);
    }
}

fn demo_within_0_2_deg(args: &[&str]) {
    let o = sonorient(args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("orientation ") && l.contains("error"))
        .unwrap_or_else(|| panic!("no estimate line in {text}"));
    // "orientation   -35.02 deg  -35.20 deg   (error +0.179 deg)"
    let error: f64 = line
        .split("(error ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|e| e.parse().ok())
        .unwrap_or_else(|| panic!("no error in {line}"));
    assert!(error.abs() < 0.2, "{line}");
    // The default (sine) method's words: alpha with its interval, beside the truth too.
    assert!(
        text.contains("method      sine: ") && text.contains("residual rms"),
        "{text}"
    );
    assert!(
        text.lines()
            .any(|l| l.starts_with("95% interval ") && l.contains("(truth ")),
        "{text}"
    );
    // The live demo serves its page and says where (issue 14 item 1).
    let live = !args.contains(&"--offline");
    assert_eq!(
        stderr(&o).contains("live page: http://127.0.0.1:"),
        live,
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_nan_block_and_a_glitched_fix_are_skipped_and_counted() {
    let run = default_run();
    let dir = common::scratch();
    // One NaN in channel 3 of the float WAV, 100 s in.
    let mut wav = std::fs::read(run.path.join("frames.wav")).unwrap();
    let data = wav.windows(4).position(|w| w == b"data").unwrap() + 8;
    let at = data + (100 * 4096 * 32 + 3) * 4;
    wav[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(dir.path().join("frames.wav"), &wav).unwrap();
    // A fix stamped a day late at the top of the log.
    let track = std::fs::read_to_string(run.path.join("track.nmea")).unwrap();
    let first_rmc = track.lines().next().unwrap();
    let fields: Vec<&str> = first_rmc.split('*').next().unwrap().split(',').collect();
    let mut late = fields.clone();
    late[9] = "020626";
    let body = late.join(",");
    let sum = body[1..].bytes().fold(0u8, |a, b| a ^ b);
    std::fs::write(
        dir.path().join("track.nmea"),
        format!("{body}*{sum:02X}\r\n{track}"),
    )
    .unwrap();
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = replay_json(dir.path(), start, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["bearing_stats"]["frames_dropped"], 1, "{v}");
    // The dropped block broke its window: one restart, its partial window discarded.
    assert_eq!(v["bearing_stats"]["discontinuities"], 1, "{v}");
    assert!(v["bearing_stats"]["samples_discarded"].as_u64().unwrap() > 0);
    assert_eq!(v["pairing"]["fixes_out_of_order"], 0, "{v}");
    // The run's fixes and the late one.
    let duration = run.truth["duration_s"].as_f64().unwrap() as u64;
    assert_eq!(v["fixes"], duration + 1);
    let alpha = v["orientation_deg"].as_f64().unwrap();
    let alpha_true = run.truth["orientation_deg"].as_f64().unwrap();
    assert!(angle_error_deg(alpha, alpha_true) < 0.2, "{alpha}");
}

/// The summary `replay` prints (no --json) of the default run.
fn replay_summary(run: &common::DefaultRun, extra: &[&str]) -> String {
    let start = run.truth["start_utc"].as_str().unwrap();
    let o = common::replay_run(&run.path, start, extra);
    assert!(o.status.success(), "{}", stderr(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The combined 95% interval of a summary's orientation line, checked to hold the truth
/// and to be narrower than 1 deg (the default run's error is below 0.2 deg).
fn assert_interval_holds_the_truth(text: &str, run: &common::DefaultRun) {
    let line = text
        .lines()
        .find(|l| l.starts_with("orientation ") && l.contains("95% interval "))
        .unwrap_or_else(|| panic!("no interval in {text}"));
    let words: Vec<&str> = line
        .split("95% interval ")
        .nth(1)
        .unwrap()
        .split_whitespace()
        .collect();
    let (lo, hi): (f64, f64) = (words[0].parse().unwrap(), words[2].parse().unwrap());
    let alpha_true = run.truth["orientation_deg"].as_f64().unwrap();
    assert!(
        lo <= alpha_true && alpha_true <= hi && hi - lo < 1.0,
        "{line} vs truth {alpha_true}"
    );
}

#[test]
fn the_sine_summary_shows_the_interval_and_none_of_the_papers_words() {
    let run = default_run();
    let text = replay_summary(run, &[]);
    assert!(text.contains("method      sine: "), "{text}");
    assert_interval_holds_the_truth(&text, run);
    for words in ["residual rms", "bearings used", "downweighted"] {
        assert!(text.contains(words), "no {words} in {text}");
    }
    // Three frequencies of one ship and one array agree: each kept, with its own interval.
    let kept = text
        .lines()
        .filter(|l| l.contains(" Hz ") && l.contains("(95% ") && l.ends_with("kept"))
        .count();
    assert_eq!(kept, 3, "{text}");
    for paper in ["Delta", "k = ", "cells tied", "pairs"] {
        assert!(!text.contains(paper), "{paper} in {text}");
    }
}

#[test]
fn the_paper_summary_shows_k_delta_and_the_cells() {
    let run = default_run();
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("paper.toml");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml"))
        .unwrap()
        .replace("method = \"sine\"", "method = \"paper\"");
    std::fs::write(&cfg, text).unwrap();
    let text = replay_summary(run, &["--config", cfg.to_str().unwrap()]);
    assert!(text.contains("method      paper: "), "{text}");
    // Its interval (Student's t over the three frequencies) holds the truth too.
    assert_interval_holds_the_truth(&text, run);
    assert!(
        text.contains("mean Delta") && text.contains("cells tied"),
        "{text}"
    );
    // The lag of 4 s (clock 2.1 s, travel 0.61 s, memory 1.33 s) is k = 2 updates of 2 s.
    let k2 = text
        .lines()
        .filter(|l| l.contains(" Hz ") && l.contains("(k = 2)") && l.contains("Delta"))
        .count();
    assert_eq!(k2, 3, "{text}");
    assert!(!text.contains("residual rms"), "{text}");
}

/// Issue 11, item 13: "the recording is shorter than a few updates or the track misses
/// it" was said whatever the cause; each cause is now named.
#[test]
fn a_replay_without_an_estimate_says_why() {
    let run = default_run();
    let start = run.truth["start_utc"].as_str().unwrap();
    let dir = common::scratch();
    let text = sonorient::config::DEFAULT_CONFIG_TOML;
    for (from, to, reason) in [
        // The array in the other hemisphere: the track is thousands of km away.
        (
            "latitude_deg = 54.6",
            "latitude_deg = -54.6",
            "km to the array: check array.latitude_deg",
        ),
        // Bearings that barely move: every input is in, the fit has no solution.
        (
            "remembering_factor = 0.4",
            "remembering_factor = 0.999999",
            "no frequency's fit has a solution",
        ),
    ] {
        let changed = text.replace(from, to);
        assert_ne!(changed, text, "{from}");
        let config = dir.path().join("c.toml");
        std::fs::write(&config, changed).unwrap();
        let o = common::replay_run(&run.path, start, &["--config", config.to_str().unwrap()]);
        assert_refused(&o, &["no estimate", reason]);
        assert!(
            !stderr(&o).contains("shorter than a few updates"),
            "{}",
            stderr(&o)
        );
    }
}
