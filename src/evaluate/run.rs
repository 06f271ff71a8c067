//! One evaluation run: the scene simulated in memory (`ScenarioRun`, frames of
//! `FRAME_SAMPLES`) and fed with its fixes, in arrival order, straight into a
//! [`Pipeline`] of the scene's config; the estimate asked for at checkpoints.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::scene::{Scene, SceneParams};
use crate::base::fix::Fix;
use crate::base::frame::FrameView;
use crate::base::time::sample_time_ns;
use crate::orientation::Estimate;
use crate::pipeline::{Arrival, Discard, FrameInput, Pipeline, PipelineOptions, Refine, Sink};
use crate::simulate::families::RouteFamily;
use crate::simulate::ScenarioRun;

/// Samples per channel per frame (the player's default).
const FRAME_SAMPLES: usize = 1024;
/// Checkpoints per run: at 10%, 20%, ..., 100% of its frames.
pub const CHECKPOINTS: usize = 10;

/// The estimate at one checkpoint, against the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointEstimate {
    pub orientation_deg: f64,
    /// Estimate minus truth, wrapped to (-180, 180].
    pub error_deg: f64,
    pub ci95_deg: Option<[f64; 2]>,
    /// Whether the 95% interval holds the truth (false without an interval).
    pub covered: bool,
    pub half_width_deg: Option<f64>,
    pub lag_s: f64,
    /// Lag found minus the clock offset (the sine lag is the clock offset alone).
    pub lag_error_s: f64,
    pub eta: f64,
    /// The elevation model the estimate reports choosing, when it says.
    pub elevation_model: Option<String>,
    /// Where the run stood by the estimate's own readout (issue 17 item 3).
    #[serde(default)]
    pub progress: Option<crate::orientation::Progress>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Fraction of the run's frames fed.
    pub fraction: f64,
    pub fixes: u64,
    /// Fixes the fix gate refused so far (a noisy GPS at a high rate looks too fast).
    pub fixes_rejected: u64,
    pub bearings: u64,
    pub estimate: Option<CheckpointEstimate>,
}

/// Everything recorded of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub family: RouteFamily,
    /// Index of the run within its family.
    pub run: usize,
    pub seed: u64,
    /// None when the family drew no route (then `failure` says so).
    pub scene: Option<SceneParams>,
    /// None when no scene was drawn.
    pub truth_deg: Option<f64>,
    /// The estimate at the end (the last checkpoint's), if any.
    pub estimate: Option<CheckpointEstimate>,
    pub checkpoints: Vec<Checkpoint>,
    /// Why there is no estimate: the pipeline's own words, or the simulator's error.
    pub failure: Option<String>,
    /// Wall time of the run on its thread, seconds.
    pub seconds: f64,
}

/// Wraps an angle difference to (-180, 180].
pub fn wrap_deg(x: f64) -> f64 {
    let y = x.rem_euclid(360.0);
    if y > 180.0 {
        y - 360.0
    } else {
        y
    }
}

fn checkpoint_estimate(e: &Estimate, truth_deg: f64, clock_offset_s: f64) -> CheckpointEstimate {
    let error_deg = wrap_deg(e.orientation_deg - truth_deg);
    // Unwrapped as the estimators publish it, and early in a run possibly wider than a
    // turn. Its ends wrapped one by one, as before, such an interval scored as a miss
    // (`--runs 60 --seed 1`, at 10% of the run: 3 to 5 of each family's 50 to 53
    // estimates).
    let covered = e
        .ci95_deg
        .is_some_and(|ci| crate::base::angle::interval_holds(ci, truth_deg));
    let half_width_deg = e.ci95_deg.map(|[lo, hi]| {
        let hi = if hi < lo { hi + 360.0 } else { hi };
        0.5 * (hi - lo)
    });
    CheckpointEstimate {
        orientation_deg: e.orientation_deg,
        error_deg,
        ci95_deg: e.ci95_deg,
        covered,
        half_width_deg,
        lag_s: e.lag_s,
        lag_error_s: e.lag_s - clock_offset_s,
        eta: e.eta,
        elevation_model: elevation_model(e),
        progress: e.progress,
    }
}

/// The elevation model the sine estimate chose ("constant" or "height").
fn elevation_model(e: &Estimate) -> Option<String> {
    match e.detail {
        crate::orientation::EstimateDetail::Sine {
            elevation_model, ..
        } => serde_json::to_value(elevation_model)
            .ok()?
            .as_str()
            .map(str::to_string),
        _ => None,
    }
}

