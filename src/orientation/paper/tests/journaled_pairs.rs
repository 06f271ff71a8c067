//! Pairs re-added from a journal, and pairs beyond those kept.

use super::super::*;
use crate::config::{Method, Side};

const S: i64 = 1_000_000_000;
const T0: i64 = 1_700_000_000 * S;

/// A noiseless run: alpha 40 deg, the ship on a straight line right of n, fixes on the
/// bearings' times (lag 0), bearings every update (2 s); `after` runs after each update.
fn feed(config: &Config, e: &mut PaperEstimator, mut after: impl FnMut(&mut PaperEstimator)) {
    let (u, v) = 40f64.to_radians().sin_cos();
    for i in 0..60i64 {
        let t = T0 + i * 2 * S;
        // Along n from -900 m to +870 m, 700 m to the right (v x - u y > 0).
        let along = -900.0 + 30.0 * i as f64;
        let (x, y) = (along * u + 700.0 * v, along * v - 700.0 * u);
        let xi = (x * u + y * v) / x.hypot(y);
        for &f in &config.bearing.frequencies_hz {
            e.add_bearing(&Bearing::clean(t, f, xi));
        }
        e.add_fix(LocalFix {
            timestamp_ns: t,
            x_m: x,
            y_m: y,
        });
        after(e);
    }
}

fn fed(config: &Config) -> PaperEstimator {
    let mut e = PaperEstimator::from_config(config).unwrap();
    feed(config, &mut e, |_| {});
    e
}

#[test]
fn reloaded_pairs_rebuild_the_same_estimate() {
    for side in [Side::Auto, Side::Right] {
        let mut config = Config::default();
        config.orientation.method = Method::Paper;
        config.orientation.side = side;
        config.orientation.bearings_from_subarray_centre = false;
        let a = fed(&config);
        let before = a.estimate().unwrap();
        assert!((before.orientation_deg - 40.0).abs() < 1e-6, "{side:?}");
        let mut b = PaperEstimator::from_config(&config).unwrap();
        for i in 0..config.bearing.frequencies_hz.len() {
            for p in a.pairs(i) {
                b.add_pair(i, p).unwrap();
            }
        }
        // 60 fixes x 3 frequencies, lags 0..6: fix i pairs with lags up to 59 - i.
        let expected: u64 = 3 * (0..60u64).map(|i| (60 - i).min(7)).sum::<u64>();
        assert_eq!(a.pair_count(), expected);
        assert_eq!(b.pair_count(), expected);
        assert_eq!(b.estimate().unwrap(), before, "{side:?}");
        for i in 0..3 {
            assert_eq!(b.pairs(i), a.pairs(i));
        }
        // Pairing counts stay those of pairing done here (none in b).
        assert_eq!(b.stats().pairing().unwrap().per_frequency[0].pairs, 0);
    }
}

#[test]
fn pairs_beyond_those_kept_still_refine_and_are_collected() {
    for side in [Side::Auto, Side::Right] {
        let mut config = Config::default();
        config.orientation.method = Method::Paper;
        config.orientation.side = side;
        config.orientation.bearings_from_subarray_centre = false;
        let all = fed(&config);
        config.orientation.pairs_kept = 50;
        let mut bounded = PaperEstimator::from_config(&config).unwrap();
        bounded.collect_new_pairs();
        let capacity = bounded.pairs(0).as_ptr();
        // The same run, draining the new pairs after every update as the daemon does.
        let mut drained = vec![Vec::new(); 3];
        feed(&config, &mut bounded, |e| {
            for new in e.drain_new_pairs() {
                drained[new.frequency_index].push(new.pair);
            }
        });
        assert_eq!(bounded.pair_count(), all.pair_count(), "{side:?}");
        assert_eq!(bounded.estimate(), all.estimate(), "{side:?}");
        for (i, d) in drained.iter().enumerate() {
            assert_eq!(bounded.pairs(i).len(), 50);
            assert_eq!(&d[..50], bounded.pairs(i));
            assert_eq!(d.len() as u64, all.pair_count() / 3);
        }
        // Kept pairs live in the buffer reserved at construction.
        assert_eq!(bounded.pairs(0).as_ptr(), capacity);
    }
}

#[test]
fn a_pair_outside_the_config_is_refused() {
    let config = Config::default();
    let mut e = PaperEstimator::from_config(&config).unwrap();
    let p = Pair {
        fix_time_ns: T0,
        bearing_time_ns: T0,
        lag_updates: 0,
        x_m: 100.0,
        y_m: 200.0,
        xi: 0.3,
        side: 1,
    };
    assert_eq!(
        e.add_pair(3, &p),
        Err(PairError::Frequency {
            index: 3,
            frequencies: 3
        })
    );
    let late = Pair {
        lag_updates: 7,
        ..p
    };
    assert_eq!(e.add_pair(0, &late), Err(PairError::Lag { lag_updates: 7 }));
    let nan = Pair { xi: f64::NAN, ..p };
    assert_eq!(e.add_pair(0, &nan), Err(PairError::NonFinite));
    assert_eq!(e.pair_count(), 0);
    e.add_pair(1, &p).unwrap();
    assert_eq!(e.pair_count(), 1);
    assert_eq!(e.pairs(1), &[p]);
    assert_eq!(e.lag_index(6), Some(6));
    assert_eq!(e.lag_index(-1), None);
}
