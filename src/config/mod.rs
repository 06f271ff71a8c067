//! Typed configuration: the `[array]` (INTERFACE.md section 4), `[bearing]`,
//! `[orientation]`, `[live]`, `[record]`, `[web]` and `[ais]` tables of the config file, loaded with serde
//! and validated with errors that name the offending key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod ais;
mod validate;
mod validate_lines;
pub use ais::{AisConfig, AisShipConfig, OffsetName, SourceOffsetRule, MAX_AIS_SHIPS};
pub use validate::{MAX_CHANNELS, MAX_PAPER_GRID_CELLS, MAX_SENSORS, MAX_SOURCE_HEIGHT_M};
pub use validate_lines::MAX_LINES;

/// The most frequencies `bearing.frequencies_hz` may list: the orientation message has
/// this many per-frequency slots (the edge checks at compile time that the wire layout
/// agrees, `live/convert.rs`).
pub const MAX_FREQUENCIES: usize = 16;

/// Why a list is needed where `bearing.frequencies_hz` is "auto".
pub const FREQUENCIES_AUTO_REFUSED: &str = "\"auto\" (lines found by the line chain, \
    lines::LineBearings) is not taken here yet: this needs a list of frequencies";

/// The configuration shipped with sonorient; `Config::default()` parses it.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../config/default.toml");

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("config {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("config {origin}: key `{key}`: {message}")]
    Invalid {
        origin: String,
        key: String,
        message: String,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub array: ArrayConfig,
    pub bearing: BearingConfig,
    pub orientation: OrientationConfig,
    pub live: LiveConfig,
    pub record: RecordConfig,
    /// Optional in a config file (added after the others): the shipped values.
    #[serde(default)]
    pub web: WebConfig,
    /// Optional: ships of opportunity (issue 15); without it, no AIS input.
    #[serde(default)]
    pub ais: AisConfig,
}

/// `sonorient web`: the live page of a calibration run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WebConfig {
    /// Address and port the page is served on (`--listen` overrides it).
    pub listen: String,
    /// Items each history (bearings per frequency, fixes, estimates) holds before it is
    /// thinned to half.
    pub history_points: usize,
    /// The most updates a page is sent per second.
    pub updates_per_s: f64,
    /// Pages (event streams) served at once; one more is refused with 503.
    pub max_pages: usize,
}

impl Default for WebConfig {
    fn default() -> Self {
        WebConfig {
            listen: "127.0.0.1:8090".into(),
            history_points: 4000,
            updates_per_s: 2.0,
            max_pages: 200,
        }
    }
}

/// `sonorient record`: how the recording is cut into WAV chunks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordConfig {
    /// Seconds of samples per WAV chunk (a chunk ends at the first frame boundary at or
    /// after it; a discontinuity or the 4 GiB WAV limit ends one sooner).
    pub chunk_s: f64,
}

/// The live daemon (`sonorient run`) and its iceoryx2 services.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveConfig {
    /// Services are `{service_root}/frames`, `/gps`, `/bearings`, `/orientation`.
    pub service_root: String,
    /// Directory of the pair journal (created if missing).
    pub state_dir: PathBuf,
    /// Frames the frame subscriber buffers, when the daemon creates the service.
    pub frame_buffer: usize,
    /// Fixes the GPS subscriber buffers, when the daemon creates the service.
    pub fix_buffer: usize,
    /// Seconds without a frame before the acquisition is reported silent.
    pub frame_deadline_s: f64,
    /// Fixes implying a faster ship than this, m/s, are rejected as glitches.
    pub max_ship_speed_mps: f64,
}

impl LiveConfig {
    /// The iceoryx2 service name of `leaf` (frames, gps, bearings, orientation).
    pub fn service(&self, leaf: &str) -> String {
        format!("{}/{leaf}", self.service_root)
    }
}

/// INTERFACE.md section 4, exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArrayConfig {
    /// WGS84 latitude of subarray sensor 0, degrees.
    pub latitude_deg: f64,
    /// WGS84 longitude of subarray sensor 0, degrees.
    pub longitude_deg: f64,
    /// Channels in each frame.
    pub channels: usize,
    /// 0-based frame channel of subarray sensor 0.
    pub first_channel: usize,
    /// M, subarray sensors (consecutive channels from `first_channel`).
    pub sensors: usize,
    /// d, sensor spacing in metres.
    pub spacing_m: f64,
    /// c, sound speed in m/s.
    pub sound_speed_mps: f64,
}

