//! Which MUSIC peak of a bearing is the calibration ship's (issue 12 item 3). A bearing
//! carries every peak MUSIC found (strongest first); another ship louder on one
//! frequency takes that frequency's strongest peak, and the calibration ship is then a
//! weaker one, or absent.
//!
//! - Once there is a combined estimate (all frequencies), the peak of each bearing is the
//!   one nearest the bearing it predicts for the bearing's time, within `GATE_SIGMAS` of
//!   that bearing's expected error (the peak's Cramer-Rao variance, the GPS term at its
//!   range, the combined orientation's own uncertainty and the fit's residual).
//! - Before, the bearings of one update (one timestamp, every frequency) are chosen
//!   together: the calibration ship is where the frequencies agree. The cluster of peaks
//!   that the most frequencies share (each within `AGREE_SIGMAS` of the seed peak's and
//!   their own errors) wins; ties go to the cluster with more strongest peaks, then the
//!   higher peaks. A frequency without a peak in the cluster is left out of that update.
//!   Where no two frequencies agree (one frequency configured, or one bearing in the
//!   update), each keeps its strongest peak, as before.
//!
//! A bearing none of whose peaks passes is counted (`SineStats::bearings_no_peak`) and
//! left out. The estimator holds the bearings of an update until the update is complete
//! ([`Pending`]): the chain hands the frequencies of one update one after another, in
//! config order, so the update is complete at its last frequency, or at the first bearing
//! of a newer update when a frequency gave none.

use super::lag::{Elevation, Geometry};
use super::smoothed_track::Track;
use super::weights::gps_variance;
use super::{SineEstimator, SineRecord};
use crate::bearing::{Bearing, MAX_OTHER_PEAKS};
use crate::orientation::journal_record::SineBearing;

/// Peaks a bearing carries: the strongest and the others.
pub const MAX_PEAKS: usize = MAX_OTHER_PEAKS + 1;
/// A peak is the predicted bearing's within this many sigmas of its expected error.
pub const GATE_SIGMAS: f64 = 4.0;
/// Peaks of two frequencies of one update agree within this many sigmas of their errors.
pub const AGREE_SIGMAS: f64 = 4.0;
/// The smallest tolerance, in xi, of either test: what the variances leave out at high
/// SNR (MUSIC's bias beside another source, the memory of a moving ship, the model's
/// residual), measured below 2e-3 on the time-domain runs; well inside the beam (0.17 in
/// xi at 444 Hz on 19 sensors), so two ships this close are one peak anyway.
pub const TOLERANCE_FLOOR_XI: f64 = 5e-3;

/// One peak as the choice sees it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Candidate {
    pub xi: f64,
    /// Its expected error variance as a single source (Cramer-Rao, `CrbModel`).
    pub var: f64,
    /// Its share of the update's tonal power, in (0, 1]; 1 when not known.
    pub power_share: f64,
}

/// The peaks of one bearing, strongest first.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Candidates {
    pub peaks: [Candidate; MAX_PEAKS],
    pub len: usize,
}

impl Candidates {
    /// The peaks of `bearing`, with their variances from `var(eigen_ratio_db)` (the
    /// strongest's the bearing's eigen ratio, the others' their own where known).
    pub fn of(bearing: &Bearing, var: impl Fn(f64) -> f64) -> Candidates {
        let others = bearing.other_peaks.as_slice();
        let known = others.iter().all(|p| p.relative_power > 0.0);
        let total = 1.0 + others.iter().map(|p| p.relative_power).sum::<f64>();
        let mut c = Candidates::default();
        c.peaks[0] = Candidate {
            xi: bearing.xi,
            var: var(bearing.eigen_ratio_db),
            power_share: if known { 1.0 / total } else { 1.0 },
        };
        c.len = 1;
        for p in others.iter().take(MAX_PEAKS - 1) {
            let ratio = if p.eigen_ratio_db > 0.0 {
                p.eigen_ratio_db
            } else {
                bearing.eigen_ratio_db
            };
            c.peaks[c.len] = Candidate {
                xi: p.xi,
                var: var(ratio),
                power_share: if known { p.relative_power / total } else { 1.0 },
            };
            c.len += 1;
        }
        c
    }

    pub fn as_slice(&self) -> &[Candidate] {
        &self.peaks[..self.len]
    }
}

/// A bearing's predicted value and the variance of the prediction (everything but the
/// peak's own error).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    pub xi: f64,
    pub var: f64,
}

