//! A bearing-level simulator for fast tests of the orientation estimators: the bearings
//! the chain would report (one per update and frequency) straight from the true geometry,
//! with Gaussian errors of the Cramer-Rao size, and the GPS fixes, without any samples.
//!
//! Geometry: the ship's noise leaves the source (GPS antenna plus a lever arm along the
//! course) at the emission time and reaches the subarray's centre, (sensors - 1) d / 2
//! along n from sensor 0, after range / c; xi = eta n . q. A bearing is stamped with its
//! window's centre on the acquisition clock (GPS time + clock offset); it is the
//! remembering-factor average (weights (1 - lambda) lambda^k, INTERFACE.md section 2) of the
//! window averages of xi over the updates so far. Its error is AR(1) with correlation
//! lambda between successive updates (the remembered covariance they share) and the CRB
//! variance of its SNR (`orientation::sine::CrbModel`), the SNR falling as 1 / r^2.

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};

use super::route::Route;
use crate::base::fix::LocalFix;
use crate::bearing::{Bearing, OtherPeaks};
use crate::config::Config;
use crate::dsp::music::Peak;
use crate::orientation::sine::memory::MAX_POINTS;
use crate::orientation::sine::{CrbModel, MemoryModel};
use std::collections::VecDeque;

/// GPS time 0 of a run, UTC ns.
pub const T0_NS: i64 = 1_780_000_000_000_000_000;
/// Points per update window (midpoints of equal parts) standing for its snapshots.
const WINDOW_POINTS: usize = 4;

/// A second ship some bearings lock onto instead.
#[derive(Debug, Clone, PartialEq)]
pub struct Interferer {
    pub route_m: Vec<[f64; 2]>,
    pub speed_mps: f64,
    /// Probability that a bearing is the interferer's.
    pub probability: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BearingScenario {
    pub seed: u64,
    /// True alpha, degrees clockwise from North.
    pub orientation_deg: f64,
    /// True eta = cos(psi) at sensor 0 (with `source_height_m` None).
    pub eta: f64,
    /// Or the source at this fixed height above the array's plane, metres (each bearing
    /// then has its own elevation; `eta` is not used).
    pub source_height_m: Option<f64>,
    /// Acquisition clock minus GPS time, s.
    pub clock_offset_s: f64,
    pub duration_s: f64,
    pub fix_interval_s: f64,
    /// GPS error, 1 sigma per axis, m.
    pub gps_noise_m: f64,
    /// Probability of a fix being a GPS jump, and the jump's size, m.
    pub gps_outlier_probability: f64,
    pub gps_outlier_m: f64,
    pub speed_mps: f64,
    pub route_m: Vec<[f64; 2]>,
    /// Where the noise comes from, [forward, starboard] of the antenna, m.
    pub source_offset_m: [f64; 2],
    /// Per-sensor SNR of the tonal in a snapshot's bin at 1 km, dB.
    pub snr_db_at_1km: f64,
    /// Probability of a bearing being a glitch (xi uniform in [-1, 1]).
    pub glitch_probability: f64,
    pub interferer: Option<Interferer>,
    /// MUSIC steered at the tonal's heard (Doppler-shifted) frequency, as the line chain
    /// does (`lines::LineBearings`): xi carries no Doppler scaling. False: steered at the
    /// nominal frequency, as the configured-tonal chain does.
    pub steered_at_heard_frequency: bool,
}

impl Default for BearingScenario {
    /// Like the paper's run and the default time-domain scenario: alpha -35.2 deg, eta
    /// 0.976, clock 2.1 s, the ship 0.6-1.0 km to the upper right at 7 m/s for 400 s.
    fn default() -> Self {
        BearingScenario {
            seed: 1,
            orientation_deg: -35.2,
            eta: 0.976,
            source_height_m: None,
            clock_offset_s: 2.1,
            duration_s: 400.0,
            fix_interval_s: 1.0,
            gps_noise_m: 1.0,
            gps_outlier_probability: 0.0,
            gps_outlier_m: 0.0,
            speed_mps: 7.0,
            route_m: vec![
                [-200.0, 900.0],
                [500.0, 750.0],
                [950.0, 250.0],
                [1100.0, -400.0],
            ],
            source_offset_m: [0.0, 0.0],
            snr_db_at_1km: 10.0,
            glitch_probability: 0.0,
            interferer: None,
            steered_at_heard_frequency: false,
        }
    }
}

/// The inputs of one run, in time order each.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingRun {
    pub bearings: Vec<Bearing>,
    pub fixes: Vec<LocalFix>,
    /// The lag the sine fit should find: the clock offset (it models the travel time and
    /// the covariance memory itself).
    pub true_lag_s: f64,
}

/// Seconds either side over which the ship's heading follows the route: a ship turns
/// over some seconds, so the lever arm swings round rather than jumping at a waypoint.
const TURN_S: f64 = 10.0;