/// Snapshot FFT length: derived from `snapshot_s` or given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FftLen {
    /// The next power of two at or above the snapshot length in samples.
    Auto,
    /// A fixed length, at least the snapshot length (zero-padded).
    Fixed(usize),
}

impl Serialize for FftLen {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        serialize_auto_or(
            match self {
                FftLen::Auto => None,
                FftLen::Fixed(n) => Some(*n),
            },
            s,
        )
    }
}

impl<'de> Deserialize<'de> for FftLen {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(auto_or_positive(d)?.map_or(FftLen::Auto, FftLen::Fixed))
    }
}

/// `"auto"` (None) or a positive integer, for the keys that take either.
fn auto_or_positive<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Raw {
        Text(String),
        Number(i64),
    }
    match Raw::deserialize(d)? {
        Raw::Text(t) if t == "auto" => Ok(None),
        Raw::Text(t) => Err(serde::de::Error::custom(format!(
            "expected \"auto\" or a positive integer, found \"{t}\""
        ))),
        Raw::Number(n) if n > 0 => Ok(Some(n as usize)),
        Raw::Number(n) => Err(serde::de::Error::custom(format!(
            "expected \"auto\" or a positive integer, found {n}"
        ))),
    }
}

fn serialize_auto_or<S: serde::Serializer>(value: Option<usize>, s: S) -> Result<S::Ok, S::Error> {
    match value {
        None => s.serialize_str("auto"),
        Some(n) => s.serialize_u64(n as u64),
    }
}

/// `bearing.frequencies_hz`: a list of tonals, or "auto" (lines found, not configured).
///
/// It dereferences to the list, and "auto" to an empty one, so that code written for the
/// list reads it unchanged; what needs the list itself asks [`Frequencies::list`] (or
/// [`BearingConfig::frequency_list`]) and refuses "auto" by name.
#[derive(Debug, Clone, PartialEq)]
pub enum Frequencies {
    /// Lines found in `bearing.band_hz` (`lines::LineBearings`).
    Auto,
    /// These frequencies, Hz.
    List(Vec<f64>),
}

impl Frequencies {
    /// The list, or None for "auto".
    pub fn list(&self) -> Option<&[f64]> {
        match self {
            Frequencies::Auto => None,
            Frequencies::List(v) => Some(v),
        }
    }

    pub fn is_auto(&self) -> bool {
        matches!(self, Frequencies::Auto)
    }
}

impl std::ops::Deref for Frequencies {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        self.list().unwrap_or(&[])
    }
}

impl<'a> IntoIterator for &'a Frequencies {
    type Item = &'a f64;
    type IntoIter = std::slice::Iter<'a, f64>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl From<Vec<f64>> for Frequencies {
    fn from(v: Vec<f64>) -> Self {
        Frequencies::List(v)
    }
}

impl PartialEq<Vec<f64>> for Frequencies {
    fn eq(&self, other: &Vec<f64>) -> bool {
        self.list() == Some(other.as_slice())
    }
}

impl Serialize for Frequencies {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Frequencies::Auto => s.serialize_str("auto"),
            Frequencies::List(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Frequencies {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Text(String),
            List(Vec<f64>),
        }
        match Raw::deserialize(d) {
            Ok(Raw::Text(t)) if t == "auto" => Ok(Frequencies::Auto),
            Ok(Raw::List(v)) => Ok(Frequencies::List(v)),
            Ok(Raw::Text(t)) => Err(serde::de::Error::custom(format!(
                "frequencies_hz: expected \"auto\" or a list of frequencies in Hz, found \"{t}\""
            ))),
            // Missing comes here too (serde asks for a unit): say which key.
            Err(_) => Err(serde::de::Error::custom(
                "frequencies_hz: expected \"auto\" or a list of frequencies in Hz (it is \
                 required, unless ais.udp_listen is given: then \"auto\" is the default)",
            )),
        }
    }
}

/// The most sources `bearing.sources = "auto"` finds in one update, and so the most MUSIC
/// peaks a bearing carries (the strongest and the others).
pub const MAX_AUTO_SOURCES: usize = 3;

/// MUSIC's signal-subspace dimension: estimated per update or given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sources {
    /// Estimated from the eigenvalues of each update's covariance by MDL (Wax & Kailath),
    /// capped at [`BearingConfig::max_auto_sources`].
    Auto,
    /// A fixed number, at least 1.
    Fixed(usize),
}

