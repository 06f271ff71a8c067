//! The traffic workload's scene (issue 15 item 7): five ships with AIS pass the array at
//! once, four tonals each, twenty lines in all, on the reference array (64 channels at
//! 8192 Hz). One definition gives both the time-domain scenario (`sonorient bench
//! --traffic`) and the bearing-level inputs of the traffic estimator's criterion bench
//! ([`traffic_inputs`](super::traffic_inputs)).
//!
//! The twenty frequencies are 130 + 30 k Hz (k = 0..19, inside `bearing.band_hz`), ship j
//! taking k = j, j + 5, j + 10, j + 15: every ship spans the band, and neighbouring lines
//! stay 30 Hz apart (3.75 snapshot bins of 8 Hz) under Doppler shifts of at most 3.8 Hz.
//! The ships cross at different ranges, times and courses, so that no two share a range
//! rate history (the Doppler association's test).

use crate::config::{Config, Frequencies};
use crate::ships::ShipClass;
use crate::simulate::traffic::{AisShip, AisShipClass};
use crate::simulate::{Scenario, Ship, Tonal};

pub use super::traffic_inputs::{traffic_inputs, TrafficEvent, TrafficInputs};

/// Seconds of the workload unless `--duration` says otherwise.
pub const TRAFFIC_DURATION_S: f64 = 300.0;
/// Lines the workload's chain follows at once (`bearing.max_lines`): all twenty.
pub const TRAFFIC_LINES: usize = 20;
/// The scene's truths (as the default scenario's).
pub const TRAFFIC_ORIENTATION_DEG: f64 = -35.2;
pub const TRAFFIC_CLOCK_OFFSET_S: f64 = 2.1;
/// The ships' noise sources sit this high above the array's plane, metres.
pub(super) const SOURCE_HEIGHT_M: f64 = 40.0;
/// Each tonal's power over the noise power per channel at 1 km, dB.
const SNR_DB_AT_1KM: f64 = 0.0;
/// Seconds each route runs on past the run's end: a longer `--duration` keeps it going.
const ROUTE_MARGIN_S: f64 = 120.0;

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

    pub(super) fn ship_class(&self) -> ShipClass {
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
