//! The bearing a ship should have, from the orientation estimate of the passes ended
//! (issue 15 item 4): where a line's Doppler fits two ships alike (two ships with about
//! the same range rate), its bearings tell them apart. Each of the line's recent bearings
//! is compared with the xi the estimate predicts for the ship, by the sine model's own
//! geometry (`orientation::sine::Geometry::sight`: the emission time, the lever arm along
//! the course, the subarray centre, the chain's memory), over the prediction's sigma (the
//! estimate's orientation and lag, the AIS position and lever arm, MUSIC's scatter); a
//! ship the bearings miss by more than [`MISS_Z`] (robustly) is ruled out.

use std::collections::VecDeque;

use super::{
    change::lag_before, detect_change, joint::combine_ships_with, ShipSolution, TimedSolution,
    TrafficEstimator, DIMENSIONS_ARM_SIGMA_M, LINE_CHAIN_TERMS,
};
use crate::bearing::Bearing;
use crate::config::{Config, ElevationModel, SourceHeight};
use crate::orientation::sine::{Elevation, Geometry, Track};
use crate::ships::{Ship, AIS_POSITION_SIGMA_M};

/// A line's bearings compared: those of the last this many seconds (60 updates of 2 s).
pub const BEARING_WINDOW_S: f64 = 120.0;
/// Fewer bearings inside the ship's track than this: no verdict.
pub const MIN_PREDICTED_BEARINGS: usize = 8;
/// 1 sigma of a faint line's xi about its ship's true direction, beyond the prediction's
/// own terms (MUSIC's scatter: the sine fits' residual rms on the faint lines of
/// tests/integration/traffic.rs's turn is 0.008 to 0.014, the AIS positions' share included).
pub const XI_FLOOR: f64 = 0.01;
/// The elevation factor's 1 sigma where no source height is configured (eta = 1
/// predicted: a source 40 m above the array 200 m away has eta 0.98).
pub const ETA_SIGMA: f64 = 0.03;
/// The robust rms (1.4826 times the median absolute value) of the bearings' misfits,
/// in their sigmas, beyond which a ship is ruled out.
pub const MISS_Z: f64 = 3.0;
/// Fixes read this far beyond the bearings' span either side, seconds: the lag window,
/// the travel time and the track's smoothing.
const FIX_MARGIN_S: f64 = 90.0;

/// The orientation estimate the bearings are predicted from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingBasis {
    pub orientation_deg: f64,
    pub sigma_deg: f64,
    /// The clock offset, seconds, and its 1 sigma.
    pub lag_s: f64,
    pub sigma_lag_s: f64,
}

/// The settings of the prediction, from the config.
#[derive(Debug, Clone, Copy)]
pub struct Predictor {
    pub(super) geometry: Geometry,
    pub(super) elevation: Elevation,
    eta_sigma: f64,
    pub(super) update_s: f64,
    max_speed_mps: f64,
    max_accel_mps2: f64,
}

impl Predictor {
    pub fn from_config(config: &Config) -> Predictor {
        let (a, b, o) = (&config.array, &config.bearing, &config.orientation);
        // The height where one is configured; otherwise eta = 1, its doubt in the sigma.
        let (elevation, eta_sigma) = match (o.elevation, o.source_height_m) {
            (ElevationModel::Constant, _) | (_, SourceHeight::Fit) => {
                (Elevation::Constant(1.0), ETA_SIGMA)
            }
            (_, SourceHeight::Metres(h)) => (Elevation::Height(h), 0.0),
        };
        Predictor {
            geometry: Geometry {
                centre_m: config.bearing_origin_m(),
                sound_speed_mps: a.sound_speed_mps,
                remembering_factor: b.remembering_factor,
                gap_s: 1.5 * b.update_s,
                // Neither is read by a sight.
                gps_memory_factor: 1.0,
                gps_correlation_s: 0.0,
                lever_arm_sigma_m: DIMENSIONS_ARM_SIGMA_M,
                arm_change_m: [0.0, 0.0],
                terms: LINE_CHAIN_TERMS,
            },
            elevation,
            eta_sigma,
            update_s: b.update_s,
            max_speed_mps: config.live.max_ship_speed_mps,
            max_accel_mps2: o.max_ship_accel_mps2,
        }
    }

