//! Synthetic calibration runs: a ship with tonals moving along a route past the array, as
//! the array records it (`frames.wav`), as its GPS logs it (`track.nmea`) and the truth the
//! estimator should find (`truth.json`); ships of opportunity (`traffic`), as an AIS
//! receiver logs them (`ais.nmea`).
//!
//! Time bases: the WAV starts at acquisition-clock time `start_utc`; the acquisition clock
//! runs `clock_offset_s` ahead of GPS time, so sample time t is GPS time t - clock_offset_s.
//! The ship is at `route_m[0]` at GPS time `start_utc`.

pub mod bearing_level;
pub mod families;
mod route;
mod run;
mod scenario;
mod signal;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_scenes;
#[cfg(test)]
mod tests_traffic;
pub mod traffic;

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use scenario::{
    ArrayTurn, Interferer, Scenario, ScenarioError, Ship, Tonal, DEFAULT_SCENARIO_TOML,
    TRAFFIC_SCENARIO_TOML,
};
pub use traffic::{AisShip, AisShipClass};

pub(crate) use run::{ScenarioRun, TrackFix};

use crate::config::{Config, ConfigError};
use crate::formats::nmea::write as nmea_write;

/// Samples per channel generated and written at a time.
const BLOCK_SAMPLES: usize = 4096;
/// Metres per second in a knot.
const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;
/// The hdop written with every simulated fix.
const SIMULATED_HDOP: f32 = 1.0;
/// Samples between exactly solved emission times (`ScenarioRun::set_knot_samples`,
/// `simulate --knot-samples`) where a run needs speed more than the last nanosecond: the
/// evaluation's runs, the traffic benchmark and the long scenes of the tests. Linear
/// between knots 16 samples apart, the emission time is ~1e-9 s off (8 ms at 2048 Hz, 2 ms
/// at 8192 Hz) away from a route's corners, for a sixth to a tenth of the cost.
pub const EVALUATION_KNOT_SAMPLES: usize = 16;

#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("config key `{key}`: {message}")]
    Unsupported { key: String, message: String },
    #[error("cannot create output directory {path}: {source}")]
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("cannot write {path}: {source}")]
    Wav { path: PathBuf, source: hound::Error },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// The contents of `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Orientation alpha of the array axis n, degrees clockwise from North.
    pub orientation_deg: f64,
    pub elevation_deg: f64,
    /// cos(elevation): the fit's eta.
    pub eta: f64,
    /// Acquisition clock minus GPS time, seconds.
    pub clock_offset_s: f64,
    /// Acquisition-clock time of the first sample of frames.wav.
    pub start_utc: String,
    /// The same as UTC ns since the Unix epoch.
    pub start_ns: i64,
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub samples_per_channel: u64,
    pub channels: usize,
    /// Mean, smallest and largest acoustic travel time from the ship to sensor 0 over the
    /// recording, seconds (slant range: horizontal range / cos(elevation), over c).
    pub travel_time_mean_s: f64,
    pub travel_time_min_s: f64,
    pub travel_time_max_s: f64,
    /// Fixes in track.nmea.
    pub fixes: usize,
    /// The random phase of each tonal, radians, in scenario order: a tonal emitted at GPS
    /// time t_e (seconds from start_utc) is A cos(2 pi f t_e + phase).
    pub tonal_phases_rad: Vec<f64>,
    /// The same for each interferer's tonals, in scenario order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub interferer_phases_rad: Vec<Vec<f64>>,
    /// The same for each AIS ship's tonals, in scenario order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ais_ship_phases_rad: Vec<Vec<f64>>,
    /// Position reports in ais.nmea (0 without AIS ships).
    #[serde(default)]
    pub ais_reports: usize,
    pub scenario: Scenario,
}

/// What `simulate` wrote.
#[derive(Debug, Clone)]
pub struct SimulationSummary {
    pub frames_path: PathBuf,
    pub track_path: PathBuf,
    /// `ais.nmea`, where the scenario has AIS ships.
    pub ais_path: Option<PathBuf>,
    pub truth_path: PathBuf,
    pub truth: Truth,
    /// PCM samples outside [-1, 1) set to the nearest integer in range (0 in float).
    pub clipped_samples: u64,
}

/// The sample format of the simulated WAV.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum SampleFormat {
    /// 32-bit IEEE float, the samples as generated.
    #[default]
    Float32,
    /// 16-bit PCM: each sample times 2^15, rounded to the nearest integer.
    Pcm16,
    /// 24-bit PCM: each sample times 2^23, rounded.
    Pcm24,
}

impl SampleFormat {
    fn spec(self) -> (u16, hound::SampleFormat) {
        match self {
            SampleFormat::Float32 => (32, hound::SampleFormat::Float),
            SampleFormat::Pcm16 => (16, hound::SampleFormat::Int),
            SampleFormat::Pcm24 => (24, hound::SampleFormat::Int),
        }
    }
}

/// Writes `frames.wav`, `track.nmea`, `truth.json` (and `ais.nmea` with AIS ships) of
/// `scenario` into `out_dir`
/// (created if missing), for the array of `config`.
pub fn simulate(
    config: &Config,
    scenario: &Scenario,
    out_dir: &Path,
) -> Result<SimulationSummary, SimulateError> {
    simulate_with_progress(config, scenario, out_dir, &mut |_, _| {})
}

