//! Has the array turned? Ships pass one after another, each giving its own (orientation,
//! lag) solution; a trawl or a storm that turns the array splits them into those before
//! and those after. Every split of the time-ordered passes is tried: one orientation
//! before, one after and the one clock offset they all share are fitted together (a turn
//! moves the array, not its clock), and the largest difference of the two orientations
//! over its sigma, when beyond [`CHANGE_CHI2`], is a change. Comparing each side's own
//! joint estimate instead, at its own lag, took two straight passes whose lags were open
//! for a 2 degree turn (chi-square 33). Both estimates are reported, and the estimate of
//! the array as it lies now is the later side's, at the clock offset the side before
//! knows too ([`lag_before`]). A turn reported stays while its split shows it beyond
//! [`KEEP_CHI2`] ([`change_kept`]): fits that go on across it mix both sides more as they
//! grow.

use serde::Serialize;

use nalgebra::{Matrix3, Vector3};

use super::joint::{combine_ships, LagPrior, ShipSolution, LAG_PRIOR_SIGMA_S};
use crate::base::angle::wrap_deg;

/// The chi-square (one degree of freedom) of the before-after difference that counts as a
/// turn: 4 sigma, above chi-square(1) 99.9% = 10.8 because the best of every split is
/// taken (a run of n passes tries n - 1).
pub const CHANGE_CHI2: f64 = 16.0;
/// Passes each side of a change must hold: one ship at odds with the others is a ship
/// whose fit is wrong (its lever arm, its track) as often as a turn, and the joint
/// estimate leaves it out; a turn shows in two ships after it agreeing with each other.
pub const MIN_PASSES_PER_SIDE: usize = 2;

/// A detected turn of the array.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Change {
    /// Between the last bearing of the last pass before and the first of the first after
    /// (in the split's order), acquisition-clock ns; for a change placed at a time
    /// ([`change_at`], the fits cut there: `cut`), the last bearing of any pass before
    /// and the first of any after.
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
    /// The middle of the first pass after, acquisition-clock ns: the passes are split by
    /// their middles ([`Change::is_after`]), as they were ordered.
    #[serde(skip)]
    pub split_middle_ns: i64,
    /// How far the passes lie from the two orientations and the one lag fitted: their
    /// chi-square (both numbers of each pass) per degree of freedom (two a pass, three
    /// unknowns). Where the passes were cut at a turn inside them (`cut`), the cut that
    /// leaves each side agreeing best.
    #[serde(skip)]
    pub misfit_per_dof: f64,
}

impl Change {
    /// Whether `pass` is on the side after the turn, as the split put it: by its middle.
    /// Its first bearing after `before_ns` is not enough: passes heard together overlap,
    /// and one of the side before could start or end after one of the side after.
    pub fn is_after(&self, pass: &TimedSolution) -> bool {
        middle_ns(pass) >= self.split_middle_ns
    }
}

/// The middle of a pass's bearings, acquisition-clock ns.
fn middle_ns(pass: &TimedSolution) -> i64 {
    pass.first_ns / 2 + pass.last_ns / 2
}

/// One pass of a ship: its solution and when it was heard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedSolution {
    pub first_ns: i64,
    pub last_ns: i64,
    pub solution: ShipSolution,
}

/// The most significant split of `passes` (in time order by their middle), if beyond
/// [`CHANGE_CHI2`]; each side must hold [`MIN_PASSES_PER_SIDE`] passes.
pub fn detect_change(passes: &[TimedSolution]) -> Option<Change> {
    let mut order: Vec<&TimedSolution> = passes.iter().filter(|p| p.solution.usable()).collect();
    order.sort_by_key(|p| middle_ns(p));
    let solutions: Vec<ShipSolution> = order.iter().map(|p| p.solution).collect();
    let mut best: Option<(f64, usize, Split)> = None;
    for k in MIN_PASSES_PER_SIDE..=solutions.len().saturating_sub(MIN_PASSES_PER_SIDE) {
        let sides: Vec<bool> = (0..solutions.len()).map(|i| i >= k).collect();
        let Some(split) = solve_split(&solutions, &sides) else {
            continue;
        };
        if !split.chi2.is_finite() {
            continue;
        }
        if best.as_ref().is_none_or(|(c, ..)| split.chi2 > *c) {
            best = Some((split.chi2, k, split));
        }
    }
    let (chi2, k, split) = best?;
    (chi2 > CHANGE_CHI2).then(|| Change {
        after_ns: order[k - 1].last_ns,
        before_ns: order[k].first_ns,
        orientation_before_deg: wrap_deg(split.before_deg),
        sigma_before_deg: split.sigma_before_deg,
        orientation_after_deg: wrap_deg(split.after_deg),
        sigma_after_deg: split.sigma_after_deg,
        chi2,
        passes_before: k,
        passes_after: solutions.len() - k,
        split_middle_ns: middle_ns(order[k]),
        misfit_per_dof: split.misfit_per_dof,
    })
}

