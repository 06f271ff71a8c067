//! One orientation and one clock offset for the array from every ship's fit. A ship's fit
//! gives its orientation alpha_i and lag L_i with their sigmas, and how its orientation
//! trades with its lag along its valley, v_i = d alpha / d L at its best fit (measured by
//! a second fit with the lag held one second away). Its lag is the clock offset only to
//! within its lever arm's forward error over its speed (sigma_A): sigma_L^2 = sigma_F^2 +
//! sigma_A^2, sigma_F the fit's own. The arm moves the whole valley along the lag, so it
//! adds to the lag's variance and not to the orientation's (sigma_alpha, from a fit with
//! the arm held, carries only what of the arm's error the lag does not take up,
//! `orientation::sine` `arm_response`): the covariance of (alpha_i, L_i) is
//! [[sigma_alpha^2, v_i sigma_F^2], [v_i sigma_F^2, sigma_L^2]]. As a Gaussian: L ~
//! N(L_i, sigma_L^2) and alpha | L ~ N(alpha_i + s_i (L - L_i), sigma_alpha^2 - s_i^2
//! sigma_L^2), with s_i = v_i sigma_F^2 / sigma_L^2 (`ShipSolution::slope_deg_per_s`):
//! the valley read at L_i + (sigma_F^2 / sigma_L^2)(L - L_i), the fit's lag that a clock
//! offset L stands for, the rest of the difference being the arm's. Taking s_i = v_i, as
//! before, took the arm's share of the lag as known along the valley: the conditional
//! variance went to its floor and the joint's interval held the truth in 32 of 40 runs
//! of four close fast ships at bearing level (rms z 2.03; 39 of 40 with the AIS positions
//! exact). Two straight passes on different courses trade at
//! different slopes: together they fix both, where neither does alone. The ships' errors
//! are independent (their own GPS, lever arms and bearings), so their information adds.

use super::TRADE_STEP_S;
use crate::base::angle::wrap_deg;

/// chi-square with two degrees of freedom at 99.9%: a ship this far from the others'
/// joint estimate is left out.
pub const CHI2_2_999: f64 = 13.816;
/// The spread (chi-square over its degrees of freedom) within which the ships left agree.
pub const AGREE_BIRGE: f64 = 2.0;
/// The least share of a ship's orientation variance kept with the lag known.
pub const CONDITIONAL_FLOOR: f64 = 0.1;
/// The lag's 1 sigma taken where a ship's fit gives none, seconds (the lag window's
/// half-width: the clock offset is somewhere in it).
pub(super) const LAG_PRIOR_SIGMA_S: f64 = 30.0;

/// One ship's fit, as [`combine_ships`] takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShipSolution {
    pub orientation_deg: f64,
    /// 1 sigma of the orientation (its whole interval, lag uncertainty included).
    pub sigma_deg: f64,
    pub lag_s: f64,
    pub sigma_lag_s: f64,
    /// d alpha / d L of the Gaussian (the module documentation's s_i): the valley's slope
    /// times `lag_share`, degrees per second.
    pub slope_deg_per_s: f64,
    /// The fit's own share of the lag's variance, sigma_F^2 / sigma_L^2 in [0, 1] (the
    /// rest is the lever arm's); 1 for a pass from the journal, which keeps s_i itself.
    pub lag_share: f64,
}

impl ShipSolution {
    /// Its orientation were the lag `lag_s`.
    pub fn orientation_at(&self, lag_s: f64) -> f64 {
        wrap_deg(self.orientation_deg + self.slope_deg_per_s * (lag_s - self.lag_s))
    }

    /// The variance of alpha with the lag known, degrees^2: the part of its interval the
    /// lag does not explain, floored at [`CONDITIONAL_FLOOR`] of the whole (a fit whose
    /// interval the lag explains all of is not taken as exact along its valley).
    pub(super) fn conditional_var(&self) -> f64 {
        let whole = self.sigma_deg * self.sigma_deg;
        let lag_part = (self.slope_deg_per_s * self.sigma_lag_s).powi(2);
        (whole - lag_part).max(CONDITIONAL_FLOOR * whole)
    }