impl Serialize for Sources {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        serialize_auto_or(
            match self {
                Sources::Auto => None,
                Sources::Fixed(n) => Some(*n),
            },
            s,
        )
    }
}

impl<'de> Deserialize<'de> for Sources {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(auto_or_positive(d)?.map_or(Sources::Auto, Sources::Fixed))
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BearingConfig {
    /// Tonal frequencies to process, Hz, or "auto": narrowband lines found in `band_hz`
    /// and followed as they drift (`lines::LineBearings`).
    pub frequencies_hz: Frequencies,
    /// Where "auto" looks for lines, [lowest, highest] Hz (the highest at most c / (2 d)).
    #[serde(deserialize_with = "exactly_two_band")]
    pub band_hz: [f64; 2],
    /// The most lines "auto" follows with bearings at once (the strongest).
    pub max_lines: usize,
    /// "auto": the segment of the long-integration spectrum (LOFAR), seconds; its bins
    /// are 1 / lofar_segment_s Hz apart.
    pub lofar_segment_s: f64,
    /// "auto": segments (half overlapping) are averaged over this period, seconds; lines
    /// are detected and followed once per period.
    pub lofar_integration_s: f64,
    /// "auto": a spectral peak is a line detection when its excess over the background
    /// is this many dB above the background's spread (10 log10 of the z-score).
    pub line_snr_db: f64,
    /// "auto": the largest rate of change of a ship's range rate, m/s^2, which bounds how
    /// fast a line's Doppler shift drifts: df/dt <= f a / c.
    pub line_range_accel_mps2: f64,
    /// Update period: one bearing per frequency per update, seconds.
    pub update_s: f64,
    /// Snapshot duration, seconds; each update is cut into update_s / snapshot_s snapshots.
    pub snapshot_s: f64,
    /// FFT length per snapshot: "auto" or an integer >= the snapshot length.
    pub fft_len: FftLen,
    /// Remembering factor lambda: R_t = lambda R_{t-1} + (1 - lambda) Rhat_t.
    pub remembering_factor: f64,
    /// Forward-backward averaging of the covariance.
    pub forward_backward: bool,
    /// Spatial smoothing rank L (number of overlapping subarrays); 1 = none.
    pub smoothing_subarrays: usize,
    /// Sources (signal-subspace dimension) of MUSIC: "auto" (estimated per update by MDL
    /// from the covariance eigenvalues) or a fixed integer.
    pub sources: Sources,
    /// Step of the coarse MUSIC scan in xi over [-1, 1].
    pub scan_step: f64,
    /// Peak refinement tolerance in xi.
    pub refine_tolerance: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Right,
    Left,
    Auto,
}

/// The orientation estimator: the paper's Delta(k, eta) grid or the sine-space fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Paper,
    Sine,
}