/// Runs `scene` (drawn for `family`, run `index`, `seed`); never panics on a failed run.
pub fn run_scene(family: RouteFamily, index: usize, seed: u64, scene: Option<Scene>) -> RunRecord {
    let t0 = Instant::now();
    let mut record = RunRecord {
        family,
        run: index,
        seed,
        scene: scene.as_ref().map(|s| s.params.clone()),
        truth_deg: scene.as_ref().map(|s| s.params.orientation_deg),
        estimate: None,
        checkpoints: Vec::with_capacity(CHECKPOINTS),
        failure: None,
        seconds: 0.0,
    };
    match scene {
        None => record.failure = Some("the family drew no route within the range band".into()),
        Some(scene) => {
            if let Err(failure) = feed(&scene, &mut record) {
                record.failure = Some(failure);
            }
        }
    }
    record.estimate = record.checkpoints.last().and_then(|c| c.estimate.clone());
    record.seconds = t0.elapsed().as_secs_f64();
    record
}

/// The estimate at the end of `scene` (its checkpoints discarded), or why there is none.
#[cfg(test)]
pub(crate) fn final_estimate(scene: &Scene, family: RouteFamily) -> Result<Estimate, String> {
    feed(scene, &mut scratch_record(family))
}

/// A record to feed a scene into when only the estimate is wanted.
#[cfg(test)]
pub(crate) fn scratch_record(family: RouteFamily) -> RunRecord {
    RunRecord {
        family,
        run: 0,
        seed: 0,
        scene: None,
        truth_deg: None,
        estimate: None,
        checkpoints: Vec::with_capacity(CHECKPOINTS),
        failure: None,
        seconds: 0.0,
    }
}

fn feed(scene: &Scene, record: &mut RunRecord) -> Result<Estimate, String> {
    feed_until(scene, record, &mut Discard, CHECKPOINTS)
}

/// Feeds `scene` through the pipeline into `sink` up to its checkpoint `checkpoints` (of
/// [`CHECKPOINTS`]: the whole run; 0 is taken as 1, the first), recording each in
/// `record`; the estimate then.
pub(crate) fn feed_until(
    scene: &Scene,
    record: &mut RunRecord,
    sink: &mut impl Sink,
    checkpoints: usize,
) -> Result<Estimate, String> {
    let mut run = ScenarioRun::new(&scene.config, &scene.scenario).map_err(|e| e.to_string())?;
    run.set_knot_samples(crate::simulate::EVALUATION_KNOT_SAMPLES);
    let options = PipelineOptions {
        refine: Refine::AtEnd,
        journal: false,
    };
    let mut pipeline = Pipeline::new(&scene.config, options).map_err(|e| e.to_string())?;
    let truth = scene.params.orientation_deg;
    let offset = scene.params.clock_offset_s;
    let fs = run.sample_rate_hz;
    let channels = run.channels;
    let fixes: Vec<Fix> = run.fixes.iter().map(|f| f.fix).collect();
    let frames = run.samples.div_ceil(FRAME_SAMPLES as u64);
    let mut next_fix = 0;
    let mut interleaved = vec![0f32; FRAME_SAMPLES * channels];
    let mut frame = vec![0f32; FRAME_SAMPLES * channels];
    let mut next_checkpoint = 1;
    let mut done = 0u64;
    for index in 0..frames {
        let n = (run.samples - done).min(FRAME_SAMPLES as u64) as usize;
        let end_ns = sample_time_ns(run.start_ns, done + n as u64, fs);
        while let Some(fix) = fixes.get(next_fix).filter(|f| f.timestamp_ns <= end_ns) {
            pipeline.on_arrival(&Arrival::Fix(*fix), sink);
            next_fix += 1;
        }
        run.fill(done, &mut interleaved[..n * channels]);
        for (s, sample) in interleaved[..n * channels]
            .chunks_exact(channels)
            .enumerate()
        {
            for (c, &x) in sample.iter().enumerate() {
                frame[c * n + s] = x;
            }
        }
        let input = FrameInput {
            view: FrameView {
                timestamp_ns: sample_time_ns(run.start_ns, done, fs),
                sample_rate_hz: fs,
                channels,
                first_channel: 0,
                samples_per_channel: n,
                samples: &frame[..n * channels],
            },
            publisher: crate::sources::wav_nmea::FILE_PUBLISHER,
            sequence: index,
        };
        pipeline.on_arrival(&Arrival::Frame(input), sink);
        done += n as u64;
        let fed = index + 1;
        if fed * CHECKPOINTS as u64 >= next_checkpoint * frames {
            if fed == frames {
                pipeline.finish(sink);
            } else {
                pipeline.publish_estimate(sink);
            }
            let counts = pipeline.counts();
            record.checkpoints.push(Checkpoint {
                fraction: fed as f64 / frames as f64,
                fixes: counts.fixes,
                fixes_rejected: counts.fixes_rejected(),
                bearings: counts.bearings,
                estimate: pipeline
                    .estimate()
                    .map(|e| checkpoint_estimate(e, truth, offset)),
            });
            next_checkpoint += 1;
            if next_checkpoint > checkpoints as u64 {
                break;
            }
        }
    }
    pipeline
        .estimate()
        .cloned()
        .ok_or_else(|| pipeline.no_estimate_reason())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_coverage_across_180() {
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
        assert_eq!(wrap_deg(180.0), 180.0);
        let mut e = Estimate::empty(
            crate::config::Method::Sine,
            "test",
            1,
            crate::orientation::EstimateDetail::Sine {
                residual_rms_xi: 0.0,
                bearings_used: 0,
                bearings_downweighted: 0,
                bearings_other_peak: 0,
                refits: 0,
                elevation_model: crate::config::ElevationModel::Constant,
                source_height_m: None,
                elevation_evidence: None,
            },
        );
        e.orientation_deg = 179.9;
        e.ci95_deg = Some([179.8, -179.9]);
        let c = checkpoint_estimate(&e, -179.95, 0.0);
        assert!(c.covered, "{c:?}");
        assert!((c.error_deg + 0.15).abs() < 1e-9, "{}", c.error_deg);
        assert!((c.half_width_deg.unwrap() - 0.15).abs() < 1e-9);
        let c = checkpoint_estimate(&e, 179.7, 0.0);
        assert!(!c.covered);
        // Unwrapped and wider than a turn (endfire run 3 at 10%): it holds any truth
        // (`interval_holds`' own tests: the other cases); its half-width unwrapped.
        e.orientation_deg = 91.397;
        e.ci95_deg = Some([-2652.29, 2849.31]);
        let c = checkpoint_estimate(&e, -88.7, 0.0);
        assert!(c.covered, "{c:?}");
        assert!((c.half_width_deg.unwrap() - 2750.8).abs() < 1e-9);
    }
}

