//! The geometry of one bearing at a trial lag (emission time, lever arm, subarray centre)
//! and the search of the lag: a coarse grid, then golden-section refinement.

use super::smoothed_track::{SourcePoint, Track};

/// Iterations of range -> emission time -> range (from the previous evaluation's range).
const RANGE_ITERATIONS: usize = 2;
/// Golden-section tolerance on the lag, seconds (its sigma is 20 to 50 ms on a 400 s run).
const LAG_TOLERANCE_S: f64 = 3e-3;

/// The fixed geometry: where MUSIC measures the bearing, how fast sound goes and how the
/// chain remembers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// Distance along n from sensor 0 (the origin of the fixes) to the subarray's centre.
    pub centre_m: f64,
    pub sound_speed_mps: f64,
    /// The bearing chain's remembering factor lambda (INTERFACE.md section 2).
    pub remembering_factor: f64,
    /// Bearings further apart than this start a new memory (the chain restarted).
    pub gap_s: f64,
    /// Var of a remembered bearing's GPS error over one update's
    /// (`track::memory_noise_factor`).
    pub gps_memory_factor: f64,
    /// How far apart in time two bearings' GPS errors are correlated, seconds: they read
    /// the same fixes through the smoothed track's window (+-`SMOOTH_S`) and the chain's
    /// memory (lambda / (1 - lambda) updates behind, either side).
    pub gps_correlation_s: f64,
    /// How well the lever arm is known, 1 sigma [forward, starboard], metres
    /// (`orientation.source_offset_sigma_m`): the interval's share for it
    /// (`arm_response`).
    pub lever_arm_sigma_m: [f64; 2],
    /// The lever arm's change from the track's, [forward, starboard] metres: [0, 0] but
    /// for the refits that measure what an error in it does (`Track::locate`).
    pub arm_change_m: [f64; 2],
    /// The model terms in use (all, but for tests that show what each is worth).
    pub terms: super::terms::ModelTerms,
}

impl Geometry {
    /// The remembered form of a series in time order, in place: a bearing comes from the
    /// covariance R_t = lambda R_{t-1} + (1 - lambda) Rhat_t, in which each update's
    /// direction counts with its tonal power (`power`, <= 0 or NaN: unknown, taken as
    /// equal); to first order MUSIC's peak is the same weighted average of the updates'
    /// directions (`memory` models what is left). A prediction linear in m (m . q) is
    /// remembered by filtering q itself, O(n): with it the lag is the clock offset alone.
    /// A gap or an invalid value restarts the memory, as the chain's first update uses
    /// Rhat alone.
    pub fn remember(&self, t: &[f64], power: &[f64], x: &mut [f64], y: &mut [f64]) {
        let l = self.remembering_factor;
        if l == 0.0 {
            return;
        }
        // The first bearings after a restart of this series (the first the track covers,
        // or after a gap) remember directions from before it that are not here: they warm
        // the filter up and are left out (NaN), until lambda^k < 1%.
        let warm_up = (0.01f64.ln() / l.ln()).ceil().max(0.0) as usize;
        // (time, sum of w x, sum of w y, sum of w, updates since the restart)
        let mut state: Option<(f64, f64, f64, f64, usize)> = None;
        for i in 0..t.len() {
            if !(x[i].is_finite() && y[i].is_finite()) {
                state = None;
                continue;
            }
            let p = update_power(power, i);
            let next = match state {
                Some((tp, sx, sy, sw, k)) if t[i] - tp <= self.gap_s => (
                    t[i],
                    l * sx + (1.0 - l) * p * x[i],
                    l * sy + (1.0 - l) * p * y[i],
                    l * sw + (1.0 - l) * p,
                    k + 1,
                ),
                _ => (t[i], p * x[i], p * y[i], p, 0),
            };
            state = Some(next);
            if next.4 >= warm_up && next.3 > 0.0 {
                x[i] = next.1 / next.3;
                y[i] = next.2 / next.3;
            } else {
                x[i] = f64::NAN;
                y[i] = f64::NAN;
            }
        }
    }
}

/// The weight of update `i`'s direction in the memory: its tonal power, 1 when unknown.
pub fn update_power(power: &[f64], i: usize) -> f64 {
    match power.get(i) {
        Some(&p) if p.is_finite() && p > 0.0 => p,
        _ => 1.0,
    }
}

/// The direction of one bearing's source as MUSIC sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sight {
    pub qx: f64,
    pub qy: f64,
    /// Slant range from the subarray centre, metres.
    pub r: f64,
    /// The track's noise factor at the source point (`SourcePoint::interp`).
    pub interp: f64,
}

/// The elevation of the sights (`orientation.elevation`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Elevation {
    /// The paper's: the wave arrives at one elevation psi at sensor 0, eta = cos psi.
    Constant(f64),
    /// The source at this many metres above the array's horizontal plane.
    Height(f64),
}

