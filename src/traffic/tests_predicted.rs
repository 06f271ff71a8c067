//! The association by the bearing predicted from the estimate (issue 15 item 4), on
//! bearing-level runs (`traffic::tests`' ships, inputs and feeding).

use super::predicted::MISS_Z;
use super::tests::{cargo_ship, config, feed, inputs, tanker, Input, TestShip, TRUE_ALPHA};
use super::*;

/// Two ships whose range rates are the same at every moment (the same speed, passing 400 m
/// off at the same time, one going East North of the array, the other North East of it)
/// and a ship without AIS: their lines' Doppler cannot tell the two apart (Ambiguous), the
/// bearings the estimate predicts can. The estimate comes from two earlier passes.
#[test]
fn two_ships_alike_in_doppler_are_told_apart_by_their_bearings() {
    let config = config();
    let duration = 480.0;
    let earlier = [cargo_ship(), tanker()];
    // On the centre line, their propellers' ranges are the same too.
    let alike = |mmsi: u32, east: bool, line: (u32, f64)| TestShip {
        mmsi: Some(mmsi),
        from: if east {
            [-1200.0, 400.0]
        } else {
            [400.0, -1200.0]
        },
        to: if east {
            [1800.0, 400.0]
        } else {
            [400.0, 1800.0]
        },
        speed_mps: 6.0,
        dimensions_m: [160.0, 40.0, 16.0, 16.0],
        lines: vec![line],
    };
    let later = [
        alike(261_000_505, true, (5, 300.0)),
        alike(261_000_606, false, (6, 470.0)),
        TestShip {
            mmsi: None,
            from: [2400.0, 1500.0],
            to: [-2400.0, 1900.0],
            speed_mps: 5.0,
            dimensions_m: [20.0, 8.0, 3.0, 3.0],
            lines: vec![(7, 390.0)],
        },
    ];
    let start = 600.0;
    let later_passes: Vec<(&TestShip, f64, f64)> =
        later.iter().map(|s| (s, start, TRUE_ALPHA)).collect();
    let all: Vec<&TestShip> = earlier.iter().chain(&later).collect();
    let verdicts = |e: &TrafficEstimator| -> Vec<(u32, Association)> {
        e.associations().map(|(l, _, a)| (l, a)).collect()
    };

    // The later ships alone: no estimate, the Doppler alone, which cannot choose.
    let alone = feed(&config, &all, &inputs(&config, &later_passes, duration));
    let (c, d) = (261_000_505, 261_000_606);
    assert_eq!(
        verdicts(&alone),
        [
            (5, Association::Ambiguous),
            (6, Association::Ambiguous),
            (7, Association::NoShip),
        ]
    );
    assert_eq!(
        (
            alone.stats().lines_ambiguous,
            alone.stats().lines_associated
        ),
        (2, 0)
    );

    // After the earlier passes: each line to its own ship by the bearings predicted.
    let mut passes: Vec<(&TestShip, f64, f64)> =
        earlier.iter().map(|s| (s, 0.0, TRUE_ALPHA)).collect();
    passes.extend(later_passes.iter().copied());
    let all_inputs = inputs(&config, &passes, duration);
    let mut estimator = feed(&config, &all, &all_inputs);
    assert_eq!(
        verdicts(&estimator),
        [
            (5, Association::Ship(c)),
            (6, Association::Ship(d)),
            (7, Association::NoShip),
        ]
    );

    // The rule itself on the final histories, with and without the bearings. Measured:
    // the lines' misfits to their own ships 0.25 and 0.15 sigma, to the other 63 and 87;
    // the boat's line misses both (95 and 5.9).
    let basis = estimator.basis.1.expect("an estimate to predict from");
    let history = |line: u32| -> Vec<(i64, f64)> {
        all_inputs
            .iter()
            .filter_map(|(at, i)| match i {
                Input::Heard(l, f) if *l == line => Some((*at, *f)),
                _ => None,
            })
            .collect()
    };
    let held = |line: u32| &estimator.lines.iter().find(|l| l.id == line).unwrap().held;
    let misfit = |mmsi: u32, line: u32| {
        let ship = estimator.fleet.ship(mmsi).unwrap();
        let (arm, _) = ship.source_offset_m(estimator.fleet.config());
        estimator
            .rule
            .predictor
            .misfit(&basis, ship, arm, held(line))
            .unwrap()
    };
    for (line, own, other) in [(5, c, d), (6, d, c)] {
        let h = history(line);
        let rule = &estimator.rule;
        assert_eq!(
            rule.associate(&estimator.fleet, &h, None),
            Association::Ambiguous
        );
        assert_eq!(
            rule.associate(&estimator.fleet, &h, Some((&basis, held(line)))),
            Association::Ship(own)
        );
        let (fits, misses) = (misfit(own, line), misfit(other, line));
        assert!(fits < 0.75 && misses > 20.0, "{line}: {fits} {misses}");
    }
    assert!(misfit(c, 7) > MISS_Z && misfit(d, 7) > MISS_Z);
    // The Doppler must still agree: the boat's frequencies with bearings that fit ship c
    // (line 5's) are no AIS ship's.
    assert_eq!(
        estimator
            .rule
            .associate(&estimator.fleet, &history(7), Some((&basis, held(5)))),
        Association::NoShip
    );

    // Four ships in the estimate. Measured: -35.199, 95% +-0.059.
    let e = estimator.estimate().unwrap();
    let (error, half) = (
        e.orientation_deg - TRUE_ALPHA,
        0.5 * (e.ci95_deg[1] - e.ci95_deg[0]),
    );
    assert_eq!(e.ships_used, 4);
    assert!(error.abs() <= half && half < 0.12, "{error} +-{half}");
}
