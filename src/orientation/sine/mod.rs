//! The sine-space estimator (`orientation.method = "sine"`, the default).
//!
//! INTERFACE.md section 1: xi = eta (n . q) for the unit vector q from the point where MUSIC
//! measures (the subarray centre) to the source, so xi_i = m . q_i with m = eta n. For a
//! trial lag every bearing's q_i comes from the track at its emission time, and m is a 2 x 2
//! weighted least-squares solve (`frequency_fit`); the lag is refined continuously on the weighted
//! residual (`lag`); weights are the bearings' Cramer-Rao variances (`weights`) revised by a
//! robust loss; the interval comes from the covariance of (m, lag) (`uncertainty`) and
//! the lever arm's uncertainty (`arm_response`); the
//! frequencies are combined weighted by their own variances (`combine`). No side is needed: xi does
//! not depend on it. The estimator keeps every bearing and fix (up to the configured caps,
//! allocated at start) and refits when asked after new bearings: pure and synchronous,
//! nothing allocated once built. Its journal is its own run (`SineRecord`): re-applied it
//! rebuilds the same state, refits included.

use crate::base::events;

mod arm_response;
mod combine;
mod estimate_out;
mod frequency_fit;
mod lag;
mod lag_profile;
pub mod memory;
pub mod next_leg;
mod peak_choice;
mod pictures;
mod resume;
mod smoothed_track;
mod staged_fit;
pub mod terms;
mod uncertainty;
mod weights;
mod workspace;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_lag_elevation;
#[cfg(test)]
mod tests_next_leg;

use std::collections::VecDeque;

use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{Config, ElevationModel, Method};
use crate::orientation::error::OrientationError;
use crate::orientation::estimate::{
    frequency_index, Estimate, EstimateDetail, FrequencyDetail, FrequencyEstimate,
};
use crate::orientation::journal_record::{SineBearing, SineRecord};
use crate::orientation::stats::{EstimatorStats, FixOrder, StatsDetail};

use frequency_fit as fit;
use smoothed_track as track;

pub use crate::orientation::stats::SineStats;
pub use combine::{combine, Combined, Entry, CHI2_1_999};
pub use frequency_fit::{FrequencyFit, Settings, Stored};
pub use lag::{grid as lag_grid, Elevation, Geometry};
pub use lag_profile::{LagProfile, CHI2_1_95};
pub use memory::MemoryModel;
pub use smoothed_track::{Track, TrackStats};
pub use uncertainty::{Uncertainty, Z95};
pub use weights::CrbModel;

/// How the sine method combines frequencies.
pub const SINE_COMBINATION: &str = "mean of per-frequency orientations weighted by their \
    own variances, the GPS and lever-arm share common; a frequency beyond chi-square(1) 99.9% of the \
    others is left out";

