//! The traffic estimator on bearing-level runs (the project's bearing simulator, one per
//! ship) with line frequencies from solved emission times: the time-domain runs are in
//! tests/integration/traffic.rs.

use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::base::geo::EnuFrame;
use crate::ships::heard::heard_hz;
use crate::ships::velocity_from_sog_cog;
use crate::simulate::bearing_level::{simulate_bearings, BearingRun, BearingScenario, T0_NS};

pub(super) const TRUE_ALPHA: f64 = -35.2;
const CLOCK_S: f64 = 2.1;
const HEIGHT_M: f64 = 40.0;
const C: f64 = 1480.0;

/// A ship of the test: straight route, lever arm from its dimensions, its lines.
pub(super) struct TestShip {
    pub(super) mmsi: Option<u32>,
    pub(super) from: [f64; 2],
    pub(super) to: [f64; 2],
    pub(super) speed_mps: f64,
    pub(super) dimensions_m: [f64; 4],
    pub(super) lines: Vec<(u32, f64)>,
}

impl TestShip {
    fn heading(&self) -> [f64; 2] {
        let d = [self.to[0] - self.from[0], self.to[1] - self.from[1]];
        let l = d[0].hypot(d[1]);
        [d[0] / l, d[1] / l]
    }

    fn arm(&self) -> [f64; 2] {
        let [_, b, c, d] = self.dimensions_m;
        [-b, 0.5 * (d - c)]
    }

    /// The propeller at GPS time t.
    fn source(&self, t: f64) -> [f64; 2] {
        let h = self.heading();
        let [f, s] = self.arm();
        let along = self.speed_mps * t;
        [
            self.from[0] + along * h[0] + f * h[0] + s * h[1],
            self.from[1] + along * h[1] + f * h[1] - s * h[0],
        ]
    }

    fn run(&self, config: &Config, seed: u64, duration_s: f64, alpha_deg: f64) -> BearingRun {
        let mut c = config.clone();
        c.bearing.frequencies_hz = self.lines.iter().map(|l| l.1).collect::<Vec<f64>>().into();
        let length = (self.to[0] - self.from[0]).hypot(self.to[1] - self.from[1]);
        assert!(
            length >= self.speed_mps * duration_s,
            "the route outlasts the run"
        );
        simulate_bearings(
            &c,
            &BearingScenario {
                seed,
                orientation_deg: alpha_deg,
                source_height_m: Some(HEIGHT_M),
                clock_offset_s: CLOCK_S,
                duration_s,
                fix_interval_s: 10.0,
                gps_noise_m: 5.0,
                speed_mps: self.speed_mps,
                route_m: vec![self.from, self.to],
                source_offset_m: self.arm(),
                snr_db_at_1km: 10.0,
                // As the line chain steers.
                steered_at_heard_frequency: true,
                ..BearingScenario::default()
            },
        )
    }
}

/// Every input of a run, in time order: (acquisition-clock ns, what).
pub(super) enum Input {
    Report(u32, Fix, [f64; 2]),
    Bearing(u32, Bearing),
    Heard(u32, f64),
}

/// The inputs of `ships`, each passing from `start_s` (acquisition seconds after T0) for
/// `duration_s` with the array at `alpha_deg`: AIS reports every 10 s with SOG and COG,
/// bearings every update, each line's frequency every 8 s.
pub(super) fn inputs(
    config: &Config,
    passes: &[(&TestShip, f64, f64)],
    duration_s: f64,
) -> Vec<(i64, Input)> {
    inputs_seeded(config, passes, duration_s, 0)
}

/// [`inputs`] with the bearing simulator's seeds moved by `seed`.
pub(super) fn inputs_seeded(
    config: &Config,
    passes: &[(&TestShip, f64, f64)],
    duration_s: f64,
    seed: u64,
) -> Vec<(i64, Input)> {
    inputs_turned(config, passes, duration_s, seed, None)
}

