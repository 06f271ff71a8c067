//! Ships of opportunity, time domain (issue 15 item 6): the physics simulator writes the
//! frames of AIS ships and one ship without AIS, each heard from its propeller with tonals
//! no config lists, and the AIS log beside them; `sonorient replay --ais` finds the lines,
//! ties them to the ships and gives the orientation; a turn of the array between passes
//! is found. The truth is the simulator's.

use crate::common;

use std::path::Path;

use serde_json::Value;

use common::process::{sonorient, stderr};

/// The scenario `scenario_text` simulated into `dir` (with `extra` arguments).
fn simulate(dir: &Path, scenario_text: &str) -> Value {
    simulate_with(dir, scenario_text, &[])
}

fn simulate_with(dir: &Path, scenario_text: &str, extra: &[&str]) -> Value {
    let scenario = dir.join("scenario.toml");
    std::fs::write(&scenario, scenario_text).unwrap();
    let out = dir.join("run");
    let mut args = vec![
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        // Emission times solved every 16 samples, linear between (the evaluation's
        // knots, ~1e-9 s off): the exact solve of four sources' paths to 32 sensors at
        // every sample was most of this file's time.
        "--knot-samples",
        "16",
    ];
    args.extend_from_slice(extra);
    let o = sonorient(&args);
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
    replay_with(dir, start, &[])
}

