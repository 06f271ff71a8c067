//! The ship's track for the sine fit: the accepted fixes, GPS jumps rejected on arrival,
//! smoothed by a local linear fit in the local East-North frame, with the lever arm
//! applied along the course over ground.

use std::collections::VecDeque;

use crate::base::gps_noise::GpsNoise;

pub use crate::orientation::stats::TrackStats;

/// Half-width of the tricube-weighted local linear fit whose slope is the course velocity
/// (the lever arm's heading, the Doppler's range rate), seconds. Smooth in time: the
/// chord over ten fixes either side that it replaces jumped at every fix (by ~1 m/s with
/// 5 m of GPS noise at 3 Hz), and through the Doppler and the lever arm those jumps gave
/// the prediction sub-second steps, which the lag's numerical derivative read as
/// information: measured on a straight pass at 2.5 km, the lag's sigma 0.04 s where a
/// noiseless track gave 7 s, and the interval of alpha a tenth of its error. Wider than
/// the position's `SMOOTH_S`: the slope's noise falls as the window's 3/2 power (0.3 m/s
/// at 5 m and 1 Hz, a 40 m lever arm turned by 1.7 m), and a symmetric window does not
/// delay the heading in a turn.
const COURSE_S: f64 = 10.0;
/// Below this speed the ship is taken as stopped: no course, no lever arm.
const STOPPED_MPS: f64 = 0.3;
/// The track is extended this far before its first fix along its initial course, so that
/// the first bearings of a run (which describe the ship up to lag + travel time earlier)
/// can be fitted: without it a run needs lag_max + 4 s of fixes before its first usable
/// bearing, and short runs would have no estimate.
pub const EXTEND_S: f64 = 20.0;
/// Half-width of the local linear fit that gives the position at any time, seconds. Not
/// the straight line between the two nearest fixes: that interpolant has a kink at every
/// fix, and since bearings (every 2 s) and fixes (every 1 s) line up, all the residuals
/// kink at the same lags, so the minimum over the lag sat on lags putting emission times
/// on fix times (measured on the default pass with 1 m of GPS noise: lag errors of -0.69
/// or +0.28 s in most runs, alpha +0.30 or -0.12 deg). The tricube-weighted fit over
/// +-5 s is smooth in time, averages the GPS noise of ~7 fixes, and follows a 3 deg/s turn
/// at 7 m/s to about 0.6 m.
pub const SMOOTH_S: f64 = 5.0;

/// Consecutive jump rejections after which the track restarts from the new fix (the
/// earlier fix was the jump, or the ship really did something new).
const REANCHOR_AFTER: u32 = 3;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Fix {
    /// Seconds since the estimator's epoch.
    t: f64,
    x: f64,
    y: f64,
}

/// A source position: where the noise is, the course velocity (East, North m/s; the slope
/// of the local linear fit over `COURSE_S`) and the GPS noise factor of the position: the
/// sum of the squared weights of the fixes in it (1 at a fix read alone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourcePoint {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub interp: f64,
}

#[derive(Debug, Clone)]
pub struct Track {
    fixes: VecDeque<Fix>,
    capacity: usize,
    max_speed_mps: f64,
    max_accel_mps2: f64,
    gps_sigma_m: f64,
    /// The GPS noise the accepted fixes show (the larger of it and `gps_sigma_m` is used).
    noise: GpsNoise,
    /// [forward, starboard], metres.
    offset_m: [f64; 2],
    rejected_in_a_row: u32,
    /// Fixes accepted since the last reanchoring (the acceleration check needs two).
    since_anchor: usize,
    stats: TrackStats,
}

impl Track {
    pub fn new(
        capacity: usize,
        max_speed_mps: f64,
        max_accel_mps2: f64,
        gps_sigma_m: f64,
        offset_m: [f64; 2],
    ) -> Track {
        // Written once: resident from the start, as the other buffers.
        let mut fixes = VecDeque::with_capacity(capacity.max(2));
        fixes.resize(
            capacity.max(2),
            Fix {
                t: 0.0,
                x: 0.0,
                y: 0.0,
            },
        );
        fixes.clear();
        Track {
            fixes,
            capacity: capacity.max(2),
            max_speed_mps,
            max_accel_mps2,
            gps_sigma_m,
            noise: GpsNoise::default(),
            offset_m,
            rejected_in_a_row: 0,
            since_anchor: 0,
            stats: TrackStats::default(),
        }
    }

