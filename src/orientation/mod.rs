//! The orientation estimators: one interface ([`Estimator`]), the paper's method
//! (`paper`: pairs on the (k, eta) grid, Henclik sections 1 and 4) and the sine-space fit
//! (`sine`, the default: every bearing and fix, lag and interval from a least-squares fit)
//! as siblings. Each owns its state, counts, journal record and restore. What they share
//! sits below both: the neutral estimate (`estimate`), the counts (`stats`), the journal
//! records (`journal_record`) and the errors (`error`); nothing here imports upwards.

pub mod error;
pub mod estimate;
pub mod journal_record;
pub mod paper;
pub mod progress;
pub mod sine;
pub mod stats;
pub mod warnings;

#[cfg(test)]
mod tests;

use std::borrow::Cow;

pub use error::{OrientationError, RestoreError};
pub use estimate::{
    circular_mean_deg, orientation_deg, Estimate, EstimateDetail, FrequencyDetail,
    FrequencyEstimate,
};
pub use journal_record::{
    HistoryRecord, JournalRecord, JournaledPair, Pair, PaperRecord, PassRecord, SineBearing,
    SineRecord, TrafficRecord,
};
pub use paper::{PaperEstimator, COMBINATION};
pub use progress::Progress;
pub use sine::SineEstimator;
pub use stats::{EstimatorStats, FrequencyPairingStats, PairingStats, SineStats, StatsDetail};

use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{Config, Method};

/// An orientation estimator: fixes and bearings in, the estimate out; the daemon, the
/// replays and the bench drive every method through it.
pub trait Estimator: Send {
    fn method(&self) -> Method;

    /// The configured frequencies, Hz, in config order (the index of per-frequency data).
    fn frequencies_hz(&self) -> &[f64];

    /// Adds a fix (time order). Returns how many inputs it brought into the estimate
    /// (paper: pairs formed; sine: bearings the track now reaches): above 0, the estimate
    /// is worth refreshing.
    fn add_fix(&mut self, fix: LocalFix) -> usize;

    /// Adds a bearing (each frequency's in time order); returns as [`Self::add_fix`].
    fn add_bearing(&mut self, bearing: &Bearing) -> usize;

    /// The current estimate into `out`, reusing its per-frequency list (nothing allocated
    /// once it held every frequency); None until there is one.
    fn estimate_into(&mut self, out: &mut Option<Estimate>);

    /// The estimate as of the last [`Self::estimate_into`] (or as restored), into `out`,
    /// changing nothing (the sine fit does not refit here).
    fn current_estimate_into(&self, out: &mut Option<Estimate>);

    fn estimate(&mut self) -> Option<Estimate> {
        let mut out = None;
        self.estimate_into(&mut out);
        out
    }

    fn stats(&self) -> &EstimatorStats;

    /// Inputs taken, restored ones included (paper: pairs; sine: bearings): the daemon's
    /// status `pairs`.
    fn input_count(&self) -> u64;

    /// From now on keep the journal records of the run until [`Self::drain_journal`].
    fn start_journal(&mut self);

    /// The records since the last call, in order, to `sink`.
    fn drain_journal(&mut self, sink: &mut dyn FnMut(&JournalRecord));

    /// Re-applies a journal record of this method (in journal order).
    fn restore(&mut self, record: &JournalRecord) -> Result<(), RestoreError>;

    /// The paper's estimator over the same inputs, for its Delta surfaces (the report's
    /// fig. 5): itself for the paper, built on demand for the sine method.
    fn paper_view(&self) -> Result<Cow<'_, PaperEstimator>, OrientationError>;

    /// Whether a refit may use a second thread (the sine fit's frequencies; the same
    /// results). Off by default: the daemon refits on its one engine thread.
    fn set_parallel_refit(&mut self, on: bool) {
        let _ = on;
    }