    pub(super) fn lag_weight(&self) -> f64 {
        if self.sigma_lag_s.is_finite() && self.sigma_lag_s > 0.0 {
            1.0 / (self.sigma_lag_s * self.sigma_lag_s)
        } else {
            0.0
        }
    }

    /// The lag along its own valley that the clock offset `lag_s` stands for: its own lag
    /// moved by its share of the difference (the rest of the difference is taken as its
    /// lever arm's), the point of its valley the Gaussian's mean at `lag_s` reads.
    pub fn fit_lag_at(&self, lag_s: f64) -> f64 {
        self.lag_s + self.lag_share * (lag_s - self.lag_s)
    }

    /// Whether its valley should be measured again for the joint's `lag_s`: the lag it
    /// stands for ([`ShipSolution::fit_lag_at`]) further than [`RELINEARISE_S`] from its own.
    pub fn far_from(&self, lag_s: f64) -> bool {
        self.usable() && (self.fit_lag_at(lag_s) - self.lag_s).abs() > RELINEARISE_S
    }

    /// Its valley as the line through `here` and `there`, two fits of it with the lag
    /// held (each its orientation and the lag it reached; `here` held at the lag the
    /// joint's stands for, [`ShipSolution::fit_lag_at`]): its orientation at its own lag
    /// read along that line, the valley's tangent, and the Gaussian's slope that tangent
    /// times `lag_share`, so that its mean at the joint's lag is `here`'s orientation.
    /// Its sigmas and its own lag, the lag's measurement, stay. None where the two lags
    /// are closer than 0.1 s (the lag window's edge) or an orientation is not finite.
    pub fn tangent_through(&self, here: (f64, f64), there: (f64, f64)) -> Option<ShipSolution> {
        let dl = there.1 - here.1;
        if !(here.0.is_finite() && there.0.is_finite() && dl.abs() > 0.1) {
            return None;
        }
        let valley = wrap_deg(there.0 - here.0) / dl;
        Some(ShipSolution {
            orientation_deg: wrap_deg(here.0 + valley * (self.lag_s - here.1)),
            slope_deg_per_s: self.lag_share * valley,
            ..*self
        })
    }

    pub(super) fn usable(&self) -> bool {
        [
            self.orientation_deg,
            self.sigma_deg,
            self.lag_s,
            self.slope_deg_per_s,
        ]
        .iter()
        .all(|v| v.is_finite())
            && self.sigma_deg > 0.0
    }
}

/// What is known of the clock offset from elsewhere, a Gaussian: after a turn of the array,
/// the ships before it (a turn moves the array, not its clock). Where none is given, the
/// lag is taken as somewhere in the lag window, [`LAG_PRIOR_SIGMA_S`] about the ships'
/// mean lag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LagPrior {
    pub lag_s: f64,
    pub sigma_s: f64,
}

impl LagPrior {
    /// The lag `joint` found, as known to its sigma; None where either is not finite or
    /// the sigma is not positive.
    pub fn of(joint: &JointEstimate) -> Option<LagPrior> {
        (joint.lag_s.is_finite() && joint.sigma_lag_s.is_finite() && joint.sigma_lag_s > 0.0)
            .then_some(LagPrior {
                lag_s: joint.lag_s,
                sigma_s: joint.sigma_lag_s,
            })
    }

    fn weight(&self) -> f64 {
        1.0 / (self.sigma_s * self.sigma_s)
    }
}

/// The joint estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct JointEstimate {
    pub orientation_deg: f64,
    pub sigma_deg: f64,
    pub lag_s: f64,
    pub sigma_lag_s: f64,
    /// Per input ship: in the estimate.
    pub included: Vec<bool>,
    /// The chi-square of the ships kept (and of a [`LagPrior`] given) about the
    /// estimate, and its degrees of freedom.
    pub chi2: f64,
    pub dof: usize,
}