/// The robust loss of the sine fit's iteratively reweighted least squares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RobustLoss {
    /// Plain weighted least squares.
    None,
    /// Huber, k = 1.345.
    Huber,
    /// Tukey's biweight, c = 4.685.
    Tukey,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientationConfig {
    /// "sine": weighted least squares in m = eta n over every bearing with a continuous
    /// lag (the default); "paper": Henclik's closed form on the (k, eta) grid.
    pub method: Method,
    /// Paper method: smallest lag of its grid, in update periods (the paper's k).
    pub lag_min_updates: i64,
    /// Paper method: largest lag of its grid, in update periods.
    pub lag_max_updates: i64,
    /// Paper method: lag step, in update periods.
    pub lag_step_updates: i64,
    /// Largest elevation factor eta = cos(psi) searched.
    pub eta_max: f64,
    /// Smallest eta searched.
    pub eta_min: f64,
    /// Step of the eta grid.
    pub eta_step: f64,
    /// Which side of the array the target is on: right, left or auto.
    pub side: Side,
    /// Refer each bearing to subarray sensor 0 (the local origin) before the fit: MUSIC
    /// measures the direction at the subarray's centre, (sensors - 1) spacing / 2 along n.
    /// False: the paper's point-array fit with bearings as measured.
    pub bearings_from_subarray_centre: bool,
    /// Pairs of each frequency kept in memory (for re-deciding the side with side = auto,
    /// and for inspection); allocated up front. Later pairs still refine the estimate.
    pub pairs_kept: usize,
    /// Sine method: bearings of each frequency kept for the fit (the oldest are dropped
    /// beyond it, counted); allocated at start.
    pub bearings_kept: usize,
    /// Sine method: GPS fixes kept in the track (the oldest dropped beyond it).
    pub fixes_kept: usize,
    /// Sine method: where the ship's noise comes from relative to its GPS antenna,
    /// [forward, starboard] metres along the course over ground.
    #[serde(deserialize_with = "exactly_two")]
    pub source_offset_m: [f64; 2],
    /// Sine method: how well `source_offset_m` is known, 1 sigma [forward, starboard]
    /// metres; the interval widens by what that uncertainty does to the orientation.
    #[serde(deserialize_with = "exactly_two")]
    pub source_offset_sigma_m: [f64; 2],
    /// Sine method: GPS position error (1 sigma, East and North), metres; enters each
    /// bearing's variance with its range.
    pub gps_sigma_m: f64,
    /// Sine method: the 95% half-width, degrees, at which the run is done (the readout's
    /// "target met", with the lag determined).
    pub target_ci_deg: f64,
    /// Sine method: a fix implying more acceleration than this from its predecessors is a
    /// GPS jump and is rejected (the speed limit is `live.max_ship_speed_mps`).
    pub max_ship_accel_mps2: f64,
    /// Sine method: the robust loss of the reweighted fit.
    pub robust_loss: RobustLoss,
    /// Sine method: the lags searched, [smallest, largest] seconds (the clock offset, of
    /// either sign: the fit models travel time and memory). The paper method keeps its
    /// `lag_*_updates` grid.
    #[serde(deserialize_with = "exactly_two_lags")]
    pub lag_window_s: [f64; 2],
    /// Sine method: step of the coarse lag search over the whole window, seconds.
    pub lag_coarse_step_s: f64,
    /// Sine method: the elevation model ("constant", "height" or "auto").
    pub elevation: ElevationModel,
    /// Sine method, elevation "height" or "auto": the source's height above the array's
    /// horizontal plane, "fit" or metres.
    pub source_height_m: SourceHeight,
}

/// The sine method's elevation model (`orientation.elevation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ElevationModel {
    /// The paper's: one elevation psi at sensor 0 for every bearing, eta = cos psi = |m|.
    Constant,
    /// The source at a fixed height h above the array's plane: each bearing's elevation
    /// from its own slant geometry.
    Height,
    /// Both fitted; the height model when the residuals support it (`sine::elevation`).
    Auto,
}

/// `orientation.source_height_m`: "fit", or a height in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SourceHeight {
    Fit,
    Metres(f64),
}

impl Serialize for SourceHeight {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            SourceHeight::Fit => s.serialize_str("fit"),
            SourceHeight::Metres(h) => s.serialize_f64(*h),
        }
    }
}

impl<'de> Deserialize<'de> for SourceHeight {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = SourceHeight;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"fit\" or a height in metres")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SourceHeight, E> {
                if v == "fit" {
                    Ok(SourceHeight::Fit)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<SourceHeight, E> {
                Ok(SourceHeight::Metres(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<SourceHeight, E> {
                Ok(SourceHeight::Metres(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<SourceHeight, E> {
                Ok(SourceHeight::Metres(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}

/// Parses TOML text into `T` (which denies unknown fields); the error is toml's message,
/// naming the key and line. Shared by the config and the simulator's scenarios.
/// `bearing.frequencies_hz` defaults to "auto" when AIS is on (`ais.udp_listen` given):
/// the config text as a table with it filled in, where it applies (None otherwise, and for
/// text that does not parse: the typed parse then says why, with its position).
fn auto_when_ais(text: &str) -> Option<toml::Table> {
    let mut table: toml::Table = text.parse().ok()?;
    let listening = table
        .get("ais")
        .and_then(|a| a.get("udp_listen"))
        .and_then(|l| l.as_str())
        .is_some_and(|l| !l.is_empty());
    let bearing = table.get_mut("bearing")?.as_table_mut()?;
    if !listening || bearing.contains_key("frequencies_hz") {
        return None;
    }
    bearing.insert("frequencies_hz".into(), toml::Value::String("auto".into()));
    Some(table)
}

pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, String> {
    toml::from_str(text).map_err(|e| e.to_string().trim_end().to_string())
}

impl Default for Config {
    fn default() -> Self {
        Config::from_toml_str(DEFAULT_CONFIG_TOML, "built-in default")
            .expect("the shipped config/default.toml is valid")
    }
}

/// A pair of numbers, refusing a list of any other length (serde's fixed arrays ignore
/// trailing entries in TOML, so `[0, 0, 0]` passed where `[0]` was refused).
fn exactly_two<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::invalid_length(v.len(), &"two numbers, [forward, starboard]")
    })
}

/// A pair of numbers, [lowest, highest] Hz (as `exactly_two`).
fn exactly_two_band<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::invalid_length(v.len(), &"two numbers, [lowest, highest] Hz")
    })
}

/// A pair of numbers, [smallest, largest] (as `exactly_two`).
fn exactly_two_lags<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; 2]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::invalid_length(v.len(), &"two numbers, [smallest, largest] seconds")
    })
}

