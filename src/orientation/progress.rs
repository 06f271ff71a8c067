//! Where a calibration run stands (issue 17 item 3): the interval's half-width against
//! `orientation.target_ci_deg`, whether the lag is determined, whether the target is met,
//! and what would help most, in words. The sine estimator attaches it to its estimate; the
//! summaries, the replay JSON, the wire's `progress` bits and `watch` read it.

use serde::{Deserialize, Serialize};

/// The lag counts as determined when its 95% half-width is within this, seconds. On one
/// straight leg the lag and the orientation trade at about 0.44 deg per second, so an
/// undetermined lag leaves the orientation open whatever the bearings' own scatter; a
/// turn separates them, and the lag's interval falls to a fraction of a second (+-0.09 s
/// at the end of the demo).
pub const LAG_DETERMINED_S: f64 = 1.0;
/// The wire's `progress` bits (`SonorientOrientation::progress`); `ASSESSED_BIT` says the
/// estimate carries a progress at all (the sine method's; the paper's has none).
pub const LAG_DETERMINED_BIT: u32 = 1;
pub const TARGET_MET_BIT: u32 = 2;
pub const ASSESSED_BIT: u32 = 4;
/// The lever arm's uncertainty is "most of the interval" above this share of its variance.
const ARM_MOST: f64 = 0.5;

/// The course for the next leg that shrinks the interval most, by expected information
/// (`sine::next_leg`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NextLeg {
    /// Course over ground, degrees clockwise from North in [0, 360).
    pub course_deg: f64,
    pub duration_s: f64,
    /// The orientation's 95% half-width predicted after the leg, degrees.
    pub half_width_deg: f64,
    /// The ship's present course, degrees (the advice "continue" when they agree).
    pub present_course_deg: f64,
}

impl NextLeg {
    /// Whether the advice is to stay on the present course (within half a candidate step).
    pub fn continues(&self) -> bool {
        crate::base::angle::wrap_deg(self.course_deg - self.present_course_deg).abs() < 7.5
    }

    /// The advice in words, against the present half-width `now_deg`.
    pub fn sentence(&self, now_deg: f64) -> String {
        let what = if self.continues() {
            "continue on the present course".to_string()
        } else {
            let turn = crate::base::angle::wrap_deg(self.course_deg - self.present_course_deg);
            let side = if turn > 0.0 { "starboard" } else { "port" };
            format!("turn {:.0} deg to {side}", turn.abs())
        };
        format!(
            "next leg: course {:.0} deg for {:.0} s ({what}) -> +-{:.3} deg (now +-{now_deg:.3})",
            self.course_deg, self.duration_s, self.half_width_deg
        )
    }
}

/// The run's standing at one estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Progress {
    /// Half the 95% interval of the orientation, degrees.
    pub half_width_deg: f64,
    /// `orientation.target_ci_deg`.
    pub target_ci_deg: f64,
    /// Half the 95% interval of the lag, seconds (over the frequencies combined, their
    /// half-widths h weighted by 1 / h^2, `sine::estimate_out::combined_lag`; each the
    /// larger of the covariance's and the lag profile's, `sine::lag_profile`, which early
    /// in a run is the wider).
    pub lag_ci95_s: f64,
    /// The lever arm's uncertainty alone, as a 95% half-width of the orientation,
    /// degrees (0 with `source_offset_sigma_m = [0, 0]`).
    pub arm_ci95_deg: f64,
    pub lag_determined: bool,
    /// The lag determined and the half-width within the target.
    pub target_met: bool,
    /// The course for the next leg with its predicted half-width (None: not planned,
    /// the paper method, or no track to plan from).
    #[serde(default)]
    pub next_leg: Option<NextLeg>,
}

impl Progress {
    pub fn new(
        half_width_deg: f64,
        target_ci_deg: f64,
        lag_ci95_s: f64,
        arm_ci95_deg: f64,
    ) -> Progress {
        let lag_determined = lag_ci95_s <= LAG_DETERMINED_S;
        Progress {
            half_width_deg,
            target_ci_deg,
            lag_ci95_s,
            arm_ci95_deg,
            lag_determined,
            target_met: lag_determined && half_width_deg <= target_ci_deg,
            next_leg: None,
        }
    }

    pub fn with_next_leg(mut self, next_leg: Option<NextLeg>) -> Progress {
        self.next_leg = next_leg;
        self
    }

    /// What would help most: [`Self::standing`], followed by the next leg's course while
    /// the target is not met.
    pub fn advice(&self) -> String {
        match self.next_leg {
            Some(leg) if !self.target_met => {
                format!("{}; {}", self.standing(), leg.sentence(self.half_width_deg))
            }
            _ => self.standing(),
        }
    }