/// [`inputs_seeded`] with the array turned to `turn.1` degrees at `turn.0` acquisition
/// seconds after T0: each bearing from then on from the same run (its noise and all)
/// with the array at `turn.1`.
pub(super) fn inputs_turned(
    config: &Config,
    passes: &[(&TestShip, f64, f64)],
    duration_s: f64,
    seed: u64,
    turn: Option<(f64, f64)>,
) -> Vec<(i64, Input)> {
    let frame = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    let line_noise = Normal::new(0.0, 0.02).unwrap();
    let mut inputs: Vec<(i64, Input)> = Vec::new();
    for (k, &(ship, start_s, alpha)) in passes.iter().enumerate() {
        let shift = (start_s * 1e9) as i64;
        let run = ship.run(config, seed + 10 + k as u64, duration_s, alpha);
        let turned = turn.map(|(at_s, to)| {
            let at_ns = T0_NS + ((at_s - start_s) * 1e9) as i64;
            (
                at_ns,
                ship.run(config, seed + 10 + k as u64, duration_s, to),
            )
        });
        if let Some(mmsi) = ship.mmsi {
            let h = ship.heading();
            let sog = (ship.speed_mps * 3600.0 / 1852.0 * 10.0).round() / 10.0;
            let cog = (h[0].atan2(h[1]).to_degrees().rem_euclid(360.0) * 10.0).round() / 10.0;
            for f in &run.fixes {
                let (lat, lon, _) = frame.to_geodetic(f.x_m, f.y_m, 0.0);
                let fix = Fix {
                    timestamp_ns: f.timestamp_ns + shift,
                    latitude_deg: lat,
                    longitude_deg: lon,
                    quality: 1,
                    hdop: f32::NAN,
                    source_id: mmsi,
                };
                // Received when it is sent: at GPS time, the acquisition clock 2.1 s on.
                let at = fix.timestamp_ns + (CLOCK_S * 1e9) as i64;
                inputs.push((
                    at,
                    Input::Report(mmsi, fix, velocity_from_sog_cog(sog, cog)),
                ));
            }
        }
        let bearings = match &turned {
            None => run.bearings.clone(),
            Some((at_ns, after)) => {
                let before = run.bearings.iter().filter(|b| b.timestamp_ns < *at_ns);
                let since = after.bearings.iter().filter(|b| b.timestamp_ns >= *at_ns);
                before.chain(since).copied().collect()
            }
        };
        for b in &bearings {
            let (line, _) = ship.lines.iter().find(|l| l.1 == b.frequency_hz).unwrap();
            let mut b = *b;
            b.timestamp_ns += shift;
            inputs.push((b.timestamp_ns, Input::Bearing(*line, b)));
        }
        for j in 1..(duration_s / 8.0) as i64 {
            let t_acq = 8.0 * j as f64;
            for &(line, f0) in &ship.lines {
                let source = |t: f64| ship.source(t);
                let f = heard_hz(&source, HEIGHT_M, t_acq - CLOCK_S, f0, C);
                let at = T0_NS + shift + (t_acq * 1e9) as i64;
                inputs.push((at, Input::Heard(line, f + line_noise.sample(&mut rng))));
            }
        }
    }
    inputs.sort_by_key(|i| i.0);
    inputs
}

/// Feeds `inputs` to a new estimator (the ships' dimensions as their static reports).
pub(super) fn feed(
    config: &Config,
    ships: &[&TestShip],
    inputs: &[(i64, Input)],
) -> TrafficEstimator {
    let mut estimator = TrafficEstimator::from_config(config).unwrap();
    feed_more(&mut estimator, &mut Default::default(), ships, inputs);
    estimator
}

/// Each line's frequencies heard so far, as [`feed_more`] keeps them.
pub(super) type Histories = std::collections::BTreeMap<u32, Vec<(i64, f64)>>;