    /// The GPS sigma the fit uses, metres: the configured one, or the noise the accepted
    /// fixes show when that is larger (`base::gps_noise`).
    pub fn gps_sigma_m(&mut self) -> f64 {
        self.noise.at_least(self.gps_sigma_m)
    }

    pub fn stats(&self) -> &TrackStats {
        &self.stats
    }

    pub fn len(&self) -> usize {
        self.fixes.len()
    }

    /// The fixes held, (t s since the epoch, x m, y m), oldest first.
    pub fn fixes(&self) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
        self.fixes.iter().map(|f| (f.t, f.x, f.y))
    }

    /// First and last fix times, seconds since the epoch.
    pub fn span(&self) -> Option<(f64, f64)> {
        Some((self.fixes.front()?.t, self.fixes.back()?.t))
    }

    /// Adds a fix at `t` s (since the epoch). Returns whether it was accepted.
    pub fn push(&mut self, t: f64, x: f64, y: f64) -> bool {
        if let Some(last) = self.fixes.back() {
            if t <= last.t {
                self.stats.rejected_order += 1;
                return false;
            }
            let sigma = self.noise.at_least(self.gps_sigma_m);
            if self.is_jump(t, x, y, sigma) {
                self.stats.rejected_jump += 1;
                self.rejected_in_a_row += 1;
                if self.rejected_in_a_row < REANCHOR_AFTER {
                    return false;
                }
                // Several in a row: the earlier fix was the odd one, or the ship did
                // change course; restart the checks from here.
                self.stats.reanchored += 1;
                self.since_anchor = 0;
            }
        }
        self.rejected_in_a_row = 0;
        if self.fixes.len() == self.capacity {
            self.fixes.pop_front();
            self.stats.dropped_oldest += 1;
        }
        self.fixes.push_back(Fix { t, x, y });
        self.noise.observe(t, x, y);
        self.since_anchor += 1;
        self.stats.accepted += 1;
        true
    }

    /// A fix is a jump when it implies more than the maximum speed from the newest fix, or
    /// more than the maximum acceleration from the velocity of the two before it (with the
    /// acceleration GPS noise alone produces: 4 sigma of sqrt(6) gps_sigma / dt^2).
    fn is_jump(&self, t: f64, x: f64, y: f64, gps_sigma_m: f64) -> bool {
        let n = self.fixes.len();
        let Some(&p1) = self.fixes.back() else {
            return false;
        };
        let dt = t - p1.t;
        let (vx, vy) = ((x - p1.x) / dt, (y - p1.y) / dt);
        let noise_speed = 4.0 * std::f64::consts::SQRT_2 * gps_sigma_m / dt;
        if vx.hypot(vy) > self.max_speed_mps + noise_speed {
            return true;
        }
        if n < 2 || self.since_anchor < 2 {
            return false;
        }
        let p0 = self.fixes[n - 2];
        let dt0 = p1.t - p0.t;
        let (ux, uy) = ((p1.x - p0.x) / dt0, (p1.y - p0.y) / dt0);
        let dt_mid = 0.5 * (dt + dt0);
        let accel = (vx - ux).hypot(vy - uy) / dt_mid;
        let noise_accel = 4.0 * 6f64.sqrt() * gps_sigma_m / (dt * dt0);
        accel > self.max_accel_mps2 + noise_accel
    }

    /// The fixes in one slice (rotates the ring in place; no allocation).
    pub fn contiguous(&mut self) {
        self.fixes.make_contiguous();
    }

    /// The noise source at time `t`: the smoothed track (`smoothed`), plus the
    /// lever arm along the course. `cursor` is the segment to start looking from (calls in
    /// time order walk forward). None outside the track.
    pub fn source_at(&self, t: f64, cursor: &mut usize) -> Option<SourcePoint> {
        self.locate(t, cursor, true, [0.0, 0.0])
    }

    /// `source_at` with the lever arm changed by `arm_change_m` ([forward, starboard],
    /// metres: what the lever arm's uncertainty does to a sight, `arm_response`). Without
    /// `velocity` and without a lever arm the course is not computed and `vx`, `vy` are
    /// NaN (the range iterations of a sight read only the position; the course is a
    /// second pass over +-`COURSE_S` of fixes).
    pub fn locate(
        &self,
        t: f64,
        cursor: &mut usize,
        velocity: bool,
        arm_change_m: [f64; 2],
    ) -> Option<SourcePoint> {
        let arm = [
            self.offset_m[0] + arm_change_m[0],
            self.offset_m[1] + arm_change_m[1],
        ];
        let (a, _) = self.fixes.as_slices();
        let n = a.len();
        if n < 2 || t < a[0].t - EXTEND_S || t > a[n - 1].t || self.fixes.len() != n {
            return None;
        }
        if t < a[0].t {
            // Before the first fix: along the course at the first fix (the same velocity
            // as from the first fix on: no step there).
            let (vx, vy) = course(a, 0, a[0].t);
            *cursor = 0;
            let (x, y) = (a[0].x + vx * (t - a[0].t), a[0].y + vy * (t - a[0].t));
            return Some(with_offset(arm, x, y, vx, vy, 1.0));
        }
        let mut i = (*cursor).min(n - 2);
        while i + 2 < n && t >= a[i + 1].t {
            i += 1;
        }
        while i > 0 && t < a[i].t {
            i -= 1;
        }
        *cursor = i;
        let (x, y, interp) = smoothed(a, i, t);
        let (vx, vy) = if velocity || arm != [0.0, 0.0] {
            course(a, i, t)
        } else {
            (f64::NAN, f64::NAN)
        };
        Some(with_offset(arm, x, y, vx, vy, interp))
    }
}

