//! Pairing cases written out: the nearest bearing within half an update, any arrival
//! order.

use super::*;

/// U = 2 s, lags 0, 1, 2 (targets t, t + 2 s, t + 4 s, half an update 1 s), one eta.
fn pairing_estimator() -> PaperEstimator {
    let (mut o, b) = config(Side::Right, &[444.0]);
    o.lag_min_updates = 0;
    o.lag_max_updates = 2;
    (o.eta_max, o.eta_min) = (1.0, 1.0);
    PaperEstimator::new(&o, &b).unwrap()
}

fn ms(t_ms: i64) -> i64 {
    T0 + t_ms * 1_000_000
}

/// Fixes A (0 s), B (8 s), C (18 s) and bearings (ms after T0, xi).
fn pairing_case() -> (Vec<LocalFix>, Vec<Bearing>) {
    let fixes = [(0, 800.0), (8_000, 820.0), (18_000, 840.0)]
        .iter()
        .map(|&(t, x)| LocalFix {
            timestamp_ns: ms(t),
            x_m: x,
            y_m: 300.0,
        })
        .collect();
    let bearings = [
        (-800, 0.10),
        (600, 0.11),
        (2_900, 0.12),
        (5_500, 0.13),
        (7_000, 0.14),
        (9_000, 0.15),
        (11_000, 0.16),
        (13_000, 0.17),
        (16_500, 0.18),
        (23_500, 0.19),
    ]
    .iter()
    .map(|&(t, xi)| Bearing {
        timestamp_ns: ms(t),
        frequency_hz: 444.0,
        xi,
        peak_over_floor_db: 20.0,
        eigen_ratio_db: 20.0,
        snapshots: 16,
        signal_power: 1.0,
        other_peaks: Default::default(),
    })
    .collect();
    (fixes, bearings)
}

/// (fix time, lag, bearing time, xi) of every pair, sorted.
fn pair_keys(est: &PaperEstimator) -> Vec<(i64, i64, i64, u64)> {
    let mut keys: Vec<_> = est
        .pairs(0)
        .iter()
        .map(|p| {
            (
                p.fix_time_ns,
                p.lag_updates,
                p.bearing_time_ns,
                p.xi.to_bits(),
            )
        })
        .collect();
    keys.sort_unstable();
    keys
}

/// Feeds fixes and bearings merged by `fix_first[i]` (true: next fix, false: next bearing;
/// leftovers at the end), each stream in its own time order.
fn feed_merged(fixes: &[LocalFix], bearings: &[Bearing], fix_first: &[bool]) -> PaperEstimator {
    let mut est = pairing_estimator();
    let (mut f, mut b) = (fixes.iter(), bearings.iter());
    for &take_fix in fix_first {
        if take_fix {
            if let Some(x) = f.next() {
                est.add_fix(*x);
            }
        } else if let Some(x) = b.next() {
            est.add_bearing(x);
        }
    }
    f.for_each(|x| {
        est.add_fix(*x);
    });
    b.for_each(|x| {
        est.add_bearing(x);
    });
    est
}

fn expected_pairs() -> Vec<(i64, i64, i64, u64)> {
    vec![
        // A, lag 0 (target 0 s): 0.6 s (0.6 away) beats -0.8 s (0.8 away).
        (ms(0), 0, ms(600), 0.11f64.to_bits()),
        // A, lag 1 (2 s): 2.9 s is 0.9 away, 0.6 s 1.4. Lag 2 (4 s): 2.9 s is 1.1 and
        // 5.5 s 1.5 away, both beyond U/2: no pair.
        (ms(0), 1, ms(2_900), 0.12f64.to_bits()),
        // B (8 s): every target has bearings exactly U/2 either side: no nearest one,
        // no pair (cells_tied).
        // C (18 s): targets 18, 20, 22 s, nearest bearings 16.5 and 23.5 s: no pair at all.
    ]
}

#[test]
fn pairing_takes_the_nearest_bearing_within_half_an_update() {
    let (fixes, bearings) = pairing_case();
    // Live-like: each fix arrives at its time, each bearing 1.2 s after its stamp.
    let mut timed: Vec<(i64, Event)> = fixes
        .iter()
        .map(|f| (f.timestamp_ns, Event::Fix(*f)))
        .chain(
            bearings
                .iter()
                .map(|b| (b.timestamp_ns + 1_200_000_000, Event::Bearing(*b))),
        )
        .collect();
    timed.sort_by_key(|&(t, _)| t);
    let mut est = pairing_estimator();
    let mut made_by_c = None;
    for (_, e) in &timed {
        match e {
            Event::Fix(f) => {
                let n = est.add_fix(*f);
                if f.timestamp_ns == ms(18_000) {
                    made_by_c = Some(n);
                }
            }
            Event::Bearing(b) => {
                est.add_bearing(b);
            }
        }
    }
    assert_eq!(pair_keys(&est), expected_pairs());
    assert_eq!(made_by_c, Some(0));
    assert!(est.pairs(0).iter().all(|p| p.fix_time_ns != ms(18_000)));
    let s = &est.stats().pairing().unwrap().per_frequency[0];
    // A lag 2 and C's three lags were decided without a bearing, B's three were tied.
    assert_eq!(
        (
            s.pairs,
            s.cells_without_bearing,
            s.cells_tied,
            s.cells_too_late
        ),
        (2, 4, 3, 0)
    );
    // The pair carries its fix position.
    let p = est
        .pairs(0)
        .iter()
        .find(|p| p.fix_time_ns == ms(0))
        .unwrap();
    assert_eq!((p.x_m, p.y_m), (800.0, 300.0));
}

#[test]
fn pairing_does_not_depend_on_arrival_order() {
    let (fixes, bearings) = pairing_case();
    let n = fixes.len() + bearings.len();
    // All fixes first; all bearings first; alternating.
    let orders = [
        vec![true; n],
        vec![false; n],
        (0..n).map(|i| i % 2 == 0).collect::<Vec<_>>(),
    ];
    for order in &orders {
        let est = feed_merged(&fixes, &bearings, order);
        assert_eq!(pair_keys(&est), expected_pairs(), "{order:?}");
        assert_eq!(
            est.stats().pairing().unwrap().per_frequency[0].cells_without_bearing,
            4
        );
    }
}

proptest! {
    /// Any interleaving of the two time-ordered streams gives the same pairs.
    #[test]
    fn pairing_is_the_same_for_any_interleaving(order in prop::collection::vec(prop::bool::ANY, 13)) {
        let (fixes, bearings) = pairing_case();
        let est = feed_merged(&fixes, &bearings, &order);
        prop_assert_eq!(pair_keys(&est), expected_pairs());
        let s = &est.stats().pairing().unwrap().per_frequency[0];
        prop_assert_eq!(
            (s.pairs, s.cells_without_bearing, s.cells_tied, s.cells_too_late),
            (2, 4, 3, 0)
        );
    }
}
