//! Issue 17 item 4, the second test: the next-leg advice (`orientation::sine::next_leg`),
//! applied in the time-domain simulator (`sonorient::simulate`: every sensor hears the
//! ship at its own retarded time over its own distance, white noise, GPS noise), shrinks
//! the interval faster than a fixed plan. A first straight leg is simulated and replayed;
//! its estimate's advice is taken; then the same scene is simulated with the advised leg
//! after it, and with the fixed plans' legs: straight on (what a crew does without advice)
//! and a 90 deg turn to starboard. Small to keep CI short: one tonal, 1024 Hz, 23 channels.

use crate::common;

use sonorient::base::angle::diff_deg;
use sonorient::config::Config;
use sonorient::orientation::sine::next_leg::LEG_S;
use sonorient::orientation::Estimate;
use sonorient::replay::{replay, ReplayInput};
use sonorient::simulate::{simulate, Scenario, Tonal};

const FIRST_S: f64 = 150.0;

fn config() -> Config {
    let mut c = Config::default();
    c.array.channels = 23;
    c.bearing.frequencies_hz = vec![444.0].into();
    c.bearing.band_hz = [100.0, 500.0];
    // The simulated lever arm ([0, 0]) known exactly: the interval is the bearings' (an
    // unmeasured arm's share does not shrink with bearings, and the advice says so).
    c.orientation.source_offset_sigma_m = [0.0, 0.0];
    c
}

/// The default scene's first leg (East-South-East, 7 m/s) for `FIRST_S`, then a leg of
/// `LEG_S` on `course_deg`.
fn scene(seed: u64, course_deg: Option<f64>) -> Scenario {
    let mut s = Scenario {
        seed,
        sample_rate_hz: 1024.0,
        duration_s: FIRST_S,
        tonals: vec![Tonal {
            frequency_hz: 444.0,
            snr_db_at_1km: 0.0,
        }],
        ..Scenario::default()
    };
    let a = [-200.0, 900.0];
    let (dx, dy) = (700.0f64, -150.0f64);
    let k = s.ship.speed_mps * FIRST_S / dx.hypot(dy);
    let b = [a[0] + k * dx, a[1] + k * dy];
    s.ship.route_m = vec![a, b];
    if let Some(c) = course_deg {
        let (sx, sy) = c.to_radians().sin_cos();
        let l = s.ship.speed_mps * (LEG_S + 30.0);
        s.ship.route_m.push([b[0] + l * sx, b[1] + l * sy]);
        s.duration_s = FIRST_S + LEG_S;
    }
    s
}

fn replayed(c: &Config, s: &Scenario) -> Estimate {
    let dir = common::scratch();
    let summary = simulate(c, s, dir.path()).unwrap();
    let input = ReplayInput {
        wav: summary.frames_path.clone(),
        start_ns: summary.truth.start_ns,
        gps: summary.track_path.clone(),
    };
    replay(c, &input, &mut |_, _| {}).unwrap().estimate
}

fn half_width(e: &Estimate) -> f64 {
    let [lo, hi] = e.ci95_deg.unwrap();
    (hi - lo) / 2.0
}

#[test]
fn the_advised_leg_shrinks_the_interval_faster_than_straight_on_or_a_90_deg_turn() {
    let c = config();
    let seed = 7;
    let first = replayed(&c, &scene(seed, None));
    let p = first.progress.expect("a sine estimate has a progress");
    let leg = p.next_leg.expect("a next leg after the first leg");
    let truth = Scenario::default().orientation_deg;
    eprintln!(
        "first leg: {:+.3} deg (error {:+.3}), +-{:.3}; {}",
        first.orientation_deg,
        diff_deg(first.orientation_deg, truth),
        half_width(&first),
        p.advice()
    );
    let plans = [
        ("advised", leg.course_deg),
        ("straight on", leg.present_course_deg),
        ("90 deg starboard", (leg.present_course_deg + 90.0) % 360.0),
    ];
    let mut reached = Vec::new();
    for (name, course) in plans {
        let e = replayed(&c, &scene(seed, Some(course)));
        let (h, err) = (half_width(&e), diff_deg(e.orientation_deg, truth));
        eprintln!("{name:>16} course {course:5.1}: +-{h:.3} deg, error {err:+.3} deg");
        reached.push((h, err));
    }
    // Measured (seed 7): the first leg +-0.304 deg (error -0.061); advised 255 deg
    // (predicted +-0.020) +-0.024, error +0.001; straight on +-0.061, error +0.010; 90 deg
    // to starboard +-0.090, error +0.009.
    let (advised, straight, turn) = (reached[0], reached[1], reached[2]);
    // The advice is a turn (straight on leaves the lag open).
    assert!(!leg.continues(), "{leg:?}");
    assert!(advised.0 < 0.5 * straight.0, "{reached:?}");
    assert!(advised.0 < turn.0, "{reached:?}");
    // Its interval holds the truth.
    assert!(advised.1.abs() <= advised.0, "{reached:?}");
    // The prediction is of the size reached.
    let ratio = advised.0 / leg.half_width_deg;
    assert!(
        (0.5..2.0).contains(&ratio),
        "predicted {leg:?}, reached {advised:?}"
    );
}
