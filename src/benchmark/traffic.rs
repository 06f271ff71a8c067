//! `sonorient bench --traffic`: the traffic chain as `replay --ais` runs it
//! (`replay::traffic::replay_traffic`: the line chain, the traffic estimator, the estimate
//! at the end) on a scene of ships with AIS, by default the workload of
//! [`traffic_scene`](super::traffic_scene) (five ships, twenty lines, 64 channels at
//! 8192 Hz). The scene is simulated once by the physics simulator into a temporary
//! directory (frames.wav and ais.nmea), not timed; then replayed, timed. Beside the
//! throughput: the time of the line chain and of the traffic estimator, and what the
//! estimator made of the lines: each ship's lines against its tonals.

use std::time::Instant;

use serde::Serialize;

use super::{BenchError, BenchReport};
use crate::config::Config;
use crate::replay::traffic::{replay_traffic, TrafficInput, TrafficReport};
use crate::simulate::{simulate_with_knots, SampleFormat, Scenario};
use crate::traffic::{Association, TrafficEstimate, TrafficStats};

/// A line tied to a ship is that ship's tonal when within this of it, Hz: the largest
/// Doppler shift of the workload (8 m/s at 700 Hz: 3.8 Hz) and the LOFAR's 1 Hz bins.
pub const TONAL_MATCH_HZ: f64 = 5.0;

/// One simulated ship as the traffic chain saw it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShipLines {
    pub mmsi: u32,
    /// Its tonals in the scenario, Hz.
    pub tonals_hz: Vec<f64>,
    /// The lines tied to it at the end: their filed frequencies, Hz.
    pub lines_hz: Vec<f64>,
    /// Its tonals with a line tied to it within [`TONAL_MATCH_HZ`].
    pub tonals_found: usize,
    /// Its lines within [`TONAL_MATCH_HZ`] of none of its tonals.
    pub lines_not_its: usize,
    /// Its fit in the estimate, and in the joint combination.
    pub fitted: bool,
    pub in_combination: bool,
}

/// What `bench --traffic` adds to the report.
#[derive(Debug, Clone, Serialize)]
pub struct TrafficBench {
    /// The simulation of the scene (not timed in the throughput), seconds.
    pub simulate_s: f64,
    /// Where the replay's time went, seconds: the WAV's blocks, the line chain, the
    /// traffic estimator (reports, associations, fits as bearings come), the estimate at
    /// the end.
    pub read_s: f64,
    pub chain_s: f64,
    pub estimator_s: f64,
    pub estimate_s: f64,
    /// Multiples of real time of the line chain alone and of the estimator alone (its
    /// final estimate included).
    pub chain_realtime_factor: f64,
    pub estimator_realtime_factor: f64,
    /// The scenario's ships with AIS and their tonals.
    pub ships_simulated: usize,
    pub tonals_simulated: usize,
    /// Ships in the fleet at the end (their reports taken).
    pub ships_heard: usize,
    /// Lines at the end by association.
    pub lines_tied: usize,
    pub lines_without_ship: usize,
    pub lines_ambiguous: usize,
    pub lines_pending: usize,
    pub ships: Vec<ShipLines>,
    pub stats: TrafficStats,
    /// The truth of the scene and the estimate.
    pub true_orientation_deg: f64,
    pub estimate: Option<TrafficEstimate>,
}

/// Simulates `scenario` (it must have ships with AIS) for `config` into a temporary
/// directory and benchmarks its traffic replay.
pub fn run_traffic(config: &Config, scenario: &Scenario) -> Result<BenchReport, BenchError> {
    if scenario.ais_ships.is_empty() {
        return Err(BenchError::Invalid {
            key: "--scenario",
            message: "has no [[ais_ships]]: nothing for the traffic chain to follow".into(),
        });
    }
    let dir = tempfile::tempdir().map_err(BenchError::TempDir)?;
    let started = Instant::now();
    let sim = simulate_with_knots(
        config,
        scenario,
        dir.path(),
        SampleFormat::Float32,
        crate::simulate::EVALUATION_KNOT_SAMPLES,
        &mut |_, _| {},
    )?;
    let simulate_s = started.elapsed().as_secs_f64();
    // Present: the scenario has ships with AIS.
    let ais = sim.ais_path.clone().ok_or_else(|| BenchError::Invalid {
        key: "--scenario",
        message: "the simulation wrote no ais.nmea".into(),
    })?;
    let input = TrafficInput {
        wav: sim.frames_path.clone(),
        start_ns: sim.truth.start_ns,
        ais,
        gps: None,
    };
    // The peak resident size from here on: the replay's, not the simulation's buffers.
    reset_peak_rss();
    let replay = replay_traffic(config, &input, &mut |_, _| {}).map_err(Box::new)?;
    let mut report = from_traffic_replay(config, scenario, &replay);
    if let Some(t) = report.traffic.as_mut() {
        t.simulate_s = simulate_s;
        t.true_orientation_deg = sim.truth.orientation_deg;
    }
    Ok(report)
}

