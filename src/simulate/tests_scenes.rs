//! The scene features of issue 12 item 5 against geometry computed here: a source at a
//! fixed height (explicit 3-D distances per sensor), interferers adding their samples, the
//! lever arm moving the source and not the fixes, fix rates and clock offsets of either
//! sign, and their validation.

use std::f64::consts::TAU;

use super::tests::{
    amplitude_at_1km, emission_by_bisection, invalid_key, short_scenario, small_config,
};
use super::*;

/// Interleaved samples of a whole run, generated in memory.
fn samples(config: &Config, s: &Scenario) -> (Vec<f32>, Truth, Vec<TrackFix>) {
    let mut run = ScenarioRun::new(config, s).expect("the scenario runs");
    let mut x = vec![0f32; run.samples as usize * run.channels];
    run.fill(0, &mut x);
    (x, run.truth(), run.fixes.clone())
}

/// Distance from [east, north, up] to the sensor `along_m` metres along the axis of
/// orientation `alpha_deg` (in the plane up = 0).
fn distance(p: [f64; 3], along_m: f64, alpha_deg: f64) -> f64 {
    let (u, v) = (alpha_deg.to_radians().sin(), alpha_deg.to_radians().cos());
    let (dx, dy) = (p[0] - along_m * u, p[1] - along_m * v);
    (dx * dx + dy * dy + p[2] * p[2]).sqrt()
}

/// Every checked sample of the 6 channels of `x` (interleaved) is the sum over `tonals` of
/// the wave from `source`, to 1e-4 of the tonals' amplitude there.
fn assert_samples_from(
    x: &[f32],
    source: impl Fn(f64) -> [f64; 3] + Copy,
    tonals: &[(f64, f64, f64)],
    s: &Scenario,
) {
    for ch in 0..6 {
        for k in SAMPLES_CHECKED {
            let (expected, scale) = expected_sample(source, tonals, s, ch, k);
            let got = f64::from(x[k * 6 + ch]);
            assert!(
                (got - expected).abs() < 1e-4 * scale,
                "channel {ch} sample {k}: {got} vs {expected}"
            );
        }
    }
}

/// The sum of `tonals` (amplitudes at 1 km, frequencies, phases) emitted by a source at
/// `source(t)` heard by channel `ch` (small config: along = ch - 1) at sample `k`.
fn expected_sample(
    source: impl Fn(f64) -> [f64; 3],
    tonals: &[(f64, f64, f64)],
    s: &Scenario,
    ch: usize,
    k: usize,
) -> (f64, f64) {
    let along = ch as f64 - 1.0;
    let range = |t: f64| distance(source(t), along, s.orientation_deg);
    let arrival = k as f64 / s.sample_rate_hz - s.clock_offset_s;
    let t_e = emission_by_bisection(range, arrival, 1480.0);
    let spreading = 1000.0 / range(t_e);
    let value = tonals
        .iter()
        .map(|&(a, f, phase)| a * spreading * (TAU * f * t_e + phase).cos())
        .sum();
    let scale = tonals.iter().map(|t| t.0).sum::<f64>() * spreading;
    (value, scale)
}

/// A quiet 2 s run on a 10 m/s eastward leg along y = 400 m, acquisition 1.3 s behind GPS.
fn quiet_moving_scenario() -> Scenario {
    let mut s = short_scenario();
    s.orientation_deg = 52.0;
    s.clock_offset_s = -1.3;
    s.noise_rms = 1e-7;
    s.ship.speed_mps = 10.0;
    s.ship.route_m = vec![[-300.0, 400.0], [700.0, 400.0]];
    s.tonals = vec![
        Tonal {
            frequency_hz: 310.0,
            snr_db_at_1km: 160.0,
        },
        Tonal {
            frequency_hz: 555.0,
            snr_db_at_1km: 150.0,
        },
    ];
    s
}

fn ship_tonals(s: &Scenario, phases: &[f64]) -> Vec<(f64, f64, f64)> {
    (0..s.tonals.len())
        .map(|i| (amplitude_at_1km(s, i), s.tonals[i].frequency_hz, phases[i]))
        .collect()
}

const SAMPLES_CHECKED: [usize; 5] = [0, 7, 3000, 6100, 8191];

