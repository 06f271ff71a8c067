//! The example acquisition client deploy/python/publish_recording.py, written with the
//! official iceoryx2 Python bindings, against a Rust iceoryx2 subscriber in this test:
//! every frame and fix of a simulated recording arrives with the wire layout of
//! INTERFACE.md section 6 and the values of the WAV and the NMEA log.
//!
//! The Python comes from the virtual environment .ci/run sets up (SONORIENT_TEST_PYTHON,
//! default `.venv/bin/python` in the crate); without it the test fails, never skips.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use sonorient::base::time::{parse_rfc3339_ns, sample_time_ns};
use sonorient::formats::nmea::read::read_nmea_file;
use sonorient::wire::{SonorientFrameHeader, SonorientGpsFix, LAYOUT_VERSION};

use common::{bin, checked_python, ChildGuard};

const START: &str = "2026-06-01T10:00:00Z";
/// Not a divisor of the recording's 18432 samples (a short last frame), and frame 3
/// starts at 4500 / 4096 s = 1 098 632 812.5 ns, a tie that Rust's round() takes up.
const FRAME_SAMPLES: usize = 1500;
/// Room for the whole recording, so that nothing is overwritten if this side lags.
const BUFFER: usize = 64;

/// A 4.5 s run of the default scenario (32 channels at 4096 Hz, 5 fixes from 2 s before
/// the first sample), written by the real binary.
fn simulate(dir: &Path) -> PathBuf {
    let default = include_str!("../../config/scenarios/default.toml");
    assert!(default.contains("\nduration_s = 400.0\n"));
    let scenario = dir.join("short.toml");
    std::fs::write(
        &scenario,
        default.replace("\nduration_s = 400.0\n", "\nduration_s = 4.5\n"),
    )
    .unwrap();
    let out = dir.join("run");
    let o = bin()
        .args(["simulate", "--out", out.to_str().unwrap(), "--scenario"])
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "simulate failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

#[test]
fn python_client_publishes_the_recording_frames_and_fixes() {
    let python = checked_python();
    let dir = common::scratch();
    let run = simulate(dir.path());

    // References, read independently of the client: hound for the WAV, sonorient's own
    // NMEA reader (what replay uses) for the log.
    let mut wav = hound::WavReader::open(run.join("frames.wav")).unwrap();
    let spec = wav.spec();
    let channels = usize::from(spec.channels);
    let samples: Vec<f32> = wav.samples::<f32>().map(|s| s.unwrap()).collect();
    let total = samples.len() / channels;
    assert_eq!((channels, spec.sample_rate, total), (32, 4096, 18432));
    let fs = f64::from(spec.sample_rate);
    let fixes = read_nmea_file(&run.join("track.nmea")).unwrap().fixes;
    assert_eq!(fixes.len(), 5);
    let start_ns = parse_rfc3339_ns(START).unwrap();

    // This side creates the services, as the daemon does, with buffers for the burst the
    // client sends; the client opens them asking for nothing beyond the types.
    let root = common::service_root("pyclient");
    let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
    let frames_name: ServiceName = format!("{root}/frames").as_str().try_into().unwrap();
    let gps_name: ServiceName = format!("{root}/gps").as_str().try_into().unwrap();
    let frames = node
        .service_builder(&frames_name)
        .publish_subscribe::<[f32]>()
        .user_header::<SonorientFrameHeader>()
        .max_subscribers(1)
        .subscriber_max_buffer_size(BUFFER)
        .create()
        .unwrap();
    let gps = node
        .service_builder(&gps_name)
        .publish_subscribe::<SonorientGpsFix>()
        .max_subscribers(1)
        .subscriber_max_buffer_size(BUFFER)
        .create()
        .unwrap();
    let frame_subscriber = frames.subscriber_builder().create().unwrap();
    let gps_subscriber = gps.subscriber_builder().create().unwrap();
    let frame_listener = node
        .service_builder(&frames_name)
        .event()
        .open_or_create()
        .unwrap()
        .listener_builder()
        .create()
        .unwrap();
    let gps_listener = node
        .service_builder(&gps_name)
        .event()
        .open_or_create()
        .unwrap()
        .listener_builder()
        .create()
        .unwrap();

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/python/publish_recording.py");
    let mut client = ChildGuard::spawn(
        Command::new(&python)
            .arg(&script)
            .args(["--wav", run.join("frames.wav").to_str().unwrap()])
            .args(["--gps", run.join("track.nmea").to_str().unwrap()])
            .args(["--start", START, "--service-root", &root])
            // Paced (20x real time, about 0.2 s), so the pacing path runs too.
            .args([
                "--speed",
                "20",
                "--frame-samples",
                &FRAME_SAMPLES.to_string(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped()),
    );

    let mut got_frames: Vec<(SonorientFrameHeader, Vec<f32>)> = Vec::new();
    let mut got_fixes: Vec<SonorientGpsFix> = Vec::new();
    let (mut frame_wakeups, mut gps_wakeups) = (0u64, 0u64);
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        // Woken by the client's notifications, and looking at least every 20 ms anyway.
        frame_listener
            .timed_wait(|_| frame_wakeups += 1, Duration::from_millis(20))
            .unwrap();
        gps_listener.try_wait(|_| gps_wakeups += 1).unwrap();
        let exited = client.try_wait();
        // After the client exits, one more pass drains what it sent last.
        while let Some(s) = frame_subscriber.receive().unwrap() {
            got_frames.push((*s.user_header(), s.payload().to_vec()));
        }
        while let Some(s) = gps_subscriber.receive().unwrap() {
            got_fixes.push(*s.payload());
        }
        if let Some(status) = exited {
            break status;
        }
        assert!(Instant::now() < deadline, "the client ran over 30 s");
    };
    let (_, _, client_stderr) = client.finish(Duration::from_secs(1));
    assert!(
        status.success(),
        "client failed ({status}): {client_stderr}"
    );
    assert!(
        client_stderr.contains("13 frames (32 channels at 4096 Hz) and 5 fixes"),
        "{client_stderr}"
    );

    // Frames: 12 of 1500 samples and a last one of 432, in order, stamped as replay does,
    // carrying exactly the WAV's samples, channel-major.
    assert_eq!(got_frames.len(), total.div_ceil(FRAME_SAMPLES));
    assert_eq!(got_frames.len(), 13);
    for (k, (h, payload)) in got_frames.iter().enumerate() {
        let first = k * FRAME_SAMPLES;
        let n = FRAME_SAMPLES.min(total - first);
        assert_eq!(h.layout_version, LAYOUT_VERSION);
        assert_eq!(h.channels, 32);
        assert_eq!(h.samples_per_channel as usize, n, "frame {k}");
        assert_eq!(h.flags, 0);
        assert_eq!(h.sequence, k as u64);
        assert_eq!(h.sample_rate_hz, 4096.0);
        assert_eq!(
            h.timestamp_ns,
            sample_time_ns(start_ns, first as u64, fs),
            "frame {k}"
        );
        assert_eq!(payload.len(), channels * n, "frame {k}");
        for c in 0..channels {
            for s in 0..n {
                let want = samples[(first + s) * channels + c];
                let have = payload[c * n + s];
                assert!(
                    have.to_bits() == want.to_bits(),
                    "frame {k} channel {c} sample {s}: {have} != {want}"
                );
            }
        }
    }
    assert_eq!(got_frames[12].0.samples_per_channel, 432);
    // The tie, by hand: 4500 / 4096 s = 1 098 632 812.5 ns, rounded half away from zero.
    assert_eq!(got_frames[3].0.timestamp_ns - start_ns, 1_098_632_813);

    // Fixes: the log's, in order; those before the first sample (2 s of clock offset) too.
    assert_eq!(got_fixes.len(), fixes.len());
    assert!(fixes[0].timestamp_ns < start_ns);
    for (k, (have, want)) in got_fixes.iter().zip(&fixes).enumerate() {
        assert_eq!(have.layout_version, LAYOUT_VERSION);
        assert_eq!(have.timestamp_ns, want.timestamp_ns, "fix {k}");
        assert!(
            (have.latitude_deg - want.latitude_deg).abs() < 1e-9,
            "fix {k}: latitude {} != {}",
            have.latitude_deg,
            want.latitude_deg
        );
        assert!(
            (have.longitude_deg - want.longitude_deg).abs() < 1e-9,
            "fix {k}: longitude {} != {}",
            have.longitude_deg,
            want.longitude_deg
        );
        assert_eq!(have.quality, want.quality);
        assert_eq!(have.hdop.to_bits(), want.hdop.to_bits(), "fix {k} hdop");
        assert_eq!(have.source_id, 0);
    }
    // One fix a second from 09:59:58: the times themselves, by hand.
    assert_eq!(got_fixes[0].timestamp_ns, start_ns - 2_000_000_000);
    assert_eq!(got_fixes[4].timestamp_ns, start_ns + 2_000_000_000);

    // The client woke the listeners of the same-named event services.
    assert!(frame_wakeups >= 1, "no notification on {root}/frames");
    assert!(gps_wakeups >= 1, "no notification on {root}/gps");
}
