//! The demo: simulate the default calibration run, replay it, and set the estimate beside
//! the truth.

use std::path::Path;

use crate::config::{Config, Frequencies};
use crate::replay::traffic::{replay_traffic, TrafficInput, TrafficReport};
use crate::replay::{replay, ReplayError, ReplayInput, ReplayReport};
use crate::simulate::{simulate_with_progress, Scenario, SimulateError, Truth};

#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    #[error("simulating the calibration run: {0}")]
    Simulate(#[from] SimulateError),
    #[error("replaying the simulated run: {0}")]
    Replay(#[from] ReplayError),
}

pub struct DemoReport {
    pub truth: Truth,
    pub replay: DemoReplay,
}

/// What the demo's replay was.
pub enum DemoReplay {
    /// The configured tonals of the GPS ship (`replay --wav --gps`).
    Tonals(Box<ReplayReport>),
    /// Ships of opportunity (`replay --wav --ais`): a scenario with `[[ais_ships]]`.
    Traffic(Box<TrafficReport>),
}

/// Simulates `scenario` into `dir` and replays it with `config` (a scenario of ships of
/// opportunity as `replay --ais` would, its lines found, not configured).
pub fn run(
    config: &Config,
    scenario: &Scenario,
    dir: &Path,
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<DemoReport, DemoError> {
    let summary = simulate_with_progress(config, scenario, dir, &mut |done, total| {
        progress("simulate", done, total)
    })?;
    let replay = match &summary.ais_path {
        Some(ais) => {
            let mut config = config.clone();
            config.bearing.frequencies_hz = Frequencies::Auto;
            let input = TrafficInput {
                wav: summary.frames_path.clone(),
                start_ns: summary.truth.start_ns,
                ais: ais.clone(),
                gps: Some(summary.track_path.clone()),
            };
            let report = replay_traffic(&config, &input, &mut |done, total| {
                progress("replay", done, total)
            })?;
            DemoReplay::Traffic(Box::new(report))
        }
        None => {
            let input = ReplayInput {
                wav: summary.frames_path.clone(),
                start_ns: summary.truth.start_ns,
                gps: summary.track_path.clone(),
            };
            let report = replay(config, &input, &mut |done, total| {
                progress("replay", done, total)
            })?;
            DemoReplay::Tonals(Box::new(report))
        }
    };
    Ok(DemoReport {
        truth: summary.truth,
        replay,
    })
}