/// Feeds `inputs` to `estimator`, going on from where `histories` left off (a run fed in
/// steps, estimated between).
pub(super) fn feed_more(
    estimator: &mut TrafficEstimator,
    histories: &mut Histories,
    ships: &[&TestShip],
    inputs: &[(i64, Input)],
) {
    for (at, input) in inputs {
        match input {
            Input::Report(mmsi, fix, v) => {
                if !estimator
                    .fleet()
                    .ship(*mmsi)
                    .is_some_and(|s| s.dimensions_m.is_some())
                {
                    let ship = ships.iter().find(|s| s.mmsi == Some(*mmsi)).unwrap();
                    estimator.add_static(*mmsi, None, Some(ship.dimensions_m));
                }
                assert!(estimator.add_report(ShipClass::A, fix, Some(*v)));
            }
            Input::Heard(line, f) => histories.entry(*line).or_default().push((*at, *f)),
            Input::Bearing(line, b) => {
                let history = histories.get(line).map_or(&[][..], Vec::as_slice);
                estimator.add_line_bearing(*line, b, history);
            }
        }
    }
}

pub(super) fn config() -> Config {
    let mut config = Config::default();
    config.array.sound_speed_mps = C;
    config
}

/// A cargo ship West to East 700 m North, lines 1 and 2 at 180 and 360 Hz.
pub(super) fn cargo_ship() -> TestShip {
    TestShip {
        mmsi: Some(261_000_101),
        from: [-1500.0, 700.0],
        to: [1700.0, 800.0],
        speed_mps: 6.0,
        dimensions_m: [160.0, 40.0, 12.0, 20.0],
        lines: vec![(1, 180.0), (2, 360.0)],
    }
}

/// A tanker from the South-East to the North-West, line 3 at 255 Hz.
pub(super) fn tanker() -> TestShip {
    TestShip {
        mmsi: Some(261_000_202),
        from: [1500.0, -1600.0],
        to: [-900.0, 1400.0],
        speed_mps: 7.0,
        dimensions_m: [200.0, 50.0, 15.0, 15.0],
        lines: vec![(3, 255.0)],
    }
}

/// A boat without AIS from the East to the West 1.5-1.9 km North, one line (`line`:
/// its number and frequency).
pub(super) fn boat_without_ais(line: (u32, f64)) -> TestShip {
    TestShip {
        mmsi: None,
        from: [2400.0, 1500.0],
        to: [-2400.0, 1900.0],
        speed_mps: 5.0,
        dimensions_m: [20.0, 8.0, 3.0, 3.0],
        lines: vec![line],
    }
}

/// Two ships with AIS on straight courses (one with two lines) and one without: each
/// AIS line is tied to its ship by its Doppler, the silent ship's line to none; the two
/// straight passes, neither of which fixes the orientation alone, give it together.
#[test]
fn two_straight_passes_and_a_ship_without_ais() {
    let config = config();
    let duration = 480.0;
    let ships = [cargo_ship(), tanker(), boat_without_ais((4, 420.0))];
    let passes: Vec<(&TestShip, f64, f64)> = ships.iter().map(|s| (s, 0.0, TRUE_ALPHA)).collect();
    let all: Vec<&TestShip> = ships.iter().collect();
    let mut estimator = feed(&config, &all, &inputs(&config, &passes, duration));
    let associations: Vec<(u32, Association)> =
        estimator.associations().map(|(l, _, a)| (l, a)).collect();
    assert_eq!(
        associations,
        [
            (1, Association::Ship(261_000_101)),
            (2, Association::Ship(261_000_101)),
            (3, Association::Ship(261_000_202)),
            (4, Association::NoShip),
        ]
    );
    let stats = *estimator.stats();
    // Net of a tie undone on a later try (measured: none; one before the association
    // allowed for a line heard before its ship's first report).
    let net = stats.lines_associated - stats.lines_detached;
    assert_eq!((stats.lines, net, stats.lines_without_ship), (4, 3, 1));
    assert!(stats.lines_detached <= 1, "{stats:?}");
    let e = estimator.estimate().unwrap();
    let error = e.orientation_deg - TRUE_ALPHA;
    let half = 0.5 * (e.ci95_deg[1] - e.ci95_deg[0]);

    // Measured: error -0.060 deg, +-0.260; lag 2.20 +- 1.79 s (the lever arm's forward
    // error moves each valley along the lag). Each ship alone: +-0.36 and +-0.37 (its lag
    // open to +-1.1 and +-0.9 s).
    assert_eq!(e.ships_used, 2);
    assert!(error.abs() < 0.1, "{error}");
    assert!(error.abs() <= half, "the interval +-{half} misses {error}");
    for ship in &e.ships {
        let [lo, hi] = ship.estimate.ci95_deg.unwrap();
        assert!(
            0.5 * (hi - lo) > 0.3,
            "{} alone: +-{}",
            ship.mmsi,
            0.5 * (hi - lo)
        );
    }
    // Together, better than either alone: the one clock offset they share (+-0.081 with
    // the lever arm's lag taken as known along the valleys, `joint`).
    assert!(half < 0.3, "{half}");
    // Measured 0.10 off, +-1.79: within 0.5 s, and within its interval.
    let lag_error = (e.lag_s - CLOCK_S).abs();
    assert!(lag_error < 0.5 && lag_error < e.lag_ci95_s, "{e:?}");
}

