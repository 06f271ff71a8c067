//! Issue 12 items 1 and 2 at bearing level (fast; the time-domain evidence is
//! tests/integration/lag_elevation.rs): the lag found with no prior over the whole window
//! on short runs, the coarse step fine enough that the coarse score has no minimum it
//! misses, and the elevation models.

use super::*;
use crate::base::angle::wrap_deg;
use crate::config::{Config, ElevationModel, SourceHeight};
use crate::simulate::bearing_level::{feed_run, simulate_bearings, BearingScenario};

/// The estimator of `config` fed `s`'s run.
fn fitted(config: &Config, s: &BearingScenario) -> SineEstimator {
    let run = simulate_bearings(config, s);
    let mut e = SineEstimator::from_config(config).unwrap();
    feed_run(&mut e, &run, false);
    e.refit();
    e
}

fn estimate(e: &SineEstimator) -> Estimate {
    let mut out = None;
    e.last_estimate_into(&mut out);
    out.unwrap()
}

#[test]
fn on_short_runs_the_coarse_search_misses_no_minimum() {
    // The first 100 s and 160 s of the default pass (one turn at 101 s), clock offsets
    // across the window. For each, the coarse score (`staged_fit::coarse_score`) scanned
    // at 0.1 s over the whole window has its global minimum within one coarse step of
    // the fitted lag (so the coarse grid's best point is next to it and the refinement
    // reaches it), and the fitted lag is near the truth. Measured: fine minimum to fit
    // at most 0.6 s (a 2 s step), the lag within 0.07 s of the offset, alpha within
    // 0.1 deg at 100 s.
    let config = Config::default();
    let step = config.orientation.lag_coarse_step_s;
    let mut rows = Vec::new();
    for duration_s in [100.0, 160.0, 220.0] {
        for offset in [-27.0, -11.3, -2.4, 0.0, 3.7, 17.0, 28.5] {
            let s = BearingScenario {
                duration_s,
                clock_offset_s: offset,
                ..BearingScenario::default()
            };
            let mut e = fitted(&config, &s);
            let fit = *e.fit(0).expect("a fit");
            let epoch = e.epoch_ns.unwrap();
            e.track.contiguous();
            let bearings = e.bearings[0].make_contiguous();
            e.ws.load(bearings, epoch);
            let n = fit::unit(fit.m);
            let (lo, hi) = (e.settings.lag_lo_s, e.settings.lag_hi_s);
            let mut best = (f64::INFINITY, lo);
            let mut lag = lo;
            while lag <= hi {
                let (v, _) = staged_fit::coarse_score(
                    &mut e.ws,
                    &e.track,
                    &e.settings,
                    lag,
                    n,
                    fit.elevation,
                    fit.eta,
                );
                if v < best.0 {
                    best = (v, lag);
                }
                lag += 0.1;
            }
            let alpha_err = wrap_deg(fit.alpha_deg - s.orientation_deg);
            eprintln!(
                "{duration_s} s, clock {offset:+}: fit lag {:.3}, fine coarse minimum {:.1}, \
                 alpha {alpha_err:+.3} deg",
                fit.lag_s, best.1
            );
            rows.push((duration_s, offset, fit.lag_s, best.1, alpha_err));
        }
    }
    for (duration_s, offset, lag, fine, _) in rows {
        assert!(
            (fine - lag).abs() < step,
            "{duration_s} s, clock {offset}: fine minimum {fine} vs fit {lag}"
        );
        // With one turn in the fit (220 s; at 100 s and 160 s the overlap of bearings and
        // fixes is one straight pass for the larger offsets, where lag and alpha trade
        // against each other whatever the search: the narrow [0, 12] s window gives the
        // same there, measured) the lag is near the offset.
        if duration_s > 200.0 {
            assert!(
                (lag - offset).abs() < 1.5,
                "{duration_s} s, clock {offset}: {lag}"
            );
        }
    }
}

/// A seafloor array under a surface ship: the source 55 m above the array's plane, the
/// ship 320 to 1280 m off (the elevation from 10 deg to 2.5 deg): South past the
/// array's West side, then West, 293 s at 7 m/s.
fn seafloor() -> BearingScenario {
    BearingScenario {
        source_height_m: Some(55.0),
        clock_offset_s: -2.4,
        duration_s: 300.0,
        route_m: vec![[-200.0, 1250.0], [-200.0, 250.0], [-1250.0, 250.0]],
        ..BearingScenario::default()
    }
}

