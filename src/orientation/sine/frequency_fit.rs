//! The fit of one frequency: for a trial lag, xi_i = m . q_i is linear in m = eta n, so m
//! is a 2 x 2 weighted least-squares solve; the lag is searched on the weighted residual,
//! the subarray centre follows n over a few passes and the weights are robustly revised.

use super::lag::{search, search_to, Elevation, Geometry};
pub use super::lag_profile::LagProfile;
use super::memory::{self, MemoryModel};
use super::smoothed_track::Track;
use super::uncertainty::{self, Uncertainty};
use super::weights::gps_variance;
pub use super::workspace::{Stored, Workspace};
use crate::config::{ElevationModel, RobustLoss, Side, SourceHeight};

pub use super::staged_fit::fit_frequency;

/// Passes of (lag search, reweighting, n for the subarray centre); the centre moves q by
/// (M - 1) d / (2 r) ~ 1e-2 rad, so each pass shrinks the error by about that factor.
const PASSES: usize = 3;
/// Reweighting iterations per pass.
const IRLS_ITERATIONS: usize = 4;
const HUBER_K: f64 = 1.345;
/// Standardised residuals beyond this are gross outliers (Gaussian: never in a lifetime).
const HUBER_SKIP: f64 = 10.0;
const TUKEY_C: f64 = 4.685;
/// Later passes refine the lag within this fraction of the coarse step around the last.
const NARROW_FRACTION: f64 = 0.5;
/// The height model's search of h: a grid of this step over [0, MAX_SOURCE_HEIGHT_M] in
/// the first pass, then golden section within this either side of the last (metres), to
/// `HEIGHT_TOLERANCE_M`.
const HEIGHT_STEP_M: f64 = 100.0;
const HEIGHT_NARROW_M: f64 = 25.0;
const HEIGHT_TOLERANCE_M: f64 = 0.5;
/// The robust start: trims of the largest standardised residuals, keeping this fraction.
const TRIM_ITERATIONS: usize = 3;
const TRIM_KEEP: f64 = 0.8;
/// Fewest bearings for a fit (three parameters and a residual).
pub(super) const MIN_BEARINGS: usize = 4;

pub use super::staged_fit::ShiftBasis;

/// The fit's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    pub geometry: Geometry,
    pub lag_lo_s: f64,
    pub lag_hi_s: f64,
    pub lag_step_s: f64,
    pub eta_min: f64,
    pub eta_max: f64,
    pub gps_sigma_m: f64,
    pub robust: RobustLoss,
    pub update_s: f64,
    pub elevation: ElevationModel,
    pub source_height: SourceHeight,
}

/// How one fit treats the elevation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// The paper's constant eta = |m|.
    Constant,
    /// The source at a fixed height, searched.
    FitHeight,
    /// The source at this fixed height, metres.
    GivenHeight(f64),
}

/// The result of one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrequencyFit {
    pub alpha_deg: f64,
    pub m: [f64; 2],
    pub eta: f64,
    pub lag_s: f64,
    pub unc: Uncertainty,
    /// Weighted RMS of the xi residuals.
    pub rms_xi: f64,
    pub used: u64,
    /// Bearings the robust loss gave less than half their weight (glitches).
    pub downweighted: u64,
    pub side: Side,
    pub eta_in_range: bool,
    /// The elevation of the sights: the model the fit took, with its eta or height.
    pub elevation: Elevation,
    /// `orientation.elevation = "auto"`: the height model's drop of the robust chi-square
    /// from the constant model's, over its variance factor (`staged_fit`); NaN otherwise.
    pub evidence: f64,
    /// The oldest and newest bearing times, ns, when the lag was last searched over the
    /// whole window (`staged_fit`).
    pub coarse_span_ns: [i64; 2],
    /// The profile over the lag (`lag_profile`; None for a starting fit, whose interval
    /// is not used).
    pub profile: Option<LagProfile>,
}

/// The weighted least-squares solution for m over the valid sights in `ws`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wls {
    pub m: [f64; 2],
    /// sum W (xi - m . q)^2.
    pub chi2: f64,
}

