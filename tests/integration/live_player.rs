//! `sonorient simulate --live` and `sonorient watch` against real iceoryx2 services: the
//! real binary, a unique service root per test, in-test subscribers and publishers.

use crate::common;

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use serde_json::Value;
use sonorient::config::Config;
use sonorient::simulate::Scenario;
use sonorient::wire::{
    SonorientFrameHeader, SonorientFrequencyEstimate, SonorientGpsFix, SonorientOrientation,
    SonorientStatus, MAX_FREQUENCIES,
};

use common::{service_name as name, ChildGuard};

/// A test's own service root, state directory and files.
struct Setup {
    dir: tempfile::TempDir,
    root: String,
    config: PathBuf,
    scenario: PathBuf,
}

fn setup(duration_s: f64) -> Setup {
    let dir = common::scratch();
    let mut config = Config::default();
    common::small_array(&mut config);
    common::isolate(&mut config, dir.path(), "player");
    let config_path = common::write_config(dir.path(), &config);
    let scenario = Scenario {
        duration_s,
        ..Scenario::default()
    };
    let scenario_path = dir.path().join("scenario.toml");
    std::fs::write(&scenario_path, toml::to_string(&scenario).unwrap()).unwrap();
    Setup {
        dir,
        root: config.live.service_root,
        config: config_path,
        scenario: scenario_path,
    }
}

fn sonorient(args: &[&str]) -> Command {
    let mut c = common::bin();
    c.args(args);
    c
}

