//! Conversions between the wire layouts (`wire.rs`, which knows nothing of the crate's
//! domain) and the domain types, at the edge where messages are sent and received.

use crate::base::fix::Fix;
use crate::bearing::Bearing;
use crate::orientation::Estimate;
use crate::traffic::{TrafficEstimate, TrafficSummary};
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientFrequencyDetail,
    SonorientFrequencyEstimate, SonorientGpsFix, SonorientOrientation, SonorientTraffic,
    SonorientTrafficShip, ESTIMATE_DETAIL_LAYOUT_VERSION, FREQUENCY_DISAGREES, FREQUENCY_KEPT,
    LAYOUT_VERSION, MAX_FREQUENCIES, MAX_TRAFFIC_SHIPS, METHOD_PAPER, METHOD_SINE, METHOD_TRAFFIC,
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
        let leg = e.progress.and_then(|p| p.next_leg);
        SonorientEstimateDetail {
            layout_version: ESTIMATE_DETAIL_LAYOUT_VERSION,
            frequencies: e.per_frequency.len().min(MAX_FREQUENCIES) as u32,
            sequence,
            method: match e.method {
                crate::config::Method::Paper => METHOD_PAPER,
                crate::config::Method::Sine => METHOD_SINE,
            },
            reserved: 0,
            per_frequency,
            next_leg_course_deg: leg.map_or(f64::NAN, |l| l.course_deg),
            next_leg_duration_s: leg.map_or(f64::NAN, |l| l.duration_s),
            next_leg_half_width_deg: leg.map_or(f64::NAN, |l| l.half_width_deg),
        }
    }
}

/// The traffic estimate on the wire: `/orientation` carries the joint orientation, its
/// interval and the shared lag (no per-frequency entries: the tonals are the ships', see
/// `/traffic`); `eta` and `delta_deg` are NaN (each ship's fit has its own).
pub fn traffic_orientation(
    e: &TrafficEstimate,
    target_ci_deg: f64,
    timestamp_ns: i64,
    sequence: u64,
) -> SonorientOrientation {
    use crate::orientation::progress::{
        ASSESSED_BIT, LAG_DETERMINED_BIT, LAG_DETERMINED_S, TARGET_MET_BIT,
    };
    let half_width = 0.5 * (e.ci95_deg[1] - e.ci95_deg[0]);
    let lag_determined = e.lag_ci95_s <= LAG_DETERMINED_S;
    let mut progress = ASSESSED_BIT;
    if lag_determined {
        progress |= LAG_DETERMINED_BIT;
        if half_width <= target_ci_deg {
            progress |= TARGET_MET_BIT;
        }
    }
    let alpha = e.orientation_deg.to_radians();
    SonorientOrientation {
        layout_version: LAYOUT_VERSION,
        frequencies: 0,
        timestamp_ns,
        orientation_deg: e.orientation_deg,
        u: alpha.sin(),
        v: alpha.cos(),
        lag_s: e.lag_s,
        eta: f64::NAN,
        delta_deg: f64::NAN,
        pairs: e.ships.iter().map(|s| s.estimate.pairs).sum(),
        sequence,
        ci95_lo_deg: e.ci95_deg[0],
        ci95_hi_deg: e.ci95_deg[1],
        // Bit 2 as for the tonal methods: wider than 10 deg.
        warnings: if 2.0 * half_width > crate::orientation::warnings::WIDE_INTERVAL_DEG {
            2
        } else {
            0
        },
        progress,
        per_frequency: [SonorientFrequencyEstimate::default(); MAX_FREQUENCIES],
    }
}

/// The detail beside a traffic estimate: the method, no per-frequency entries.
pub fn traffic_detail(sequence: u64) -> SonorientEstimateDetail {
    SonorientEstimateDetail {
        layout_version: ESTIMATE_DETAIL_LAYOUT_VERSION,
        frequencies: 0,
        sequence,
        method: METHOD_TRAFFIC,
        reserved: 0,
        per_frequency: [SonorientFrequencyDetail::default(); MAX_FREQUENCIES],
        next_leg_course_deg: f64::NAN,
        next_leg_duration_s: f64::NAN,
        next_leg_half_width_deg: f64::NAN,
    }
}

/// The ships, passes and turn behind a traffic estimate, on `/traffic`.
pub fn traffic_message(
    e: &TrafficEstimate,
    summary: &TrafficSummary,
    sequence: u64,
) -> SonorientTraffic {
    let (stats, ais) = (&summary.stats, &summary.ais);
    let mut ship = [SonorientTrafficShip::default(); MAX_TRAFFIC_SHIPS];
    for (slot, s) in ship.iter_mut().zip(&e.ships) {
        let ci = s.estimate.ci95_deg.unwrap_or([f64::NAN; 2]);
        *slot = SonorientTrafficShip {
            mmsi: s.mmsi,
            lines: s.lines.len() as u32,
            in_combination: u32::from(s.in_combination),
            reserved: 0,
            orientation_deg: s.estimate.orientation_deg,
            ci95_lo_deg: ci[0],
            ci95_hi_deg: ci[1],
            lag_s: s.estimate.lag_s,
            orientation_at_common_lag_deg: s.orientation_at_common_lag_deg,
            bearings: s.estimate.pairs,
        };
    }
    let c = e.change;
    SonorientTraffic {
        layout_version: LAYOUT_VERSION,
        ships: e.ships.len().min(MAX_TRAFFIC_SHIPS) as u32,
        sequence,
        ships_used: e.ships_used as u32,
        passes: e.passes as u32,
        change: u32::from(c.is_some()),
        ships_heard: summary.ships_heard as u32,
        change_after_ns: c.map_or(0, |c| c.after_ns),
        change_before_ns: c.map_or(0, |c| c.before_ns),
        before_deg: c.map_or(f64::NAN, |c| c.orientation_before_deg),
        before_sigma_deg: c.map_or(f64::NAN, |c| c.sigma_before_deg),
        after_deg: c.map_or(f64::NAN, |c| c.orientation_after_deg),
        after_sigma_deg: c.map_or(f64::NAN, |c| c.sigma_after_deg),
        lag_ci95_s: e.lag_ci95_s,
        lines: stats.lines,
        lines_associated: stats.lines_associated,
        lines_without_ship: stats.lines_without_ship,
        lines_ambiguous: stats.lines_ambiguous,
        ais_positions: ais.positions,
        ais_refused: ais.positions_refused,
        ship,
    }
}
