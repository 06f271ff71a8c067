//! The scenario of a simulated calibration run: the truth the estimator should recover
//! (orientation, elevation, clock offset) and the ship, its route and tonals.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::traffic::AisShip;

/// The scenario shipped with sonorient; `Scenario::default()` parses it.
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("../../config/scenarios/default.toml");
/// The built-in scenario of ships of opportunity (`--scenario traffic`).
pub const TRAFFIC_SCENARIO_TOML: &str = include_str!("../../config/scenarios/traffic.toml");

#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("scenario {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("scenario {origin}: key `{key}`: {message}")]
    Invalid {
        origin: String,
        key: String,
        message: String,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Seed of the random generator (phases, sensor noise, GPS noise).
    pub seed: u64,
    /// Acquisition-clock time of the first sample, RFC 3339 UTC; also the GPS time at which
    /// the ship is at `route_m[0]`.
    pub start_utc: String,
    /// Length of the recording, seconds.
    pub duration_s: f64,
    /// Samples per second per channel.
    pub sample_rate_hz: f64,
    /// True orientation alpha of the array axis n, degrees clockwise from North.
    pub orientation_deg: f64,
    /// Elevation psi of the arriving wave at sensor 0, degrees (eta = cos psi), held
    /// wherever the ship is; 0 when `source_height_m` is given.
    pub elevation_deg: f64,
    /// The other elevation model: the source at this fixed height, metres, above the
    /// array's (horizontal) plane, so that the elevation falls with range (a seafloor
    /// array under a surface ship). None: the constant `elevation_deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_height_m: Option<f64>,
    /// Acquisition clock minus GPS time, seconds.
    pub clock_offset_s: f64,
    /// RMS of the white Gaussian noise of each channel; positive, as the tonals' SNR is
    /// relative to it.
    pub noise_rms: f64,
    /// GPS time between fixes, seconds.
    pub fix_interval_s: f64,
    /// Standard deviation of the GPS error on East and on North, metres.
    pub gps_noise_m: f64,
    pub ship: Ship,
    pub tonals: Vec<Tonal>,
    /// Other sources heard by the array, with no GPS track.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub interferers: Vec<Interferer>,
    /// The array turned during the recording (a trawl, a storm): from `at_s` seconds of
    /// the recording on, its axis points `orientation_deg`. Files only (`simulate
    /// --live` refuses it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub array_turn: Option<ArrayTurn>,
    /// Ships with AIS (issue 15): heard by the array, their reports written to
    /// `ais.nmea`. With some, the GPS ship may be silent (`tonals = []`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ais_ships: Vec<AisShip>,
}

/// A turn of the array: its orientation from a time of the recording on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArrayTurn {
    /// Seconds from the recording's first sample.
    pub at_s: f64,
    /// The orientation alpha from then on, degrees clockwise from North.
    pub orientation_deg: f64,
}

/// Another source: its own route, speed, elevation model and tonals; no fixes written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interferer {
    /// Speed along the route, m/s (0, or one waypoint: fixed).
    pub speed_mps: f64,
    /// Waypoints [East, North], metres from subarray sensor 0.
    pub route_m: Vec<[f64; 2]>,
    /// As the scenario's: the constant elevation at sensor 0, degrees.
    #[serde(default)]
    pub elevation_deg: f64,
    /// As the scenario's: a fixed height above the array's plane instead.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_height_m: Option<f64>,
    pub tonals: Vec<Tonal>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ship {
    /// Speed along the route, m/s.
    pub speed_mps: f64,
    /// Waypoints [East, North], metres from subarray sensor 0, of the GPS antenna (the
    /// fixes written are its positions).
    pub route_m: Vec<[f64; 2]>,
    /// Where the noise source sits from the antenna, [forward, starboard] metres along the
    /// ship's heading (the lever arm); needs a route with length to have a heading.
    #[serde(default, skip_serializing_if = "is_zero_offset")]
    pub source_offset_m: [f64; 2],
}

