//! The paper's closed-form fit for one (lag, eta) cell, eqs. (8)-(13).
//!
//! With p = [u xi + v tau, v xi - u tau] a unit vector (xi^2 + tau^2 = 1), eq. (7) expands to
//!   delta_i^2 = |r_i - r_i p_i|^2 = 2 r_i^2 - 2 r_i (x_i p_x + y_i p_y)
//!             = 2 r_i^2 - 2 u r_i (x_i xi_i - y_i tau_i) - 2 v r_i (y_i xi_i + x_i tau_i),
//! so the mean over the pairs is 2R - 2Au - 2Bv (eq. 8) with the sums kept here; its minimum
//! on the unit circle is n = [A, B] / C, C = sqrt(A^2 + B^2) (eq. 10).

pub use crate::orientation::estimate::orientation_deg;

/// Running sums of one cell: everything eqs. (9)-(13) need, updated in O(1) per pair.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CellSums {
    /// K: pairs included in the cell.
    pub pairs: u64,
    /// Pairs left out of the cell because |xi / eta| > 1.
    pub excluded: u64,
    /// sum r_i^2.
    pub sum_r2: f64,
    /// sum r_i (x_i xi'_i - y_i tau_i).
    pub sum_a: f64,
    /// sum r_i (y_i xi'_i + x_i tau_i).
    pub sum_b: f64,
}

/// One pair as a surface row sees it: the same for every eta column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RowPair {
    pub x: f64,
    pub y: f64,
    pub xi: f64,
    pub eps: f64,
    /// hypot(x, y), its square and reciprocal.
    pub r: f64,
    pub r2: f64,
    pub inv_r: f64,
}

impl RowPair {
    pub fn new(x: f64, y: f64, xi: f64, eps: f64) -> Self {
        let r = x.hypot(y);
        RowPair {
            x,
            y,
            xi,
            eps,
            r,
            r2: r * r,
            inv_r: 1.0 / r,
        }
    }
}

/// The fit of one cell (eqs. 9-13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSolution {
    pub pairs: u64,
    /// R = mean r^2, m^2.
    pub r: f64,
    /// A, B of eq. (9), m^2.
    pub a: f64,
    pub b: f64,
    /// C = sqrt(A^2 + B^2).
    pub c: f64,
    /// u0 = A / C = sin(alpha), v0 = B / C = cos(alpha).
    pub u: f64,
    pub v: f64,
    /// alpha, degrees clockwise from North in (-180, 180].
    pub orientation_deg: f64,
    /// Delta = sqrt(2 (1 - C / R)) (eq. 13): the r^2-weighted rms chord between q_i and p_i.
    pub delta: f64,
    /// The angle of that chord, 2 asin(Delta / 2), degrees.
    pub delta_deg: f64,
}

impl CellSums {
    /// Adds one pair: fix at (x, y), bearing already divided by eta (|xi_prime| <= 1) and the
    /// side eps (+1 right of n, -1 left).
    pub fn add(&mut self, x: f64, y: f64, xi_prime: f64, eps: f64) {
        self.add_with_range(x, y, x.hypot(y), xi_prime, eps);
    }

    /// [`add`](Self::add) with r = hypot(x, y) already computed (a surface row adds one pair
    /// to every eta cell: the range is the same for all).
    fn add_with_range(&mut self, x: f64, y: f64, r: f64, xi_prime: f64, eps: f64) {
        // |xi_prime| <= 1 is the caller's job; the max only guards rounding at exactly 1.
        let tau = eps * (1.0 - xi_prime * xi_prime).max(0.0).sqrt();
        self.pairs += 1;
        self.sum_r2 += r * r;
        self.sum_a += r * (x * xi_prime - y * tau);
        self.sum_b += r * (y * xi_prime + x * tau);
    }

    /// Adds one pair at elevation factor `eta`, or counts it as excluded when |xi / eta| > 1
    /// (no clamping: such a bearing cannot be a horizontal direction at this eta).
    pub fn add_at_eta(&mut self, x: f64, y: f64, xi: f64, eta: f64, eps: f64) {
        self.add_at_eta_from(x, y, xi, eta, eps, 0.0);
    }

    /// As [`add_at_eta`](Self::add_at_eta) for a bearing measured at the point
    /// `bearing_origin_m` along n from the origin (the subarray centre): xi / eta is first
    /// referred to the origin with the fix's range. A fix too close to the array for that
    /// (the measured direction cannot reach it) is counted as excluded.
    pub fn add_at_eta_from(
        &mut self,
        x: f64,
        y: f64,
        xi: f64,
        eta: f64,
        eps: f64,
        bearing_origin_m: f64,
    ) {
        let xi_prime = xi / eta;
        if xi_prime.abs() > 1.0 {
            self.excluded += 1;
            return;
        }
        match refer_to_origin(xi_prime, x.hypot(y), bearing_origin_m) {
            Some(xi_origin) => self.add(x, y, xi_origin, eps),
            None => self.excluded += 1,
        }
    }

