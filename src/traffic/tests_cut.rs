//! A turn of the array while ships are heard (`cut`), on bearing-level runs of the four
//! close, fast ships of `tests_coverage`, the array turned by 3 degrees at 240 s: a fit
//! across the turn ends as two passes; estimated as the daemon does, every 10 s, the
//! turn's time is searched for at most once a minute and kept between. The search on
//! time-domain runs is in tests/integration/traffic.rs.

use super::cut::Cut;
use super::tests::{
    cargo_ship, config, feed, feed_more, inputs_turned, tanker, Histories, Input, TestShip,
    TRUE_ALPHA,
};
use super::tests_coverage::ships;
use super::{Association, Change, TrafficEstimator};
use crate::simulate::bearing_level::T0_NS;

/// Whole, the fits mix both orientations and show no turn (none is searched for inside
/// them then: `cut` looks only where a change's sides overlap). With the turn's time known
/// (as a search inside the fits leaves it), the turn is reported from the cut, which is
/// kept though the whole fits show none; each fit ends at the clean stop as two passes,
/// and the passes alone show the turn, both estimates near their truths.
#[test]
fn fits_across_a_known_turn_end_as_two_passes_each() {
    let config = config();
    let ships = ships();
    let all: Vec<&TestShip> = ships.iter().collect();
    let passes: Vec<(&TestShip, f64, f64)> = ships.iter().map(|s| (s, 0.0, TRUE_ALPHA)).collect();
    let turned = TRUE_ALPHA + 3.0;
    let inputs = inputs_turned(&config, &passes, 480.0, 0, Some((240.0, turned)));
    let mut estimator = feed(&config, &all, &inputs);
    let whole = estimator.estimate().unwrap();
    assert!(whole.change.is_none(), "{:?}", whole.change);
    let at_ns = T0_NS + 240_000_000_000;
    // As though an estimate a moment ago had found the turn inside the fits at 240 s:
    // the cut is kept and the turn reported, though the whole fits show none.
    estimator.cut = Some(Cut {
        at_ns: Some(at_ns),
        searched_ns: T0_NS + 480_000_000_000,
    });
    estimator.last_change = Some(reported_at(at_ns));
    let kept = estimator.estimate().unwrap();
    // Measured: before -35.295, after -32.200 (chi-square 138), published -32.200 [-32.532,
    // -31.869]: as the passes give once the fits have ended as two each (below).
    let c = kept.change.expect("the turn kept at its cut");
    assert_eq!((c.passes_before, c.passes_after), (4, 4), "{c:?}");
    assert!((c.orientation_before_deg - TRUE_ALPHA).abs() < 0.3, "{c:?}");
    assert!((c.orientation_after_deg - turned).abs() < 0.3, "{c:?}");
    assert_eq!(estimator.cut.and_then(|c| c.at_ns), Some(at_ns));
    assert_eq!(estimator.stats().turn_searches, 0);
    estimator.end_all_fits();
    let stats = *estimator.stats();
    assert_eq!((stats.passes_cut, stats.passes), (4, 8), "{stats:?}");
    for pass in estimator.passes() {
        let t = pass.timed;
        assert!(t.last_ns < at_ns || t.first_ns >= at_ns, "{t:?}");
    }
    let e = estimator.estimate().unwrap();
    let c = e.change.expect("the turn, from the passes");
    assert_eq!((c.passes_before, c.passes_after), (4, 4));
    // Measured: before -35.295 +- 0.203, after -32.200 +- 0.169 (1 sigma), chi-square
    // 138; published -32.195, 95% [-32.527, -31.863]. Whole, the fits gave -33.007
    // [-34.290, -31.725], no turn.
    assert!((c.orientation_before_deg - TRUE_ALPHA).abs() < 0.3, "{c:?}");
    assert!((c.orientation_after_deg - turned).abs() < 0.3, "{c:?}");
    assert!(e.ci95_deg[0] <= turned && turned <= e.ci95_deg[1], "{e:?}");
    assert!(e.ci95_deg[1] - e.ci95_deg[0] < 1.0, "{e:?}");
}

