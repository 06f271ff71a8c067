//! Issue 17 item 4: the default scenario's pass (`config/scenarios/default.toml`, at
//! bearing level: `sonorient::simulate::bearing_level`, the bearings the chain reports
//! straight from the true geometry with errors of the Cramer-Rao size, and the GPS fixes)
//! fed to the sine estimator in time order as the daemon feeds it, over
//! seeds. At every checkpoint (10%, 20%, ..., 100% of the run) the published 95% interval
//! must hold the truth (the simulator's orientation, not the estimator's) in at least 90%
//! of the seeds. Before the lag's profile (`orientation::sine::lag_profile`) the interval
//! on the first leg, where the lag and the orientation trade, was too tight.

use sonorient::base::angle::interval_holds;
use sonorient::config::Config;
use sonorient::orientation::sine::terms::ModelTerms;
use sonorient::orientation::sine::SineEstimator;
use sonorient::orientation::Estimate;
use sonorient::simulate::bearing_level::{simulate_bearings, BearingScenario};

const SEEDS: u64 = 20;
const CHECKPOINTS: usize = 10;

/// Per checkpoint: (seeds whose interval held the truth, mean half-width deg), and the
/// seeds whose interval held it at every checkpoint.
fn coverage(terms: ModelTerms) -> ([(u32, f64); CHECKPOINTS], u32) {
    let config = Config::default();
    let mut held = [(0u32, 0.0f64); CHECKPOINTS];
    let mut every = 0;
    for seed in 0..SEEDS {
        let s = BearingScenario {
            seed: 100 + seed,
            ..BearingScenario::default()
        };
        let truth = s.orientation_deg;
        let run = simulate_bearings(&config, &s);
        let mut e = SineEstimator::with_terms(&config, terms).expect("the default config builds");
        let t0 = run.bearings[0].timestamp_ns;
        let span = (s.duration_s * 1e9) as i64;
        let mut next = 1;
        let mut fi = 0;
        let mut all = true;
        let mut out: Option<Estimate> = None;
        let mut check = |out: &Option<Estimate>, k: usize, all: &mut bool| {
            let ok = out
                .as_ref()
                .and_then(|e| e.ci95_deg)
                .map_or(false, |[lo, hi]| {
                    held[k].1 += (hi - lo) / 2.0 / SEEDS as f64;
                    interval_holds([lo, hi], truth)
                });
            held[k].0 += u32::from(ok);
            *all &= ok;
        };
        for (j, b) in run.bearings.iter().enumerate() {
            while fi < run.fixes.len() && run.fixes[fi].timestamp_ns <= b.timestamp_ns {
                e.add_fix(run.fixes[fi]);
                fi += 1;
            }
            e.add_bearing(b);
            // At a checkpoint, the update complete (the next bearing is of a later one):
            // the refit the daemon publishes then. Refits only there keep the test short;
            // each is a fresh search of the whole lag window, as the daemon's is once
            // the run has grown a tenth (`staged_fit::COARSE_GROWTH`).
            let last = run
                .bearings
                .get(j + 1)
                .is_none_or(|n| n.timestamp_ns != b.timestamp_ns);
            let due = next < CHECKPOINTS
                && b.timestamp_ns - t0 >= next as i64 * span / CHECKPOINTS as i64;
            if !(last && due) {
                continue;
            }
            e.estimate_into(&mut out);
            check(&out, next - 1, &mut all);
            next += 1;
        }
        for f in &run.fixes[fi..] {
            e.add_fix(*f);
        }
        e.estimate_into(&mut out);
        // The last checkpoint: the end of the run (and any the loop did not reach).
        while next <= CHECKPOINTS {
            check(&out, next - 1, &mut all);
            next += 1;
        }
        every += u32::from(all);
    }
    (held, every)
}

fn print(name: &str, (held, every): &([(u32, f64); CHECKPOINTS], u32)) {
    let cells: Vec<String> = held
        .iter()
        .map(|(k, w)| format!("{k}/{SEEDS} +-{w:.2}"))
        .collect();
    eprintln!(
        "{name}: {} | every checkpoint {every}/{SEEDS}",
        cells.join(" | ")
    );
}

#[test]
fn the_interval_holds_the_truth_at_every_checkpoint_in_90_percent_of_the_seeds() {
    let with = coverage(ModelTerms::ALL);
    print("with the lag profile", &with);
    let need = (0.9 * SEEDS as f64).ceil() as u32;
    for (k, (n, _)) in with.0.iter().enumerate() {
        assert!(*n >= need, "checkpoint {}0%: {n} of {SEEDS}", k + 1);
    }
}

/// Without the profile (the covariance's interval alone) the first leg's interval is too
/// tight: the test above would fail.
#[test]
fn without_the_lag_profile_an_early_checkpoint_falls_short() {
    let without = coverage(ModelTerms {
        lag_profile: false,
        ..ModelTerms::ALL
    });
    print("without the lag profile", &without);
    let need = (0.9 * SEEDS as f64).ceil() as u32;
    assert!(without.0.iter().any(|(n, _)| *n < need), "{:?}", without.0);
}