    /// The wire's bits: [`ASSESSED_BIT`], [`LAG_DETERMINED_BIT`], [`TARGET_MET_BIT`].
    pub fn bits(&self) -> u32 {
        let mut bits = ASSESSED_BIT;
        if self.lag_determined {
            bits |= LAG_DETERMINED_BIT;
        }
        if self.target_met {
            bits |= TARGET_MET_BIT;
        }
        bits
    }

    /// Where the run stands, in a sentence: the first of the lag (a turn), the lever arm
    /// (a survey) and more bearings that holds the interval back.
    pub fn standing(&self) -> String {
        let (half, target) = (self.half_width_deg, self.target_ci_deg);
        if self.target_met {
            format!("the target is met: +-{half:.3} deg within +-{target:.3} deg")
        } else if !self.lag_determined {
            format!(
                "the lag is not yet determined (+-{:.1} s): turn onto another course; on \
                 one straight leg the lag and the orientation trade (about 0.44 deg per \
                 second)",
                self.lag_ci95_s
            )
        } else if self.arm_ci95_deg.powi(2) > ARM_MOST * half.powi(2) {
            format!(
                "the lever arm's uncertainty is most of the interval (+-{:.3} of +-{half:.3} \
                 deg): measure it (orientation.source_offset_m, source_offset_sigma_m)",
                self.arm_ci95_deg
            )
        } else {
            format!(
                "keep going: +-{half:.3} deg against the target +-{target:.3} deg; the \
                 interval narrows as bearings from new directions accumulate"
            )
        }
    }
}

/// The readout of the wire's `progress` bits (`watch`): (lag determined, target met),
/// None when the estimate was not assessed (the paper method).
pub fn from_bits(bits: u32) -> Option<(bool, bool)> {
    (bits & ASSESSED_BIT != 0)
        .then_some((bits & LAG_DETERMINED_BIT != 0, bits & TARGET_MET_BIT != 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_needs_the_lag_and_the_width() {
        let p = Progress::new(0.08, 0.1, 0.3, 0.0);
        assert!(p.lag_determined && p.target_met);
        assert_eq!(p.bits(), ASSESSED_BIT | LAG_DETERMINED_BIT | TARGET_MET_BIT);
        assert!(
            p.advice().starts_with("the target is met"),
            "{}",
            p.advice()
        );
        // Narrow but the lag open (one straight leg): not met, and the advice is to turn.
        let p = Progress::new(0.08, 0.1, 4.0, 0.0);
        assert!(!p.lag_determined && !p.target_met);
        assert_eq!(p.bits(), ASSESSED_BIT);
        assert!(p.advice().contains("turn"), "{}", p.advice());
        // The lag determined, the interval the lever arm's: measure it.
        let p = Progress::new(0.22, 0.1, 0.2, 0.2);
        assert_eq!((p.lag_determined, p.target_met), (true, false));
        assert_eq!(p.bits(), ASSESSED_BIT | LAG_DETERMINED_BIT);
        assert!(p.advice().contains("lever arm"), "{}", p.advice());
        let p = Progress::new(0.22, 0.1, 0.2, 0.05);
        assert!(p.advice().starts_with("keep going"), "{}", p.advice());
        assert_eq!(from_bits(p.bits()), Some((true, false)));
        assert_eq!(from_bits(0), None);
        // NaN widths never meet a target.
        assert!(!Progress::new(f64::NAN, 0.1, f64::NAN, 0.0).target_met);
    }

    #[test]
    fn the_next_leg_follows_the_advice_until_the_target_is_met() {
        let leg = NextLeg {
            course_deg: 215.0,
            duration_s: 180.0,
            half_width_deg: 0.12,
            present_course_deg: 100.0,
        };
        let p = Progress::new(0.41, 0.1, 4.0, 0.0).with_next_leg(Some(leg));
        assert_eq!(
            p.advice(),
            format!(
                "{}; next leg: course 215 deg for 180 s (turn 115 deg to starboard) -> \
                 +-0.120 deg (now +-0.410)",
                p.standing()
            )
        );
        let port = NextLeg {
            course_deg: 10.0,
            ..leg
        };
        assert!(
            port.sentence(0.4).contains("turn 90 deg to port"),
            "{}",
            port.sentence(0.4)
        );
        let on = NextLeg {
            course_deg: 105.0,
            ..leg
        };
        assert!(on.continues() && on.sentence(0.4).contains("continue on the present course"));
        // Met: no leg advised.
        let met = Progress::new(0.08, 0.1, 0.3, 0.0).with_next_leg(Some(leg));
        assert_eq!(met.advice(), met.standing());
    }
}
