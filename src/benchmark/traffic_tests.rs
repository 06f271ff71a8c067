//! The traffic workload: its time-domain run through the traffic chain (every tonal a line
//! tied to its own ship), its bearing-level inputs (the criterion bench's), and the
//! ships' solves kept between estimates against solves made anew.

use super::traffic::run_traffic;
use super::traffic_scene::*;
use crate::traffic::{Association, TrafficEstimate, TrafficEstimator};

/// The workload as `bench --traffic` runs it, on the 23 channels the chain reads (the
/// other 41 of the 64 are never read, and would treble the simulation): every one of the
/// 20 tonals is found as a line and tied to its own ship by its Doppler, no line is left
/// without a ship, and all five ships' fits enter the estimate.
///
/// Measured (64 channels, release, 300 s): 20 lines, 20 ties, none undone; each ship's
/// four lines within 2.6 Hz of its tonals; -35.180 deg, 95% [-35.556, -34.804] against
/// -35.2, lag 2.06 +- 1.45 s against 2.1, five ships used.
#[test]
fn every_tonal_of_the_workload_is_a_line_tied_to_its_ship() {
    let mut config = traffic_config();
    config.array.channels = config.array.sensors;
    let r = run_traffic(&config, &traffic_scenario(TRAFFIC_DURATION_S)).unwrap();
    let t = r.traffic.as_ref().unwrap();
    assert_eq!((t.ships_simulated, t.tonals_simulated), (5, 20));
    assert_eq!(t.ships_heard, 5);
    assert_eq!(
        (t.stats.lines, t.lines_tied, t.lines_without_ship),
        (20, 20, 0),
        "{:?}",
        t.stats
    );
    assert_eq!(
        (t.lines_ambiguous, t.lines_pending, t.stats.lines_refused),
        (0, 0, 0)
    );
    // No tie undone on the way: in the first two minutes five lines were taken by a ship
    // fitting their Doppler three times better than their own, both within the noise,
    // and given back at 223-253 s (`traffic::association::CLEARLY_WORSE_SIGMAS`; without
    // it, here, 26 ties and 6 undone).
    assert_eq!(
        (t.stats.lines_associated, t.stats.lines_detached),
        (20, 0),
        "{:?}",
        t.stats
    );
    for ship in &t.ships {
        assert_eq!((ship.tonals_found, ship.lines_not_its), (4, 0), "{ship:?}");
        assert_eq!(ship.lines_hz.len(), 4, "{ship:?}");
        assert!(ship.fitted && ship.in_combination, "{ship:?}");
    }
    // 150 updates of 2 s, a bearing of every line in each once it is confirmed (at 24 s).
    assert_eq!(r.updates, 150);
    assert!(
        r.bearings > 20 * 130 && r.bearings <= 20 * 150,
        "{}",
        r.bearings
    );
    let e = t.estimate.as_ref().unwrap();
    assert_eq!(e.ships_used, 5);
    assert!(
        (e.orientation_deg - TRAFFIC_ORIENTATION_DEG).abs() < 0.2,
        "{e:?}"
    );
    assert!((e.lag_s - TRAFFIC_CLOCK_OFFSET_S).abs() < 1.0, "{e:?}");
    // The split is there (not its size: no timing is asserted).
    assert_eq!(r.stages.len(), 4);
    assert!(t.chain_s > 0.0 && t.estimator_s > 0.0 && t.estimate_s > 0.0);
    let text = crate::cli::bench::summary(&r);
    assert!(
        text.contains("20 tied to a ship, 0 to none") && text.contains("4 of 4 tonals found"),
        "{text}"
    );
}

/// The ship of line `line` of the bearing-level inputs (ids 4 j + i + 1).
fn ship_of(line: u32) -> u32 {
    WORKLOAD_SHIPS[(line as usize - 1) / 4].mmsi
}

/// The bearing-level inputs: 20 lines, each tied to its own ship.
#[test]
fn the_bearing_level_inputs_tie_every_line_to_its_ship() {
    let config = traffic_config();
    let inputs = traffic_inputs(&config, TRAFFIC_DURATION_S);
    // 150 updates of 20 lines.
    assert_eq!(inputs.bearings, 150 * 20);
    assert_eq!(inputs.update_ends().len(), 150);
    let mut estimator = TrafficEstimator::from_config(&config).unwrap();
    inputs.feed(&mut estimator, 0..inputs.events.len());
    let tied: Vec<(u32, Association)> = estimator.associations().map(|(l, _, a)| (l, a)).collect();
    assert_eq!(tied.len(), 20);
    for (line, a) in &tied {
        assert_eq!(
            *a,
            Association::Ship(ship_of(*line)),
            "line {line}: {tied:?}"
        );
    }
    let e = estimator.estimate().unwrap();
    assert_eq!((e.ships.len(), e.ships_used), (5, 5), "{e:?}");
    assert!(
        (e.orientation_deg - TRAFFIC_ORIENTATION_DEG).abs() < 0.2,
        "{e:?}"
    );
}

/// Refits of every ship's fit so far (its sine estimator's count).
fn refits(e: &TrafficEstimate) -> Vec<(u32, u64)> {
    e.ships
        .iter()
        .map(|s| match s.estimate.detail {
            crate::orientation::EstimateDetail::Sine { refits, .. } => (s.mmsi, refits),
            _ => (s.mmsi, 0),
        })
        .collect()
}

/// An estimate after every few updates and a second one straight after, the solves
/// kept, against one estimate at the same updates with every ship solved anew: the same
/// estimates, bit for bit, and the second refits nothing. The kept solve is the one a new
/// solve gives where it counts: after the fit changed, and a call in between changes no
/// later number. (A solve made again of an unchanged fit is not the same: it starts from
/// the lag-held fit, and a young ship's fit moved by 1.5 deg when tried here.)
#[test]
fn kept_solves_give_the_estimates_of_new_ones() {
    let config = traffic_config();
    let inputs = traffic_inputs(&config, 200.0);
    let mut kept = TrafficEstimator::from_config(&config).unwrap();
    let mut anew = TrafficEstimator::from_config(&config).unwrap();
    anew.set_keep_solves(false);
    let (mut from, mut compared) = (0, 0);
    // From 120 s to 180 s, every third update (the ties come from 90 s of history on).
    let ends = inputs.update_ends();
    for &end in ends[60..90].iter().step_by(3) {
        inputs.feed(&mut kept, from..end);
        inputs.feed(&mut anew, from..end);
        from = end;
        let (a, again, b) = (kept.estimate(), kept.estimate(), anew.estimate());
        assert_eq!(a, b);
        assert_eq!(again, a);
        if let (Some(a), Some(again)) = (&a, &again) {
            assert_eq!(refits(again), refits(a));
            compared += usize::from(!a.ships.is_empty());
        }
    }
    // Measured: 10 comparisons with ships' fits.
    assert!(compared >= 8, "{compared}");
    // Every ship's solve is dropped by its next bearing: the two agree at the end.
    inputs.feed(&mut kept, from..inputs.events.len());
    inputs.feed(&mut anew, from..inputs.events.len());
    let (a, b) = (kept.estimate(), anew.estimate());
    assert_eq!(a.as_ref().map(|e| e.ships.len()), Some(5));
    assert_eq!(a, b);
}