#[derive(Debug, Clone)]
pub struct SineEstimator {
    settings: Settings,
    crb: CrbModel,
    update_s: f64,
    /// `orientation.target_ci_deg` (the estimate's `progress`).
    target_ci_deg: f64,
    frequencies_hz: Vec<f64>,
    bearings: Vec<VecDeque<Stored>>,
    bearings_kept: usize,
    track: Track,
    /// Where the prediction of the newest bearing last read the track.
    track_cursor: usize,
    epoch_ns: Option<i64>,
    ws: fit::Workspace,
    /// A second workspace, once [`Self::set_parallel_refit`] asked for refits on two
    /// threads.
    spare_ws: Option<fit::Workspace>,
    /// Per frequency: MUSIC's peak of a remembered covariance, and the solution the
    /// bearings' stored shifts were computed at.
    memory: Vec<MemoryModel>,
    shift_basis: Vec<Option<fit::ShiftBasis>>,
    fits: Vec<Option<FrequencyFit>>,
    /// `orientation.elevation = "auto"`: each frequency's fit of the model not chosen
    /// (that in `fits`), which starts that model's next fit.
    alternatives: Vec<Option<FrequencyFit>>,
    /// The mean evidence of the last choice (NaN unless auto).
    elevation_evidence: f64,
    entries: Vec<Entry>,
    entry_index: Vec<usize>,
    combined: Option<Combined>,
    /// `orientation.elevation = "auto"` with the constant model chosen: the combination
    /// of the height fits, whose interval the estimate's also covers (`model_entries`
    /// their entries).
    height_combined: Option<Combined>,
    model_entries: Vec<Entry>,
    dirty: bool,
    fix_order: FixOrder,
    stats: EstimatorStats,
    sine_stats: SineStats,
    /// The newest fix the track took, ns (bearings up to it plus the entry lag are in
    /// the fit, `entry_lag_ns`).
    newest_fix_ns: Option<i64>,
    /// The steps of the run since the last [`Self::drain_journal`], when journaling.
    journal: Vec<SineRecord>,
    journaling: bool,
    /// The config, for the paper's view built on demand ([`Self::paper_view`]).
    config: Config,
    /// The bearings of the update being received, and the choice's buffers (one per
    /// frequency): which MUSIC peak is the calibration ship's is decided per update.
    pending: peak_choice::Pending,
    candidates: Vec<Option<peak_choice::Candidates>>,
    choice: Vec<Option<usize>>,
    /// The course for the next leg (`next_leg`), the track time it was planned at, and
    /// its buffers: each frequency's information so far, the predicted entries.
    next_leg: Option<crate::orientation::progress::NextLeg>,
    next_leg_at_s: Option<f64>,
    leg_information: Vec<Option<next_leg::Information>>,
    leg_entries: Vec<Entry>,
}

impl SineEstimator {
    /// The estimator of `config` with only the model `terms` given
    /// (`terms::ModelTerms`; [`Self::from_config`] uses them all): for tests that show
    /// what each term is worth.
    pub fn with_terms(
        config: &Config,
        terms: terms::ModelTerms,
    ) -> Result<SineEstimator, OrientationError> {
        let mut estimator = SineEstimator::from_config(config)?;
        estimator.settings.geometry.terms = terms;
        Ok(estimator)
    }

