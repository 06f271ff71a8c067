//! Does a line's frequency history follow a ship? A tonal of rest frequency f0 from a ship
//! whose range opens at rdot (m/s) is heard at f0 c / (c + rdot): a ship passing at 5 m/s
//! moves a 500 Hz line by 3.4 Hz from approach to departure, in its own pattern of time.
//! That pattern needs no orientation (the range rate is the track's alone), so it ties a
//! line to a ship before any bearing is fitted; only the clock offset shifts it in time.

use super::track::{ShipState, ShipTrack};

/// The Doppler change, in sigmas of the line's frequency, over which a fit can judge a
/// ship: with 4 a nearly straight ramp of another ship matched a line by chance over 100 s
/// (`traffic::tests`), a curve's bend takes more.
pub const DECIDING_SPAN_SIGMAS: f64 = 8.0;

/// The fit of one line's history to one ship's Doppler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DopplerFit {
    /// The acquisition clock minus GPS time tried, seconds.
    pub lag_s: f64,
    /// The fitted rest frequency f0, Hz.
    pub rest_frequency_hz: f64,
    /// RMS of the history about the ship's Doppler curve, Hz (n - 1 degrees of freedom).
    pub rms_hz: f64,
    /// The same, robustly: 1.4826 times the median absolute residual (a few points in a
    /// turn, where reports 30 s apart cannot follow the ship's velocity, do not decide).
    pub robust_rms_hz: f64,
    /// RMS of the history about its own mean, Hz: what a line with no Doppler would show.
    pub constant_rms_hz: f64,
    /// Points of the history inside the ship's track, or within [`DEAD_RECKONING_S`] of
    /// its ends.
    pub points: usize,
    /// Largest less smallest range rate over those points, m/s: how much Doppler there was
    /// to compare.
    pub range_rate_span_mps: f64,
}

impl DopplerFit {
    /// Whether the history follows the ship, for a frequency noise of `sigma_hz` (1
    /// sigma): None while the ship's range rate varied too little to tell (less than
    /// [`DECIDING_SPAN_SIGMAS`] sigma of Doppler change) or fewer than 8 points; otherwise
    /// whether the residual stays within 2 sigma rms.
    pub fn agrees(&self, sigma_hz: f64, sound_speed_mps: f64) -> Option<bool> {
        let doppler_span_hz = self.rest_frequency_hz * self.range_rate_span_mps / sound_speed_mps;
        if self.points < 8 {
            return None;
        }
        // Clearly off is off, however little the ship's Doppler varied (a ship far away
        // or holding station would otherwise keep every line waiting).
        if self.robust_rms_hz > 2.0 * sigma_hz {
            return Some(false);
        }
        if doppler_span_hz < DECIDING_SPAN_SIGMAS * sigma_hz {
            return None;
        }
        Some(self.robust_rms_hz <= 2.0 * sigma_hz)
    }
}

/// The Doppler fit of `history` ((acquisition-clock ns, Hz) in time order) to `track` at
/// clock offset `lag_s`: the source at `offset_m` [forward, starboard] from the antenna,
/// heard at `array_m` (the subarray centre), sound speed `c`. None with fewer than 3
/// points inside the track.
pub fn fit_doppler(
    track: &ShipTrack,
    offset_m: [f64; 2],
    array_m: [f64; 2],
    c: f64,
    lag_s: f64,
    history: &[(i64, f64)],
) -> Option<DopplerFit> {
    let (mut n, mut sfg, mut sgg, mut sf, mut sff) = (0usize, 0.0, 0.0, 0.0, 0.0);
    let (mut rdot_min, mut rdot_max) = (f64::INFINITY, f64::NEG_INFINITY);
    // Two passes: sums for f0 first, residuals second. Each point's gain is read from
    // the track once (the track's reads are most of a fit's time) and kept for the
    // second pass.
    let mut points: Vec<(f64, f64)> = Vec::with_capacity(history.len());
    for &(t_ns, f) in history {
        let arrival = t_ns as f64 * 1e-9 - lag_s;
        let Some(rdot) = source_range_rate(track, offset_m, array_m, c, arrival) else {
            continue;
        };
        let g = c / (c + rdot);
        points.push((f, g));
        n += 1;
        sfg += f * g;
        sgg += g * g;
        sf += f;
        sff += f * f;
        rdot_min = rdot_min.min(rdot);
        rdot_max = rdot_max.max(rdot);
    }
    if n < 3 {
        return None;
    }
    let f0 = sfg / sgg;
    let mean = sf / n as f64;
    let mut ss = 0.0;
    let mut abs: Vec<f64> = Vec::with_capacity(n);
    for &(f, g) in &points {
        let r = f - f0 * g;
        ss += r * r;
        abs.push(r.abs());
    }
    let robust_rms_hz = crate::base::stats::robust_sigma(&mut abs)?;
    let dof = (n - 1) as f64;
    Some(DopplerFit {
        lag_s,
        rest_frequency_hz: f0,
        rms_hz: (ss / dof).sqrt(),
        robust_rms_hz,
        constant_rms_hz: ((sff - n as f64 * mean * mean).max(0.0) / dof).sqrt(),
        points: n,
        range_rate_span_mps: rdot_max - rdot_min,
    })
}

/// Points a history must hold inside the track at both ends of the lag window for the lag
/// to be chosen on those alone (see [`best_doppler_fit`]).
pub const MIN_LAG_POINTS: usize = 8;

