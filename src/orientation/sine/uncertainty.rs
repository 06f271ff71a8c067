//! The uncertainty of one frequency's fit: the Gauss-Newton covariance of (m_x, m_y, lag)
//! from the weighted least squares, scaled by the residuals (reduced chi-square) and by the
//! serial correlation of successive bearings, then the delta method to alpha and eta.

use super::lag::Geometry;
use super::smoothed_track::Track;
use super::workspace::Workspace;

/// Step of the numerical derivative of the prediction in the lag, seconds.
const LAG_STEP_S: f64 = 0.05;
/// Largest lag-1 correlation of the residuals used (the inflation is then 39).
const MAX_RHO: f64 = 0.95;
/// Residual autocorrelations summed for the long-run variance (20 s of 2 s updates).
const CORRELATION_LAGS: usize = 10;
/// The long-run factor's ceiling (that of rho = 0.95).
const MAX_LONG_RUN: f64 = 39.0;
/// z of a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertainty {
    /// 1 sigma of alpha, degrees.
    pub sigma_alpha_deg: f64,
    pub sigma_eta: f64,
    pub sigma_lag_s: f64,
    /// sum W r^2 / (sum of robust weights - 3).
    pub reduced_chi2: f64,
    /// Lag-1 correlation of successive standardised residuals (clamped to [0, 0.95]).
    pub rho: f64,
    /// The variance factor applied: reduced_chi2 times the residuals' long-run variance
    /// factor (at least the AR(1) one, (1 + rho) / (1 - rho)).
    pub inflation: f64,
    /// The share of alpha's variance due to the GPS error, which every frequency's fit
    /// shares (the same fixes): the combination treats it as common to all.
    pub gps_share: f64,
}

/// The covariance at the solution (`ws` holds the sights and residuals of `lag`, `n`,
/// `m`). The lag is a parameter beside m (its derivative by central differences; one side
/// at the ends of the range), so the interval of alpha includes what the lag's
/// uncertainty does to it. Why the inflations: the CRB fixes the weights only up to a
/// common factor (the bound is for independent snapshots of an ideal array, and the GPS
/// error is a guess), which the reduced chi-square measures; successive bearings share
/// the remembered covariance (weights (1 - lambda) lambda^k, correlation lambda between
/// neighbours), so n bearings carry the information of about n (1 - rho) / (1 + rho)
/// independent ones: an AR(1) variance factor, with rho measured from the residuals
/// (which also picks up slowly varying model error).
#[allow(clippy::too_many_arguments)]
pub fn covariance(
    ws: &mut Workspace,
    track: &Track,
    g: &Geometry,
    lag: f64,
    n: [f64; 2],
    m: [f64; 2],
    lag_lo: f64,
    lag_hi: f64,
) -> Option<Uncertainty> {
    let (a, b) = (
        (lag - LAG_STEP_S).max(lag_lo),
        (lag + LAG_STEP_S).min(lag_hi),
    );
    // The derivative of m . q in the lag, into ws.tmp (ws.r keeps the solution's ranges:
    // the derivative's sights start from them and do not overwrite the solution's q).
    let mut cursor_a = 0;
    let mut cursor_b = 0;
    for i in 0..ws.t.len() {
        ws.tmp[i] = f64::NAN;
        if b <= a {
            continue;
        }
        let eta = m[0].hypot(m[1]);
        let sa = g.sight(track, &mut cursor_a, ws.t[i], a, n, eta, ws.r[i]);
        let sb = g.sight(track, &mut cursor_b, ws.t[i], b, n, eta, ws.r[i]);
        if let (Some(sa), Some(sb)) = (sa, sb) {
            ws.tmp[i] = (m[0] * (sb.qx - sa.qx) + m[1] * (sb.qy - sa.qy)) / (b - a);
        }
    }
    // The derivative of the remembered prediction is the remembered derivative (linear).
    remember_one(g, &ws.t, &ws.power, &mut ws.tmp, &mut ws.interp);
    let mut f = [[0.0f64; 3]; 3];
    // sum W^2 var_gps J J^T: the GPS part of the sandwich F^-1 G F^-1.
    let mut gg = [[0.0f64; 3]; 3];
    let (mut chi2, mut sum_rob) = (0.0, 0.0);
    let (mut num, mut den, mut prev): (f64, f64, Option<f64>) = (0.0, 0.0, None);
    for i in 0..ws.t.len() {
        if !ws.qx[i].is_finite() {
            prev = None;
            continue;
        }
        let w = ws.rob[i] / ws.var[i];
        let d = if ws.tmp[i].is_finite() {
            ws.tmp[i]
        } else {
            0.0
        };
        let j = [ws.qx[i], ws.qy[i], d];
        let w_gps = w * w * (ws.var[i] - ws.var_crb[i]).max(0.0);
        for r in 0..3 {
            for c in 0..3 {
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
    let dof = sum_rob - 3.0;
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
    let inflation = reduced_chi2 * long_run.max(ar1).min(MAX_LONG_RUN);
    // Without lag information (derivative zero, or the range is one point) the lag row is
    // singular: fall back to m alone.
    let cov = invert3(&f).or_else(|| {
        let det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
        (det > 0.0).then(|| {
            [
                [f[1][1] / det, -f[0][1] / det, 0.0],
                [-f[1][0] / det, f[0][0] / det, 0.0],
                [0.0, 0.0, 0.0],
            ]
        })
    })?;
    let e2 = m[0] * m[0] + m[1] * m[1];
    // alpha = atan2(m_x, m_y): d alpha / d m = (m_y, -m_x) / |m|^2.
    let ga = [m[1] / e2, -m[0] / e2];
    let var_alpha = inflation * quad(&cov, ga);
    let cov_gps = sandwich(&cov, &gg);
    let total = quad(&cov, ga);
    let gps_share = if total > 0.0 {
        (quad(&cov_gps, ga) / total).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let e = e2.sqrt();
    let var_eta = inflation * quad(&cov, [m[0] / e, m[1] / e]);
    let var_lag = inflation * cov[2][2];
    if !(var_alpha.is_finite() && var_alpha >= 0.0) {
        return None;
    }
    Some(Uncertainty {
        sigma_alpha_deg: var_alpha.sqrt().to_degrees(),
        sigma_eta: var_eta.max(0.0).sqrt(),
        sigma_lag_s: var_lag.max(0.0).sqrt(),
        reduced_chi2,
        rho,
        inflation,
        gps_share,
    })
}

/// A G A for symmetric 3 x 3 matrices.
fn sandwich(a: &[[f64; 3]; 3], g: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut ag = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            ag[r][c] = (0..3).map(|k| a[r][k] * g[k][c]).sum();
        }
    }
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = (0..3).map(|k| ag[r][k] * a[k][c]).sum();
        }
    }
    out
}