#[cfg(test)]
mod feed_tests {
    use super::super::scene::{user_config, Scene, SceneParams};
    use super::*;
    use crate::simulate::Scenario;

    /// The shipped scenario (three legs, clock 2.1 s ahead) at 2048 Hz on the 23 sensors,
    /// fed in memory: the demo's replay of it finds -35.21 deg (error -0.011 deg).
    #[test]
    fn the_shipped_scenario_fed_in_memory_gives_the_replays_answer() {
        let scenario = Scenario {
            sample_rate_hz: 2048.0,
            ..Scenario::default()
        };
        let frequencies: Vec<f64> = scenario.tonals.iter().map(|t| t.frequency_hz).collect();
        let params = SceneParams {
            orientation_deg: scenario.orientation_deg,
            duration_s: scenario.duration_s,
            clock_offset_s: scenario.clock_offset_s,
            frequencies_hz: frequencies.clone(),
            snr_db_at_1km: scenario.tonals.iter().map(|t| t.snr_db_at_1km).collect(),
            gps_noise_m: scenario.gps_noise_m,
            fix_rate_hz: 1.0 / scenario.fix_interval_s,
            elevation_deg: Some(scenario.elevation_deg),
            source_height_m: None,
            lever_arm_m: 0.0,
            lever_arm_configured: false,
            speed_mps: scenario.ship.speed_mps,
            min_range_m: 0.0,
            max_range_m: 0.0,
        };
        let scene = Scene {
            params,
            config: user_config(&frequencies, None),
            scenario,
        };
        let r = run_scene(RouteFamily::LTurn, 0, 7, Some(scene));
        let e = r.estimate.as_ref().expect("an estimate");
        assert_eq!(r.checkpoints.len(), CHECKPOINTS);
        eprintln!("shipped scenario in memory: {e:?}");
        assert!(e.error_deg.abs() < 0.05, "{e:?}");
        assert!(e.lag_error_s.abs() < 0.2, "{e:?}");
    }
}
