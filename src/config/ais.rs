//! The `[ais]` table: ships of opportunity (issue 15). Optional in a config file: without
//! it, no AIS input and the shipped rules for placing a ship's noise.

use serde::{Deserialize, Serialize};

/// The most ships held at once (each holds its track, `fixes_kept` fixes).
pub const MAX_AIS_SHIPS: usize = 4096;

/// AIS traffic as a calibration source.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AisConfig {
    /// Live: the UDP address AIS sentences arrive on from a receiver or relay; "" for none.
    pub udp_listen: String,
    /// Where a ship's noise source sits from its AIS antenna, unless `ships` says
    /// otherwise for its MMSI.
    pub source_offset: SourceOffsetRule,
    /// Per-MMSI lever arms that override `source_offset`.
    #[serde(default)]
    pub ships: Vec<AisShipConfig>,
    /// Ships tracked at once; a report of one more ship is refused and counted.
    pub max_ships: usize,
    /// Reports of a ship farther than this from the array, metres, are refused and counted
    /// (too far to hear, and a wrong position is usually far).
    pub max_range_m: f64,
    /// Fixes of one ship further apart than this, seconds, are a gap: no position is
    /// interpolated across it.
    pub max_report_gap_s: f64,
    /// Fixes held per ship (the oldest dropped beyond it).
    pub fixes_kept: usize,
}

/// One ship's lever arm, by MMSI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AisShipConfig {
    pub mmsi: u32,
    /// [forward, starboard] metres from the AIS antenna along the heading.
    pub source_offset_m: [f64; 2],
}

/// `ais.source_offset`: "stern" (the propeller: dimension B aft of the antenna, on the
/// centre line) or [forward, starboard] metres for every ship.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SourceOffsetRule {
    Named(OffsetName),
    Metres([f64; 2]),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OffsetName {
    Stern,
}

impl Default for AisConfig {
    fn default() -> Self {
        AisConfig {
            udp_listen: String::new(),
            source_offset: SourceOffsetRule::Named(OffsetName::Stern),
            ships: Vec::new(),
            max_ships: 64,
            max_range_m: 20_000.0,
            max_report_gap_s: 60.0,
            fixes_kept: 2048,
        }
    }
}

impl AisConfig {
    /// The UDP address to listen on, if any (validated: it parses).
    pub fn udp_address(&self) -> Option<std::net::SocketAddr> {
        self.udp_listen.parse().ok()
    }

    /// The checks of [`crate::config::Config::validate`] for this table: (key, message).
    pub(super) fn check(&self) -> Result<(), (String, String)> {
        let bad = |key: &str, message: String| Err((key.to_string(), message));
        if !self.udp_listen.is_empty() && self.udp_address().is_none() {
            return bad(
                "ais.udp_listen",
                format!(
                    "{:?} is not an address and port such as 127.0.0.1:10110 (or \"\" for none)",
                    self.udp_listen
                ),
            );
        }
        if let SourceOffsetRule::Metres(m) = self.source_offset {
            if !m.iter().all(|v| v.is_finite() && v.abs() <= 500.0) {
                return bad(
                    "ais.source_offset",
                    format!("{m:?} is not within 500 m of the antenna"),
                );
            }
        }
        for (i, s) in self.ships.iter().enumerate() {
            if !s
                .source_offset_m
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 500.0)
            {
                return bad(
                    &format!("ais.ships[{i}].source_offset_m"),
                    format!("{:?} is not within 500 m of the antenna", s.source_offset_m),
                );
            }
            if self.ships[..i].iter().any(|o| o.mmsi == s.mmsi) {
                return bad(
                    &format!("ais.ships[{i}].mmsi"),
                    format!("MMSI {} is listed twice", s.mmsi),
                );
            }
        }
        if !(1..=MAX_AIS_SHIPS).contains(&self.max_ships) {
            return bad(
                "ais.max_ships",
                format!("{} is not in [1, {MAX_AIS_SHIPS}]", self.max_ships),
            );
        }
        if !(self.max_range_m.is_finite() && (100.0..=200_000.0).contains(&self.max_range_m)) {
            return bad(
                "ais.max_range_m",
                format!("{} m is not in [100, 200000]", self.max_range_m),
            );
        }
        // Class B reports every 30 s; a gap shorter than that would split every track.
        if !(self.max_report_gap_s.is_finite() && (30.0..=3600.0).contains(&self.max_report_gap_s))
        {
            return bad(
                "ais.max_report_gap_s",
                format!("{} s is not in [30, 3600]", self.max_report_gap_s),
            );
        }
        if !(16..=1_000_000).contains(&self.fixes_kept) {
            return bad(
                "ais.fixes_kept",
                format!("{} is not in [16, 1000000]", self.fixes_kept),
            );
        }
        Ok(())
    }

    /// The lever arm configured for `mmsi`, if `ships` lists it.
    pub fn ship_offset_m(&self, mmsi: u32) -> Option<[f64; 2]> {
        self.ships
            .iter()
            .find(|s| s.mmsi == mmsi)
            .map(|s| s.source_offset_m)
    }
}