    /// The robust rms of the misfits, in sigmas, of `held`'s last [`BEARING_WINDOW_S`]
    /// of bearings against `ship` (its noise source at `arm_m` [forward, starboard] from
    /// its antenna) under `basis`; each bearing's misfit is that of its MUSIC peak nearest
    /// the prediction. None with fewer than [`MIN_PREDICTED_BEARINGS`] inside the track.
    pub fn misfit(
        &self,
        basis: &BearingBasis,
        ship: &Ship,
        arm_m: [f64; 2],
        held: &VecDeque<Bearing>,
    ) -> Option<f64> {
        let recent = recent_bearings(held);
        let bearings = held.range(held.len() - recent..);
        let epoch = held.get(held.len() - recent)?.timestamp_ns;
        let seconds = |ns: i64| (ns - epoch) as f64 * 1e-9;
        let track = self.ship_track(ship, arm_m, held, epoch, basis.lag_s.abs())?;
        let alpha = basis.orientation_deg.to_radians();
        let n = [alpha.sin(), alpha.cos()];
        let sigma_alpha = basis.sigma_deg.to_radians();
        let l = self.geometry.remembering_factor;
        let mut cursor = 0;
        let mut z: Vec<f64> = Vec::with_capacity(recent);
        for b in bearings {
            let t = seconds(b.timestamp_ns);
            let mut at = |t: f64| {
                self.geometry
                    .sight(&track, &mut cursor, t, basis.lag_s, n, self.elevation, 0.0)
                    .map(|s| (n[0] * s.qx + n[1] * s.qy, s))
            };
            let Some((now, sight)) = at(t) else {
                continue;
            };
            // The chain's memory trails the ship by lambda / (1 - lambda) updates.
            let (xi, rate) = match at(t - self.update_s) {
                Some((before, _)) => (
                    now - (now - before) * l / (1.0 - l),
                    (now - before) / self.update_s,
                ),
                None => (now, 0.0),
            };
            let var = self.variance(xi, rate, sight.r, sigma_alpha, basis.sigma_lag_s);
            let nearest = nearest_peak(b, xi);
            if nearest.is_finite() && var > 0.0 {
                z.push(nearest / var.sqrt());
            }
        }
        if z.len() < MIN_PREDICTED_BEARINGS {
            return None;
        }
        crate::base::stats::robust_sigma(&mut z)
    }
}

impl Predictor {
    /// The sine model's track of `ship` (its noise source at `arm_m`) over the span of
    /// `held` and [`FIX_MARGIN_S`] plus `lag_reach_s` either side, in seconds since
    /// `epoch_ns`.
    pub(super) fn ship_track(
        &self,
        ship: &Ship,
        arm_m: [f64; 2],
        held: &VecDeque<Bearing>,
        epoch_ns: i64,
        lag_reach_s: f64,
    ) -> Option<Track> {
        let newest = held.back()?.timestamp_ns;
        let margin_ns = ((FIX_MARGIN_S + lag_reach_s) * 1e9) as i64;
        let fixes: Vec<_> = ship
            .track
            .fixes()
            .filter(|f| {
                f.timestamp_ns >= epoch_ns - margin_ns && f.timestamp_ns <= newest + margin_ns
            })
            .collect();
        let mut track = Track::new(
            fixes.len(),
            self.max_speed_mps,
            self.max_accel_mps2,
            AIS_POSITION_SIGMA_M / 2.0,
            arm_m,
        );
        for f in &fixes {
            track.push((f.timestamp_ns - epoch_ns) as f64 * 1e-9, f.x_m, f.y_m);
        }
        track.contiguous();
        Some(track)
    }