/// Four ships pass one after another (two courses, each twice) and the array turns by 3
/// degrees between the second and the third: the change is found between them, with both
/// estimates near their truths; the estimate published is the array's since.
#[test]
fn a_turn_of_the_array_between_passes_is_detected() {
    let config = config();
    let duration = 480.0;
    let course = |mmsi: u32, first_line: u32, east: bool| TestShip {
        mmsi: Some(mmsi),
        from: if east {
            [-1500.0, 700.0]
        } else {
            [1500.0, -1600.0]
        },
        to: if east {
            [1700.0, 800.0]
        } else {
            [-900.0, 1400.0]
        },
        speed_mps: if east { 6.0 } else { 7.0 },
        dimensions_m: [160.0, 40.0, 12.0, 20.0],
        lines: vec![(first_line, 180.0 + 7.0 * first_line as f64)],
    };
    let ships = [
        course(261_000_001, 1, true),
        course(261_000_002, 2, false),
        course(261_000_003, 3, true),
        course(261_000_004, 4, false),
    ];
    let turned = TRUE_ALPHA + 3.0;
    let passes: Vec<(&TestShip, f64, f64)> = ships
        .iter()
        .enumerate()
        .map(|(k, s)| (s, 600.0 * k as f64, if k < 2 { TRUE_ALPHA } else { turned }))
        .collect();
    let all: Vec<&TestShip> = ships.iter().collect();
    let mut estimator = feed(&config, &all, &inputs(&config, &passes, duration));
    let e = estimator.estimate().unwrap();
    let stats = *estimator.stats();
    // The first three passes have ended (300 s without a bearing); the fourth goes on.
    assert_eq!((stats.passes, e.passes, e.ships.len()), (3, 3, 1));
    let c = e.change.expect("a change");
    assert_eq!((c.passes_before, c.passes_after), (2, 2));
    // Measured: -35.222 +- 0.148 and -32.326 +- 0.151 (1 sigma), chi-square 188 (with
    // the lever arm's lag taken as known along the valleys: +-0.046 and +-0.047).
    assert!((c.orientation_before_deg - TRUE_ALPHA).abs() < 0.3, "{c:?}");
    assert!((c.orientation_after_deg - turned).abs() < 0.3, "{c:?}");
    // Between the end of the second pass and the start of the third.
    let t0 = T0_NS + (600.0e9) as i64;
    assert!(
        c.after_ns > t0 && c.after_ns <= t0 + 480_000_000_000,
        "{c:?}"
    );
    assert!(c.before_ns >= t0 + 600_000_000_000, "{c:?}");
    assert!(
        (e.orientation_deg - turned).abs() < 0.3,
        "{}",
        e.orientation_deg
    );
    assert!(
        e.ci95_deg[0] <= turned && turned <= e.ci95_deg[1],
        "{:?}",
        e.ci95_deg
    );
}
