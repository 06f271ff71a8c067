//! What MUSIC reports from a remembered covariance while the source moves.
//!
//! R_t = lambda R_(t-1) + (1 - lambda) Rhat_t holds the directions of several updates, each
//! weighted by lambda^age and by its update's tonal power. Its principal eigenvector is
//! not the steering vector of their weighted mean: over a 2 s update a ship at 1 km moves
//! xi by ~0.013, the weights are one-sided in time, and the beam's quartic term turns that
//! skew into a shift of the peak towards the newest update (measured 4e-4 in xi on the
//! default pass, which the lag absorbs as 0.3 s and alpha as 0.15 deg). The signal part of
//! the smoothed covariance is sum_p w_p a(x_p) a(x_p)^H (forward-backward averaging and
//! spatial smoothing leave a plane wave's a a^H as it is), whose principal eigenvector is
//! sum_p c_p a(x_p) with c from the small Gram matrix G_pq = sqrt(w_p w_q) D(x_p - x_q),
//! D the beam's real Dirichlet kernel; the peak is the x maximising |sum_p c_p D(x - x_p)|.
//! Noise (a multiple of I) does not move the eigenvectors.

/// Points per update: two-point Gauss in time over the update window, which holds
/// snapshots spread uniformly over it (within 2e-5 of sixteen points on the default pass).
pub const POINTS_PER_UPDATE: usize = 2;
/// Updates of memory modelled: lambda^age below this is left out.
const SMALLEST_WEIGHT: f64 = 1e-4;
/// Most updates held (lambda up to 0.63 at SMALLEST_WEIGHT; larger ones are cut here).
pub const MAX_UPDATES: usize = 20;
/// Most points one peak takes.
pub const MAX_POINTS: usize = 64;
/// Power iterations for the principal eigenvector: G is nearly rank one (second
/// eigenvalue ~2% of the first), each iteration gains that factor.
const POWER_ITERATIONS: usize = 8;
/// Newton steps on the peak, and the step of its numerical derivatives in xi.
const NEWTON_STEPS: usize = 4;
const H: f64 = 1e-5;

/// Offsets of the two-point Gauss rule on a window of length `update_s` about its centre.
pub fn point_offsets(update_s: f64) -> [f64; POINTS_PER_UPDATE] {
    let h = update_s / (2.0 * 3f64.sqrt());
    [-h, h]
}

/// The MUSIC peak of a remembered covariance of one frequency. Fixed buffers: no
/// allocation per call.
#[derive(Debug, Clone)]
pub struct MemoryModel {
    /// kappa / 2 = pi f d / c: D's argument per unit xi.
    half_kappa: f64,
    /// Sensors of the smoothed subarray.
    size: f64,
    x: [f64; MAX_POINTS],
    w: [f64; MAX_POINTS],
    gram: [f64; MAX_POINTS * MAX_POINTS],
    v: [f64; MAX_POINTS],
    next: [f64; MAX_POINTS],
}

impl MemoryModel {
    pub fn new(frequency_hz: f64, spacing_m: f64, sound_speed_mps: f64, size: usize) -> Self {
        MemoryModel {
            half_kappa: std::f64::consts::PI * frequency_hz * spacing_m / sound_speed_mps,
            size: size as f64,
            x: [0.0; MAX_POINTS],
            w: [0.0; MAX_POINTS],
            gram: [0.0; MAX_POINTS * MAX_POINTS],
            v: [0.0; MAX_POINTS],
            next: [0.0; MAX_POINTS],
        }
    }

    /// Updates of memory that carry weight above `SMALLEST_WEIGHT` (at least 1).
    pub fn depth(lambda: f64) -> usize {
        if lambda <= 0.0 {
            return 1;
        }
        let k = (SMALLEST_WEIGHT.ln() / lambda.ln()).ceil().max(0.0) as usize + 1;
        k.min(MAX_UPDATES)
    }

    /// The real array factor sum_k exp(i k kappa dx) of the smoothed subarray with its
    /// phase centre in the middle.
    fn dirichlet(&self, dx: f64) -> f64 {
        let y = self.half_kappa * dx;
        let s = y.sin();
        if s.abs() < 1e-9 {
            // sin(M y) / sin(y) near y = 0 (the only zero of sin y within the beam).
            let m = self.size;
            return m * (1.0 - (m * m - 1.0) * y * y / 6.0);
        }
        (self.size * y).sin() / s
    }

    fn response(&self, c: &[f64], x: f64) -> f64 {
        let mut g = 0.0;
        for (cp, xp) in c.iter().zip(&self.x) {
            g += cp * self.dirichlet(x - xp);
        }
        g.abs()
    }