    /// One over the sine model's sigma of a predicted xi, squared: `xi` predicted, moving
    /// at `rate` per second, `r` metres away, under an orientation of 1 sigma
    /// `sigma_alpha` radians and a lag of 1 sigma `sigma_lag_s`.
    pub(super) fn variance(
        &self,
        xi: f64,
        rate: f64,
        r: f64,
        sigma_alpha: f64,
        sigma_lag_s: f64,
    ) -> f64 {
        // The AIS position (the sine fit's sigma for it) and the lever arm from the
        // dimensions, as one isotropic error.
        let position_var = (AIS_POSITION_SIGMA_M / 2.0).powi(2)
            + DIMENSIONS_ARM_SIGMA_M[0].powi(2)
            + DIMENSIONS_ARM_SIGMA_M[1].powi(2);
        let across = (1.0 - xi * xi).max(0.0);
        XI_FLOOR * XI_FLOOR
            + sigma_alpha * sigma_alpha * across
            + (rate * sigma_lag_s).powi(2)
            + (xi * self.eta_sigma).powi(2)
            + position_var / (r * r) * across
    }
}

/// How many of `held`'s newest bearings are within [`BEARING_WINDOW_S`] of the newest.
pub(super) fn recent_bearings(held: &VecDeque<Bearing>) -> usize {
    let Some(newest) = held.back().map(|b| b.timestamp_ns) else {
        return 0;
    };
    let window_ns = (BEARING_WINDOW_S * 1e9) as i64;
    held.len() - held.partition_point(|b| b.timestamp_ns < newest - window_ns)
}

/// The distance from `xi` of the nearest of a bearing's MUSIC peaks.
pub(super) fn nearest_peak(bearing: &Bearing, xi: f64) -> f64 {
    std::iter::once(bearing.xi)
        .chain(bearing.other_peaks.as_slice().iter().map(|p| p.xi))
        .map(|x| (x - xi).abs())
        .fold(f64::INFINITY, f64::min)
}

impl TrafficEstimator {
    /// The orientation estimate the association predicts bearings from: that of the
    /// passes ended (since a change, if the passes show one, at the lag the passes before
    /// it know; neither measured again at the joint's lag nor keeping a turn reported
    /// before, as [`TrafficEstimator::estimate`] does), made again when a pass ends; None
    /// before there is one. The ships
    /// going on are left out: refitting them here, mid-run, moves their lag searches (on
    /// config/scenarios/traffic.toml it moved the final estimate by 0.08 deg).
    pub(super) fn bearing_basis(&mut self) -> Option<BearingBasis> {
        if self.basis.0 != Some(self.stats.passes) {
            let timed: Vec<TimedSolution> = self.passes.iter().map(|p| p.timed).collect();
            self.basis = (Some(self.stats.passes), basis_of(&timed));
        }
        self.basis.1
    }
}

/// The joint estimate of `passes` (those after a change, if they show one).
fn basis_of(passes: &[TimedSolution]) -> Option<BearingBasis> {
    let change = detect_change(passes);
    let solutions: Vec<ShipSolution> = passes
        .iter()
        .filter(|t| change.is_none_or(|c| c.is_after(t)))
        .map(|t| t.solution)
        .collect();
    let prior = change.and_then(|c| lag_before(&c, passes));
    let j = combine_ships_with(&solutions, prior)?;
    let basis = BearingBasis {
        orientation_deg: j.orientation_deg,
        sigma_deg: j.sigma_deg,
        lag_s: j.lag_s,
        sigma_lag_s: j.sigma_lag_s,
    };
    [j.orientation_deg, j.sigma_deg, j.lag_s, j.sigma_lag_s]
        .iter()
        .all(|v| v.is_finite())
        .then_some(basis)
}