/// The peak nearest `p` within [`GATE_SIGMAS`] of the combined error (with the floor),
/// or None.
pub fn nearest_within(c: &Candidates, p: Prediction) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (k, peak) in c.as_slice().iter().enumerate() {
        let d = (peak.xi - p.xi).abs();
        let tol = tolerance(GATE_SIGMAS, peak.var + p.var);
        if d <= tol && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, k));
        }
    }
    best.map(|(_, k)| k)
}

fn tolerance(sigmas: f64, var: f64) -> f64 {
    let v = if var.is_finite() { var.max(0.0) } else { 0.0 };
    (sigmas * v.sqrt()).max(TOLERANCE_FLOOR_XI)
}

/// The choice across the frequencies of one update: `groups[i]` the peaks of frequency
/// i's bearing (None: no bearing this update); `out[i]` the peak taken (None: left out,
/// or no bearing). Returns whether two or more frequencies agreed (else each took its
/// strongest).
pub fn agree(groups: &[Option<Candidates>], out: &mut [Option<usize>]) -> bool {
    out.fill(None);
    // (frequencies, strongest peaks, sum of shares) of the best seed, and the seed.
    let mut best: Option<((usize, usize, f64), usize, usize)> = None;
    for (i, g) in groups.iter().enumerate() {
        let Some(g) = g else { continue };
        for (k, seed) in g.as_slice().iter().enumerate() {
            let mut score = (1, usize::from(k == 0), seed.power_share);
            for (j, h) in groups.iter().enumerate() {
                let Some(h) = h else { continue };
                if j == i {
                    continue;
                }
                if let Some(q) = match_peak(seed, h) {
                    score.0 += 1;
                    score.1 += usize::from(q == 0);
                    score.2 += h.peaks[q].power_share;
                }
            }
            let better = best.is_none_or(|(b, _, _)| {
                (score.0, score.1) > (b.0, b.1)
                    || ((score.0, score.1) == (b.0, b.1) && score.2 > b.2)
            });
            if better {
                best = Some((score, i, k));
            }
        }
    }
    let Some(((count, _, _), i, k)) = best else {
        return false;
    };
    if count < 2 {
        for (o, g) in out.iter_mut().zip(groups) {
            *o = g.as_ref().map(|_| 0);
        }
        return false;
    }
    let seed = groups[i].as_ref().map(|g| g.peaks[k]).unwrap_or_default();
    for (j, (o, h)) in out.iter_mut().zip(groups).enumerate() {
        let Some(h) = h else { continue };
        *o = if j == i {
            Some(k)
        } else {
            match_peak(&seed, h)
        };
    }
    true
}

/// The peak of `h` nearest `seed` within [`AGREE_SIGMAS`] of their errors.
fn match_peak(seed: &Candidate, h: &Candidates) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for (q, p) in h.as_slice().iter().enumerate() {
        let d = (p.xi - seed.xi).abs();
        if d <= tolerance(AGREE_SIGMAS, p.var + seed.var) && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, q));
        }
    }
    best.map(|(_, q)| q)
}

/// The bearings of one update held until it is complete, in slots allocated up front
/// (one per configured frequency).
#[derive(Debug, Clone)]
pub struct Pending {
    pub t_ns: Option<i64>,
    pub slots: Vec<Option<Bearing>>,
}

impl Pending {
    pub fn new(frequencies: usize) -> Pending {
        Pending {
            t_ns: None,
            slots: vec![None; frequencies],
        }
    }

    /// Whether bearing `b` of frequency `i` belongs to another update than the one held
    /// (so the one held is complete): another timestamp, or its slot taken.
    pub fn ends_with(&self, i: usize, b: &Bearing) -> bool {
        self.t_ns.is_some_and(|t| t != b.timestamp_ns)
            || self.slots.get(i).is_some_and(Option::is_some)
    }

    pub fn put(&mut self, i: usize, b: &Bearing) {
        if let Some(slot) = self.slots.get_mut(i) {
            *slot = Some(*b);
            self.t_ns = Some(b.timestamp_ns);
        }
    }

    pub fn is_full(&self) -> bool {
        self.slots.iter().all(Option::is_some)
    }

    pub fn is_empty(&self) -> bool {
        self.t_ns.is_none()
    }
}

