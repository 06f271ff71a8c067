//! Ships of opportunity (issue 15): every ship the array may hear, each its own track
//! (`track`: its reports through the same glitch gate as the GPS ship's, a local line fit
//! for position and velocity), lever arm (`lever_arm`: the propeller from the AIS
//! dimensions) and report rate (class A every 2 to 10 s, class B every 30 s, and gaps),
//! and the test that ties a line to a ship by its Doppler (`doppler`). Pure and
//! synchronous: the AIS decoder feeds it, the estimator reads it.

pub mod doppler;
pub mod lever_arm;
pub mod track;

use serde::Serialize;

pub use doppler::{best_doppler_fit, fit_doppler, DopplerFit};
pub use lever_arm::{source_offset_m, OffsetOrigin};
pub use track::{ShipState, ShipTrack};

/// The East, North velocity of a speed over ground (knots) and course over ground
/// (degrees clockwise from North), as AIS reports them.
pub fn velocity_from_sog_cog(sog_knots: f64, cog_deg: f64) -> [f64; 2] {
    let v = sog_knots * 1852.0 / 3600.0;
    let c = cog_deg.to_radians();
    [v * c.sin(), v * c.cos()]
}

use crate::base::fix::Fix;
use crate::base::geo::EnuFrame;
use crate::config::AisConfig;
use crate::config::Config;
use crate::pipeline::fix_gate::{FixFilter, FixFilterStats, FixRejection};

/// AIS position accuracy without DGPS ("accuracy" flag 0) is 10 m or worse: the glitch
/// gate allows for this much noise per fix.
pub const AIS_POSITION_SIGMA_M: f64 = 10.0;

/// Static reports held per ship the fleet may hold (`ais.max_ships`): the ships in the
/// receiver's reach outnumber those heard.
const STATICS_KEPT_PER_SHIP: usize = 16;

/// Report intervals are counted in whole seconds up to this; longer ones in the last bin.
const INTERVAL_BINS: usize = 64;

/// Which kind of reports a ship sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ShipClass {
    /// AIS class A (messages 1, 2, 3): every 2 to 10 s under way, 3 min at anchor.
    A,
    /// AIS class B (18, 19): every 30 s under way (CS), 5 to 30 s (SO).
    B,
    /// Long-range AIS (27): every 3 min.
    LongRange,
    /// A ship with its own GPS on `sonorient/gps` (a calibration ship).
    Gps,
}

/// How often a ship reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportStats {
    /// Reports accepted into the track.
    pub reports: u64,
    /// Intervals between accepted reports, by whole seconds (the last bin: 63 s or more).
    #[serde(skip)]
    intervals: [u32; INTERVAL_BINS],
    /// Intervals above `ais.max_report_gap_s`: the track has a gap there.
    pub gaps: u64,
    /// The longest interval, seconds.
    pub longest_interval_s: f64,
    #[serde(skip)]
    last_ns: Option<i64>,
}

impl Default for ReportStats {
    fn default() -> Self {
        ReportStats {
            reports: 0,
            intervals: [0; INTERVAL_BINS],
            gaps: 0,
            longest_interval_s: 0.0,
            last_ns: None,
        }
    }
}

impl ReportStats {
    fn see(&mut self, t_ns: i64, max_gap_s: f64) {
        if let Some(last) = self.last_ns {
            let dt = (t_ns - last) as f64 * 1e-9;
            self.intervals[(dt.floor().max(0.0) as usize).min(INTERVAL_BINS - 1)] += 1;
            self.gaps += u64::from(dt > max_gap_s);
            self.longest_interval_s = self.longest_interval_s.max(dt);
        }
        self.last_ns = Some(t_ns);
        self.reports += 1;
    }

    /// The median interval between reports, whole seconds (63: 63 s or more); None
    /// before two reports.
    pub fn median_interval_s(&self) -> Option<u32> {
        let total: u32 = self.intervals.iter().sum();
        let mut seen = 0;
        for (s, &n) in self.intervals.iter().enumerate() {
            seen += n;
            if total > 0 && 2 * seen >= total {
                return Some(s as u32);
            }
        }
        None
    }
}

