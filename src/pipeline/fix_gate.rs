//! GPS glitch rejection, for every source: a fix reaches the estimator only if it is
//! valid, in range, newer than the last accepted one and reachable from it at a ship's
//! speed (issue 3 item 6). Each refusal is counted by reason.

use serde::Serialize;

use crate::base::events;
use crate::base::fix::{Fix, LocalFix};
use crate::base::geo::EnuFrame;
use crate::base::gps_noise::GpsNoise;

/// The reference moves to the refused fixes (the accepted reference was the glitch, or the
/// ship really jumped, e.g. a GPS restarted elsewhere) only after at least this many fixes
/// in a row refused for speed, each reachable at a ship's speed from the one before it...
pub const REANCHOR_AFTER: u32 = 5;
/// ...and spanning at least this long (issue 11 item 6): a glitch of a few fixes, even one
/// consistent with itself (a receiver's position jump for 5 s), is never followed; a jump
/// that persists this long is the track. Judged by persistence and self-consistency
/// together: self-consistency alone is what a glitch that shifts every fix by the same
/// offset has, so it cannot tell a glitch from the track.
pub const REANCHOR_AFTER_NS: i64 = 30_000_000_000;
/// A fix stamped further than this ahead of the acquisition's newest frame is a GPS time
/// glitch (rejected as out of range): accepted, it would make every later fix "backwards".
pub const MAX_AHEAD_OF_FRAMES_NS: i64 = 3_600_000_000_000;

/// Why a fix was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FixRejection {
    /// A message the edge could not read (a layout_version the daemon does not know).
    Malformed,
    /// GGA quality 0.
    Quality,
    /// Latitude or longitude non-finite or out of range.
    Range,
    /// Not newer than the last accepted fix (older or the same time).
    Backwards,
    /// Implies a speed over `max_ship_speed_mps` since the last accepted fix.
    Speed,
}

/// Counts of [`FixFilter`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FixFilterStats {
    pub accepted: u64,
    pub malformed: u64,
    pub quality: u64,
    pub range: u64,
    pub backwards: u64,
    pub speed: u64,
    /// Times the reference moved to a fix after [`REANCHOR_AFTER`] speed refusals.
    pub reanchored: u64,
}

/// A fix as a local point.
#[derive(Debug, Clone, Copy)]
struct Point {
    timestamp_ns: i64,
    x_m: f64,
    y_m: f64,
}

impl Point {
    fn t_s(&self) -> f64 {
        self.timestamp_ns as f64 * 1e-9
    }

    /// Whether a ship at `max_speed_mps` reaches `later` from `self`, with the GPS noise
    /// of both fixes allowed for (`NOISE_SIGMAS` sigma of their difference): at 5 Hz and
    /// 5 m of noise the noise alone "moves" a fix at 35 m/s (1 sigma), so a bare speed
    /// test refused a third of such fixes and kept those whose noise agreed with the
    /// previous one.
    fn reaches(&self, later: &Point, max_speed_mps: f64, sigma_m: f64) -> bool {
        // i128: timestamps are data and may sit at the ends of i64.
        let dt_s = (i128::from(later.timestamp_ns) - i128::from(self.timestamp_ns)) as f64 * 1e-9;
        let distance = (later.x_m - self.x_m).hypot(later.y_m - self.y_m);
        distance <= max_speed_mps * dt_s + NOISE_SIGMAS * std::f64::consts::SQRT_2 * sigma_m
    }
}

/// Sigmas of GPS noise allowed between two fixes (Gaussian: once in 1.7 million).
const NOISE_SIGMAS: f64 = 5.0;

/// The filter: holds the last accepted fix.
#[derive(Debug, Clone)]
pub struct FixFilter {
    origin: EnuFrame,
    max_speed_mps: f64,
    /// The configured GPS sigma (`orientation.gps_sigma_m`), and the one the accepted
    /// fixes show: the larger is allowed for.
    gps_sigma_m: f64,
    noise: GpsNoise,
    last: Option<Point>,
    /// The current run of speed refusals, each reachable from the one before: its length,
    /// its first fix's time and its newest fix.
    refused_in_a_row: u32,
    run_start_ns: i64,
    last_refused: Option<Point>,
    /// UTC ns of the newest frame seen, once frames flow.
    frame_clock_ns: Option<i64>,
    stats: FixFilterStats,
}

