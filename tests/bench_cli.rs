//! `sonorient bench`, the real binary: the report's counts, and peak memory that does not
//! grow with the length of the run (issue 4: memory bounded by configuration).

use std::process::Command;

use serde_json::Value;

fn bench(args: &[&str]) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_sonorient"))
        .arg("bench")
        .args(args)
        .arg("--json")
        .output()
        .expect("the sonorient binary runs");
    assert!(
        o.status.success(),
        "bench {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).expect("one JSON object")
}

#[test]
fn peak_memory_does_not_grow_with_the_run() {
    // The reference workload (64 ch, 8192 Hz) for 1 hour and for 3 hours of data. At 3.5
    // pairs a second per frequency (1 Hz fixes on 7 lags, half of them tied between two
    // bearings) the record (orientation.pairs_kept = 10000, reserved at start but touched
    // as it fills) is full after 48 minutes; after that nothing may grow.
    // The paper estimator: the sine fit's memory is bounded the same way (its buffers are
    // allocated at start; `tests/allocation.rs` checks its heap), but three hours of its
    // refits on a ship holding station would make this test minutes long.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("paper.toml");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml"))
        .unwrap()
        .replace("method = \"sine\"", "method = \"paper\"")
        .replace("channels = 32", "channels = 64");
    std::fs::write(&cfg, text).unwrap();
    let cfg = cfg.to_str().unwrap();
    // Each length three times: the peak resident size of one run varies by up to 0.9 MiB
    // from run to run (measured: 19.2 to 20.2 MiB at either length; not the malloc arenas
    // nor its mmap threshold), so the least of three is compared.
    let runs = |duration: &str| -> Vec<Value> {
        (0..3)
            .map(|_| bench(&["--duration", duration, "--block", "4", "--config", cfg]))
            .collect()
    };
    let (shorts, longs) = (runs("3600"), runs("10800"));
    let (short, long) = (&shorts[0], &longs[0]);
    for (r, seconds) in [(short, 3600u64), (long, 10800)] {
        assert_eq!(r["updates"], seconds / 2, "{r}");
        assert_eq!(r["bearings"], 3 * seconds / 2, "{r}");
        assert_eq!(r["channels"], 64);
        assert!(
            r["estimate"].is_null(),
            "a generated run reports no estimate"
        );
        let stages: Vec<&str> = r["stages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["stage"].as_str().unwrap())
            .collect();
        assert_eq!(
            stages,
            [
                "frame supply",
                "spectrum",
                "covariance",
                "music",
                "estimator"
            ]
        );
    }
    let least = |rs: &[Value]| {
        rs.iter()
            .map(|r| r["peak_rss_mib"].as_f64().expect("Linux reports VmHWM"))
            .fold(f64::INFINITY, f64::min)
    };
    let (short_mib, long_mib) = (least(&shorts), least(&longs));
    // Three times the data; the same resident memory within 0.4 MiB (run-to-run noise
    // left after the least of three; 2 more hours at 60 bytes a second would exceed it,
    // and the pair record alone would add 0.6 MiB had it not been full).
    assert!(
        (long_mib - short_mib).abs() < 0.4,
        "peak resident {short_mib:.2} MiB after 3600 s, {long_mib:.2} MiB after 10800 s"
    );
}

#[test]
fn bad_flags_are_named() {
    let o = Command::new(env!("CARGO_BIN_EXE_sonorient"))
        .args(["bench", "--duration", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--duration"), "{err}");
}