/// The weighted least squares of `ships` in (alpha, L) (see the module documentation);
/// with three or more, the ship most at odds is left out while its chi-square exceeds
/// [`CHI2_2_999`]. The spread of those kept scales the covariance when it exceeds their
/// sigmas (Birge ratio). None without a usable ship.
pub fn combine_ships(ships: &[ShipSolution]) -> Option<JointEstimate> {
    combine_ships_with(ships, None)
}

/// [`combine_ships`] with the lag known as `prior` (a measurement of it beside the
/// ships', in their spread too).
pub fn combine_ships_with(
    ships: &[ShipSolution],
    prior: Option<LagPrior>,
) -> Option<JointEstimate> {
    let mut included: Vec<bool> = ships.iter().map(ShipSolution::usable).collect();
    loop {
        let solved = solve(ships, &included, prior)?;
        let kept = included.iter().filter(|&&k| k).count();
        if kept >= 3 {
            if let Some(i) = the_one_at_odds(ships, &included, &solved, prior) {
                included[i] = false;
                continue;
            }
        }
        let (chi2, dof) = spread(ships, &included, &solved, prior);
        let birge = if dof > 0 {
            (chi2 / dof as f64).max(1.0)
        } else {
            1.0
        };
        return Some(JointEstimate {
            orientation_deg: wrap_deg(solved.alpha),
            sigma_deg: (solved.var_alpha * birge).sqrt(),
            lag_s: solved.lag,
            sigma_lag_s: (solved.var_lag * birge).sqrt(),
            included,
            chi2,
            dof,
        });
    }
}

/// A ship whose own lag lies further than this from the one the joint's stands for
/// ([`ShipSolution::fit_lag_at`]), seconds, is measured again there
/// ([`combine_relinearised`]): twice the step its slope was measured over
/// (`TRADE_STEP_S`).
pub const RELINEARISE_S: f64 = 2.0;
/// A ship measured again is measured once more when the point of its valley the joint's
/// lag stands for ([`ShipSolution::fit_lag_at`]) has moved this far from where it was
/// measured, seconds.
pub const RELINEARISE_MOVE_S: f64 = 0.25;
/// The most rounds of measuring again and solving.
pub const RELINEARISE_ROUNDS: usize = 4;