/// `Geometry::remember` of one series (the second is scratch: the derivative's series is
/// filtered like the sights, warm-up included).
fn remember_one(g: &Geometry, t: &[f64], power: &[f64], x: &mut [f64], scratch: &mut [f64]) {
    for (s, v) in scratch.iter_mut().zip(x.iter()) {
        *s = if v.is_finite() { 0.0 } else { f64::NAN };
    }
    g.remember(t, power, x, scratch);
}

fn quad(c: &[[f64; 3]; 3], g: [f64; 2]) -> f64 {
    g[0] * g[0] * c[0][0] + 2.0 * g[0] * g[1] * c[0][1] + g[1] * g[1] * c[1][1]
}

/// The inverse of a symmetric positive definite 3 x 3 matrix (cofactors), None when it is
/// (numerically) singular.
pub fn invert3(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    let c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    let c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    let det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;
    let scale = a[0][0] * a[1][1] * a[2][2];
    if !(det > 1e-12 * scale && det.is_finite()) {
        return None;
    }
    let inv = [
        [
            c00 / det,
            (a[0][2] * a[2][1] - a[0][1] * a[2][2]) / det,
            (a[0][1] * a[1][2] - a[0][2] * a[1][1]) / det,
        ],
        [
            c01 / det,
            (a[0][0] * a[2][2] - a[0][2] * a[2][0]) / det,
            (a[0][2] * a[1][0] - a[0][0] * a[1][2]) / det,
        ],
        [
            c02 / det,
            (a[0][1] * a[2][0] - a[0][0] * a[2][1]) / det,
            (a[0][0] * a[1][1] - a[0][1] * a[1][0]) / det,
        ],
    ];
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invert3_inverts() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let inv = invert3(&a).unwrap();
        for r in 0..3 {
            for c in 0..3 {
                let p: f64 = (0..3).map(|k| a[r][k] * inv[k][c]).sum();
                assert!((p - if r == c { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(invert3(&[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_none());
    }
}
