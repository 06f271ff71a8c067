//! One ship's track as its reports give it: accepted fixes in the array's local frame, and
//! its position and velocity at any time within the track, from a local straight-line fit
//! (AIS positions carry several metres of noise every 2 to 30 s: a velocity from two
//! neighbouring fixes would be off by metres per second, a Doppler of a third of a hertz
//! at 500 Hz). Where the reports carry the ship's own speed and course over ground (AIS
//! SOG and COG, 0.1 kn and 0.1 deg from its GPS), the velocity is theirs, interpolated:
//! over 40 s of 10 m noise the fit's velocity is still 0.4 m/s off.

use std::collections::VecDeque;

use crate::base::fix::LocalFix;

/// Half-width of the window the local fit uses, seconds: long enough to average a class
/// A ship's reports (every 10 s) over several, short enough to follow a turn.
pub const FIT_HALF_WINDOW_S: f64 = 20.0;

/// Where a ship is and how it moves at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShipState {
    /// East, North, metres from subarray sensor 0.
    pub position_m: [f64; 2],
    /// East, North, m/s.
    pub velocity_mps: [f64; 2],
}

impl ShipState {
    /// The rate of change of the horizontal range from `point`, m/s (positive opening).
    pub fn range_rate_from(&self, point: [f64; 2]) -> f64 {
        let d = [self.position_m[0] - point[0], self.position_m[1] - point[1]];
        let r = d[0].hypot(d[1]);
        if r < 1e-9 {
            return 0.0;
        }
        (d[0] * self.velocity_mps[0] + d[1] * self.velocity_mps[1]) / r
    }
}

/// A bounded track; fixes arrive in time order (the fix gate refuses others).
#[derive(Debug, Clone)]
pub struct ShipTrack {
    fixes: VecDeque<LocalFix>,
    /// Per fix, the velocity its report gave (East, North m/s), if any.
    velocities: VecDeque<Option<[f64; 2]>>,
    capacity: usize,
    max_gap_ns: i64,
    /// Fixes dropped from the front beyond the capacity.
    pub dropped: u64,
}

impl ShipTrack {
    pub fn new(capacity: usize, max_gap_s: f64) -> Self {
        ShipTrack {
            fixes: VecDeque::with_capacity(capacity.min(4096)),
            velocities: VecDeque::with_capacity(capacity.min(4096)),
            capacity: capacity.max(2),
            max_gap_ns: (max_gap_s * 1e9) as i64,
            dropped: 0,
        }
    }

    /// Appends a fix (time order: an older or equal time is ignored and false returned).
    pub fn push(&mut self, fix: LocalFix) -> bool {
        self.push_with_velocity(fix, None)
    }

    /// As [`Self::push`], with the velocity the report gave (East, North m/s).
    pub fn push_with_velocity(&mut self, fix: LocalFix, velocity_mps: Option<[f64; 2]>) -> bool {
        if self
            .fixes
            .back()
            .is_some_and(|l| fix.timestamp_ns <= l.timestamp_ns)
        {
            return false;
        }
        if self.fixes.len() == self.capacity {
            self.fixes.pop_front();
            self.velocities.pop_front();
            self.dropped += 1;
        }
        self.fixes.push_back(fix);
        self.velocities
            .push_back(velocity_mps.filter(|v| v.iter().all(|c| c.is_finite())));
        true
    }

    pub fn len(&self) -> usize {
        self.fixes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.fixes.is_empty()
    }

    pub fn fixes(&self) -> impl DoubleEndedIterator<Item = &LocalFix> + ExactSizeIterator {
        self.fixes.iter()
    }

    /// First and last fix times, ns.
    pub fn span_ns(&self) -> Option<(i64, i64)> {
        Some((
            self.fixes.front()?.timestamp_ns,
            self.fixes.back()?.timestamp_ns,
        ))
    }

    /// The ship at `t_ns`: a straight-line fit (position and velocity) to the fixes within
    /// [`FIT_HALF_WINDOW_S`] of it, widened to the fixes just before and after. None
    /// outside the track, or where the nearest fixes on either side are a gap apart.
    pub fn state_at(&self, t_ns: i64) -> Option<ShipState> {
        let after = self.fixes.partition_point(|f| f.timestamp_ns < t_ns);
        // Exactly on the last fix is inside; beyond it, or before the first, is not.
        let (before, after) = match (after.checked_sub(1), self.fixes.get(after)) {
            (_, Some(f)) if f.timestamp_ns == t_ns => (after, after),
            (Some(b), Some(_)) => (b, after),
            _ => return None,
        };
        if self.fixes[after].timestamp_ns - self.fixes[before].timestamp_ns > self.max_gap_ns {
            return None;
        }
        let half_ns = (FIT_HALF_WINDOW_S * 1e9) as i64;
        let mut lo = before;
        while lo > 0 && t_ns - self.fixes[lo - 1].timestamp_ns <= half_ns && self.joined(lo - 1) {
            lo -= 1;
        }
        let mut hi = after;
        while hi + 1 < self.fixes.len()
            && self.fixes[hi + 1].timestamp_ns - t_ns <= half_ns
            && self.joined(hi)
        {
            hi += 1;
        }
        if hi == lo {
            // A single fix exactly at t: take the velocity from its neighbours.
            lo = lo.saturating_sub(usize::from(lo > 0 && self.joined(lo - 1)));
            hi = (hi + usize::from(hi + 1 < self.fixes.len() && self.joined(hi)))
                .min(self.fixes.len() - 1);
            if hi == lo {
                return None;
            }
        }
        let mut state = self.line_fit(lo..=hi, t_ns);
        if let Some(v) = self.reported_velocity(before, after, t_ns) {
            state.velocity_mps = v;
        }
        Some(state)
    }