/// One ship.
#[derive(Debug, Clone)]
pub struct Ship {
    pub mmsi: u32,
    pub class: ShipClass,
    pub name: Option<String>,
    /// AIS dimensions [A bow, B stern, C port, D starboard] metres from the antenna.
    pub dimensions_m: Option<[f64; 4]>,
    pub track: ShipTrack,
    pub reports: ReportStats,
    gate: FixFilter,
}

impl Ship {
    /// Its lever arm under `config` and where that came from.
    pub fn source_offset_m(&self, config: &AisConfig) -> ([f64; 2], OffsetOrigin) {
        source_offset_m(config, self.mmsi, self.dimensions_m)
    }

    /// Its reports refused by the glitch gate, by reason.
    pub fn gate_stats(&self) -> &FixFilterStats {
        self.gate.stats()
    }
}

/// Why a report was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// The glitch gate's reason (quality, range, backwards, speed).
    Gate(FixRejection),
    /// Farther than `ais.max_range_m` from the array.
    Far,
    /// `ais.max_ships` ships are held already.
    Full,
}

/// What happened to the reports. Every report lands in exactly one of `accepted`,
/// `refused_gate`, `refused_far`, `refused_full`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct FleetStats {
    pub accepted: u64,
    pub refused_gate: u64,
    pub refused_far: u64,
    pub refused_full: u64,
    /// Static reports (name, dimensions) taken; those of a ship that could not be held
    /// are counted in `statics_refused`.
    pub statics: u64,
    pub statics_refused: u64,
}

/// Every ship heard of, by MMSI.
#[derive(Debug, Clone)]
pub struct Fleet {
    config: AisConfig,
    origin: EnuFrame,
    max_speed_mps: f64,
    /// Sorted by MMSI.
    ships: Vec<Ship>,
    frame_clock_ns: Option<i64>,
    /// Names and dimensions by MMSI, from static reports.
    statics: std::collections::BTreeMap<u32, (Option<String>, Option<[f64; 4]>)>,
    stats: FleetStats,
}

