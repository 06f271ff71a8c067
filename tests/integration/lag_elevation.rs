//! Issue 12, items 1 and 2, on time-domain runs (`sonorient::simulate`: every sensor hears
//! the ship at its own retarded time over its own 3-D distance, 1/r spreading, white
//! noise, GPS noise), replayed with the shipped config: clock offsets of either sign are
//! found with no prior over `orientation.lag_window_s`, and `orientation.elevation =
//! "auto"` takes the constant model on the paper-like scene and the height model on a
//! seafloor array under a surface ship.

use crate::common;

use sonorient::base::angle::diff_deg;
use sonorient::config::{Config, ElevationModel};
use sonorient::orientation::{Estimate, EstimateDetail, FrequencyDetail};
use sonorient::replay::{replay, ReplayInput};
use sonorient::simulate::{simulate, Scenario};

/// The estimate of `scenario` simulated and replayed with `configs` (the same run each).
fn estimates(scenario: &Scenario, configs: &[Config]) -> Vec<Estimate> {
    let dir = common::scratch();
    let summary = simulate(&configs[0], scenario, dir.path()).unwrap();
    let input = ReplayInput {
        wav: summary.frames_path.clone(),
        start_ns: summary.truth.start_ns,
        gps: summary.track_path.clone(),
    };
    configs
        .iter()
        .map(|c| replay(c, &input, &mut |_, _| {}).unwrap().estimate)
        .collect()
}

/// (orientation error deg, lag error s, the combined elevation model, mean height).
fn errors(e: &Estimate, s: &Scenario) -> (f64, f64, ElevationModel, Option<f64>) {
    let EstimateDetail::Sine {
        elevation_model,
        source_height_m,
        ..
    } = e.detail
    else {
        panic!("not a sine estimate: {e:?}");
    };
    (
        diff_deg(e.orientation_deg, s.orientation_deg),
        e.lag_s - s.clock_offset_s,
        elevation_model,
        source_height_m,
    )
}

fn per_frequency_evidence(e: &Estimate) -> Vec<(f64, Option<f64>, Option<f64>)> {
    e.per_frequency
        .iter()
        .map(|f| match f.detail {
            FrequencyDetail::Sine {
                elevation_evidence,
                source_height_m,
                ..
            } => (f.frequency_hz, elevation_evidence, source_height_m),
            FrequencyDetail::Paper { .. } => (f.frequency_hz, None, None),
        })
        .collect()
}

/// The default scene with the acquisition clock `offset_s` off GPS.
fn clock_case(offset_s: f64, alpha_bound_deg: f64, lag_bound_s: f64) {
    let s = Scenario {
        clock_offset_s: offset_s,
        ..Scenario::default()
    };
    let e = &estimates(&s, &[Config::default()])[0];
    let (err, lag_err, model, h) = errors(e, &s);
    let [lo, hi] = e.ci95_deg.unwrap();
    eprintln!(
        "clock {offset_s:+} s: error {err:+.4} deg, lag {:.3} s (off {lag_err:+.3}), 95% \
         [{lo:.3}, {hi:.3}], elevation {model:?} {h:?}, evidence {:?}",
        e.lag_s,
        per_frequency_evidence(e)
    );
    for f in &e.per_frequency {
        eprintln!(
            "  {} Hz: {:+.4} deg, lag {:.3} s",
            f.frequency_hz,
            diff_deg(f.orientation_deg, s.orientation_deg),
            f.lag_s
        );
    }
    assert!(
        err.abs() < alpha_bound_deg,
        "clock {offset_s}: error {err} deg"
    );
    assert!(
        lag_err.abs() < lag_bound_s,
        "clock {offset_s}: lag off by {lag_err} s"
    );
}

// Measured (seeded scene, 3 frequencies): errors -0.016, +0.001, -0.013, -0.015, -0.010
// deg and lags off by +0.025, -0.010, +0.024, +0.038, +0.024 s at -20, -2.4, 0, +7.3,
// +25 s; the default scene's constant-model evidence 0.9 to 5.6 (mean over the
// frequencies). The old [0, 12] s window put the fit of a clock behind GPS on its edge
// (issue 12: -0.71 deg at -2.4 s).
#[test]
fn a_clock_20_s_behind_gps_is_found() {
    clock_case(-20.0, 0.05, 0.1);
}

#[test]
fn a_clock_2_4_s_behind_gps_is_found() {
    clock_case(-2.4, 0.05, 0.1);
}

#[test]
fn a_clock_on_gps_is_found() {
    clock_case(0.0, 0.05, 0.1);
}

#[test]
fn a_clock_7_3_s_ahead_of_gps_is_found() {
    clock_case(7.3, 0.05, 0.1);
}

#[test]
fn a_clock_25_s_ahead_of_gps_is_found() {
    clock_case(25.0, 0.05, 0.1);
}

/// A seafloor array under a surface ship: the source 55 m above the array's plane, the
/// ship 320 to 1280 m off, so the elevation runs from 10 deg to 2.5 deg: South past the
/// array's West side, then West, 293 s at 7 m/s.
fn seafloor() -> Scenario {
    let mut s = Scenario {
        elevation_deg: 0.0,
        source_height_m: Some(55.0),
        clock_offset_s: -2.4,
        duration_s: 300.0,
        ..Scenario::default()
    };
    s.ship.route_m = vec![[-200.0, 1250.0], [-200.0, 250.0], [-1250.0, 250.0]];
    s
}

#[test]
fn auto_takes_the_height_model_on_a_seafloor_array() {
    let s = seafloor();
    let mut constant = Config::default();
    constant.orientation.elevation = ElevationModel::Constant;
    let e = estimates(&s, &[Config::default(), constant]);
    let (err, lag_err, model, h) = errors(&e[0], &s);
    let (err_c, lag_err_c, _, _) = errors(&e[1], &s);
    eprintln!(
        "seafloor, auto: error {err:+.4} deg, lag off {lag_err:+.3} s, {model:?}, h {h:?}, \
         evidence {:?}",
        per_frequency_evidence(&e[0])
    );
    eprintln!(
        "seafloor, constant: error {err_c:+.4} deg, lag off {lag_err_c:+.3} s; auto 95% {:?}",
        e[0].ci95_deg
    );
    // Measured: height, h 54.6 m, error -0.029 deg, lag off -0.18 s, evidence 1500 to
    // 5000 per frequency; the constant model forced: -0.19 deg, lag off -1.2 s.
    assert_eq!(model, ElevationModel::Height);
    let h = h.unwrap();
    assert!((h - 55.0).abs() < 2.0, "h {h} m");
    assert!(err.abs() < 0.05, "error {err} deg");
    assert!(lag_err.abs() < 0.5, "lag off {lag_err} s");
    // The constant model, forced, is what the issue measured.
    assert!(err_c.abs() > 0.1, "constant model: error {err_c} deg");
}

#[test]
fn auto_takes_the_constant_model_on_the_paper_like_scene() {
    let s = Scenario::default();
    let e = &estimates(&s, &[Config::default()])[0];
    let (err, lag_err, model, h) = errors(e, &s);
    eprintln!(
        "default scene, auto: error {err:+.4} deg, lag off {lag_err:+.3} s, {model:?}, h \
         {h:?}, evidence {:?}",
        per_frequency_evidence(e)
    );
    assert_eq!(model, ElevationModel::Constant);
    assert!(err.abs() < 0.05, "error {err} deg");
}