/// The turn as though at `at_ns`: `passes` split by their middles there (before, after),
/// fitted as [`detect_change`] fits a split, whatever its chi-square (the caller judges
/// it against [`CHANGE_CHI2`]). None unless each side holds [`MIN_PASSES_PER_SIDE`]
/// usable passes.
pub fn change_at(passes: &[TimedSolution], at_ns: i64) -> Option<Change> {
    let usable: Vec<&TimedSolution> = passes.iter().filter(|p| p.solution.usable()).collect();
    let sides: Vec<bool> = usable.iter().map(|p| middle_ns(p) >= at_ns).collect();
    let after = sides.iter().filter(|&&a| a).count();
    if after < MIN_PASSES_PER_SIDE || usable.len() - after < MIN_PASSES_PER_SIDE {
        return None;
    }
    let solutions: Vec<ShipSolution> = usable.iter().map(|p| p.solution).collect();
    let split = solve_split(&solutions, &sides)?;
    let side = |after: bool| usable.iter().zip(&sides).filter(move |(_, &a)| a == after);
    Some(Change {
        after_ns: side(false).map(|(p, _)| p.last_ns).max()?,
        before_ns: side(true).map(|(p, _)| p.first_ns).min()?,
        orientation_before_deg: wrap_deg(split.before_deg),
        sigma_before_deg: split.sigma_before_deg,
        orientation_after_deg: wrap_deg(split.after_deg),
        sigma_after_deg: split.sigma_after_deg,
        chi2: split.chi2,
        passes_before: usable.len() - after,
        passes_after: after,
        split_middle_ns: at_ns,
        misfit_per_dof: split.misfit_per_dof,
    })
}

/// The chi-square (one degree of freedom) that keeps a turn reported before, at its split
/// or its cut ([`change_kept`], `cut`): a lower bar than [`CHANGE_CHI2`] for a turn
/// already found, so that it does not come and go with each estimate (hysteresis). Its
/// place was the best of many splits on mostly the same passes, so this is not a single
/// trial's 99.9%, which its value is.
pub const KEEP_CHI2: f64 = 10.8;

/// `previous`, the turn reported last, where `passes` split at its place no longer show a
/// turn the best of every split shows ([`detect_change`]) but still show it beyond
/// [`KEEP_CHI2`]. A ship's fit across the turn mixes both orientations, more as it
/// grows, and the whole fits' best split fell below [`CHANGE_CHI2`] between estimates
/// (`tests_cut`: at 360 s, where -35.30 deg, 95% [-35.78, -34.83], was published for the
/// array turned to -32.2 since 240 s).
pub fn change_kept(passes: &[TimedSolution], previous: &Change) -> Option<Change> {
    change_at(passes, previous.split_middle_ns)
        .filter(|c| c.chi2 > KEEP_CHI2 && c.misfit_per_dof.is_finite())
}