impl FixFilter {
    /// Fixes are placed in the local frame of `origin` (the array's reference point).
    pub fn new(origin: EnuFrame, max_speed_mps: f64, gps_sigma_m: f64) -> Self {
        FixFilter {
            origin,
            max_speed_mps,
            gps_sigma_m,
            noise: GpsNoise::default(),
            last: None,
            refused_in_a_row: 0,
            run_start_ns: 0,
            last_refused: None,
            frame_clock_ns: None,
            stats: FixFilterStats::default(),
        }
    }

    /// The acquisition clock: the timestamp of an accepted frame.
    pub fn observe_frame_time(&mut self, timestamp_ns: i64) {
        self.frame_clock_ns = Some(
            self.frame_clock_ns
                .map_or(timestamp_ns, |t| t.max(timestamp_ns)),
        );
    }

    pub fn stats(&self) -> &FixFilterStats {
        &self.stats
    }

    /// The fix in the local frame if it passes; otherwise why not (counted).
    pub fn check(&mut self, fix: &Fix) -> Result<LocalFix, FixRejection> {
        let verdict = self.judge(fix);
        match verdict {
            Ok(_) => self.stats.accepted += 1,
            Err(FixRejection::Malformed) => self.stats.malformed += 1,
            Err(FixRejection::Quality) => self.stats.quality += 1,
            Err(FixRejection::Range) => self.stats.range += 1,
            Err(FixRejection::Backwards) => self.stats.backwards += 1,
            Err(FixRejection::Speed) => self.stats.speed += 1,
        }
        verdict
    }

    /// A fix message the edge could not read: counted, nothing else.
    pub fn refuse_malformed(&mut self) -> FixRejection {
        self.stats.malformed += 1;
        FixRejection::Malformed
    }

