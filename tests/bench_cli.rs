//! `sonorient bench`, the real binary: the report's counts, and peak memory that does not
//! grow with the length of the run (issue 4: memory bounded by configuration).

mod common;

use std::path::Path;

use serde_json::Value;

use common::bin;

fn bench(args: &[&str]) -> Value {
    let o = bin()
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

/// The reference workload: the shipped config on 64 channels (8192 Hz is bench's
/// generated rate), with `edits` (key line, replacement) applied to the text.
fn reference_config(dir: &Path, name: &str, edits: &[(&str, &str)]) -> String {
    let mut text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/default.toml"))
            .unwrap()
            .replace("channels = 32", "channels = 64");
    for (from, to) in edits {
        assert!(text.contains(from), "the shipped config has {from}");
        text = text.replace(from, to);
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

/// How far apart the floors of the short and the long runs may be, MiB: the allocator's
/// run-to-run noise left after the least of three, or of six (`peak_memory`; both tests
/// below).
const FLAT_MIB: f64 = 0.4;

/// The least peak resident size, MiB, of `runs` bench runs of `seconds` with `cfg`, their
/// counts checked.
fn least_peak_mib(cfg: &str, seconds: u64, runs: usize) -> f64 {
    let duration = seconds.to_string();
    let mut least = f64::INFINITY;
    for _ in 0..runs {
        let r = bench(&["--duration", &duration, "--block", "4", "--config", cfg]);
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
        least = least.min(r["peak_rss_mib"].as_f64().expect("Linux reports VmHWM"));
    }
    least
}

/// The least peak resident size of bench runs of `short` and of `long` seconds, MiB:
/// three each, and three more of each when those differ by `bound` or more. The peak of
/// one run varies by up to about 1.1 MiB from run to run, upwards only (measured: 19.2 to
/// 20.35 MiB at either length; not the malloc arenas nor its mmap threshold), so the least
/// of several is the floor compared; once in some twenty runs of the paper test below all
/// three long runs came out high (19.32 against 20.35 MiB), hence the second look. Memory
/// that does grow with the run raises every long run, and the least of six with them;
/// more runs only bring each floor nearer the true one.
fn peak_memory(cfg: &str, short: u64, long: u64, bound: f64) -> (f64, f64) {
    let (mut s, mut l) = (least_peak_mib(cfg, short, 3), least_peak_mib(cfg, long, 3));
    if (l - s).abs() >= bound {
        eprintln!("least of three: {s:.2} MiB after {short} s, {l:.2} after {long} s; three more");
        s = s.min(least_peak_mib(cfg, short, 3));
        l = l.min(least_peak_mib(cfg, long, 3));
    }
    (s, l)
}

#[test]
fn peak_memory_does_not_grow_with_the_run() {
    // The default (sine) method with its memory bounds set small, so that they are all
    // reached early: 100 bearings of each frequency (200 s of 2 s updates), 200 fixes
    // (200 s at 1 Hz), 500 pairs (about 140 s); after 300 s and after 900 s of data the
    // same. (At the shipped bounds, two hours, the run would take minutes: every update
    // refits the bearings held.)
    let dir = common::scratch();
    let cfg = reference_config(
        dir.path(),
        "sine.toml",
        &[
            ("\nbearings_kept = 3600\n", "\nbearings_kept = 100\n"),
            ("\nfixes_kept = 7200\n", "\nfixes_kept = 200\n"),
            ("\npairs_kept = 10000\n", "\npairs_kept = 500\n"),
        ],
    );
    let (short_mib, long_mib) = peak_memory(&cfg, 300, 900, FLAT_MIB);
    // Measured: 18.36 and 18.46 MiB (least of three); the bound is the allocator's
    // run-to-run noise of the paper variant below.
    assert!(
        (long_mib - short_mib).abs() < FLAT_MIB,
        "peak resident {short_mib:.2} MiB after 300 s, {long_mib:.2} MiB after 900 s"
    );
}

#[test]
fn peak_memory_does_not_grow_with_the_run_under_the_paper_method() {
    // The reference workload (64 ch, 8192 Hz) for 1 hour and for 3 hours of data. At 3.5
    // pairs a second per frequency (1 Hz fixes on 7 lags, half of them tied between two
    // bearings) the record (orientation.pairs_kept = 10000, reserved at start but touched
    // as it fills) is full after 48 minutes; after that nothing may grow.
    // Paper-specific: the shipped pairs_kept, the paper's memory bound, is reached in an
    // hour only by the paper estimator's cheap updates (the sine fit's refits over three
    // hours would make this test minutes long; its own bounds are tested above).
    let dir = common::scratch();
    let cfg = reference_config(
        dir.path(),
        "paper.toml",
        &[("method = \"sine\"", "method = \"paper\"")],
    );
    let (short_mib, long_mib) = peak_memory(&cfg, 3600, 10800, FLAT_MIB);
    // Three times the data; the same resident memory within 0.4 MiB (run-to-run noise
    // left after the least of three or six; 2 more hours at 60 bytes a second, 0.41 MiB,
    // would just exceed it, and the pair record alone would add 0.6 MiB had it not been
    // full).
    assert!(
        (long_mib - short_mib).abs() < FLAT_MIB,
        "peak resident {short_mib:.2} MiB after 3600 s, {long_mib:.2} MiB after 10800 s"
    );
}

#[test]
fn bad_flags_are_named() {
    let o = bin().args(["bench", "--duration", "0"]).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--duration"), "{err}");
}