fn source(route: &Route, t: f64, offset: [f64; 2]) -> [f64; 2] {
    let p = route.position(t);
    let (a, b) = (route.position(t - TURN_S), route.position(t + TURN_S));
    let v = [b[0] - a[0], b[1] - a[1]];
    let s = v[0].hypot(v[1]);
    if s == 0.0 {
        return p;
    }
    let (hx, hy) = (v[0] / s, v[1] / s);
    [
        p[0] + offset[0] * hx + offset[1] * hy,
        p[1] + offset[0] * hy - offset[1] * hx,
    ]
}

/// xi received at the subarray centre at GPS time `t` from the source on `route` as MUSIC
/// steered at the nominal frequency reports it, and the slant range. The source is held
/// at rho0 tan(psi) above the array's plane (rho0 its horizontal range from sensor 0), so
/// that the wave reaches sensor 0 at elevation psi = acos(eta) wherever the ship is, as in
/// the time-domain simulator; the Doppler factor c / (c + slant range rate) scales xi.
fn xi_at(
    route: &Route,
    offset: [f64; 2],
    t: f64,
    n: [f64; 2],
    centre: f64,
    c: f64,
    eta: f64,
    height_m: Option<f64>,
    doppler_in_xi: bool,
) -> (f64, f64) {
    let (cx, cy) = (centre * n[0], centre * n[1]);
    // The constant elevation at sensor 0 (height rho0 tan psi), or a fixed height.
    let (tan2, h2) = match height_m {
        Some(h) => (0.0, h * h),
        None => (1.0 / (eta * eta) - 1.0, 0.0),
    };
    let slant = |s: [f64; 2]| {
        ((s[0] - cx).powi(2) + (s[1] - cy).powi(2) + tan2 * (s[0] * s[0] + s[1] * s[1]) + h2).sqrt()
    };
    let mut te = t;
    for _ in 0..6 {
        te = t - slant(source(route, te, offset)) / c;
    }
    let s = source(route, te, offset);
    let r = slant(s);
    let (dx, dy) = (s[0] - cx, s[1] - cy);
    // The course velocity over the turn window, as for the lever arm.
    let (a, b) = (route.position(te - TURN_S), route.position(te + TURN_S));
    let v = [
        (b[0] - a[0]) / (2.0 * TURN_S),
        (b[1] - a[1]) / (2.0 * TURN_S),
    ];
    let rate = (dx * v[0] + dy * v[1] + tan2 * (s[0] * v[0] + s[1] * v[1])) / r;
    let doppler = if doppler_in_xi { c / (c + rate) } else { 1.0 };
    (doppler * (n[0] * dx + n[1] * dy) / r, r)
}