/// The best [`fit_doppler`] over lags `lo_s..=hi_s` by `step_s`, refined to a tenth of a
/// step around the best, then fitted over the whole history at that lag: the clock offset
/// is the one unknown the Doppler shares with the bearings.
///
/// The lag is chosen on the points that both ends of the window read inside the track
/// (read up to [`DEAD_RECKONING_S`] past its ends). Over the whole history a lag that
/// reads one more point wins (fits take more points first), whatever its residual:
/// - at the start, a line heard before the ship's first report: a line tied at the lag
///   3.0 s was judged later at -3.8 s, 0.7 Hz off past the closest point, and detached;
/// - at the end, the newest report up to a report interval old and the line heard since
///   (before the track was reckoned past its ends): the largest lags read the newest
///   points, and a line judged at 6 to 12 s where the clock was 2.1 s off fitted its own
///   ship at 0.12-0.19 Hz (ruled out at 2 sigma) and another ship passing 5 s earlier at
///   0.03 Hz, which took it (`traffic::tests_cut`).
///
/// With fewer than [`MIN_LAG_POINTS`] such points, the whole history's best.
pub fn best_doppler_fit(
    track: &ShipTrack,
    offset_m: [f64; 2],
    array_m: [f64; 2],
    c: f64,
    (lo_s, hi_s, step_s): (f64, f64, f64),
    history: &[(i64, f64)],
) -> Option<DopplerFit> {
    let read = |lag: f64, t_ns: i64| {
        source_range_rate(track, offset_m, array_m, c, t_ns as f64 * 1e-9 - lag).is_some()
    };
    let common: Vec<(i64, f64)> = history
        .iter()
        .copied()
        .filter(|&(t, _)| read(lo_s, t) && read(hi_s, t))
        .collect();
    let window = (lo_s, hi_s, step_s);
    let on = |h: &[(i64, f64)], lag: f64| fit_doppler(track, offset_m, array_m, c, lag, h);
    if common.len() == history.len() || common.len() < MIN_LAG_POINTS {
        return best_lag(|lag| on(history, lag), window);
    }
    let lag = best_lag(|lag| on(&common, lag), window)?.lag_s;
    on(history, lag)
}

/// The best of `fit` (a history's [`fit_doppler`] at a lag) over the lag window, refined
/// about the best.
fn best_lag(
    fit: impl Fn(f64) -> Option<DopplerFit>,
    (lo_s, hi_s, step_s): (f64, f64, f64),
) -> Option<DopplerFit> {
    let steps = ((hi_s - lo_s) / step_s).floor().max(0.0) as usize;
    let better = |a: Option<DopplerFit>, b: Option<DopplerFit>| match (a, b) {
        // More points first (a lag that slides the history off the track is no better),
        // then the smaller residual.
        (Some(x), Some(y)) if (y.points, -y.robust_rms_hz) > (x.points, -x.robust_rms_hz) => {
            Some(y)
        }
        (None, y) => y,
        (x, _) => x,
    };
    let mut best = None;
    for k in 0..=steps {
        best = better(best, fit(lo_s + k as f64 * step_s));
    }
    let centre = best?.lag_s;
    for k in -10..=10 {
        let lag = centre + k as f64 * step_s / 10.0;
        if (lo_s..=hi_s).contains(&lag) {
            best = better(best, fit(lag));
        }
    }
    best
}

/// The range rate of the source at emission time for a sound arriving at `arrival_s` (GPS
/// seconds): the emission time from one step back by the range over c.
fn source_range_rate(
    track: &ShipTrack,
    offset_m: [f64; 2],
    array_m: [f64; 2],
    c: f64,
    arrival_s: f64,
) -> Option<f64> {
    let at = |t_s: f64| state_or_reckoned(track, (t_s * 1e9).round() as i64);
    let first = at(arrival_s)?;
    let r = distance(first.position_m, array_m);
    let mut s = at(arrival_s - r / c)?;
    let v = s.velocity_mps;
    let speed = v[0].hypot(v[1]);
    if speed > 0.1 {
        // Forward along the course, starboard 90 degrees clockwise of it.
        let (fwd, stbd) = ([v[0] / speed, v[1] / speed], [v[1] / speed, -v[0] / speed]);
        s.position_m[0] += offset_m[0] * fwd[0] + offset_m[1] * stbd[0];
        s.position_m[1] += offset_m[0] * fwd[1] + offset_m[1] * stbd[1];
    }
    Some(s.range_rate_from(array_m))
}

/// How far past either end of its track a ship is read for its Doppler, by dead reckoning
/// from the end, seconds: the lag window (+-30 s) and a class B report interval (30 s).
/// The newest report is up to a report interval old and a line is heard up to now, so
/// without it the lags that read the track earliest (the largest) read more of the
/// newest points; a line heard from a ship's first report loses its first points the
/// same way at the smallest.
pub const DEAD_RECKONING_S: f64 = 60.0;

/// The ship at `t_ns` from its track, or within [`DEAD_RECKONING_S`] of the track's ends
/// by dead reckoning from the end's state.
fn state_or_reckoned(track: &ShipTrack, t_ns: i64) -> Option<ShipState> {
    if let Some(state) = track.state_at(t_ns) {
        return Some(state);
    }
    let (t0, t1) = track.span_ns()?;
    let reach = (DEAD_RECKONING_S * 1e9) as i64;
    let within = |a: i64, b: i64| a.checked_sub(b).is_some_and(|d| (1..=reach).contains(&d));
    let end = if within(t_ns, t1) {
        t1
    } else if within(t0, t_ns) {
        t0
    } else {
        return None;
    };
    let mut state = track.state_at(end)?;
    let dt = (t_ns - end) as f64 * 1e-9;
    state.position_m[0] += state.velocity_mps[0] * dt;
    state.position_m[1] += state.velocity_mps[1] * dt;
    Some(state)
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
