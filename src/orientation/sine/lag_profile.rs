//! The profile of one frequency's fit over the lag (issue 17 item 2). The covariance
//! (`uncertainty`) takes the chi-square as a quadratic in the lag; on one straight leg it
//! is not (the lag and alpha trade at about 0.44 deg per second, and the chi-square is flat
//! and lopsided over many seconds), and the interval came out too tight early in a run
//! (coverage 64-94% at 10-50% of it). The profile evaluates the chi-square at each lag of
//! the coarse stage's grid over the lag window (`lag::grid`), m (alpha and eta) refitted at
//! each, the weights (robust and variances) held at the fit's; the lags within
//! chi-square(1) 95% of its minimum, scaled by the fit's variance factor as the covariance
//! is (and by (t / z)^2, F(1, dof) for chi-square(1), where that factor was measured on
//! few bearings), are the lag's likelihood interval, and alpha over them widens alpha's
//! interval (`estimate_out`): an undetermined lag makes a wide interval, never a tight
//! wrong one.
//! Computed once per fit (the estimate's), on the grid only; nothing allocated.

use super::frequency_fit::{sights, MIN_BEARINGS};
use super::lag::{grid, Elevation};
use super::smoothed_track::Track;
use super::staged_fit::{COARSE_MIN_SHARE, MAX_COARSE_LAGS};
use super::workspace::Workspace;
use crate::base::angle::diff_deg;
use crate::orientation::estimate::orientation_deg;

/// chi-square with one degree of freedom at 95%.
pub const CHI2_1_95: f64 = 3.841;

/// What the profile says of one fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LagProfile {
    /// The lag's likelihood interval, seconds [lo, hi] (the fit's lag within it).
    pub lag_ci95_s: [f64; 2],
    /// alpha's point estimate over the lags of that interval less the fit's alpha at
    /// the fit's lag (on the same bearings), degrees [least, greatest]: <= 0 <= .
    pub alpha_shift_deg: [f64; 2],
    /// Lags of the profile inside the interval (the fit's own included).
    pub lags_inside: u32,
}

impl LagProfile {
    /// The larger distance of the lag interval's ends from `lag_s`, seconds.
    pub fn lag_half_width_s(&self, lag_s: f64) -> f64 {
        (lag_s - self.lag_ci95_s[0]).max(self.lag_ci95_s[1] - lag_s)
    }
}

/// The 2 x 2 weighted least squares, accumulated.
#[derive(Default, Clone, Copy)]
struct Sums {
    axx: f64,
    axy: f64,
    ayy: f64,
    bx: f64,
    by: f64,
    cc: f64,
}

impl Sums {
    fn add(&mut self, w: f64, qx: f64, qy: f64, xi: f64) {
        self.axx += w * qx * qx;
        self.axy += w * qx * qy;
        self.ayy += w * qy * qy;
        self.bx += w * qx * xi;
        self.by += w * qy * xi;
        self.cc += w * xi * xi;
    }

    /// (m, chi-square), None when m is not determined.
    fn solve(&self) -> Option<([f64; 2], f64)> {
        let det = self.axx * self.ayy - self.axy * self.axy;
        if !(det > 1e-12 * (self.axx * self.ayy).max(f64::MIN_POSITIVE)) {
            return None;
        }
        let m = [
            (self.ayy * self.bx - self.axy * self.by) / det,
            (self.axx * self.by - self.axy * self.bx) / det,
        ];
        Some((m, (self.cc - (m[0] * self.bx + m[1] * self.by)).max(0.0)))
    }
}

