//! Synthetic calibration runs: a ship with tonals moving along a route past the array, as
//! the array records it (`frames.wav`), as its GPS logs it (`track.nmea`) and the truth the
//! estimator should find (`truth.json`).
//!
//! Time bases: the WAV starts at acquisition-clock time `start_utc`; the acquisition clock
//! runs `clock_offset_s` ahead of GPS time, so sample time t is GPS time t - clock_offset_s.
//! The ship is at `route_m[0]` at GPS time `start_utc`.

mod route;
mod scenario;
mod signal;
#[cfg(test)]
mod tests;

use std::io::Write;
use std::path::{Path, PathBuf};

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

pub use scenario::{Scenario, ScenarioError, Ship, Tonal, DEFAULT_SCENARIO_TOML};

use crate::config::{Config, ConfigError};
use crate::geo::EnuFrame;
use crate::track::{nmea_out, Fix};
use route::Route;
use signal::{Geometry, SignalGenerator, ToneSource};

/// Samples per channel generated and written at a time.
const BLOCK_SAMPLES: usize = 4096;
/// Metres per second in a knot.
const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;
/// The hdop written with every simulated fix.
const SIMULATED_HDOP: f32 = 1.0;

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
    pub scenario: Scenario,
}

/// What `simulate` wrote.
#[derive(Debug, Clone)]
pub struct SimulationSummary {
    pub frames_path: PathBuf,
    pub track_path: PathBuf,
    pub truth_path: PathBuf,
    pub truth: Truth,
}

/// Writes `frames.wav`, `track.nmea` and `truth.json` of `scenario` into `out_dir`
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
    // The source is held at elevation psi above the array, so it moves at up to
    // v / cos(psi); at a tenth of c the emission-time iteration still converges fast.
    let source_speed = scenario.ship.speed_mps / scenario.elevation_deg.to_radians().cos();
    if source_speed > 0.1 * array.sound_speed_mps {
        return Err(SimulateError::Unsupported {
            key: "ship.speed_mps".into(),
            message: format!(
                "{} m/s at elevation {} deg moves the source at {source_speed:.1} m/s, \
                 more than a tenth of the sound speed {} m/s",
                scenario.ship.speed_mps, scenario.elevation_deg, array.sound_speed_mps
            ),
        });
    }
    // Validated above: start_ns parses.
    let start_ns = scenario.start_ns().unwrap_or_default();
    std::fs::create_dir_all(out_dir).map_err(|source| SimulateError::CreateDir {
        path: out_dir.to_path_buf(),
        source,
    })?;

    // Independent streams per purpose, so that e.g. the fix count does not change the noise.
    let mut phase_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed);
    let noise_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed.wrapping_add(1));
    let gps_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed.wrapping_add(2));

    let tones: Vec<ToneSource> = scenario
        .tonals
        .iter()
        .map(|t| ToneSource {
            frequency_hz: t.frequency_hz,
            amplitude_at_1km: std::f64::consts::SQRT_2
                * scenario.noise_rms
                * 10f64.powf(t.snr_db_at_1km / 20.0),
            phase_rad: phase_rng.random_range(0.0..std::f64::consts::TAU),
        })
        .collect();
    let tonal_phases_rad = tones.iter().map(|t| t.phase_rad).collect();
    let alpha = scenario.orientation_deg.to_radians();
    let geometry = Geometry {
        axis: [alpha.sin(), alpha.cos()],
        elevation_rad: scenario.elevation_deg.to_radians(),
        spacing_m: array.spacing_m,
        sound_speed_mps: array.sound_speed_mps,
        channels: array.channels,
        first_channel: array.first_channel,
    };
    let route = || Route::new(&scenario.ship.route_m, scenario.ship.speed_mps);
    let mut generator = SignalGenerator::new(
        route(),
        geometry,
        tones,
        sample_rate,
        scenario.clock_offset_s,
        scenario.noise_rms,
        noise_rng,
    );

    let frames_path = out_dir.join("frames.wav");
    let total = scenario.samples();
    write_frames(
        &frames_path,
        &mut generator,
        channels,
        sample_rate as u32,
        total,
        progress,
    )?;

    let track_path = out_dir.join("track.nmea");
    let fixes = write_track(
        &track_path,
        config,
        scenario,
        &route(),
        start_ns,
        total,
        gps_rng,
    )?;

    let travel = generator.travel;
    let truth = Truth {
        orientation_deg: scenario.orientation_deg,
        elevation_deg: scenario.elevation_deg,
        eta: scenario.elevation_deg.to_radians().cos(),
        clock_offset_s: scenario.clock_offset_s,
        start_utc: scenario.start_utc.clone(),
        start_ns,
        sample_rate_hz: sample_rate,
        duration_s: scenario.duration_s,
        samples_per_channel: total,
        channels: array.channels,
        travel_time_mean_s: travel.sum_s / travel.count.max(1) as f64,
        travel_time_min_s: travel.min_s,
        travel_time_max_s: travel.max_s,
        fixes,
        tonal_phases_rad,
        scenario: scenario.clone(),
    };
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
        truth_path,
        truth,
    })
}

