//! The estimator against references: a brute-force minimiser of the paper's criterion
//! (eq. 7), noiseless synthetic runs with known alpha, k and eta, a from-scratch batch
//! recomputation, explicit pairing cases and hand-computed circular means.

use std::f64::consts::PI;

use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::*;
use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{BearingConfig, Config, OrientationConfig, Side};

const S: i64 = 1_000_000_000;
/// 2023-11-14T22:13:20Z: any UTC time will do.
const T0: i64 = 1_700_000_000 * S;

/// Signed difference of two angles in radians, in [-pi, pi).
fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(2.0 * PI) - PI
}

/// Signed difference of two angles in degrees, in [-180, 180).
fn angle_diff_deg(a: f64, b: f64) -> f64 {
    (a - b + 180.0).rem_euclid(360.0) - 180.0
}

// ---------------------------------------------------------------------------------------
// 1. Closed form (eqs. 8-13) against a brute-force minimisation of eq. (7).

/// p of eq. (5) for n = [sin alpha, cos alpha] = [u, v], tau = eps sqrt(1 - xi^2) (eq. 6).
fn p_vec(u: f64, v: f64, xi: f64, eps: f64) -> (f64, f64) {
    let tau = eps * (1.0 - xi * xi).sqrt();
    (u * xi + v * tau, v * xi - u * tau)
}

/// The criterion: mean over the pairs of |r_i - p_i r_i|^2 (eqs. 7, 8 left side), straight
/// from the vectors, no sums A, B. `pairs` are (x, y, xi') with xi' = xi / eta.
fn criterion(pairs: &[(f64, f64, f64)], eps: f64, alpha: f64) -> f64 {
    let (u, v) = alpha.sin_cos();
    let sum: f64 = pairs
        .iter()
        .map(|&(x, y, xi)| {
            let r = x.hypot(y);
            let (px, py) = p_vec(u, v, xi, eps);
            (x - r * px).powi(2) + (y - r * py).powi(2)
        })
        .sum();
    sum / pairs.len() as f64
}

/// criterion(a) - criterion(b), computed so that it keeps its relative precision as a -> b:
/// |d_a|^2 - |d_b|^2 = (d_a - d_b).(d_a + d_b) with d = r_vec - r p and d_a - d_b = -r (p_a -
/// p_b), the sin/cos differences by sum-to-product. Subtracting two evaluations of the
/// criterion instead would limit the golden section below to ~1e-8 rad (sqrt of epsilon).
fn criterion_difference(pairs: &[(f64, f64, f64)], eps: f64, a: f64, b: f64) -> f64 {
    let (s_mid, c_mid) = (0.5 * (a + b)).sin_cos();
    let s_half = (0.5 * (a - b)).sin();
    let du = 2.0 * c_mid * s_half; // sin a - sin b
    let dv = -2.0 * s_mid * s_half; // cos a - cos b
    let (ua, va) = a.sin_cos();
    let (ub, vb) = b.sin_cos();
    let sum: f64 = pairs
        .iter()
        .map(|&(x, y, xi)| {
            let r = x.hypot(y);
            let tau = eps * (1.0 - xi * xi).sqrt();
            let (dpx, dpy) = (du * xi + dv * tau, dv * xi - du * tau);
            let (pax, pay) = p_vec(ua, va, xi, eps);
            let (pbx, pby) = p_vec(ub, vb, xi, eps);
            let (sx, sy) = (2.0 * x - r * (pax + pbx), 2.0 * y - r * (pay + pby));
            -r * (dpx * sx + dpy * sy)
        })
        .sum();
    sum / pairs.len() as f64
}