    /// The sine estimator of a (validated) config.
    pub fn from_config(config: &Config) -> Result<SineEstimator, OrientationError> {
        let o = &config.orientation;
        let b = &config.bearing;
        let a = &config.array;
        if b.frequencies_hz.is_auto() {
            return Err(OrientationError::Invalid {
                key: "bearing.frequencies_hz",
                message: crate::config::FREQUENCIES_AUTO_REFUSED.into(),
            });
        }
        // Config::validate holds these (16..=1e6 kept; a smoothed subarray of >= 2).
        debug_assert!(o.bearings_kept >= 16 && o.fixes_kept >= 16);
        debug_assert!(b.smoothing_subarrays < a.sensors);
        let smoothed = a.sensors.saturating_sub(b.smoothing_subarrays) + 1;
        let lambda = b.remembering_factor;
        let centre_m = config.bearing_origin_m();
        let settings = Settings {
            geometry: Geometry {
                centre_m,
                sound_speed_mps: a.sound_speed_mps,
                remembering_factor: lambda,
                gap_s: 1.5 * b.update_s,
                // GPS fixes at 1 Hz (INTERFACE.md section 3); other rates change it little.
                gps_memory_factor: track::memory_noise_factor(lambda, b.update_s, 1.0),
                gps_correlation_s: 2.0 * track::SMOOTH_S
                    + 2.0 * b.update_s * lambda / (1.0 - lambda),
                lever_arm_sigma_m: o.source_offset_sigma_m,
                arm_change_m: [0.0, 0.0],
                terms: terms::ModelTerms::ALL,
            },
            // The sine lag is the clock offset alone, of either sign (issue 12).
            lag_lo_s: o.lag_window_s[0],
            lag_hi_s: o.lag_window_s[1],
            lag_step_s: o.lag_coarse_step_s,
            eta_min: o.eta_min,
            eta_max: o.eta_max,
            gps_sigma_m: o.gps_sigma_m,
            robust: o.robust_loss,
            update_s: b.update_s,
            elevation: o.elevation,
            source_height: o.source_height_m,
        };
        let k = b.frequencies_hz.len();
        Ok(SineEstimator {
            settings,
            crb: CrbModel {
                smoothed_size: smoothed as f64,
                kappa_per_hz: 2.0 * std::f64::consts::PI * a.spacing_m / a.sound_speed_mps,
                memory_gain: (1.0 + lambda) / (1.0 - lambda),
            },
            update_s: b.update_s,
            target_ci_deg: o.target_ci_deg,
            frequencies_hz: b.frequencies_hz.to_vec(),
            bearings: (0..k)
                .map(|_| {
                    // Written once so the pages are resident from the start.
                    let mut d = VecDeque::with_capacity(o.bearings_kept);
                    d.resize(
                        o.bearings_kept,
                        Stored {
                            t_ns: 0,
                            xi: 0.0,
                            strongest_xi: 0.0,
                            var: 0.0,
                            power: 0.0,
                            shift: f64::NAN,
                        },
                    );
                    d.clear();
                    d
                })
                .collect(),
            bearings_kept: o.bearings_kept,
            track: Track::new(
                o.fixes_kept,
                config.live.max_ship_speed_mps,
                o.max_ship_accel_mps2,
                o.gps_sigma_m,
                o.source_offset_m,
            ),
            track_cursor: 0,
            epoch_ns: None,
            ws: fit::Workspace::with_capacity(o.bearings_kept),
            spare_ws: None,
            memory: b
                .frequencies_hz
                .iter()
                .map(|&f| MemoryModel::new(f, a.spacing_m, a.sound_speed_mps, smoothed))
                .collect(),
            shift_basis: vec![None; k],
            fits: vec![None; k],
            alternatives: vec![None; k],
            elevation_evidence: f64::NAN,
            entries: Vec::with_capacity(k),
            entry_index: Vec::with_capacity(k),
            combined: None,
            height_combined: None,
            model_entries: Vec::with_capacity(k),
            dirty: false,
            fix_order: FixOrder::default(),
            stats: EstimatorStats::new(StatsDetail::Sine(SineStats::default())),
            sine_stats: SineStats::default(),
            newest_fix_ns: None,
            journal: Vec::new(),
            journaling: false,
            config: config.clone(),
            pending: peak_choice::Pending::new(k),
            candidates: vec![None; k],
            choice: vec![None; k],
            next_leg: None,
            next_leg_at_s: None,
            leg_information: vec![None; k],
            leg_entries: Vec::with_capacity(k),
        })
    }

    /// The method's counts into the neutral stats (after every change of them).
    fn sync_stats(&mut self) {
        self.stats.detail = StatsDetail::Sine(self.sine_stats);
    }

    fn epoch(&mut self, t_ns: i64) -> i64 {
        *self.epoch_ns.get_or_insert(t_ns)
    }

    /// Adds a bearing (each frequency's in time order; an older one, or one with a
    /// non-finite xi, is counted and left out). Its MUSIC peak is chosen with the other
    /// frequencies of its update (`peak_choice`), so it is held until the update is
    /// complete: its last frequency, or the first bearing of a newer update (or a refit).
    /// Returns the number of bearings decided now that enter the fit at once (the track
    /// reaches their time less the shortest lag); the fix that reaches the others will
    /// say so.
    pub fn add_bearing(&mut self, bearing: &Bearing) -> usize {
        let Some(i) = frequency_index(&self.frequencies_hz, bearing.frequency_hz) else {
            self.stats.bearings_unknown_frequency += 1;
            return 0;
        };
        let Some(list) = self.bearings.get(i) else {
            return 0;
        };
        if !bearing.xi.is_finite() {
            self.sine_stats.bearings_invalid += 1;
            self.sync_stats();
            return 0;
        }
        let held = self.pending.slots.get(i).copied().flatten();
        if list.back().is_some_and(|b| b.t_ns >= bearing.timestamp_ns)
            || held.is_some_and(|b| b.timestamp_ns >= bearing.timestamp_ns)
        {
            self.sine_stats.bearings_out_of_order += 1;
            self.sync_stats();
            return 0;
        }
        let mut entered = 0;
        if self.pending.ends_with(i, bearing) {
            entered += self.decide_pending();
        }
        self.pending.put(i, bearing);
        if self.pending.is_full() {
            entered += self.decide_pending();
        }
        entered
    }

