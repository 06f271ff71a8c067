//! Issue 11, item 5: one finite outlier sample once turned the estimate from -35.2 to
//! +75.2 deg. Spikes of 1e3 to 1e30 and bursts of 1 ms to 1 s, written into a simulated
//! recording, leave the estimate within 0.05 deg of the same run without them, and every
//! snapshot they touch is counted as left out.

use crate::common;

use std::path::Path;

use common::stderr;
use serde_json::Value;

fn replay(run: &Path, start: &str) -> Value {
    let o = common::replay_run(run, start, &["--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Writes `value` into samples `from..to` (per channel) of every channel of the float WAV.
fn overwrite(wav: &mut [u8], data: usize, channels: usize, from: usize, to: usize, value: f32) {
    for t in from..to {
        for c in 0..channels {
            // Alternate the sign: a burst is a transient, not a DC step.
            let v = if (t + c) % 2 == 0 { value } else { -value };
            let at = data + (t * channels + c) * 4;
            wav[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
}

#[test]
fn spikes_and_bursts_leave_the_estimate_where_it_was() {
    let dir = common::scratch();
    let run = common::default_run();
    let (clean, truth, start) = (&run.path, &run.truth, run.start_utc.as_str());
    let fs = truth["sample_rate_hz"].as_f64().unwrap_or(4096.0) as usize;
    let reference = replay(clean, start);
    assert_eq!(reference["bearing_stats"]["snapshots_rejected"], 0);

    let mut wav = std::fs::read(clean.join("frames.wav")).unwrap();
    let data = wav.windows(4).position(|w| w == b"data").unwrap() + 8;
    let channels = u16::from_le_bytes([wav[22], wav[23]]) as usize;
    // (second of the run, samples, amplitude): the noise is 0.01 rms.
    let events: [(f64, usize, f32); 8] = [
        (5.06, 1, 1e10), // the sample of the issue
        (40.3, 1, 1e3),
        (77.7, 1, 1e30),
        (120.2, fs / 1000, 1e3), // 1 ms
        (160.9, fs / 10, 1e5),   // 100 ms
        (200.5, fs, 1e3),        // 1 s
        (260.1, fs / 2, 1e20),   // 0.5 s
        (330.0, fs, 3.0),        // 1 s at 300 times the noise
    ];
    for (at_s, len, value) in events {
        let from = (at_s * fs as f64) as usize;
        overwrite(&mut wav, data, channels, from, from + len, value);
    }
    let spiked = dir.path().join("spiked");
    std::fs::create_dir(&spiked).unwrap();
    std::fs::write(spiked.join("frames.wav"), &wav).unwrap();
    std::fs::copy(clean.join("track.nmea"), spiked.join("track.nmea")).unwrap();
    let result = replay(&spiked, start);

    let a = result["orientation_deg"].as_f64().unwrap();
    let b = reference["orientation_deg"].as_f64().unwrap();
    let diff = sonorient::base::angle::diff_deg(a, b);
    // Measured: 7e-4 deg (the issue asks for 0.05); without the gate, -124.1 deg.
    assert!(
        diff.abs() < 0.002,
        "with the events {a}, without {b}: {diff}"
    );
    let rejected = result["bearing_stats"]["snapshots_rejected"]
        .as_u64()
        .unwrap();
    // Single samples: 3 (one each); 1 ms and 100 ms: 1 or 2 each; 1 s: 8 or 9; 0.5 s: 4 or 5.
    assert!((25..=30).contains(&rejected), "{rejected}");
}
