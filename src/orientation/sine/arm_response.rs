//! The lever arm's share of a frequency's interval: the fit holds the lever arm at
//! `orientation.source_offset_m`, and what an error of `source_offset_sigma_m` would do to
//! alpha is measured by refitting with the arm moved.

use super::frequency_fit::{objective, sights, variances, wls, Settings};
use super::lag::{search_to, Elevation};
use super::smoothed_track::Track;
use super::workspace::Workspace;

/// The lever arm's share of alpha's uncertainty, degrees. The fit holds the lever arm at
/// `orientation.source_offset_m`; each of its components is moved by `ARM_STEP_M` (at
/// most its sigma, `source_offset_sigma_m`) and the fit redone (the lag searched again
/// within `window`, m by the weighted least squares; n, the elevation, the weights and the
/// memory's shifts held); alpha's slope times sigma is r_k, and sigma = sqrt(r_f^2 +
/// r_s^2). Refitted rather than linearised through the covariance: a forward error is
/// mostly a lag (sigma / speed), and what is left, the small difference of the two in the
/// turns, is sensitive to how each derivative is taken. On a clean three-leg run the full
/// fit with the configured arm moved gave 0.0023 deg per metre; the linearisation 0.0055,
/// these refits 0.0033 (on `evaluate`'s loiter runs about 3 times the full fit's: the
/// interval is conservative where the arm is not configured).
#[allow(clippy::too_many_arguments)]
pub(super) fn arm_response(
    ws: &mut Workspace,
    track: &Track,
    s: &Settings,
    lag: f64,
    n: [f64; 2],
    elevation: Elevation,
    eta: f64,
    window: [f64; 2],
    alpha_deg: f64,
) -> f64 {
    let sigma = s.geometry.lever_arm_sigma_m;
    let reach = ARM_LAG_REACH_STEPS * s.lag_step_s;
    let mut var = 0.0;
    for k in 0..2 {
        if !(sigma[k] > 0.0) {
            continue;
        }
        let step = sigma[k].min(ARM_STEP_M);
        // The lag's range of the refits: the fit's +-reach within the window; a refit
        // stopping on its end (but for the lag window's own) would have moved further.
        let range = [(lag - reach).max(window[0]), (lag + reach).min(window[1])];
        let stopped = |l: f64| {
            (range[0] > s.lag_lo_s && l - range[0] < ARM_EDGE_S)
                || (range[1] < s.lag_hi_s && range[1] - l < ARM_EDGE_S)
        };
        // alpha per metre from one refit: at +step, or at -step when +step's lag stopped
        // on its range's end; when both did, +step's (the lag held back absorbs less of
        // the change, so the slope errs large: the interval stays conservative).
        let mut slope = None;
        for sign in [1.0, -1.0] {
            let mut g = s.geometry;
            g.arm_change_m[k] = sign * step;
            let moved = search_to(
                |l| objective(ws, track, &g, l, n, s.gps_sigma_m, elevation, eta),
                range[0],
                range[1],
                s.lag_step_s,
                Some((lag, reach)),
                ARM_LAG_TOLERANCE_S,
            );
            sights(ws, track, &g, moved, n, elevation);
            variances(ws, &g, s.gps_sigma_m, eta, n);
            let Some(w) = wls(ws) else { continue };
            let a = crate::orientation::estimate::orientation_deg(w.m[0], w.m[1]);
            let this = crate::base::angle::diff_deg(a, alpha_deg) / (sign * step);
            if !stopped(moved) {
                slope = Some(this);
                break;
            }
            slope = slope.or(Some(this));
        }
        if let Some(slope) = slope {
            var += (slope * sigma[k]).powi(2);
        }
    }
    var.sqrt()
}

/// The lever arm's change of its refits, metres (at most its sigma): small enough that
/// the lag moves within the window (a forward change is a lag of step / speed), large
/// enough that the track's small wiggles do not set the slope.
const ARM_STEP_M: f64 = 5.0;
/// A refit's lag this near its range's end stopped on it, seconds.
const ARM_EDGE_S: f64 = 0.02;
/// The refits' lag tolerance, seconds: 0.01 s of lag is under 0.005 deg of alpha.
const ARM_LAG_TOLERANCE_S: f64 = 0.01;
/// The lag's search for the lever arm's refits, coarse steps either side of the fit's.
const ARM_LAG_REACH_STEPS: f64 = 2.0;