    /// The reported velocities of fixes `before` and `after`, interpolated to `t_ns`, if
    /// both reports gave one.
    fn reported_velocity(&self, before: usize, after: usize, t_ns: i64) -> Option<[f64; 2]> {
        let (a, b) = (self.velocities[before]?, self.velocities[after]?);
        let (ta, tb) = (
            self.fixes[before].timestamp_ns,
            self.fixes[after].timestamp_ns,
        );
        let w = if tb > ta {
            (t_ns - ta) as f64 / (tb - ta) as f64
        } else {
            0.0
        };
        Some([a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])])
    }

    /// Whether fixes `i` and `i + 1` are within a gap of each other.
    fn joined(&self, i: usize) -> bool {
        self.fixes[i + 1].timestamp_ns - self.fixes[i].timestamp_ns <= self.max_gap_ns
    }

    /// Least squares of x = x0 + vx (t - t_ns) (and y), over the fixes of `range`.
    fn line_fit(&self, range: std::ops::RangeInclusive<usize>, t_ns: i64) -> ShipState {
        let (mut n, mut st, mut stt) = (0.0, 0.0, 0.0);
        let (mut sx, mut sy, mut stx, mut sty) = (0.0, 0.0, 0.0, 0.0);
        for i in range {
            let f = &self.fixes[i];
            let t = (f.timestamp_ns - t_ns) as f64 * 1e-9;
            n += 1.0;
            st += t;
            stt += t * t;
            sx += f.x_m;
            sy += f.y_m;
            stx += t * f.x_m;
            sty += t * f.y_m;
        }
        let det = n * stt - st * st;
        let vx = (n * stx - st * sx) / det;
        let vy = (n * sty - st * sy) / det;
        ShipState {
            position_m: [(sx - vx * st) / n, (sy - vy * st) / n],
            velocity_mps: [vx, vy],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fix(t_s: f64, x: f64, y: f64) -> LocalFix {
        LocalFix {
            timestamp_ns: (t_s * 1e9) as i64,
            x_m: x,
            y_m: y,
        }
    }

    /// A straight run at (3, -4) m/s, one report every 10 s: the fit is exact anywhere
    /// inside, nothing outside.
    #[test]
    fn a_straight_run_is_reproduced_exactly() {
        let mut track = ShipTrack::new(100, 60.0);
        for k in 0..10 {
            let t = 10.0 * k as f64;
            assert!(track.push(fix(t, 100.0 + 3.0 * t, 50.0 - 4.0 * t)));
        }
        assert!(!track.push(fix(90.0, 0.0, 0.0)), "not newer");
        for t in [0.0, 3.0, 45.5, 90.0] {
            let s = track.state_at((t * 1e9) as i64).unwrap();
            assert!((s.position_m[0] - (100.0 + 3.0 * t)).abs() < 1e-9, "{t}");
            assert!((s.position_m[1] - (50.0 - 4.0 * t)).abs() < 1e-9, "{t}");
            assert!((s.velocity_mps[0] - 3.0).abs() < 1e-12);
            assert!((s.velocity_mps[1] + 4.0).abs() < 1e-12);
        }
        assert!(track.state_at(-1).is_none());
        assert!(track.state_at(90_000_000_001).is_none());
    }

    /// Reports 70 s apart, beyond the 60 s gap: nothing in between.
    #[test]
    fn no_position_across_a_gap() {
        let mut track = ShipTrack::new(100, 60.0);
        for t in [0.0, 10.0, 80.0, 90.0] {
            track.push(fix(t, t, 0.0));
        }
        assert!(track.state_at(5_000_000_000).is_some());
        assert!(track.state_at(40_000_000_000).is_none());
        let s = track.state_at(85_000_000_000).unwrap();
        assert!((s.velocity_mps[0] - 1.0).abs() < 1e-12);
    }

    /// The range rate of a ship passing the array at 300 m, at 5 m/s East: -5 sin at the
    /// start, 0 abeam, against the hand value (x / r) v.
    #[test]
    fn range_rate_against_hand_values() {
        let s = ShipState {
            position_m: [-400.0, 300.0],
            velocity_mps: [5.0, 0.0],
        };
        assert!((s.range_rate_from([0.0, 0.0]) - (-400.0 / 500.0) * 5.0).abs() < 1e-12);
        let abeam = ShipState {
            position_m: [0.0, 300.0],
            ..s
        };
        assert!(abeam.range_rate_from([0.0, 0.0]).abs() < 1e-12);
    }

    /// Beyond its capacity the oldest fixes go, counted.
    #[test]
    fn the_track_is_bounded() {
        let mut track = ShipTrack::new(16, 60.0);
        for k in 0..40 {
            track.push(fix(k as f64, 0.0, 0.0));
        }
        assert_eq!((track.len(), track.dropped), (16, 24));
        assert_eq!(track.span_ns(), Some((24_000_000_000, 39_000_000_000)));
    }
}