/// As [`simulate`], calling `progress(samples_done, samples_total)` (per channel) after
/// every block written.
pub fn simulate_with_progress(
    config: &Config,
    scenario: &Scenario,
    out_dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<SimulationSummary, SimulateError> {
    simulate_as(config, scenario, out_dir, SampleFormat::Float32, progress)
}

/// As [`simulate_with_progress`], the WAV in `format`.
pub fn simulate_as(
    config: &Config,
    scenario: &Scenario,
    out_dir: &Path,
    format: SampleFormat,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<SimulationSummary, SimulateError> {
    simulate_with_knots(config, scenario, out_dir, format, 1, progress)
}

/// As [`simulate_as`], the emission times solved exactly every `knot_samples` samples and
/// interpolated between (`ScenarioRun::set_knot_samples`, as the evaluation's runs; 1
/// solves every sample): for long scenes of many ships, such as the traffic benchmark's.
pub fn simulate_with_knots(
    config: &Config,
    scenario: &Scenario,
    out_dir: &Path,
    format: SampleFormat,
    knot_samples: usize,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<SimulationSummary, SimulateError> {
    config.validate("(simulate)")?;
    scenario.validate("(simulate)")?;
    let array = &config.array;
    let channels = u16::try_from(array.channels).map_err(|_| SimulateError::Unsupported {
        key: "array.channels".into(),
        message: format!("{} channels do not fit a WAV file", array.channels),
    })?;
    let sample_rate = scenario.sample_rate_hz;
    if sample_rate.fract() != 0.0 {
        return Err(ScenarioError::Invalid {
            origin: "(simulate)".into(),
            key: "sample_rate_hz".into(),
            message: format!("{sample_rate} is not a whole number of Hz, as WAV requires"),
        }
        .into());
    }
    let mut run = ScenarioRun::new(config, scenario)?;
    run.set_knot_samples(knot_samples);
    std::fs::create_dir_all(out_dir).map_err(|source| SimulateError::CreateDir {
        path: out_dir.to_path_buf(),
        source,
    })?;

    let frames_path = out_dir.join("frames.wav");
    let total = run.samples;
    let clipped_samples = write_frames(
        &frames_path,
        format,
        &mut run,
        channels,
        sample_rate as u32,
        total,
        progress,
    )?;

    let track_path = out_dir.join("track.nmea");
    write_track(&track_path, &run.fixes)?;

    // Ships of opportunity: their reports as an AIS receiver logs them.
    let ais_path = (!scenario.ais_ships.is_empty()).then(|| out_dir.join("ais.nmea"));
    if let Some(path) = &ais_path {
        let lines = traffic::ais_log_lines(&run.ais_positions, &run.ais_statics);
        let mut text = lines.join("\r\n");
        text.push_str("\r\n");
        std::fs::write(path, text).map_err(|source| SimulateError::Write {
            path: path.clone(),
            source,
        })?;
    }

    let truth = run.truth();
    let truth_path = out_dir.join("truth.json");
    let write_err = |source| SimulateError::Write {
        path: truth_path.clone(),
        source,
    };
    let json = serde_json::to_string_pretty(&truth).map_err(|e| write_err(e.into()))?;
    std::fs::write(&truth_path, json + "\n").map_err(write_err)?;
    Ok(SimulationSummary {
        frames_path,
        track_path,
        ais_path,
        truth_path,
        truth,
        clipped_samples,
    })
}

/// The WAV in `format`, generated and written `BLOCK_SAMPLES` at a time; returns the
/// PCM samples clipped.
fn write_frames(
    path: &Path,
    format: SampleFormat,
    run: &mut ScenarioRun,
    channels: u16,
    sample_rate: u32,
    total: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<u64, SimulateError> {
    let wav_err = |source| SimulateError::Wav {
        path: path.to_path_buf(),
        source,
    };
    let (bits_per_sample, sample_format) = format.spec();
    let spec = hound::WavSpec {
        channels,
        sample_rate,
        bits_per_sample,
        sample_format,
    };
    let mut writer = hound::WavWriter::create(path, spec).map_err(wav_err)?;
    let mut block = vec![0f32; BLOCK_SAMPLES * usize::from(channels)];
    let (mut done, mut clipped) = (0u64, 0u64);
    let full = f64::from(1u32 << (bits_per_sample - 1));
    while done < total {
        let n = (total - done).min(BLOCK_SAMPLES as u64) as usize;
        let samples = &mut block[..n * usize::from(channels)];
        run.fill(done, samples);
        for &s in samples.iter() {
            if format == SampleFormat::Float32 {
                writer.write_sample(s).map_err(wav_err)?;
                continue;
            }
            let v = (f64::from(s) * full).round();
            let q = v.clamp(-full, full - 1.0);
            clipped += u64::from(q != v);
            writer.write_sample(q as i32).map_err(wav_err)?;
        }
        done += n as u64;
        progress(done, total);
    }
    writer.finalize().map_err(wav_err)?;
    Ok(clipped)
}

/// RMC then GGA per fix, CRLF.
fn write_track(path: &Path, fixes: &[TrackFix]) -> Result<(), SimulateError> {
    let write_err = |source| SimulateError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(write_err)?;
    let mut out = std::io::BufWriter::new(file);
    for f in fixes {
        let rmc = nmea_write::rmc_sentence_with_motion(
            &f.fix,
            Some(f.speed_mps / MPS_PER_KNOT),
            f.course_deg,
        );
        // Ten satellites: a clear sky at sea (the fix's noise is `gps_sigma_m` anyway).
        let gga = nmea_write::gga_sentence_of_receiver(&f.fix, 10);
        write!(out, "{rmc}\r\n{gga}\r\n").map_err(write_err)?;
    }
    out.flush().map_err(write_err)
}