/// The report of a traffic replay of `scenario`'s simulation, as a benchmark.
pub fn from_traffic_replay(
    config: &Config,
    scenario: &Scenario,
    replay: &TrafficReport,
) -> BenchReport {
    let t = &replay.timing;
    let ns = |v: u64| v as f64 * 1e-9;
    let data_s = replay.duration_s;
    let fs = scenario.sample_rate_hz;
    let workload = format!(
        "traffic: {} ships with AIS, {} tonals, {} lines at most, {} s at {} ch, {fs} Hz",
        scenario.ais_ships.len(),
        scenario
            .ais_ships
            .iter()
            .map(|s| s.tonals.len())
            .sum::<usize>(),
        config.bearing.max_lines,
        scenario.duration_s,
        config.array.channels
    );
    let mut report = BenchReport::new(
        workload,
        config,
        fs,
        (data_s * fs).round() as u64,
        ns(t.wall_ns),
        [
            replay.frames,
            replay.chain.updates,
            replay.chain.bearings,
            replay.traffic.bearings_fitted,
        ],
        &[
            ("WAV read", t.read_ns),
            ("line chain", t.chain_ns),
            ("traffic estimator", t.estimator_ns),
            ("final estimate", t.estimate_ns),
        ],
        None,
    );
    let count =
        |f: fn(&Association) -> bool| replay.lines.iter().filter(|l| f(&l.association)).count();
    let ships = scenario
        .ais_ships
        .iter()
        .map(|s| ship_lines(s, replay))
        .collect();
    report.traffic = Some(TrafficBench {
        simulate_s: 0.0,
        read_s: ns(t.read_ns),
        chain_s: ns(t.chain_ns),
        estimator_s: ns(t.estimator_ns),
        estimate_s: ns(t.estimate_ns),
        chain_realtime_factor: data_s / ns(t.chain_ns),
        estimator_realtime_factor: data_s / ns(t.estimator_ns + t.estimate_ns),
        ships_simulated: scenario.ais_ships.len(),
        tonals_simulated: scenario.ais_ships.iter().map(|s| s.tonals.len()).sum(),
        ships_heard: replay.ships.len(),
        lines_tied: count(|a| matches!(a, Association::Ship(_))),
        lines_without_ship: count(|a| *a == Association::NoShip),
        lines_ambiguous: count(|a| *a == Association::Ambiguous),
        lines_pending: count(|a| *a == Association::Pending),
        ships,
        stats: replay.traffic,
        true_orientation_deg: scenario.orientation_deg,
        estimate: replay.estimate.clone(),
    });
    report
}

/// Ship `ship`'s lines at the end of `replay` against its tonals.
fn ship_lines(ship: &crate::simulate::traffic::AisShip, replay: &TrafficReport) -> ShipLines {
    let tonals_hz: Vec<f64> = ship.tonals.iter().map(|t| t.frequency_hz).collect();
    let lines_hz: Vec<f64> = replay
        .lines
        .iter()
        .filter(|l| l.association == Association::Ship(ship.mmsi))
        .map(|l| l.frequency_hz)
        .collect();
    let near = |a: f64, b: f64| (a - b).abs() <= TONAL_MATCH_HZ;
    let tonals_found = tonals_hz
        .iter()
        .filter(|&&t| lines_hz.iter().any(|&f| near(f, t)))
        .count();
    let lines_not_its = lines_hz
        .iter()
        .filter(|&&f| !tonals_hz.iter().any(|&t| near(f, t)))
        .count();
    let fit = replay
        .estimate
        .as_ref()
        .and_then(|e| e.ships.iter().find(|s| s.mmsi == ship.mmsi));
    ShipLines {
        mmsi: ship.mmsi,
        tonals_hz,
        lines_hz,
        tonals_found,
        lines_not_its,
        fitted: fit.is_some(),
        in_combination: fit.is_some_and(|s| s.in_combination),
    }
}

/// Resets the process's peak resident size (VmHWM) to its current size (Linux: "5" to
/// /proc/self/clear_refs); elsewhere, or refused, the peak stays the process's.
fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}
