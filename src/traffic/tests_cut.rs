//! A fit across a turn of the array ends as two passes (`cut`): bearing-level runs of the
//! four close, fast ships of `tests_coverage`, heard for the whole 480 s, the array
//! turned by 3 degrees at 240 s, so that every ship's one fit straddles the turn. The
//! search for the turn's time is tested in the time domain (tests/integration/traffic.rs).

use super::cut::Cut;
use super::tests::{config, feed, inputs_turned, TestShip, TRUE_ALPHA};
use super::tests_coverage::ships;
use crate::simulate::bearing_level::T0_NS;

/// Whole, the fits mix both orientations and show no turn (none is searched for inside
/// them then: `cut` looks only where a change's sides overlap). With the turn's time known
/// (as a search inside the fits leaves it), each fit ends at the clean stop as two
/// passes, and the passes alone show the turn, both estimates near their truths.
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
    estimator.cut = Some(Cut {
        at_ns: Some(at_ns),
        searched_ns: at_ns,
    });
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