pub fn wls(ws: &Workspace) -> Option<Wls> {
    let (mut axx, mut axy, mut ayy, mut bx, mut by, mut cc) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..ws.xi.len() {
        let (qx, qy) = (ws.qx[i], ws.qy[i]);
        if !qx.is_finite() {
            continue;
        }
        let w = ws.rob[i] / ws.var[i];
        let xi = ws.xi[i];
        axx += w * qx * qx;
        axy += w * qx * qy;
        ayy += w * qy * qy;
        bx += w * qx * xi;
        by += w * qy * xi;
        cc += w * xi * xi;
    }
    let det = axx * ayy - axy * axy;
    // A track seen along one line of sight only does not fix m.
    if !(det > 1e-12 * (axx * ayy).max(f64::MIN_POSITIVE)) {
        return None;
    }
    let m = [(ayy * bx - axy * by) / det, (axx * by - axy * bx) / det];
    let chi2 = (cc - (m[0] * bx + m[1] * by)).max(0.0);
    Some(Wls { m, chi2 })
}

/// Fills the sights of every bearing in `ws` at `lag` with the centre along `n`, as the
/// chain's memory averages them (`Geometry::remember`); a bearing the track does not
/// cover gets NaN.
pub fn sights(
    ws: &mut Workspace,
    track: &Track,
    g: &Geometry,
    lag: f64,
    n: [f64; 2],
    elevation: Elevation,
) {
    let mut cursor = 0;
    for i in 0..ws.t.len() {
        match g.sight(track, &mut cursor, ws.t[i], lag, n, elevation, ws.r[i]) {
            Some(s) => {
                ws.qx[i] = s.qx;
                ws.qy[i] = s.qy;
                ws.r[i] = s.r;
                ws.interp[i] = s.interp;
            }
            None => {
                ws.qx[i] = f64::NAN;
                ws.qy[i] = f64::NAN;
            }
        }
    }
    g.remember(&ws.t, &ws.power, &mut ws.qx, &mut ws.qy);
}

/// The memory's shift of every bearing's peak at the solution (lag, n, eta, m), into
/// `ws.shift`, and `ws.xi` = measured - shift: the linear part of the memory is in the
/// remembered sights, `memory::MemoryModel` gives the rest from the updates' predicted
/// directions at two points of each window, weighted by lambda^age and their powers: the
/// peak less the weighted mean of the same points (so that the GPS noise the points share
/// cancels; the mean of a window's two points and its centre differ by that noise, not by
/// the memory). A bearing whose memory the track does not cover keeps its measured xi.
/// Shifts before `from` are kept as they are in `ws.shift`.
#[allow(clippy::too_many_arguments)]
pub fn memory_shifts(
    ws: &mut Workspace,
    track: &Track,
    g: &Geometry,
    model: &mut MemoryModel,
    update_s: f64,
    lag: f64,
    n: [f64; 2],
    elevation: Elevation,
    m: [f64; 2],
    from: usize,
) {
    let offsets = memory::point_offsets(update_s);
    let l = g.remembering_factor;
    let depth = MemoryModel::depth(l);
    let (mut c1, mut c2) = (0, 0);
    let predict = |s: Option<super::lag::Sight>| s.map_or(f64::NAN, |s| m[0] * s.qx + m[1] * s.qy);
    for i in from.saturating_sub(depth)..ws.t.len() {
        let t = ws.t[i];
        ws.window_a[i] =
            predict(g.sight(track, &mut c1, t + offsets[0], lag, n, elevation, ws.r[i]));
        ws.window_b[i] =
            predict(g.sight(track, &mut c2, t + offsets[1], lag, n, elevation, ws.r[i]));
    }
    let mut x = [0.0; memory::MAX_UPDATES * memory::POINTS_PER_UPDATE];
    let mut w = [0.0; memory::MAX_UPDATES * memory::POINTS_PER_UPDATE];
    for i in from..ws.t.len() {
        let (mut points, mut linear, mut total, mut valid) = (0, 0.0, 0.0, true);
        for age in 0..depth {
            let Some(k) = i.checked_sub(age) else { break };
            let restart = k == 0 || ws.t[k] - ws.t[k - 1] > g.gap_s;
            let memory = if restart { 1.0 } else { 1.0 - l } * l.powi(age as i32);
            let wk = memory * super::lag::update_power(&ws.power, k);
            let (xa, xb) = (ws.window_a[k], ws.window_b[k]);
            valid &= xa.is_finite() && xb.is_finite();
            linear += wk * 0.5 * (xa + xb);
            total += wk;
            x[points] = xa;
            x[points + 1] = xb;
            w[points] = 0.5 * wk;
            w[points + 1] = 0.5 * wk;
            points += 2;
            if restart {
                break;
            }
        }
        let shift = if valid && total > 0.0 {
            model.peak(&x[..points], &w[..points]) - linear / total
        } else {
            0.0
        };
        ws.shift[i] = if g.terms.memory_shift && shift.is_finite() {
            shift
        } else {
            0.0
        };
    }
    for i in 0..ws.t.len() {
        ws.xi[i] = ws.raw[i] - ws.shift[i];
    }
}

