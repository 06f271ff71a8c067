//! `sonorient replay ... --report DIR` end to end with the real binary: the default scenario
//! simulated, replayed from the WAV and from a recording directory made of the same data;
//! the four SVGs and report.json are written, report.json's estimate is the one
//! `replay --json` prints, and the predicted bearings fit the measured ones.

use crate::common;

use std::path::Path;
use std::process::Output;

use serde_json::Value;

use sonorient::base::time::sample_time_ns;
use sonorient::config::Config;
use sonorient::formats::wav::WavFrames;
use sonorient::record::RecordingWriter;
use sonorient::wire::{SonorientFrameHeader, SonorientGpsFix};

use common::sonorient;

fn ok(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("stdout is one JSON object")
}

const SVGS: [&str; 4] = ["track.svg", "bearings.svg", "surface.svg", "residuals.svg"];

/// The report in `dir`: every file there and well-formed enough, the estimate equal to
/// `json`'s, the residuals small.
fn check_report(dir: &Path, json: &Value) -> Value {
    for name in SVGS {
        let text = std::fs::read_to_string(dir.join(name))
            .unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()));
        assert!(text.starts_with("<?xml") && text.contains("<svg ") && text.contains("viewBox"));
        assert!(text.trim_end().ends_with("</svg>"), "{name}");
        assert_eq!(
            text.matches("<g").count(),
            text.matches("</g>").count(),
            "{name}: unbalanced groups"
        );
        assert!(text.len() < 400_000, "{name}: {} bytes", text.len());
    }
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["format"], "sonorient-report");
    let e = &report["estimate"];
    for key in [
        "orientation_deg",
        "u",
        "v",
        "lag_s",
        "eta",
        "delta_deg",
        "pairs",
        "combination",
        "per_frequency",
        "ci95_deg",
    ] {
        assert!(e.get(key).is_some(), "report.json has no estimate.{key}");
        assert_eq!(e[key], json[key], "estimate.{key}");
    }
    for (name, file) in report["files"].as_object().unwrap() {
        assert!(dir.join(file.as_str().unwrap()).exists(), "{name}");
    }
    let frequencies = report["frequencies"].as_array().unwrap();
    assert_eq!(frequencies.len(), 3);
    for f in frequencies {
        let rms = f["residual_rms_xi"].as_f64().unwrap();
        assert!(rms < 0.01, "{} Hz: residual rms {rms}", f["frequency_hz"]);
        assert!(f["residuals"]["xi"].as_array().unwrap().len() >= 90);
        assert_eq!(f["model"]["from"], "frequency");
    }
    assert_eq!(report["surfaces"].as_array().unwrap().len(), 3);
    report
}

/// A recording directory holding the simulated run, as `sonorient record` would have
/// written it: frames of 1024 samples, each fix before the first frame ending after it.
fn record(run: &Path, start_ns: i64, out: &Path) {
    let config = Config::default();
    let mut wav = WavFrames::open(&run.join("frames.wav")).unwrap();
    let fs = wav.sample_rate_hz();
    let log = sonorient::formats::nmea::read_nmea_file(&run.join("track.nmea")).unwrap();
    let fixes: Vec<SonorientGpsFix> = log.fixes.iter().map(SonorientGpsFix::from).collect();
    let mut writer = RecordingWriter::create(out, &config).unwrap();
    let (mut block, mut done, mut next_fix, mut sequence) = (Vec::new(), 0u64, 0, 0u64);
    loop {
        let n = wav.read_frame(1024, &mut block).unwrap();
        if n == 0 {
            break;
        }
        let end_ns = sample_time_ns(start_ns, done + n as u64, fs);
        while next_fix < fixes.len() && fixes[next_fix].timestamp_ns <= end_ns {
            writer.fix(&fixes[next_fix]).unwrap();
            next_fix += 1;
        }
        let header = SonorientFrameHeader {
            layout_version: 1,
            channels: wav.channels() as u32,
            samples_per_channel: n as u32,
            flags: 0,
            sequence,
            timestamp_ns: sample_time_ns(start_ns, done, fs),
            sample_rate_hz: fs,
        };
        writer.frame(&header, &block, 1).unwrap();
        sequence += 1;
        done += n as u64;
    }
    for f in &fixes[next_fix..] {
        writer.fix(f).unwrap();
    }
    writer.finish().unwrap();
}

#[test]
fn replay_report_draws_the_run_from_a_wav_and_from_a_recording() {
    let tmp = common::scratch();
    let default = common::default_run();
    let (run, truth, start) = (&default.path, &default.truth, default.start_utc.as_str());
    // The WAV form: the same estimate with and without --report.
    let plain = ok(&common::replay_run(run, start, &["--json"]));
    let dir = tmp.path().join("report-wav");
    let with_report = ok(&common::replay_run(
        run,
        start,
        &["--json", "--report", dir.to_str().unwrap()],
    ));
    assert_eq!(plain["per_frequency"], with_report["per_frequency"]);
    assert_eq!(plain["orientation_deg"], with_report["orientation_deg"]);
    let report = check_report(&dir, &with_report);
    assert_eq!(report["start_utc"], start);
    let fixes = truth["fixes"].as_u64().unwrap() as usize;
    assert_eq!(report["track"]["t_s"].as_array().unwrap().len(), fixes);
    let alpha = report["estimate"]["orientation_deg"].as_f64().unwrap();
    let track = std::fs::read_to_string(dir.join("track.svg")).unwrap();
    let deg = |v: f64| format!("{v:.2}\u{b0}").replacen('-', "\u{2212}", 1);
    assert!(track.contains(&deg(alpha)));
    // The estimate has an interval, shaded and in the legend.
    let ci = report["estimate"]["ci95_deg"].as_array().unwrap();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(track.contains("<g class=\"ci95\">"));
    assert!(track.contains(&format!("95%: {} to {}", deg(lo), deg(hi))));

    // The recording form, through the daemon's engine.
    let start_ns = sonorient::base::time::parse_rfc3339_ns(start).unwrap();
    let rec = tmp.path().join("rec");
    record(run, start_ns, &rec);
    let dir = tmp.path().join("report-rec");
    let json = ok(&sonorient(&[
        "replay",
        "--recording",
        rec.to_str().unwrap(),
        "--json",
        "--report",
        dir.to_str().unwrap(),
    ]));
    let report = check_report(&dir, &json);
    assert_eq!(report["start_utc"], start);
    assert_eq!(report["track"]["t_s"].as_array().unwrap().len(), fixes);

    // A directory that cannot be made is named.
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "not a directory").unwrap();
    let bad = blocker.join("report");
    let o = common::replay_run(run, start, &["--json", "--report", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(bad.to_str().unwrap()) && err.contains("cannot create"),
        "{err}"
    );
}