fn model_of(e: &Estimate) -> (ElevationModel, Option<f64>, Option<f64>) {
    match e.detail {
        EstimateDetail::Sine {
            elevation_model,
            source_height_m,
            elevation_evidence,
            ..
        } => (elevation_model, source_height_m, elevation_evidence),
        _ => panic!("not sine"),
    }
}

#[test]
fn auto_takes_the_height_model_under_a_fixed_height_and_the_constant_one_otherwise() {
    let config = Config::default();
    let s = seafloor();
    let e = estimate(&fitted(&config, &s));
    let (model, h, evidence) = model_of(&e);
    let err = wrap_deg(e.orientation_deg - s.orientation_deg);
    let [lo, hi] = e.ci95_deg.unwrap();
    eprintln!(
        "seafloor, auto: {model:?}, h {h:?}, evidence {evidence:?}, error {err:+.4} deg, \
         lag {:.3}, 95% [{lo:.3}, {hi:.3}]",
        e.lag_s
    );
    assert_eq!(model, ElevationModel::Height);
    assert!((h.unwrap() - 55.0).abs() < 10.0, "h {h:?}");
    // Measured -0.059 deg. The bearing-level simulator takes the Doppler's velocity and
    // the heading as the chord of the route over +-10 s, which at this route's 90 deg
    // corner the estimator's old course (the chord over ten fixes either side) matched
    // exactly (-0.0012 deg then) and its smoothed course does not; on the time-domain
    // seafloor run (`evaluate::model_terms_tests`, physics) the error is within 0.005.
    assert!(err.abs() < 0.12, "error {err}");
    assert!(evidence.unwrap() > 50.0, "{evidence:?}");
    let f = &e.per_frequency[0];
    let FrequencyDetail::Sine {
        sigma_source_height_m,
        ..
    } = f.detail
    else {
        panic!()
    };
    assert!(sigma_source_height_m.unwrap() > 0.0);

    // The same with the constant model forced.
    let mut constant = config.clone();
    constant.orientation.elevation = ElevationModel::Constant;
    let c = estimate(&fitted(&constant, &s));
    let err_c = wrap_deg(c.orientation_deg - s.orientation_deg);
    eprintln!(
        "seafloor, constant: error {err_c:+.4} deg, lag {:.3}",
        c.lag_s
    );
    assert_eq!(model_of(&c).0, ElevationModel::Constant);

    // The paper-like scene (constant 12.6 deg at sensor 0): the constant model.
    let d = BearingScenario::default();
    let e = estimate(&fitted(&config, &d));
    let (model, h, evidence) = model_of(&e);
    let err = wrap_deg(e.orientation_deg - d.orientation_deg);
    eprintln!("default, auto: {model:?}, h {h:?}, evidence {evidence:?}, error {err:+.4} deg");
    assert_eq!(model, ElevationModel::Constant);
    assert!(evidence.unwrap() < 10.83, "{evidence:?}");
}

#[test]
fn a_given_height_is_taken_as_it_is() {
    let mut config = Config::default();
    config.orientation.elevation = ElevationModel::Height;
    config.orientation.source_height_m = SourceHeight::Metres(55.0);
    let s = seafloor();
    let e = estimate(&fitted(&config, &s));
    let (model, h, evidence) = model_of(&e);
    let err = wrap_deg(e.orientation_deg - s.orientation_deg);
    eprintln!("seafloor, given 55 m: error {err:+.4} deg");
    assert_eq!(model, ElevationModel::Height);
    assert_eq!(h, Some(55.0));
    assert_eq!(evidence, None);
    // Measured -0.059 deg. The bearing-level simulator takes the Doppler's velocity and
    // the heading as the chord of the route over +-10 s, which at this route's 90 deg
    // corner the estimator's old course (the chord over ten fixes either side) matched
    // exactly (-0.0012 deg then) and its smoothed course does not; on the time-domain
    // seafloor run (`evaluate::model_terms_tests`, physics) the error is within 0.005.
    assert!(err.abs() < 0.12, "error {err}");
}