impl ArrayConfig {
    /// The subarray's centre, (M - 1) d / 2 along n from sensor 0, metres: where a
    /// plane-wave MUSIC bearing of the subarray is measured (INTERFACE.md section 1).
    pub fn centre_m(&self) -> f64 {
        self.sensors.saturating_sub(1) as f64 * self.spacing_m / 2.0
    }
}

impl Config {
    /// Where along n the estimators take the bearings to be measured, metres: the
    /// subarray's centre when `orientation.bearings_from_subarray_centre` is set, else
    /// sensor 0 (the paper's assumption).
    pub fn bearing_origin_m(&self) -> f64 {
        if self.orientation.bearings_from_subarray_centre {
            self.array.centre_m()
        } else {
            0.0
        }
    }

    /// The lags the configured method searches, [smallest, largest] seconds: the sine
    /// method's `lag_window_s`, the paper method's `lag_*_updates` times `update_s`.
    pub fn lag_range_s(&self) -> [f64; 2] {
        let o = &self.orientation;
        let u = self.bearing.update_s;
        match o.method {
            Method::Sine => o.lag_window_s,
            Method::Paper => [o.lag_min_updates as f64 * u, o.lag_max_updates as f64 * u],
        }
    }

    /// The farthest apart in time a pair's fix and bearing can be, ns: the widest lag of
    /// the method (`lag_range_s`) plus one update (a bearing's window), saturating.
    pub fn lag_reach_ns(&self) -> i64 {
        let [lo, hi] = self.lag_range_s();
        let seconds = lo.abs().max(hi.abs()) + self.bearing.update_s;
        // `as` saturates at the ends of i64.
        (seconds * 1e9).ceil() as i64
    }

    /// Reads, parses and validates a config file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Config::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates config text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let parse_error = |message| ConfigError::Parse {
            origin: origin.to_string(),
            message,
        };
        let config: Config = match auto_when_ais(text) {
            Some(table) => table
                .try_into()
                .map_err(|e: toml::de::Error| parse_error(e.to_string().trim_end().to_string()))?,
            None => parse_toml(text).map_err(parse_error)?,
        };
        config.validate(origin)?;
        Ok(config)
    }
}

impl BearingConfig {
    /// The listed frequencies; "auto" is refused, naming the key, where a list is needed
    /// (the fixed-frequency chain and the estimators: found lines go through
    /// `lines::LineBearings`).
    pub fn frequency_list(&self) -> Result<&[f64], ConfigError> {
        self.frequencies_hz
            .list()
            .ok_or_else(|| ConfigError::Invalid {
                origin: "(bearing chain)".into(),
                key: "bearing.frequencies_hz".into(),
                message: FREQUENCIES_AUTO_REFUSED.into(),
            })
    }

    /// Samples in one update window at `sample_rate_hz`.
    pub fn update_samples(&self, sample_rate_hz: f64) -> usize {
        (self.update_s * sample_rate_hz).round().max(1.0) as usize
    }

    /// Snapshots per update window.
    pub fn snapshots_per_update(&self) -> usize {
        (self.update_s / self.snapshot_s).round().max(1.0) as usize
    }

    /// Samples in one snapshot: the update window divided evenly; the remainder (fewer
    /// samples than there are snapshots) at the end of each window is not used, so that
    /// updates stay exactly `update_s` apart.
    pub fn snapshot_samples(&self, sample_rate_hz: f64) -> usize {
        self.update_samples(sample_rate_hz) / self.snapshots_per_update()
    }