    /// [`add_at_eta_from`](Self::add_at_eta_from) for a surface row: the pair's geometry
    /// is computed once for the row and `inv_eta` = 1 / eta per column.
    pub(crate) fn add_row_pair(&mut self, pair: &RowPair, inv_eta: f64, bearing_origin_m: f64) {
        let xi_prime = pair.xi * inv_eta;
        if xi_prime.abs() > 1.0 {
            self.excluded += 1;
            return;
        }
        let xi_origin = if bearing_origin_m == 0.0 {
            xi_prime
        } else {
            // refer_to_origin with the row's range and its reciprocal.
            let s = bearing_origin_m;
            let disc = pair.r2 - s * s * (1.0 - xi_prime * xi_prime);
            if !(disc >= 0.0 && pair.r > 0.0) {
                self.excluded += 1;
                return;
            }
            let q = -s * xi_prime + disc.sqrt();
            if q < 0.0 {
                self.excluded += 1;
                return;
            }
            ((s + q * xi_prime) * pair.inv_r).clamp(-1.0, 1.0)
        };
        self.add_with_range(pair.x, pair.y, pair.r, xi_origin, pair.eps);
    }

    /// C^2 / R^2 = (1 - Delta^2 / 2)^2 without the divisions by K (they cancel), the
    /// square root or the angles: the best cell of a surface is the one where this is
    /// largest. None where [`solve`](Self::solve) gives none.
    pub fn fit_quality(&self) -> Option<f64> {
        let c2 = self.sum_a * self.sum_a + self.sum_b * self.sum_b;
        if self.pairs == 0 || !(self.sum_r2 > 0.0 && c2 > 0.0) {
            return None;
        }
        Some(c2 / (self.sum_r2 * self.sum_r2))
    }

    /// The fit, or None without pairs or when the sums give no direction (R = 0 or C = 0).
    pub fn solve(&self) -> Option<CellSolution> {
        if self.pairs == 0 {
            return None;
        }
        let k = self.pairs as f64;
        let r = self.sum_r2 / k;
        let a = self.sum_a / k;
        let b = self.sum_b / k;
        let c = a.hypot(b);
        if !(r > 0.0 && c > 0.0) {
            return None;
        }
        let (u, v) = (a / c, b / c);
        // C <= R holds exactly (Cauchy-Schwarz); rounding can make 1 - C/R a hair negative.
        let delta = (2.0 * (1.0 - c / r)).max(0.0).sqrt();
        Some(CellSolution {
            pairs: self.pairs,
            r,
            a,
            b,
            c,
            u,
            v,
            orientation_deg: orientation_deg(u, v),
            delta,
            delta_deg: chord_to_deg(delta),
        })
    }
}

/// The horizontal bearing (cosine from n) of a target at range `range_m` from the origin,
/// given its bearing `xi_c` seen from the point C at `s_m` along n. With q = |CT|, the
/// triangle O-C-T gives OT = s n + q e_c, so range^2 = s^2 + q^2 + 2 s q xi_c, hence
/// q = -s xi_c + sqrt(range^2 - s^2 (1 - xi_c^2)) and xi_o = n.OT / range = (s + q xi_c) /
/// range. None when no such q >= 0 exists (the target inside the offset).
pub fn refer_to_origin(xi_c: f64, range_m: f64, s_m: f64) -> Option<f64> {
    if s_m == 0.0 {
        return Some(xi_c);
    }
    let disc = range_m * range_m - s_m * s_m * (1.0 - xi_c * xi_c);
    if !(disc >= 0.0 && range_m > 0.0) {
        return None;
    }
    let q = -s_m * xi_c + disc.sqrt();
    if q < 0.0 {
        return None;
    }
    Some(((s_m + q * xi_c) / range_m).clamp(-1.0, 1.0))
}