impl Elevation {
    /// The source's height of the height model, metres (None for the constant model).
    pub fn height_m(&self) -> Option<f64> {
        match *self {
            Elevation::Constant(_) => None,
            Elevation::Height(h) => Some(h),
        }
    }
}

impl Geometry {
    /// The direction, as MUSIC at the subarray centre (`centre_m` along `n`) sees it, of
    /// the source of the sound received at `t_b - lag` (seconds since the epoch): the
    /// track is read at the emission time t_b - lag - r / c, r iterated from `r_guess`
    /// (<= 0: none). The returned q satisfies xi = m . q for the fit's m.
    ///
    /// `Elevation::Constant(eta)`: the wave arrives at one elevation psi at sensor 0 (the
    /// paper's assumption, INTERFACE.md's origin), so the source is rho0 tan(psi) above the
    /// array's plane (rho0 its horizontal range from sensor 0) and from the centre, 11 m
    /// along n, the elevation differs a little (measured 5e-4 in xi at 1 km on the default
    /// pass, where psi = 12.6 deg: 0.15 deg of alpha through the lag); q is scaled by
    /// 1 / eta so that m = eta n. `Elevation::Height(h)`: the source h above the plane, so
    /// each bearing's elevation is its own, q = (dx, dy) / sqrt(dx^2 + dy^2 + h^2) from
    /// the centre, and m = n (|m| = 1 for a perfect array). The slant range sets the
    /// travel time and the Doppler in both.
    #[allow(clippy::too_many_arguments)]
    pub fn sight(
        &self,
        track: &Track,
        cursor: &mut usize,
        t_b: f64,
        lag: f64,
        n: [f64; 2],
        elevation: Elevation,
        r_guess: f64,
    ) -> Option<Sight> {
        let arm_change_m = self.arm_change_m;
        let (cx, cy) = (self.centre_m * n[0], self.centre_m * n[1]);
        // (1 / eta, tan^2(psi) at sensor 0, h^2): one of the last two is zero.
        let (inv_eta, tan2, h2) = match elevation {
            Elevation::Constant(eta) => {
                let eta = if eta.is_finite() && eta > 0.0 {
                    eta.min(1.0)
                } else {
                    1.0
                };
                // eta > 1 (noise) is taken as no elevation.
                (1.0 / eta, 1.0 / (eta * eta) - 1.0, 0.0)
            }
            Elevation::Height(h) => (1.0, 0.0, if h.is_finite() { h * h } else { 0.0 }),
        };
        let at_sensor0 = self.terms.elevation_at_sensor0;
        let slant = |p: &SourcePoint| {
            let d2 = (p.x - cx).powi(2) + (p.y - cy).powi(2);
            let rho0_2 = if at_sensor0 {
                p.x * p.x + p.y * p.y
            } else {
                d2
            };
            (d2 + rho0_2 * tan2 + h2).sqrt()
        };
        let mut r = r_guess;
        if r <= 0.0 {
            let p = track.locate(t_b - lag, cursor, false, arm_change_m)?;
            r = slant(&p);
        }
        let mut last = None;
        for k in 0..RANGE_ITERATIONS {
            let te = t_b - lag - r / self.sound_speed_mps;
            // The velocity (the Doppler's) only of the last.
            let p = track.locate(te, cursor, k + 1 == RANGE_ITERATIONS, arm_change_m)?;
            r = slant(&p);
            last = Some(p);
        }
        let p = last?;
        if !(r > 0.0) {
            return None;
        }
        let (dx, dy) = (p.x - cx, p.y - cy);
        // Doppler: the tonal arrives at f c / (c + v_r) (v_r the slant range rate, > 0
        // going away; the constant model's height follows rho0, the height model's is
        // fixed) while MUSIC steers at f, so it reports xi scaled by the same factor (up
        // to 0.5% at 7 m/s, which the lag would otherwise absorb: measured 0.75 s and
        // +0.26 deg on the time-domain default).
        let rho_rate = if at_sensor0 {
            p.x * p.vx + p.y * p.vy
        } else {
            dx * p.vx + dy * p.vy
        };
        let vr = (dx * p.vx + dy * p.vy + tan2 * rho_rate) / r;
        let doppler = if self.terms.doppler && vr.is_finite() {
            self.sound_speed_mps / (self.sound_speed_mps + vr)
        } else {
            1.0
        };
        // Constant: xi = n . (p - c) / r = eta n . q with q = (p - c) / (eta r).
        let scale = doppler * inv_eta / r;
        Some(Sight {
            qx: dx * scale,
            qy: dy * scale,
            r,
            interp: p.interp,
        })
    }
}

