//! Issue 17 item 4 in the time domain: the shipped default scenario
//! (`config/scenarios/default.toml`, the pass `demo` and `simulate --live` run) through the
//! pipeline the daemon runs (`Pipeline`, fed the simulator's frames and fixes in time order,
//! with the default config), over 20 seeds of its noise. Simulated as `evaluate` does: 23
//! channels (those the subarray reads) and the evaluation's knot spacing
//! (`EVALUATION_KNOT_SAMPLES`). At every checkpoint (10%, 20%, ...,
//! 100% of the run) the published 95% interval must hold the truth (the simulator's
//! orientation, which places every sensor and the ship in 3-D) in at least 90% of the seeds.
//! `tests/integration/coverage_over_run.rs` is the same pass at bearing level, where the
//! terms can be switched off one by one.

use crate::config::Config;
use crate::simulate::families::RouteFamily;
use crate::simulate::Scenario;

use crate::pipeline::Discard;

use super::run::{feed_until, scratch_record, CHECKPOINTS};
use super::scene::{Scene, SceneParams};

const SEEDS: u64 = 20;

/// The default scenario with the noise of `seed`, and the default config with only the
/// channels its subarray reads (the 23 of 32 from channel 0: the other 9 are never read,
/// and would add 40% to the simulation).
fn default_scene(seed: u64) -> Scene {
    let mut config = Config::default();
    config.array.channels = config.array.first_channel + config.array.sensors;
    let scenario = Scenario {
        seed,
        ..Scenario::default()
    };
    let route = &scenario.ship.route_m;
    let ranges = route.windows(2).map(|w| segment_ranges_m(w[0], w[1]));
    let (min_range_m, max_range_m) = ranges.fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
        (lo.min(r.0), hi.max(r.1))
    });
    let params = SceneParams {
        orientation_deg: scenario.orientation_deg,
        duration_s: scenario.duration_s,
        clock_offset_s: scenario.clock_offset_s,
        frequencies_hz: scenario.tonals.iter().map(|t| t.frequency_hz).collect(),
        snr_db_at_1km: scenario.tonals.iter().map(|t| t.snr_db_at_1km).collect(),
        gps_noise_m: scenario.gps_noise_m,
        fix_rate_hz: 1.0 / scenario.fix_interval_s,
        elevation_deg: scenario
            .source_height_m
            .is_none()
            .then_some(scenario.elevation_deg),
        source_height_m: scenario.source_height_m,
        lever_arm_m: scenario.ship.source_offset_m[0],
        lever_arm_configured: false,
        speed_mps: scenario.ship.speed_mps,
        min_range_m,
        max_range_m,
    };
    Scene {
        params,
        scenario,
        config,
    }
}

/// The least and greatest horizontal range of the segment a-b from the array (the origin).
fn segment_ranges_m(a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (-(a[0] * d[0] + a[1] * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let nearest = f64::hypot(a[0] + t * d[0], a[1] + t * d[1]);
    (nearest, f64::hypot(a[0], a[1]).max(f64::hypot(b[0], b[1])))
}

/// Per checkpoint: the seeds with an estimate, those whose interval held the truth, and
/// the half-widths and errors (deg) of those with an estimate.
#[derive(Debug, Default, Clone)]
struct Column {
    estimates: u32,
    held: u32,
    half_deg: Vec<f64>,
    error_deg: Vec<f64>,
}

/// Measured (seeds 1 to 20, 77 to 97 s on two threads): every seed has an estimate at
/// every checkpoint and every interval held the truth. At 10% to 100% of the run the
/// median half-widths are 15.9, 3.2, 1.19, 1.09, 0.70, 0.45, 0.36, 0.41, 0.24 and
/// 0.23 deg, the rms errors 6.6, 0.57, 0.12, 0.13, 0.09, 0.09, 0.07, 0.03, 0.012 and
/// 0.013 deg. Wide on the first leg, where the lag and the orientation trade; at the end
/// 0.21 of the 0.23 deg is the default config's lever-arm uncertainty
/// (`orientation.source_offset_sigma_m` = [25, 5] m), which the simulated ship, its
/// noise at the antenna, does not use up; the readout says so ("the lever arm's
/// uncertainty is most of the interval").
#[test]
fn the_default_pass_holds_the_truth_at_every_checkpoint() {
    let seeds: Vec<u64> = (1..=SEEDS).collect();
    let records: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2))
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|&seed| {
                            let scene = default_scene(seed);
                            let mut record = scratch_record(RouteFamily::Straight);
                            let end = feed_until(&scene, &mut record, &mut Discard, CHECKPOINTS);
                            (seed, record, end.map(|e| e.orientation_deg))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a thread's seeds"))
            .collect()
    });
    let mut columns = vec![Column::default(); CHECKPOINTS];
    for (seed, record, end) in &records {
        assert!(end.is_ok(), "seed {seed}: no estimate at the end: {end:?}");
        assert_eq!(record.checkpoints.len(), CHECKPOINTS, "seed {seed}");
        for (column, checkpoint) in columns.iter_mut().zip(&record.checkpoints) {
            let Some(e) = &checkpoint.estimate else {
                continue;
            };
            column.estimates += 1;
            column.held += u32::from(e.covered);
            column.half_deg.extend(e.half_width_deg);
            column.error_deg.push(e.error_deg);
            if !e.covered {
                eprintln!(
                    "seed {seed} at {:.0}%: error {:+.3} deg, interval {:?}",
                    100.0 * checkpoint.fraction,
                    e.error_deg,
                    e.ci95_deg
                );
            }
        }
    }
    let mut medians = Vec::with_capacity(CHECKPOINTS);
    for (k, c) in columns.iter_mut().enumerate() {
        let rms =
            (c.error_deg.iter().map(|e| e * e).sum::<f64>() / c.error_deg.len() as f64).sqrt();
        let median = crate::base::stats::median(&mut c.half_deg).unwrap_or(f64::NAN);
        eprintln!(
            "{}%: {} estimates, {} held, median half-width {median:.3} deg, rms error {rms:.3} deg",
            10 * (k + 1),
            c.estimates,
            c.held,
        );
        medians.push(median);
    }
    for (k, c) in columns.iter().enumerate() {
        // 90% of the seeds, as the issue asks: a seed with no estimate yet counts as one
        // whose interval did not hold (none had none when measured).
        assert!(
            c.held * 10 >= 9 * SEEDS as u32,
            "{}%: the interval held the truth in {} of {SEEDS} seeds ({} with an estimate)",
            10 * (k + 1),
            c.held,
            c.estimates
        );
    }
    // Held, and not by being wide once the pass is done: within 3x of the measured 0.23.
    let last = medians[CHECKPOINTS - 1];
    assert!(last < 0.7, "median half-width at the end {last:.3} deg");
}