    /// The bearing MUSIC reports from sum_p w_p a(x_p) a(x_p)^H, for the points `x` with
    /// weights `w` (>= 0, not all 0; at most `MAX_POINTS`). Starts at
    /// the weighted mean and returns it if the peak cannot be followed.
    pub fn peak(&mut self, x: &[f64], w: &[f64]) -> f64 {
        let n = x.len().min(w.len()).min(MAX_POINTS);
        let total: f64 = w[..n].iter().sum();
        if n == 0 || !(total > 0.0) {
            return f64::NAN;
        }
        let mean = x[..n].iter().zip(&w[..n]).map(|(x, w)| x * w).sum::<f64>() / total;
        for p in 0..n {
            self.x[p] = x[p];
            self.w[p] = (w[p] / total).sqrt();
        }
        for p in 0..n {
            for q in p..n {
                let g = self.w[p] * self.w[q] * self.dirichlet(self.x[p] - self.x[q]);
                self.gram[p * n + q] = g;
                self.gram[q * n + p] = g;
            }
        }
        self.v[..n].copy_from_slice(&self.w[..n]);
        for _ in 0..POWER_ITERATIONS {
            let mut norm = 0.0;
            for p in 0..n {
                let row = &self.gram[p * n..(p + 1) * n];
                let s: f64 = row.iter().zip(&self.v[..n]).map(|(g, v)| g * v).sum();
                self.next[p] = s;
                norm += s * s;
            }
            let norm = norm.sqrt();
            if !(norm > 0.0) {
                return mean;
            }
            for p in 0..n {
                self.v[p] = self.next[p] / norm;
            }
        }
        // c_p = sqrt(w_p) v_p, into `next`.
        for p in 0..n {
            self.next[p] = self.w[p] * self.v[p];
        }
        let c = &self.next[..n];
        let mut at = mean;
        for _ in 0..NEWTON_STEPS {
            let (lo, mid, hi) = (
                self.response(c, at - H),
                self.response(c, at),
                self.response(c, at + H),
            );
            let d1 = (hi - lo) / (2.0 * H);
            let d2 = (hi - 2.0 * mid + lo) / (H * H);
            if !(d2 < 0.0) {
                return mean;
            }
            let step = -d1 / d2;
            at += step;
            if step.abs() < 1e-10 {
                break;
            }
        }
        if at.is_finite() && (at - mean).abs() < 0.05 {
            at
        } else {
            mean
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dsp::music::MusicScanner;
    use crate::dsp::C64;
    use nalgebra::DMatrix;

    /// The covariance the chain would hold, built explicitly (23 sensors, forward-backward,
    /// smoothing of rank 5, the remembering factor over updates), then the crate's own
    /// MUSIC scanner on it: the reference for `peak`.
    fn chain_bearing(f: f64, updates: &[(f64, [f64; 2])], lambda: f64) -> f64 {
        let (m, l) = (23usize, 5usize);
        let kappa = 2.0 * std::f64::consts::PI * f * 1.0 / 1480.0;
        let mut r = DMatrix::<C64>::zeros(m, m);
        for (k, (power, xs)) in updates.iter().enumerate() {
            let mut rhat = DMatrix::<C64>::zeros(m, m);
            for &x in xs {
                let a: Vec<C64> = (0..m)
                    .map(|s| C64::from_polar(power.sqrt(), kappa * x * s as f64))
                    .collect();
                for i in 0..m {
                    for j in 0..m {
                        rhat[(i, j)] += a[i] * a[j].conj() / xs.len() as f64;
                    }
                }
            }
            r = if k == 0 {
                rhat
            } else {
                r * C64::from(lambda) + rhat * C64::from(1.0 - lambda)
            };
        }
        // A little white noise: the MUSIC stage needs noise eigenvalues > 0.
        for i in 0..m {
            r[(i, i)] += C64::from(1e-3);
        }
        let k = m - l + 1;
        let mut smoothed = DMatrix::<C64>::zeros(k, k);
        crate::dsp::covariance::spatial_smoothing(&r, l, true, &mut smoothed).unwrap();
        let mut scanner = MusicScanner::new(k, 1, f, 1.0, 1480.0, 0.002, 1e-9).unwrap();
        scanner.estimate(&smoothed).unwrap().xi
    }

    #[test]
    fn the_peak_matches_music_on_the_explicit_remembered_covariance() {
        let lambda = 0.4;
        let offsets = point_offsets(2.0);
        for (f, rate, curvature) in [
            (444.0, -0.0065, 0.0),
            (702.0, 0.004, 2e-5),
            (666.0, 0.012, -1e-4),
        ] {
            // Eight updates, oldest first, of a bearing moving by `rate` per second, with
            // powers that vary by 30%.
            let xi_at = |t: f64| 0.3 + rate * t + curvature * t * t;
            let updates: Vec<(f64, [f64; 2])> = (0..8)
                .map(|k| {
                    let t = 2.0 * k as f64;
                    (
                        1.0 + 0.3 * (k as f64 * 0.7).sin(),
                        offsets.map(|o| xi_at(t + o)),
                    )
                })
                .collect();
            let reference = chain_bearing(f, &updates, lambda);
            // The weights as the estimator forms them, newest first.
            let (mut x, mut w) = (Vec::new(), Vec::new());
            for (age, (power, xs)) in updates.iter().rev().enumerate() {
                let memory = if age == updates.len() - 1 {
                    lambda.powi(age as i32)
                } else {
                    (1.0 - lambda) * lambda.powi(age as i32)
                };
                for &xp in xs {
                    x.push(xp);
                    w.push(memory * power / 2.0);
                }
            }
            let mut model = MemoryModel::new(f, 1.0, 1480.0, 19);
            let peak = model.peak(&x, &w);
            let mean = x.iter().zip(&w).map(|(x, w)| x * w).sum::<f64>() / w.iter().sum::<f64>();
            eprintln!("{f} Hz: chain {reference:.7} model {peak:.7} mean {mean:.7}");
            assert!((peak - reference).abs() < 3e-6, "{peak} vs {reference}");
            // The shift is real: the weighted mean is off by far more.
            assert!((mean - reference).abs() > 20.0 * (peak - reference).abs());
        }
    }

    #[test]
    fn a_still_source_peaks_where_it_is() {
        let mut model = MemoryModel::new(666.0, 1.0, 1480.0, 19);
        assert!((model.peak(&[0.25; 6], &[0.3, 0.2, 0.1, 0.1, 0.05, 0.01]) - 0.25).abs() < 1e-9);
        assert!(model.peak(&[], &[]).is_nan());
        assert_eq!(MemoryModel::depth(0.0), 1);
        assert_eq!(MemoryModel::depth(0.4), 12);
    }
}