    /// Whether the track reaches a bearing at `t_ns` at the entry lag.
    fn covered(&self, t_ns: i64) -> bool {
        let lag = self.entry_lag_ns();
        self.newest_fix_ns
            .is_some_and(|f| t_ns.saturating_sub(lag) <= f)
    }

    /// The lag at which a bearing enters the fit, ns: a bearing at t is fitted once the
    /// track reaches t - lag. Before any fit, the largest lag of the window (the coarse
    /// stage scores each lag on the bearings the track covers there, so a bearing counts
    /// as soon as one lag reaches it); after, below the low end of the refinement's range
    /// (three coarse steps below the smallest fitted lag, within the window), where the fit's
    /// fixed set of bearings ends. With a window of [-30, 30] s this keeps a bearing from
    /// waiting 30 s for the track whatever the clock's offset.
    fn entry_lag_ns(&self) -> i64 {
        let s = &self.settings;
        let lag = self
            .fits
            .iter()
            .flatten()
            .map(|f| f.lag_s - 3.0 * s.lag_step_s)
            .reduce(f64::min)
            .map_or(s.lag_hi_s, |l| l.clamp(s.lag_lo_s, s.lag_hi_s));
        // Validated within +-3600 s: no overflow.
        (lag * 1e9).round() as i64
    }

    /// Stores a bearing accepted (now, or from the journal).
    fn take_bearing(&mut self, b: &SineBearing) {
        let Some(list) = self.bearings.get_mut(b.frequency_index) else {
            return;
        };
        if list.len() == self.bearings_kept {
            list.pop_front();
            self.sine_stats.bearings_dropped_oldest += 1;
        }
        list.push_back(Stored {
            t_ns: b.t_ns,
            xi: b.xi,
            strongest_xi: b.strongest_xi,
            var: b.var,
            power: b.power,
            shift: f64::NAN,
        });
        if b.xi != b.strongest_xi {
            self.sine_stats.bearings_other_peak += 1;
        }
        self.stats.inputs += 1;
        self.epoch(b.t_ns);
        self.dirty = true;
        self.sync_stats();
    }

    /// Adds a fix (time order; older, repeated and non-finite ones are counted and left
    /// out, as are GPS jumps). Returns the number of bearings it brings into the fit.
    pub fn add_fix(&mut self, fix: LocalFix) -> usize {
        if !self.fix_order.accept(&fix, &mut self.stats) {
            return 0;
        }
        if self.journaling {
            self.journal.push(SineRecord::Fix(fix));
        }
        self.take_fix(&fix)
    }

    /// A fix the order check took (now, or from the journal) into the track.
    fn take_fix(&mut self, fix: &LocalFix) -> usize {
        let epoch = self.epoch(fix.timestamp_ns);
        let t = (fix.timestamp_ns - epoch) as f64 * 1e-9;
        let before = self.newest_fix_ns;
        if self.track.push(t, fix.x_m, fix.y_m) {
            self.newest_fix_ns = Some(fix.timestamp_ns);
        }
        self.sine_stats.track = *self.track.stats();
        self.sync_stats();
        // Until there is a fit, a fix may be what the bearings were waiting for.
        if self.fits.iter().all(Option::is_none) {
            self.dirty = true;
        }
        let (Some(now), lag) = (self.newest_fix_ns, self.entry_lag_ns()) else {
            return 0;
        };
        // Bearings with before < t - lag <= now: reached by this fix.
        let reached = |list: &VecDeque<Stored>| {
            let upto = list.partition_point(|b| b.t_ns.saturating_sub(lag) <= now);
            let from = before.map_or(0, |f| {
                list.partition_point(|b| b.t_ns.saturating_sub(lag) <= f)
            });
            upto.saturating_sub(from)
        };
        self.bearings.iter().map(reached).sum()
    }