/// The bearing the combined estimate predicts at `t` s (since the epoch) for a fit of
/// elevation factor `eta`, lag `lag_s` and residual `rms_xi`, with `sigma_alpha_rad` the
/// combined orientation's sigma: m = eta n(alpha) on the track's sight at that time,
/// moved back by the chain's memory (the remembered covariance trails the ship by
/// lambda / (1 - lambda) updates on average), and the prediction's variance (the GPS
/// error at the sight's range, the orientation's uncertainty across the line of sight,
/// the lag's through the bearing's rate, the elevation factor's, and the fit's
/// residual). None where the track does not reach the time.
#[allow(clippy::too_many_arguments)]
pub fn predict(
    geometry: &Geometry,
    track: &Track,
    cursor: &mut usize,
    t: f64,
    update_s: f64,
    alpha_deg: f64,
    sigma_alpha_rad: f64,
    eta: f64,
    elevation: Elevation,
    lag_s: f64,
    rms_xi: f64,
    gps_sigma_m: f64,
    sigma_lag_s: f64,
    sigma_eta: f64,
) -> Option<Prediction> {
    let (u, v) = alpha_deg.to_radians().sin_cos();
    let n = [u, v];
    let m = [eta * u, eta * v];
    let at = |t: f64, cursor: &mut usize| {
        geometry
            .sight(track, cursor, t, lag_s, n, elevation, 0.0)
            .map(|s| (m[0] * s.qx + m[1] * s.qy, s))
    };
    let (now, s) = at(t, cursor)?;
    let l = geometry.remembering_factor;
    let (xi, rate) = match at(t - update_s, cursor) {
        Some((before, _)) if l > 0.0 => (
            now - (now - before) * l / (1.0 - l),
            (now - before) / update_s,
        ),
        Some((before, _)) => (now, (now - before) / update_s),
        _ => (now, 0.0),
    };
    let across = (eta * eta - xi * xi).max(0.0);
    let var = gps_variance(gps_sigma_m, s.r, eta, xi, s.interp)
        + sigma_alpha_rad * sigma_alpha_rad * across
        + (rate * sigma_lag_s).powi(2)
        + (xi / eta.max(0.1) * sigma_eta).powi(2)
        + rms_xi * rms_xi;
    Some(Prediction {
        xi: xi.clamp(-1.0, 1.0),
        var,
    })
}

impl SineEstimator {
    /// Chooses the peak of every bearing of the update held and takes them (a bearing
    /// with no peak passing is counted and left out). Returns how many enter the fit at
    /// once.
    pub(super) fn decide_pending(&mut self) -> usize {
        if self.pending.is_empty() {
            return 0;
        }
        self.pending.t_ns = None;
        let crb = self.crb;
        for (c, slot) in self.candidates.iter_mut().zip(&self.pending.slots) {
            *c = slot.map(|b| {
                Candidates::of(&b, |ratio| crb.variance(b.frequency_hz, ratio, b.snapshots))
            });
        }
        let agreed = agree(&self.candidates, &mut self.choice);
        let mut by_prediction = 0;
        if self.combined.is_some() {
            for i in 0..self.candidates.len() {
                let Some(c) = self.candidates[i] else {
                    continue;
                };
                let t_ns = self.pending.slots[i].map_or(0, |b| b.timestamp_ns);
                if let Some(p) = self.combined_prediction(t_ns) {
                    self.choice[i] = nearest_within(&c, p);
                    by_prediction += 1;
                }
            }
        }
        let mut entered = 0;
        for i in 0..self.choice.len() {
            let Some(b) = self.pending.slots[i].take() else {
                continue;
            };
            let (Some(k), Some(c)) = (self.choice[i], self.candidates[i]) else {
                self.sine_stats.bearings_no_peak += 1;
                continue;
            };
            let peak = c.peaks[k];
            let taken = SineBearing {
                frequency_index: i,
                t_ns: b.timestamp_ns,
                xi: peak.xi,
                strongest_xi: b.xi,
                var: peak.var,
                power: if self.settings.geometry.terms.power_weights {
                    b.signal_power * peak.power_share
                } else {
                    f64::NAN
                },
            };
            self.take_bearing(&taken);
            if self.journaling {
                self.journal.push(SineRecord::Bearing(taken));
            }
            entered += usize::from(self.covered(b.timestamp_ns));
        }
        self.sine_stats.peaks_by_prediction += by_prediction;
        if agreed {
            self.sine_stats.updates_agreed += 1;
        }
        self.sync_stats();
        entered
    }

