//! The orientation all ships share, before there is an estimate (issue 15 item 4's second
//! way): each line's recent bearing track is scored against each ship's geometry over a
//! grid of orientations and lags, the one unknown pair every ship shares. A line is judged
//! against the orientations the *other* lines agree on (leave one out), so that no line
//! confirms itself: with one free angle, any bearing track fits some ship somewhere.
//!
//! The score of a (line, ship) at (orientation, lag) is the sum over the line's bearings
//! of their squared misfits in sigmas (`Predictor::variance`), each capped at
//! `MISS_Z^2`, so that a bearing of another source costs the same wherever it points. A
//! line's score is its best ship's (its own ship's when it is tied). The orientations a
//! line is judged at are the local minima of the other lines' summed scores (profiled
//! over the lag) within [`NEAR_OPTIMAL_Z2`] of the lowest, each supported by a tied line
//! that its score explains, or by two untied lines explained by two different ships.
//! Two minima alike (ships placed as mirror images about the array's axis) leave both
//! open, and the Doppler decides, as without bearings.

use std::collections::VecDeque;

use super::association::RETRY_S;
use super::predicted::{
    nearest_peak, recent_bearings, BearingBasis, Predictor, MIN_PREDICTED_BEARINGS, MISS_Z,
};
use super::{Association, TrafficEstimator};
use crate::bearing::Bearing;
use crate::orientation::sine::Track;
use crate::ships::Fleet;

/// The orientation grid's step, degrees.
pub const SCAN_STEP_DEG: f64 = 2.0;
/// The lag grid's step over `orientation.lag_window_s`, seconds: on one straight leg the
/// lag and the orientation trade at about 0.44 deg per second, so half a step is about
/// the orientation grid's step.
pub const SCAN_LAG_STEP_S: f64 = 5.0;
/// Bearings of a line scored, evenly spaced over its last `BEARING_WINDOW_S`.
pub const SCAN_BEARINGS: usize = 30;
/// A bearing's squared misfit counts at most this.
const Z2_CAP: f64 = MISS_Z * MISS_Z;
/// A line is explained at an (orientation, lag) where its bearings' mean capped squared
/// misfit is within this (about 1 for bearings that fit, `MISS_Z^2` for those that miss).
pub const EXPLAINED_MEAN_Z2: f64 = 4.0;
/// Minima of the summed scores within this of the lowest are kept: a line of
/// `MIN_PREDICTED_BEARINGS` bearings that fits at one and misses at the other.
pub const NEAR_OPTIMAL_Z2: f64 = Z2_CAP * MIN_PREDICTED_BEARINGS as f64;
/// Each bearing is scored at the grid points within this of where its peaks put the
/// orientation (the misfit's sigma, the centre's offset and the memory's trail are
/// within it), degrees; elsewhere its misfit is capped.
const ARC_DEG: f64 = 12.0;
/// Minima closer than this many grid steps are one.
const MERGE_STEPS: usize = 3;

/// One line's scores.
struct LineScan {
    line: u32,
    tied: bool,
    /// Bearings scored.
    bearings: usize,
    /// Per ship scored: (MMSI, score over the grid, lag-major).
    ships: Vec<(u32, Vec<f64>)>,
}

/// The scores of every line with enough recent bearings, made at one time.
pub(super) struct OrientationScan {
    lags: Vec<f64>,
    /// (sin, cos) of each orientation on the grid.
    normals: Vec<[f64; 2]>,
    lines: Vec<LineScan>,
    /// The newest bearing's time when it was made, acquisition-clock ns.
    pub made_ns: i64,
}