    /// Bearings taken, restored ones included (the daemon's status `pairs`).
    pub fn input_count(&self) -> u64 {
        self.stats.inputs
    }

    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// Searches the lag within `window` ([lo, hi] seconds, inside the configured
    /// `orientation.lag_window_s`) from the next refit, or again within the configured
    /// window with None. The multi-ship fit (`crate::traffic`) holds a ship's fit at the
    /// clock offset all ships share. Not journaled: it is not a step of a run.
    pub fn set_lag_window(&mut self, window: Option<[f64; 2]>) {
        let [lo, hi] = self.config.orientation.lag_window_s;
        let [a, b] = window.unwrap_or([lo, hi]);
        let (a, b) = (a.clamp(lo, hi), b.clamp(lo, hi));
        if (a, b) != (self.settings.lag_lo_s, self.settings.lag_hi_s) && a <= b {
            self.settings.lag_lo_s = a;
            self.settings.lag_hi_s = b;
            self.dirty = true;
        }
    }

    /// Refits every frequency if bearings came since the last refit.
    pub fn refit(&mut self) {
        // The update held is complete as far as this fit goes.
        self.decide_pending();
        if !self.dirty {
            return;
        }
        if self.journaling {
            self.journal.push(SineRecord::Refit);
        }
        self.refit_now();
    }

    /// Refits on two threads from now on (each frequency's fit is independent of the
    /// others', and its result the same bits on either thread): for a replay's one refit
    /// at the end, when the reading thread's core is free. The daemon refits on its one
    /// engine thread, allocating nothing.
    pub fn set_parallel_refit(&mut self, on: bool) {
        self.spare_ws = on.then(|| fit::Workspace::with_capacity(self.bearings_kept));
    }

    /// Every frequency's fit, the second half of them on a second thread when a spare
    /// workspace is there.
    fn fit_frequencies(&mut self, epoch: i64) {
        let (track, settings) = (&self.track, &self.settings);
        let work = self
            .bearings
            .iter_mut()
            .zip(&mut self.memory)
            .zip(&mut self.shift_basis)
            .zip(&mut self.fits)
            .zip(&mut self.alternatives)
            .map(|((((list, memory), basis), fit), alternative)| Work {
                list,
                memory,
                basis,
                fit,
                alternative,
            });
        match self.spare_ws.as_mut() {
            Some(spare) if self.frequencies_hz.len() > 1 => {
                let mut work: Vec<Work> = work.collect();
                let half = work.len().div_ceil(2);
                let (first, second) = work.split_at_mut(half);
                let ws = &mut self.ws;
                std::thread::scope(|scope| {
                    scope.spawn(|| fit_all(second.iter_mut(), epoch, track, settings, spare));
                    fit_all(first.iter_mut(), epoch, track, settings, ws);
                });
            }
            _ => fit_all(work, epoch, track, settings, &mut self.ws),
        }
    }

    fn refit_now(&mut self) {
        self.dirty = false;
        let Some(epoch) = self.epoch_ns else {
            return;
        };
        self.track.contiguous();
        // The GPS noise as the fixes show it, when more than configured (the weights, the
        // interval and the peak gate all rest on it).
        self.settings.gps_sigma_m = self.track.gps_sigma_m();
        self.sine_stats.refits += 1;
        self.sync_stats();
        self.fit_frequencies(epoch);
        self.choose_elevation();
        self.entries.clear();
        self.entry_index.clear();
        for (i, f) in self.fits.iter().enumerate() {
            if let Some(f) = f {
                self.entries.push(Entry {
                    alpha_deg: f.alpha_deg,
                    sigma_deg: f.unc.sigma_alpha_deg,
                    common_share: f.unc.common_share,
                });
                self.entry_index.push(i);
            }
        }
        self.combined = combine(&self.entries);
        // The constant model chosen (its evidence short of the threshold) does not make
        // the height model wrong: the interval covers the height model's too, so that it
        // holds under either (`estimate_out`). Measured on 1,000 randomised time-domain
        // runs: on scenes with the source at a fixed height, auto chose constant in 365 of
        // 494, and the constant fit's interval held the truth in 66% of those.
        self.model_entries.clear();
        for f in self.alternatives.iter().flatten() {
            if f.elevation.height_m().is_some() {
                self.model_entries.push(Entry {
                    alpha_deg: f.alpha_deg,
                    sigma_deg: f.unc.sigma_alpha_deg,
                    common_share: f.unc.common_share,
                });
            }
        }
        self.height_combined = if self.model_entries.is_empty() {
            None
        } else {
            combine(&self.model_entries)
        };
        self.plan_next_leg_throttled();
        if let Some(c) = &self.combined {
            tracing::debug!(
                event = events::SINE_REFIT,
                orientation_deg = c.alpha_deg,
                sigma_deg = c.sigma_deg,
                "sine-space fit refreshed"
            );
        }
    }