#[test]
fn live_play_delivers_the_offline_samples_and_fixes() {
    let s = setup(6.0);
    let offline = s.dir.path().join("offline");
    let o = sonorient(&[
        "simulate",
        "--out",
        offline.to_str().unwrap(),
        "--scenario",
        s.scenario.to_str().unwrap(),
        "--config",
        s.config.to_str().unwrap(),
    ])
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // The test creates the services with room for the whole run, so that nothing is
    // overwritten while it reads (the player asks for nothing beyond the types).
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let frames = node
        .service_builder(&name(&s.root, "frames"))
        .publish_subscribe::<[f32]>()
        .user_header::<SonorientFrameHeader>()
        .subscriber_max_buffer_size(64)
        .open_or_create()
        .unwrap();
    let frame_sub = frames
        .subscriber_builder()
        .buffer_size(64)
        .create()
        .unwrap();
    let gps = node
        .service_builder(&name(&s.root, "gps"))
        .publish_subscribe::<SonorientGpsFix>()
        .subscriber_max_buffer_size(64)
        .open_or_create()
        .unwrap();
    let gps_sub = gps.subscriber_builder().buffer_size(64).create().unwrap();

    // 6 s at 4096 Hz in frames of 1000: 24 whole frames and one of 576.
    let child = ChildGuard::spawn(
        sonorient(&[
            "simulate",
            "--live",
            "--speed",
            "0",
            "--frame-samples",
            "1000",
            "--scenario",
            s.scenario.to_str().unwrap(),
            "--config",
            s.config.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let mut headers = Vec::new();
    let mut payloads: Vec<Vec<f32>> = Vec::new();
    let mut fixes = Vec::new();
    let receive = |headers: &mut Vec<SonorientFrameHeader>,
                   payloads: &mut Vec<Vec<f32>>,
                   fixes: &mut Vec<SonorientGpsFix>| {
        while let Some(f) = frame_sub.receive().unwrap() {
            headers.push(*f.user_header());
            payloads.push(f.payload().to_vec());
        }
        while let Some(g) = gps_sub.receive().unwrap() {
            fixes.push(*g.payload());
        }
    };
    let start = Instant::now();
    let mut child = child;
    let status = loop {
        receive(&mut headers, &mut payloads, &mut fixes);
        if let Some(st) = child.try_wait() {
            break st;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "player hangs");
        std::thread::sleep(Duration::from_millis(2));
    };
    receive(&mut headers, &mut payloads, &mut fixes);
    let (_, stdout, stderr) = child.finish(Duration::from_secs(1));
    assert!(status.success(), "player failed: {stderr}");
    assert!(stdout.contains("played 25 frames"), "{stdout}");

    // Headers: the contract's fields exactly.
    let fs = 4096.0;
    let start_ns = sonorient::base::time::parse_rfc3339_ns("2026-06-01T10:00:00Z").unwrap();
    assert_eq!(headers.len(), 25);
    let mut sample_index = 0u64;
    for (i, h) in headers.iter().enumerate() {
        let spc = if i < 24 { 1000 } else { 576 };
        assert_eq!(h.layout_version, 1);
        assert_eq!(h.channels, 6);
        assert_eq!(h.samples_per_channel, spc, "frame {i}");
        assert_eq!(h.flags, 0);
        assert_eq!(h.sequence, i as u64);
        assert_eq!(h.sample_rate_hz, fs);
        // i * 1000 samples at 4096 Hz, in ns, rounded: contiguous frames.
        let want = start_ns + (sample_index as f64 / fs * 1e9).round() as i64;
        assert_eq!(h.timestamp_ns, want, "frame {i}");
        if i > 0 {
            let prev = &headers[i - 1];
            let step = prev.samples_per_channel as f64 / fs * 1e9;
            assert!(((h.timestamp_ns - prev.timestamp_ns) as f64 - step).abs() <= 1.0);
        }
        assert_eq!(payloads[i].len(), 6 * spc as usize);
        sample_index += u64::from(spc);
    }
    assert_eq!(sample_index, 24_576);

    // Payloads: bit for bit frames.wav, channel by channel.
    let mut wav = sonorient::formats::wav::WavFrames::open(&offline.join("frames.wav")).unwrap();
    let mut whole = Vec::new();
    assert_eq!(wav.read_frame(usize::MAX, &mut whole).unwrap(), 24_576);
    let mut first = 0usize;
    for (h, p) in headers.iter().zip(&payloads) {
        let n = h.samples_per_channel as usize;
        for c in 0..6 {
            let live = &p[c * n..(c + 1) * n];
            let off = &whole[c * 24_576 + first..c * 24_576 + first + n];
            assert!(
                live.iter()
                    .zip(off)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "channel {c} from sample {first}"
            );
        }
        first += n;
    }

    // Fixes: those of track.nmea (NMEA keeps 6 decimals of minutes, ~2e-8 deg).
    let log = sonorient::formats::nmea::read_nmea_file(&offline.join("track.nmea")).unwrap();
    // GPS span of the samples: -2.1 s .. 3.8998 s from start_utc (the acquisition clock is
    // 2.1 s ahead), one fix a second: -2 .. 3.
    assert_eq!(log.fixes.len(), 6);
    assert_eq!(fixes.len(), log.fixes.len());
    for (i, (live, off)) in fixes.iter().zip(&log.fixes).enumerate() {
        assert_eq!(live.timestamp_ns, off.timestamp_ns, "fix {i}");
        assert_eq!(live.timestamp_ns, start_ns + (i as i64 - 2) * 1_000_000_000);
        assert!(
            (live.latitude_deg - off.latitude_deg).abs() < 2e-8,
            "fix {i}"
        );
        assert!(
            (live.longitude_deg - off.longitude_deg).abs() < 2e-8,
            "fix {i}"
        );
        assert_eq!(
            (live.layout_version, live.quality, live.source_id),
            (1, 1, 0)
        );
        assert_eq!(live.hdop, 1.0);
    }
}

#[test]
fn live_play_is_paced_by_the_speed_factor() {
    let s = setup(4.0);
    let start = Instant::now();
    let child = ChildGuard::spawn(
        sonorient(&[
            "simulate",
            "--live",
            "--speed",
            "4",
            "--scenario",
            s.scenario.to_str().unwrap(),
            "--config",
            s.config.to_str().unwrap(),
            "--out",
            s.dir.path().join("truth").to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    );
    let (status, stdout, stderr) = child.finish(Duration::from_secs(30));
    let wall = start.elapsed().as_secs_f64();
    assert!(status.success(), "{stderr}");
    // 4 s of samples at 4x: 1 s; the last frame ends at 16384 / 4096 / 4 s exactly.
    assert!((0.7..3.0).contains(&wall), "took {wall} s");
    assert!(stdout.contains("played 16 frames"), "{stdout}");
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(s.dir.path().join("truth/truth.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(truth["samples_per_channel"], 16_384);
    // GPS -2.1 .. 1.8998 s: fixes at -2, -1, 0 and 1 s.
    assert_eq!(truth["fixes"], 4);
}

/// `sonorient watch --json --until-pairs N --timeout S`, its output captured.
fn watch_json(config: &std::path::Path, until_pairs: &str, timeout_s: &str) -> ChildGuard {
    ChildGuard::spawn(
        sonorient(&[
            "watch",
            "--config",
            config.to_str().unwrap(),
            "--json",
            "--until-pairs",
            until_pairs,
            "--timeout",
            timeout_s,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped()),
    )
}

#[test]
fn watch_json_prints_the_published_estimate() {
    let s = setup(1.0);
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    // As the daemon creates them: history 1.
    let orientation = node
        .service_builder(&name(&s.root, "orientation"))
        .publish_subscribe::<SonorientOrientation>()
        .history_size(1)
        .open_or_create()
        .unwrap();
    let status = node
        .service_builder(&name(&s.root, "status"))
        .publish_subscribe::<SonorientStatus>()
        .history_size(1)
        .open_or_create()
        .unwrap();
    let orientation_pub = orientation.publisher_builder().create().unwrap();
    let status_pub = status.publisher_builder().create().unwrap();
    let orientation_event = node
        .service_builder(&name(&s.root, "orientation"))
        .event()
        .open_or_create()
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();

    let mut per_frequency = [SonorientFrequencyEstimate::default(); MAX_FREQUENCIES];
    for (i, f) in [444.0, 666.0, 702.0].into_iter().enumerate() {
        per_frequency[i] = SonorientFrequencyEstimate {
            frequency_hz: f,
            orientation_deg: -35.0 - 0.125 * i as f64,
            lag_s: 2.0 * i as f64,
            eta: 0.97 + 0.005 * i as f64,
            delta_deg: 0.0625 * (i + 1) as f64,
            pairs: 10 + i as u64,
            ci95_lo_deg: f64::NAN,
            ci95_hi_deg: f64::NAN,
        };
    }
    let early = SonorientOrientation {
        layout_version: 1,
        frequencies: 3,
        timestamp_ns: 1_780_308_010_000_000_000,
        orientation_deg: -35.5,
        u: -0.58,
        v: 0.81,
        lag_s: 1.0,
        eta: 0.9,
        delta_deg: 0.5,
        pairs: 1,
        sequence: 1,
        ci95_lo_deg: -36.0,
        ci95_hi_deg: -35.0,
        warnings: 0,
        progress: 0,
        per_frequency,
    };
    let current = SonorientOrientation {
        timestamp_ns: 1_780_308_040_500_000_000,
        orientation_deg: -35.125,
        u: -0.5754,
        v: 0.8179,
        lag_s: 2.0,
        eta: 0.975,
        delta_deg: 0.125,
        pairs: 33,
        sequence: 2,
        ..early
    };
    let st = SonorientStatus {
        layout_version: 1,
        frames: 1234,
        fixes: 40,
        bearings: 57,
        pairs: 33,
        ..SonorientStatus::default()
    };
    // Published before watch starts: it must come from the history.
    orientation_pub.send_copy(early).unwrap();
    status_pub.send_copy(st).unwrap();

    let child = watch_json(&s.config, "30", "20");
    let start = Instant::now();
    while orientation.dynamic_config().number_of_subscribers() == 0
        || status.dynamic_config().number_of_subscribers() == 0
    {
        assert!(
            start.elapsed() < Duration::from_secs(15),
            "watch never subscribed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // History reaches a new subscriber when the publisher next updates its connections:
    // the status first, then (a few polls later) the early estimate and the current one.
    status_pub.update_connections().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    orientation_pub.send_copy(current).unwrap();
    orientation_event.notify().unwrap();
    let (exit, stdout, stderr) = child.finish(Duration::from_secs(20));
    assert!(exit.success(), "watch failed: {stderr}");

    let lines: Vec<Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is one JSON object"))
        .collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    assert_eq!(lines[0]["sequence"], 1);
    assert_eq!(lines[0]["pairs"], 1);
    let v = &lines[1];
    assert_eq!(v["sequence"], 2);
    assert_eq!(v["timestamp_ns"], 1_780_308_040_500_000_000i64);
    assert_eq!(v["orientation_deg"], -35.125);
    assert_eq!(v["u"], -0.5754);
    assert_eq!(v["v"], 0.8179);
    assert_eq!(v["lag_s"], 2.0);
    assert_eq!(v["eta"], 0.975);
    assert_eq!(v["delta_deg"], 0.125);
    assert_eq!(v["pairs"], 33);
    assert_eq!(v["frames"], 1234);
    assert_eq!(v["fixes"], 40);
    assert_eq!(v["bearings"], 57);
    let per = v["per_frequency"].as_array().unwrap();
    assert_eq!(per.len(), 3);
    for (i, f) in per.iter().enumerate() {
        let want = &per_frequency[i];
        assert_eq!(f["frequency_hz"], want.frequency_hz);
        assert_eq!(f["orientation_deg"], want.orientation_deg);
        assert_eq!(f["lag_s"], want.lag_s);
        assert_eq!(f["eta"], want.eta);
        assert_eq!(f["delta_deg"], want.delta_deg);
        assert_eq!(f["pairs"], want.pairs);
    }
}

#[test]
fn watch_times_out_saying_what_it_saw() {
    let s = setup(1.0);
    let child = watch_json(&s.config, "1", "0.5");
    let (exit, stdout, stderr) = child.finish(Duration::from_secs(20));
    assert!(!exit.success());
    assert!(stdout.is_empty(), "{stdout}");
    assert!(
        stderr.contains("no estimate with 1 pairs or more within 0.5 s")
            && stderr.contains("0 estimates"),
        "{stderr}"
    );
}
