//! The paper's orientation estimator (Henclik, sections 1 and 4): fixes are paired with the
//! bearings stamped t + k U (`pairing`), each pair updates one lag row of the Delta(k, eta)
//! surface of its frequency (`surface`) through the closed-form sums of eqs. (8)-(13)
//! (`closed_form`), the record of pairs keeps the side labels (`pair_record`), and the
//! best cell of each frequency gives its orientation; the frequencies are combined by a
//! circular mean (paper section 5). Angles and signs follow INTERFACE.md section 1, the
//! lag section 3.

pub mod closed_form;
mod pair_record;
pub mod pairing;
pub mod surface;

#[cfg(test)]
mod tests;

pub use closed_form::{chord_to_deg, CellSolution, CellSums};
pub use pairing::FrequencyPairingStats;
pub use surface::DeltaSurface;

use pair_record::FrequencyRecord;
use pairing::FrequencyPairing;

use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{BearingConfig, Config, Method, OrientationConfig};
use crate::orientation::error::{OrientationError, RestoreError};
use crate::orientation::estimate::{
    circular_mean_deg, frequency_index, Estimate, EstimateDetail, FrequencyDetail,
    FrequencyEstimate,
};
use crate::orientation::journal_record::{JournalRecord, JournaledPair, Pair, PaperRecord};
use crate::orientation::stats::{EstimatorStats, FixOrder, PairingStats, StatsDetail};

/// How the per-frequency orientations are combined.
pub const COMBINATION: &str = "circular mean of per-frequency orientations (paper section 5)";

/// Bearings are kept this long behind the newest one, beyond the lag span, so that a fix
/// arriving somewhat after its bearings (live) still finds them.
const RETENTION_SLACK_NS: i64 = 30_000_000_000;

/// A ready pair [`PaperEstimator::add_pair`] cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PairError {
    #[error("frequency index {index} is not below the {frequencies} configured frequencies")]
    Frequency { index: usize, frequencies: usize },
    #[error("lag {lag_updates} updates is not in the configured lag grid")]
    Lag { lag_updates: i64 },
    #[error("the pair's position or bearing is not finite")]
    NonFinite,
}

impl From<PairError> for RestoreError {
    fn from(e: PairError) -> RestoreError {
        match e {
            PairError::Frequency { index, frequencies } => {
                RestoreError::Frequency { index, frequencies }
            }
            PairError::Lag { lag_updates } => RestoreError::Lag { lag_updates },
            PairError::NonFinite => RestoreError::NonFinite,
        }
    }
}

/// A pair just formed, for a caller that records them (the daemon's journal).
pub type NewPair = JournaledPair;

/// The paper's estimator over all configured frequencies (config order).
#[derive(Debug, Clone)]
pub struct PaperEstimator {
    lags: Vec<i64>,
    etas: Vec<f64>,
    update_s: f64,
    frequencies_hz: Vec<f64>,
    pairing: Vec<FrequencyPairing>,
    records: Vec<FrequencyRecord>,
    fix_order: FixOrder,
    stats: EstimatorStats,
    /// Pairs formed since the last [`Self::drain_new_pairs`], when collected.
    new_pairs: Vec<NewPair>,
    collect_new_pairs: bool,
    /// The pairing's inputs since the last [`Self::drain_journal`], when collected.
    new_inputs: Vec<PaperRecord>,
}

fn invalid(key: &'static str, message: String) -> OrientationError {
    OrientationError::Invalid { key, message }
}

/// Most lags in the grid (config validation refuses more: `orientation.lag_max_updates`).
pub const MAX_LAGS: i128 = 1000;

impl PaperEstimator {
    /// An estimator for bearings measured at the origin of the fixes (the paper's point
    /// array).
    pub fn new(
        orientation: &OrientationConfig,
        bearing: &BearingConfig,
    ) -> Result<Self, OrientationError> {
        Self::with_bearing_origin(orientation, bearing, 0.0)
    }

    /// The paper's estimator of a (validated) config; bearings referred from the subarray
    /// centre to sensor 0 when `orientation.bearings_from_subarray_centre` is set.
    pub fn from_config(config: &Config) -> Result<Self, OrientationError> {
        Self::with_bearing_origin(
            &config.orientation,
            &config.bearing,
            config.bearing_origin_m(),
        )
    }