    /// `orientation.elevation = "auto"`: one model for every frequency, by the mean
    /// evidence of those with both fits (`staged_fit::height_chosen`).
    fn choose_elevation(&mut self) {
        self.elevation_evidence = f64::NAN;
        if self.settings.elevation != ElevationModel::Auto {
            return;
        }
        let (mut sum, mut k) = (0.0, 0.0);
        for (f, a) in self.fits.iter().zip(&self.alternatives) {
            if let (Some(f), Some(_)) = (f, a) {
                if f.evidence.is_finite() {
                    sum += f.evidence;
                    k += 1.0;
                }
            }
        }
        if k == 0.0 {
            return;
        }
        self.elevation_evidence = sum / k;
        if staged_fit::height_chosen(self.elevation_evidence, self.settings.source_height) {
            // The height fits in `fits`, the constant ones kept beside them to start the
            // next refit's.
            for (f, a) in self.fits.iter_mut().zip(self.alternatives.iter_mut()) {
                if a.is_some() {
                    std::mem::swap(f, a);
                }
            }
        }
    }

    /// The bearings the last fit of configured frequency `i` predicts for its inputs, as
    /// (time, xi), into `out` (empty without a fit). For pictures: allocates.
    pub fn predictions(&self, i: usize, out: &mut Vec<(i64, f64)>) {
        out.clear();
        let (Some(Some(fit)), Some(list), Some(epoch)) =
            (self.fits.get(i), self.bearings.get(i), self.epoch_ns)
        else {
            return;
        };
        let bearings: Vec<Stored> = list.iter().copied().collect();
        let mut track = self.track.clone();
        track.contiguous();
        let mut model = self.memory[i].clone();
        fit::predictions(
            &bearings,
            epoch,
            &track,
            &self.settings,
            &mut model,
            fit,
            out,
        );
    }

    /// The lag curve of configured frequency `i` at its last fit (`frequency_fit::
    /// lag_curve`): (lag s, the coarse score); empty without a fit. For pictures.
    pub fn lag_curve(&self, i: usize) -> Vec<(f64, f64)> {
        let (Some(Some(fit)), Some(list), Some(epoch)) =
            (self.fits.get(i), self.bearings.get(i), self.epoch_ns)
        else {
            return Vec::new();
        };
        let bearings: Vec<Stored> = list.iter().copied().collect();
        let mut track = self.track.clone();
        track.contiguous();
        fit::lag_curve(&bearings, epoch, &track, &self.settings, fit)
    }

    /// The fit of configured frequency `i`, as of the last refit.
    pub fn fit(&self, i: usize) -> Option<&FrequencyFit> {
        self.fits.get(i)?.as_ref()
    }

    pub fn stats(&self) -> &EstimatorStats {
        &self.stats
    }
}

/// One frequency's part of the estimator, for its fit.
struct Work<'a> {
    list: &'a mut VecDeque<Stored>,
    memory: &'a mut MemoryModel,
    basis: &'a mut Option<fit::ShiftBasis>,
    fit: &'a mut Option<FrequencyFit>,
    alternative: &'a mut Option<FrequencyFit>,
}

/// Fits each of `work` in turn in `ws`.
fn fit_all<'b, W: std::borrow::BorrowMut<Work<'b>>>(
    work: impl Iterator<Item = W>,
    epoch: i64,
    track: &Track,
    settings: &Settings,
    ws: &mut fit::Workspace,
) {
    for mut w in work {
        let w = w.borrow_mut();
        let prev = *w.fit;
        *w.fit = fit::fit_frequency(
            w.list.make_contiguous(),
            epoch,
            track,
            settings,
            ws,
            w.memory,
            w.basis,
            prev.as_ref(),
            w.alternative,
        );
    }
}
