//! The traffic workload's scene (issue 15 item 7): five ships with AIS pass the array at
//! once, four tonals each, twenty lines in all, on the reference array (64 channels at
//! 8192 Hz). One definition gives both the time-domain scenario (`sonorient bench
//! --traffic`) and the bearing-level inputs of the traffic estimator's criterion bench.
//!
//! The twenty frequencies are 130 + 30 k Hz (k = 0..19, inside `bearing.band_hz`), ship j
//! taking k = j, j + 5, j + 10, j + 15: every ship spans the band, and neighbouring lines
//! stay 30 Hz apart (3.75 snapshot bins of 8 Hz) under Doppler shifts of at most 3.8 Hz.
//! The ships cross at different ranges, times and courses, so that no two share a range
//! rate history (the Doppler association's test).

use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use crate::base::fix::Fix;
use crate::base::geo::EnuFrame;
use crate::bearing::Bearing;
use crate::config::{Config, Frequencies};
use crate::ships::{velocity_from_sog_cog, ShipClass};
use crate::simulate::bearing_level::{simulate_bearings, BearingScenario, T0_NS};
use crate::simulate::traffic::{AisShip, AisShipClass};
use crate::simulate::{Scenario, Ship, Tonal};
use crate::traffic::TrafficEstimator;

/// Seconds of the workload unless `--duration` says otherwise.
pub const TRAFFIC_DURATION_S: f64 = 300.0;
/// Lines the workload's chain follows at once (`bearing.max_lines`): all twenty.
pub const TRAFFIC_LINES: usize = 20;
/// The scene's truths (as the default scenario's).
pub const TRAFFIC_ORIENTATION_DEG: f64 = -35.2;
pub const TRAFFIC_CLOCK_OFFSET_S: f64 = 2.1;
/// The ships' noise sources sit this high above the array's plane, metres.
const SOURCE_HEIGHT_M: f64 = 40.0;
/// Each tonal's power over the noise power per channel at 1 km, dB.
const SNR_DB_AT_1KM: f64 = 0.0;
/// Seconds each route runs on past the run's end: a longer `--duration` keeps it going.
const ROUTE_MARGIN_S: f64 = 120.0;
/// Seconds between a line's frequency points (`bearing.lofar_integration_s`), and their
/// 1 sigma, Hz (the LOFAR peak's interpolation), in the bearing-level inputs.
const HISTORY_STEP_S: f64 = 8.0;
const HISTORY_SIGMA_HZ: f64 = 0.02;

/// One ship of the workload: a straight course through its closest point of approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkloadShip {
    pub mmsi: u32,
    pub name: &'static str,
    pub class: AisShipClass,
    pub report_interval_s: f64,
    /// AIS A, B, C, D, metres.
    pub dimensions_m: [f64; 4],
    pub speed_mps: f64,
    /// Course over ground, degrees clockwise from North.
    pub course_deg: f64,
    /// The antenna's closest point to sensor 0, [East, North] metres (square to the
    /// course), passed at this fraction of the run.
    pub closest_m: [f64; 2],
    pub closest_at: f64,
    pub tonals_hz: [f64; 4],
}

const fn tonals(j: usize) -> [f64; 4] {
    let f = 130.0 + 30.0 * j as f64;
    [f, f + 150.0, f + 300.0, f + 450.0]
}