    /// An estimator for bearings measured `bearing_origin_m` along n from the origin of
    /// the fixes. The keys are those `Config::validate` checked; what a validated config
    /// cannot hold and would break the grid is an error naming the key.
    pub fn with_bearing_origin(
        orientation: &OrientationConfig,
        bearing: &BearingConfig,
        bearing_origin_m: f64,
    ) -> Result<Self, OrientationError> {
        let o = orientation;
        if bearing.frequencies_hz.is_auto() {
            return Err(invalid(
                "bearing.frequencies_hz",
                crate::config::FREQUENCIES_AUTO_REFUSED.into(),
            ));
        }
        debug_assert!(bearing_origin_m.is_finite() && bearing_origin_m >= 0.0);
        debug_assert!(bearing.update_s.is_finite() && bearing.update_s > 0.0);
        debug_assert!(!bearing.frequencies_hz.is_empty());
        // lags_updates() builds the grid: it must be one, and a small one, before that.
        let cells = (o.lag_step_updates > 0 && o.lag_max_updates >= o.lag_min_updates).then(|| {
            (i128::from(o.lag_max_updates) - i128::from(o.lag_min_updates))
                / i128::from(o.lag_step_updates)
        });
        if cells.is_none_or(|c| c > MAX_LAGS) {
            return Err(invalid(
                "orientation.lag_max_updates",
                format!(
                    "lags {}..={} by {} is not a grid of at most {MAX_LAGS} lags",
                    o.lag_min_updates, o.lag_max_updates, o.lag_step_updates
                ),
            ));
        }
        // The same memory budget config holds the paper method to; the sine method's
        // on-demand paper view (the report's fig. 5) meets it here.
        let cells = o.paper_grid_cells();
        if cells > crate::config::MAX_PAPER_GRID_CELLS {
            return Err(invalid(
                "orientation.eta_step",
                format!(
                    "the paper's grid of {cells} cells per frequency exceeds the memory \
                     budget of {} cells (about 1 GB)",
                    crate::config::MAX_PAPER_GRID_CELLS
                ),
            ));
        }
        let lags = o.lags_updates();
        let etas = o.etas();
        // k U need not fit in i64 ns for an unvalidated config (1e6 updates of 1e6 s).
        let update_ns = (bearing.update_s * 1e9).round() as i64;
        let too_long = || {
            invalid(
                "orientation.lag_max_updates",
                format!(
                    "lags {}..={} of {} s do not fit in i64 nanoseconds",
                    o.lag_min_updates, o.lag_max_updates, bearing.update_s
                ),
            )
        };
        let lag_offsets_ns = lags
            .iter()
            .map(|&k| k.checked_mul(update_ns))
            .collect::<Option<Vec<i64>>>()
            .ok_or_else(too_long)?;
        // Bearings are kept only as long as a fix could still need them.
        let retention_ns = (o.lag_max_updates - o.lag_min_updates + 2)
            .checked_mul(update_ns)
            .and_then(|span| span.checked_add(RETENTION_SLACK_NS))
            .ok_or_else(too_long)?;
        let frequencies_hz = bearing.frequencies_hz.to_vec();
        let pairing: Vec<_> = frequencies_hz
            .iter()
            .map(|&f| FrequencyPairing::new(f, lag_offsets_ns.clone(), update_ns / 2, retention_ns))
            .collect();
        let records = frequencies_hz
            .iter()
            .map(|_| FrequencyRecord::new(&lags, &etas, o.side, bearing_origin_m, o.pairs_kept))
            .collect();
        let stats = EstimatorStats::new(StatsDetail::Paper(PairingStats {
            per_frequency: pairing.iter().map(|p| *p.stats()).collect(),
            ..Default::default()
        }));
        Ok(PaperEstimator {
            lags,
            etas,
            update_s: bearing.update_s,
            frequencies_hz,
            pairing,
            records,
            fix_order: FixOrder::default(),
            stats,
            new_pairs: Vec::new(),
            collect_new_pairs: false,
            new_inputs: Vec::new(),
        })
    }

    /// From now on keep every pair formed until [`Self::drain_new_pairs`] takes it.
    pub fn collect_new_pairs(&mut self) {
        self.collect_new_pairs = true;
        // One call forms at most one pair per lag for each fix it completes; this covers
        // the usual case without growing.
        self.new_pairs
            .reserve(4 * self.lags.len() * self.frequencies_hz.len());
        self.new_inputs.reserve(4 * self.frequencies_hz.len() + 4);
    }

