//! One slot of the line chain: the fixed-frequency chain's per-frequency stages
//! (remembered covariance, MUSIC) for whichever line holds the slot.

use crate::bearing::{Bearing, BearingError, OtherPeaks, ORDER_SNAPSHOT_FACTOR};
use crate::config::{ArrayConfig, BearingConfig};
use crate::dsp::covariance::CovarianceStage;
use crate::dsp::music::{MusicError, MusicScanner};

pub(crate) struct Slot {
    /// The line holding the slot.
    pub line: Option<u32>,
    /// Taking snapshots: from the first update window that starts after it was placed.
    pub active: bool,
    /// The snapshot spectrum's bin it reads.
    pub bin: usize,
    pub covariance: CovarianceStage,
    pub scanner: MusicScanner,
}

impl Slot {
    /// A free slot scanning at `frequency_hz`, reading `bin`; errors name the key, as the
    /// fixed-frequency chain's do.
    pub fn new(
        array: &ArrayConfig,
        bearing: &BearingConfig,
        frequency_hz: f64,
        bin: usize,
    ) -> Result<Self, BearingError> {
        let (covariance, scanner) =
            crate::bearing::frequency_stages(array, bearing, frequency_hz, "bearing.band_hz")?;
        Ok(Slot {
            line: None,
            active: false,
            bin,
            covariance,
            scanner,
        })
    }

    /// Forgets the covariance memory; snapshots are taken again from the next window.
    pub fn forget(&mut self) {
        self.covariance.reset();
        self.active = false;
    }

    /// Ends the update window: the bearing at `frequency_hz` from the remembered
    /// covariance, as the fixed-frequency chain computes it; None when no snapshot
    /// entered the window.
    pub fn estimate(
        &mut self,
        timestamp_ns: i64,
        frequency_hz: f64,
        snapshots: u32,
    ) -> Option<Result<Bearing, MusicError>> {
        if !self.covariance.finish_update() {
            return None;
        }
        let stage = &self.covariance;
        let estimate = self.scanner.set_frequency(frequency_hz).and_then(|()| {
            self.scanner.estimate_with_snapshots(
                stage.smoothed(),
                stage.effective_snapshots() * ORDER_SNAPSHOT_FACTOR,
            )
        });
        Some(estimate.map(|e| Bearing {
            timestamp_ns,
            frequency_hz,
            xi: e.xi,
            peak_over_floor_db: e.peak_over_floor_db,
            eigen_ratio_db: e.eigen_ratio_db,
            snapshots,
            signal_power: (stage.update_power() - e.noise_power).max(0.0),
            other_peaks: OtherPeaks::from_slice(&e.other_peaks[..e.other_peaks_len]),
        }))
    }
}