/// Simulates `s` for the array, bearing chain and frequencies of `config`.
pub fn simulate_bearings(config: &Config, s: &BearingScenario) -> BearingRun {
    let a = &config.array;
    let b = &config.bearing;
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(s.seed);
    let normal = Normal::new(0.0, 1.0).expect("unit normal");
    let (u, v) = s.orientation_deg.to_radians().sin_cos();
    let n = [u, v];
    let centre = a.centre_m();
    let c = a.sound_speed_mps;
    let lambda = b.remembering_factor;
    let route = Route::new(&s.route_m, s.speed_mps);
    let interferer = s
        .interferer
        .as_ref()
        .map(|i| (Route::new(&i.route_m, i.speed_mps), i.probability));
    let smoothed = (a.sensors - b.smoothing_subarrays + 1) as f64;
    let crb = CrbModel {
        smoothed_size: smoothed,
        kappa_per_hz: 2.0 * std::f64::consts::PI * a.spacing_m / c,
        memory_gain: (1.0 + lambda) / (1.0 - lambda),
    };
    let snapshots = (b.update_s / b.snapshot_s).round() as u32;
    let u_s = b.update_s;
    let updates = (s.duration_s / u_s).floor() as usize;
    let k = b.frequencies_hz.len();
    // The remembered covariance's updates, newest first: their points' xi and the tonal
    // power (1 / r^2), the same for every frequency; MUSIC's peak of it per frequency.
    let depth = MemoryModel::depth(lambda).min(MAX_POINTS / WINDOW_POINTS);
    let mut memory: VecDeque<([f64; WINDOW_POINTS], f64)> = VecDeque::with_capacity(depth);
    let mut models: Vec<MemoryModel> = b
        .frequencies_hz
        .iter()
        .map(|&f| MemoryModel::new(f, a.spacing_m, c, smoothed as usize))
        .collect();
    let (mut x, mut w) = (
        Vec::with_capacity(MAX_POINTS),
        Vec::with_capacity(MAX_POINTS),
    );
    let mut noise = vec![0.0f64; k];
    let mut bearings = Vec::with_capacity(updates * k);
    for j in 0..updates {
        // Window j covers acquisition time [j U, (j + 1) U], GPS time minus the offset.
        let start = j as f64 * u_s - s.clock_offset_s;
        let mut points = [0.0; WINDOW_POINTS];
        let mut r_mid = 0.0;
        for (p, xp) in points.iter_mut().enumerate() {
            let t = start + (p as f64 + 0.5) * u_s / WINDOW_POINTS as f64;
            let (xi, r) = xi_at(
                &route,
                s.source_offset_m,
                t,
                n,
                centre,
                c,
                s.eta,
                s.source_height_m,
                !s.steered_at_heard_frequency,
            );
            *xp = xi;
            r_mid += r / WINDOW_POINTS as f64;
        }
        let power = 10f64.powf(s.snr_db_at_1km / 10.0) * (1000.0 / r_mid).powi(2);
        if memory.len() == depth {
            memory.pop_back();
        }
        memory.push_front((points, power));
        x.clear();
        w.clear();
        for (age, (pts, p)) in memory.iter().enumerate() {
            // The oldest update of a memory that started with it weighs lambda^age.
            let first = age + 1 == memory.len() && memory.len() == j + 1;
            let m = if first { 1.0 } else { 1.0 - lambda } * lambda.powi(age as i32);
            for &xp in pts {
                x.push(xp);
                w.push(m * p / WINDOW_POINTS as f64);
            }
        }
        let stamp = T0_NS + (((j as f64 + 0.5) * u_s) * 1e9).round() as i64;
        for (fi, &f) in b.frequencies_hz.iter().enumerate() {
            let remembered = models[fi].peak(&x, &w);
            let snr = 10f64.powf(s.snr_db_at_1km / 10.0) * (1000.0 / r_mid).powi(2);
            let ratio_db = 10.0 * (1.0 + smoothed * snr).log10();
            let sigma = crb.variance(f, ratio_db, snapshots).sqrt();
            // AR(1): stationary variance sigma^2, correlation lambda.
            let e = normal.sample(&mut rng);
            noise[fi] = if j == 0 {
                sigma * e
            } else {
                lambda * noise[fi] + (1.0 - lambda * lambda).sqrt() * sigma * e
            };
            let mut xi = remembered + noise[fi];
            let mut other_peaks = OtherPeaks::default();
            if let Some((route_i, p)) = &interferer {
                if rng.random::<f64>() < *p {
                    // The other ship is louder for this update: MUSIC's strongest peak is
                    // its, and with `bearing.sources` >= 2 the ship calibrated on is the
                    // weaker peak (with one source it is not reported at all).
                    if b.max_sources(config.array.sensors) >= 2 {
                        other_peaks = OtherPeaks::from_slice(&[Peak {
                            xi: xi.clamp(-1.0, 1.0),
                            peak_over_floor_db: 15.0,
                            ..Peak::default()
                        }]);
                    }
                    let t = start + 0.5 * u_s;
                    xi = xi_at(
                        route_i,
                        [0.0, 0.0],
                        t,
                        n,
                        centre,
                        c,
                        s.eta,
                        s.source_height_m,
                        !s.steered_at_heard_frequency,
                    )
                    .0 + sigma * e;
                }
            }
            if rng.random::<f64>() < s.glitch_probability {
                xi = rng.random_range(-1.0..1.0);
            }
            bearings.push(Bearing {
                timestamp_ns: stamp,
                frequency_hz: f,
                xi: xi.clamp(-1.0, 1.0),
                peak_over_floor_db: 20.0,
                eigen_ratio_db: ratio_db,
                snapshots,
                signal_power: power,
                other_peaks,
            });
        }
    }
    let fixes_n = (s.duration_s / s.fix_interval_s).floor() as usize + 1;
    let mut fixes = Vec::with_capacity(fixes_n);
    for i in 0..fixes_n {
        let t = i as f64 * s.fix_interval_s;
        let p = route.position(t);
        let mut x = p[0] + s.gps_noise_m * normal.sample(&mut rng);
        let mut y = p[1] + s.gps_noise_m * normal.sample(&mut rng);
        if rng.random::<f64>() < s.gps_outlier_probability {
            let th = rng.random_range(0.0..std::f64::consts::TAU);
            x += s.gps_outlier_m * th.sin();
            y += s.gps_outlier_m * th.cos();
        }
        fixes.push(LocalFix {
            timestamp_ns: T0_NS + (t * 1e9).round() as i64,
            x_m: x,
            y_m: y,
        });
    }
    BearingRun {
        bearings,
        fixes,
        true_lag_s: s.clock_offset_s,
    }
}

/// Feeds a run to an estimator in time order (a fix before the bearings stamped at its
/// time), as the daemon would see them, and returns the final estimate.
pub fn estimate_run(
    config: &Config,
    run: &BearingRun,
) -> Result<Option<crate::orientation::Estimate>, crate::orientation::OrientationError> {
    let mut e = crate::orientation::from_config(config)?;
    feed_run(e.as_mut(), run, false);
    Ok(e.estimate())
}

/// Feeds a run to `e` in time order; with `estimate_each` an estimate is asked for after
/// every bearing, as the daemon does after every update (so a fit exists as the run goes).
pub fn feed_run(e: &mut dyn crate::orientation::Estimator, run: &BearingRun, estimate_each: bool) {
    let mut fi = 0;
    for b in &run.bearings {
        while fi < run.fixes.len() && run.fixes[fi].timestamp_ns <= b.timestamp_ns {
            e.add_fix(run.fixes[fi]);
            fi += 1;
        }
        e.add_bearing(b);
        if estimate_each {
            e.estimate();
        }
    }
    for f in &run.fixes[fi..] {
        e.add_fix(*f);
    }
}