    /// The journal records since the last call (the pairing's inputs, then the pairs
    /// formed: the two are re-applied independently) to `sink`.
    pub fn drain_journal(&mut self, sink: &mut dyn FnMut(&JournalRecord)) {
        for r in self.new_inputs.drain(..) {
            sink(&JournalRecord::Paper(r));
        }
        for p in self.new_pairs.drain(..) {
            sink(&JournalRecord::Paper(PaperRecord::Pair(p)));
        }
    }

    /// The pairs formed since the last call, in formation order (none unless
    /// [`Self::collect_new_pairs`] was called).
    pub fn drain_new_pairs(&mut self) -> std::vec::Drain<'_, NewPair> {
        self.new_pairs.drain(..)
    }

    fn pairing_stats(&mut self) -> Option<&mut PairingStats> {
        match &mut self.stats.detail {
            StatsDetail::Paper(p) => Some(p),
            StatsDetail::Sine(_) => None,
        }
    }

    /// Adds a fix (fixes in time order; an older or repeated one is skipped and counted).
    /// Returns the number of pairs it completed over all frequencies.
    pub fn add_fix(&mut self, fix: LocalFix) -> usize {
        if !self.fix_order.accept(&fix, &mut self.stats) {
            return 0;
        }
        if self.collect_new_pairs {
            self.new_inputs.push(PaperRecord::Fix(fix));
        }
        let mut formed = 0;
        let mut too_late = false;
        for i in 0..self.pairing.len() {
            let (Some(pairing), Some(record)) = (self.pairing.get_mut(i), self.records.get_mut(i))
            else {
                continue;
            };
            let (collect, new_pairs) = (self.collect_new_pairs, &mut self.new_pairs);
            let outcome = pairing.add_fix(fix.timestamp_ns, fix.x_m, fix.y_m, &mut |m| {
                keep(record, m, i, collect, new_pairs)
            });
            formed += outcome.pairs;
            too_late |= outcome.cells_too_late > 0;
            self.refresh_stats(i);
        }
        if too_late {
            if let Some(p) = self.pairing_stats() {
                p.fixes_too_late += 1;
            }
        }
        self.stats.inputs += formed as u64;
        formed
    }

    /// Adds a bearing (each frequency's bearings in time order). Returns the number of
    /// pairs it completed; a bearing of an unconfigured frequency is counted and ignored.
    pub fn add_bearing(&mut self, bearing: &Bearing) -> usize {
        let Some(i) = frequency_index(&self.frequencies_hz, bearing.frequency_hz) else {
            self.stats.bearings_unknown_frequency += 1;
            return 0;
        };
        let (Some(pairing), Some(record)) = (self.pairing.get_mut(i), self.records.get_mut(i))
        else {
            return 0;
        };
        let (collect, new_pairs) = (self.collect_new_pairs, &mut self.new_pairs);
        if collect && bearing.xi.is_finite() {
            self.new_inputs.push(PaperRecord::Bearing {
                frequency_index: i,
                t_ns: bearing.timestamp_ns,
                xi: bearing.xi,
            });
        }
        let formed = pairing.add_bearing(bearing.timestamp_ns, bearing.xi, &mut |m| {
            keep(record, m, i, collect, new_pairs)
        });
        self.refresh_stats(i);
        self.stats.inputs += formed as u64;
        formed
    }

    fn refresh_stats(&mut self, i: usize) {
        let (Some(p), Some(r)) = (self.pairing.get(i), self.records.get(i)) else {
            return;
        };
        let (counts, side_rebuilds) = (*p.stats(), r.side_rebuilds());
        if let Some(slot) = self
            .pairing_stats()
            .and_then(|s| s.per_frequency.get_mut(i))
        {
            *slot = counts;
            slot.side_rebuilds = side_rebuilds;
        }
    }

    /// Adds a pair formed earlier, by this configuration (a journal being reloaded): it
    /// enters frequency `frequency_index`'s record and surfaces as when it was formed. The
    /// pairing state (bearing buffer, waiting fixes) and its counts are untouched, and the
    /// side is decided again (the configured one, or the auto labelling), so pairs re-added
    /// in their formation order rebuild the same surfaces and the same estimate.
    pub fn add_pair(&mut self, frequency_index: usize, pair: &Pair) -> Result<(), PairError> {
        let frequencies = self.records.len();
        let record = self
            .records
            .get_mut(frequency_index)
            .ok_or(PairError::Frequency {
                index: frequency_index,
                frequencies,
            })?;
        let lag_index = self
            .lags
            .iter()
            .position(|&k| k == pair.lag_updates)
            .ok_or(PairError::Lag {
                lag_updates: pair.lag_updates,
            })?;
        if !(pair.x_m.is_finite() && pair.y_m.is_finite() && pair.xi.is_finite()) {
            return Err(PairError::NonFinite);
        }
        record.add(pairing::Matched {
            fix_time_ns: pair.fix_time_ns,
            bearing_time_ns: pair.bearing_time_ns,
            lag_index,
            x_m: pair.x_m,
            y_m: pair.y_m,
            xi: pair.xi,
        });
        let side_rebuilds = record.side_rebuilds();
        if let Some(slot) = self
            .pairing_stats()
            .and_then(|s| s.per_frequency.get_mut(frequency_index))
        {
            slot.side_rebuilds = side_rebuilds;
        }
        Ok(())
    }

    /// A journal record of this method, re-applied: a pair into the record (see
    /// [`Self::add_pair`]); an input into the pairing alone, the pairs it completes
    /// dropped (they are in the journal as pairs).
    pub fn restore(&mut self, record: &JournalRecord) -> Result<(), RestoreError> {
        let JournalRecord::Paper(r) = record else {
            return Err(RestoreError::OtherMethod {
                record: "sine",
                method: "paper",
            });
        };
        match *r {
            PaperRecord::Pair(p) => self.add_pair(p.frequency_index, &p.pair)?,
            PaperRecord::Fix(fix) => {
                if self.fix_order.accept(&fix, &mut self.stats) {
                    for i in 0..self.pairing.len() {
                        if let Some(p) = self.pairing.get_mut(i) {
                            p.add_fix(fix.timestamp_ns, fix.x_m, fix.y_m, &mut |_| {});
                        }
                        self.refresh_stats(i);
                    }
                }
            }
            PaperRecord::Bearing {
                frequency_index,
                t_ns,
                xi,
            } => {
                let frequencies = self.pairing.len();
                let pairing =
                    self.pairing
                        .get_mut(frequency_index)
                        .ok_or(RestoreError::Frequency {
                            index: frequency_index,
                            frequencies,
                        })?;
                pairing.add_bearing(t_ns, xi, &mut |_| {});
                self.refresh_stats(frequency_index);
            }
        }
        Ok(())
    }

    /// Pairs over all frequencies: formed here or added with [`Self::add_pair`] (kept in
    /// memory or not).
    pub fn pair_count(&self) -> u64 {
        self.records.iter().map(|r| r.pairs_formed()).sum()
    }

    /// The index of `lag_updates` in the lag grid.
    pub fn lag_index(&self, lag_updates: i64) -> Option<usize> {
        self.lags.iter().position(|&k| k == lag_updates)
    }

    /// The configured frequencies, Hz, in config order (the index of the accessors).
    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// The best cell of frequency `i` (config order), once a cell holds >= 2 pairs.
    pub fn frequency_estimate(&self, i: usize) -> Option<FrequencyEstimate> {
        let record = self.records.get(i)?;
        let surface = record.surface();
        let (li, ei) = surface.best()?;
        let sol = surface.solution(li, ei)?;
        let lag_updates = *self.lags.get(li)?;
        let excluded = surface.excluded(li, ei);
        Some(FrequencyEstimate {
            frequency_hz: *self.frequencies_hz.get(i)?,
            orientation_deg: sol.orientation_deg,
            u: sol.u,
            v: sol.v,
            lag_updates,
            lag_s: lag_updates as f64 * self.update_s,
            eta: *self.etas.get(ei)?,
            delta_deg: sol.delta_deg,
            pairs: sol.pairs,
            side: record.reported_side(li),
            ci95_deg: None,
            eta_in_range: true,
            in_combination: true,
            detail: FrequencyDetail::Paper {
                delta: sol.delta,
                pairs: sol.pairs,
                excluded,
            },
        })
    }

    /// All frequencies with an estimate, combined (paper section 5).
    pub fn estimate(&self) -> Option<Estimate> {
        let mut out = None;
        self.estimate_into(&mut out);
        out
    }

    /// [`Self::estimate`] into `out`, reusing its per-frequency list: once `out` has held
    /// an estimate of every frequency, refreshing it allocates nothing (the daemon does
    /// this after every refinement).
    pub fn estimate_into(&self, out: &mut Option<Estimate>) {
        let detail = EstimateDetail::Paper {
            delta: 0.0,
            pairs: 0,
            pairs_formed: 0,
        };
        let mut e = out.take().unwrap_or_else(|| {
            Estimate::empty(Method::Paper, COMBINATION, self.records.len(), detail)
        });
        e.per_frequency.clear();
        e.per_frequency
            .extend((0..self.records.len()).filter_map(|i| self.frequency_estimate(i)));
        if e.per_frequency.is_empty() {
            // No frequency has an estimate yet.
            *out = None;
            return;
        }
        let per_frequency = &e.per_frequency;
        let n = per_frequency.len() as f64;
        let orientation_deg = circular_mean_deg(per_frequency.iter().map(|f| f.orientation_deg));
        let (u, v) = orientation_deg.to_radians().sin_cos();
        let mean = |f: fn(&FrequencyEstimate) -> f64| per_frequency.iter().map(f).sum::<f64>() / n;
        e.lag_s = mean(|f| f.lag_s);
        e.eta = mean(|f| f.eta);
        e.delta_deg = mean(|f| f.delta_deg);
        e.pairs = per_frequency.iter().map(|f| f.pairs).sum();
        e.detail = EstimateDetail::Paper {
            delta: mean(|f| match f.detail {
                FrequencyDetail::Paper { delta, .. } => delta,
                FrequencyDetail::Sine { .. } => f64::NAN,
            }),
            pairs: e.pairs,
            pairs_formed: self.pair_count(),
        };
        e.orientation_deg = orientation_deg;
        e.u = u;
        e.v = v;
        e.combination = std::borrow::Cow::Borrowed(COMBINATION);
        e.method = Method::Paper;
        e.ci95_deg = spread_interval(
            orientation_deg,
            per_frequency.iter().map(|f| f.orientation_deg),
        );
        *out = Some(e);
    }

    /// The reported Delta(k, eta) surface of frequency `i` (A for side = auto).
    ///
    /// # Panics
    /// If `i` is not below the number of configured frequencies (a caller error).
    pub fn surface(&self, i: usize) -> &DeltaSurface {
        self.records[i].surface()
    }

    /// The calibration record of frequency `i`: the first `orientation.pairs_kept` pairs
    /// formed, in formation order.
    ///
    /// # Panics
    /// If `i` is not below the number of configured frequencies (a caller error).
    pub fn pairs(&self, i: usize) -> &[Pair] {
        self.records[i].pairs()
    }

    pub fn stats(&self) -> &EstimatorStats {
        &self.stats
    }
}