/// Each bearing's variance at the current sights: its CRB plus the GPS error's share.
pub(super) fn variances(ws: &mut Workspace, g: &Geometry, gps_sigma_m: f64, eta: f64, n: [f64; 2]) {
    // The memory averages the GPS errors of successive updates, which share fixes
    // through the track's smoothing (`track::memory_noise_factor`).
    let memory = g.gps_memory_factor;
    for i in 0..ws.xi.len() {
        // The predicted xi, not the measured one: weights that depend on a bearing's own
        // error bias the fit in proportion to the noise (measured: -0.054 deg, 2 sigma).
        let xi = eta * (n[0] * ws.qx[i] + n[1] * ws.qy[i]);
        let xi = if xi.is_finite() { xi } else { 0.0 };
        ws.var[i] =
            ws.var_crb[i] + memory * gps_variance(gps_sigma_m, ws.r[i], eta, xi, ws.interp[i]);
    }
}

/// The weighted residual of the best m at `lag`. The variances are those of this lag's
/// sights: the track's noise factor varies with where the emission times fall among the
/// fixes (much less since the track is smoothed), and with each lag's own variances every
/// term has expectation 1 whatever the lag.
pub(super) fn objective(
    ws: &mut Workspace,
    track: &Track,
    g: &Geometry,
    lag: f64,
    n: [f64; 2],
    gps_sigma_m: f64,
    elevation: Elevation,
    eta: f64,
) -> f64 {
    sights(ws, track, g, lag, n, elevation);
    variances(ws, g, gps_sigma_m, eta, n);
    wls(ws).map_or(f64::INFINITY, |w| w.chi2)
}

/// Robust weight of a standardised residual.
fn robust_weight(loss: RobustLoss, z: f64) -> f64 {
    let a = z.abs();
    match loss {
        RobustLoss::None => 1.0,
        // Huber, skipped beyond HUBER_SKIP: Huber's loss grows linearly, so a few gross
        // outliers (glitches at 500 sigma) still dominate the residual the lag is chosen
        // on (measured: 5% glitches moved the lag by 0.7 s and alpha by +0.3 deg); a
        // residual no Gaussian bearing reaches takes no part at all.
        RobustLoss::Huber => {
            if a <= HUBER_K {
                1.0
            } else if a <= HUBER_SKIP {
                HUBER_K / a
            } else {
                0.0
            }
        }
        RobustLoss::Tukey => {
            if a < TUKEY_C {
                (1.0 - (z / TUKEY_C).powi(2)).powi(2)
            } else {
                0.0
            }
        }
    }
}

/// Residuals into `ws.resid`, standardised ones into `ws.tmp`.
pub(super) fn residuals(ws: &mut Workspace, m: [f64; 2]) {
    for i in 0..ws.xi.len() {
        let r = ws.xi[i] - (m[0] * ws.qx[i] + m[1] * ws.qy[i]);
        ws.resid[i] = r;
        ws.tmp[i] = r / ws.var[i].sqrt();
    }
}

/// The `q` quantile of |standardised residual| over the valid ones. Reorders `ws.tmp`.
pub(super) fn quantile_abs(ws: &mut Workspace, q: f64) -> f64 {
    let mut k = 0;
    for i in 0..ws.tmp.len() {
        let z = ws.tmp[i];
        if z.is_finite() {
            ws.tmp[k] = z.abs();
            k += 1;
        }
    }
    if k == 0 {
        return f64::INFINITY;
    }
    let at = (((k as f64) * q) as usize).min(k - 1);
    let s = &mut ws.tmp[..k];
    s.select_nth_unstable_by(at, f64::total_cmp);
    s[at]
}

