//! Angles in degrees: the one wrap to (-180, 180] (INTERFACE.md section 1), the one
//! signed difference of two angles, and whether an interval holds an angle.

/// Wraps an angle in degrees to (-180, 180].
pub fn wrap_deg(deg: f64) -> f64 {
    let mut w = deg % 360.0;
    if w <= -180.0 {
        w += 360.0;
    } else if w > 180.0 {
        w -= 360.0;
    }
    w
}

/// The signed difference `a - b` of two angles in degrees, wrapped to (-180, 180]: how far
/// `a` lies clockwise of `b`.
pub fn diff_deg(a: f64, b: f64) -> f64 {
    wrap_deg(a - b)
}

/// Whether the 95% interval [`lo`, `hi`] holds the angle `truth_deg`, as the estimators
/// publish it: unwrapped (lo <= hi, an end may lie beyond +-180 near the wrap), and early
/// in a run possibly a turn or more wide (an orientation not yet pinned), which holds any
/// truth. An interval written wrapped (hi < lo, across 180) is read as reaching hi + 360;
/// NaN ends hold nothing.
pub fn interval_holds([lo, hi]: [f64; 2], truth_deg: f64) -> bool {
    let hi = if hi < lo { hi + 360.0 } else { hi };
    if !(hi >= lo) || !truth_deg.is_finite() {
        return false;
    }
    // The first turn of the truth at or above lo.
    hi - lo >= 360.0 || lo + (truth_deg - lo).rem_euclid(360.0) <= hi
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn an_interval_holds_its_truth_across_the_wrap_and_beyond_a_turn() {
        assert!(interval_holds([-35.23, -35.19], -35.20));
        assert!(!interval_holds([-35.23, -35.19], -35.25));
        // 179.9 +- 0.2 reaches -179.9: the truth at -179.95 is 0.15 deg clockwise.
        assert!(interval_holds([179.7, 180.1], -179.95));
        assert!(!interval_holds([179.7, 180.1], -179.8));
        assert!(interval_holds([-180.1, -179.7], 179.95));
        // Written wrapped: the same as unwrapped.
        assert!(interval_holds([179.7, -179.9], -179.95));
        assert!(!interval_holds([179.7, -179.9], -179.8));
        // 300 deg wide about 0: -200 is 160, inside; 150 is not.
        assert!(interval_holds([-200.0, 100.0], 160.0));
        assert!(!interval_holds([-200.0, 100.0], 150.0));
        // Wider than a turn (an endfire run at 10%): any truth, 180 deg away too.
        assert!(interval_holds([-2652.29, 2849.31], 91.289));
        assert!(interval_holds([-2652.29, 2849.31], -88.7));
        assert!(!interval_holds([f64::NAN, 1.0], 0.0));
        assert!(!interval_holds([0.0, 1.0], f64::NAN));
    }

    #[test]
    fn wraps_at_the_ends_of_the_interval() {
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(540.0), 180.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
        assert_eq!(wrap_deg(359.0), -1.0);
        assert_eq!(diff_deg(-179.0, 179.0), 2.0);
        assert_eq!(diff_deg(179.0, -179.0), -2.0);
    }

    proptest! {
        #[test]
        fn wrapped_angles_lie_in_the_interval_and_keep_their_direction(d in -1e6f64..1e6) {
            let w = wrap_deg(d);
            prop_assert!(w > -180.0 && w <= 180.0);
            let turns = (d - w) / 360.0;
            prop_assert!((turns - turns.round()).abs() < 1e-6);
        }
    }
}