#[test]
fn fixed_height_source_matches_explicit_3d_distances_per_sensor() {
    let config = small_config();
    let mut s = quiet_moving_scenario();
    s.elevation_deg = 0.0;
    s.source_height_m = Some(150.0);
    let (x, truth, _) = samples(&config, &s);
    let tonals = ship_tonals(&s, &truth.tonal_phases_rad);
    // The antenna 10 m/s east from (-300, 400), the source 150 m above the array's plane.
    let source = |t: f64| [-300.0 + 10.0 * t.clamp(0.0, 100.0), 400.0, 150.0];
    assert_samples_from(&x, source, &tonals, &s);
}

#[test]
fn interferers_fixed_and_moving_add_their_samples() {
    let config = small_config();
    let alone = quiet_moving_scenario();
    let mut s = alone.clone();
    s.interferers = vec![
        // Fixed, 2 km off, at a height of 20 m.
        Interferer {
            speed_mps: 0.0,
            route_m: vec![[1500.0, -1300.0]],
            elevation_deg: 0.0,
            source_height_m: Some(20.0),
            tonals: vec![Tonal {
                frequency_hz: 444.0,
                snr_db_at_1km: 165.0,
            }],
        },
        // Moving north at 6 m/s, held at 5 deg of elevation.
        Interferer {
            speed_mps: 6.0,
            route_m: vec![[-800.0, -500.0], [-800.0, 1500.0]],
            elevation_deg: 5.0,
            source_height_m: None,
            tonals: vec![Tonal {
                frequency_hz: 555.0,
                snr_db_at_1km: 158.0,
            }],
        },
    ];
    let (x0, truth0, fixes0) = samples(&config, &alone);
    let (x, truth, fixes) = samples(&config, &s);
    // The ship's phases and fixes are those of the run without interferers.
    assert_eq!(truth.tonal_phases_rad, truth0.tonal_phases_rad);
    assert_eq!(fixes, fixes0);
    assert_eq!(truth.interferer_phases_rad.len(), 2);
    let amplitude = |snr: f64| std::f64::consts::SQRT_2 * s.noise_rms * 10f64.powf(snr / 20.0);
    let p = &truth.interferer_phases_rad;
    let fixed = [(amplitude(165.0), 444.0, p[0][0])];
    let moving = [(amplitude(158.0), 555.0, p[1][0])];
    let tan5 = 5f64.to_radians().tan();
    let moving_at = |t: f64| {
        let (e, n) = (-800.0, -500.0 + 6.0 * t.clamp(0.0, 2000.0 / 6.0));
        [e, n, (e * e + n * n as f64).sqrt() * tan5]
    };
    for ch in 0..6 {
        for k in SAMPLES_CHECKED {
            let (a, sa) = expected_sample(|_| [1500.0, -1300.0, 20.0], &fixed, &s, ch, k);
            let (b, sb) = expected_sample(moving_at, &moving, &s, ch, k);
            let got = f64::from(x[k * 6 + ch]) - f64::from(x0[k * 6 + ch]);
            let scale = sa + sb + f64::from(x0[k * 6 + ch]).abs();
            assert!(
                (got - a - b).abs() < 1e-4 * scale,
                "channel {ch} sample {k}: {got} vs {a} + {b}"
            );
        }
    }
}

#[test]
fn the_lever_arm_moves_the_source_not_the_fixes() {
    let config = small_config();
    let antenna = quiet_moving_scenario();
    let mut s = antenna.clone();
    // 30 m forward, 10 m to port; heading east: forward = east, starboard = south.
    s.ship.source_offset_m = [30.0, -10.0];
    let (_, _, fixes0) = samples(&config, &antenna);
    let (x, truth, fixes) = samples(&config, &s);
    assert_eq!(fixes, fixes0, "the fixes are the antenna's");
    assert!(!fixes.is_empty());
    let tonals = ship_tonals(&s, &truth.tonal_phases_rad);
    // Held at the scenario's 12.6 deg of elevation from the source's own range.
    let tan = 12.6f64.to_radians().tan();
    let source = |t: f64| {
        let e = -300.0 + 10.0 * t.clamp(0.0, 100.0) + 30.0;
        [e, 410.0, e.hypot(410.0) * tan]
    };
    assert_samples_from(&x, source, &tonals, &s);
}