fn is_zero_offset(offset: &[f64; 2]) -> bool {
    *offset == [0.0, 0.0]
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tonal {
    pub frequency_hz: f64,
    /// Tonal power over noise power per channel at 1 km (slant) range, dB, in
    /// [-100, 200]: up to 200 so that a run can be noise-free to f32 precision.
    pub snr_db_at_1km: f64,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario::from_toml_str(DEFAULT_SCENARIO_TOML, "built-in default")
            .expect("the shipped config/scenarios/default.toml is valid")
    }
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Scenario::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let scenario: Scenario =
            crate::config::parse_toml(text).map_err(|message| ScenarioError::Parse {
                origin: origin.to_string(),
                message,
            })?;
        scenario.validate(origin)?;
        Ok(scenario)
    }

    /// `start_utc` as UTC ns since the Unix epoch, if it parses.
    pub fn start_ns(&self) -> Option<i64> {
        chrono::DateTime::parse_from_rfc3339(&self.start_utc)
            .ok()?
            .timestamp_nanos_opt()
    }

    /// Samples per channel in the recording.
    pub fn samples(&self) -> u64 {
        (self.duration_s * self.sample_rate_hz).round() as u64
    }

    /// Checks every value's range and the relations between keys.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, message: String| ScenarioError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            message,
        };
        let in_range = |key: &str, x: f64, lo: f64, hi: f64| {
            if x.is_finite() && (lo..=hi).contains(&x) {
                Ok(())
            } else {
                Err(bad(key, format!("{x} is not in [{lo}, {hi}]")))
            }
        };
        if self.start_ns().is_none() {
            return Err(bad(
                "start_utc",
                format!(
                    "\"{}\" is not an RFC 3339 time such as 2026-06-01T10:00:00Z",
                    self.start_utc
                ),
            ));
        }
        in_range("sample_rate_hz", self.sample_rate_hz, 100.0, 1.0e6)?;
        in_range("duration_s", self.duration_s, 0.0, 86_400.0)?;
        if self.samples() == 0 {
            return Err(bad("duration_s", "gives no sample".into()));
        }
        if self.samples() as f64 > 1.0e10 {
            return Err(bad(
                "duration_s",
                "more than 1e10 samples per channel".into(),
            ));
        }
        in_range("orientation_deg", self.orientation_deg, -180.0, 180.0)?;
        in_range("elevation_deg", self.elevation_deg, -89.0, 89.0)?;
        if let Some(h) = self.source_height_m {
            in_range("source_height_m", h, -MAX_HEIGHT_M, MAX_HEIGHT_M)?;
            if self.elevation_deg != 0.0 {
                return Err(bad(
                    "source_height_m",
                    format!(
                        "is given, so elevation_deg must be 0 (it is {}): the elevation \
                         follows from the height",
                        self.elevation_deg
                    ),
                ));
            }
        }
        in_range("clock_offset_s", self.clock_offset_s, -3600.0, 3600.0)?;
        // The tonal amplitudes are set relative to the noise (snr_db_at_1km): zero noise
        // would silence them. A near noise-free run takes a small noise and a high SNR.
        if !(self.noise_rms.is_finite() && self.noise_rms > 0.0 && self.noise_rms <= 1.0e6) {
            return Err(bad(
                "noise_rms",
                format!(
                    "{} is not in (0, 1e6] (the tonals' SNR is relative to it)",
                    self.noise_rms
                ),
            ));
        }
        in_range("fix_interval_s", self.fix_interval_s, 1.0e-3, 3600.0)?;
        in_range("gps_noise_m", self.gps_noise_m, 0.0, 1.0e4)?;
        in_range("ship.speed_mps", self.ship.speed_mps, 0.0, 100.0)?;
        validate_route(&self.ship.route_m, "ship.route_m", origin)?;
        let offset = self.ship.source_offset_m;
        for (k, x) in offset.iter().enumerate() {
            in_range(&format!("ship.source_offset_m[{k}]"), *x, -1000.0, 1000.0)?;
        }
        if offset != [0.0, 0.0] && route_length(&self.ship.route_m) <= 0.0 {
            return Err(bad(
                "ship.source_offset_m",
                "needs a route with two distinct waypoints: a ship without a route has no \
                 heading to set the lever arm along"
                    .into(),
            ));
        }
        if self.tonals.is_empty() && self.ais_ships.is_empty() {
            return Err(bad(
                "tonals",
                "lists no tonal (and no ais_ships are heard)".into(),
            ));
        }
        self.validate_tonals(&self.tonals, "tonals", origin)?;
        if let Some(t) = &self.array_turn {
            in_range("array_turn.at_s", t.at_s, 0.0, self.duration_s)?;
            in_range(
                "array_turn.orientation_deg",
                t.orientation_deg,
                -180.0,
                180.0,
            )?;
        }
        for (j, f) in self.interferers.iter().enumerate() {
            let source = (f.speed_mps, f.elevation_deg, f.source_height_m);
            self.validate_source(
                &format!("interferers[{j}]"),
                source,
                &f.route_m,
                &f.tonals,
                origin,
            )?;
        }
        for (j, f) in self.ais_ships.iter().enumerate() {
            let key = |k: &str| format!("ais_ships[{j}].{k}");
            f.check().map_err(|(k, m)| bad(&key(&k), m))?;
            if self.ais_ships[..j].iter().any(|o| o.mmsi == f.mmsi) {
                return Err(bad(
                    &key("mmsi"),
                    format!("MMSI {} is listed twice", f.mmsi),
                ));
            }
            let source = (f.speed_mps, f.elevation_deg, f.source_height_m);
            self.validate_source(
                &format!("ais_ships[{j}]"),
                source,
                &f.route_m,
                &f.tonals,
                origin,
            )?;
        }
        Ok(())
    }

    /// A source besides the ship (an interferer, an AIS ship) under `prefix`: its (speed,
    /// elevation, height), route and tonals.
    fn validate_source(
        &self,
        prefix: &str,
        (speed_mps, elevation_deg, height_m): (f64, f64, Option<f64>),
        route_m: &[[f64; 2]],
        tonals: &[Tonal],
        origin: &str,
    ) -> Result<(), ScenarioError> {
        let key = |k: &str| format!("{prefix}.{k}");
        let bad = |key: String, message: String| ScenarioError::Invalid {
            origin: origin.to_string(),
            key,
            message,
        };
        let in_range = |k: &str, x: f64, lo: f64, hi: f64| {
            if x.is_finite() && (lo..=hi).contains(&x) {
                Ok(())
            } else {
                Err(bad(key(k), format!("{x} is not in [{lo}, {hi}]")))
            }
        };
        in_range("speed_mps", speed_mps, 0.0, 100.0)?;
        in_range("elevation_deg", elevation_deg, -89.0, 89.0)?;
        if let Some(h) = height_m {
            in_range("source_height_m", h, -MAX_HEIGHT_M, MAX_HEIGHT_M)?;
            if elevation_deg != 0.0 {
                return Err(bad(
                    key("source_height_m"),
                    "is given, so elevation_deg must be 0".into(),
                ));
            }
        }
        validate_route(route_m, &key("route_m"), origin)?;
        if tonals.is_empty() {
            return Err(bad(key("tonals"), "lists no tonal".into()));
        }
        self.validate_tonals(tonals, &key("tonals"), origin)
    }

    /// Frequencies below Nyquist, SNRs in range; `key` names the list in errors.
    fn validate_tonals(
        &self,
        tonals: &[Tonal],
        key: &str,
        origin: &str,
    ) -> Result<(), ScenarioError> {
        let bad = |key: String, message: String| ScenarioError::Invalid {
            origin: origin.to_string(),
            key,
            message,
        };
        let nyquist = self.sample_rate_hz / 2.0;
        for (i, t) in tonals.iter().enumerate() {
            if !(t.frequency_hz.is_finite() && t.frequency_hz > 0.0 && t.frequency_hz < nyquist) {
                return Err(bad(
                    format!("{key}[{i}].frequency_hz"),
                    format!(
                        "{} Hz is not in (0, {nyquist}) (half the sample rate)",
                        t.frequency_hz
                    ),
                ));
            }
            if !(t.snr_db_at_1km.is_finite() && (-100.0..=200.0).contains(&t.snr_db_at_1km)) {
                return Err(bad(
                    format!("{key}[{i}].snr_db_at_1km"),
                    format!("{} is not in [-100, 200]", t.snr_db_at_1km),
                ));
            }
        }
        Ok(())
    }
}

/// The largest |source_height_m|, metres.
const MAX_HEIGHT_M: f64 = 10_000.0;

/// The length of a polyline, metres.
pub(super) fn route_length(points: &[[f64; 2]]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// At least one waypoint, each within 1000 km.
fn validate_route(points: &[[f64; 2]], key: &str, origin: &str) -> Result<(), ScenarioError> {
    let bad = |message: String| ScenarioError::Invalid {
        origin: origin.to_string(),
        key: key.to_string(),
        message,
    };
    if points.is_empty() {
        return Err(bad("has no waypoint".into()));
    }
    for (i, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite() && p[0].hypot(p[1]) <= 1.0e6) {
            return Err(bad(format!("waypoint {i} {p:?} is not within 1000 km")));
        }
    }
    Ok(())
}
