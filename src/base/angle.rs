//! Angles in degrees: the one wrap to (-180, 180] (INTERFACE.md section 1) and the one
//! signed difference of two angles.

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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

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