#[test]
fn fix_rates_and_clock_offsets_of_either_sign() {
    let config = small_config();
    for (interval, offset) in [(0.2, -20.0), (0.2, 20.0), (5.0, -7.3), (5.0, 2.4)] {
        let mut s = short_scenario();
        s.duration_s = 30.0;
        s.sample_rate_hz = 2048.0;
        s.fix_interval_s = interval;
        s.clock_offset_s = offset;
        let run = ScenarioRun::new(&config, &s).expect("runs");
        // The fixes cover the GPS span of the recording: [-offset, 30 - 1/fs - offset].
        let gps = |f: &TrackFix| (f.fix.timestamp_ns - START_NS) as f64 / 1e9;
        let (first, last) = (gps(&run.fixes[0]), gps(run.fixes.last().unwrap()));
        assert!(
            first >= -offset - 1e-9 && first < -offset + interval,
            "{first}"
        );
        let end = 30.0 - 1.0 / 2048.0 - offset;
        assert!(last <= end + 1e-9 && last > end - interval, "{last}");
        for w in run.fixes.windows(2) {
            assert!((gps(&w[1]) - gps(&w[0]) - interval).abs() < 1e-6);
        }
        let expected = (30.0 / interval).round() as usize;
        assert!(
            run.fixes.len().abs_diff(expected) <= 1,
            "{}",
            run.fixes.len()
        );
    }
}

/// 2026-06-01T10:00:00Z as Unix ns.
const START_NS: i64 = (20_605 * 86_400 + 10 * 3600) * 1_000_000_000;

#[test]
fn scene_keys_are_validated_by_name() {
    let mut s = short_scenario();
    s.source_height_m = Some(40.0);
    let e = s.validate("t").unwrap_err();
    assert_eq!(
        invalid_key(&e),
        "source_height_m",
        "elevation_deg is 12.6: {e}"
    );
    s.elevation_deg = 0.0;
    s.validate("t").expect("a height with elevation 0");
    s.source_height_m = Some(f64::NAN);
    assert_eq!(
        invalid_key(&s.validate("t").unwrap_err()),
        "source_height_m"
    );

    let mut s = short_scenario();
    s.ship.source_offset_m = [20.0, 0.0];
    s.validate("t").expect("a lever arm on a route");
    s.ship.route_m = vec![[100.0, 100.0]];
    let e = s.validate("t").unwrap_err();
    assert_eq!(invalid_key(&e), "ship.source_offset_m");
    s.ship.route_m = vec![[100.0, 100.0], [200.0, 100.0]];
    s.ship.source_offset_m = [f64::INFINITY, 0.0];
    assert_eq!(
        invalid_key(&s.validate("t").unwrap_err()),
        "ship.source_offset_m[0]"
    );

    let mut s = short_scenario();
    s.interferers = vec![Interferer {
        speed_mps: 3.0,
        route_m: vec![],
        elevation_deg: 0.0,
        source_height_m: None,
        tonals: vec![],
    }];
    assert_eq!(
        invalid_key(&s.validate("t").unwrap_err()),
        "interferers[0].route_m"
    );
    s.interferers[0].route_m = vec![[0.0, 3000.0]];
    assert_eq!(
        invalid_key(&s.validate("t").unwrap_err()),
        "interferers[0].tonals"
    );
    s.interferers[0].tonals = vec![Tonal {
        frequency_hz: 5000.0,
        snr_db_at_1km: 0.0,
    }];
    let e = s.validate("t").unwrap_err();
    assert_eq!(invalid_key(&e), "interferers[0].tonals[0].frequency_hz");

    // TOML: the new keys parse, unknown keys in an interferer are refused.
    let toml = format!(
        "{DEFAULT_SCENARIO_TOML}\n[[interferers]]\nspeed_mps = 0.0\nroute_m = [[0.0, 2000.0]]\n\
         source_height_m = 10.0\n[[interferers.tonals]]\nfrequency_hz = 666.0\n\
         snr_db_at_1km = 3.0\n"
    )
    .replace(
        "elevation_deg = 12.6",
        "elevation_deg = 0.0\nsource_height_m = 60.0",
    )
    .replace(
        "speed_mps = 7.0",
        "speed_mps = 7.0\nsource_offset_m = [25.0, 0.0]",
    );
    let s = Scenario::from_toml_str(&toml, "t.toml").expect("parses");
    assert_eq!(s.source_height_m, Some(60.0));
    assert_eq!(s.ship.source_offset_m, [25.0, 0.0]);
    assert_eq!(s.interferers[0].source_height_m, Some(10.0));
    let bad = toml.replace("source_height_m = 10.0", "height = 10.0");
    let e = Scenario::from_toml_str(&bad, "t.toml").unwrap_err();
    assert!(e.to_string().contains("height"), "{e}");
}