/// Adds a matched cell to its record and, when collecting, to the new pairs.
fn keep(
    record: &mut FrequencyRecord,
    m: pairing::Matched,
    frequency_index: usize,
    collect: bool,
    new_pairs: &mut Vec<NewPair>,
) {
    let lag_index = m.lag_index;
    if let Some(pair) = record.add(m) {
        if collect {
            new_pairs.push(NewPair {
                frequency_index,
                lag_index,
                pair,
            });
        }
    }
}

/// Student's t at 97.5% for 1..=10 degrees of freedom.
const T975: [f64; 10] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
];

/// The paper's interval: mean +- t s / sqrt(n) over the per-frequency orientations (their
/// differences from `mean` wrapped); None for fewer than two.
fn spread_interval(mean: f64, angles_deg: impl Iterator<Item = f64> + Clone) -> Option<[f64; 2]> {
    let n = angles_deg.clone().count();
    if n < 2 {
        return None;
    }
    let ss: f64 = angles_deg
        .map(|a| crate::base::angle::wrap_deg(a - mean).powi(2))
        .sum();
    let sd = (ss / (n - 1) as f64).sqrt();
    let t = T975
        .get(n - 2)
        .copied()
        .unwrap_or(1.96 + 2.5 / (n - 1) as f64);
    let half = t * sd / (n as f64).sqrt();
    Some([mean - half, mean + half])
}