impl OrientationScan {
    /// The scores of `lines` ((id, tied, the ships its Doppler leaves open, held
    /// bearings)) against those ships of `fleet` (a tied line's own only): a line is
    /// scored only against ships its Doppler has not ruled out, or one that follows no
    /// ship (a boat without AIS) would be explained by some ship at some orientation.
    pub fn new<'a>(
        predictor: &Predictor,
        fleet: &Fleet,
        lag_window_s: [f64; 2],
        lines: impl Iterator<Item = (u32, bool, &'a [u32], &'a VecDeque<Bearing>)>,
        made_ns: i64,
    ) -> OrientationScan {
        let steps = (360.0 / SCAN_STEP_DEG).round() as usize;
        let normals = (0..steps)
            .map(|i| {
                let a = (i as f64 * SCAN_STEP_DEG).to_radians();
                [a.sin(), a.cos()]
            })
            .collect();
        let [lo, hi] = lag_window_s;
        let lags = crate::orientation::sine::lag_grid(lo, hi, SCAN_LAG_STEP_S).collect();
        let mut scan = OrientationScan {
            lags,
            normals,
            lines: Vec::new(),
            made_ns,
        };
        for (line, tied, open, held) in lines {
            let mut ships = Vec::new();
            let mut bearings = 0;
            for ship in open.iter().filter_map(|&m| fleet.ship(m)) {
                let (arm, _) = ship.source_offset_m(fleet.config());
                if let Some((n, score)) = scan.score(predictor, ship, arm, held) {
                    bearings = n;
                    ships.push((ship.mmsi, score));
                }
            }
            if !ships.is_empty() {
                scan.lines.push(LineScan {
                    line,
                    tied,
                    bearings,
                    ships,
                });
            }
        }
        scan
    }

    /// The score grid of `held`'s recent bearings against `ship` (its source at `arm_m`),
    /// with the count of bearings scored; None with fewer than `MIN_PREDICTED_BEARINGS`
    /// recent bearings or a track that covers none.
    fn score(
        &self,
        predictor: &Predictor,
        ship: &crate::ships::Ship,
        arm_m: [f64; 2],
        held: &VecDeque<Bearing>,
    ) -> Option<(usize, Vec<f64>)> {
        let recent = recent_bearings(held);
        if recent < MIN_PREDICTED_BEARINGS {
            return None;
        }
        let start = held.len() - recent;
        let epoch = held.get(start)?.timestamp_ns;
        let reach = self.lags.iter().fold(0.0f64, |m, l| m.max(l.abs()));
        let track = predictor.ship_track(ship, arm_m, held, epoch, reach)?;
        let stride = recent.div_ceil(SCAN_BEARINGS);
        let chosen: Vec<&Bearing> = held.range(start..).step_by(stride).collect();
        let alphas = self.normals.len();
        // Every bearing starts capped; where it fits, its misfit takes the cap's place.
        let mut grid = vec![Z2_CAP * chosen.len() as f64; self.lags.len() * alphas];
        let mut covered = false;
        let mut touched: Vec<usize> = Vec::new();
        let mut best: Vec<f64> = vec![Z2_CAP; alphas];
        let l = predictor.geometry.remembering_factor;
        let trail = l / (1.0 - l);
        for (j, &lag) in self.lags.iter().enumerate() {
            let (mut c_now, mut c_before) = (0, 0);
            for b in &chosen {
                let t = (b.timestamp_ns - epoch) as f64 * 1e-9;
                let Some(now) = source_point(predictor, &track, &mut c_now, t, lag) else {
                    continue;
                };
                let before = source_point(
                    predictor,
                    &track,
                    &mut c_before,
                    t - predictor.update_s,
                    lag,
                );
                covered = true;
                // The orientations where each peak fits, from the direction to the source.
                let phi = now.p[0].atan2(now.p[1]);
                for peak in
                    std::iter::once(b.xi).chain(b.other_peaks.as_slice().iter().map(|p| p.xi))
                {
                    let off = peak.clamp(-1.0, 1.0).acos();
                    for centre in [phi + off, phi - off] {
                        let first = ((centre.to_degrees() - ARC_DEG) / SCAN_STEP_DEG).ceil();
                        let last = ((centre.to_degrees() + ARC_DEG) / SCAN_STEP_DEG).floor();
                        for k in first as i64..=last as i64 {
                            let i = k.rem_euclid(alphas as i64) as usize;
                            if best[i] < Z2_CAP || touched.contains(&i) {
                                continue;
                            }
                            touched.push(i);
                            let n = self.normals[i];
                            let xi_now = now.xi(n, predictor.geometry.centre_m);
                            let (xi, rate) = match &before {
                                Some(p) => {
                                    let xi_before = p.xi(n, predictor.geometry.centre_m);
                                    (
                                        xi_now - (xi_now - xi_before) * trail,
                                        (xi_now - xi_before) / predictor.update_s,
                                    )
                                }
                                None => (xi_now, 0.0),
                            };
                            let var = predictor.variance(
                                xi,
                                rate,
                                now.r,
                                (0.5 * SCAN_STEP_DEG).to_radians(),
                                0.5 * SCAN_LAG_STEP_S,
                            );
                            best[i] = (nearest_peak(b, xi).powi(2) / var).min(Z2_CAP);
                        }
                    }
                }
                let row = &mut grid[j * alphas..(j + 1) * alphas];
                for &i in &touched {
                    row[i] -= Z2_CAP - best[i];
                    best[i] = Z2_CAP;
                }
                touched.clear();
            }
        }
        covered.then_some((chosen.len(), grid))
    }

    /// The orientations (with their lags) the lines other than `line` agree on, as bases
    /// for judging `line`'s bearings; empty where no supported one stands out.
    pub fn bases_without(&self, line: u32) -> Vec<BearingBasis> {
        let alphas = self.normals.len();
        let others: Vec<&LineScan> = self.lines.iter().filter(|l| l.line != line).collect();
        if others.is_empty() {
            return Vec::new();
        }
        // Each line's best ship's score, summed; then the best lag per orientation.
        let mut sum = vec![0.0; self.lags.len() * alphas];
        for l in &others {
            for (cell, s) in sum.iter_mut().enumerate() {
                *s += l
                    .ships
                    .iter()
                    .map(|(_, g)| g[cell])
                    .fold(f64::INFINITY, f64::min);
            }
        }
        let profile: Vec<(f64, usize)> = (0..alphas)
            .map(|i| {
                (0..self.lags.len())
                    .map(|j| (sum[j * alphas + i], j))
                    .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
            })
            .collect();
        let lowest = profile.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        // Local minima (the first of a plateau), near the lowest, supported.
        let mut minima: Vec<usize> = (0..alphas)
            .filter(|&i| {
                let (prev, next) = ((i + alphas - 1) % alphas, (i + 1) % alphas);
                let v = profile[i].0;
                v < profile[prev].0 && v <= profile[next].0 && v <= lowest + NEAR_OPTIMAL_Z2
            })
            .filter(|&i| supported(&others, profile[i].1 * alphas + i))
            .collect();
        minima.sort_by(|&a, &b| profile[a].0.total_cmp(&profile[b].0));
        let mut kept: Vec<usize> = Vec::new();
        for i in minima {
            let apart = |k: usize| {
                let d = i.abs_diff(k);
                d.min(alphas - d) > MERGE_STEPS
            };
            if kept.iter().all(|&k| apart(k)) {
                kept.push(i);
            }
        }
        kept.iter()
            .map(|&i| {
                // A parabola through the neighbours places the minimum between grid points.
                let (prev, next) = ((i + alphas - 1) % alphas, (i + 1) % alphas);
                let (a, b, c) = (profile[prev].0, profile[i].0, profile[next].0);
                let curve = a - 2.0 * b + c;
                let shift = if curve > 0.0 {
                    (0.5 * (a - c) / curve).clamp(-0.5, 0.5)
                } else {
                    0.0
                };
                let deg = (i as f64 + shift) * SCAN_STEP_DEG;
                BearingBasis {
                    orientation_deg: (deg + 180.0).rem_euclid(360.0) - 180.0,
                    sigma_deg: 0.5 * SCAN_STEP_DEG,
                    lag_s: self.lags[profile[i].1],
                    sigma_lag_s: 0.5 * SCAN_LAG_STEP_S,
                }
            })
            .collect()
    }
}