/// The antenna position (x, y) moved by the lever arm `arm` ([forward, starboard]) along
/// the course (vx, vy).
fn with_offset(
    arm: [f64; 2],
    mut x: f64,
    mut y: f64,
    vx: f64,
    vy: f64,
    interp: f64,
) -> SourcePoint {
    let [forward, starboard] = arm;
    if forward != 0.0 || starboard != 0.0 {
        // Speeds are metres a second: no square can overflow or underflow, so the plain
        // root (libm's careful hypot was 6% of a traffic replay, called at every sight).
        let speed = (vx * vx + vy * vy).sqrt();
        if speed > STOPPED_MPS && speed.is_finite() {
            let (hx, hy) = (vx / speed, vy / speed);
            // Starboard is the heading turned 90 deg clockwise: (hy, -hx) in East-North.
            x += forward * hx + starboard * hy;
            y += forward * hy - starboard * hx;
        }
    }
    SourcePoint {
        x,
        y,
        vx,
        vy,
        interp,
    }
}

/// The position at `t` (between fixes `i` and `i + 1`): the local linear fit with
/// tricube weights over the fixes within `SMOOTH_S`, and its noise factor sum l_k^2 (l the
/// fit's equivalent weights). Fewer than three fixes in reach: the straight line between
/// the two nearest.
/// Fixes of one smoothing window whose weights `smoothed` keeps (2 SMOOTH_S of 5 Hz fixes).
const WEIGHTS_KEPT: usize = 64;

fn smoothed(a: &[Fix], i: usize, t: f64) -> (f64, f64, f64) {
    let (lo, hi) = reach(a, i, t, SMOOTH_S);
    let weight = |f: &Fix| tricube(f.t - t, SMOOTH_S);
    // The weights of the first fixes, kept for the second sum (this is the sine fit's
    // innermost loop: every sight reads the track two or three times).
    let mut kept = [0.0; WEIGHTS_KEPT];
    let (mut s0, mut s1, mut s2) = (0.0, 0.0, 0.0);
    for (k, f) in a[lo..=hi].iter().enumerate() {
        let (w, d) = (weight(f), f.t - t);
        if let Some(slot) = kept.get_mut(k) {
            *slot = w;
        }
        s0 += w;
        s1 += w * d;
        s2 += w * d * d;
    }
    let det = s0 * s2 - s1 * s1;
    if hi - lo < 2 || !(det > 1e-9 * s0 * s2) {
        let (p, q) = (a[i], a[i + 1]);
        let w = (t - p.t) / (q.t - p.t);
        let interp = w * w + (1.0 - w) * (1.0 - w);
        return (p.x + w * (q.x - p.x), p.y + w * (q.y - p.y), interp);
    }
    let (mut x, mut y, mut interp) = (0.0, 0.0, 0.0);
    for (k, f) in a[lo..=hi].iter().enumerate() {
        let w = kept.get(k).copied().unwrap_or_else(|| weight(f));
        let l = w * (s2 - s1 * (f.t - t)) / det;
        x += l * f.x;
        y += l * f.y;
        interp += l * l;
    }
    (x, y, interp)
}