/// The five ships: four of class A (reports every 4 to 10 s), one yacht of class B (30 s).
pub const WORKLOAD_SHIPS: [WorkloadShip; 5] = [
    WorkloadShip {
        mmsi: 261_000_101,
        name: "NORDIC CARGO",
        class: AisShipClass::A,
        report_interval_s: 10.0,
        dimensions_m: [160.0, 40.0, 12.0, 20.0],
        speed_mps: 6.0,
        course_deg: 90.0,
        closest_m: [0.0, 600.0],
        closest_at: 0.5,
        tonals_hz: tonals(0),
    },
    WorkloadShip {
        mmsi: 261_000_202,
        name: "AMBER STAR",
        class: AisShipClass::A,
        report_interval_s: 6.0,
        dimensions_m: [200.0, 50.0, 15.0, 15.0],
        speed_mps: 7.0,
        course_deg: 315.0,
        closest_m: [400.0, 400.0],
        closest_at: 0.55,
        tonals_hz: tonals(1),
    },
    WorkloadShip {
        mmsi: 261_000_303,
        name: "SEA SWALLOW",
        class: AisShipClass::B,
        report_interval_s: 30.0,
        dimensions_m: [10.0, 4.0, 2.0, 2.0],
        speed_mps: 4.0,
        course_deg: 45.0,
        closest_m: [500.0, -500.0],
        closest_at: 0.6,
        tonals_hz: tonals(2),
    },
    WorkloadShip {
        mmsi: 261_000_404,
        name: "BALTIC FERRY",
        class: AisShipClass::A,
        report_interval_s: 4.0,
        dimensions_m: [120.0, 30.0, 10.0, 10.0],
        speed_mps: 8.0,
        course_deg: 270.0,
        closest_m: [0.0, -900.0],
        closest_at: 0.45,
        tonals_hz: tonals(3),
    },
    WorkloadShip {
        mmsi: 261_000_505,
        name: "GULF PILOT",
        class: AisShipClass::A,
        report_interval_s: 10.0,
        dimensions_m: [25.0, 8.0, 3.0, 3.0],
        speed_mps: 5.0,
        course_deg: 180.0,
        closest_m: [-700.0, 0.0],
        closest_at: 0.4,
        tonals_hz: tonals(4),
    },
];

impl WorkloadShip {
    /// The unit vector of its course, [East, North].
    pub fn heading(&self) -> [f64; 2] {
        let (e, n) = self.course_deg.to_radians().sin_cos();
        [e, n]
    }

    /// Its antenna at GPS second `t` of a run of `duration_s`, [East, North] metres.
    pub fn antenna_at(&self, t: f64, duration_s: f64) -> [f64; 2] {
        let h = self.heading();
        let s = self.speed_mps * (t - self.closest_at * duration_s);
        [self.closest_m[0] + s * h[0], self.closest_m[1] + s * h[1]]
    }

    /// Its propeller (the noise source) at GPS second `t`: the lever arm along the
    /// course from the antenna.
    pub fn source_at(&self, t: f64, duration_s: f64) -> [f64; 2] {
        let ([e, n], h) = (self.antenna_at(t, duration_s), self.heading());
        let [forward, starboard] = self.source_offset_m();
        [
            e + forward * h[0] + starboard * h[1],
            n + forward * h[1] - starboard * h[0],
        ]
    }

    /// Its antenna's route for a run of `duration_s`: from where it is at the start to
    /// [`ROUTE_MARGIN_S`] past the end.
    pub fn route_m(&self, duration_s: f64) -> Vec<[f64; 2]> {
        vec![
            self.antenna_at(0.0, duration_s),
            self.antenna_at(duration_s + ROUTE_MARGIN_S, duration_s),
        ]
    }

    /// The propeller's [forward, starboard] offset from the antenna (dimension B aft).
    pub fn source_offset_m(&self) -> [f64; 2] {
        let [_, b, c, d] = self.dimensions_m;
        [-b, 0.5 * (d - c)]
    }

    fn ship_class(&self) -> ShipClass {
        match self.class {
            AisShipClass::A => ShipClass::A,
            AisShipClass::B => ShipClass::B,
        }
    }
}

/// The workload's config: the reference config (64 channels, the shipped chain) with its
/// lines found (`frequencies_hz = "auto"`), all twenty followed.
pub fn traffic_config() -> Config {
    let mut config = super::reference_config();
    config.bearing.frequencies_hz = Frequencies::Auto;
    config.bearing.max_lines = TRAFFIC_LINES;
    config
}

