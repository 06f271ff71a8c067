//! Issue 17 item 1: Student's t for the fit's variance factor (`ModelTerms::small_sample`)
//! at the first checkpoint, a tenth of each run, on time-domain scenes of every route
//! family (the simulator's frames through the pipeline: the truth is the simulator's
//! orientation, nothing of the estimator's model). There the factor rests on a handful of
//! independent bearings, and the Gaussian's z held the truth too seldom. Only the first
//! tenth of each run is simulated; its bearings and fixes are fed to an estimator with t
//! and to one with z.

use crate::base::angle::interval_holds;
use crate::base::stats::median;
use crate::config::Config;
use crate::orientation::sine::terms::ModelTerms;
use crate::orientation::Estimate;
use crate::simulate::families::RouteFamily;

use super::model_terms_tests::{fed, Input, Recorder};
use super::run::{feed_until, scratch_record};
use super::{run_seed, scene};

/// The evaluation's seed and runs per family (`sonorient evaluate --seed 2`).
const SEED: u64 = 2;
const RUNS: usize = 40;

/// The interval at the end of `inputs` with `terms`: whether it holds `truth`, and its
/// half-width; None without an estimate.
fn holds(inputs: &[Input], config: &Config, terms: ModelTerms, truth: f64) -> Option<(bool, f64)> {
    let mut out: Option<Estimate> = None;
    fed(inputs, config, terms).estimate_into(&mut out);
    let [lo, hi] = out?.ci95_deg?;
    Some((interval_holds([lo, hi], truth), 0.5 * (hi - lo)))
}

/// Of one family's runs, at the first checkpoint: those with an estimate both ways, those
/// whose interval held the truth with t and with z, and the half-widths (t, z).
#[derive(Debug, Default)]
struct Tally {
    runs: u32,
    /// Runs that fed the estimator nothing: no route drawn, or the simulator or the
    /// pipeline failed.
    failed: u32,
    held_t: u32,
    held_z: u32,
    half_deg: Vec<(f64, f64)>,
}

fn first_checkpoint(family: RouteFamily) -> Tally {
    let z = ModelTerms {
        small_sample: false,
        ..ModelTerms::ALL
    };
    let mut tally = Tally::default();
    for index in 0..RUNS {
        let Some(scene) = scene::draw(family, run_seed(SEED, family, index)) else {
            eprintln!("{family:?} {index}: no route drawn");
            tally.failed += 1;
            continue;
        };
        let mut recorder = Recorder::default();
        // The pipeline's estimate is not wanted (nor why there is none yet): its inputs
        // are. No estimate from them is a run the tally leaves out, as evaluate does.
        let fed_on = feed_until(&scene, &mut scratch_record(family), &mut recorder, 1);
        if recorder.0.is_empty() {
            eprintln!("{family:?} {index}: nothing fed: {fed_on:?}");
            tally.failed += 1;
            continue;
        }
        let truth = scene.params.orientation_deg;
        let config = &scene.config;
        let (Some(t), Some(z)) = (
            holds(&recorder.0, config, ModelTerms::ALL, truth),
            holds(&recorder.0, config, z, truth),
        ) else {
            continue;
        };
        tally.runs += 1;
        tally.held_t += u32::from(t.0);
        tally.held_z += u32::from(z.0);
        tally.half_deg.push((t.1, z.1));
    }
    tally
}

/// Measured (seed 2, 40 runs per family; 169 with an estimate at a tenth of the run):
/// t held 162 (95.9%), z 150 (88.8%); per family t / z straight 32/30 of 32, l-turn 36/33
/// of 37, u-turn 32/29 of 34, loiter 29/27 of 33, endfire 33/31 of 33 (as `evaluate
/// --seed 2 --runs 40` scores the same runs through the pipeline).
#[test]
fn students_t_holds_the_first_checkpoint_where_z_falls_short() {
    let tallies: Vec<(RouteFamily, Tally)> = std::thread::scope(|s| {
        let handles: Vec<_> = RouteFamily::ALL
            .iter()
            .map(|&f| (f, s.spawn(move || first_checkpoint(f))))
            .collect();
        handles
            .into_iter()
            .map(|(f, h)| (f, h.join().expect("a family's runs")))
            .collect()
    });
    let mut all = Tally::default();
    for (f, t) in &tallies {
        eprintln!(
            "{f:?}: {} runs, held with t {}, with z {}",
            t.runs, t.held_t, t.held_z
        );
        all.runs += t.runs;
        all.failed += t.failed;
        all.held_t += t.held_t;
        all.held_z += t.held_z;
        all.half_deg.extend(&t.half_deg);
    }
    let n = f64::from(all.runs);
    let (t, z) = (f64::from(all.held_t) / n, f64::from(all.held_z) / n);
    let median_of =
        |f: fn(&(f64, f64)) -> f64| median(&mut all.half_deg.iter().map(f).collect::<Vec<_>>());
    eprintln!(
        "{} runs: t held {t:.3}, z {z:.3}; median half-width t {:?} deg, z {:?} deg, t / z {:?}",
        all.runs,
        median_of(|h| h.0),
        median_of(|h| h.1),
        median_of(|h| h.0 / h.1),
    );
    assert_eq!(
        all.failed, 0,
        "runs the simulator or the pipeline failed on"
    );
    assert!(all.runs >= 150, "runs with an estimate: {}", all.runs);
    // Issue 17's band: an interval that holds too seldom, or far too often.
    assert!((0.90..=0.98).contains(&t), "with t: {t:.3}");
    assert!(z < 0.90, "with z: {z:.3}: t is not what holds the band");
}
