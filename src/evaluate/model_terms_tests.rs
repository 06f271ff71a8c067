//! Issue 12 item 6: every model term the README says matters, switched off in turn on a
//! time-domain run (the simulator: every sensor at its own 3-D distance and retarded
//! time, nothing of the estimator's model), must make the error grow; with them all the
//! error stays small. The bearings and fixes of each scene are computed once by the
//! pipeline and fed again to an estimator of each variant.

use std::sync::OnceLock;

use crate::base::angle::diff_deg;
use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{Config, ElevationModel};
use crate::orientation::sine::terms::ModelTerms;
use crate::orientation::sine::SineEstimator;
use crate::orientation::{Estimate, EstimateDetail, Estimator};
use crate::pipeline::{Pipeline, PipelineOptions, Refine, Sink};
use crate::simulate::{Scenario, Ship};
use crate::sources::generated::GeneratedSource;
use crate::sources::Source;

/// What the estimator was fed, in order.
#[derive(Clone, Copy)]
pub(super) enum Input {
    Fix(LocalFix),
    Bearing(Bearing),
}

#[derive(Default)]
pub(super) struct Recorder(pub(super) Vec<Input>);

impl Sink for Recorder {
    fn bearing(&mut self, _frequency_index: u32, bearing: &Bearing) {
        self.0.push(Input::Bearing(*bearing));
    }
    fn accepted_fix(&mut self, fix: &LocalFix) {
        self.0.push(Input::Fix(*fix));
    }
}

/// The shipped config on the simulated 23-channel subarray.
fn config() -> Config {
    let mut config = Config::default();
    config.array.channels = 23;
    config
}

/// The default scenario's first two legs (200 s, one turn, where the lag and alpha
/// trade against each other, so that terms of 1e-4 in xi show) at 2048 Hz with 30 dB
/// tonals and no GPS noise: alpha -35.2 deg, psi 12.6 deg, clock 2.1 s.
fn clean_scenario() -> Scenario {
    let mut s = Scenario {
        sample_rate_hz: 2048.0,
        gps_noise_m: 0.0,
        duration_s: 200.0,
        ..Scenario::default()
    };
    for t in &mut s.tonals {
        t.snr_db_at_1km = 30.0;
    }
    s
}

/// The estimator's inputs of `scenario` replayed through the pipeline with `config`.
fn inputs(config: &Config, scenario: &Scenario) -> Vec<Input> {
    let mut source =
        GeneratedSource::new(config, scenario, scenario.duration_s, scenario.duration_s)
            .expect("the scenario simulates");
    let options = PipelineOptions {
        refine: Refine::AtEnd,
        journal: false,
    };
    let mut pipeline = Pipeline::new(config, options).expect("the config builds");
    let mut recorder = Recorder::default();
    while let Ok(Some(arrival)) = source.next_arrival() {
        pipeline.on_arrival(&arrival, &mut recorder);
    }
    recorder.0
}

/// A sine estimator with `config` and `terms` fed `inputs` in order.
pub(super) fn fed(inputs: &[Input], config: &Config, terms: ModelTerms) -> SineEstimator {
    let mut estimator = SineEstimator::with_terms(config, terms).expect("the config builds");
    for input in inputs {
        match input {
            Input::Fix(f) => {
                estimator.add_fix(*f);
            }
            Input::Bearing(b) => {
                estimator.add_bearing(b);
            }
        }
    }
    estimator
}

/// The sine estimate of `inputs` with `config` and `terms`.
fn estimate(inputs: &[Input], config: &Config, terms: ModelTerms) -> Estimate {
    Estimator::estimate(&mut fed(inputs, config, terms)).expect("an estimate")
}

/// The error, degrees, of the sine estimate of `inputs` with `config` and `terms`.
fn error_deg(inputs: &[Input], config: &Config, terms: ModelTerms, truth_deg: f64) -> f64 {
    diff_deg(estimate(inputs, config, terms).orientation_deg, truth_deg)
}

fn clean_inputs() -> &'static [Input] {
    static INPUTS: OnceLock<Vec<Input>> = OnceLock::new();
    INPUTS.get_or_init(|| inputs(&config(), &clean_scenario()))
}

#[test]
fn every_chain_term_matters_on_a_clean_time_domain_run() {
    let (inputs, config, truth) = (clean_inputs(), config(), clean_scenario().orientation_deg);
    let all = error_deg(inputs, &config, ModelTerms::ALL, truth);
    eprintln!("all: {all:+.4} deg");
    // Measured +0.0095 deg with every term; +0.0116 since the course is smoothed (issue
    // 12, the interval's fixes).
    assert!(all.abs() < 0.012, "every term: {all}");
    let off = |f: fn(&mut ModelTerms)| {
        let mut terms = ModelTerms::ALL;
        f(&mut terms);
        error_deg(inputs, &config, terms, truth)
    };
    // Measured without each: the memory's shift of the peak +0.097, the tonal-power
    // weights +0.018, the elevation held at sensor 0 -0.060, the Doppler +0.58; since
    // the course is smoothed +0.082, +0.025, -0.055, +0.58.
    let shift = off(|t| t.memory_shift = false);
    eprintln!("shift: {shift:+.4} deg");
    assert!(shift.abs() > 0.05, "without the memory shift: {shift}");
    let power = off(|t| t.power_weights = false);
    eprintln!("power: {power:+.4} deg");
    assert!(power.abs() > 0.014, "without the power weights: {power}");
    let origin = off(|t| t.elevation_at_sensor0 = false);
    eprintln!("origin: {origin:+.4} deg");
    assert!(origin.abs() > 0.03, "elevation at the centre: {origin}");
    let doppler = off(|t| t.doppler = false);
    eprintln!("doppler: {doppler:+.4} deg");
    assert!(doppler.abs() > 0.2, "without the Doppler: {doppler}");
    // The subarray centre, a config key (the paper's point array when false): -0.024;
    // -0.043 since the course is smoothed.
    let mut point_array = config.clone();
    point_array.orientation.bearings_from_subarray_centre = false;
    let centre = error_deg(inputs, &point_array, ModelTerms::ALL, truth);
    eprintln!("centre: {centre:+.4} deg");
    assert!(centre.abs() > 0.016, "the bearings at sensor 0: {centre}");
}