    /// The largest signal-subspace dimension MUSIC may use on `sensors` sensors: the
    /// fixed `sources`, or under "auto" the cap of the estimate: the smoothed size less one
    /// (a noise eigenvalue must remain), the rank smoothing restores for coherent sources
    /// (L, 2L with forward-backward averaging) and [`MAX_AUTO_SOURCES`] (the peaks a
    /// bearing carries), whichever is smallest.
    pub fn max_sources(&self, sensors: usize) -> usize {
        match self.sources {
            Sources::Fixed(n) => n,
            Sources::Auto => {
                let smoothed = sensors.saturating_sub(self.smoothing_subarrays) + 1;
                let rank = self.smoothing_subarrays * if self.forward_backward { 2 } else { 1 };
                // Not clamp: an unvalidated config may give an upper bound of 0.
                let cap = smoothed.saturating_sub(1).min(rank).min(MAX_AUTO_SOURCES);
                std::cmp::max(cap, 1)
            }
        }
    }

    /// FFT length at `sample_rate_hz`.
    pub fn fft_samples(&self, sample_rate_hz: f64) -> usize {
        let snap = self.snapshot_samples(sample_rate_hz);
        match self.fft_len {
            FftLen::Auto => snap.next_power_of_two(),
            FftLen::Fixed(n) => n.max(snap),
        }
    }
}

impl OrientationConfig {
    /// The lags of the grid, in update periods.
    pub fn lags_updates(&self) -> Vec<i64> {
        (self.lag_min_updates..=self.lag_max_updates)
            .step_by(self.lag_step_updates as usize)
            .collect()
    }

    /// Cells of the paper method's Delta(k, eta) surface per frequency (of a validated
    /// config: lags and etas are bounded).
    pub fn paper_grid_cells(&self) -> usize {
        let lags = (self.lag_max_updates - self.lag_min_updates) / self.lag_step_updates.max(1) + 1;
        let etas = ((self.eta_max - self.eta_min) / self.eta_step + 1e-9).floor() as usize + 1;
        (lags.max(0) as usize).saturating_mul(etas)
    }