impl Fleet {
    /// The fleet of a validated config: ships placed in the array's frame, gated at
    /// `live.max_ship_speed_mps`.
    pub fn from_config(config: &Config) -> Fleet {
        Fleet {
            config: config.ais.clone(),
            origin: EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0),
            max_speed_mps: config.live.max_ship_speed_mps,
            ships: Vec::new(),
            frame_clock_ns: None,
            statics: Default::default(),
            stats: FleetStats::default(),
        }
    }

    pub fn config(&self) -> &AisConfig {
        &self.config
    }

    pub fn ships(&self) -> &[Ship] {
        &self.ships
    }

    pub fn ship(&self, mmsi: u32) -> Option<&Ship> {
        let i = self.ships.binary_search_by_key(&mmsi, |s| s.mmsi).ok()?;
        Some(&self.ships[i])
    }

    pub fn stats(&self) -> &FleetStats {
        &self.stats
    }

    /// The acquisition clock (a fix far ahead of it is a time glitch).
    pub fn observe_frame_time(&mut self, timestamp_ns: i64) {
        self.frame_clock_ns = Some(
            self.frame_clock_ns
                .map_or(timestamp_ns, |t| t.max(timestamp_ns)),
        );
    }

    /// A position report of ship `fix.source_id` (its MMSI) of `class`, in time order per
    /// ship, with the velocity it reported (East, North m/s, from SOG and COG) if any; the
    /// index of the ship in [`Self::ships`] where taken.
    pub fn add_report(
        &mut self,
        class: ShipClass,
        fix: &Fix,
        velocity_mps: Option<[f64; 2]>,
    ) -> Result<usize, Refusal> {
        let verdict = self.take(class, fix, velocity_mps);
        match verdict {
            Ok(_) => self.stats.accepted += 1,
            Err(Refusal::Gate(_)) => self.stats.refused_gate += 1,
            Err(Refusal::Far) => self.stats.refused_far += 1,
            Err(Refusal::Full) => self.stats.refused_full += 1,
        }
        verdict
    }

    /// A static report: name and dimensions (either may be missing: class B sends them in
    /// two parts), for the ship now or when its first position comes.
    pub fn add_static(&mut self, mmsi: u32, name: Option<&str>, dimensions_m: Option<[f64; 4]>) {
        // Held by MMSI beside the ships, not as one: static reports come every 6 minutes
        // from every ship in reach of the receiver, most of them never heard.
        let known = self.statics.contains_key(&mmsi);
        if !known && self.statics.len() >= STATICS_KEPT_PER_SHIP * self.config.max_ships {
            self.stats.statics_refused += 1;
            return;
        }
        let entry = self.statics.entry(mmsi).or_default();
        if let Some(n) = name {
            entry.0 = Some(n.to_string());
        }
        if dimensions_m.is_some() {
            entry.1 = dimensions_m;
        }
        let (name, dimensions) = entry.clone();
        if let Ok(i) = self.ships.binary_search_by_key(&mmsi, |s| s.mmsi) {
            self.ships[i].name = name;
            self.ships[i].dimensions_m = dimensions;
        }
        self.stats.statics += 1;
    }

    /// Drops the ships whose newest report is before `before_ns` (or that never
    /// reported a position), except those in `keep`; returns how many.
    pub fn retire(&mut self, before_ns: i64, keep: &[u32]) -> usize {
        let n = self.ships.len();
        self.ships.retain(|s| {
            keep.contains(&s.mmsi) || s.track.span_ns().is_some_and(|(_, last)| last >= before_ns)
        });
        n - self.ships.len()
    }

    fn take(
        &mut self,
        class: ShipClass,
        fix: &Fix,
        velocity_mps: Option<[f64; 2]>,
    ) -> Result<usize, Refusal> {
        let i = match self.ships.binary_search_by_key(&fix.source_id, |s| s.mmsi) {
            Ok(i) => i,
            Err(_) => {
                // A new ship is held only once its first report is in range.
                let [x, y, _] = self.origin.to_enu(fix.latitude_deg, fix.longitude_deg, 0.0);
                if !(x.hypot(y) <= self.config.max_range_m) {
                    return Err(Refusal::Far);
                }
                self.index_or_insert(fix.source_id, class)
                    .ok_or(Refusal::Full)?
            }
        };
        let max_gap = self.config.max_report_gap_s;
        // Far first: the gate would take the fix as its reference otherwise.
        let [x, y, _] = self.origin.to_enu(fix.latitude_deg, fix.longitude_deg, 0.0);
        if !(x.hypot(y) <= self.config.max_range_m) {
            return Err(Refusal::Far);
        }
        let ship = &mut self.ships[i];
        if ship.reports.reports == 0 {
            ship.class = class;
        }
        if let Some(t) = self.frame_clock_ns {
            ship.gate.observe_frame_time(t);
        }
        let local = ship.gate.check(fix).map_err(Refusal::Gate)?;
        ship.track.push_with_velocity(local, velocity_mps);
        ship.reports.see(local.timestamp_ns, max_gap);
        Ok(i)
    }

    fn index_or_insert(&mut self, mmsi: u32, class: ShipClass) -> Option<usize> {
        match self.ships.binary_search_by_key(&mmsi, |s| s.mmsi) {
            Ok(i) => Some(i),
            Err(_) if self.ships.len() >= self.config.max_ships => None,
            Err(i) => {
                let sigma = match class {
                    ShipClass::Gps => 1.0,
                    _ => AIS_POSITION_SIGMA_M,
                };
                let (name, dimensions_m) = self.statics.get(&mmsi).cloned().unwrap_or_default();
                self.ships.insert(
                    i,
                    Ship {
                        mmsi,
                        class,
                        name,
                        dimensions_m,
                        track: ShipTrack::new(self.config.fixes_kept, self.config.max_report_gap_s),
                        reports: ReportStats::default(),
                        gate: FixFilter::new(self.origin, self.max_speed_mps, sigma),
                    },
                );
                Some(i)
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod heard;
#[cfg(test)]
mod tests;
