//! The uncertainty of one frequency's fit: the Gauss-Newton covariance of (m_x, m_y, lag,
//! and the source's height when the height model fits it) from the weighted least squares, scaled by the residuals (reduced chi-square) and by the
//! serial correlation of successive bearings, then the delta method to alpha and eta.

use super::lag::{Elevation, Geometry};
use super::smoothed_track::Track;
use super::workspace::Workspace;
use crate::base::stats::student_t_975;
pub use crate::base::stats::Z95;

/// Half-step of the numerical derivative of the prediction in the lag, seconds: the
/// central difference over 10 s, the time scale of the ship's own motion. The smoothed
/// track also wiggles with the GPS noise on the scale of its `SMOOTH_S`; a short step
/// reads those wiggles as the motion, and on a straight pass, where the lag and alpha
/// nearly trade (their derivatives nearly parallel), the wiggles were almost all of the
/// lag's information, which the bearings (following the ship, not the noise) do not
/// have. Measured on 24 straight time-domain passes with 0.5 to 5 m of GPS noise:
/// per-frequency coverage 78% with a 0.05 s step (after the course's smoothing,
/// `smoothed_track::COURSE_S`), 86% with this one (90% with no GPS noise).
const LAG_STEP_S: f64 = 5.0;
/// Step of the numerical derivative of the prediction in the source's height, metres.
const HEIGHT_STEP_M: f64 = 1.0;
/// Parameters: m_x, m_y, lag, height.
const P: usize = 4;
/// Largest lag-1 correlation of the residuals used (the inflation is then 39).
const MAX_RHO: f64 = 0.95;
/// Residual autocorrelations summed for the long-run variance (20 s of 2 s updates).
const CORRELATION_LAGS: usize = 10;
/// The long-run factor's ceiling (that of rho = 0.95).
const MAX_LONG_RUN: f64 = 39.0;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// 1 sigma of alpha, degrees.
    pub sigma_alpha_deg: f64,
    pub sigma_eta: f64,
    pub sigma_lag_s: f64,
    /// 1 sigma of the source's height, metres (0 unless the height model fits it).
    pub sigma_height_m: f64,
    /// sum W r^2 / (sum of robust weights - 3).
    pub reduced_chi2: f64,
    /// Lag-1 correlation of successive standardised residuals (clamped to [0, 0.95]).
    pub rho: f64,
    /// The variance factor measured: reduced_chi2 times the residuals' long-run variance
    /// factor (at least the AR(1) one, (1 + rho) / (1 - rho)).
    pub inflation: f64,
    /// The degrees of freedom that factor was measured with: the bearings' robust weight
    /// over the long-run factor (the independent bearings they are worth), less the
    /// parameters fitted.
    pub effective_dof: f64,
    /// t_dof / z at 95% (1 with `ModelTerms::small_sample` off): the factor on the 95%
    /// half-widths of all but the lever arm's share (`estimate_out::widened`; the GPS
    /// correlation's sandwich term, not scaled by `inflation`, is widened with the rest,
    /// on the safe side). A variance factor measured on few independent residuals is
    /// itself uncertain, so the interval takes Student's t for it (the lag's profile
    /// F(1, dof) for chi-square(1)). The sigmas here, and so the weights of the
    /// combination and the sine point estimate, are not changed by it; the traffic
    /// estimator weighs ships by their published intervals, so there it does weigh.
    /// Near 1 once the run has many bearings; 2.18 at the floor of 2.
    pub interval_factor: f64,
    /// The share of alpha's variance that every frequency's fit shares: the GPS error
    /// (correlated along the track; the same fixes) and the lever arm's (the same ship,
    /// `with_lever_arm`). The combination treats it as common to all.
    pub common_share: f64,
    /// 1 sigma of alpha from the lever arm's uncertainty alone, degrees (included in
    /// `sigma_alpha_deg`; 0 until `with_lever_arm`).
    pub sigma_arm_deg: f64,
    /// 1 sigma of alpha with the lag held (conditional on it), degrees, the lever arm's
    /// share included: the interval about alpha at each lag of the lag's profile
    /// (`lag_profile`).
    pub sigma_alpha_given_lag_deg: f64,
}