/// Brute force: the criterion on a 0.1-degree scan of the whole circle, then golden-section
/// search in the bracket around the best scan point. Returns (alpha rad, Delta) with
/// Delta = sqrt(min criterion / mean r^2) (eq. 13's definition, not its closed form).
fn brute_force(pairs: &[(f64, f64, f64)], eps: f64) -> (f64, f64) {
    let step = 0.1f64.to_radians();
    let mut best = (-PI, f64::INFINITY);
    for i in 0..3600 {
        let alpha = -PI + i as f64 * step;
        let value = criterion(pairs, eps, alpha);
        if value < best.1 {
            best = (alpha, value);
        }
    }
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (best.0 - step, best.0 + step);
    for _ in 0..200 {
        if hi - lo < 1e-15 {
            break;
        }
        let c = hi - golden * (hi - lo);
        let d = lo + golden * (hi - lo);
        if criterion_difference(pairs, eps, c, d) < 0.0 {
            hi = d;
        } else {
            lo = c;
        }
    }
    let alpha = 0.5 * (lo + hi);
    let mean_r2 = pairs.iter().map(|&(x, y, _)| x * x + y * y).sum::<f64>() / pairs.len() as f64;
    (alpha, (criterion(pairs, eps, alpha) / mean_r2).sqrt())
}

/// Targets all on one side (eps) of n at alpha_true: (range m, angle from n as a fraction of
/// 180 deg, unit noise); xi = cos(angle) + sigma * noise, clamped to [-1, 1].
fn one_sided_pairs(
    alpha_true: f64,
    eps: f64,
    sigma: f64,
    targets: &[(f64, f64, f64)],
) -> Vec<(f64, f64, f64)> {
    targets
        .iter()
        .map(|&(range, frac, noise)| {
            let theta = frac * PI;
            // Right of n is clockwise from n (heading alpha + theta), left anticlockwise.
            let heading = alpha_true + eps * theta;
            let (x, y) = (range * heading.sin(), range * heading.cos());
            let xi = (theta.cos() + sigma * noise).clamp(-1.0, 1.0);
            (x, y, xi)
        })
        .collect()
}

/// Feeds `raw` (x, y, xi) at `eta` to a cell and checks it against the brute force.
fn check_closed_form(raw: &[(f64, f64, f64)], eta: f64, eps: f64) -> Result<(), TestCaseError> {
    let mut sums = CellSums::default();
    for &(x, y, xi) in raw {
        sums.add_at_eta(x, y, xi, eta, eps);
    }
    let kept: Vec<(f64, f64, f64)> = raw
        .iter()
        .map(|&(x, y, xi)| (x, y, xi / eta))
        .filter(|p| p.2.abs() <= 1.0)
        .collect();
    prop_assert_eq!(sums.pairs, kept.len() as u64);
    prop_assert_eq!(sums.excluded, (raw.len() - kept.len()) as u64);
    prop_assume!(kept.len() >= 2);
    let sol = sums
        .solve()
        .ok_or_else(|| TestCaseError::fail("no solution"))?;
    // Relative 1e-9 in Delta needs Delta well above sqrt(epsilon) rounding in 1 - C/R.
    prop_assume!(sol.delta > 1e-3);
    let (alpha_bf, delta_bf) = brute_force(&kept, eps);
    let alpha_cf = sol.u.atan2(sol.v);
    prop_assert!(
        angle_diff(alpha_cf, alpha_bf).abs() < 1e-9,
        "alpha closed {alpha_cf} brute {alpha_bf}"
    );
    prop_assert!(sol.orientation_deg > -180.0 && sol.orientation_deg <= 180.0);
    prop_assert!(angle_diff(sol.orientation_deg.to_radians(), alpha_cf).abs() < 1e-12);
    prop_assert!((sol.u.hypot(sol.v) - 1.0).abs() < 1e-12);
    prop_assert!(
        (sol.delta - delta_bf).abs() <= 1e-9 * delta_bf,
        "Delta closed {} brute {delta_bf}",
        sol.delta
    );
    // Eq. (11): the minimum itself is 2 (R - C).
    let min_bf = criterion(&kept, eps, alpha_bf);
    prop_assert!((2.0 * (sol.r - sol.c) - min_bf).abs() <= 1e-9 * min_bf);
    Ok(())
}