impl TrafficEstimator {
    /// The orientations to judge `line` at before there is an estimate: those the other
    /// lines' bearing tracks agree on, from a scan made at most `RETRY_S` before `now_ns`.
    pub(super) fn scan_bases(&mut self, line: u32, now_ns: i64) -> Vec<BearingBasis> {
        let fresh = self
            .scan
            .as_ref()
            .is_some_and(|s| ((now_ns - s.made_ns) as f64) * 1e-9 < RETRY_S);
        if !fresh {
            let lines = self.lines.iter().map(|l| {
                let tied = matches!(l.association, Association::Ship(_));
                (l.id, tied, l.open_ships.as_slice(), &l.held)
            });
            self.scan = Some(OrientationScan::new(
                &self.rule.predictor,
                &self.fleet,
                self.config.orientation.lag_window_s,
                lines,
                now_ns,
            ));
            self.stats.orientation_scans += 1;
        }
        self.scan
            .as_ref()
            .map_or_else(Vec::new, |s| s.bases_without(line))
    }
}

/// Whether the lines' scores at grid cell `cell` explain a tied line, or two untied lines
/// by two different ships.
fn supported(lines: &[&LineScan], cell: usize) -> bool {
    let mut untied_ship: Option<u32> = None;
    for l in lines {
        let Some((mmsi, score)) = l
            .ships
            .iter()
            .map(|(m, g)| (*m, g[cell]))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            continue;
        };
        if score > EXPLAINED_MEAN_Z2 * l.bearings as f64 {
            continue;
        }
        if l.tied {
            return true;
        }
        match untied_ship {
            Some(m) if m != mmsi => return true,
            _ => untied_ship = Some(mmsi),
        }
    }
    false
}