/// The fixes within `half` s of `t` (between fixes `i` and `i + 1`, which are always in),
/// as the index range `lo..=hi`.
fn reach(a: &[Fix], i: usize, t: f64, half: f64) -> (usize, usize) {
    let (mut lo, mut hi) = (i, i + 1);
    while lo > 0 && t - a[lo - 1].t < half {
        lo -= 1;
    }
    while hi + 1 < a.len() && a[hi + 1].t - t < half {
        hi += 1;
    }
    (lo, hi)
}

/// The tricube weight (1 - |d / half|^3)^3 of a fix `d` s from the time asked, 0 beyond
/// `half`.
fn tricube(d: f64, half: f64) -> f64 {
    let u = (d / half).abs();
    if u < 1.0 {
        (1.0 - u * u * u).powi(3)
    } else {
        0.0
    }
}

/// The course velocity at `t` (between fixes `i` and `i + 1`): the slope of the local
/// linear fit with tricube weights over the fixes within `COURSE_S`. Fewer than three
/// fixes in reach (fixes far apart): the chord of the two nearest.
fn course(a: &[Fix], i: usize, t: f64) -> (f64, f64) {
    let (lo, hi) = reach(a, i, t, COURSE_S);
    // One pass of weighted sums in d = t_k - t (within +-COURSE_S: no cancellation).
    let (mut s0, mut sd, mut sdd, mut sx, mut sy, mut sdx, mut sdy) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for f in &a[lo..=hi] {
        let d = f.t - t;
        let w = tricube(d, COURSE_S);
        if w == 0.0 {
            continue;
        }
        s0 += w;
        sd += w * d;
        sdd += w * d * d;
        sx += w * f.x;
        sy += w * f.y;
        sdx += w * d * f.x;
        sdy += w * d * f.y;
    }
    let det = s0 * sdd - sd * sd;
    if hi - lo < 2 || !(det > 1e-9 * s0 * s0 * COURSE_S * COURSE_S) {
        // Fewer than three fixes in reach: the chord of the two nearest.
        let (p, q) = (a[i], a[i + 1]);
        let dt = q.t - p.t;
        return ((q.x - p.x) / dt, (q.y - p.y) / dt);
    }
    ((s0 * sdx - sd * sx) / det, (s0 * sdy - sd * sy) / det)
}