impl Uncertainty {
    /// With `sigma_arm_deg` of alpha from the lever arm's uncertainty added, common to
    /// every frequency.
    pub fn with_lever_arm(mut self, sigma_arm_deg: f64) -> Uncertainty {
        if !(sigma_arm_deg.is_finite() && sigma_arm_deg > 0.0) {
            return self;
        }
        let own = self.sigma_alpha_deg.powi(2);
        let arm = sigma_arm_deg.powi(2);
        let total = own + arm;
        self.common_share = (self.common_share * own + arm) / total;
        self.sigma_alpha_deg = total.sqrt();
        self.sigma_alpha_given_lag_deg = (self.sigma_alpha_given_lag_deg.powi(2) + arm).sqrt();
        self.sigma_arm_deg = sigma_arm_deg;
        self
    }
}

/// The covariance at the solution (`ws` holds the sights and residuals of `lag`, `n`,
/// `m`). The lag is a parameter beside m (its derivative by central differences over
/// `LAG_STEP_S` either side; one side near the track's ends), so the interval of alpha
/// includes what the lag's uncertainty does to it. Why the inflations: the CRB fixes the weights only up to a
/// common factor (the bound is for independent snapshots of an ideal array, and the GPS
/// error is a guess), which the reduced chi-square measures; successive bearings share
/// the remembered covariance (weights (1 - lambda) lambda^k, correlation lambda between
/// neighbours), so n bearings carry the information of about n (1 - rho) / (1 + rho)
/// independent ones: an AR(1) variance factor, with rho measured from the residuals
/// (which also picks up slowly varying model error). None, and so no fit at this
/// frequency, when the residuals leave no degrees of freedom, the information is
/// singular, or alpha's variance or the t factor is not finite.
#[allow(clippy::too_many_arguments)]
pub fn covariance(
    ws: &mut Workspace,
    track: &Track,
    g: &Geometry,
    lag: f64,
    n: [f64; 2],
    m: [f64; 2],
    elevation: Elevation,
    fit_height: bool,
) -> Option<Uncertainty> {
    let (a, b) = (lag - LAG_STEP_S, lag + LAG_STEP_S);
    // The derivative of m . q in the lag, into ws.tmp (ws.r keeps the solution's ranges:
    // the derivative's sights start from them and do not overwrite the solution's q); in
    // the height (one side at h = 0), into ws.window_a (free after the memory's shifts).
    let height = elevation.height_m().filter(|_| fit_height);
    let (ha, hb) = height.map_or((0.0, 0.0), |h| {
        ((h - HEIGHT_STEP_M).max(0.0), h + HEIGHT_STEP_M)
    });
    let (mut cursor_a, mut cursor_b, mut cursor_c, mut cursor_d) = (0, 0, 0, 0);
    let mut cursor_0 = 0;
    for i in 0..ws.t.len() {
        ws.tmp[i] = f64::NAN;
        ws.window_a[i] = f64::NAN;
        let sa = g.sight(track, &mut cursor_a, ws.t[i], a, n, elevation, ws.r[i]);
        let sb = g.sight(track, &mut cursor_b, ws.t[i], b, n, elevation, ws.r[i]);
        // Within a step of the track's ends: one side, from the solution's own lag.
        let (sa, a_i, sb, b_i) = match (sa, sb) {
            (Some(sa), Some(sb)) => (Some(sa), a, Some(sb), b),
            (Some(sa), None) => {
                let s0 = g.sight(track, &mut cursor_0, ws.t[i], lag, n, elevation, ws.r[i]);
                (Some(sa), a, s0, lag)
            }
            (None, Some(sb)) => {
                let s0 = g.sight(track, &mut cursor_0, ws.t[i], lag, n, elevation, ws.r[i]);
                (s0, lag, Some(sb), b)
            }
            (None, None) => (None, a, None, b),
        };
        if let (Some(sa), Some(sb)) = (sa, sb) {
            ws.tmp[i] = (m[0] * (sb.qx - sa.qx) + m[1] * (sb.qy - sa.qy)) / (b_i - a_i);
        }
        if height.is_some() {
            let ea = Elevation::Height(ha);
            let eb = Elevation::Height(hb);
            let sa = g.sight(track, &mut cursor_c, ws.t[i], lag, n, ea, ws.r[i]);
            let sb = g.sight(track, &mut cursor_d, ws.t[i], lag, n, eb, ws.r[i]);
            if let (Some(sa), Some(sb)) = (sa, sb) {
                ws.window_a[i] = (m[0] * (sb.qx - sa.qx) + m[1] * (sb.qy - sa.qy)) / (hb - ha);
            }
        }
    }
    // The derivative of the remembered prediction is the remembered derivative (linear).
    remember_one(g, &ws.t, &ws.power, &mut ws.tmp, &mut ws.interp);
    if height.is_some() {
        remember_one(g, &ws.t, &ws.power, &mut ws.window_a, &mut ws.window_b);
    }
    let mut f = [[0.0f64; P]; P];
    // sum W^2 var_gps J J^T: the GPS part of the sandwich F^-1 G F^-1, as if each
    // bearing's GPS error were its own.
    let mut gg = [[0.0f64; P]; P];
    let (mut chi2, mut sum_rob) = (0.0, 0.0);
    let (mut num, mut den, mut prev): (f64, f64, Option<f64>) = (0.0, 0.0, None);
    let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
    for i in 0..ws.t.len() {
        if !ws.qx[i].is_finite() {
            prev = None;
            continue;
        }
        let w = ws.rob[i] / ws.var[i];
        let dh = if height.is_some() {
            finite_or_zero(ws.window_a[i])
        } else {
            0.0
        };
        let j = [ws.qx[i], ws.qy[i], finite_or_zero(ws.tmp[i]), dh];
        let w_gps = w * w * (ws.var[i] - ws.var_crb[i]).max(0.0);
        for r in 0..P {
            for c in 0..P {
                f[r][c] += w * j[r] * j[c];
                gg[r][c] += w_gps * j[r] * j[c];
            }
        }
        let u = w.sqrt() * ws.resid[i];
        chi2 += u * u;
        sum_rob += ws.rob[i];
        if let Some(p) = prev {
            num += p * u;
        }
        den += u * u;
        prev = Some(u);
    }
    let parameters = if height.is_some() { 4.0 } else { 3.0 };
    let dof = sum_rob - parameters;
    if dof <= 0.0 {
        return None;
    }
    let reduced_chi2 = chi2 / dof;
    let rho = if den > 0.0 {
        (num / den).clamp(0.0, MAX_RHO)
    } else {
        0.0
    };
    // The long-run variance factor of the residual series (Bartlett weights over
    // `CORRELATION_LAGS` bearings, Newey-West): (1 + rho) / (1 - rho) when the residuals
    // are AR(1) like the chain's memory alone, more when slower errors (the GPS track
    // seen through the memory and the lag) add to it; measured on the bearing-level
    // simulator, the AR(1) factor alone left the interval 1.5 times too short with 1 m
    // of GPS noise.
    let mut long_run = 1.0;
    if den > 0.0 {
        for k in 1..=CORRELATION_LAGS {
            let mut c = 0.0;
            for i in k..ws.t.len() {
                let (a, b) = (i - k, i);
                if ws.qx[a].is_finite() && ws.qx[b].is_finite() {
                    let ua = (ws.rob[a] / ws.var[a]).sqrt() * ws.resid[a];
                    let ub = (ws.rob[b] / ws.var[b]).sqrt() * ws.resid[b];
                    c += ua * ub;
                }
            }
            let weight = 1.0 - k as f64 / (CORRELATION_LAGS + 1) as f64;
            long_run += 2.0 * weight * c / den;
        }
    }
    let ar1 = (1.0 + rho) / (1.0 - rho);
    let long_run = long_run.max(ar1).min(MAX_LONG_RUN);
    let inflation = reduced_chi2 * long_run;
    // Early in a run the factor rests on a handful of independent bearings (30 s of
    // 2 s updates with a remembering factor of 0.4 are worth about 6): with z the
    // interval held the truth in 88.8% of the 10% checkpoints of seed 2's time-domain
    // runs (issue 17), as a variance measured on so few does. Student's t with the
    // bearings' effective count (`interval_factor`), applied to the intervals only. A
    // count below `MIN_T_DOF` takes its quantile (t / z 2.18): a fit on fewer
    // independent bearings than parameters plus two is not refined further.
    let effective_dof = sum_rob / long_run - parameters;
    let interval_factor = if g.terms.small_sample {
        student_t_975(effective_dof) / Z95
    } else {
        1.0
    };
    if !interval_factor.is_finite() {
        return None;
    }
    // Without height or lag information (a derivative zero) their rows are singular:
    // fall back to fewer parameters (a unit diagonal in their place leaves m's block as
    // it is).
    let reduced = |f: &[[f64; P]; P], keep: usize| {
        let mut r = *f;
        for k in keep..P {
            for c in 0..P {
                r[k][c] = 0.0;
                r[c][k] = 0.0;
            }
            r[k][k] = 1.0;
        }
        r
    };
    let full = if height.is_some() { P } else { 3 };
    let (cov, kept) = invert(&reduced(&f, full))
        .map(|c| (c, full))
        .or_else(|| invert(&reduced(&f, 3)).map(|c| (c, 3)))
        .or_else(|| invert(&reduced(&f, 2)).map(|c| (c, 2)))?;
    let e2 = m[0] * m[0] + m[1] * m[1];
    // alpha = atan2(m_x, m_y): d alpha / d m = (m_y, -m_x) / |m|^2.
    let ga = [m[1] / e2, -m[0] / e2];
    // The GPS errors of neighbouring bearings are one error: they read the same fixes
    // through the smoothed track and the chain's memory. The weights treat them as
    // independent; the sandwich with their correlation adds what that leaves out.
    let correlated = correlated_gps(ws, &gg, height.is_some(), g.gps_correlation_s);
    let extra = sandwich(&cov, &correlated);
    let independent = sandwich(&cov, &gg);
    let added = |r: usize, c: usize| (extra[r][c] - independent[r][c]).max(0.0);
    let var_alpha =
        inflation * quad(&cov, ga) + (quad(&extra, ga) - quad(&independent, ga)).max(0.0);
    // The share the combination over frequencies treats as common: the GPS error of the
    // one track, as var_alpha counts it (its independent part scaled like the rest, its
    // correlation along the track from the sandwich), of alpha's whole variance. Below 1
    // while anything else is in it (a share of 1 would leave the frequencies no own
    // variance to compare). The combination's mean does not extrapolate on it (`combine`).
    let gps_var =
        inflation * quad(&independent, ga) + (quad(&extra, ga) - quad(&independent, ga)).max(0.0);
    let common_share = if var_alpha > 0.0 {
        (gps_var / var_alpha).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let e = e2.sqrt();
    let ge = [m[0] / e, m[1] / e];
    let var_eta = inflation * quad(&cov, ge) + (quad(&extra, ge) - quad(&independent, ge)).max(0.0);
    let var_lag = if kept > 2 {
        inflation * cov[2][2] + added(2, 2)
    } else {
        0.0
    };
    let var_height = if kept > 3 {
        inflation * cov[3][3] + added(3, 3)
    } else {
        0.0
    };
    if !(var_alpha.is_finite() && var_alpha >= 0.0) {
        return None;
    }
    // alpha with the lag held: var_alpha less what the lag's covariance with it explains.
    let var_alpha_given_lag = if kept > 2 && var_lag > 0.0 {
        let cross = |c: &[[f64; P]; P]| ga[0] * c[0][2] + ga[1] * c[1][2];
        let cov_alpha_lag = inflation * cross(&cov) + cross(&extra) - cross(&independent);
        (var_alpha - cov_alpha_lag * cov_alpha_lag / var_lag).clamp(0.0, var_alpha)
    } else {
        var_alpha
    };
    Some(Uncertainty {
        sigma_alpha_deg: var_alpha.sqrt().to_degrees(),
        sigma_eta: var_eta.max(0.0).sqrt(),
        sigma_lag_s: var_lag.max(0.0).sqrt(),
        sigma_height_m: var_height.max(0.0).sqrt(),
        reduced_chi2,
        rho,
        inflation,
        effective_dof,
        interval_factor,
        common_share,
        sigma_arm_deg: 0.0,
        sigma_alpha_given_lag_deg: var_alpha_given_lag.sqrt().to_degrees(),
    })
}

/// sum_i sum_j W_i W_j rho_ij sqrt(v_i v_j) J_i J_j^T over bearings within `reach_s` of
/// each other, v the GPS share of each bearing's variance and rho_ij = 1 - |t_i - t_j| /
/// reach_s (the overlap of their windows on the track); the diagonal is `gg`. The
/// Jacobian rows are rebuilt from `ws` as `covariance` built them.
fn correlated_gps(
    ws: &Workspace,
    gg: &[[f64; P]; P],
    has_height: bool,
    reach_s: f64,
) -> [[f64; P]; P] {
    let mut out = *gg;
    let n = ws.t.len();
    let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
    let row = |i: usize| -> Option<([f64; P], f64)> {
        if !ws.qx[i].is_finite() {
            return None;
        }
        let w = ws.rob[i] / ws.var[i];
        let v = (ws.var[i] - ws.var_crb[i]).max(0.0);
        let dh = if has_height {
            finite_or_zero(ws.window_a[i])
        } else {
            0.0
        };
        let j = [ws.qx[i], ws.qy[i], finite_or_zero(ws.tmp[i]), dh];
        Some((j, w * v.sqrt()))
    };
    for i in 0..n {
        let Some((ji, si)) = row(i) else { continue };
        if si == 0.0 {
            continue;
        }
        for k in i + 1..n {
            let dt = ws.t[k] - ws.t[i];
            if !(dt < reach_s) {
                break;
            }
            let Some((jk, sk)) = row(k) else { continue };
            let c = (1.0 - dt / reach_s) * si * sk;
            for r in 0..P {
                for q in 0..P {
                    out[r][q] += c * (ji[r] * jk[q] + jk[r] * ji[q]);
                }
            }
        }
    }
    out
}

/// A G A for symmetric P x P matrices.
fn sandwich(a: &[[f64; P]; P], g: &[[f64; P]; P]) -> [[f64; P]; P] {
    let mut ag = [[0.0; P]; P];
    for r in 0..P {
        for c in 0..P {
            ag[r][c] = (0..P).map(|k| a[r][k] * g[k][c]).sum();
        }
    }
    let mut out = [[0.0; P]; P];
    for r in 0..P {
        for c in 0..P {
            out[r][c] = (0..P).map(|k| ag[r][k] * a[k][c]).sum();
        }
    }
    out
}

/// The inverse of a symmetric positive definite P x P matrix (Gauss-Jordan on its
/// diagonally scaled form, so parameters of different units compare), None when it is
/// (numerically) singular.
pub fn invert(a: &[[f64; P]; P]) -> Option<[[f64; P]; P]> {
    let mut d = [0.0; P];
    for k in 0..P {
        if !(a[k][k] > 0.0 && a[k][k].is_finite()) {
            return None;
        }
        d[k] = 1.0 / a[k][k].sqrt();
    }
    // The scaled matrix has a unit diagonal; its inverse, rescaled, is a's.
    let mut m = [[0.0; P]; P];
    let mut inv = [[0.0; P]; P];
    for r in 0..P {
        for c in 0..P {
            m[r][c] = a[r][c] * d[r] * d[c];
        }
        inv[r][r] = 1.0;
    }
    for k in 0..P {
        let pivot = (k..P).max_by(|&x, &y| m[x][k].abs().total_cmp(&m[y][k].abs()))?;
        if !(m[pivot][k].abs() > 1e-10) {
            return None;
        }
        m.swap(k, pivot);
        inv.swap(k, pivot);
        let p = m[k][k];
        for c in 0..P {
            m[k][c] /= p;
            inv[k][c] /= p;
        }
        for r in 0..P {
            if r != k {
                let factor = m[r][k];
                for c in 0..P {
                    m[r][c] -= factor * m[k][c];
                    inv[r][c] -= factor * inv[k][c];
                }
            }
        }
    }
    for r in 0..P {
        for c in 0..P {
            inv[r][c] *= d[r] * d[c];
        }
    }
    Some(inv)
}

/// `Geometry::remember` of one series (the second is scratch: the derivative's series is
/// filtered like the sights, warm-up included).
fn remember_one(g: &Geometry, t: &[f64], power: &[f64], x: &mut [f64], scratch: &mut [f64]) {
    for (s, v) in scratch.iter_mut().zip(x.iter()) {
        *s = if v.is_finite() { 0.0 } else { f64::NAN };
    }
    g.remember(t, power, x, scratch);
}

fn quad(c: &[[f64; P]; P], g: [f64; 2]) -> f64 {
    g[0] * g[0] * c[0][0] + 2.0 * g[0] * g[1] * c[0][1] + g[1] * g[1] * c[1][1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invert_inverts() {
        let a = [
            [4.0, 1.0, 0.5, 0.1],
            [1.0, 3.0, 0.2, 0.0],
            [0.5, 0.2, 2.0, 0.3],
            [0.1, 0.0, 0.3, 1e-4],
        ];
        let inv = invert(&a).unwrap();
        for r in 0..P {
            for c in 0..P {
                let p: f64 = (0..P).map(|k| a[r][k] * inv[k][c]).sum();
                assert!(
                    (p - if r == c { 1.0 } else { 0.0 }).abs() < 1e-9,
                    "{r} {c} {p}"
                );
            }
        }
        let singular = [
            [1.0, 1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        assert!(invert(&singular).is_none());
    }
}