fn target_strategy() -> impl Strategy<Value = (f64, f64, f64)> {
    (100.0..5000.0f64, 0.02..0.98f64, -1.0..1.0f64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Random geometry, side, noise and eta: the closed form equals the brute force.
    #[test]
    fn closed_form_equals_brute_force_on_either_side(
        alpha_true in -PI..PI,
        right in prop::bool::ANY,
        sigma in 0.01..0.3f64,
        eta in 0.9..1.05f64,
        targets in prop::collection::vec(target_strategy(), 2..40),
    ) {
        let eps = if right { 1.0 } else { -1.0 };
        let raw = one_sided_pairs(alpha_true, eps, sigma, &targets);
        check_closed_form(&raw, eta, eps)?;
    }
}

#[test]
fn closed_form_equals_brute_force_fixed_seeds() {
    for seed in [1u64, 2, 2003] {
        let mut rng = StdRng::seed_from_u64(seed);
        for eps in [1.0, -1.0] {
            let alpha_true = rng.random_range(-PI..PI);
            let targets: Vec<_> = (0..50)
                .map(|_| {
                    (
                        rng.random_range(100.0..5000.0),
                        rng.random_range(0.02..0.98),
                        rng.random_range(-1.0..1.0),
                    )
                })
                .collect();
            let raw = one_sided_pairs(alpha_true, eps, 0.05, &targets);
            check_closed_form(&raw, 0.97, eps).unwrap();
        }
    }
}

/// INTERFACE.md section 1 signs on single pairs, where the answer is known by hand: a target at
/// bearing xi on the right of n (v x - u y > 0, eps = +1) or on the left (eps = -1).
#[test]
fn sign_conventions_single_pairs() {
    let cases = [
        // Due South, broadside (xi = 0): n = East (90) has South on its right, n = West
        // (-90) on its left.
        (0.0, -1000.0, 0.0, 1.0, 90.0),
        (0.0, -1000.0, 0.0, -1.0, -90.0),
        // Due North at 60 deg from n (xi = 0.5): North is 60 deg clockwise of n = -60 (right),
        // anticlockwise of n = +60 (left).
        (0.0, 1000.0, 0.5, 1.0, -60.0),
        (0.0, 1000.0, 0.5, -1.0, 60.0),
        // East, xi = -1 (end-fire behind sensor 0): n = West whatever the side.
        (500.0, 0.0, -1.0, 1.0, -90.0),
    ];
    for (x, y, xi, eps, alpha) in cases {
        let mut sums = CellSums::default();
        sums.add(x, y, xi, eps);
        let sol = sums.solve().unwrap();
        assert!(
            angle_diff_deg(sol.orientation_deg, alpha).abs() < 1e-12,
            "{x} {y} {xi} {eps}: {}",
            sol.orientation_deg
        );
        let (u, v) = alpha.to_radians().sin_cos();
        assert!((sol.u - u).abs() < 1e-12 && (sol.v - v).abs() < 1e-12);
        // The side the fit used is the conventions' side of n.
        assert!(eps * (v * x - u * y) >= 0.0);
        assert!(sol.delta < 1e-7);
    }
}

// ---------------------------------------------------------------------------------------
// Synthetic runs through the public API.

#[derive(Debug, Clone, Copy)]
enum Event {
    Fix(LocalFix),
    Bearing(Bearing),
}

/// A ship on a straight route at constant velocity, bearings of an array at alpha.
#[derive(Debug, Clone)]
struct Run {
    alpha_deg: f64,
    k_true: i64,
    eta_true: f64,
    /// Position at T0 and velocity, m and m/s (x East, y North).
    start: (f64, f64),
    velocity: (f64, f64),
    fixes: i64,
    /// Fix spacing, update periods (the paper: 10).
    fix_every: i64,
    update_ns: i64,
    frequency_hz: f64,
    /// Uniform noise of this half-width added to xi (0 = noiseless), with its seed.
    noise: f64,
    seed: u64,
}

impl Run {
    /// A route on one side of n (eps = +1 right, -1 left): from 2500 m behind sensor 0 and
    /// 800 m abeam, about 10 m/s mostly along n, drifting away from the axis; over the 380 s
    /// of 20 fixes xi runs from -0.95 to +0.73 (times eta).
    fn straight(alpha_deg: f64, eps: f64, k_true: i64, eta_true: f64) -> Run {
        let (u, v) = alpha_deg.to_radians().sin_cos();
        let right = (v, -u);
        let at = |along: f64, abeam: f64| {
            (
                along * u + eps * abeam * right.0,
                along * v + eps * abeam * right.1,
            )
        };
        Run {
            alpha_deg,
            k_true,
            eta_true,
            start: at(-2500.0, 800.0),
            velocity: at(10.0, 1.5),
            fixes: 20,
            fix_every: 10,
            update_ns: 2 * S,
            frequency_hz: 702.0,
            noise: 0.0,
            seed: 0,
        }
    }

    fn position(&self, t_ns: i64) -> (f64, f64) {
        let s = (t_ns - T0) as f64 / 1e9;
        (
            self.start.0 + self.velocity.0 * s,
            self.start.1 + self.velocity.1 * s,
        )
    }

    /// Fixes and bearings in live order: a fix arrives 0.3 s after its time, a bearing at
    /// the end of its window plus 0.2 s. The bearing stamped t + k_true U sees the ship at t.
    fn events(&self) -> Vec<Event> {
        let mut rng = StdRng::seed_from_u64(self.seed);
        let (u, v) = self.alpha_deg.to_radians().sin_cos();
        let mut timed = Vec::new();
        for m in 0..self.fixes {
            let t = T0 + m * self.fix_every * self.update_ns;
            let (x, y) = self.position(t);
            timed.push((
                t + 300_000_000,
                Event::Fix(LocalFix {
                    timestamp_ns: t,
                    x_m: x,
                    y_m: y,
                }),
            ));
        }
        let last = (self.fixes - 1) * self.fix_every + self.k_true.max(0) + 8;
        for j in (self.k_true.min(0) - 2)..=last {
            let t = T0 + j * self.update_ns;
            let (x, y) = self.position(t - self.k_true * self.update_ns);
            // INTERFACE.md section 1: xi = cos(angle between n and the target); eq. (16): times eta.
            let cos = (u * x + v * y) / x.hypot(y);
            let noise = if self.noise > 0.0 {
                rng.random_range(-self.noise..self.noise)
            } else {
                0.0
            };
            let xi = (self.eta_true * cos + noise).clamp(-1.0, 1.0);
            timed.push((
                t + self.update_ns / 2 + 200_000_000,
                Event::Bearing(Bearing {
                    timestamp_ns: t,
                    frequency_hz: self.frequency_hz,
                    xi,
                    peak_over_floor_db: 20.0,
                    eigen_ratio_db: 20.0,
                    snapshots: 16,
                    signal_power: 1.0,
                    other_peaks: Default::default(),
                }),
            ));
        }
        timed.sort_by_key(|&(arrival, _)| arrival);
        timed.into_iter().map(|(_, e)| e).collect()
    }
}

/// The shipped configuration (lags 0..=6, eta 1.05 down to 0.85 by 0.001, U = 2 s).
fn config(side: Side, frequencies_hz: &[f64]) -> (OrientationConfig, BearingConfig) {
    let c = Config::default();
    let mut o = c.orientation;
    o.side = side;
    let mut b = c.bearing;
    b.frequencies_hz = frequencies_hz.to_vec().into();
    (o, b)
}

fn feed(est: &mut PaperEstimator, events: &[Event]) -> usize {
    events
        .iter()
        .map(|e| match e {
            Event::Fix(f) => est.add_fix(*f),
            Event::Bearing(b) => est.add_bearing(b),
        })
        .sum()
}

fn eta_grid_value(o: &OrientationConfig, eta: f64) -> (usize, f64) {
    let etas = o.etas();
    let j = etas
        .iter()
        .position(|&e| (e - eta).abs() < 1e-9)
        .expect("eta on the grid");
    (j, etas[j])
}

// ---------------------------------------------------------------------------------------
// 2. Noiseless runs give back alpha, k and eta.

#[test]
fn noiseless_runs_recover_alpha_lag_and_eta_on_either_side() {
    for (eps, side_true) in [(1.0, Side::Right), (-1.0, Side::Left)] {
        for configured in [side_true, Side::Auto] {
            let (o, b) = config(configured, &[702.0]);
            // The paper's answer: alpha = -35.1 deg, k = 2, eta = 0.976.
            let (j_true, eta_true) = eta_grid_value(&o, 0.976);
            let run = Run::straight(-35.1, eps, 2, eta_true);
            let mut est = PaperEstimator::new(&o, &b).unwrap();
            feed(&mut est, &run.events());

            let what = format!("track {side_true:?}, configured {configured:?}");
            let e = est.estimate().expect(&what);
            let f = &e.per_frequency[0];
            assert!(
                angle_diff_deg(f.orientation_deg, -35.1).abs() < 1e-6,
                "{what}: {}",
                f.orientation_deg
            );
            assert!(
                angle_diff_deg(e.orientation_deg, -35.1).abs() < 1e-6,
                "{what}"
            );
            assert_eq!(f.lag_updates, 2, "{what}");
            assert_eq!(f.lag_s, 4.0, "{what}");
            assert_eq!(f.eta, eta_true, "{what}");
            assert_eq!(est.surface(0).best(), Some((2, j_true)), "{what}");
            assert_eq!((f.pairs, f.excluded()), (20, 0), "{what}");
            assert_eq!(f.side, side_true, "{what}");
            assert!(f.delta_deg < 1e-5, "{what}: {}", f.delta_deg);
            // Every fix pairs at every lag: 20 fixes x 7 lags, nothing lost.
            let s = &est.stats().pairing().unwrap().per_frequency[0];
            assert_eq!(
                (s.pairs, s.cells_without_bearing, s.cells_too_late),
                (140, 0, 0),
                "{what}"
            );
            assert_eq!(est.stats().fixes, 20);
            // Every stored pair carries the true side.
            assert!(
                est.pairs(0).iter().all(|p| f64::from(p.side) == eps),
                "{what}"
            );
        }
    }
}

/// The wrong fixed side cannot fit: a left track with side = right is far from exact.
#[test]
fn wrong_fixed_side_does_not_fit() {
    let (o, b) = config(Side::Right, &[702.0]);
    let (_, eta_true) = eta_grid_value(&o, 0.976);
    let run = Run::straight(-35.1, -1.0, 2, eta_true);
    let mut est = PaperEstimator::new(&o, &b).unwrap();
    feed(&mut est, &run.events());
    let f = est.frequency_estimate(0).unwrap();
    assert!(f.delta_deg > 1.0, "{}", f.delta_deg);
}

/// Two frequencies with different lags (as the paper found): each gets its own k, the
/// combination its circular mean.
#[test]
fn two_frequencies_each_recover_their_lag() {
    let (o, b) = config(Side::Auto, &[444.0, 666.0]);
    let (_, eta_a) = eta_grid_value(&o, 1.02);
    let (_, eta_b) = eta_grid_value(&o, 0.956);
    let mut run_a = Run::straight(150.0, 1.0, 4, eta_a);
    run_a.frequency_hz = 444.0;
    let mut run_b = Run::straight(150.0, 1.0, 1, eta_b);
    run_b.frequency_hz = 666.0;
    let mut est = PaperEstimator::new(&o, &b).unwrap();
    // Both runs describe the same fixes; feed the fixes once.
    let events_b: Vec<Event> = run_b
        .events()
        .into_iter()
        .filter(|e| matches!(e, Event::Bearing(_)))
        .collect();
    let mut events = run_a.events();
    events.extend(events_b);
    // Bearings per frequency stay in time order; fixes come first from run_a's order.
    feed(&mut est, &events);
    let e = est.estimate().unwrap();
    assert_eq!(e.per_frequency.len(), 2);
    let got: Vec<(f64, i64, f64)> = e
        .per_frequency
        .iter()
        .map(|f| (f.frequency_hz, f.lag_updates, f.eta))
        .collect();
    assert_eq!(got, vec![(444.0, 4, eta_a), (666.0, 1, eta_b)]);
    for f in &e.per_frequency {
        assert!(angle_diff_deg(f.orientation_deg, 150.0).abs() < 1e-6);
    }
    assert!(angle_diff_deg(e.orientation_deg, 150.0).abs() < 1e-6);
    assert!((e.lag_s - 5.0).abs() < 1e-12); // (8 s + 2 s) / 2
    assert!((e.eta - (eta_a + eta_b) / 2.0).abs() < 1e-12);
    assert_eq!(e.pairs, 40);
}

// ---------------------------------------------------------------------------------------
// 3. Incremental equals batch.

/// From scratch, per cell, from the stored pairs (with their sides): R, A, B of eq. (9),
/// Delta of eq. (13); the best is the first minimum in grid order among cells with >= 2
/// pairs. Returns (lag index, eta index, alpha deg, Delta, pairs, excluded).
fn batch_best(
    pairs: &[Pair],
    lags: &[i64],
    etas: &[f64],
) -> Option<(usize, usize, f64, f64, u64, u64)> {
    let mut best: Option<(usize, usize, f64, f64, u64, u64)> = None;
    for (i, &k) in lags.iter().enumerate() {
        for (j, &eta) in etas.iter().enumerate() {
            let (mut n, mut out, mut r2, mut a, mut b) = (0u64, 0u64, 0.0, 0.0, 0.0);
            for p in pairs.iter().filter(|p| p.lag_updates == k) {
                let xi = p.xi / eta;
                if xi.abs() > 1.0 {
                    out += 1;
                    continue;
                }
                let tau = f64::from(p.side) * (1.0 - xi * xi).sqrt();
                let r = p.x_m.hypot(p.y_m);
                n += 1;
                r2 += r * r;
                a += r * (p.x_m * xi - p.y_m * tau);
                b += r * (p.y_m * xi + p.x_m * tau);
            }
            if n < 2 {
                continue;
            }
            let c = a.hypot(b);
            let delta = (2.0 * (1.0 - c / r2)).max(0.0).sqrt();
            if best.is_none_or(|bb| delta < bb.3) {
                best = Some((i, j, a.atan2(b).to_degrees(), delta, n, out));
            }
        }
    }
    best
}

fn assert_same_estimate(a: &Option<Estimate>, b: &Option<Estimate>, what: &str) {
    let (Some(a), Some(b)) = (a, b) else {
        assert_eq!(a.is_none(), b.is_none(), "{what}");
        return;
    };
    assert!(
        angle_diff_deg(a.orientation_deg, b.orientation_deg).abs() < 1e-9,
        "{what}"
    );
    assert_eq!(a.per_frequency.len(), b.per_frequency.len(), "{what}");
    for (x, y) in a.per_frequency.iter().zip(&b.per_frequency) {
        assert!(
            angle_diff_deg(x.orientation_deg, y.orientation_deg).abs() < 1e-9,
            "{what}"
        );
        assert!((x.delta_deg - y.delta_deg).abs() < 1e-9, "{what}");
        assert_eq!(
            (x.lag_updates, x.eta, x.pairs, x.excluded(), x.side),
            (y.lag_updates, y.eta, y.pairs, y.excluded(), y.side),
            "{what}"
        );
    }
}

#[test]
fn incremental_equals_batch_after_every_pair() {
    for (seed, eps, side) in [
        (7u64, 1.0, Side::Right),
        (8, -1.0, Side::Left),
        (9, 1.0, Side::Auto),
        (10, -1.0, Side::Auto),
    ] {
        let (o, b) = config(side, &[702.0]);
        let (_, eta_true) = eta_grid_value(&o, 0.93);
        let mut run = Run::straight(80.0, eps, 3, eta_true);
        run.noise = 0.02;
        run.seed = seed;
        // Fixes every 3 updates: pairs of neighbouring fixes interleave across the lags.
        run.fix_every = 3;
        run.fixes = 12;
        // A closer start, so that 66 s of track still spans a range of bearings.
        let (u, v) = 80f64.to_radians().sin_cos();
        run.start = (-600.0 * u + eps * 800.0 * v, -600.0 * v - eps * 800.0 * u);
        let events = run.events();
        let lags = o.lags_updates();
        let etas = o.etas();

        let mut live = PaperEstimator::new(&o, &b).unwrap();
        let mut checked = 0;
        for n in 0..events.len() {
            if feed(&mut live, &events[n..=n]) == 0 {
                continue;
            }
            let what = format!("{side:?} seed {seed} after event {n}");
            // A fresh estimator given the same fixes and bearings, all fixes first.
            let (fixes, bearings): (Vec<Event>, Vec<Event>) = events[..=n]
                .iter()
                .partition(|e| matches!(e, Event::Fix(_)));
            let mut fresh = PaperEstimator::new(&o, &b).unwrap();
            feed(&mut fresh, &fixes);
            feed(&mut fresh, &bearings);
            let key = |p: &Pair| (p.fix_time_ns, p.lag_updates, p.bearing_time_ns, p.side);
            let mut pl: Vec<_> = live.pairs(0).iter().map(key).collect();
            let mut pf: Vec<_> = fresh.pairs(0).iter().map(key).collect();
            pl.sort_unstable();
            pf.sort_unstable();
            assert_eq!(pl, pf, "{what}");
            assert_same_estimate(&live.estimate(), &fresh.estimate(), &what);

            // And the running surface against sums recomputed from scratch.
            let got = live.frequency_estimate(0);
            let want = batch_best(live.pairs(0), &lags, &etas);
            match (got, want) {
                (None, None) => {}
                (Some(g), Some((i, j, alpha, delta, pairs, excluded))) => {
                    assert_eq!((g.lag_updates, g.eta), (lags[i], etas[j]), "{what}");
                    assert_eq!((g.pairs, g.excluded()), (pairs, excluded), "{what}");
                    assert!(
                        angle_diff_deg(g.orientation_deg, alpha).abs() < 1e-9,
                        "{what}"
                    );
                    assert!((g.delta_deg - chord_to_deg(delta)).abs() < 1e-9, "{what}");
                }
                (g, w) => panic!("{what}: estimator {g:?}, batch {w:?}"),
            }
            checked += 1;
        }
        // 12 fixes x 7 lags, each checked as it formed (several per event at most).
        assert_eq!(live.stats().pairing().unwrap().per_frequency[0].pairs, 84);
        assert!(checked >= 12, "{checked}");
        // With noise 0.02 in xi the estimate stays near the truth.
        let f = live.frequency_estimate(0).unwrap();
        assert!(angle_diff_deg(f.orientation_deg, 80.0).abs() < 3.0, "{f:?}");
    }
}

// ---------------------------------------------------------------------------------------
// 4. |xi / eta| > 1 is excluded and counted.

#[test]
fn bearings_beyond_eta_are_excluded_and_counted() {
    let (o, b) = config(Side::Right, &[702.0]);
    let (j_true, eta_true) = eta_grid_value(&o, 0.976);
    let run = Run::straight(-35.1, 1.0, 2, eta_true);
    // The bearing that pairs with fix 5 at the true lag becomes 0.999: |xi / eta| > 1 for
    // every eta below 0.999, so it is excluded from the true cell and the fit stays exact.
    let outlier_ns = T0 + (5 * 10 + 2) * 2 * S;
    let events: Vec<Event> = run
        .events()
        .into_iter()
        .map(|e| match e {
            Event::Bearing(mut b) if b.timestamp_ns == outlier_ns => {
                b.xi = 0.999;
                Event::Bearing(b)
            }
            e => e,
        })
        .collect();
    let mut est = PaperEstimator::new(&o, &b).unwrap();
    feed(&mut est, &events);
    let f = est.frequency_estimate(0).unwrap();
    assert!(
        angle_diff_deg(f.orientation_deg, -35.1).abs() < 1e-6,
        "{f:?}"
    );
    assert_eq!((f.lag_updates, f.eta), (2, eta_true));
    assert_eq!((f.pairs, f.excluded()), (19, 1));

    // Every cell's counts against a direct count over the stored pairs.
    let surface = est.surface(0);
    let etas = o.etas();
    for (i, &k) in o.lags_updates().iter().enumerate() {
        let row: Vec<f64> = est
            .pairs(0)
            .iter()
            .filter(|p| p.lag_updates == k)
            .map(|p| p.xi)
            .collect();
        assert_eq!(row.len(), 20);
        for (j, &eta) in etas.iter().enumerate() {
            let out = row.iter().filter(|xi| (*xi / eta).abs() > 1.0).count() as u64;
            assert_eq!(surface.excluded(i, j), out, "lag {k} eta {eta}");
            assert_eq!(surface.pairs(i, j), 20 - out, "lag {k} eta {eta}");
        }
    }
    // Not vacuous: eta 1.05 keeps all of lag 2 (max |xi| 0.999), the true eta drops only the
    // outlier, eta 0.85 also drops the steepest true bearings (|cos| up to 0.95).
    assert_eq!(surface.excluded(2, 0), 0);
    assert_eq!(surface.excluded(2, j_true), 1);
    let last = etas.len() - 1;
    assert!(
        surface.excluded(2, last) >= 2,
        "{}",
        surface.excluded(2, last)
    );
}

// ---------------------------------------------------------------------------------------
// 5. Circular mean.

#[test]
fn circular_means() {
    let m = circular_mean_deg([179.0, -179.0]);
    assert!((m - 180.0).abs() < 1e-9, "{m}");
    let m = circular_mean_deg([-179.0, 179.0]);
    assert!((m - 180.0).abs() < 1e-9, "{m}");
    let m = circular_mean_deg([10.0, 20.0, 30.0]);
    assert!((m - 20.0).abs() < 1e-9, "{m}");
    let m = circular_mean_deg([350.0, 10.0]);
    assert!(m.abs() < 1e-9, "{m}");
    // Not the arithmetic mean: [0, 0, 90] -> atan2(1, 2).
    let m = circular_mean_deg([0.0, 0.0, 90.0]);
    assert!((m - 0.5f64.atan().to_degrees()).abs() < 1e-9, "{m}");
}

// ---------------------------------------------------------------------------------------
// Configuration the estimator refuses instead of overflowing.

#[test]
fn lag_span_beyond_i64_nanoseconds_is_an_error() {
    let (mut o, mut b) = config(Side::Right, &[444.0]);
    (o.lag_min_updates, o.lag_max_updates, o.lag_step_updates) = (0, 1_000_000, 1000);
    b.update_s = 1e6; // 1e6 updates of 1e6 s = 1e21 ns
    let err = PaperEstimator::new(&o, &b).unwrap_err();
    assert!(
        err.to_string().contains("orientation.lag_max_updates"),
        "{err}"
    );
    o.lag_min_updates = i64::MIN;
    let err = PaperEstimator::new(&o, &b).unwrap_err();
    assert!(err.to_string().contains("orientation.lag"), "{err}");
}

mod bearing_origin;
mod journaled_pairs;
mod pairing_cases;
