//! Ships of opportunity in the simulator: the AIS log read back by the project's reader
//! (pyais checks the encoder in tests/integration/ais_pyais.rs), and the array's turn.

use super::*;
use crate::base::geo::EnuFrame;
use crate::formats::ais::{read_ais_file, AisClass, TimeFrom};
use crate::ships::velocity_from_sog_cog;

/// The shipped traffic scenario cut to 120 s on a 24-channel array.
fn short_traffic() -> (Config, Scenario) {
    let mut config = Config::default();
    config.array.channels = 24;
    let text = include_str!("../../config/scenarios/traffic.toml");
    let mut scenario = Scenario::from_toml_str(text, "traffic.toml").unwrap();
    scenario.duration_s = 120.0;
    (config, scenario)
}

/// Every planned report is in ais.nmea, at its whole UTC second, near its ship's route
/// (5 m noise), with the SOG and COG of the route; the static reports give the
/// dimensions the propeller was placed from.
#[test]
fn the_ais_log_holds_every_report_where_the_ship_was() {
    let (config, scenario) = short_traffic();
    let dir = tempfile::tempdir().unwrap();
    // The log is the subject, not the samples: the evaluation's knots for speed.
    let summary = simulate_with_knots(
        &config,
        &scenario,
        dir.path(),
        SampleFormat::Float32,
        EVALUATION_KNOT_SAMPLES,
        &mut |_, _| {},
    )
    .unwrap();
    let log = read_ais_file(summary.ais_path.as_ref().unwrap()).unwrap();
    let s = log.stats;
    // 120 s: every 10 s, every 6 s, every 30 s (one phase each), to within one report.
    assert_eq!(log.positions.len(), summary.truth.ais_reports);
    assert!(
        (12 + 20 + 4..=12 + 20 + 4 + 3).contains(&log.positions.len()),
        "{s:?}"
    );
    assert_eq!(
        (s.bad_checksum, s.garbage, s.untimed, s.incomplete),
        (0, 0, 0, 0)
    );
    let frame = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    for p in &log.positions {
        let ship = scenario
            .ais_ships
            .iter()
            .find(|a| a.mmsi == p.mmsi)
            .unwrap();
        assert_eq!(p.timestamp_ns.rem_euclid(1_000_000_000), 0);
        assert_eq!(p.time_from, TimeFrom::ReportSecond);
        assert!((0..1_000_000_000).contains(&(p.receive_ns - p.timestamp_ns)));
        let expected = match ship.class {
            AisShipClass::A => AisClass::A,
            AisShipClass::B => AisClass::B,
        };
        assert_eq!(p.class, expected);
        let t = (p.timestamp_ns - summary.truth.start_ns) as f64 * 1e-9;
        let [x, y, _] = frame.to_enu(p.latitude_deg, p.longitude_deg, 0.0);
        let truth = super::route::Route::new(&ship.route_m, ship.speed_mps).position(t);
        let off = (x - truth[0]).hypot(y - truth[1]);
        assert!(
            off < 5.0 * ship.position_noise_m,
            "{} at {t}: {off} m",
            p.mmsi
        );
        // Before GPS time 0 the ship is held at its first waypoint (the acquisition
        // clock runs 2.1 s ahead): stopped, no course.
        let (Some(sog), Some(cog)) = (p.sog_knots, p.cog_deg) else {
            assert!(t <= 0.0 && p.sog_knots == Some(0.0), "no SOG or COG: {p:?}");
            continue;
        };
        let v = velocity_from_sog_cog(sog, cog);
        assert!((v[0].hypot(v[1]) - ship.speed_mps).abs() < 0.03, "{v:?}");
    }
    for ship in &scenario.ais_ships {
        let dims = log
            .statics
            .iter()
            .filter(|st| st.mmsi == ship.mmsi)
            .find_map(|st| st.dimensions_m);
        assert_eq!(dims, Some(ship.dimensions_m), "{}", ship.mmsi);
        let name = log
            .statics
            .iter()
            .filter(|st| st.mmsi == ship.mmsi)
            .find_map(|st| st.name.clone());
        assert_eq!(name.as_deref(), Some(ship.name.as_str()));
    }
}

/// A turn of the array: before it, the samples are those of the unturned run; after it,
/// not (the same seeds, the axis moved).
#[test]
fn the_array_turns_at_its_time() {
    let (config, mut scenario) = short_traffic();
    scenario.duration_s = 4.0;
    // No noise: what differs after the turn is the geometry alone.
    scenario.noise_rms = 1e-12;
    let mut turned = scenario.clone();
    turned.array_turn = Some(ArrayTurn {
        at_s: 2.0,
        orientation_deg: scenario.orientation_deg + 3.0,
    });
    let sample = |s: &Scenario| {
        let mut run = ScenarioRun::new(&config, s).unwrap();
        let mut out = vec![0f32; 4 * 4096 * config.array.channels];
        run.fill(0, &mut out[..3 * 4096 * 24]);
        run.fill(3 * 4096, &mut out[3 * 4096 * 24..]);
        out
    };
    let (a, b) = (sample(&scenario), sample(&turned));
    let turn = 2 * 4096 * 24;
    assert_eq!(a[..turn], b[..turn]);
    let differ = a[turn..]
        .iter()
        .zip(&b[turn..])
        .filter(|(x, y)| x != y)
        .count();
    assert!(differ > (a.len() - turn) * 9 / 10, "{differ}");
    let mut bad = turned.clone();
    bad.array_turn.as_mut().unwrap().at_s = 5.0;
    let err = bad.validate("t").unwrap_err().to_string();
    assert!(err.contains("array_turn.at_s"), "{err}");
}