/// Where the source is at a bearing, relative to sensor 0 and horizontal, and its slant
/// range: enough to give the xi of any orientation.
struct SourcePoint {
    p: [f64; 2],
    /// The slant range's squared vertical part (the height model's h^2; 0 otherwise).
    h2: f64,
    r: f64,
}

impl SourcePoint {
    /// The xi the subarray centre `centre_m` along `n` sees: n . (p - c n) / |p - c n|
    /// (the sight's own formula, `Geometry::sight`, at eta = 1 without Doppler).
    fn xi(&self, n: [f64; 2], centre_m: f64) -> f64 {
        let (dx, dy) = (self.p[0] - centre_m * n[0], self.p[1] - centre_m * n[1]);
        (n[0] * dx + n[1] * dy) / (dx * dx + dy * dy + self.h2).sqrt()
    }
}

/// The source point of the bearing at `t` (seconds since the track's epoch) at `lag`: a
/// sight along North undone (its centre added back). The emission time moves with the
/// orientation by at most twice the centre's offset over c (15 ms at 11 m): a decimetre
/// of a ship's track, 1e-4 in xi at 900 m, a hundredth of the misfit's sigma.
fn source_point(
    predictor: &Predictor,
    track: &Track,
    cursor: &mut usize,
    t: f64,
    lag: f64,
) -> Option<SourcePoint> {
    let north = [0.0, 1.0];
    let s = predictor
        .geometry
        .sight(track, cursor, t, lag, north, predictor.elevation, 0.0)?;
    let c = predictor.geometry.centre_m;
    let (dx, dy) = (s.qx * s.r, s.qy * s.r);
    Some(SourcePoint {
        p: [dx + c * north[0], dy + c * north[1]],
        h2: (s.r * s.r - dx * dx - dy * dy).max(0.0),
        r: s.r,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orientation::sine::Elevation;

    /// The scan's xi of any orientation from one sight is the sight's own at that
    /// orientation (the centre's offset, the height model), to the emission time's move
    /// (measured 3e-5 at most; without the centre's offset the error would be 1e-2).
    #[test]
    fn a_source_point_gives_the_sights_xi_at_every_orientation() {
        let config = crate::traffic::tests::config();
        let mut predictor = Predictor::from_config(&config);
        predictor.geometry.centre_m = 11.0;
        for elevation in [Elevation::Constant(1.0), Elevation::Height(40.0)] {
            predictor.elevation = elevation;
            let mut track = Track::new(64, 20.0, 1.0, 5.0, [0.0, 0.0]);
            for k in 0..40 {
                let t = 10.0 * k as f64;
                track.push(t, -900.0 + 6.0 * t, 350.0 + 1.5 * t);
            }
            track.contiguous();
            let mut cursor = 0;
            let point = source_point(&predictor, &track, &mut cursor, 150.0, 2.0).unwrap();
            for deg in [-170.0, -35.2, 0.0, 44.0, 91.0, 179.0] {
                let a: f64 = f64::to_radians(deg);
                let n = [a.sin(), a.cos()];
                let mut cursor = 0;
                let s = predictor
                    .geometry
                    .sight(&track, &mut cursor, 150.0, 2.0, n, elevation, 0.0)
                    .unwrap();
                let want = n[0] * s.qx + n[1] * s.qy;
                let got = point.xi(n, predictor.geometry.centre_m);
                assert!((got - want).abs() < 1e-4, "{deg}: {got} {want}");
            }
        }
    }
}