/// The workload's time-domain scene of `duration_s`: the five ships with AIS at 8192 Hz,
/// the GPS ship silent at anchor 4 km off (no calibration cruise).
pub fn traffic_scenario(duration_s: f64) -> Scenario {
    let base = Scenario::default();
    Scenario {
        seed: 15,
        duration_s,
        sample_rate_hz: 8192.0,
        orientation_deg: TRAFFIC_ORIENTATION_DEG,
        elevation_deg: 0.0,
        source_height_m: Some(SOURCE_HEIGHT_M),
        clock_offset_s: TRAFFIC_CLOCK_OFFSET_S,
        ship: Ship {
            speed_mps: 0.0,
            route_m: vec![[0.0, -4000.0]],
            source_offset_m: [0.0, 0.0],
        },
        tonals: Vec::new(),
        interferers: Vec::new(),
        array_turn: None,
        ais_ships: WORKLOAD_SHIPS
            .iter()
            .map(|s| AisShip {
                mmsi: s.mmsi,
                name: s.name.to_string(),
                class: s.class,
                report_interval_s: s.report_interval_s,
                dimensions_m: s.dimensions_m,
                speed_mps: s.speed_mps,
                route_m: s.route_m(duration_s),
                elevation_deg: 0.0,
                source_height_m: Some(SOURCE_HEIGHT_M),
                position_noise_m: 5.0,
                tonals: s
                    .tonals_hz
                    .iter()
                    .map(|&f| Tonal {
                        frequency_hz: f,
                        snr_db_at_1km: SNR_DB_AT_1KM,
                    })
                    .collect(),
            })
            .collect(),
        ..base
    }
}

/// One input of the traffic estimator, as the replay gives it.
#[derive(Debug, Clone, PartialEq)]
pub enum TrafficEvent {
    Static {
        mmsi: u32,
        dimensions_m: [f64; 4],
    },
    Report {
        class: ShipClass,
        fix: Fix,
        velocity_mps: [f64; 2],
    },
    /// A bearing of line `line`, whose history is the first `history` points of its own.
    Bearing {
        line: u32,
        bearing: Bearing,
        history: usize,
    },
}

/// The workload at bearing level (the project's bearing simulator, no samples): every
/// ship's AIS reports with SOG and COG, each line's bearings every update and its
/// frequency every [`HISTORY_STEP_S`] from the solved emission times, in time order.
#[derive(Debug, Clone)]
pub struct TrafficInputs {
    /// (acquisition-clock ns, input), in time order.
    pub events: Vec<(i64, TrafficEvent)>,
    /// Each line's frequency history, (acquisition-clock ns, Hz), by line id - 1.
    pub histories: Vec<Vec<(i64, f64)>>,
    pub bearings: usize,
}

/// The line id of ship `j`'s tonal `i`: 1 to 20.
fn line_id(j: usize, i: usize) -> u32 {
    (4 * j + i + 1) as u32
}