#[test]
fn the_lever_arm_elevation_model_and_lag_window_matter() {
    // A 40 m lever arm aft, configured or not, on the whole default route (three legs,
    // 293 s at 7 m/s; the run ends before the ship stops: the track has no course, and so
    // no lever arm, for a stopped ship, while the simulator keeps the last heading).
    let mut s = clean_scenario();
    s.duration_s = 290.0;
    s.ship.source_offset_m = [-40.0, 0.0];
    let mut with_arm = config();
    with_arm.orientation.source_offset_m = [-40.0, 0.0];
    let inputs_arm = inputs(&with_arm, &s);
    // Measured +0.038 configured, +0.080 not (the lag takes most of it: 7.63 s, the
    // clock's 2.1 s and 40 m at 7 m/s); +0.040 and +0.069 since the course is smoothed;
    // -0.022 and +0.069 since the refinement's range follows its minimum (configured, the
    // lag had stopped at 1.999 s on the range's edge).
    let arm = error_deg(&inputs_arm, &with_arm, ModelTerms::ALL, s.orientation_deg);
    eprintln!("arm: {arm:+.4} deg");
    assert!(arm.abs() < 0.055, "the lever arm configured: {arm}");
    let no_arm = error_deg(&inputs_arm, &config(), ModelTerms::ALL, s.orientation_deg);
    eprintln!("no_arm: {no_arm:+.4} deg");
    assert!(no_arm.abs() > 0.065, "the lever arm left out: {no_arm}");
    // 20 m off: the coarse lag is 5.5 s from the refined one, beyond the refinement's
    // range, which moves after its minimum (`staged_fit`). Measured +0.0245; +0.40 while
    // the refinement stopped on its range's edge.
    let mut off_20 = config();
    off_20.orientation.source_offset_m = [-20.0, 0.0];
    let arm_off = error_deg(&inputs_arm, &off_20, ModelTerms::ALL, s.orientation_deg);
    eprintln!("arm 20 m off: {arm_off:+.4} deg");
    assert!(arm_off.abs() < 0.05, "the lever arm 20 m off: {arm_off}");

    // A seafloor array under a surface ship 380 to 1270 m off, 53 m above the array's
    // plane (the elevation from 8 to 2.4 deg), the acquisition clock 2.4 s behind GPS.
    let seafloor = Scenario {
        orientation_deg: 20.0,
        elevation_deg: 0.0,
        source_height_m: Some(53.0),
        clock_offset_s: -2.4,
        duration_s: 360.0,
        ship: Ship {
            speed_mps: 7.0,
            route_m: vec![
                [-900.0, 500.0],
                [300.0, 350.0],
                [700.0, -300.0],
                [1200.0, -400.0],
            ],
            source_offset_m: [0.0, 0.0],
        },
        ..clean_scenario()
    };
    let inputs_floor = inputs(&config(), &seafloor);
    let truth = seafloor.orientation_deg;
    // `elevation = "auto"` (the default) chooses the height model: measured -0.0012 deg,
    // h 53.5 m, the lag -2.398 s.
    let auto = estimate(&inputs_floor, &config(), ModelTerms::ALL);
    let error = diff_deg(auto.orientation_deg, truth);
    eprintln!("seafloor auto: {error:+.4} deg, lag {:.3} s", auto.lag_s);
    assert!(error.abs() < 0.005, "auto: {error}");
    assert!((auto.lag_s + 2.4).abs() < 0.05, "lag {}", auto.lag_s);
    let EstimateDetail::Sine {
        elevation_model,
        source_height_m,
        ..
    } = auto.detail
    else {
        panic!("a sine estimate: {:?}", auto.detail);
    };
    assert_eq!(elevation_model, ElevationModel::Height);
    let h = source_height_m.expect("the fitted height");
    assert!((h - 53.0).abs() < 2.0, "h {h}");
    // The paper's constant eta instead: -0.025 deg.
    let mut constant = config();
    constant.orientation.elevation = ElevationModel::Constant;
    let constant = error_deg(&inputs_floor, &constant, ModelTerms::ALL, truth);
    eprintln!("constant: {constant:+.4} deg");
    assert!(constant.abs() > 0.015, "constant elevation: {constant}");
    // The old lag window, [0, 12] s: the lag sits on its edge at 0, -0.35 deg.
    let mut old_window = config();
    old_window.orientation.lag_window_s = [0.0, 12.0];
    let old_window = error_deg(&inputs_floor, &old_window, ModelTerms::ALL, truth);
    eprintln!("old_window: {old_window:+.4} deg");
    assert!(old_window.abs() > 0.2, "lag window [0, 12] s: {old_window}");
}
