//! The sine fit's journal and restore, and the paper's view of what it holds.

use super::SineEstimator;
use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::orientation::error::{OrientationError, RestoreError};
use crate::orientation::journal_record::{JournalRecord, SineRecord};
use crate::orientation::paper::PaperEstimator;

impl SineEstimator {
    /// From now on keep every step of the run until [`Self::drain_journal`] takes it.
    pub fn start_journal(&mut self) {
        self.journaling = true;
        // A frame's bearings, a fix and a refit, with room to spare.
        self.journal.reserve(8 * self.frequencies_hz.len() + 8);
    }

    /// The steps since the last call, in order, to `sink`.
    pub fn drain_journal(&mut self, sink: &mut dyn FnMut(&JournalRecord)) {
        for r in self.journal.drain(..) {
            sink(&JournalRecord::Sine(r));
        }
    }

    /// A journaled step, re-applied: the same steps in the same order give the same
    /// state, bit for bit (the bearing as it was taken, the fix as the order check took
    /// it, the refit where it ran).
    pub fn restore(&mut self, record: &JournalRecord) -> Result<(), RestoreError> {
        let JournalRecord::Sine(r) = record else {
            return Err(RestoreError::OtherMethod {
                record: "paper",
                method: "sine",
            });
        };
        match r {
            SineRecord::Bearing(b) => {
                let frequencies = self.frequencies_hz.len();
                if b.frequency_index >= frequencies {
                    return Err(RestoreError::Frequency {
                        index: b.frequency_index,
                        frequencies,
                    });
                }
                if !(b.xi.is_finite() && b.strongest_xi.is_finite() && b.var.is_finite()) {
                    return Err(RestoreError::NonFinite);
                }
                self.take_bearing(b);
            }
            SineRecord::Fix(f) => {
                if self.fix_order.accept(f, &mut self.stats) {
                    self.take_fix(f);
                }
            }
            SineRecord::Refit => self.refit_now(),
        }
        Ok(())
    }

    /// The paper's estimator fed the fixes and the (strongest-peak) bearings held here, in
    /// time order, a fix before the bearings of its time: its surfaces for a picture (the
    /// report's fig. 5). Built on demand, so the sine method never runs the pairing; the
    /// same as running the paper beside it while nothing was dropped for the caps
    /// (`orientation.bearings_kept`, `fixes_kept`) and no fix was a GPS jump.
    pub fn paper_view(&self) -> Result<PaperEstimator, OrientationError> {
        let mut paper = PaperEstimator::from_config(&self.config)?;
        let Some(epoch) = self.epoch_ns else {
            return Ok(paper);
        };
        let mut bearings: Vec<(i64, usize, f64)> = self
            .bearings
            .iter()
            .enumerate()
            .flat_map(|(i, list)| list.iter().map(move |b| (b.t_ns, i, b.strongest_xi)))
            .collect();
        bearings.sort_by_key(|b| b.0);
        let mut fixes = self.track.fixes().map(|(t, x, y)| LocalFix {
            timestamp_ns: epoch + (t * 1e9).round() as i64,
            x_m: x,
            y_m: y,
        });
        let mut next = fixes.next();
        for (t_ns, i, xi) in bearings {
            while let Some(f) = next.filter(|f| f.timestamp_ns <= t_ns) {
                paper.add_fix(f);
                next = fixes.next();
            }
            paper.add_bearing(&Bearing {
                timestamp_ns: t_ns,
                frequency_hz: self.frequencies_hz[i],
                xi,
                peak_over_floor_db: f64::NAN,
                eigen_ratio_db: f64::NAN,
                snapshots: 0,
                signal_power: f64::NAN,
                other_peaks: Default::default(),
            });
        }
        while let Some(f) = next {
            paper.add_fix(f);
            next = fixes.next();
        }
        Ok(paper)
    }
}
