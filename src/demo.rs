//! The demo: simulate the default calibration run, replay it, and set the estimate beside
//! the truth.

use std::path::Path;

use crate::config::Config;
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
    pub replay: ReplayReport,
}

/// Simulates `scenario` into `dir` and replays it with `config`.
pub fn run(
    config: &Config,
    scenario: &Scenario,
    dir: &Path,
    progress: &mut dyn FnMut(&str, u64, u64),
) -> Result<DemoReport, DemoError> {
    let summary = simulate_with_progress(config, scenario, dir, &mut |done, total| {
        progress("simulate", done, total)
    })?;
    let input = ReplayInput {
        wav: summary.frames_path.clone(),
        start_ns: summary.truth.start_ns,
        gps: summary.track_path.clone(),
    };
    let replay = replay(config, &input, &mut |done, total| {
        progress("replay", done, total)
    })?;
    Ok(DemoReport {
        truth: summary.truth,
        replay,
    })
}