/// Angle in degrees of a chord of length `chord` between two unit vectors.
pub fn chord_to_deg(chord: f64) -> f64 {
    2.0 * (chord / 2.0).min(1.0).asin().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::angle::wrap_deg;
    use proptest::prelude::*;

    /// Mean of eq. (7) computed directly from p (eq. 5) and r, at orientation alpha (rad).
    fn mean_delta2(pairs: &[(f64, f64, f64, f64)], alpha: f64) -> f64 {
        let (u, v) = alpha.sin_cos();
        let mut s = 0.0;
        for &(x, y, xi, eps) in pairs {
            let tau = eps * (1.0 - xi * xi).sqrt();
            let (px, py) = (u * xi + v * tau, v * xi - u * tau);
            let r = x.hypot(y);
            s += (x - px * r).powi(2) + (y - py * r).powi(2);
        }
        s / pairs.len() as f64
    }

    /// d/dalpha of `mean_delta2`, again directly from eq. (7): with dp/dalpha =
    /// [v xi - u tau, -u xi - v tau], d delta^2 = -2 r (r_vec - r p) . dp.
    fn mean_delta2_slope(pairs: &[(f64, f64, f64, f64)], alpha: f64) -> f64 {
        let (u, v) = alpha.sin_cos();
        let mut s = 0.0;
        for &(x, y, xi, eps) in pairs {
            let tau = eps * (1.0 - xi * xi).sqrt();
            let (px, py) = (u * xi + v * tau, v * xi - u * tau);
            let (dpx, dpy) = (v * xi - u * tau, -u * xi - v * tau);
            let r = x.hypot(y);
            s += -2.0 * r * ((x - px * r) * dpx + (y - py * r) * dpy);
        }
        s / pairs.len() as f64
    }

    /// Brute force: a 0.1-degree grid over the circle, then bisection of the slope to the
    /// last bit inside the bracket around the best grid point.
    fn brute_force_alpha(pairs: &[(f64, f64, f64, f64)]) -> f64 {
        let step = 0.1f64.to_radians();
        let best = (0..3600)
            .map(|i| -std::f64::consts::PI + i as f64 * step)
            .min_by(|a, b| mean_delta2(pairs, *a).total_cmp(&mean_delta2(pairs, *b)))
            .unwrap();
        let (mut lo, mut hi) = (best - step, best + step);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if mean_delta2_slope(pairs, mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    fn pair_strategy() -> impl Strategy<Value = (f64, f64, f64, f64)> {
        (
            -5000.0..5000.0f64,
            -5000.0..5000.0f64,
            -1.0..1.0f64,
            prop::bool::ANY,
        )
            .prop_map(|(x, y, xi, right)| (x, y, xi, if right { 1.0 } else { -1.0 }))
    }

    proptest! {
        #[test]
        fn closed_form_equals_brute_force_minimum(
            pairs in prop::collection::vec(pair_strategy(), 2..30)
        ) {
            let mut sums = CellSums::default();
            for &(x, y, xi, eps) in &pairs {
                sums.add(x, y, xi, eps);
            }
            let sol = sums.solve().unwrap();
            // A nearly flat error curve has no well-defined minimum to compare.
            prop_assume!(sol.c / sol.r > 1e-3);
            let alpha = brute_force_alpha(&pairs);
            let closed = sol.u.atan2(sol.v);
            let diff = (closed - alpha + std::f64::consts::PI)
                .rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
            prop_assert!(diff.abs() < 1e-9, "closed {closed} brute {alpha}");
            // The minimum value (eq. 11) and Delta (eq. 13) against the direct error.
            let min = mean_delta2(&pairs, alpha);
            prop_assert!((2.0 * (sol.r - sol.c) - min).abs() <= 1e-9 * sol.r);
            let delta = (min / sol.r).max(0.0).sqrt();
            prop_assert!((sol.delta - delta).abs() < 1e-6);
        }
    }

    #[test]
    fn exact_pairs_give_zero_delta_and_their_orientation() {
        // n at alpha = 30 deg; targets at known directions on both sides.
        let alpha = 30f64.to_radians();
        let (u, v) = alpha.sin_cos();
        let mut sums = CellSums::default();
        for (x, y) in [(1000.0, 200.0), (-300.0, 800.0), (50.0, -700.0)] {
            let r = f64::hypot(x, y);
            let xi = (u * x + v * y) / r;
            let eps = if v * x - u * y > 0.0 { 1.0 } else { -1.0 };
            sums.add(x, y, xi, eps);
        }
        let sol = sums.solve().unwrap();
        assert!((sol.orientation_deg - 30.0).abs() < 1e-12);
        assert!(sol.delta < 1e-7 && sol.delta_deg < 1e-5);
    }

    #[test]
    fn exclusion_is_counted_not_clamped() {
        let mut sums = CellSums::default();
        sums.add_at_eta(100.0, 0.0, 0.95, 0.9, 1.0); // 0.95 / 0.9 > 1
        sums.add_at_eta(100.0, 0.0, 0.85, 0.9, 1.0);
        assert_eq!((sums.pairs, sums.excluded), (1, 1));
        assert_eq!(sums.sum_r2, 1.0e4);
    }

    #[test]
    fn chord_and_wrap() {
        // A chord of 2 sin(5 deg) spans 10 deg.
        assert!((chord_to_deg(2.0 * 5f64.to_radians().sin()) - 10.0).abs() < 1e-12);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(540.0), 180.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
        assert_eq!(orientation_deg(0.0, -1.0), 180.0);
        assert!((orientation_deg(-1.0, 0.0) + 90.0).abs() < 1e-12);
    }
}
