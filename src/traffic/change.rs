//! Has the array turned? Ships pass one after another, each giving its own (orientation,
//! lag) solution; a trawl or a storm that turns the array splits them into those before
//! and those after. Every split of the time-ordered passes is tried: the two sides'
//! joint orientations are compared, and the largest difference over its sigma, when
//! beyond [`CHANGE_CHI2`], is a change. Both estimates are reported, and the estimate of
//! the array as it lies now is the later side's.

use serde::Serialize;

use super::joint::{combine_ships, JointEstimate, ShipSolution};
use crate::base::angle::wrap_deg;

/// The chi-square (one degree of freedom) of the before-after difference that counts as a
/// turn: 4 sigma, above chi-square(1) 99.9% = 10.8 because the best of every split is
/// taken (a run of n passes tries n - 1).
pub const CHANGE_CHI2: f64 = 16.0;

/// A detected turn of the array.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Change {
    /// Between the last bearing of the last pass before and the first of the first after,
    /// acquisition-clock ns.
    pub after_ns: i64,
    pub before_ns: i64,
    pub orientation_before_deg: f64,
    pub sigma_before_deg: f64,
    pub orientation_after_deg: f64,
    pub sigma_after_deg: f64,
    /// (after - before)^2 / (sigma_before^2 + sigma_after^2).
    pub chi2: f64,
    /// Passes on each side.
    pub passes_before: usize,
    pub passes_after: usize,
}

/// One pass of a ship: its solution and when it was heard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedSolution {
    pub first_ns: i64,
    pub last_ns: i64,
    pub solution: ShipSolution,
}

/// The most significant split of `passes` (in time order by their middle), if beyond
/// [`CHANGE_CHI2`]; each side must hold one pass at least.
pub fn detect_change(passes: &[TimedSolution]) -> Option<Change> {
    let mut order: Vec<&TimedSolution> = passes.iter().collect();
    order.sort_by_key(|p| p.first_ns / 2 + p.last_ns / 2);
    let solutions: Vec<ShipSolution> = order.iter().map(|p| p.solution).collect();
    let mut best: Option<(f64, usize, JointEstimate, JointEstimate)> = None;
    for k in 1..solutions.len() {
        let (Some(a), Some(b)) = (
            combine_ships(&solutions[..k]),
            combine_ships(&solutions[k..]),
        ) else {
            continue;
        };
        let d = wrap_deg(b.orientation_deg - a.orientation_deg);
        let chi2 = d * d / (a.sigma_deg.powi(2) + b.sigma_deg.powi(2));
        if best.as_ref().is_none_or(|(c, ..)| chi2 > *c) {
            best = Some((chi2, k, a, b));
        }
    }
    let (chi2, k, a, b) = best?;
    (chi2 > CHANGE_CHI2).then(|| Change {
        after_ns: order[k - 1].last_ns,
        before_ns: order[k].first_ns,
        orientation_before_deg: a.orientation_deg,
        sigma_before_deg: a.sigma_deg,
        orientation_after_deg: b.orientation_deg,
        sigma_after_deg: b.sigma_deg,
        chi2,
        passes_before: k,
        passes_after: solutions.len() - k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pass(k: i64, alpha: f64) -> TimedSolution {
        TimedSolution {
            first_ns: k * 600_000_000_000,
            last_ns: k * 600_000_000_000 + 400_000_000_000,
            solution: ShipSolution {
                orientation_deg: alpha,
                sigma_deg: 0.15,
                lag_s: 2.1,
                sigma_lag_s: 0.3,
                slope_deg_per_s: 0.0,
            },
        }
    }

    /// Six passes, the array turned by 3 degrees after the third: found at that split,
    /// both sides' estimates the means of theirs. Within their noise: no change.
    #[test]
    fn a_turn_between_passes_is_found_and_none_where_there_is_none() {
        let alphas = [-35.25, -35.1, -35.2, -32.15, -32.3, -32.2];
        let passes: Vec<TimedSolution> = alphas
            .iter()
            .enumerate()
            .map(|(k, &a)| pass(k as i64, a))
            .collect();
        let c = detect_change(&passes).unwrap();
        assert_eq!((c.passes_before, c.passes_after), (3, 3));
        assert!((c.orientation_before_deg + 35.183).abs() < 0.01, "{c:?}");
        assert!((c.orientation_after_deg + 32.217).abs() < 0.01, "{c:?}");
        assert_eq!(
            (c.after_ns, c.before_ns),
            (1_600_000_000_000, 1_800_000_000_000)
        );
        let steady: Vec<TimedSolution> = [-35.25, -35.1, -35.2, -35.15, -35.3, -35.2]
            .iter()
            .enumerate()
            .map(|(k, &a)| pass(k as i64, a))
            .collect();
        assert!(detect_change(&steady).is_none());
    }
}