/// 1.4826 x the median |standardised residual| (the sigma of Gaussian residuals), over the
/// valid ones (1 without any). Reorders `ws.tmp`.
fn robust_scale(ws: &mut Workspace) -> f64 {
    let median = quantile_abs(ws, 0.5);
    if median.is_finite() {
        crate::base::stats::MAD_TO_SIGMA * median
    } else {
        1.0
    }
}

/// m / |m| (zero for zero).
pub fn unit(m: [f64; 2]) -> [f64; 2] {
    let e = m[0].hypot(m[1]);
    if e > 0.0 {
        [m[0] / e, m[1] / e]
    } else {
        [0.0, 0.0]
    }
}

pub use super::pictures::{lag_curve, predictions};

fn rms_xi(sum_r2: f64, sum_w: f64) -> f64 {
    if sum_w > 0.0 {
        (sum_r2 / sum_w).sqrt()
    } else {
        0.0
    }
}

/// One fit of the bearings loaded in `ws` (with their current shifts), the lag searched
/// over `window` from `lag_start` (grid of the coarse step, then golden section), the
/// elevation as `model` says (a fitted height searched after the lag in each pass).
/// `prev` starts n and the elevation. `lever_arm`: the interval has the lever arm's share
/// (`arm_response`; not for a starting fit whose interval is not used).
#[allow(clippy::too_many_arguments)]
pub(super) fn fit_pass(
    ws: &mut Workspace,
    track: &Track,
    s: &Settings,
    prev: Option<&FrequencyFit>,
    lag_start: f64,
    window: [f64; 2],
    model: Model,
    lever_arm: bool,
) -> Option<FrequencyFit> {
    let g = &s.geometry;
    let mut n = prev.map_or([0.0, 0.0], |p| unit(p.m));
    let mut eta = prev.map_or(1.0, |p| p.eta);
    let mut elevation = match (model, prev.map(|p| p.elevation)) {
        (Model::Constant, _) => Elevation::Constant(eta),
        (Model::FitHeight, Some(Elevation::Height(h))) => Elevation::Height(h),
        (Model::FitHeight, _) => Elevation::Height(0.0),
        (Model::GivenHeight(h), _) => Elevation::Height(h),
    };
    let prev_height = prev.and_then(|p| p.elevation.height_m());
    let mut lag = lag_start.clamp(window[0], window[1]);
    let mut m = [0.0, 0.0];
    // A robust start before any lag search: glitched or wrong-ship bearings (residuals of
    // order 0.5) would otherwise steer the first lag search and leave the reweighting
    // starting from a polluted m with an inflated scale, from which Huber converges slowly
    // (measured: -1.3 deg with 5% glitches). Trimming the largest fifth of the
    // standardised residuals a few times at the starting lag removes them; the starting
    // lag is the coarse stage's (`staged_fit`), within a coarse step of the best.
    sights(ws, track, g, lag, n, elevation);
    variances(ws, g, s.gps_sigma_m, eta, n);
    for _ in 0..TRIM_ITERATIONS {
        m = wls(ws)?.m;
        residuals(ws, m);
        let cut = quantile_abs(ws, TRIM_KEEP);
        residuals(ws, m);
        for i in 0..ws.xi.len() {
            ws.rob[i] = if ws.tmp[i].abs() <= cut { 1.0 } else { 0.0 };
        }
    }
    // Every refit searches the refinement window's grid first: an early fit on a few
    // bearings can sit in a wrong local minimum, and a refit that only looked near it
    // stayed there (measured: -1.3 deg in the live demo).
    for pass in 0..PASSES {
        let around = (pass > 0).then_some((lag, NARROW_FRACTION * s.lag_step_s));
        lag = search(
            |l| objective(ws, track, g, l, n, s.gps_sigma_m, elevation, eta),
            window[0],
            window[1],
            s.lag_step_s,
            around,
        );
        if model == Model::FitHeight {
            let last = elevation.height_m().unwrap_or(0.0);
            // The whole range on a first fit; within a grid step of the last fit's h on
            // a refit (its first pass), then narrower.
            let around = match (pass, prev_height) {
                (0, None) => None,
                (0, Some(h)) => Some((h, HEIGHT_STEP_M)),
                _ => Some((last, HEIGHT_NARROW_M)),
            };
            let h = search_to(
                |h| {
                    let e = Elevation::Height(h);
                    objective(ws, track, g, lag, n, s.gps_sigma_m, e, eta)
                },
                0.0,
                crate::config::MAX_SOURCE_HEIGHT_M,
                HEIGHT_STEP_M,
                around,
                HEIGHT_TOLERANCE_M,
            );
            elevation = Elevation::Height(h);
        }
        sights(ws, track, g, lag, n, elevation);
        for _ in 0..IRLS_ITERATIONS {
            variances(ws, g, s.gps_sigma_m, eta, n);
            m = wls(ws)?.m;
            eta = m[0].hypot(m[1]);
            residuals(ws, m);
            // The predicted sigma may be off by a common factor (the bound is for the
            // unsmoothed array; model error): never trim more than the residuals' own
            // spread says, so good bearings are not downweighted wholesale.
            let scale = robust_scale(ws).max(1.0);
            residuals(ws, m);
            for i in 0..ws.xi.len() {
                let z = ws.tmp[i];
                ws.rob[i] = if z.is_finite() {
                    robust_weight(s.robust, z / scale)
                } else {
                    0.0
                };
            }
        }
        if model == Model::Constant {
            elevation = Elevation::Constant(eta);
        }
        n = unit(m);
    }
    // Final: the sights with the final n, m once more.
    sights(ws, track, g, lag, n, elevation);
    variances(ws, g, s.gps_sigma_m, eta, n);
    let w = wls(ws)?;
    m = w.m;
    eta = m[0].hypot(m[1]);
    residuals(ws, m);
    let fit_height = model == Model::FitHeight;
    let unc = uncertainty::covariance(ws, track, g, lag, n, m, elevation, fit_height)?;
    let (mut used, mut down, mut right, mut left) = (0u64, 0u64, 0u64, 0u64);
    let (mut sum_r2, mut sum_w) = (0.0, 0.0);
    let nn = unit(m);
    for i in 0..ws.xi.len() {
        if !ws.qx[i].is_finite() {
            continue;
        }
        used += 1;
        if ws.rob[i] < 0.5 {
            down += 1;
        }
        sum_r2 += ws.rob[i] * ws.resid[i] * ws.resid[i];
        sum_w += ws.rob[i];
        // INTERFACE.md section 1, epsilon: right of n when v x - u y > 0.
        if nn[1] * ws.qx[i] - nn[0] * ws.qy[i] > 0.0 {
            right += 1;
        } else {
            left += 1;
        }
    }
    let side = match (right, left) {
        (_, 0) => Side::Right,
        (0, _) => Side::Left,
        _ => Side::Auto,
    };
    let alpha_deg = crate::orientation::estimate::orientation_deg(m[0], m[1]);
    // Before the lever arm's refits, which change the variances the profile holds.
    let profile = if lever_arm && g.terms.lag_profile {
        super::lag_profile::lag_profile(
            ws,
            track,
            g,
            lag,
            n,
            elevation,
            // F(1, dof) in place of chi-square(1), as the covariance takes t for z.
            unc.inflation * unc.interval_factor.powi(2),
            [s.lag_lo_s, s.lag_hi_s],
            s.lag_step_s,
        )
    } else {
        None
    };
    let unc = if lever_arm {
        unc.with_lever_arm(super::arm_response::arm_response(
            ws, track, s, lag, n, elevation, eta, window, alpha_deg,
        ))
    } else {
        unc
    };
    Some(FrequencyFit {
        alpha_deg,
        m,
        eta,
        lag_s: lag,
        unc,
        rms_xi: rms_xi(sum_r2, sum_w),
        used,
        downweighted: down,
        side,
        eta_in_range: (s.eta_min..=s.eta_max).contains(&eta),
        elevation,
        evidence: f64::NAN,
        coarse_span_ns: [0, 0],
        profile,
    })
}