    /// The bearings the fit predicts for frequency `i`'s inputs, (time, xi), into `out`
    /// (empty for a method without a model of them). For pictures: may allocate.
    fn predictions(&self, i: usize, out: &mut Vec<(i64, f64)>) {
        let _ = i;
        out.clear();
    }
}

/// The estimator `orientation.method` names, of a validated config. A box rather than an
/// enum of the methods: a method added later (the multi-ship fit) is one more impl and
/// one more arm here, and a virtual call per bearing costs nothing beside a refit.
pub fn from_config(config: &Config) -> Result<Box<dyn Estimator + Send>, OrientationError> {
    Ok(match config.orientation.method {
        Method::Paper => Box::new(PaperEstimator::from_config(config)?),
        Method::Sine => Box::new(SineEstimator::from_config(config)?),
    })
}

impl Estimator for PaperEstimator {
    fn method(&self) -> Method {
        Method::Paper
    }
    fn frequencies_hz(&self) -> &[f64] {
        PaperEstimator::frequencies_hz(self)
    }
    fn add_fix(&mut self, fix: LocalFix) -> usize {
        PaperEstimator::add_fix(self, fix)
    }
    fn add_bearing(&mut self, bearing: &Bearing) -> usize {
        PaperEstimator::add_bearing(self, bearing)
    }
    fn estimate_into(&mut self, out: &mut Option<Estimate>) {
        PaperEstimator::estimate_into(self, out)
    }
    fn current_estimate_into(&self, out: &mut Option<Estimate>) {
        PaperEstimator::estimate_into(self, out)
    }
    fn stats(&self) -> &EstimatorStats {
        PaperEstimator::stats(self)
    }
    fn input_count(&self) -> u64 {
        self.pair_count()
    }
    fn start_journal(&mut self) {
        self.collect_new_pairs()
    }
    fn drain_journal(&mut self, sink: &mut dyn FnMut(&JournalRecord)) {
        PaperEstimator::drain_journal(self, sink)
    }
    fn restore(&mut self, record: &JournalRecord) -> Result<(), RestoreError> {
        PaperEstimator::restore(self, record)
    }
    fn paper_view(&self) -> Result<Cow<'_, PaperEstimator>, OrientationError> {
        Ok(Cow::Borrowed(self))
    }
}

impl Estimator for SineEstimator {
    fn method(&self) -> Method {
        Method::Sine
    }
    fn frequencies_hz(&self) -> &[f64] {
        SineEstimator::frequencies_hz(self)
    }
    fn add_fix(&mut self, fix: LocalFix) -> usize {
        SineEstimator::add_fix(self, fix)
    }
    fn add_bearing(&mut self, bearing: &Bearing) -> usize {
        SineEstimator::add_bearing(self, bearing)
    }
    fn estimate_into(&mut self, out: &mut Option<Estimate>) {
        SineEstimator::estimate_into(self, out)
    }
    fn current_estimate_into(&self, out: &mut Option<Estimate>) {
        self.last_estimate_into(out)
    }
    fn stats(&self) -> &EstimatorStats {
        SineEstimator::stats(self)
    }
    fn input_count(&self) -> u64 {
        SineEstimator::input_count(self)
    }
    fn start_journal(&mut self) {
        SineEstimator::start_journal(self)
    }
    fn drain_journal(&mut self, sink: &mut dyn FnMut(&JournalRecord)) {
        SineEstimator::drain_journal(self, sink)
    }
    fn restore(&mut self, record: &JournalRecord) -> Result<(), RestoreError> {
        SineEstimator::restore(self, record)
    }
    fn paper_view(&self) -> Result<Cow<'_, PaperEstimator>, OrientationError> {
        Ok(Cow::Owned(SineEstimator::paper_view(self)?))
    }
    fn predictions(&self, i: usize, out: &mut Vec<(i64, f64)>) {
        SineEstimator::predictions(self, i, out)
    }
    fn set_parallel_refit(&mut self, on: bool) {
        SineEstimator::set_parallel_refit(self, on)
    }
}