/// 32-bit float WAV, generated and written `BLOCK_SAMPLES` at a time.
fn write_frames(
    path: &Path,
    generator: &mut SignalGenerator,
    channels: u16,
    sample_rate: u32,
    total: u64,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<(), SimulateError> {
    let wav_err = |source| SimulateError::Wav {
        path: path.to_path_buf(),
        source,
    };
    let spec = hound::WavSpec {
        channels,
        sample_rate,
        bits_per_sample: 32,
        sample_format: hound::SampleFormat::Float,
    };
    let mut writer = hound::WavWriter::create(path, spec).map_err(wav_err)?;
    let mut block = vec![0f32; BLOCK_SAMPLES * usize::from(channels)];
    let mut done = 0u64;
    while done < total {
        let n = (total - done).min(BLOCK_SAMPLES as u64) as usize;
        let samples = &mut block[..n * usize::from(channels)];
        generator.fill(done, samples);
        for &s in samples.iter() {
            writer.write_sample(s).map_err(wav_err)?;
        }
        done += n as u64;
        progress(done, total);
    }
    writer.finalize().map_err(wav_err)
}

/// RMC then GGA per fix, CRLF, at GPS times start_utc + i * fix_interval_s within the GPS
/// span of the recording. Returns the number of fixes.
fn write_track(
    path: &Path,
    config: &Config,
    scenario: &Scenario,
    route: &Route,
    start_ns: i64,
    samples: u64,
    mut rng: Xoshiro256PlusPlus,
) -> Result<usize, SimulateError> {
    let frame = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    // GPS seconds (from start_utc) of the first and the last sample.
    let first_s = -scenario.clock_offset_s;
    let last_s =
        samples.saturating_sub(1) as f64 / scenario.sample_rate_hz - scenario.clock_offset_s;
    let interval = scenario.fix_interval_s;
    // The small margins keep fixes that fall exactly on the span's ends.
    let i_first = (first_s / interval - 1e-9).ceil() as i64;
    let i_last = (last_s / interval + 1e-9).floor() as i64;

    let write_err = |source| SimulateError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(write_err)?;
    let mut out = std::io::BufWriter::new(file);
    let mut fixes = 0;
    for i in i_first..=i_last {
        let t = i as f64 * interval;
        let p = route.position(t);
        let east_err: f64 = rng.sample(StandardNormal);
        let north_err: f64 = rng.sample(StandardNormal);
        let (lat, lon, _) = frame.to_geodetic(
            p[0] + scenario.gps_noise_m * east_err,
            p[1] + scenario.gps_noise_m * north_err,
            0.0,
        );
        let fix = Fix {
            timestamp_ns: start_ns + (t * 1e9).round() as i64,
            latitude_deg: lat,
            longitude_deg: lon,
            quality: 1,
            hdop: SIMULATED_HDOP,
            source_id: 0,
        };
        let v = route.velocity(t);
        let speed = v[0].hypot(v[1]);
        // Course over ground, degrees clockwise from North; none while stopped.
        let course = (speed > 0.0).then(|| v[0].atan2(v[1]).to_degrees());
        let rmc = nmea_out::rmc_sentence_with_motion(&fix, Some(speed / MPS_PER_KNOT), course);
        let gga = nmea_out::gga_sentence(&fix);
        write!(out, "{rmc}\r\n{gga}\r\n").map_err(write_err)?;
        fixes += 1;
    }
    out.flush().map_err(write_err)?;
    Ok(fixes)
}
