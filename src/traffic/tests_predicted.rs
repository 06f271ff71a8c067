//! The association by the bearing predicted from the estimate (issue 15 item 4), on
//! bearing-level runs (`traffic::tests`' ships, inputs and feeding).

use super::predicted::MISS_Z;
use super::tests::{
    boat_without_ais, cargo_ship, config, feed, inputs, tanker, Input, TestShip, TRUE_ALPHA,
};
use super::*;

/// One of two ships whose range rates are the same at every moment: 400 m North of the
/// array going East, or 400 m East of it going North, at 6 m/s. On the centre line their
/// propellers' ranges are the same too.
fn alike_ship(mmsi: u32, east: bool, line: (u32, f64)) -> TestShip {
    TestShip {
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
    }
}

/// Two ships whose range rates are the same at every moment (the same speed, passing 400 m
/// off at the same time, one going East North of the array, the other North East of it)
/// and a ship without AIS: their lines' Doppler cannot tell the two apart (Ambiguous), the
/// bearings the estimate predicts can. The estimate comes from two earlier passes.
#[test]
fn two_ships_alike_in_doppler_are_told_apart_by_their_bearings() {
    let config = config();
    let duration = 480.0;
    let earlier = [cargo_ship(), tanker()];
    let later = [
        alike_ship(261_000_505, true, (5, 300.0)),
        alike_ship(261_000_606, false, (6, 470.0)),
        boat_without_ais((7, 390.0)),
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
            rule.associate(
                &estimator.fleet,
                &h,
                Some((std::slice::from_ref(&basis), held(line)))
            ),
            Association::Ship(own)
        );
        let (fits, misses) = (misfit(own, line), misfit(other, line));
        assert!(fits < 0.75 && misses > 20.0, "{line}: {fits} {misses}");
    }
    assert!(misfit(c, 7) > MISS_Z && misfit(d, 7) > MISS_Z);
    // The Doppler must still agree: the boat's frequencies with bearings that fit ship c
    // (line 5's) are no AIS ship's.
    assert_eq!(
        estimator.rule.associate(
            &estimator.fleet,
            &history(7),
            Some((std::slice::from_ref(&basis), held(5)))
        ),
        Association::NoShip
    );

    // Four ships in the estimate. Measured: -35.204, 95% +-0.192 (+-0.059 with the lever
    // arm's lag taken as known along the valleys, `joint`).
    let e = estimator.estimate().unwrap();
    let (error, half) = (
        e.orientation_deg - TRUE_ALPHA,
        0.5 * (e.ci95_deg[1] - e.ci95_deg[0]),
    );
    assert_eq!(e.ships_used, 4);
    assert!(error.abs() <= half && half < 0.3, "{error} +-{half}");
}

/// Before any pass has ended, the orientation all ships share (`bearing_track`): the
/// two ships alike in Doppler pass while the tanker does, and the tanker's line, tied by
/// its Doppler, fixes the orientation the other lines are judged at; each of the two
/// lines goes to its own ship, the boat's to none. Without the tanker (the first test's
/// "alone") they stay Ambiguous: one line's bearing track fits either ship at some
/// orientation, the mirror image of the other's.
#[test]
fn before_any_pass_the_shared_orientation_tells_two_ships_apart() {
    let config = config();
    let duration = 480.0;
    let ships = [
        tanker(),
        alike_ship(261_000_505, true, (5, 300.0)),
        alike_ship(261_000_606, false, (6, 470.0)),
        boat_without_ais((7, 390.0)),
    ];
    let passes: Vec<(&TestShip, f64, f64)> = ships.iter().map(|s| (s, 0.0, TRUE_ALPHA)).collect();
    let all: Vec<&TestShip> = ships.iter().collect();
    let all_inputs = inputs(&config, &passes, duration);
    let mut estimator = feed(&config, &all, &all_inputs);
    let verdicts: Vec<(u32, Association)> =
        estimator.associations().map(|(l, _, a)| (l, a)).collect();
    assert_eq!(
        verdicts,
        [
            (3, Association::Ship(261_000_202)),
            (5, Association::Ship(261_000_505)),
            (6, Association::Ship(261_000_606)),
            (7, Association::NoShip),
        ]
    );
    assert_eq!(estimator.stats().passes, 0);
    assert!(estimator.stats().orientation_scans > 0);
    assert_eq!(estimator.stats().lines_detached, 0);
    // The Doppler alone still cannot choose: the bearings made the difference.
    for line in [5, 6] {
        let history: Vec<(i64, f64)> = all_inputs
            .iter()
            .filter_map(|(at, i)| match i {
                Input::Heard(l, f) if *l == line => Some((*at, *f)),
                _ => None,
            })
            .collect();
        assert_eq!(
            estimator.rule.associate(&estimator.fleet, &history, None),
            Association::Ambiguous
        );
    }
    // The last scan, each line judged by the others: one orientation stands out, near
    // the truth on the 2 deg grid. Measured: -34.45 (lag 5 s) for line 5, -36.10 for 6.
    let scan = estimator.scan.as_ref().expect("a scan was made");
    for line in [5, 6] {
        let bases = scan.bases_without(line);
        assert_eq!(bases.len(), 1, "{line}: {bases:?}");
        assert!(
            (bases[0].orientation_deg - TRUE_ALPHA).abs() < 2.5,
            "{line}: {bases:?}"
        );
    }
    // Three ships in the estimate. Measured: -35.104, 95% [-35.349, -34.860] (with the
    // lever arm's lag taken as known along the valleys: [-35.297, -35.112]).
    let e = estimator.estimate().unwrap();
    assert_eq!(e.ships_used, 3);
    assert!(
        e.ci95_deg[0] <= TRUE_ALPHA && TRUE_ALPHA <= e.ci95_deg[1],
        "{e:?}"
    );
    assert!(e.ci95_deg[1] - e.ci95_deg[0] < 0.6, "{e:?}");
}
