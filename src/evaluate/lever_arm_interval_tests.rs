//! Issue 12 item 4 / issue 17 item 2: the lever arm left unconfigured is a systematic
//! error of the prediction, which the bearings' own scatter does not show; the interval
//! widens by what an error of `orientation.source_offset_sigma_m` would do. A run of
//! `evaluate`'s own where the lever arm is not configured (loiter 44 of seed 1: 33.6 m
//! forward, 390 to 1150 m off; found among the unconfigured runs of `evaluate --json`
//! with an arm above 28 m): with its uncertainty taken as zero the interval misses the
//! truth, with the default it holds it.

use super::run::final_estimate;
use super::run_seed;
use super::scene::draw;
use crate::base::angle::diff_deg;
use crate::orientation::Estimate;
use crate::simulate::families::RouteFamily;

/// The final estimate of run `index` of `family` (seed 1) with the lever arm's
/// uncertainty `sigma_m` (None: the default config's), the truth and the lever arm.
fn run(family: RouteFamily, index: usize, sigma_m: Option<[f64; 2]>) -> (Estimate, f64, f64) {
    let mut scene = draw(family, run_seed(1, family, index)).expect("a scene");
    assert!(
        !scene.params.lever_arm_configured,
        "an unconfigured lever arm"
    );
    if let Some(sigma) = sigma_m {
        scene.config.orientation.source_offset_sigma_m = sigma;
    }
    let e = final_estimate(&scene, family).expect("an estimate");
    (e, scene.params.orientation_deg, scene.params.lever_arm_m)
}

fn holds(e: &Estimate, truth: f64) -> bool {
    crate::base::angle::interval_holds(e.ci95_deg.expect("an interval"), truth)
}

fn half_width(e: &Estimate) -> f64 {
    e.ci95_deg.map_or(f64::NAN, |[lo, hi]| (hi - lo) / 2.0)
}

#[test]
fn the_interval_holds_an_unconfigured_lever_arm_with_its_uncertainty() {
    let (exact, truth, arm) = run(RouteFamily::Loiter, 44, Some([0.0, 0.0]));
    let (default, _, _) = run(RouteFamily::Loiter, 44, None);
    let error = diff_deg(default.orientation_deg, truth);
    eprintln!(
        "arm {arm:.1} m: error {error:+.4}; sigma 0 +-{:.4}, default +-{:.4}",
        half_width(&exact),
        half_width(&default)
    );
    // The fit holds the arm at 0 either way: the same estimate.
    assert!((exact.orientation_deg - default.orientation_deg).abs() < 1e-9);
    // Measured -0.148 deg; +-0.043 with sigma 0, +-0.62 with the default [25, 5] m (the
    // refits' response is about 3 times what the fit does to a real lever-arm error:
    // conservative, see README).
    assert!(error.abs() > 0.05 && error.abs() < 0.45, "error {error}");
    assert!(!holds(&exact, truth), "sigma 0: +-{}", half_width(&exact));
    assert!(
        holds(&default, truth),
        "default: +-{}",
        half_width(&default)
    );
    assert!(
        half_width(&default) < 1.2,
        "default: +-{}",
        half_width(&default)
    );
}
