//! Ships of opportunity, time domain (issue 15 item 6): the physics simulator writes the
//! frames of AIS ships and one ship without AIS, each heard from its propeller with tonals
//! no config lists, and the AIS log beside them; `sonorient replay --ais` finds the lines,
//! ties them to the ships and gives the orientation. The truth is the simulator's.

mod common;

use std::path::Path;

use serde_json::Value;

use common::process::{sonorient, stderr};

/// The shipped traffic scenario with `edit` applied to its text, simulated into `dir`.
fn simulate(dir: &Path, scenario_text: &str) -> Value {
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, scenario_text).unwrap();
    let out = dir.join("run");
    let o = sonorient(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let truth = std::fs::read_to_string(out.join("truth.json")).unwrap();
    serde_json::from_str(&truth).unwrap()
}

/// `replay --wav --start --ais` with `extra` arguments.
fn replay_ais(wav: &Path, start: &str, ais: &Path, extra: &[&str]) -> std::process::Output {
    let (wav, ais) = (wav.to_str().unwrap(), ais.to_str().unwrap());
    let mut args = vec!["replay", "--wav", wav, "--start", start, "--ais", ais];
    args.extend_from_slice(extra);
    sonorient(&args)
}

/// `replay --ais --json` of the run in `dir`.
fn replay(dir: &Path, start: &str) -> Value {
    let run = dir.join("run");
    let o = replay_ais(
        &run.join("frames.wav"),
        start,
        &run.join("ais.nmea"),
        &["--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

const TRAFFIC: &str = include_str!("../config/scenarios/traffic.toml");

/// Three ships with AIS and a fishing boat without (config/scenarios/traffic.toml, 600 s):
/// every AIS ship's lines tied to it, the boat's line to none, the orientation within 0.2
/// deg (issue 15) with an interval that holds.
///
/// Measured: the seven lines of the three AIS ships tied to their ships (the yacht's
/// 611 Hz found twice, as two lines), the boat's 421 Hz left out; alpha -35.273, 95%
/// [-35.426, -35.120] against -35.2 (error -0.073); alone the cargo ship -35.214 +- 0.35,
/// the tanker -35.135 +- 0.21, the yacht (class B, every 30 s) -35.97 +- 3.7.
#[test]
fn three_ais_ships_and_one_without() {
    let dir = common::scratch();
    let truth = simulate(dir.path(), TRAFFIC);
    let report = replay(dir.path(), truth["start_utc"].as_str().unwrap());
    let lines = report["lines"].as_array().unwrap();
    let tied_to = |mmsi: u64| {
        lines
            .iter()
            .filter(|l| l["association"]["ship"].as_u64() == Some(mmsi))
            .map(|l| l["frequency_hz"].as_f64().unwrap())
            .collect::<Vec<f64>>()
    };
    // Each ship's tonals, Doppler-shifted by at most 7 m/s: within 2.5 Hz.
    let near = |found: &[f64], tonals: &[f64]| {
        tonals
            .iter()
            .all(|t| found.iter().any(|f| (f - t).abs() < 2.5))
            && found
                .iter()
                .all(|f| tonals.iter().any(|t| (f - t).abs() < 2.5))
    };
    assert!(near(&tied_to(261_000_101), &[180.0, 360.0]), "{lines:?}");
    assert!(near(&tied_to(261_000_202), &[255.0, 510.0]), "{lines:?}");
    assert!(near(&tied_to(261_000_303), &[610.0]), "{lines:?}");
    // The boat without AIS: its line found, tied to none.
    let boat: Vec<&Value> = lines
        .iter()
        .filter(|l| (l["frequency_hz"].as_f64().unwrap() - 420.0).abs() < 2.5)
        .collect();
    assert!(!boat.is_empty(), "{lines:?}");
    assert!(
        boat.iter().all(|l| l["association"] == "no_ship"),
        "{lines:?}"
    );
    assert_eq!(report["ais"]["positions"], truth["ais_reports"]);
    // Every ship's noise placed from its static report's dimensions.
    for ship in report["ships"].as_array().unwrap() {
        assert_eq!(ship["source_offset_from"], "dimensions", "{ship}");
    }
    let alpha = truth["orientation_deg"].as_f64().unwrap();
    let e = &report["estimate"];
    let got = e["orientation_deg"].as_f64().unwrap();
    let ci = [
        e["ci95_deg"][0].as_f64().unwrap(),
        e["ci95_deg"][1].as_f64().unwrap(),
    ];
    assert_eq!(e["ships_used"], 3, "{e}");
    assert!((got - alpha).abs() < 0.2, "{got}");
    // Tighter than either precise ship alone: the clock offset they share.
    assert!(ci[1] - ci[0] < 2.0 * 0.21, "{ci:?}");
    assert!(ci[0] <= alpha && alpha <= ci[1], "{ci:?}");
    assert!(e["change"].is_null(), "{e}");
}

/// Bad AIS input ends with the file named, or is counted: a missing log, a log without a
/// timed position (garbage, a bad checksum, a sentence without a TAG block), and a good
/// log too short for any fit (no estimate, said so, exit 0).
#[test]
fn bad_or_short_ais_logs() {
    let dir = common::scratch();
    let short = TRAFFIC.replace("duration_s = 600.0", "duration_s = 20.0");
    assert_ne!(short, TRAFFIC);
    let truth = simulate(dir.path(), &short);
    let start = truth["start_utc"].as_str().unwrap();
    let run = dir.path().join("run");
    let wav = run.join("frames.wav");
    let replay_with = |ais: &Path| replay_ais(&wav, start, ais, &[]);
    let missing = dir.path().join("missing.nmea");
    let o = replay_with(&missing);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing.nmea"), "{}", stderr(&o));
    let bad = dir.path().join("bad.nmea");
    std::fs::write(
        &bad,
        // Garbage; a good sentence without a TAG block; the same behind a TAG block
        // whose checksum is wrong.
        "garbage\n!AIVDM,1,1,,B,13pr<2gP281F:S>O>rrtUJ440000,0*2C\n\
         \\c:1780308002*00\\!AIVDM,1,1,,B,13pr<2gP281F:S>O>rrtUJ440000,0*2C\n",
    )
    .unwrap();
    let o = replay_with(&bad);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("bad.nmea") && err.contains("no timed position"),
        "{err}"
    );
    assert!(err.contains("3 lines"), "{err}");
    assert!(
        err.contains("1 untimed") && err.contains("1 bad checksum"),
        "{err}"
    );
    assert!(err.contains("1 garbage"), "{err}");
    let o = replay_with(&run.join("ais.nmea"));
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("alpha      none"), "{out}");
}
