//! `sonorient evaluate` as a user runs it, on a small subset (2 runs of 2 families with
//! turns, 2 threads; ~10 s CPU in the test profile): the JSON's shape (every run recorded,
//! its scene within the documented bands, ten checkpoints, the summaries adding up) and
//! numbers sized to what the estimator of today gives on these seeds; the table; the
//! flags refused by name.

use crate::common;

use serde_json::Value;

use common::{sonorient, stderr};

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is a number in {v}"))
}

fn in_band(v: &Value, key: &str, lo: f64, hi: f64) {
    let x = f(v, key);
    assert!((lo..=hi).contains(&x), "{key} = {x} not in [{lo}, {hi}]");
}

#[test]
fn a_small_evaluation_records_every_run_and_sums_up() {
    let out = sonorient(&[
        "evaluate",
        "--runs",
        "2",
        "--family",
        "l-turn,u-turn",
        "--threads",
        "2",
        "--seed",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let report: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(report["runs_per_family"], 2);
    assert_eq!(report["threads"], 2);
    let runs = report["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 4, "every run is recorded");
    let families: Vec<&str> = runs.iter().map(|r| r["family"].as_str().unwrap()).collect();
    assert_eq!(families, ["l-turn", "l-turn", "u-turn", "u-turn"]);

    for r in runs {
        let scene = &r["scene"];
        in_band(scene, "clock_offset_s", -20.0, 20.0);
        in_band(scene, "fix_rate_hz", 0.2, 5.0);
        in_band(scene, "gps_noise_m", 0.5, 5.0);
        in_band(scene, "lever_arm_m", 0.0, 40.0);
        in_band(scene, "min_range_m", 300.0, 5000.0);
        in_band(scene, "max_range_m", 300.0, 5000.0);
        assert!(
            scene["elevation_deg"].is_null() != scene["source_height_m"].is_null(),
            "exactly one elevation model: {scene}"
        );
        assert_eq!(f(r, "truth_deg"), f(scene, "orientation_deg"));
        let checkpoints = r["checkpoints"].as_array().expect("checkpoints");
        assert_eq!(checkpoints.len(), 10);
        for (k, c) in checkpoints.iter().enumerate() {
            assert!((f(c, "fraction") - (k + 1) as f64 / 10.0).abs() < 1e-9);
        }
        // The end estimate is the last checkpoint's; its error is against the truth.
        assert_eq!(r["estimate"], checkpoints[9]["estimate"]);
        let e = &r["estimate"];
        assert!(e.is_object(), "these seeds all end with an estimate: {r}");
        let error = f(e, "error_deg");
        let wrapped =
            (f(e, "orientation_deg") - f(r, "truth_deg") + 540.0).rem_euclid(360.0) - 180.0;
        assert!((error - wrapped).abs() < 1e-9);
        assert!((f(e, "lag_error_s") - (f(e, "lag_s") - f(scene, "clock_offset_s"))).abs() < 1e-9);
        // Measured: the largest |error| of these four runs is 0.076 deg (6.7 deg with the
        // estimator of issue 12's start, whose lag window [0, 12] s missed a clock 18 s
        // behind).
        assert!(error.abs() < 0.2, "{e}");
    }

    let summaries = report["summaries"].as_array().expect("summaries");
    assert_eq!(summaries.len(), 2);
    for s in summaries {
        assert_eq!(s["runs"], 2);
        let with: Vec<&Value> = runs
            .iter()
            .filter(|r| r["family"] == s["family"] && r["estimate"].is_object())
            .collect();
        assert_eq!(s["no_estimate"].as_u64().unwrap() as usize, 2 - with.len());
        let rms = (with
            .iter()
            .map(|r| f(&r["estimate"], "error_deg").powi(2))
            .sum::<f64>()
            / with.len() as f64)
            .sqrt();
        assert!((f(s, "error_rms_deg") - rms).abs() < 1e-9);
        let covered = with
            .iter()
            .filter(|r| r["estimate"]["covered"] == true)
            .count();
        assert!((f(s, "coverage") - covered as f64 / with.len() as f64).abs() < 1e-9);
        assert_eq!(s["checkpoints"].as_array().unwrap().len(), 10);
    }
}

#[test]
fn the_table_and_the_refused_flags() {
    let out = sonorient(&[
        "evaluate",
        "--runs",
        "1",
        "--family",
        "straight",
        "--threads",
        "1",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("1 runs per family, seed 1"), "{text}");
    assert!(text.contains("coverage"), "{text}");
    let row = text
        .lines()
        .find(|l| l.starts_with("straight"))
        .expect("a straight row");
    assert!(row.split_whitespace().nth(1) == Some("1"), "{row}");

    let out = sonorient(&["evaluate", "--family", "zigzag"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--family zigzag"), "{}", stderr(&out));
    let out = sonorient(&["evaluate", "--runs", "0"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--runs"), "{}", stderr(&out));
}
