//! The next leg (`next_leg`) against references: a brute force over every degree of
//! course, and the bearing-level simulator (its own geometry, not the estimator's model)
//! run on the advised leg and on others, whose fitted half-width the prediction must
//! match and whose advised leg must do best.

use super::*;
use crate::config::{Config, Method};
use crate::simulate::bearing_level::{feed_run, simulate_bearings, BearingScenario};

/// The first leg: the default scene's start, straight towards the East-South-East for
/// `first_s`, then (if `course_deg`) `next_leg::LEG_S` on that course.
fn scene(seed: u64, first_s: f64, course_deg: Option<f64>) -> BearingScenario {
    let mut s = BearingScenario {
        seed,
        ..BearingScenario::default()
    };
    let a = [-200.0, 900.0];
    let (dx, dy) = (700.0f64, -150.0f64);
    let k = s.speed_mps * first_s / dx.hypot(dy);
    let b = [a[0] + k * dx, a[1] + k * dy];
    s.route_m = vec![a, b];
    s.duration_s = first_s;
    if let Some(c) = course_deg {
        let (sx, sy) = c.to_radians().sin_cos();
        // Past the leg's end, so the route does not stop the ship short.
        let l = s.speed_mps * (next_leg::LEG_S + 30.0);
        s.route_m.push([b[0] + l * sx, b[1] + l * sy]);
        s.duration_s = first_s + next_leg::LEG_S;
    }
    s
}

fn config() -> Config {
    let mut c = Config::default();
    c.orientation.method = Method::Sine;
    // The simulated lever arm ([0, 0]) known exactly: the interval is the bearings'.
    c.orientation.source_offset_sigma_m = [0.0, 0.0];
    c
}

/// The fitted estimator of `s`, planned at its end.
fn fitted(c: &Config, s: &BearingScenario) -> (SineEstimator, Estimate) {
    let run = simulate_bearings(c, s);
    let mut e = SineEstimator::from_config(c).unwrap();
    feed_run(&mut e, &run, false);
    let mut out = None;
    e.estimate_into(&mut out);
    e.plan_next_leg();
    e.last_estimate_into(&mut out);
    (e, out.expect("an estimate"))
}

fn half_width(e: &Estimate) -> f64 {
    let [lo, hi] = e.ci95_deg.unwrap();
    (hi - lo) / 2.0
}

const FIRST_S: f64 = 150.0;

#[test]
fn the_advised_course_is_the_brute_force_best_and_predicts_the_fitted_half_width() {
    let c = config();
    let (mut e, now) = fitted(&c, &scene(1, FIRST_S, None));
    let leg = now.progress.unwrap().next_leg.expect("a next leg planned");
    // Brute force: every degree of course, with the same information.
    let mut fine = (f64::INFINITY, 0.0);
    for k in 0..360 {
        let course = k as f64;
        let h = e.predicted_half_width_deg(course).unwrap();
        if h < fine.0 {
            fine = (h, course);
        }
    }
    let straight = e.predicted_half_width_deg(leg.present_course_deg).unwrap();
    eprintln!(
        "now +-{:.3} deg; advised {leg:?}; the 1-deg best +-{:.4} at {}; straight on +-{straight:.4}",
        half_width(&now),
        fine.0,
        fine.1
    );
    // Measured: now +-0.225 deg; advised 240 deg, +-0.0140; the 1-degree best +-0.0137 at
    // 248; straight on +-0.0655. The candidates (15 deg apart) leave at most a few per
    // cent to the finest course.
    assert!(leg.half_width_deg <= 1.05 * fine.0, "{leg:?} {fine:?}");
    assert!(leg.half_width_deg < straight, "{leg:?} {straight}");

    // The bearing-level simulator on the advised leg, straight on, the reciprocal and a
    // 90 deg turn, over seeds: the fitted half-width and the prediction.
    let courses = [
        ("advised", leg.course_deg),
        ("straight", leg.present_course_deg),
        ("reciprocal", (leg.present_course_deg + 180.0) % 360.0),
        ("starboard 90", (leg.present_course_deg + 90.0) % 360.0),
    ];
    let seeds = [1u64, 2, 3, 4];
    let mut reached = [0.0f64; 4];
    let mut predicted = [0.0f64; 4];
    for seed in seeds {
        let (mut first, _) = fitted(&c, &scene(seed, FIRST_S, None));
        for (k, &(_, course)) in courses.iter().enumerate() {
            predicted[k] += first.predicted_half_width_deg(course).unwrap() / seeds.len() as f64;
            let (_, after) = fitted(&c, &scene(seed, FIRST_S, Some(course)));
            reached[k] += half_width(&after) / seeds.len() as f64;
        }
    }
    for (k, (name, course)) in courses.iter().enumerate() {
        eprintln!(
            "{name:>12} course {course:5.1}: predicted +-{:.4} deg, reached +-{:.4} (ratio {:.2})",
            predicted[k],
            reached[k],
            reached[k] / predicted[k]
        );
    }
    // Measured (means over the seeds), predicted / reached: advised +-0.0336 / 0.0244,
    // straight on 0.0643 / 0.0637, reciprocal 0.0362 / 0.0263, 90 deg to starboard
    // 0.0732 / 0.0832. The advised leg reaches the narrowest interval of those simulated
    // (within 10%).
    let best = reached.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(reached[0] <= 1.1 * best, "{reached:?}");
    assert!(reached[0] < 0.7 * reached[1], "{reached:?}");
    // The prediction matches what the fit reaches after the turning legs.
    for k in [0, 2, 3] {
        let ratio = reached[k] / predicted[k];
        assert!((0.5..2.0).contains(&ratio), "{}: {ratio}", courses[k].0);
    }
}