    /// The eta values of the grid, from eta_max down to eta_min as in the paper.
    pub fn etas(&self) -> Vec<f64> {
        let n = ((self.eta_max - self.eta_min) / self.eta_step + 1e-9).floor() as usize + 1;
        (0..n)
            .map(|i| self.eta_max - i as f64 * self.eta_step)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_default_parses_and_matches_the_paper() {
        let c = Config::default();
        assert_eq!(c.array.sensors, 23);
        assert_eq!(c.bearing.smoothing_subarrays, 5);
        assert_eq!(c.bearing.remembering_factor, 0.4);
        assert!(c.bearing.forward_backward);
        assert_eq!(c.bearing.frequencies_hz, vec![444.0, 666.0, 702.0]);
        assert_eq!(c.orientation.lags_updates(), vec![0, 1, 2, 3, 4, 5, 6]);
        let etas = c.orientation.etas();
        assert_eq!(etas.len(), 201);
        assert!((etas[0] - 1.05).abs() < 1e-12 && (etas[200] - 0.85).abs() < 1e-9);
    }

    #[test]
    fn snapshot_sizes_stay_sensible_from_2_to_48_khz() {
        let c = Config::default();
        for fs in [2000.0, 4096.0, 8192.0, 44100.0, 48000.0] {
            let snap = c.bearing.snapshot_samples(fs);
            let fft = c.bearing.fft_samples(fs);
            let bin_hz = fs / fft as f64;
            assert!(fft >= snap && fft.is_power_of_two());
            assert!(bin_hz <= 8.0 && bin_hz >= 4.0, "bin {bin_hz} Hz at {fs}");
            assert!(*c.bearing.frequencies_hz.last().unwrap() < fs / 2.0);
            assert_eq!(c.bearing.snapshots_per_update(), 16);
        }
    }

    #[test]
    fn unknown_key_is_named() {
        let text = DEFAULT_CONFIG_TOML.replace("[bearing]", "[bearing]\nupdate_sec = 3.0");
        let err = Config::from_toml_str(&text, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("update_sec"), "{err}");
    }

    #[test]
    fn out_of_range_key_is_named() {
        let text =
            DEFAULT_CONFIG_TOML.replace("remembering_factor = 0.4", "remembering_factor = 1.5");
        let err = Config::from_toml_str(&text, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("bearing.remembering_factor"), "{err}");
        let text = DEFAULT_CONFIG_TOML.replace("sensors = 23", "sensors = 40");
        let err = Config::from_toml_str(&text, "t.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("array.sensors"), "{err}");
    }

    #[test]
    fn extreme_values_are_named_not_overflowed() {
        for (from, to, key) in [
            (
                "first_channel = 0",
                "first_channel = 18446744073709551615",
                "array.first_channel",
            ),
            ("update_s = 2.0", "update_s = 1e9", "bearing.update_s"),
            (
                "snapshot_s = 0.125",
                "snapshot_s = 1e-12",
                "bearing.snapshot_s",
            ),
            (
                "fft_len = \"auto\"",
                "fft_len = 100000000000000",
                "bearing.fft_len",
            ),
            (
                "lag_min_updates = 0",
                "lag_min_updates = -1000000000000",
                "orientation.lag_max_updates",
            ),
            (
                "lag_max_updates = 6",
                "lag_max_updates = 9223372036854775807",
                "orientation.lag_max_updates",
            ),
            (
                "frequencies_hz = [444.0, 666.0, 702.0]",
                "frequencies_hz = [444.0, 30000.0]",
                "bearing.frequencies_hz",
            ),
        ] {
            let text = DEFAULT_CONFIG_TOML.replace(from, to);
            assert_ne!(text, DEFAULT_CONFIG_TOML, "{from}");
            let err = Config::from_toml_str(&text, "t.toml")
                .unwrap_err()
                .to_string();
            assert!(err.contains(key), "{to}: {err}");
        }
    }

    #[test]
    fn record_chunk_length_is_checked_by_name() {
        assert_eq!(Config::default().record.chunk_s, 60.0);
        for bad in ["chunk_s = 0.5", "chunk_s = nan", "chunk_s = 1e9"] {
            let text = DEFAULT_CONFIG_TOML.replace("chunk_s = 60.0", bad);
            assert_ne!(text, DEFAULT_CONFIG_TOML);
            let err = Config::from_toml_str(&text, "t").unwrap_err().to_string();
            assert!(err.contains("record.chunk_s"), "{bad}: {err}");
        }
        let text = DEFAULT_CONFIG_TOML.replace("chunk_s = 60.0", "chunk_s = 60.0\nchunk = 1");
        let err = Config::from_toml_str(&text, "t").unwrap_err().to_string();
        assert!(err.contains("chunk"), "{err}");
    }

    /// The `[web]` table: optional (a config from before it still loads, with the shipped
    /// values), each key checked by name, no unknown key.
    #[test]
    fn the_web_table_is_optional_and_checked_by_name() {
        let shipped = Config::default().web;
        assert_eq!(
            shipped,
            WebConfig::default(),
            "WebConfig::default is the shipped table"
        );
        let start = DEFAULT_CONFIG_TOML.find("[web]").unwrap();
        let without = &DEFAULT_CONFIG_TOML[..start];
        assert_eq!(Config::from_toml_str(without, "t").unwrap().web, shipped);
        for (good, bad, key) in [
            (
                "listen = \"127.0.0.1:8090\"",
                "listen = \"localhost\"",
                "web.listen",
            ),
            (
                "history_points = 4000",
                "history_points = 3",
                "web.history_points",
            ),
            (
                "updates_per_s = 2.0",
                "updates_per_s = 0.0",
                "web.updates_per_s",
            ),
            ("max_pages = 200", "max_pages = 0", "web.max_pages"),
            ("max_pages = 200", "max_pages = 200\npages = 1", "pages"),
        ] {
            let text = DEFAULT_CONFIG_TOML.replace(good, bad);
            assert_ne!(text, DEFAULT_CONFIG_TOML);
            let err = Config::from_toml_str(&text, "t").unwrap_err().to_string();
            assert!(err.contains(key), "{bad}: {err}");
        }
    }

    /// The `[ais]` table: optional, the shipped values its default, each key checked by
    /// name (per-MMSI entries by index), no unknown key.
    #[test]
    fn the_ais_table_is_optional_and_checked_by_name() {
        let shipped = Config::default().ais;
        assert_eq!(
            shipped,
            AisConfig::default(),
            "AisConfig::default is the shipped table"
        );
        // The table's header, not a comment that names it.
        let start = DEFAULT_CONFIG_TOML.find("\n[ais]\n").unwrap() + 1;
        let without = &DEFAULT_CONFIG_TOML[..start];
        assert_eq!(Config::from_toml_str(without, "t").unwrap().ais, shipped);
        let ship = "ships = [{ mmsi = 7, source_offset_m = [-40.0, 1.0] }]";
        let text = DEFAULT_CONFIG_TOML.replace("ships = []", ship);
        let c = Config::from_toml_str(&text, "t").unwrap();
        assert_eq!(c.ais.ship_offset_m(7), Some([-40.0, 1.0]));
        assert_eq!(c.ais.ship_offset_m(8), None);
        let metres = DEFAULT_CONFIG_TOML
            .replace("source_offset = \"stern\"", "source_offset = [-30.0, 0.0]");
        let c = Config::from_toml_str(&metres, "t").unwrap();
        assert_eq!(c.ais.source_offset, SourceOffsetRule::Metres([-30.0, 0.0]));
        let listen =
            DEFAULT_CONFIG_TOML.replace("udp_listen = \"\"", "udp_listen = \"127.0.0.1:10110\"");
        let c = Config::from_toml_str(&listen, "t").unwrap();
        assert_eq!(c.ais.udp_address().map(|a| a.port()), Some(10110));
        let end = "ships = []";
        let twice = "ships = [{ mmsi = 7, source_offset_m = [-40.0, 1.0] }, \
                     { mmsi = 7, source_offset_m = [0.0, 0.0] }]"
            .to_string();
        let nan = ship.replace("[-40.0, 1.0]", "[-40.0, nan]");
        for (good, bad, key) in [
            (
                "udp_listen = \"\"",
                "udp_listen = \"localhost\"",
                "ais.udp_listen",
            ),
            (
                "source_offset = \"stern\"",
                "source_offset = \"bow\"",
                "source_offset",
            ),
            (
                "source_offset = \"stern\"",
                "source_offset = [900.0, 0.0]",
                "ais.source_offset",
            ),
            (end, &twice, "ais.ships[1].mmsi"),
            (end, &nan, "ais.ships[0].source_offset_m"),
            ("max_ships = 64", "max_ships = 0", "ais.max_ships"),
            (
                "max_range_m = 20000.0",
                "max_range_m = 10.0",
                "ais.max_range_m",
            ),
            (
                "max_report_gap_s = 60.0",
                "max_report_gap_s = 5.0",
                "ais.max_report_gap_s",
            ),
            ("fixes_kept = 2048", "fixes_kept = 2", "ais.fixes_kept"),
            (
                "fixes_kept = 2048",
                "fixes_kept = 2048\nships_kept = 1",
                "ships_kept",
            ),
        ] {
            let text = DEFAULT_CONFIG_TOML.replace(good, bad);
            assert_ne!(text, DEFAULT_CONFIG_TOML);
            let err = Config::from_toml_str(&text, "t").unwrap_err().to_string();
            assert!(err.contains(key), "{bad}: {err}");
        }
    }

    #[test]
    fn fft_len_accepts_auto_or_integer_only() {
        let text = DEFAULT_CONFIG_TOML.replace("fft_len = \"auto\"", "fft_len = 1024");
        let c = Config::from_toml_str(&text, "t").unwrap();
        assert_eq!(c.bearing.fft_len, FftLen::Fixed(1024));
        let text = DEFAULT_CONFIG_TOML.replace("fft_len = \"auto\"", "fft_len = \"big\"");
        let err = Config::from_toml_str(&text, "t").unwrap_err().to_string();
        assert!(err.contains("fft_len"), "{err}");
    }

    #[test]
    fn sources_accepts_auto_or_a_valid_integer() {
        let c = Config::default();
        assert_eq!(c.bearing.sources, Sources::Auto);
        // 19 x 19 smoothed, rank 10 with forward-backward: the cap is MAX_AUTO_SOURCES.
        assert_eq!(c.bearing.max_sources(c.array.sensors), MAX_AUTO_SOURCES);
        // A 3-sensor array with L = 2, no FB: smoothed 2 x 2, so one source at most.
        let mut small = c.bearing.clone();
        small.smoothing_subarrays = 2;
        small.forward_backward = false;
        assert_eq!(small.max_sources(3), 1);
        let text = DEFAULT_CONFIG_TOML.replace("sources = \"auto\"", "sources = 2");
        let c = Config::from_toml_str(&text, "t").unwrap();
        assert_eq!(c.bearing.sources, Sources::Fixed(2));
        assert_eq!(c.bearing.max_sources(23), 2);
        for bad in [
            "sources = \"many\"",
            "sources = 0",
            "sources = 19",
            "sources = 11",
        ] {
            let text = DEFAULT_CONFIG_TOML.replace("sources = \"auto\"", bad);
            let err = Config::from_toml_str(&text, "t").unwrap_err().to_string();
            assert!(err.contains("sources"), "{bad}: {err}");
        }
    }
}
