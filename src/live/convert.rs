//! Conversions between the wire layouts (`wire.rs`, which knows nothing of the crate's
//! domain) and the domain types, at the edge where messages are sent and received.

use crate::base::fix::Fix;
use crate::bearing::Bearing;
use crate::orientation::Estimate;
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientFrequencyDetail,
    SonorientFrequencyEstimate, SonorientGpsFix, SonorientOrientation, FREQUENCY_DISAGREES,
    FREQUENCY_KEPT, LAYOUT_VERSION, MAX_FREQUENCIES, METHOD_PAPER, METHOD_SINE,
};

// Every frequency config accepts has a slot in the orientation message.
const _: () = assert!(crate::config::MAX_FREQUENCIES == MAX_FREQUENCIES);

impl From<&Fix> for SonorientGpsFix {
    fn from(f: &Fix) -> Self {
        SonorientGpsFix {
            layout_version: LAYOUT_VERSION,
            quality: f.quality,
            timestamp_ns: f.timestamp_ns,
            latitude_deg: f.latitude_deg,
            longitude_deg: f.longitude_deg,
            hdop: f.hdop,
            source_id: f.source_id,
        }
    }
}

impl From<&SonorientGpsFix> for Fix {
    fn from(w: &SonorientGpsFix) -> Self {
        Fix {
            timestamp_ns: w.timestamp_ns,
            latitude_deg: w.latitude_deg,
            longitude_deg: w.longitude_deg,
            quality: w.quality,
            hdop: w.hdop,
            source_id: w.source_id,
        }
    }
}

impl SonorientBearing {
    pub fn new(frequency_index: u32, b: &Bearing) -> Self {
        SonorientBearing {
            layout_version: LAYOUT_VERSION,
            frequency_index,
            timestamp_ns: b.timestamp_ns,
            frequency_hz: b.frequency_hz,
            xi: b.xi,
            peak_over_floor_db: b.peak_over_floor_db as f32,
            eigen_ratio_db: b.eigen_ratio_db as f32,
            snapshots: b.snapshots,
            flags: 0,
        }
    }
}

impl SonorientOrientation {
    /// The wire form of `e`; frequencies beyond [`MAX_FREQUENCIES`] are left out (the
    /// daemon refuses such configs). The layout is fixed; its `delta_deg` and `pairs` carry
    /// the estimate's neutral residual and input count (paper: 2 asin(Delta / 2) of the
    /// best cell and its pairs; sine: asin of the weighted RMS xi residual and the bearings
    /// used); the rest of each method's detail (`Estimate::detail`) is not on the wire.
    pub fn new(e: &Estimate, timestamp_ns: i64, sequence: u64) -> Self {
        let mut per_frequency = [SonorientFrequencyEstimate::default(); MAX_FREQUENCIES];
        for (slot, f) in per_frequency.iter_mut().zip(&e.per_frequency) {
            *slot = SonorientFrequencyEstimate {
                frequency_hz: f.frequency_hz,
                orientation_deg: f.orientation_deg,
                lag_s: f.lag_s,
                eta: f.eta,
                delta_deg: f.delta_deg,
                pairs: f.pairs,
                ci95_lo_deg: f.ci95_deg.map_or(f64::NAN, |c| c[0]),
                ci95_hi_deg: f.ci95_deg.map_or(f64::NAN, |c| c[1]),
            };
        }
        SonorientOrientation {
            layout_version: LAYOUT_VERSION,
            frequencies: e.per_frequency.len().min(MAX_FREQUENCIES) as u32,
            timestamp_ns,
            orientation_deg: e.orientation_deg,
            u: e.u,
            v: e.v,
            lag_s: e.lag_s,
            eta: e.eta,
            delta_deg: e.delta_deg,
            pairs: e.pairs,
            sequence,
            ci95_lo_deg: e.ci95_deg.map_or(f64::NAN, |c| c[0]),
            ci95_hi_deg: e.ci95_deg.map_or(f64::NAN, |c| c[1]),
            warnings: crate::orientation::warnings::bits_of(e),
            progress: e.progress.map_or(0, |p| p.bits()),
            per_frequency,
        }
    }
}

impl SonorientEstimateDetail {
    /// The detail of estimate `e`, published as `sequence`.
    pub fn new(e: &Estimate, sequence: u64) -> Self {
        let mut per_frequency = [SonorientFrequencyDetail::default(); MAX_FREQUENCIES];
        for (slot, f) in per_frequency.iter_mut().zip(&e.per_frequency) {
            *slot = SonorientFrequencyDetail {
                state: if f.in_combination {
                    FREQUENCY_KEPT
                } else {
                    FREQUENCY_DISAGREES
                },
                eta_in_range: u32::from(f.eta_in_range),
                side: match f.side {
                    crate::config::Side::Right => 1,
                    crate::config::Side::Left => -1,
                    crate::config::Side::Auto => 0,
                },
                reserved: 0,
                inputs_used: f.pairs,
                inputs_excluded: f.excluded(),
            };
        }
        SonorientEstimateDetail {
            layout_version: LAYOUT_VERSION,
            frequencies: e.per_frequency.len().min(MAX_FREQUENCIES) as u32,
            sequence,
            method: match e.method {
                crate::config::Method::Paper => METHOD_PAPER,
                crate::config::Method::Sine => METHOD_SINE,
            },
            reserved: 0,
            per_frequency,
        }
    }
}
