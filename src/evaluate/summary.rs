//! The summary of one route family's runs: error mean, rms and largest, the coverage of
//! the 95% interval, its median half-width, the runs without an estimate; and the same
//! (coverage, rms) at every checkpoint.

use serde::{Deserialize, Serialize};

use super::run::{CheckpointEstimate, RunRecord, CHECKPOINTS};
use crate::simulate::families::RouteFamily;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointSummary {
    pub fraction: f64,
    pub estimates: usize,
    /// Over the runs with an estimate at this checkpoint; None without any.
    pub coverage: Option<f64>,
    pub rms_deg: Option<f64>,
    /// The share of the estimates whose readout says the lag is determined, and the
    /// coverage of those alone (issue 17: an estimate not yet pinned says so).
    #[serde(default)]
    pub lag_determined: Option<f64>,
    #[serde(default)]
    pub coverage_lag_determined: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FamilySummary {
    pub family: RouteFamily,
    pub runs: usize,
    /// Runs that ended without an estimate (counted here, never dropped).
    pub no_estimate: usize,
    /// Over the runs with an estimate at the end; None without any.
    pub error_mean_deg: Option<f64>,
    pub error_rms_deg: Option<f64>,
    pub error_max_abs_deg: Option<f64>,
    /// Fraction of the estimates whose 95% interval holds the truth.
    pub coverage: Option<f64>,
    pub median_half_width_deg: Option<f64>,
    /// Mean wall time per run, seconds.
    pub seconds_per_run: f64,
    pub checkpoints: Vec<CheckpointSummary>,
    /// Runs whose last estimate says the target is met, and of those the ones whose error
    /// is within the target.
    #[serde(default)]
    pub target_met: usize,
    #[serde(default)]
    pub target_met_within: usize,
}

fn median(mut x: Vec<f64>) -> Option<f64> {
    crate::base::stats::median(&mut x)
}

fn stats(
    estimates: &[&CheckpointEstimate],
) -> (Option<f64>, Option<f64>, Option<f64>, Option<f64>) {
    if estimates.is_empty() {
        return (None, None, None, None);
    }
    let n = estimates.len() as f64;
    let mean = estimates.iter().map(|e| e.error_deg).sum::<f64>() / n;
    let rms = (estimates.iter().map(|e| e.error_deg.powi(2)).sum::<f64>() / n).sqrt();
    let max = estimates
        .iter()
        .map(|e| e.error_deg.abs())
        .fold(0.0, f64::max);
    let coverage = estimates.iter().filter(|e| e.covered).count() as f64 / n;
    (Some(mean), Some(rms), Some(max), Some(coverage))
}

pub fn summarise<'a>(
    family: RouteFamily,
    runs: impl Iterator<Item = &'a RunRecord>,
) -> FamilySummary {
    let runs: Vec<&RunRecord> = runs.collect();
    let finals: Vec<&CheckpointEstimate> =
        runs.iter().filter_map(|r| r.estimate.as_ref()).collect();
    let (error_mean_deg, error_rms_deg, error_max_abs_deg, coverage) = stats(&finals);
    let checkpoints = (0..CHECKPOINTS)
        .map(|k| {
            let at: Vec<&CheckpointEstimate> = runs
                .iter()
                .filter_map(|r| r.checkpoints.get(k)?.estimate.as_ref())
                .collect();
            let (_, rms_deg, _, coverage) = stats(&at);
            let determined: Vec<&CheckpointEstimate> = at
                .iter()
                .copied()
                .filter(|e| e.progress.is_some_and(|p| p.lag_determined))
                .collect();
            let (_, _, _, coverage_lag_determined) = stats(&determined);
            CheckpointSummary {
                fraction: (k + 1) as f64 / CHECKPOINTS as f64,
                estimates: at.len(),
                coverage,
                rms_deg,
                lag_determined: (!at.is_empty()).then(|| determined.len() as f64 / at.len() as f64),
                coverage_lag_determined,
            }
        })
        .collect();
    let met: Vec<&CheckpointEstimate> = finals
        .iter()
        .copied()
        .filter(|e| e.progress.is_some_and(|p| p.target_met))
        .collect();
    let within = met
        .iter()
        .filter(|e| {
            e.progress
                .is_some_and(|p| e.error_deg.abs() <= p.target_ci_deg)
        })
        .count();
    FamilySummary {
        family,
        target_met: met.len(),
        target_met_within: within,
        runs: runs.len(),
        no_estimate: runs.len() - finals.len(),
        error_mean_deg,
        error_rms_deg,
        error_max_abs_deg,
        coverage,
        median_half_width_deg: median(finals.iter().filter_map(|e| e.half_width_deg).collect()),
        seconds_per_run: runs.iter().map(|r| r.seconds).sum::<f64>() / runs.len().max(1) as f64,
        checkpoints,
    }
}