/// Var of a remembered bearing's GPS error over that of one update's, for fixes every
/// `fix_interval_s` (the memory's weights (1 - lambda) lambda^age over updates
/// `update_s` apart): successive updates read overlapping fixes through the smoothing, so
/// this is well above the (1 - lambda) / (1 + lambda) of independent errors. Computed once
/// from the smoothing's own weights (unit impulses on a uniform track).
pub fn memory_noise_factor(lambda: f64, update_s: f64, fix_interval_s: f64) -> f64 {
    let depth = super::memory::MemoryModel::depth(lambda);
    let span = depth as f64 * update_s + 4.0 * SMOOTH_S;
    let count = (span / fix_interval_s).ceil() as usize + 1;
    let mut fixes: Vec<Fix> = (0..count)
        .map(|k| Fix {
            t: k as f64 * fix_interval_s,
            x: 0.0,
            y: 0.0,
        })
        .collect();
    // The newest update's time, away from the track's ends, and between fixes.
    let t0 = span - 2.0 * SMOOTH_S + 0.3 * fix_interval_s;
    let at = |fixes: &[Fix], t: f64| {
        let i = fixes
            .partition_point(|f| f.t <= t)
            .clamp(1, fixes.len() - 1)
            - 1;
        smoothed(fixes, i, t)
    };
    let (mut remembered, single) = (0.0, at(&fixes, t0).2);
    for k in 0..count {
        fixes[k].x = 1.0;
        let mut e = 0.0;
        for age in 0..depth {
            let w = (1.0 - lambda) * lambda.powi(age as i32);
            e += w * at(&fixes, t0 - age as f64 * update_s).0;
        }
        fixes[k].x = 0.0;
        remembered += e * e;
    }
    if single > 0.0 {
        remembered / single
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(offset: [f64; 2]) -> Track {
        let mut t = Track::new(100, 30.0, 5.0, 1.0, offset);
        for i in 0..20 {
            assert!(t.push(i as f64, 5.0 * i as f64, 100.0));
        }
        t
    }

    #[test]
    fn a_straight_track_is_kept_exactly_and_the_lever_arm_follows_the_course() {
        let t = straight([0.0, 0.0]);
        let mut c = 0;
        let p = t.source_at(3.25, &mut c).unwrap();
        assert!((p.x - 16.25).abs() < 1e-12 && (p.y - 100.0).abs() < 1e-12);
        assert_eq!(c, 3);
        // The smoothing averages several fixes: less noise than any two.
        assert!(p.interp > 0.05 && p.interp < 0.3, "{}", p.interp);
        // Extended before the first fix along the course, not after the last.
        let p = t.source_at(-2.0, &mut c).unwrap();
        assert!(
            (p.x + 10.0).abs() < 1e-9 && (p.y - 100.0).abs() < 1e-9,
            "{p:?}"
        );
        assert!(t.source_at(-EXTEND_S - 0.1, &mut c).is_none());
        assert!(t.source_at(19.5, &mut c).is_none());
        // Heading East: forward is +x, starboard is South (-y).
        let t = straight([40.0, 10.0]);
        let p = t.source_at(3.25, &mut c).unwrap();
        assert!(
            (p.x - 56.25).abs() < 1e-9 && (p.y - 90.0).abs() < 1e-9,
            "{p:?}"
        );
        // Stopped: no offset.
        let mut s = Track::new(100, 30.0, 5.0, 1.0, [40.0, 10.0]);
        for i in 0..5 {
            s.push(i as f64, 7.0, 8.0);
        }
        let p = s.source_at(2.0, &mut c).unwrap();
        assert!(
            (p.x - 7.0).abs() < 1e-12 && (p.y - 8.0).abs() < 1e-12,
            "{p:?}"
        );
    }

    #[test]
    fn the_noise_factor_is_the_variance_of_the_smoothed_position() {
        // Monte Carlo over noisy fixes of a ship at rest: var(x(t)) / sigma^2 against the
        // factor the fit reports, mid-track, between fixes and near the end.
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for t in [10.0, 10.37, 18.8] {
            let (mut s2, runs) = (0.0, 4000);
            let mut factor = 0.0;
            for _ in 0..runs {
                let mut track = Track::new(100, 30.0, 1e9, 1.0, [0.0, 0.0]);
                for i in 0..20 {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    track.push(i as f64, e, 0.0);
                }
                let p = track.source_at(t, &mut 0).unwrap();
                s2 += p.x * p.x;
                factor = p.interp;
            }
            let var = s2 / runs as f64;
            assert!(
                (var / factor - 1.0).abs() < 0.08,
                "t {t}: var {var} factor {factor}"
            );
        }
    }

    #[test]
    fn the_memory_shares_fix_errors_between_updates() {
        // No memory: one update's own. Independent errors would give (1 - l) / (1 + l);
        // overlapping smoothing windows give more, and never more than all shared.
        assert!((memory_noise_factor(0.0, 2.0, 1.0) - 1.0).abs() < 1e-9);
        let f = memory_noise_factor(0.4, 2.0, 1.0);
        assert!(f > 0.6 / 1.4 + 0.1 && f < 1.0, "{f}");
    }

    #[test]
    fn jumps_are_rejected_and_counted_and_the_cap_drops_the_oldest() {
        let mut t = Track::new(10, 30.0, 5.0, 1.0, [0.0, 0.0]);
        for i in 0..8 {
            assert!(t.push(i as f64, 5.0 * i as f64, 0.0));
        }
        // A 40 m spike sideways: 40 m/s^2.
        assert!(!t.push(8.0, 40.0, 40.0));
        assert!(t.push(9.0, 45.0, 0.0));
        assert!(!t.push(9.0, 45.0, 0.0));
        // A jump far beyond the speed limit.
        assert!(!t.push(10.0, 500.0, 0.0));
        assert!(t.push(11.0, 55.0, 0.0));
        assert_eq!(t.stats().rejected_jump, 2);
        assert_eq!(t.stats().rejected_order, 1);
        assert_eq!(t.len(), 10);
        assert_eq!(t.stats().dropped_oldest, 0);
        assert!(t.push(12.0, 60.0, 0.0));
        assert_eq!(t.stats().dropped_oldest, 1);
        assert_eq!(t.span(), Some((1.0, 12.0)));
        // The ship really went elsewhere: after three rejections the track follows.
        for k in 0..3 {
            t.push(13.0 + k as f64, 60.0, 300.0 + 5.0 * k as f64);
        }
        assert_eq!(t.stats().reanchored, 1);
        assert_eq!(t.span().unwrap().1, 15.0);
    }
}