/// [`combine_ships`], each ship's valley measured where the joint puts it: Gauss-Newton
/// on the ships' valleys. A ship's slope is measured 1 s from its own fit; further along,
/// its valley need not be a line (a fit whose lag a failed frequency pulled 13 s off had
/// a valley of -2.1 deg/s there and a flat one at the true lag; two such met at a tight
/// wrong -7.94 deg). So a ship whose lag lies more than [`RELINEARISE_S`] from the one
/// the joint's stands for on its valley ([`ShipSolution::fit_lag_at`]: the joint's lag
/// less the lever arm's share of the difference) is fitted with its lag held there and 1
/// s from it (`held_at(i, lag)`: its orientation with the lag held there and the lag the
/// fit reached; None where it cannot be, as for an ended pass, whose fit is gone: it
/// keeps its valley), its valley becomes the tangent there
/// ([`ShipSolution::tangent_through`]), and the ships are solved again while that lag
/// moves by more than [`RELINEARISE_MOVE_S`], up to [`RELINEARISE_ROUNDS`] times. A ship
/// the joint's lag comes back near gets its own valley back. `ships` keeps the valleys
/// used. With `prior`, as [`combine_ships_with`].
pub fn combine_relinearised(
    ships: &mut [ShipSolution],
    prior: Option<LagPrior>,
    mut held_at: impl FnMut(usize, f64) -> Option<(f64, f64)>,
) -> Option<JointEstimate> {
    let own: Vec<ShipSolution> = ships.to_vec();
    // Per ship: the lag it was last measured at (NaN: not measured).
    let mut tried = vec![f64::NAN; ships.len()];
    let mut joint = combine_ships_with(ships, prior)?;
    for _ in 0..RELINEARISE_ROUNDS {
        let lag = joint.lag_s;
        let mut changed = false;
        for (i, s) in ships.iter_mut().enumerate() {
            // The point of its valley the joint's lag stands for.
            let at = own[i].fit_lag_at(lag);
            if !own[i].far_from(lag) {
                // Back near its own lag: its own valley is the better line there.
                if *s != own[i] {
                    *s = own[i];
                    changed = true;
                }
                tried[i] = f64::NAN;
                continue;
            }
            if (at - tried[i]).abs() <= RELINEARISE_MOVE_S {
                continue;
            }
            tried[i] = at;
            let Some(here) = held_at(i, at) else {
                continue;
            };
            // 1 s on, or back where that leaves the lag window.
            let line = held_at(i, here.1 + TRADE_STEP_S)
                .and_then(|there| own[i].tangent_through(here, there))
                .or_else(|| {
                    let back = held_at(i, here.1 - TRADE_STEP_S)?;
                    own[i].tangent_through(here, back)
                });
            if let Some(line) = line {
                *s = line;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        // The last joint stands where the new valleys leave none (not seen: the lag's
        // prior keeps the equations solvable).
        match combine_ships_with(ships, prior) {
            Some(j) => joint = j,
            None => break,
        }
    }
    Some(joint)
}

/// The chi-square of the kept ships (and of `prior`) about `solved`, and its degrees of
/// freedom (two numbers per ship, one for the prior, two unknowns).
fn spread(
    ships: &[ShipSolution],
    included: &[bool],
    solved: &Solved,
    prior: Option<LagPrior>,
) -> (f64, usize) {
    let kept = included.iter().filter(|&&k| k).count();
    let ships_chi2: f64 = (0..ships.len())
        .filter(|&i| included[i])
        .map(|i| chi2_of(&ships[i], solved))
        .sum();
    let prior_chi2 = prior.map_or(0.0, |p| (solved.lag - p.lag_s).powi(2) * p.weight());
    let numbers = 2 * kept + usize::from(prior.is_some());
    (ships_chi2 + prior_chi2, numbers.saturating_sub(2))
}

/// The ship to leave out: beyond [`CHI2_2_999`] of the joint estimate, and the only one
/// whose leaving makes the others agree (their spread within [`AGREE_BIRGE`]; a lag
/// `prior` is never left out, and its misfit counts in the spread). Where two
/// ships disagree and a third is too vague to side with either, leaving either out
/// agrees: neither is left out, and the spread widens the interval instead (a coin-flip
/// would publish the wrong one's tight interval half of the time).
fn the_one_at_odds(
    ships: &[ShipSolution],
    included: &[bool],
    solved: &Solved,
    prior: Option<LagPrior>,
) -> Option<usize> {
    let mut found = None;
    for i in (0..ships.len()).filter(|&i| included[i]) {
        if chi2_of(&ships[i], solved) <= CHI2_2_999 {
            continue;
        }
        let mut without = included.to_vec();
        without[i] = false;
        let Some(rest) = solve(ships, &without, prior) else {
            continue;
        };
        let (chi2, dof) = spread(ships, &without, &rest, prior);
        if dof > 0 && chi2 / dof as f64 <= AGREE_BIRGE {
            if found.is_some() {
                return None;
            }
            found = Some(i);
        }
    }
    found
}

struct Solved {
    /// Degrees, about no reference (wrapped by the caller).
    alpha: f64,
    lag: f64,
    var_alpha: f64,
    var_lag: f64,
}

/// The normal equations of the kept ships and the lag's `prior`, angles about the first
/// kept ship.
fn solve(ships: &[ShipSolution], included: &[bool], prior: Option<LagPrior>) -> Option<Solved> {
    let kept: Vec<&ShipSolution> = ships
        .iter()
        .zip(included)
        .filter(|(_, &k)| k)
        .map(|(s, _)| s)
        .collect();
    let reference = kept.first()?.orientation_deg;
    // Without a prior, a weak one keeps the system solvable when no ship fixes the lag.
    let prior = prior.unwrap_or_else(|| LagPrior {
        lag_s: kept.iter().map(|s| s.lag_s).sum::<f64>() / kept.len() as f64,
        sigma_s: LAG_PRIOR_SIGMA_S,
    });
    let w0 = prior.weight();
    let (mut a00, mut a01, mut a11) = (0.0, 0.0, w0);
    let (mut b0, mut b1) = (0.0, w0 * prior.lag_s);
    for s in &kept {
        let wa = 1.0 / s.conditional_var();
        let wl = s.lag_weight();
        let slope = s.slope_deg_per_s;
        // alpha - slope L = (alpha_i - reference) - slope L_i, weight wa; L = L_i, weight wl.
        let c = wrap_deg(s.orientation_deg - reference) - slope * s.lag_s;
        a00 += wa;
        a01 -= wa * slope;
        a11 += wa * slope * slope + wl;
        b0 += wa * c;
        b1 += -wa * slope * c + wl * s.lag_s;
    }
    let det = a00 * a11 - a01 * a01;
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    let alpha = (a11 * b0 - a01 * b1) / det;
    let lag = (a00 * b1 - a01 * b0) / det;
    Some(Solved {
        alpha: reference + alpha,
        lag,
        var_alpha: a11 / det,
        var_lag: a00 / det,
    })
}

/// A ship's chi-square about the joint solution (both of its numbers).
fn chi2_of(s: &ShipSolution, j: &Solved) -> f64 {
    let r_alpha = wrap_deg(s.orientation_at(j.lag) - j.alpha);
    let r_lag = j.lag - s.lag_s;
    r_alpha * r_alpha / s.conditional_var() + r_lag * r_lag * s.lag_weight()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ship(alpha: f64, sigma: f64, lag: f64, sigma_lag: f64, slope: f64) -> ShipSolution {
        ShipSolution {
            orientation_deg: alpha,
            sigma_deg: sigma,
            lag_s: lag,
            sigma_lag_s: sigma_lag,
            slope_deg_per_s: slope,
            lag_share: 1.0,
        }
    }

    /// Two straight passes, each with its lag open (+-3 s) and its orientation trading
    /// with it at +0.44 and -0.30 deg/s; the truth is alpha -35.2 at lag 2.1. Each ship's
    /// own fit sits on its valley at a wrong lag. Together: the truth, with sigmas from
    /// the hand-solved 2 x 2 normal equations.
    #[test]
    fn two_valleys_cross_at_the_truth() {
        let (alpha, lag) = (-35.2, 2.1);
        // Ship 1 found lag 4.1: alpha 0.88 high along its valley; ship 2 lag 0.1.
        let a = ship(alpha + 0.44 * 2.0, 1.4, 4.1, 3.0, 0.44);
        let b = ship(alpha - 0.30 * -2.0, 1.0, 0.1, 3.0, -0.30);
        let j = combine_ships(&[a, b]).unwrap();
        assert!((j.orientation_deg - alpha).abs() < 0.01, "{j:?}");
        assert!((j.lag_s - lag).abs() < 0.05, "{j:?}");
        // Alone, each is +-1.4 or +-1.0; crossed, far better.
        assert!(j.sigma_deg < 0.35, "{j:?}");
        assert_eq!(j.included, [true, true]);
        // Hand check of the variance: conditional variances 1.96 - 0.44^2 9 = 0.2176 and
        // 1 - 0.81 = 0.19; A = [[wa + wb, -(0.44 wa - 0.30 wb)], [., 0.44^2 wa + 0.09 wb
        // + 2/9 + 1/900]].
        let (wa, wb): (f64, f64) = (1.0 / 0.2176, 1.0 / 0.19);
        let a00 = wa + wb;
        let a01 = -(0.44 * wa - 0.30 * wb);
        let a11 = 0.44 * 0.44 * wa + 0.09 * wb + 2.0 / 9.0 + 1.0 / 900.0;
        let var = a11 / (a00 * a11 - a01 * a01);
        // On their valleys they agree at the truth; their lags, 2 s either side at +-3 s,
        // give chi-square 8/9 on 2 degrees of freedom: no Birge factor.
        assert!((j.chi2 - 8.0 / 9.0).abs() < 1e-9, "{j:?}");
        assert!(
            (j.sigma_deg - var.sqrt()).abs() < 1e-9,
            "{j:?} {}",
            var.sqrt()
        );
    }

    /// A ship far from two that agree is left out (with three); one ship alone is itself.
    #[test]
    fn a_ship_at_odds_is_left_out() {
        let good = [
            ship(-35.2, 0.1, 2.1, 0.2, 0.05),
            ship(-35.25, 0.1, 2.0, 0.2, -0.05),
            ship(-33.0, 0.1, 2.1, 0.2, 0.0),
        ];
        let j = combine_ships(&good).unwrap();
        assert_eq!(j.included, [true, true, false]);
        assert!((j.orientation_deg + 35.22).abs() < 0.05, "{j:?}");
        let one = combine_ships(&good[..1]).unwrap();
        assert!((one.orientation_deg + 35.2).abs() < 1e-6);
        // Alone, its marginal sigma: the conditional part and the lag's through the slope.
        assert!((one.sigma_deg - 0.1).abs() < 0.01, "{one:?}");
        assert!(combine_ships(&[ship(f64::NAN, 1.0, 0.0, 1.0, 0.0)]).is_none());
    }

    /// Two straight valleys measured again give the valleys they were, whatever share of
    /// a ship's lag its lever arm holds: ship 1's fit at lag 10.1 (8 s off, half of its
    /// lag's variance its arm's: its Gaussian's slope 0.22 where its valley's is 0.44),
    /// ship 2's at -5.9 (8 s off, no arm). Both far from the joint's lag, both measured
    /// again (ship 1 at 6.1, the lag 2.1 stands for on its valley), the joint as before:
    /// the truth. Measuring ship 1 at the joint's lag itself, or reading its own lag along
    /// the Gaussian's slope from there, put it 1.76 deg off.
    #[test]
    fn straight_valleys_measured_again_stay_whatever_the_arms_share() {
        let mut a = ship(-35.2 - 0.22 * (2.1 - 10.1), 1.4, 10.1, 3.0, 0.22);
        a.lag_share = 0.5;
        let b = ship(-35.2 + 0.30 * (2.1 + 5.9), 1.0, -5.9, 3.0, -0.30);
        let valley = [0.44, -0.30];
        let ships = [a, b];
        let linear = combine_ships(&ships).unwrap();
        assert!((linear.orientation_deg + 35.2).abs() < 1e-9, "{linear:?}");
        assert!((linear.lag_s - 2.1).abs() < 1e-9, "{linear:?}");
        let mut measured = ships;
        let mut held = [Vec::new(), Vec::new()];
        let j = combine_relinearised(&mut measured, None, |i, lag| {
            held[i].push(lag);
            let s = &ships[i];
            Some((s.orientation_deg + valley[i] * (lag - s.lag_s), lag))
        })
        .unwrap();
        assert!((held[0][0] - 6.1).abs() < 1e-9, "{held:?}");
        assert!((held[1][0] - 2.1).abs() < 1e-9, "{held:?}");
        for (m, s) in measured.iter().zip(&ships) {
            assert!(
                (m.orientation_deg - s.orientation_deg).abs() < 1e-9,
                "{m:?}"
            );
            assert!(
                (m.slope_deg_per_s - s.slope_deg_per_s).abs() < 1e-9,
                "{m:?}"
            );
        }
        assert!(
            (j.orientation_deg - linear.orientation_deg).abs() < 1e-9,
            "{j:?}"
        );
        assert!((j.sigma_deg - linear.sigma_deg).abs() < 1e-9, "{j:?}");
    }

    /// Two ships whose fits sit at wrong lags (12.1 and -7.9 s, +-10 s), their true
    /// valleys curved differently (alpha = -35.2 + c (L - 2.1)^2, c = 0.1 and 0.06: at
    /// their own lags +2.0 and -1.2 deg/s), a vague sound third near the truth, and an
    /// ended pass far off in lag (-3 +- 4 s, flat valley), which cannot be measured
    /// again. The tangents cross at a wrong -42.7, 48 sigma from the truth; measured
    /// again at the joint's lag (over rounds: the lag moves), the tangents there cross
    /// where a brute-force minimisation of the curves does.
    #[test]
    fn valleys_measured_again_at_the_joint_lag_cross_where_the_curves_do() {
        let curve = |c: f64| move |lag: f64| -35.2 + c * (lag - 2.1).powi(2);
        let (a, b) = (curve(0.1), curve(0.06));
        let ships = [
            ship(a(12.1), 0.2, 12.1, 10.0, 2.0),
            ship(b(-7.9), 0.2, -7.9, 10.0, -1.2),
            ship(-35.9, 2.6, 2.35, 3.0, -0.46),
            ship(-35.2, 1.0, -3.0, 4.0, 0.0),
        ];
        let linear = combine_ships(&ships).unwrap();
        // Measured: -42.68 +- 0.156, every ship kept (two at odds: the spread widens it).
        assert!((linear.orientation_deg + 42.7).abs() < 0.5, "{linear:?}");
        assert!((linear.orientation_deg + 35.2).abs() > 10.0 * linear.sigma_deg);
        let mut measured = ships;
        let mut calls = [0; 4];
        let j = combine_relinearised(&mut measured, None, |i, lag| {
            calls[i] += 1;
            [Some((a(lag), lag)), Some((b(lag), lag)), None, None][i]
        })
        .unwrap();
        // The reference: the curves' own least squares in (alpha, L) by brute force, with
        // the lag-held variances and lag weights the joint takes (the two curved ships'
        // at the floor of `conditional_var` with either slope).
        let objective = |alpha: f64, lag: f64| {
            let w0 = 1.0 / (LAG_PRIOR_SIGMA_S * LAG_PRIOR_SIGMA_S);
            let mean = ships.iter().map(|s| s.lag_s).sum::<f64>() / 4.0;
            let fits = [
                a(lag),
                b(lag),
                ships[2].orientation_at(lag),
                ships[3].orientation_at(lag),
            ];
            w0 * (lag - mean).powi(2)
                + ships
                    .iter()
                    .zip(fits)
                    .map(|(s, f)| {
                        (alpha - f).powi(2) / s.conditional_var()
                            + (lag - s.lag_s).powi(2) * s.lag_weight()
                    })
                    .sum::<f64>()
        };
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for k in 0..=1200 {
            let lag = -4.0 + 0.01 * k as f64;
            for m in 0..=2000 {
                let alpha = -36.2 + 0.001 * m as f64;
                let v = objective(alpha, lag);
                if v < best.0 {
                    best = (v, alpha, lag);
                }
            }
        }
        // Measured: -35.147 +- 0.070 at lag 0.82 +- 1.97, every ship kept, four rounds;
        // brute force -35.156 at lag 1.36 (its grid 0.001 deg by 0.01 s).
        assert_eq!(j.included, [true, true, true, true], "{j:?}");
        assert!((j.orientation_deg - best.1).abs() < 0.03, "{j:?} {best:?}");
        assert!(
            (j.orientation_deg + 35.2).abs() < 2.0 * j.sigma_deg,
            "{j:?}"
        );
        // The sound third never far; the pass not measurable: both as they came.
        assert_eq!(calls[2], 0);
        assert_eq!((measured[2], measured[3]), (ships[2], ships[3]));
    }
}