    fn judge(&mut self, fix: &Fix) -> Result<LocalFix, FixRejection> {
        if fix.quality == 0 {
            return Err(FixRejection::Quality);
        }
        let (lat, lon) = (fix.latitude_deg, fix.longitude_deg);
        if !(lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0) {
            return Err(FixRejection::Range);
        }
        if self
            .frame_clock_ns
            .is_some_and(|t| fix.timestamp_ns > t.saturating_add(MAX_AHEAD_OF_FRAMES_NS))
        {
            return Err(FixRejection::Range);
        }
        if self
            .last
            .is_some_and(|l| fix.timestamp_ns <= l.timestamp_ns)
        {
            return Err(FixRejection::Backwards);
        }
        let [x_m, y_m, _] = self.origin.to_enu(lat, lon, 0.0);
        if !(x_m.is_finite() && y_m.is_finite()) {
            return Err(FixRejection::Range);
        }
        let point = Point {
            timestamp_ns: fix.timestamp_ns,
            x_m,
            y_m,
        };
        if let Some(last) = self.last {
            let (v, sigma) = (self.max_speed_mps, self.noise.at_least(self.gps_sigma_m));
            if !last.reaches(&point, v, sigma) {
                let agrees_with_previous_refusal = self
                    .last_refused
                    .is_some_and(|r| r.reaches(&point, v, sigma));
                if agrees_with_previous_refusal {
                    self.refused_in_a_row += 1;
                } else {
                    self.refused_in_a_row = 1;
                    self.run_start_ns = point.timestamp_ns;
                }
                self.last_refused = Some(point);
                let span_ns = i128::from(point.timestamp_ns) - i128::from(self.run_start_ns);
                if !(self.refused_in_a_row >= REANCHOR_AFTER
                    && span_ns >= i128::from(REANCHOR_AFTER_NS))
                {
                    return Err(FixRejection::Speed);
                }
                self.stats.reanchored += 1;
                tracing::warn!(
                    event = events::FIX_REANCHORED,
                    refused = self.refused_in_a_row,
                    timestamp_ns = fix.timestamp_ns,
                    "GPS fixes consistently far from the last accepted one; following them"
                );
            }
        }
        self.last = Some(point);
        self.noise.observe(point.t_s(), x_m, y_m);
        self.refused_in_a_row = 0;
        self.last_refused = None;
        Ok(LocalFix {
            timestamp_ns: fix.timestamp_ns,
            x_m,
            y_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;
    const T0: i64 = 1_700_000_000 * S;
    const LAT: f64 = 54.6;
    const LON: f64 = 18.8;

    fn filter() -> FixFilter {
        FixFilter::new(EnuFrame::new(LAT, LON, 0.0), 30.0, 1.0)
    }

    /// A fix `north_m` north of the origin at T0 + `t_s` (1 deg of latitude is about
    /// 111.4 km here, so 1 m is 1 / 111_400 deg; the filter's own ENU decides).
    fn fix(t_s: f64, north_m: f64) -> Fix {
        Fix {
            quality: 1,
            timestamp_ns: T0 + (t_s * 1e9) as i64,
            latitude_deg: LAT + north_m / 111_400.0,
            longitude_deg: LON,
            hdop: f32::NAN,
            source_id: 0,
        }
    }

    #[test]
    fn each_reason_is_refused_and_counted() {
        let mut f = filter();
        let first = f.check(&fix(0.0, 0.0)).unwrap();
        assert_eq!(first.timestamp_ns, T0);
        assert!(first.x_m.abs() < 1e-6 && first.y_m.abs() < 1e-6);
        // 10 m in 1 s: fine, and placed about 10 m north.
        let second = f.check(&fix(1.0, 10.0)).unwrap();
        assert!((second.y_m - 10.0).abs() < 0.05, "{}", second.y_m);
        assert_eq!(
            f.check(&Fix {
                quality: 0,
                ..fix(2.0, 20.0)
            }),
            Err(FixRejection::Quality)
        );
        assert_eq!(
            f.check(&Fix {
                latitude_deg: 95.0,
                ..fix(2.0, 20.0)
            }),
            Err(FixRejection::Range)
        );
        assert_eq!(
            f.check(&Fix {
                longitude_deg: f64::NAN,
                ..fix(2.0, 20.0)
            }),
            Err(FixRejection::Range)
        );
        // An unreadable message (an unknown layout_version, judged at the edge).
        assert_eq!(f.refuse_malformed(), FixRejection::Malformed);
        // Older and same-time fixes.
        assert_eq!(f.check(&fix(0.5, 5.0)), Err(FixRejection::Backwards));
        assert_eq!(f.check(&fix(1.0, 10.0)), Err(FixRejection::Backwards));
        // 100 m in 1 s from the last accepted (10 m at 1 s).
        assert_eq!(f.check(&fix(2.0, 110.0)), Err(FixRejection::Speed));
        // The track goes on: 20 m at 2 s is 10 m/s from the last accepted fix.
        f.check(&fix(2.0, 20.0)).unwrap();
        assert_eq!(
            *f.stats(),
            FixFilterStats {
                accepted: 3,
                malformed: 1,
                quality: 1,
                range: 2,
                backwards: 2,
                speed: 1,
                reanchored: 0,
            }
        );
    }

    #[test]
    fn speed_is_judged_against_the_threshold_and_the_gps_noise() {
        // 30 m/s and 1 m of GPS noise configured: 5 sqrt(2) sigma = 7.07 m of noise
        // allowed between two fixes. 36.5 m in 1 s passes, 37.5 m does not (ENU vs. the
        // 111.4 km per degree approximation differ by < 0.2 %).
        let mut f = filter();
        f.check(&fix(0.0, 0.0)).unwrap();
        f.check(&fix(1.0, 36.5)).unwrap();
        assert_eq!(f.check(&fix(2.0, 36.5 + 37.5)), Err(FixRejection::Speed));
        // 2 s later the same 37.5 m is within 60 m + 7.07 m.
        f.check(&fix(3.0, 36.5 + 37.5)).unwrap();
    }

    #[test]
    fn noisy_fixes_at_a_high_rate_are_kept_and_a_glitch_is_not() {
        // A ship at 7 m/s with 5 m of GPS noise at 5 Hz, the config saying 1 m: the noise
        // alone implies 35 m/s (1 sigma) between fixes. Measured from the fixes, the
        // noise is allowed for: none refused (a bare 30 m/s test refused about a third).
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut f = filter();
        let mut refused = 0;
        for k in 0..600 {
            let t = 0.2 * f64::from(k);
            let (e, n): (f64, f64) = (
                StandardNormal.sample(&mut rng),
                StandardNormal.sample(&mut rng),
            );
            let mut noisy = fix(t, 7.0 * t + 5.0 * n);
            noisy.longitude_deg += 5.0 * e / (111_400.0 * LAT.to_radians().cos());
            if f.check(&noisy).is_err() {
                refused += 1;
            }
        }
        // Measured 2 of 600 (before the noise is measured; a bare 30 m/s test: 264).
        assert!(refused <= 6, "{refused} of 600 refused");
        // A 400 m jump is still a glitch.
        assert_eq!(
            f.check(&fix(120.2, 7.0 * 120.2 + 400.0)),
            Err(FixRejection::Speed)
        );
    }

    #[test]
    fn a_glitched_reference_is_left_after_consistent_refusals() {
        let mut f = filter();
        // The first fix is a glitch 5 km away; the real track starts at 0 m, 10 m/s, one
        // fix a second: refused until the run spans REANCHOR_AFTER_NS.
        f.check(&fix(0.0, 5000.0)).unwrap();
        let n = (REANCHOR_AFTER_NS / S) as u32 + 1;
        for i in 1..n {
            assert_eq!(
                f.check(&fix(i as f64, 10.0 * i as f64)),
                Err(FixRejection::Speed),
                "{i}"
            );
        }
        let n = n as f64;
        let back = f.check(&fix(n, 10.0 * n)).unwrap();
        // ENU against the 111.4 km a degree of `fix`: < 0.2 %.
        assert!(
            (back.y_m - 10.0 * n).abs() < 0.002 * 10.0 * n,
            "{}",
            back.y_m
        );
        f.check(&fix(n + 1.0, 10.0 * (n + 1.0))).unwrap();
        assert_eq!(f.stats().reanchored, 1);
        assert_eq!(f.stats().speed, n as u64 - 1);

        // Scattered glitches never agree with each other: no re-anchoring on them.
        let mut g = filter();
        g.check(&fix(0.0, 0.0)).unwrap();
        for i in 1..100 {
            let glitch = if i % 2 == 0 { 3000.0 } else { -3000.0 };
            assert_eq!(g.check(&fix(i as f64, glitch)), Err(FixRejection::Speed));
        }
        assert_eq!(g.stats().reanchored, 0);
    }

    /// Issue 11 item 6: a short run of jumped fixes that agree with each other (the whole
    /// track shifted 10 km or 900 m for 3, 5 or 20 fixes at 1 Hz) is refused whole and
    /// never re-anchored onto (before, the 5th of 5 was accepted and the track after it
    /// refused); the true track is accepted again at once after it.
    #[test]
    fn a_short_consistent_jump_is_refused_whole() {
        for (count, jump_m) in [(3, 10_000.0), (5, 10_000.0), (5, 900.0), (20, 10_000.0)] {
            let mut f = filter();
            for i in 0..10 {
                f.check(&fix(i as f64, 10.0 * i as f64)).unwrap();
            }
            for i in 10..10 + count {
                let t = i as f64;
                assert_eq!(
                    f.check(&fix(t, 10.0 * t + jump_m)),
                    Err(FixRejection::Speed),
                    "{count} fixes moved {jump_m} m: fix {i}"
                );
            }
            for i in 10 + count..60 {
                let t = i as f64;
                assert!(f.check(&fix(t, 10.0 * t)).is_ok(), "{count}/{jump_m}: {i}");
            }
            let s = f.stats();
            assert_eq!(
                (s.speed, s.reanchored, s.accepted),
                (count as u64, 0, 60 - count as u64),
                "{count} fixes moved {jump_m} m"
            );
        }
    }

    #[test]
    fn a_fix_far_ahead_of_the_frames_is_out_of_range_and_does_not_block_the_track() {
        let mut f = filter();
        f.observe_frame_time(T0);
        assert!(f.check(&fix(0.0, 500.0)).is_ok());
        // 31 years ahead of the acquisition: a GPS time glitch.
        let mut glitch = fix(0.0, 500.0);
        glitch.timestamp_ns = T0 + 31 * 365 * 86_400 * S;
        assert_eq!(f.check(&glitch).unwrap_err(), FixRejection::Range);
        for k in 1..20 {
            f.observe_frame_time(T0 + k * S);
            assert!(
                f.check(&fix(k as f64, 500.0 + 5.0 * k as f64)).is_ok(),
                "fix {k}"
            );
        }
        assert_eq!(
            (f.stats().accepted, f.stats().range, f.stats().backwards),
            (20, 1, 0)
        );
        // Timestamps at the ends of i64 do not overflow: 11 km in 292 years is slow, and
        // 11 km in 1 ns after that is not.
        let mut g = filter();
        let mut early = fix(0.0, 0.0);
        early.timestamp_ns = i64::MIN;
        assert!(g.check(&early).is_ok());
        assert!(g.check(&fix(0.0, 11_000.0)).is_ok());
        let mut next = fix(0.0, 0.0);
        next.timestamp_ns = T0 + 1;
        assert_eq!(g.check(&next).unwrap_err(), FixRejection::Speed);
    }
}