fn replay_with(dir: &Path, start: &str, extra: &[&str]) -> Value {
    let run = dir.join("run");
    let mut args = vec!["--json"];
    args.extend_from_slice(extra);
    let o = replay_ais(&run.join("frames.wav"), start, &run.join("ais.nmea"), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

const TRAFFIC: &str = include_str!("../../config/scenarios/traffic.toml");

/// A traffic estimate's joint orientation and its 95% interval.
fn joint(e: &Value) -> (f64, [f64; 2]) {
    let at = |v: &Value| v.as_f64().unwrap_or_else(|| panic!("not a number in {e}"));
    (
        at(&e["orientation_deg"]),
        [at(&e["ci95_deg"][0]), at(&e["ci95_deg"][1])],
    )
}

/// Three ships with AIS and a fishing boat without (config/scenarios/traffic.toml, 600 s):
/// every AIS ship's lines tied to it, the boat's line to none, the orientation within 0.2
/// deg (issue 15) with an interval that holds.
///
/// Measured (with the knots of `simulate`): the seven lines of the three AIS ships tied
/// to their ships (the yacht's 611 Hz found twice, as two lines), the boat's 421 Hz left
/// out; alpha -35.154, 95% [-35.338, -34.969] against -35.2 (error +0.046), lag 1.76 +-
/// 1.71 s; alone the cargo ship -35.214 [-35.529, -34.816], the tanker -35.135 [-35.354,
/// -34.921], the yacht (class B, every 30 s) -35.97 [-40.74, -30.60], its lag -2.8 +-
/// 7.1 s, measured again where the joint's lag stands for on its valley: -35.85. Before
/// the joint took the lever arm's share of each ship's lag as moving its whole valley
/// (`traffic::joint`): -35.099 [-35.376, -34.822]. The interval is 0.369 wide, against
/// 0.433 for the tanker alone (0.554 when the joint took the lever arm's forward error, in
/// each ship's lag, as leaving its valley's slope).
#[test]
fn three_ais_ships_and_one_without() {
    let ships = [
        (261_000_101, &[180.0, 360.0][..]),
        (261_000_202, &[255.0, 510.0][..]),
        (261_000_303, &[610.0][..]),
    ];
    ais_ships_and_one_without(TRAFFIC, &ships);
}

/// The same scene without the yacht: two ships with AIS and the boat without (issue 15
/// item 6 asks for two and for three). Measured: the four lines tied to their ships, the
/// boat's left out; alpha -35.156, 95% [-35.341, -34.971] (error +0.044), lag 2.02 +- 1.77
/// s; alone, the cargo ship and the tanker as in the scene with the yacht.
#[test]
fn two_ais_ships_and_one_without() {
    let yacht = TRAFFIC.find("# A yacht, class B").unwrap();
    let boat = TRAFFIC.find("# A fishing boat without AIS").unwrap();
    let scenario = format!("{}{}", &TRAFFIC[..yacht], &TRAFFIC[boat..]);
    let ships = [
        (261_000_101, &[180.0, 360.0][..]),
        (261_000_202, &[255.0, 510.0][..]),
    ];
    ais_ships_and_one_without(&scenario, &ships);
}

/// `scenario` simulated and replayed: each of `ships` (MMSI, its tonals) tied to lines at
/// its tonals and only those, the boat's 420 Hz line to none, every ship in the estimate,
/// the orientation within 0.2 deg with an interval narrower than 0.5 deg that holds, and
/// no turn.
fn ais_ships_and_one_without(scenario: &str, ships: &[(u64, &[f64])]) {
    let dir = common::scratch();
    let truth = simulate(dir.path(), scenario);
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
    for (mmsi, tonals) in ships {
        assert!(near(&tied_to(*mmsi), tonals), "{mmsi}: {lines:?}");
    }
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
    let (got, ci) = joint(e);
    assert_eq!(e["ships_used"], ships.len(), "{e}");
    assert!((got - alpha).abs() < 0.2, "{got}");
    assert!(ci[1] - ci[0] < 0.5, "{ci:?}");
    assert!(ci[0] <= alpha && alpha <= ci[1], "{ci:?}");
    assert!(e["change"].is_null(), "{e}");
}

/// Two ships' tonals in one snapshot bin (the tanker's 255 Hz moved to 185 Hz, beside the
/// cargo ship's 180 Hz: both in the 8 Hz bin 23 of the 512-point snapshot at 4096 Hz).
/// The two lines share that bin's covariance, where MUSIC sees both ships; each line's
/// fit must take its own ship's peak (the association and the fit look at every MUSIC
/// peak a bearing carries), not the other ship's.
///
/// Measured (knots of 16): 180.8 Hz tied to the cargo ship, its fit -35.250 (error
/// -0.050); 186.0 Hz to the tanker, -35.177 (+0.023); their residuals 0.0037 and 0.0055
/// in xi, against 0.0030 and 0.0035 with the bins apart; the joint -35.182, 95% [-35.392,
/// -34.972] (-35.161 [-35.458, -34.863] before the joint's fix of the lever arm's share,
/// as were the figures below). With only each bearing's main peak kept downstream (the
/// other peaks dropped in `lines::slots`), the two lines' fits go to -22.4 and -106.3 deg
/// (+-25 and +-33, lags 28 s off) and this test fails; the joint holds, -35.085 [-35.406,
/// -34.765].
/// Either guard alone holds it: each ship's lag its sound line's
/// (`sine::estimate_out::combined_lag`), -35.055 [-35.379, -34.732]; the ships measured
/// again at the joint's lag (`traffic::joint::combine_relinearised`), -35.304 [-35.534,
/// -35.073]. Before both, the failed lines pulled the two ships' lags to +15.2 and -13.0
/// s and their valleys' tangents met at a tight wrong -7.94 [-8.03, -7.85], the third
/// ship left out as the outlier.
#[test]
fn two_ships_tonals_in_one_snapshot_bin_keep_their_own_bearings() {
    let shared = TRAFFIC.replace("frequency_hz = 255.0", "frequency_hz = 185.0");
    assert_ne!(shared, TRAFFIC);
    let bearing = sonorient::config::Config::default().bearing;
    let fs = 4096.0;
    assert!(shared.contains("sample_rate_hz = 4096.0"));
    let fft_len = bearing.fft_samples(fs);
    let bin = |f: f64| (f * fft_len as f64 / fs).round();
    assert_eq!((fft_len, bin(180.0), bin(185.0)), (512, 23.0, 23.0));
    let dir = common::scratch();
    let truth = simulate(dir.path(), &shared);
    let report = replay(dir.path(), truth["start_utc"].as_str().unwrap());
    let alpha = truth["orientation_deg"].as_f64().unwrap();
    let e = &report["estimate"];
    // Each ship's fit of the line near `tonal`: tied to that ship, its orientation.
    let fit_of = |mmsi: u64, tonal: f64| {
        let ship = e["ships"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["mmsi"].as_u64() == Some(mmsi))
            .unwrap_or_else(|| panic!("ship {mmsi} not in {e}"));
        let fits = ship["estimate"]["per_frequency"].as_array().unwrap();
        let fit = fits
            .iter()
            .find(|f| (f["frequency_hz"].as_f64().unwrap() - tonal).abs() < 2.5)
            .unwrap_or_else(|| panic!("no fit near {tonal} Hz for ship {mmsi}: {fits:?}"));
        fit["orientation_deg"].as_f64().unwrap()
    };
    let cargo = fit_of(261_000_101, 180.0);
    let tanker = fit_of(261_000_202, 185.0);
    eprintln!(
        "one bin: 180 Hz line {cargo:.3}, 185 Hz line {tanker:.3}; joint {} {}",
        e["orientation_deg"], e["ci95_deg"]
    );
    assert!((cargo - alpha).abs() < 0.15, "{cargo}");
    assert!((tanker - alpha).abs() < 0.15, "{tanker}");
    let (got, ci) = joint(e);
    assert_eq!(e["ships_used"], 3, "{e}");
    assert!((got - alpha).abs() < 0.2, "{got}");
    assert!(ci[0] <= alpha && alpha <= ci[1], "{ci:?}");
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

/// Four AIS ships, two passing in the first half, two in the second, and between them
/// the array turned by 3 degrees (`[array_turn]` at 250 s of 500). Their tonals are faint
/// (-33 dB a channel at 1 km) so that each pair is out of hearing (beyond some 1.7 km
/// going, 1.1 km coming: a line is confirmed in 3 of 4 periods but ends after 3 missed)
/// before the turn, or not yet in it: the lines end at 231 and 207 s and begin at 257 and
/// 281 s. 23 channels (the subarray alone), 4096 Hz: 16 s of CPU to simulate in the test
/// profile with the knots of `simulate` (42 s solved exactly).
const TURN: &str = r#"
seed = 21
start_utc = "2026-06-01T10:00:00Z"
duration_s = 500.0
sample_rate_hz = 4096.0
orientation_deg = -35.2
elevation_deg = 0.0
source_height_m = 40.0
clock_offset_s = 2.1
noise_rms = 0.01
fix_interval_s = 1.0
gps_noise_m = 1.0
tonals = []
# The GPS ship: silent, at anchor.
[ship]
speed_mps = 0.0
route_m = [[0.0, -4000.0]]
[array_turn]
at_s = 250.0
orientation_deg = -32.2

# Before: East-bound 250 m North of the array at 85 s, North-bound 350 m East at 90 s.
[[ais_ships]]
mmsi = 261000001
name = "EARLY EAST"
class = "a"
report_interval_s = 10.0
dimensions_m = [160.0, 40.0, 12.0, 20.0]
speed_mps = 12.0
route_m = [[-1048.0, 69.0], [5097.0, 1153.0]]
source_height_m = 40.0
position_noise_m = 5.0
[[ais_ships.tonals]]
frequency_hz = 380.0
snr_db_at_1km = -33.0

[[ais_ships]]
mmsi = 261000002
name = "EARLY NORTH"
class = "a"
report_interval_s = 6.0
dimensions_m = [200.0, 50.0, 15.0, 15.0]
speed_mps = 12.0
route_m = [[698.0, -895.0], [-1436.0, 4969.0]]
source_height_m = 40.0
position_noise_m = 5.0
[[ais_ships.tonals]]
frequency_hz = 450.0
snr_db_at_1km = -33.0

# After: West-bound 300 m South at 345 s, South-bound 250 m West at 340 s.
[[ais_ships]]
mmsi = 261000003
name = "LATE WEST"
class = "a"
report_interval_s = 10.0
dimensions_m = [160.0, 40.0, 12.0, 20.0]
speed_mps = 12.0
route_m = [[4077.0, 782.0], [-1951.0, -833.0]]
source_height_m = 40.0
position_noise_m = 5.0
[[ais_ships.tonals]]
frequency_hz = 540.0
snr_db_at_1km = -33.0

[[ais_ships]]
mmsi = 261000004
name = "LATE SOUTH"
class = "a"
report_interval_s = 6.0
dimensions_m = [200.0, 50.0, 15.0, 15.0]
speed_mps = 13.0
route_m = [[-1747.0, 4068.0], [565.0, -2284.0]]
source_height_m = 40.0
position_noise_m = 5.0
[[ais_ships.tonals]]
frequency_hz = 640.0
snr_db_at_1km = -33.0
"#;

/// `scenario` simulated and replayed with the default config on the 23 channels of the
/// subarray (the chain reads no other): the truth and the report.
fn simulate_and_replay_narrow(dir: &Path, scenario: &str) -> (Value, Value) {
    let config = dir.join("config.toml");
    let default = include_str!("../../config/default.toml");
    let narrow = default.replace("\nchannels = 32\n", "\nchannels = 23\n");
    assert_ne!(narrow, default);
    std::fs::write(&config, narrow).unwrap();
    let config = config.to_str().unwrap();
    let truth = simulate_with(dir, scenario, &["--config", config]);
    let report = replay_with(
        dir,
        truth["start_utc"].as_str().unwrap(),
        &["--config", config],
    );
    (truth, report)
}

/// The array turned by 3 degrees halfway through (issue 15 item 6): the turn is found
/// between the two pairs of passes, both estimates near their truths, and the estimate
/// published is the array's since, with an interval that holds.
///
/// Measured (with the knots of `simulate`): every line tied to its own ship; before
/// -35.196 (1 sigma 0.307), after -32.047 (0.224), chi-square 69; published -32.047, 95%
/// [-32.486, -31.609]. Over six seeds of the scene (21 to 26, knots of 16): the turn found
/// in all, before -0.355 to +0.095 off (seed 26's beyond the issue's 0.3, within its
/// interval), after -0.087 to +0.153, every published interval holding (+-0.40 to
/// +-0.50). Before the joint's fix of the lever arm's share (`traffic::joint`) they were
/// +-0.13 to +-0.18 and missed in two seeds (23 and 26).
#[test]
fn the_array_turned_halfway_is_found() {
    let dir = common::scratch();
    let (truth, report) = simulate_and_replay_narrow(dir.path(), TURN);
    let start_ns = truth["start_ns"].as_i64().unwrap();
    let lines = report["lines"].as_array().unwrap();
    for (mmsi, tonal) in [
        (261_000_001u64, 380.0),
        (261_000_002, 450.0),
        (261_000_003, 540.0),
        (261_000_004, 640.0),
    ] {
        let tied: Vec<f64> = lines
            .iter()
            .filter(|l| l["association"]["ship"].as_u64() == Some(mmsi))
            .map(|l| l["frequency_hz"].as_f64().unwrap())
            .collect();
        // Doppler-shifted by at most 13 m/s: within 6 Hz.
        assert!(
            !tied.is_empty() && tied.iter().all(|f| (f - tonal).abs() < 6.0),
            "{mmsi}: {lines:?}"
        );
    }
    let before = truth["orientation_deg"].as_f64().unwrap();
    let turn = &truth["scenario"]["array_turn"];
    let after = turn["orientation_deg"].as_f64().unwrap();
    let turn_ns = start_ns + (turn["at_s"].as_f64().unwrap() * 1e9) as i64;
    let e = &report["estimate"];
    let c = &e["change"];
    assert!(c.is_object(), "no change found: {e}");
    assert_eq!(
        (c["passes_before"].as_u64(), c["passes_after"].as_u64()),
        (Some(2), Some(2)),
        "{c}"
    );
    let got = |v: &Value| v.as_f64().unwrap();
    let (before_error, after_error) = (
        got(&c["orientation_before_deg"]) - before,
        got(&c["orientation_after_deg"]) - after,
    );
    // Issue 15: both within 0.3 deg.
    assert!(before_error.abs() < 0.3, "{c}");
    assert!(after_error.abs() < 0.3, "{c}");
    // The change lies between the last bearing before the turn and the first after it.
    let (after_ns, before_ns) = (c["after_ns"].as_i64(), c["before_ns"].as_i64());
    assert!(
        after_ns.is_some_and(|t| t < turn_ns) && before_ns.is_some_and(|t| turn_ns <= t),
        "{c}"
    );
    let alpha = got(&e["orientation_deg"]);
    let ci = [got(&e["ci95_deg"][0]), got(&e["ci95_deg"][1])];
    assert!((alpha - after).abs() < 0.3, "{e}");
    assert!(ci[0] <= after && after <= ci[1], "{ci:?}");
    assert!(ci[1] - ci[0] < 1.2, "{ci:?}");
    assert_eq!(e["ships_used"], 2, "{e}");
}

/// The turn scene with every tonal 10 dB louder (-23 dB a channel at 1 km): each ship is
/// heard for most of the 500 s, across the turn, so that each ship's one fit mixes both
/// orientations. The change found between the fits has sides that overlap in time; the
/// fits are cut where the turn leaves each side agreeing best (`traffic::cut`), both
/// estimates within 0.3 deg (issue 15), the estimate published the array's since.
///
/// Measured (knots of 16): the fits cut at 226.6 s (the turn at 250 s); before -35.146 (1
/// sigma 0.172), after -32.182 (0.163), 4 passes a side; published -32.182, 95% [-32.502,
/// -31.862]. Not cut, the split of the whole fits gave before -34.704 (+0.496, 1 sigma
/// 0.415) and after -32.120. Over seeds 21-26: before -0.275 to +0.054, published after
/// -0.235 to +0.101, every published interval holding (+-0.28 to +-0.51).
#[test]
fn a_turn_while_the_ships_are_heard_is_found_inside_their_fits() {
    let loud = TURN.replace("snr_db_at_1km = -33.0", "snr_db_at_1km = -23.0");
    assert_eq!(loud.matches("snr_db_at_1km = -23.0").count(), 4);
    let dir = common::scratch();
    let (truth, report) = simulate_and_replay_narrow(dir.path(), &loud);
    let got = |v: &Value| v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
    let before = got(&truth["orientation_deg"]);
    let turn = &truth["scenario"]["array_turn"];
    let after = got(&turn["orientation_deg"]);
    let turn_ns = truth["start_ns"].as_i64().unwrap() + (got(&turn["at_s"]) * 1e9) as i64;
    assert!(
        report["traffic"]["turn_searches"].as_u64() >= Some(1),
        "{}",
        report["traffic"]
    );
    let e = &report["estimate"];
    let c = &e["change"];
    assert!(c.is_object(), "no change found: {e}");
    assert!(
        (got(&c["orientation_before_deg"]) - before).abs() < 0.3,
        "{c}"
    );
    assert!(
        (got(&c["orientation_after_deg"]) - after).abs() < 0.3,
        "{c}"
    );
    // Cut within a minute of the turn (measured 23 s early): the side after starts there.
    let cut_ns = c["before_ns"].as_i64().unwrap();
    assert!((cut_ns - turn_ns).abs() < 60_000_000_000, "{c}");
    let (alpha, ci) = joint(e);
    assert!((alpha - after).abs() < 0.3, "{e}");
    assert!(ci[0] <= after && after <= ci[1], "{ci:?}");
    assert!(ci[1] - ci[0] < 1.0, "{ci:?}");
}
