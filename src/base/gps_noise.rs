//! The GPS position noise as the fixes themselves show it: each fix against the chord of
//! its neighbours. For white noise of sigma on East and on North, the middle fix of three
//! (times t0 < t1 < t2) deviates from the chord of the outer two by sigma^2 (1 + a^2 +
//! b^2) per axis, a = (t2 - t1) / (t2 - t0), b = (t1 - t0) / (t2 - t0); the ship's own
//! acceleration adds a dt^2 / 4 or so (centimetres at 1 Hz), and a glitch or a sharp turn
//! one large value, which the median ignores. The receivers' data sheets and the config's
//! `gps_sigma_m` are a guess; the track is a measurement.

/// Normalised squared deviations held (the median is over the newest of them).
const HELD: usize = 64;
/// Fewest deviations for an estimate.
const MIN_FOR_ESTIMATE: usize = 16;
/// The median of chi-square with one degree of freedom: median(z^2) for z ~ N(0, 1).
const CHI2_1_MEDIAN: f64 = 0.454_936_423_119_572_7;

/// A running, robust estimate of the GPS noise's sigma per axis, metres. Allocation-free
/// after construction.
#[derive(Debug, Clone)]
pub struct GpsNoise {
    /// The last two fixes (t s, x m, y m).
    previous: [Option<(f64, f64, f64)>; 2],
    /// Ring of deviation^2 / (1 + a^2 + b^2), one per axis and fix.
    ring: [f64; 2 * HELD],
    len: usize,
    next: usize,
    scratch: [f64; 2 * HELD],
}

impl Default for GpsNoise {
    fn default() -> Self {
        GpsNoise {
            previous: [None, None],
            ring: [0.0; 2 * HELD],
            len: 0,
            next: 0,
            scratch: [0.0; 2 * HELD],
        }
    }
}

impl GpsNoise {
    /// A fix that was accepted, in time order (seconds, metres East and North).
    pub fn observe(&mut self, t: f64, x: f64, y: f64) {
        if let [Some((t0, x0, y0)), Some((t1, x1, y1))] = self.previous {
            let span = t - t0;
            if span > 0.0 && t1 > t0 && t > t1 {
                let (a, b) = ((t - t1) / span, (t1 - t0) / span);
                let norm = 1.0 + a * a + b * b;
                for d in [x1 - (a * x0 + b * x), y1 - (a * y0 + b * y)] {
                    if d.is_finite() {
                        self.ring[self.next] = d * d / norm;
                        self.next = (self.next + 1) % self.ring.len();
                        self.len = (self.len + 1).min(self.ring.len());
                    }
                }
            }
        }
        self.previous = [self.previous[1], Some((t, x, y))];
    }

    /// The estimate, metres (None before `MIN_FOR_ESTIMATE` deviations).
    pub fn sigma_m(&mut self) -> Option<f64> {
        if self.len < MIN_FOR_ESTIMATE {
            return None;
        }
        let s = &mut self.scratch[..self.len];
        s.copy_from_slice(&self.ring[..self.len]);
        let mid = self.len / 2;
        s.select_nth_unstable_by(mid, f64::total_cmp);
        Some((s[mid] / CHI2_1_MEDIAN).sqrt())
    }

    /// The larger of the configured sigma and the measured one.
    pub fn at_least(&mut self, configured_m: f64) -> f64 {
        self.sigma_m().map_or(configured_m, |s| s.max(configured_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_distr::StandardNormal;

    /// A ship at 7 m/s on a curve, fixes at uneven times with white noise of `sigma`, and
    /// 3% glitches of 40 m.
    fn measured(sigma: f64, seed: u64) -> f64 {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut noise = GpsNoise::default();
        let mut t = 0.0;
        for _ in 0..200 {
            t += 0.2 + 0.6 * rng.random::<f64>();
            let (mut x, mut y) = (300.0 * (t / 60.0).sin(), 7.0 * t);
            let ex: f64 = rng.sample(StandardNormal);
            let ey: f64 = rng.sample(StandardNormal);
            x += sigma * ex;
            y += sigma * ey;
            if rng.random::<f64>() < 0.03 {
                x += 40.0;
            }
            noise.observe(t, x, y);
        }
        noise.sigma_m().expect("enough fixes")
    }

    #[test]
    fn the_measured_sigma_is_the_simulated_one() {
        for (sigma, seed) in [(0.5, 1), (1.0, 2), (5.0, 3)] {
            let s = measured(sigma, seed);
            // Measured 0.573, 0.951 and 5.45 m (the median of 128 values scatters by about
            // 10%); without the chord's 1 + a^2 + b^2 they would be 22% larger, with a mean
            // in place of the median the glitches would dominate.
            assert!((s / sigma - 1.0).abs() < 0.2, "{sigma} m measured as {s}");
        }
        let mut n = GpsNoise::default();
        // Seven fixes: 2 x 5 deviations, too few.
        for k in 0..7 {
            n.observe(f64::from(k), 0.0, 0.0);
        }
        assert_eq!(n.sigma_m(), None);
        assert_eq!(n.at_least(1.0), 1.0);
        for k in 7..20 {
            n.observe(f64::from(k), 7.0 * f64::from(k), 0.0);
        }
        // A straight, steady track: no noise, and the configured sigma stands.
        assert!(n.sigma_m().unwrap() < 1e-9);
        assert_eq!(n.at_least(1.0), 1.0);
    }
}
