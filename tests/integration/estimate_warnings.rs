//! Issue 11 deliverable 4, items 5, 9, 10: an estimate outside its physical range is said
//! in words (`warnings` in the JSON, a `warning` line in the summary), not only as a flag.
//! A ship that holds station (one waypoint) leaves the fit no geometry: its interval is
//! wide and the run warns; the default run warns of nothing.

use crate::common;

use std::path::Path;

use serde_json::Value;

use common::{sonorient, stderr};

/// Simulates `scenario` into `dir` (None: the default run, `common::default_run`);
/// returns the replay's JSON and its summary.
fn simulate_and_replay(dir: &Path, scenario: Option<&Path>) -> (Value, String) {
    let (out, start) = match scenario {
        None => {
            let run = common::default_run();
            (run.path.clone(), run.start_utc.clone())
        }
        Some(s) => {
            let out = dir.join("run");
            let args = ["simulate", "--out", out.to_str().unwrap(), "--scenario"];
            let o = sonorient(&[&args[..], &[s.to_str().unwrap()]].concat());
            assert!(o.status.success(), "simulate: {}", stderr(&o));
            let truth = std::fs::read_to_string(out.join("truth.json")).unwrap();
            let truth: Value = serde_json::from_str(&truth).unwrap();
            (out, truth["start_utc"].as_str().unwrap().to_string())
        }
    };
    let o = common::replay_run(&out, &start, &[]);
    assert!(o.status.success(), "replay: {}", stderr(&o));
    let summary = String::from_utf8(o.stdout).unwrap();
    let o = common::replay_run(&out, &start, &["--json"]);
    assert!(o.status.success(), "replay --json: {}", stderr(&o));
    (serde_json::from_slice(&o.stdout).unwrap(), summary)
}

fn codes(json: &Value) -> Vec<String> {
    json["warnings"]
        .as_array()
        .expect("the JSON has warnings: [...]")
        .iter()
        .map(|w| {
            assert!(w["message"].as_str().is_some_and(|m| m.len() > 20), "{w}");
            w["code"].as_str().unwrap().to_string()
        })
        .collect()
}

#[test]
fn the_default_run_warns_of_nothing() {
    let dir = common::scratch();
    let (json, summary) = simulate_and_replay(dir.path(), None);
    assert_eq!(codes(&json), Vec::<String>::new(), "{json}");
    assert!(!summary.contains("warning"), "{summary}");
}

#[test]
fn a_ship_that_holds_station_gets_the_no_geometry_warning() {
    let dir = common::scratch();
    let default = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/config/scenarios/default.toml"
    ))
    .unwrap();
    let station = default.replace(
        "route_m = [[-200.0, 900.0], [500.0, 750.0], [950.0, 250.0], [1100.0, -400.0]]",
        "route_m = [[500.0, 750.0]]",
    );
    assert_ne!(station, default, "the default scenario's route changed");
    let scenario = dir.path().join("station.toml");
    std::fs::write(&scenario, station).unwrap();
    let (json, summary) = simulate_and_replay(dir.path(), Some(&scenario));
    eprintln!("station keeping: {}", json["estimate"]["ci95_deg"]);
    assert!(
        codes(&json).contains(&"wide_interval".to_string()),
        "{json}"
    );
    assert!(summary.contains("warning     wide_interval"), "{summary}");
}
