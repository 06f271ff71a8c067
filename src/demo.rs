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

/// The replayed estimate beside the truth, for a person.
pub fn summary(report: &DemoReport) -> String {
    crate::replay::summary(&report.replay) + &beside_truth(&report.replay.estimate, &report.truth)
}

/// The table of estimate and truth that every demo ends with.
pub fn beside_truth(e: &crate::orientation::Estimate, t: &Truth) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let err = crate::base::angle::diff_deg(e.orientation_deg, t.orientation_deg);
    let _ = writeln!(s);
    let _ = writeln!(s, "                 estimate      truth");
    let _ = writeln!(
        s,
        "orientation   {:+9.2} deg  {:+9.2} deg   (error {:+.3} deg)",
        e.orientation_deg, t.orientation_deg, err
    );
    let _ = writeln!(
        s,
        "eta           {:9.3}      {:9.3}       (elevation {:.1} deg)",
        e.eta, t.eta, t.elevation_deg
    );
    // The sine fit models the travel time and the memory: its lag is the clock offset.
    let truth = match e.method {
        crate::config::Method::Sine => format!("clock offset {:.2} s", t.clock_offset_s),
        crate::config::Method::Paper => format!(
            "clock offset {:.2} s + travel {:.2} s + covariance memory",
            t.clock_offset_s, t.travel_time_mean_s
        ),
    };
    let _ = writeln!(s, "lag           {:9.2} s    {truth}", e.lag_s);
    s
}