    /// The bearing the combined estimate predicts at `t_ns` ([`predict`]), with the mean
    /// elevation, lag and residual of the fits in the combination: a frequency's own fit
    /// may be the one gone wrong (its bearings taken from the other ship before the
    /// combination existed), and a gate on its own prediction would keep it wrong.
    fn combined_prediction(&mut self, t_ns: i64) -> Option<Prediction> {
        let c = self.combined?;
        let epoch = self.epoch_ns?;
        let (mut n, mut eta, mut lag, mut rms, mut s_lag, mut s_eta) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        // The fits share one elevation model (`staged_fit::height_chosen`): its mean.
        let (mut height, mut heights) = (0.0, 0.0);
        for (k, &j) in self.entry_index.iter().enumerate() {
            if let (true, Some(f)) = (c.included & (1 << k) != 0, self.fits[j]) {
                n += 1.0;
                if let Some(h) = f.elevation.height_m() {
                    height += h;
                    heights += 1.0;
                }
                eta += f.eta;
                lag += f.lag_s;
                rms += f.rms_xi;
                s_lag += f.unc.sigma_lag_s;
                s_eta += f.unc.sigma_eta;
            }
        }
        if n == 0.0 {
            return None;
        }
        let (eta, lag, rms) = (eta / n, lag / n, rms / n);
        let elevation = if heights > 0.0 {
            Elevation::Height(height / heights)
        } else {
            Elevation::Constant(eta)
        };
        self.track.contiguous();
        predict(
            &self.settings.geometry,
            &self.track,
            &mut self.track_cursor,
            (t_ns - epoch) as f64 * 1e-9,
            self.update_s,
            c.alpha_deg,
            c.sigma_deg.to_radians(),
            eta,
            elevation,
            lag,
            rms,
            self.settings.gps_sigma_m,
            s_lag / n,
            s_eta / n,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cands(xis: &[f64]) -> Option<Candidates> {
        let mut c = Candidates::default();
        for (k, &xi) in xis.iter().enumerate() {
            c.peaks[k] = Candidate {
                xi,
                var: 1e-6,
                power_share: 1.0 / xis.len() as f64,
            };
        }
        c.len = xis.len();
        Some(c)
    }

    #[test]
    fn the_peak_the_frequencies_share_is_taken() {
        // Another ship at -0.6 louder on the second frequency: the weaker peak there agrees
        // with the other two.
        let groups = [cands(&[0.3]), cands(&[-0.6, 0.301]), cands(&[0.299, -0.6])];
        let mut out = [None; 3];
        assert!(agree(&groups, &mut out));
        assert_eq!(out, [Some(0), Some(1), Some(0)]);
        // The second frequency hears only the other ship: it is left out.
        let groups = [cands(&[0.3]), cands(&[-0.6]), cands(&[0.299])];
        assert!(agree(&groups, &mut out));
        assert_eq!(out, [Some(0), None, Some(0)]);
        // Both ships on every frequency, the calibration ship strongest on two: it wins the
        // tie on count by its strongest peaks.
        let groups = [
            cands(&[0.3, -0.6]),
            cands(&[-0.6, 0.3]),
            cands(&[0.3, -0.6]),
        ];
        assert!(agree(&groups, &mut out));
        assert_eq!(out, [Some(0), Some(1), Some(0)]);
        // One frequency, or none agreeing: each its strongest.
        assert!(!agree(&[cands(&[-0.6, 0.3])], &mut out[..1]));
        assert_eq!(out[0], Some(0));
        let groups = [cands(&[0.3]), None, cands(&[-0.2])];
        assert!(!agree(&groups, &mut out));
        assert_eq!(out, [Some(0), None, Some(0)]);
    }

    #[test]
    fn the_prediction_gates_the_peaks() {
        let c = cands(&[-0.6, 0.31]).unwrap();
        let p = |xi, var| Prediction { xi, var };
        assert_eq!(nearest_within(&c, p(0.3, 1e-4)), Some(1));
        // 0.01 off with a sigma of 1.4e-3 (1e-6 + 1e-6): beyond 4 sigma and the floor.
        assert_eq!(nearest_within(&c, p(0.3, 1e-6)), None);
        assert_eq!(nearest_within(&c, p(-0.598, 1e-6)), Some(0));
    }
}