/// The lag in [lo, hi] minimising `f`: the grid lo, lo + step, ..., hi, then golden
/// section within a step either side of the best grid point. With `around = Some((c, w))`
/// the grid is skipped and the golden section runs on [c - w, c + w] (within [lo, hi]).
pub fn search(
    f: impl FnMut(f64) -> f64,
    lo: f64,
    hi: f64,
    step: f64,
    around: Option<(f64, f64)>,
) -> f64 {
    search_to(f, lo, hi, step, around, LAG_TOLERANCE_S)
}

/// The grid lo, lo + step, ..., hi (the last clamped to hi): the coarse stage's lags
/// (`staged_fit`), and the lag profile's (`lag_profile`).
pub fn grid(lo: f64, hi: f64, step: f64) -> impl Iterator<Item = f64> {
    let steps = if step > 0.0 {
        ((hi - lo) / step).round().max(0.0) as usize
    } else {
        0
    };
    (0..=steps).map(move |k| (lo + k as f64 * step).min(hi))
}

/// The best point of the grid lo, lo + step, ..., hi of `f` (the first of equal ones).
pub fn grid_best(mut f: impl FnMut(f64) -> f64, lo: f64, hi: f64, step: f64) -> f64 {
    let mut best = (f64::INFINITY, lo);
    for x in grid(lo, hi, step) {
        let v = f(x);
        if v < best.0 {
            best = (v, x);
        }
    }
    best.1
}

/// [`search`] to the tolerance `tol` (in the units of the argument).
pub fn search_to(
    mut f: impl FnMut(f64) -> f64,
    lo: f64,
    hi: f64,
    step: f64,
    around: Option<(f64, f64)>,
    tol: f64,
) -> f64 {
    let (a, b) = match around {
        Some((c, w)) => ((c - w).max(lo), (c + w).min(hi)),
        None => {
            let best = grid_best(&mut f, lo, hi, step);
            ((best - step).max(lo), (best + step).min(hi))
        }
    };
    golden(&mut f, a, b, tol)
}

/// Golden-section minimisation of `f` on [a, b] to `tol`; a non-finite value counts as
/// +infinity.
fn golden(f: &mut impl FnMut(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let val = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (val(f(c)), val(f(d)));
    while b - a > tol {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = val(f(c));
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = val(f(d));
        }
    }
    if fc <= fd {
        c
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_finds_a_minimum_between_grid_points() {
        let f = |x: f64| (x - 3.3).powi(2) + 0.1 * (x - 3.3).powi(4);
        let x = search(f, 0.0, 12.0, 2.0, None);
        assert!((x - 3.3).abs() < 2e-3, "{x}");
        let x = search(f, 0.0, 12.0, 2.0, Some((3.0, 1.0)));
        assert!((x - 3.3).abs() < 2e-3, "{x}");
        // At the edge of the range.
        let x = search(|x| (x + 1.0).powi(2), 0.0, 12.0, 2.0, None);
        assert!(x < 2e-3, "{x}");
    }

    #[test]
    fn the_sight_is_read_at_the_emission_time_from_the_subarray_centre() {
        // Ship going East at 10 m/s along y = 1500 m; fixes every second from t = 0.
        let mut track = Track::new(100, 30.0, 5.0, 1.0, [0.0, 0.0]);
        for i in 0..30 {
            track.push(i as f64, -150.0 + 10.0 * i as f64, 1500.0);
        }
        track.contiguous();
        let g = Geometry {
            centre_m: 11.0,
            sound_speed_mps: 1500.0,
            remembering_factor: 0.0,
            gap_s: 3.0,
            gps_memory_factor: 1.0,
            gps_correlation_s: 10.0,
            lever_arm_sigma_m: [0.0, 0.0],
            arm_change_m: [0.0, 0.0],
            terms: crate::orientation::sine::terms::ModelTerms::ALL,
        };
        let n = [0.0, 1.0];
        let mut c = 0;
        let s = g
            .sight(&track, &mut c, 20.0, 2.0, n, Elevation::Constant(1.0), 0.0)
            .unwrap();
        // Emission at t_e = 18 - r / c with r ~ 1489 m from (0, 11): x(t_e) = -150 + 10 t_e.
        let mut te = 18.0;
        for _ in 0..20 {
            let x: f64 = -150.0 + 10.0 * te;
            te = 18.0 - x.hypot(1489.0) / 1500.0;
        }
        let x = -150.0 + 10.0 * te;
        let r = x.hypot(1489.0);
        assert!((s.r - r).abs() < 1e-4, "{} {r}", s.r);
        // Doppler-scaled by c / (c + range rate), the ship going East at 10 m/s.
        let doppler = 1500.0 / (1500.0 + 10.0 * x / r);
        assert!((s.qx - doppler * x / r).abs() < 1e-9, "{} {}", s.qx, x / r);
        assert!((s.qy - doppler * 1489.0 / r).abs() < 1e-9);
    }
}
