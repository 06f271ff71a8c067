//! The traffic estimate across a restart of the daemon: its ended passes are its memory
//! (a pass is the sufficient statistic of a ship's bearings, `ShipSolution`), so they are
//! what the journal keeps. At a clean stop every fit going on ends into its pass first,
//! so nothing accepted is lost; a daemon killed outright loses only its fits going on
//! (minutes of traffic), never the passes journaled before.

use super::{Pass, ShipSolution, TimedSolution, TrafficEstimator};
use crate::orientation::PassRecord;

impl TrafficEstimator {
    /// A pass from the journal of an earlier run, as it ended (its lines are gone with
    /// the line chain that found them).
    pub fn restore_pass(&mut self, record: &PassRecord) {
        self.push_pass(Pass {
            mmsi: record.mmsi,
            lines: Vec::new(),
            timed: TimedSolution {
                first_ns: record.first_ns,
                last_ns: record.last_ns,
                solution: ShipSolution {
                    orientation_deg: record.orientation_deg,
                    sigma_deg: record.sigma_deg,
                    lag_s: record.lag_s,
                    sigma_lag_s: record.sigma_lag_s,
                    slope_deg_per_s: record.slope_deg_per_s,
                    lag_share: 1.0,
                },
            },
        });
    }

    /// Ends every fit going on into its pass (a clean stop: the journal then holds them).
    pub fn end_all_fits(&mut self) {
        while let Some(fit) = self.fits.pop() {
            self.end_fit(fit);
        }
    }

    /// Passes ended since the estimator had ended `since` (its `stats().passes` then), as
    /// journal records, oldest first; restored passes count as ended.
    pub fn pass_records_since(&self, since: u64) -> impl Iterator<Item = PassRecord> + '_ {
        let new = self.stats.passes.saturating_sub(since) as usize;
        let skip = self.passes.len().saturating_sub(new);
        self.passes.iter().skip(skip).map(|p| {
            let s = &p.timed.solution;
            PassRecord {
                mmsi: p.mmsi,
                first_ns: p.timed.first_ns,
                last_ns: p.timed.last_ns,
                orientation_deg: s.orientation_deg,
                sigma_deg: s.sigma_deg,
                lag_s: s.lag_s,
                sigma_lag_s: s.sigma_lag_s,
                slope_deg_per_s: s.slope_deg_per_s,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::orientation::PassRecord;
    use crate::traffic::TrafficEstimator;

    fn record(mmsi: u32, alpha: f64) -> PassRecord {
        PassRecord {
            mmsi,
            first_ns: 1_000_000_000 * i64::from(mmsi),
            last_ns: 1_000_000_000 * i64::from(mmsi) + 600_000_000_000,
            orientation_deg: alpha,
            sigma_deg: 0.2,
            lag_s: 2.0,
            sigma_lag_s: 0.5,
            slope_deg_per_s: 0.3,
        }
    }

    /// Passes restored give the estimate the passes gave (the joint of two is their
    /// information-weighted mean at the shared lag) and read back as the same records.
    #[test]
    fn restored_passes_are_the_estimate_and_read_back() {
        let config = crate::config::Config::default();
        let mut e = TrafficEstimator::from_config(&config).unwrap();
        assert!(e.estimate().is_none());
        let (a, b) = (record(1, -35.0), record(2, -35.4));
        e.restore_pass(&a);
        e.restore_pass(&b);
        let est = e.estimate().unwrap();
        assert_eq!((est.passes, est.ships_used), (2, 2));
        // Equal sigmas, equal slopes, equal lags: the mean.
        assert!((est.orientation_deg - -35.2).abs() < 1e-9, "{est:?}");
        assert_eq!(e.pass_records_since(0).collect::<Vec<_>>(), vec![a, b]);
        assert_eq!(e.pass_records_since(1).collect::<Vec<_>>(), vec![b]);
        assert_eq!(e.pass_records_since(2).count(), 0);
    }
}