/// A turn reported at `at_ns`, its figures unknown (only its place is read).
fn reported_at(at_ns: i64) -> Change {
    Change {
        after_ns: at_ns,
        before_ns: at_ns,
        orientation_before_deg: f64::NAN,
        sigma_before_deg: f64::NAN,
        orientation_after_deg: f64::NAN,
        sigma_after_deg: f64::NAN,
        chi2: f64::NAN,
        passes_before: 0,
        passes_after: 0,
        split_middle_ns: at_ns,
        misfit_per_dof: f64::NAN,
    }
}

/// Two ships heard only before the turn at 240 s (to 230 s), two only after it (from
/// 250 s), and two heard throughout, whose fits straddle it; estimated every 10 s from
/// 240 s. Once the passes show the turn with their sides overlapping in time, the
/// straddling fits are searched for its time, at most once a minute of bearings, and cut
/// where the last search put it between searches; ended, each straddling fit is two
/// passes, and the ship list gives each its piece since the turn.
#[test]
fn a_turn_inside_fits_is_searched_once_a_minute_and_kept_between() {
    let config = config();
    let [a, b, c, d] = ships();
    let straddling = [
        TestShip {
            lines: vec![(5, 180.0)],
            ..cargo_ship()
        },
        TestShip {
            lines: vec![(6, 255.0)],
            ..tanker()
        },
    ];
    let fleet = [&a, &b, &c, &d, &straddling[0], &straddling[1]];
    let passes: Vec<(&TestShip, f64, f64)> = fleet.iter().map(|s| (*s, 0.0, TRUE_ALPHA)).collect();
    let turned = TRUE_ALPHA + 3.0;
    let at = |s: f64| T0_NS + (s * 1e9) as i64;
    let inputs: Vec<(i64, Input)> =
        inputs_turned(&config, &passes, 480.0, 0, Some((240.0, turned)))
            .into_iter()
            .filter(|(t, input)| match input {
                Input::Bearing(1 | 2, _) => *t < at(230.0),
                Input::Bearing(3 | 4, _) => *t >= at(250.0),
                _ => true,
            })
            .collect();
    let mut estimator = TrafficEstimator::from_config(&config).unwrap();
    let mut histories = Histories::default();
    let mut fed = 0;
    // (acquisition s, the last search for the turn, the estimate)
    let mut seen = Vec::new();
    for step in 0..=24 {
        let t_s = 240.0 + 10.0 * step as f64;
        let upto = inputs.partition_point(|(t, _)| *t < at(t_s));
        feed_more(&mut estimator, &mut histories, &fleet, &inputs[fed..upto]);
        fed = upto;
        let e = estimator.estimate().unwrap();
        seen.push((t_s, estimator.cut, e));
    }
    // Measured: searches at the newest bearings of 269, 329, 389 and 449 s.
    let mut times: Vec<i64> = seen
        .iter()
        .filter_map(|s| s.1.map(|c| c.searched_ns))
        .collect();
    times.dedup();
    assert_eq!(
        estimator.stats().turn_searches,
        times.len() as u64,
        "{times:?}"
    );
    assert_eq!(times.len(), 4, "{times:?}");
    assert!(
        times.windows(2).all(|w| w[1] - w[0] >= 60_000_000_000),
        "{times:?}"
    );
    // Between searches, the cut stays where the last search put it (measured: 227.5 s
    // from 390 s, 208.25 s from 450 s).
    for w in seen.windows(2) {
        if let (Some(a), Some(b)) = (w[0].1, w[1].1) {
            if a.searched_ns == b.searched_ns && a.at_ns.is_some() && w[1].0 >= 390.0 {
                assert_eq!(a.at_ns, b.at_ns, "{}", w[1].0);
            }
        }
    }
    for (t_s, cut, e) in &seen {
        // From 270 s every estimate reports the turn: the whole fits' best split fell
        // below chi-square 16 at 360 s (14.3), and -35.30 [-35.78, -34.83] was published
        // for the array at -32.2, before a turn reported was kept at its split
        // (`change::change_kept`).
        if *t_s >= 270.0 {
            assert!(e.change.is_some(), "{t_s}: {e:?}");
        }
        // From 280 s the estimate is within 2 deg of the array as it lies since (measured:
        // 1.81 at 290 s, 0.53 at 280 s, at most 0.8 from 300 s). The side after took its
        // lag from ships heard for 20-40 s before it took the lag the side before knows
        // (`change::lag_before`): -37.8 at 280 s (lag 16.9 s), -25.9 [-27.4, -24.4] at 290
        // s (lag 18.7 s), where now -32.73 and -30.39 [-31.69, -29.09] at 2.0-2.2 s. Open:
        // at 290 s the interval misses by 0.5 deg, from a fit mixing both sides and two of
        // 9 and 14 bearings.
        if *t_s >= 280.0 {
            assert!((e.orientation_deg - turned).abs() < 2.0, "{t_s}: {e:?}");
        }
        // From 300 s the interval holds the array as it lies since, and from 320 s it is
        // narrower than 4 deg (measured: 27.9 and 5.0 deg wide at 300 and 310 s,
        // 1.9-2.9 at 320-390 s). With pieces of 30 s allowed: -47.8 [-60.2, -35.4] at 270 s, holding
        // neither orientation, and 7.4-7.6 deg wide at 330-350 s.
        if *t_s >= 300.0 {
            assert!(
                e.ci95_deg[0] <= turned && turned <= e.ci95_deg[1],
                "{t_s}: {e:?}"
            );
            if *t_s >= 320.0 {
                assert!(e.ci95_deg[1] - e.ci95_deg[0] < 4.0, "{t_s}: {e:?}");
            }
        }
        // Once the ships after have passed their closest points (340-345 s): the turn,
        // cut where the last search put it (kept between searches), both sides near.
        // Measured from 390 s: before -35.317 to -35.326, after -32.201 to -32.655.
        if *t_s >= 390.0 {
            let c = e.change.expect("the turn");
            assert_eq!(cut.and_then(|c| c.at_ns), Some(c.split_middle_ns), "{t_s}");
            assert!(
                (c.orientation_before_deg - TRUE_ALPHA).abs() < 0.3,
                "{t_s}: {c:?}"
            );
            assert!(
                (c.orientation_after_deg - turned).abs() < 1.0,
                "{t_s}: {c:?}"
            );
        }
    }
    // Each line its own ship's throughout: ships 3 and 4 pass 5 s apart, and a lag
    // chosen for reading one more point tied line 3 to ship 4 at 410 s
    // (`ships::best_doppler_fit`).
    let own = |line: u32| {
        fleet
            .iter()
            .find(|s| s.lines.iter().any(|l| l.0 == line))
            .unwrap()
            .mmsi
    };
    for (line, _, association) in estimator.associations() {
        assert_eq!(
            Some(association),
            own(line).map(Association::Ship),
            "line {line}"
        );
    }
    assert_eq!(estimator.stats().lines_detached, 0);
    // The ship list: each straddling ship by its piece since the turn, in the combination
    // (measured: -32.168 and -32.694; their whole fits had -32.7 and -34.0); the ships
    // only before, out of it.
    let last = &seen.last().unwrap().2;
    for s in &last.ships {
        let after = ![a.mmsi, b.mmsi].contains(&Some(s.mmsi));
        assert_eq!(s.in_combination, after, "{s:?}");
    }
    for ship in &straddling {
        let s = last
            .ships
            .iter()
            .find(|s| Some(s.mmsi) == ship.mmsi)
            .unwrap();
        assert!(
            (s.orientation_at_common_lag_deg - turned).abs() < 1.0,
            "{s:?}"
        );
    }
    // Ended, each straddling fit is two passes; the passes alone show the turn. Measured:
    // before -35.322 +- 0.241, after -32.202 +- 0.171 (1 sigma), published 95%
    // [-32.532, -31.861]; the bounds are the 0.3 deg.
    estimator.end_all_fits();
    let stats = *estimator.stats();
    assert_eq!((stats.passes_cut, stats.passes), (2, 8), "{stats:?}");
    let e = estimator.estimate().unwrap();
    let c = e.change.expect("the turn, from the passes");
    assert_eq!((c.passes_before, c.passes_after), (4, 4), "{c:?}");
    assert!((c.orientation_before_deg - TRUE_ALPHA).abs() < 0.3, "{c:?}");
    assert!((c.orientation_after_deg - turned).abs() < 0.3, "{c:?}");
}