/// The profile of the fit at (`lag`, `n`, `elevation`) over the grid of `window` with
/// `step` (the coarse stage's). `ws` holds the fit's bearings, its weights (`rob`, `var`)
/// and memory-corrected xi; its sights are overwritten (`window_a`, `window_b` take the
/// fit's). `scale`: the fit's variance factor (`Uncertainty::inflation`) times
/// `Uncertainty::interval_factor` squared. At each grid lag
/// the chi-square and alpha are compared with those at the fit's lag on the same
/// bearings (those the track covers at both); a lag whose bearings are fewer than
/// `COARSE_MIN_SHARE` of the fit's is not scored, as in the coarse stage. None when the
/// fit's own sights do not determine m.
#[allow(clippy::too_many_arguments)]
pub(super) fn lag_profile(
    ws: &mut Workspace,
    track: &Track,
    g: &super::lag::Geometry,
    lag: f64,
    n: [f64; 2],
    elevation: Elevation,
    scale: f64,
    window: [f64; 2],
    step: f64,
) -> Option<LagProfile> {
    sights(ws, track, g, lag, n, elevation);
    let mut used = 0usize;
    for i in 0..ws.t.len() {
        ws.window_a[i] = ws.qx[i];
        ws.window_b[i] = ws.qy[i];
        used += usize::from(ws.qx[i].is_finite());
    }
    let need = ((COARSE_MIN_SHARE * used as f64).ceil() as usize).max(MIN_BEARINGS);
    let scale = if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        1.0
    };
    // (lag, chi-square increase over the fit's / scale, alpha shift), in lag order, the
    // fit's own point among them; NaN where not scored.
    let mut points = [(f64::NAN, f64::NAN, f64::NAN); MAX_COARSE_LAGS + 1];
    let mut k = 0;
    let mut fit_placed = false;
    for x in grid(window[0], window[1], step) {
        if k + 1 >= points.len() {
            break;
        }
        if !fit_placed && x >= lag {
            points[k] = (lag, 0.0, 0.0);
            k += 1;
            fit_placed = true;
        }
        points[k] = score(ws, track, g, x, n, elevation, need, scale);
        k += 1;
    }
    if !fit_placed {
        points[k] = (lag, 0.0, 0.0);
        k += 1;
    }
    Some(interval(&points[..k]))
}

/// (x, chi-square increase / scale, alpha shift) at grid lag `x`.
#[allow(clippy::too_many_arguments)]
fn score(
    ws: &mut Workspace,
    track: &Track,
    g: &super::lag::Geometry,
    x: f64,
    n: [f64; 2],
    elevation: Elevation,
    need: usize,
    scale: f64,
) -> (f64, f64, f64) {
    sights(ws, track, g, x, n, elevation);
    let (mut at_x, mut at_fit, mut count) = (Sums::default(), Sums::default(), 0usize);
    for i in 0..ws.t.len() {
        let (qx, qy) = (ws.qx[i], ws.qy[i]);
        let (fx, fy) = (ws.window_a[i], ws.window_b[i]);
        if !(qx.is_finite() && fx.is_finite()) {
            continue;
        }
        let w = ws.rob[i] / ws.var[i];
        if !(w.is_finite() && w > 0.0) {
            continue;
        }
        at_x.add(w, qx, qy, ws.xi[i]);
        at_fit.add(w, fx, fy, ws.xi[i]);
        count += 1;
    }
    if count < need {
        return (x, f64::NAN, f64::NAN);
    }
    match (at_x.solve(), at_fit.solve()) {
        (Some((mx, cx)), Some((mf, cf))) => (
            x,
            (cx - cf) / scale,
            diff_deg(orientation_deg(mx[0], mx[1]), orientation_deg(mf[0], mf[1])),
        ),
        _ => (x, f64::NAN, f64::NAN),
    }
}

