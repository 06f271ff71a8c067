//! Issue 12 item 4 / issue 17 item 2: under `orientation.elevation = "auto"` the interval
//! also holds the height model's when the constant one is chosen. A run of `evaluate`'s
//! own (u-turn 72 of seed 1: the source 93 m above the array's plane, 2.0 to 2.6 km off,
//! where the elevation changes too little for the evidence to pass its threshold): the
//! published interval is the constant fit's widened by the height model's, and holds the
//! truth.

use super::run::final_estimate;
use super::run_seed;
use super::scene::draw;
use crate::config::ElevationModel;
use crate::orientation::{Estimate, EstimateDetail};
use crate::simulate::families::RouteFamily;

fn run(elevation: ElevationModel) -> (Estimate, f64) {
    let family = RouteFamily::UTurn;
    let seed = run_seed(1, family, 72);
    let mut scene = draw(family, seed).expect("a scene");
    assert!(
        scene.params.source_height_m.is_some(),
        "a fixed-height scene"
    );
    scene.config.orientation.elevation = elevation;
    let e = final_estimate(&scene, family).expect("an estimate");
    (e, scene.params.orientation_deg)
}

fn holds(e: &Estimate, truth: f64) -> bool {
    crate::base::angle::interval_holds(e.ci95_deg.expect("an interval"), truth)
}

#[test]
fn the_interval_covers_the_height_model_when_auto_chooses_constant() {
    let (auto, truth) = run(ElevationModel::Auto);
    let (constant, _) = run(ElevationModel::Constant);
    let EstimateDetail::Sine {
        elevation_model, ..
    } = auto.detail
    else {
        panic!("a sine estimate");
    };
    let width = |e: &Estimate| e.ci95_deg.map_or(f64::NAN, |[lo, hi]| hi - lo);
    eprintln!(
        "auto ({elevation_model:?}): {:.4} [{:?}], width {:.4}; constant: {:.4} [{:?}], \
         width {:.4}; truth {truth:.4}",
        auto.orientation_deg,
        auto.ci95_deg,
        width(&auto),
        constant.orientation_deg,
        constant.ci95_deg,
        width(&constant)
    );
    assert_eq!(elevation_model, ElevationModel::Constant);
    // The same constant fit: the same estimate.
    assert!((auto.orientation_deg - constant.orientation_deg).abs() < 1e-9);
    // The height model's part of the interval: measured 0.135 deg wide against the
    // constant fit's 0.056. Before the lag profile (issue 17) the constant interval alone
    // missed the truth here; widened over the lag's profile it holds it, 0.005 deg inside
    // its end.
    assert!(
        width(&auto) > 1.5 * width(&constant),
        "the height model's part"
    );
    assert!(holds(&auto, truth), "the interval with the height model's");
}