/// What the passes before `change` know of the clock offset, for the estimate of the array
/// as it lies since: their joint estimate's lag (a turn moves the array, not its clock).
/// The side after alone took it from ships heard only since the turn, and at 50 s after a
/// turn three fits of 20-40 s of bearings agreed on a lag 16 s off and an orientation 6
/// deg off, 95% +-1.5 (`tests_cut`).
///
/// Every pass the split puts before counts, fits going on included. Such a fit may mix
/// both sides where it goes on across the turn, until it can be cut (`cut`), and its lag
/// with them: at one estimate in `tests_cut` the prior was 0.45 +- 0.45 s for a clock
/// 2.1 s off (the side after was then 28 deg wide, and held). Taking only the passes
/// heard before the side after's first bearing left none where the side after was two
/// such fits (heard from the start), and -37.8 was published for the array at -32.2. A
/// fit cut at the turn gives a piece each side, and the two share the ship's lever arm
/// error, as two passes of one ship do: the joint takes them as independent, here as
/// everywhere. The lag's sigma is as the joint gives it, scaled by its spread where the
/// passes disagree.
pub fn lag_before(change: &Change, passes: &[TimedSolution]) -> Option<LagPrior> {
    let before: Vec<ShipSolution> = passes
        .iter()
        .filter(|p| !change.is_after(p))
        .map(|p| p.solution)
        .collect();
    LagPrior::of(&combine_ships(&before)?)
}

/// One orientation for the ships before, one for those after, one lag for all.
struct Split {
    before_deg: f64,
    after_deg: f64,
    sigma_before_deg: f64,
    sigma_after_deg: f64,
    /// (after - before)^2 over its variance, their covariance included.
    chi2: f64,
    /// The ships' chi-square about the solution per degree of freedom.
    misfit_per_dof: f64,
}

