//! `sonorient evaluate` (issue 12 item 4): a benchmark of accuracy, not a timed test.
//! N time-domain runs per route family of randomised scenes (`scene`), each simulated in
//! memory and replayed with the config a user would write (`run`), in parallel over
//! threads (one run per thread at a time, an atomic counter handing them out); the
//! per-run records and the summaries per family (`summary`).
//!
//! The truth is physics only: the time-domain simulator (every sensor at its own 3-D
//! distance and retarded time); nothing of the estimator's model is used here.

pub mod run;
pub mod scene;
pub mod summary;

#[cfg(test)]
mod default_pass_tests;
#[cfg(test)]
mod elevation_interval_tests;
#[cfg(test)]
mod lever_arm_interval_tests;
#[cfg(test)]
mod model_terms_tests;
#[cfg(test)]
mod small_sample_tests;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

pub use run::{Checkpoint, CheckpointEstimate, RunRecord, CHECKPOINTS};
pub use summary::{CheckpointSummary, FamilySummary};

use crate::simulate::families::RouteFamily;

#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    #[error("--runs: {0} runs per family; give at least 1")]
    NoRuns(usize),
    #[error("--family: no family given")]
    NoFamily,
}

#[derive(Debug, Clone)]
pub struct EvaluateOptions {
    pub seed: u64,
    pub runs_per_family: usize,
    pub families: Vec<RouteFamily>,
    /// Worker threads; 0: all cores.
    pub threads: usize,
}

/// The per-run records (families in order, runs in order) and the summaries.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvaluateReport {
    pub seed: u64,
    pub runs_per_family: usize,
    pub threads: usize,
    /// Wall time of the whole evaluation, seconds.
    pub seconds: f64,
    pub summaries: Vec<FamilySummary>,
    pub runs: Vec<RunRecord>,
}

/// The seed of run `index` of `family` under the evaluation's `seed` (splitmix64 of the
/// three, so that runs do not share streams and a run's seed alone repeats it).
pub fn run_seed(seed: u64, family: RouteFamily, index: usize) -> u64 {
    let family_index = RouteFamily::ALL
        .iter()
        .position(|f| *f == family)
        .unwrap_or(0) as u64;
    let mut z = seed
        ^ (family_index + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (index as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One run, by its family, index and seed: what `evaluate` does on each thread.
pub fn run_one(family: RouteFamily, index: usize, seed: u64) -> RunRecord {
    run::run_scene(family, index, seed, scene::draw(family, seed))
}

/// Runs the evaluation; `progress(done, total)` after every run (from the worker
/// threads).
pub fn evaluate(
    options: &EvaluateOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<EvaluateReport, EvaluateError> {
    if options.runs_per_family == 0 {
        return Err(EvaluateError::NoRuns(0));
    }
    if options.families.is_empty() {
        return Err(EvaluateError::NoFamily);
    }
    let t0 = std::time::Instant::now();
    let jobs: Vec<(RouteFamily, usize)> = options
        .families
        .iter()
        .flat_map(|&f| (0..options.runs_per_family).map(move |i| (f, i)))
        .collect();
    let threads = match options.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
    .min(jobs.len());
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<RunRecord>>> = Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(family, index)) = jobs.get(k) else {
                    break;
                };
                let record = run_one(family, index, run_seed(options.seed, family, index));
                if let Ok(mut r) = results.lock() {
                    r[k] = Some(record);
                }
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(n as u64, jobs.len() as u64);
            });
        }
    });
    let runs: Vec<RunRecord> = results
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
        .into_iter()
        .zip(&jobs)
        // A run lost to a panicking thread is recorded as a failure, never dropped.
        .map(|(r, &(family, index))| {
            r.unwrap_or_else(|| RunRecord {
                family,
                run: index,
                seed: run_seed(options.seed, family, index),
                scene: None,
                truth_deg: None,
                estimate: None,
                checkpoints: Vec::new(),
                failure: Some("the run's thread panicked".into()),
                seconds: 0.0,
            })
        })
        .collect();
    let summaries = options
        .families
        .iter()
        .map(|&f| summary::summarise(f, runs.iter().filter(|r| r.family == f)))
        .collect();
    Ok(EvaluateReport {
        seed: options.seed,
        runs_per_family: options.runs_per_family,
        threads,
        seconds: t0.elapsed().as_secs_f64(),
        summaries,
        runs,
    })
}
