//! The traffic workload at bearing level, for the traffic estimator's criterion bench: the
//! five ships of [`traffic_scene`](super::traffic_scene) through the project's bearing
//! simulator (no samples), with their AIS reports and each line's frequency history.

use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::traffic_scene::{
    SOURCE_HEIGHT_M, TRAFFIC_CLOCK_OFFSET_S, TRAFFIC_ORIENTATION_DEG, WORKLOAD_SHIPS,
};
use crate::base::fix::Fix;
use crate::base::geo::EnuFrame;
use crate::bearing::Bearing;
use crate::config::Config;
use crate::ships::{velocity_from_sog_cog, ShipClass};
use crate::simulate::bearing_level::{simulate_bearings, BearingScenario, T0_NS};
use crate::traffic::TrafficEstimator;

/// Seconds between a line's frequency points (`bearing.lofar_integration_s`), and their
/// 1 sigma, Hz (the LOFAR peak's interpolation).
const HISTORY_STEP_S: f64 = 8.0;
const HISTORY_SIGMA_HZ: f64 = 0.02;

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