/// The workload's bearing-level inputs of `duration_s`, for `config`'s array and chain.
pub fn traffic_inputs(config: &Config, duration_s: f64) -> TrafficInputs {
    let frame = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    let c = config.array.sound_speed_mps;
    let clock_ns = (TRAFFIC_CLOCK_OFFSET_S * 1e9) as i64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(15);
    let noise = Normal::new(0.0, HISTORY_SIGMA_HZ).expect("a positive sigma");
    let mut events = Vec::new();
    let mut histories = vec![Vec::new(); 4 * WORKLOAD_SHIPS.len()];
    for (j, ship) in WORKLOAD_SHIPS.iter().enumerate() {
        events.push((
            T0_NS,
            TrafficEvent::Static {
                mmsi: ship.mmsi,
                dimensions_m: ship.dimensions_m,
            },
        ));
        let mut ship_config = config.clone();
        ship_config.bearing.frequencies_hz = ship.tonals_hz.to_vec().into();
        let run = simulate_bearings(
            &ship_config,
            &BearingScenario {
                seed: 20 + j as u64,
                orientation_deg: TRAFFIC_ORIENTATION_DEG,
                source_height_m: Some(SOURCE_HEIGHT_M),
                clock_offset_s: TRAFFIC_CLOCK_OFFSET_S,
                duration_s,
                fix_interval_s: ship.report_interval_s,
                gps_noise_m: 5.0,
                speed_mps: ship.speed_mps,
                route_m: ship.route_m(duration_s),
                source_offset_m: ship.source_offset_m(),
                snr_db_at_1km: 10.0,
                steered_at_heard_frequency: true,
                ..BearingScenario::default()
            },
        );
        // SOG and COG as AIS rounds them (0.1 knot, 0.1 degree).
        let sog = (ship.speed_mps * 3600.0 / 1852.0 * 10.0).round() / 10.0;
        let velocity_mps = velocity_from_sog_cog(sog, (ship.course_deg * 10.0).round() / 10.0);
        for f in &run.fixes {
            let (latitude_deg, longitude_deg, _) = frame.to_geodetic(f.x_m, f.y_m, 0.0);
            let fix = Fix {
                timestamp_ns: f.timestamp_ns,
                latitude_deg,
                longitude_deg,
                quality: 1,
                hdop: f32::NAN,
                source_id: ship.mmsi,
            };
            // Received as it is sent: the acquisition clock runs 2.1 s ahead of GPS.
            let report = TrafficEvent::Report {
                class: ship.ship_class(),
                fix,
                velocity_mps,
            };
            events.push((f.timestamp_ns + clock_ns, report));
        }
        let source = |t: f64| ship.source_at(t, duration_s);
        let range_m = |t: f64| {
            let [e, n] = source(t);
            (e * e + n * n + SOURCE_HEIGHT_M * SOURCE_HEIGHT_M).sqrt()
        };
        for (i, &f0) in ship.tonals_hz.iter().enumerate() {
            let history = &mut histories[line_id(j, i) as usize - 1];
            for k in 1..(duration_s / HISTORY_STEP_S) as i64 {
                let t_acq = HISTORY_STEP_S * k as f64;
                let f = heard_hz(&range_m, t_acq - TRAFFIC_CLOCK_OFFSET_S, f0, c);
                history.push((T0_NS + (t_acq * 1e9) as i64, f + noise.sample(&mut rng)));
            }
        }
        for b in &run.bearings {
            let Some(i) = ship.tonals_hz.iter().position(|&f| f == b.frequency_hz) else {
                continue;
            };
            let line = line_id(j, i);
            let history = histories[line as usize - 1]
                .iter()
                .take_while(|p| p.0 <= b.timestamp_ns)
                .count();
            events.push((
                b.timestamp_ns,
                TrafficEvent::Bearing {
                    line,
                    bearing: *b,
                    history,
                },
            ));
        }
    }
    // Stable: a ship's static before its first report.
    events.sort_by_key(|e| e.0);
    let bearings = events
        .iter()
        .filter(|e| matches!(e.1, TrafficEvent::Bearing { .. }))
        .count();
    TrafficInputs {
        events,
        histories,
        bearings,
    }
}

/// The frequency heard at sensor 0 at GPS second `arrival` of a tone `f0` from a source
/// at slant range `range_m(t)`: f0 d(t_e)/dt of the emission times, each solved by
/// fixed-point iteration (the range changes by under 1% of c per second).
fn heard_hz(range_m: &dyn Fn(f64) -> f64, arrival: f64, f0: f64, c: f64) -> f64 {
    let emission = |t: f64| {
        let mut te = t;
        for _ in 0..12 {
            te = t - range_m(te) / c;
        }
        te
    };
    let h = 0.5;
    f0 * (emission(arrival + h) - emission(arrival - h)) / (2.0 * h)
}

impl TrafficInputs {
    /// Feeds `events[range]` to `estimator`, the acquisition clock before each.
    pub fn feed(&self, estimator: &mut TrafficEstimator, range: std::ops::Range<usize>) {
        for (at, event) in &self.events[range] {
            estimator.observe_frame_time(*at);
            match event {
                TrafficEvent::Static { mmsi, dimensions_m } => {
                    estimator.add_static(*mmsi, None, Some(*dimensions_m));
                }
                TrafficEvent::Report {
                    class,
                    fix,
                    velocity_mps,
                } => {
                    estimator.add_report(*class, fix, Some(*velocity_mps));
                }
                TrafficEvent::Bearing {
                    line,
                    bearing,
                    history,
                } => {
                    let h = &self.histories[*line as usize - 1];
                    estimator.add_line_bearing(*line, bearing, &h[..*history]);
                }
            }
        }
    }

    /// For each update (its bearings share a window centre), the index of the first event
    /// after its bearings: `feed(.., a..b)` between two is one update's inputs.
    pub fn update_ends(&self) -> Vec<usize> {
        let mut stamps: Vec<i64> = self
            .events
            .iter()
            .filter_map(|(_, e)| match e {
                TrafficEvent::Bearing { bearing, .. } => Some(bearing.timestamp_ns),
                _ => None,
            })
            .collect();
        stamps.dedup();
        stamps
            .iter()
            .map(|&t| self.events.partition_point(|e| e.0 <= t))
            .collect()
    }
}