/// The lags within `CHI2_1_95` of the profile's least value (the ends interpolated
/// linearly between a grid lag inside and its neighbour outside, alpha's shift with
/// them), from `points` in lag order (the fit's at 0 among them; NaN: not scored).
fn interval(points: &[(f64, f64, f64)]) -> LagProfile {
    let least = points
        .iter()
        .map(|p| p.1)
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::min);
    let value = |p: &(f64, f64, f64)| p.1 - least;
    let inside = |p: &(f64, f64, f64)| p.1.is_finite() && value(p) <= CHI2_1_95;
    let mut out = LagProfile {
        lag_ci95_s: [f64::INFINITY, f64::NEG_INFINITY],
        alpha_shift_deg: [0.0, 0.0],
        lags_inside: 0,
    };
    let take = |lag: f64, shift: f64, out: &mut LagProfile| {
        out.lag_ci95_s[0] = out.lag_ci95_s[0].min(lag);
        out.lag_ci95_s[1] = out.lag_ci95_s[1].max(lag);
        out.alpha_shift_deg[0] = out.alpha_shift_deg[0].min(shift);
        out.alpha_shift_deg[1] = out.alpha_shift_deg[1].max(shift);
    };
    for (j, p) in points.iter().enumerate() {
        if !inside(p) {
            continue;
        }
        take(p.0, p.2, &mut out);
        out.lags_inside += 1;
        // Where the profile leaves the threshold towards each neighbour scored outside.
        let neighbours = [j.checked_sub(1), Some(j + 1)];
        for q in neighbours
            .into_iter()
            .flatten()
            .filter_map(|q| points.get(q))
        {
            if q.1.is_finite() && !inside(q) {
                let (a, b) = (value(p), value(q));
                let t = ((CHI2_1_95 - a) / (b - a)).clamp(0.0, 1.0);
                take(p.0 + t * (q.0 - p.0), p.2 + t * (q.2 - p.2), &mut out);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interval_is_where_the_profile_is_within_3_84_of_its_least() {
        // A parabola 2 (x - 1)^2 on a 2 s grid, the fit at 1 s, alpha 0.4 deg per second.
        let f = |x: f64| (x, 2.0 * (x - 1.0).powi(2), 0.4 * (x - 1.0));
        let points: Vec<_> = [-4.0, -2.0, 0.0, 1.0, 2.0, 4.0, 6.0]
            .into_iter()
            .map(f)
            .collect();
        let p = interval(&points);
        // Inside: 0, 1, 2 (values 2, 0, 2); crossings where the chords between the grid
        // points reach 3.841: from 0 (2) to -2 (18) at t = 0.1151, from 2 (2) to 4 (18)
        // likewise.
        let t = (3.841 - 2.0) / 16.0;
        assert!((p.lag_ci95_s[0] - (0.0 - 2.0 * t)).abs() < 1e-12, "{p:?}");
        assert!((p.lag_ci95_s[1] - (2.0 + 2.0 * t)).abs() < 1e-12, "{p:?}");
        assert!((p.alpha_shift_deg[0] - 0.4 * (-1.0 - 2.0 * t)).abs() < 1e-12);
        assert!((p.alpha_shift_deg[1] - 0.4 * (1.0 + 2.0 * t)).abs() < 1e-12);
        assert_eq!(p.lags_inside, 3);
        assert!((p.lag_half_width_s(1.0) - (1.0 + 2.0 * t)).abs() < 1e-12);
    }

    #[test]
    fn a_second_minimum_and_unscored_lags() {
        // The fit at 0 (value 0), a second minimum at 10 s 1 below it: the least is -1, so
        // lags within 2.841 of the fit's value count; -2 s is not scored (NaN).
        let points = [
            (-2.0, f64::NAN, f64::NAN),
            (0.0, 0.0, 0.0),
            (2.0, 9.0, 1.0),
            (8.0, 9.0, 3.0),
            (10.0, -1.0, 4.0),
            (12.0, 9.0, 5.0),
        ];
        let p = interval(&points);
        // Inside: 0 and 10. Crossings: 0 -> 2 at 2.841 / 9 of 2 s (no lower end: -2 s is
        // not scored); 10 -> 8 and 10 -> 12 at 3.841 / 10 of 2 s.
        let t1 = 3.841 / 10.0;
        assert!((p.lag_ci95_s[0] - 0.0).abs() < 1e-12, "{p:?}");
        assert!((p.lag_ci95_s[1] - (10.0 + 2.0 * t1)).abs() < 1e-12, "{p:?}");
        assert!((p.alpha_shift_deg[0] - 0.0).abs() < 1e-12);
        assert!((p.alpha_shift_deg[1] - (4.0 + t1)).abs() < 1e-12, "{p:?}");
        assert_eq!(p.lags_inside, 2);
    }
}