/// The weighted least squares of (alpha before, alpha after, L), as `joint::solve` with
/// two orientations, ship i after where `after[i]`; angles about the first ship's.
fn solve_split(ships: &[ShipSolution], after: &[bool]) -> Option<Split> {
    let reference = ships.first()?.orientation_deg;
    let mean_lag = ships.iter().map(|s| s.lag_s).sum::<f64>() / ships.len() as f64;
    let w0 = 1.0 / (LAG_PRIOR_SIGMA_S * LAG_PRIOR_SIGMA_S);
    let mut a = Matrix3::<f64>::zeros();
    let mut b = Vector3::<f64>::zeros();
    a[(2, 2)] = w0;
    b[2] = w0 * mean_lag;
    for (i, s) in ships.iter().enumerate() {
        let g = usize::from(after[i]);
        let (wa, wl, slope) = (1.0 / s.conditional_var(), s.lag_weight(), s.slope_deg_per_s);
        // alpha_g - slope L = c, weight wa; L = L_i, weight wl.
        let c = wrap_deg(s.orientation_deg - reference) - slope * s.lag_s;
        let mut row = Vector3::zeros();
        row[g] = 1.0;
        row[2] = -slope;
        a += wa * row * row.transpose();
        b += wa * c * row;
        a[(2, 2)] += wl;
        b[2] += wl * s.lag_s;
    }
    let p = a.try_inverse()?;
    let x = p * b;
    let var_d = p[(0, 0)] + p[(1, 1)] - 2.0 * p[(0, 1)];
    if !(var_d.is_finite() && var_d > 0.0) {
        return None;
    }
    let d = x[1] - x[0];
    let misfit: f64 = ships
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let alpha = x[usize::from(after[i])];
            let at_lag =
                wrap_deg(s.orientation_deg - reference) + s.slope_deg_per_s * (x[2] - s.lag_s);
            let r = wrap_deg(at_lag - alpha);
            r * r / s.conditional_var() + (x[2] - s.lag_s).powi(2) * s.lag_weight()
        })
        .sum();
    let dof = (2 * ships.len()).saturating_sub(3).max(1);
    Some(Split {
        before_deg: reference + x[0],
        after_deg: reference + x[1],
        sigma_before_deg: p[(0, 0)].sqrt(),
        sigma_after_deg: p[(1, 1)].sqrt(),
        chi2: d * d / var_d,
        misfit_per_dof: misfit / dof as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::super::joint::combine_ships_with;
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
                lag_share: 1.0,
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

    /// Passes heard together overlap: the second pass before the turn (200 to 1000 s,
    /// its middle 600 s) goes on after the first after it starts (500 s). The sides are
    /// the split's, by the passes' middles: the second pass is before, though it ends
    /// after the first bearing of the side after.
    #[test]
    fn overlapping_passes_keep_the_sides_of_their_split() {
        let span = |from_s: i64, to_s: i64, alpha: f64| TimedSolution {
            first_ns: from_s * 1_000_000_000,
            last_ns: to_s * 1_000_000_000,
            ..pass(0, alpha)
        };
        let passes = [
            span(0, 400, -35.2),
            span(200, 1000, -35.25),
            span(500, 900, -32.2),
            span(800, 1200, -32.15),
        ];
        let c = detect_change(&passes).unwrap();
        assert_eq!((c.passes_before, c.passes_after), (2, 2));
        assert_eq!(c.before_ns, 500_000_000_000);
        // The second pass's middle is after the side after's first bearing.
        assert!(middle_ns(&passes[1]) >= c.before_ns);
        let after: Vec<bool> = passes.iter().map(|p| c.is_after(p)).collect();
        assert_eq!(after, [false, false, true, true]);
    }

    /// Two ships before a turn whose valleys cross at the lag 2 s; two after it on alike
    /// courses (parallel valleys, which fix no lag together) whose own lags are 3 s off.
    /// Alone, the side after takes their lag and sits 1.2 deg off; with the lag the side
    /// before knows (`lag_before`), it is the split's joint fit of both sides, one lag
    /// shared, and within 0.1 deg of the truth.
    #[test]
    fn the_side_after_a_turn_takes_the_lag_the_side_before_knows() {
        let ship = |k: i64, at_2s: f64, slope: f64, lag: f64, sigma_lag: f64| TimedSolution {
            solution: ShipSolution {
                orientation_deg: at_2s + slope * (lag - 2.0),
                sigma_deg: 1.0,
                lag_s: lag,
                sigma_lag_s: sigma_lag,
                slope_deg_per_s: slope,
                lag_share: 1.0,
            },
            ..pass(k, 0.0)
        };
        let passes = [
            ship(0, -35.2, 0.5, 2.0, 1.0),
            ship(1, -35.2, -0.5, 2.0, 1.0),
            ship(2, -32.2, 0.4, 5.0, 3.0),
            ship(3, -32.2, 0.4, 5.0, 3.0),
        ];
        let c = detect_change(&passes).unwrap();
        assert_eq!((c.passes_before, c.passes_after), (2, 2));
        let after: Vec<ShipSolution> = passes[2..].iter().map(|p| p.solution).collect();
        let alone = combine_ships(&after).unwrap();
        let prior = lag_before(&c, &passes).unwrap();
        let with = combine_ships_with(&after, Some(prior)).unwrap();
        // Measured: alone -31.00 at 5.0 s; with the lag before (2.00 +- 0.61 s), -32.108
        // +- 0.325 at 2.23 s, the split's -32.107 +- 0.325.
        assert!((alone.orientation_deg + 32.2).abs() > 1.0, "{alone:?}");
        assert!((with.orientation_deg + 32.2).abs() < 0.15, "{with:?}");
        assert!((prior.lag_s - 2.0).abs() < 0.01, "{prior:?}");
        assert!(
            (with.orientation_deg - c.orientation_after_deg).abs() < 0.01,
            "{with:?} {c:?}"
        );
        assert!(
            (with.sigma_deg - c.sigma_after_deg).abs() < 0.01,
            "{with:?} {c:?}"
        );
    }

    /// A turn reported before is kept at its split while that split shows it beyond
    /// `KEEP_CHI2`, though no split reaches `CHANGE_CHI2`; within noise it is dropped.
    #[test]
    fn a_turn_reported_is_kept_while_its_split_shows_it() {
        let passes = |alphas: [f64; 4]| -> Vec<TimedSolution> {
            alphas
                .iter()
                .enumerate()
                .map(|(k, &a)| pass(k as i64, a))
                .collect()
        };
        let turned = passes([-35.2, -35.2, -32.2, -32.2]);
        let previous = detect_change(&turned).unwrap();
        // 0.55 deg apart, each side's mean +-0.106: chi-square 0.55^2 / 0.0225 = 13.4.
        let fainter = passes([-35.2, -35.2, -34.65, -34.65]);
        let best = detect_change(&fainter);
        assert!(best.is_none(), "{best:?}");
        let kept = change_kept(&fainter, &previous).expect("kept");
        assert!((kept.chi2 - 13.4).abs() < 0.5, "{kept:?}");
        assert_eq!((kept.passes_before, kept.passes_after), (2, 2));
        let steady = passes([-35.2, -35.2, -35.0, -35.0]);
        assert!(change_kept(&steady, &previous).is_none());
    }
}
