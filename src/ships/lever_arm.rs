//! Where a ship's noise comes from, relative to its AIS antenna: a ship's loudest tonals
//! are its propeller's and machinery's, at the stern, while its position is the
//! antenna's. AIS static reports give the antenna's distances to bow (A), stern (B), port
//! (C) and starboard (D), so the propeller on the centre line sits B aft and (D - C) / 2 to
//! starboard of it.

use serde::Serialize;

use crate::config::{AisConfig, OffsetName, SourceOffsetRule};

/// Where a ship's lever arm came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OffsetOrigin {
    /// `ais.ships` lists the ship.
    Configured,
    /// `ais.source_offset` gives metres for every ship.
    Global,
    /// The stern rule on the ship's AIS dimensions.
    Dimensions,
    /// The stern rule without dimensions (none received yet, or "not available"): the
    /// antenna itself, [0, 0].
    Unknown,
}

/// The lever arm [forward, starboard] metres of ship `mmsi` with AIS dimensions
/// `dimensions_m` ([A, B, C, D], if received), under `config`.
pub fn source_offset_m(
    config: &AisConfig,
    mmsi: u32,
    dimensions_m: Option<[f64; 4]>,
) -> ([f64; 2], OffsetOrigin) {
    if let Some(m) = config.ship_offset_m(mmsi) {
        return (m, OffsetOrigin::Configured);
    }
    match (config.source_offset, dimensions_m) {
        (SourceOffsetRule::Metres(m), _) => (m, OffsetOrigin::Global),
        // A = C = 0: the ship's size without its antenna's place (ITU-R M.1371).
        (SourceOffsetRule::Named(OffsetName::Stern), Some([a, b, c, d])) if a > 0.0 || c > 0.0 => {
            ([-b, 0.5 * (d - c)], OffsetOrigin::Dimensions)
        }
        (SourceOffsetRule::Named(OffsetName::Stern), Some(_)) => {
            ([0.0, 0.0], OffsetOrigin::Unknown)
        }
        (SourceOffsetRule::Named(OffsetName::Stern), None) => ([0.0, 0.0], OffsetOrigin::Unknown),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AisShipConfig;

    /// A 180 m ship with its antenna 150 m from the bow, 30 m from the stern, 10 m from
    /// port and 22 m from starboard: the propeller is 30 m aft and 6 m to starboard.
    #[test]
    fn the_stern_rule_on_dimensions_and_the_overrides() {
        let mut config = AisConfig::default();
        let dims = Some([150.0, 30.0, 10.0, 22.0]);
        assert_eq!(
            source_offset_m(&config, 1, dims),
            ([-30.0, 6.0], OffsetOrigin::Dimensions)
        );
        assert_eq!(
            source_offset_m(&config, 1, None),
            ([0.0, 0.0], OffsetOrigin::Unknown)
        );
        // The reference point not available: A = C = 0.
        assert_eq!(
            source_offset_m(&config, 1, Some([0.0, 190.0, 0.0, 32.0])),
            ([0.0, 0.0], OffsetOrigin::Unknown)
        );
        config.ships.push(AisShipConfig {
            mmsi: 1,
            source_offset_m: [-12.0, 0.5],
        });
        assert_eq!(
            source_offset_m(&config, 1, dims),
            ([-12.0, 0.5], OffsetOrigin::Configured)
        );
        config.source_offset = SourceOffsetRule::Metres([-20.0, 0.0]);
        assert_eq!(
            source_offset_m(&config, 2, dims),
            ([-20.0, 0.0], OffsetOrigin::Global)
        );
    }
}
