//! `sonorient bench`: the daemon's per-frame path (frames to bearings, fixes and bearings
//! to pairs and the refined estimate) as fast as it goes, on the generated reference
//! workload or a recording; throughput as multiples of real time and MB/s, time per stage,
//! peak memory.
//!
//! The reference workload (issue 4): 64 channels at 8192 Hz, 2 s updates, the 23-sensor
//! subarray, rank-5 smoothing with forward-backward averaging, three frequencies, and the
//! paper's estimator (side known: right). Its frames are a ship holding station 900 m
//! off the array with the default scenario's tonals and noise, simulated once for
//! `block_s` and then played again and again with continuing timestamps (and its fixes
//! with them), so that a long run costs no simulation time and no memory: what is timed
//! is the chain alone. One direction does not determine eta, so the estimate of a
//! generated run is not a calibration and is not reported; `--wav` benchmarks a real pass.
//!
//! The traffic workload (issue 15, `--traffic`): [`traffic_scene`] (five ships with AIS,
//! twenty lines) simulated once, and [`traffic`], its replay through the traffic chain.

use std::time::Instant;

use serde::Serialize;

use crate::bearing::StageTimes;
use crate::config::Config;
use crate::orientation::Estimate;
use crate::pipeline::{Discard, Pipeline, PipelineOptions};
use crate::simulate::{Scenario, SimulateError};
use crate::sources::drive;
use crate::sources::generated::GeneratedSource;

pub mod traffic;
pub mod traffic_inputs;
pub mod traffic_scene;
#[cfg(test)]
mod traffic_tests;

pub use crate::sources::generated::{reference_config, reference_scenario, FRAME_SAMPLES};
pub use traffic::{run_traffic, TrafficBench};

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    #[error(transparent)]
    Bearing(#[from] crate::bearing::BearingError),
    #[error(transparent)]
    Orientation(#[from] crate::orientation::OrientationError),
    #[error("{key}: {message}")]
    Invalid { key: &'static str, message: String },
    #[error(transparent)]
    Replay(#[from] Box<crate::replay::ReplayError>),
    #[error("creating a temporary directory for the simulated scene: {0}")]
    TempDir(#[source] std::io::Error),
}

/// Seconds of one stage.
#[derive(Debug, Clone, Serialize)]
pub struct StageTime {
    pub stage: &'static str,
    pub seconds: f64,
    /// Microseconds per update period of data.
    pub per_update_us: f64,
}

/// What a benchmark run measured.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub workload: String,
    pub channels: usize,
    pub sample_rate_hz: f64,
    /// Seconds of data processed.
    pub data_s: f64,
    /// Wall-clock seconds the processing took.
    pub wall_s: f64,
    /// data_s / wall_s.
    pub realtime_factor: f64,
    /// Sample bytes (f32, all channels) processed per wall-clock second, 1e6 bytes.
    pub mb_per_s: f64,
    pub frames: u64,
    pub updates: u64,
    pub bearings: u64,
    /// The estimator's inputs: the paper's pairs, the sine fit's bearings.
    pub pairs: u64,
    /// The method whose inputs `pairs` counts.
    pub method: crate::config::Method,
    pub stages: Vec<StageTime>,
    /// VmHWM of the process, MiB (Linux; None elsewhere).
    pub peak_rss_mib: Option<f64>,
    /// The final estimate where the data is a real run (a recording).
    pub estimate: Option<Estimate>,
    /// A WAV replay beside a plain read of the same file (`--wav`).
    pub read_limit: Option<ReadLimit>,
    /// The traffic chain's split and what it found (`--traffic`).
    pub traffic: Option<TrafficBench>,
}

/// A WAV replay beside a plain read of its file, alternating, `rounds` times each: the
/// read limit a replay can approach. Medians, as the machine's other work shifts single
/// runs by tens of percent.
#[derive(Debug, Clone, Serialize)]
pub struct ReadLimit {
    pub file_bytes: u64,
    /// Reading the whole file into one reused 1 MiB buffer (as `dd bs=1M`), seconds.
    pub read_s: f64,
    /// The whole replay (opening the files, the chain, the estimate at the end), seconds.
    pub replay_s: f64,
    /// replay_s / read_s.
    pub ratio: f64,
    pub rounds: u32,
}

/// Seconds to read `path` whole into a reused 1 MiB buffer, and its length in bytes.
pub fn read_file(path: &std::path::Path) -> std::io::Result<(f64, u64)> {
    use std::io::Read;
    let started = Instant::now();
    let mut file = std::fs::File::open(path)?;
    let mut buffer = vec![0u8; 1 << 20];
    let mut bytes = 0u64;
    loop {
        match file.read(&mut buffer) {
            Ok(0) => break,
            Ok(n) => bytes += n as u64,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok((started.elapsed().as_secs_f64(), bytes))
}

/// `rounds` (at least 1) of a plain read of the WAV then its replay; the last replay's
/// report and the medians.
pub fn replay_beside_read(
    config: &Config,
    input: &crate::replay::ReplayInput,
    rounds: u32,
) -> Result<(crate::replay::ReplayReport, ReadLimit), crate::replay::ReplayError> {
    let read_err = |source| crate::formats::wav::WavError::Io {
        path: input.wav.clone(),
        source,
    };
    let rounds = rounds.max(1);
    let round = || -> Result<_, crate::replay::ReplayError> {
        let (read_s, bytes) = read_file(&input.wav).map_err(read_err)?;
        let started = Instant::now();
        let report = crate::replay::replay(config, input, &mut |_, _| {})?;
        Ok((read_s, bytes, started.elapsed().as_secs_f64(), report))
    };
    let (read_s, file_bytes, replay_s, mut report) = round()?;
    let (mut reads, mut replays) = (vec![read_s], vec![replay_s]);
    for _ in 1..rounds {
        let (read_s, _, replay_s, last) = round()?;
        reads.push(read_s);
        replays.push(replay_s);
        report = last;
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (read_s, replay_s) = (median(&mut reads), median(&mut replays));
    let limit = ReadLimit {
        file_bytes,
        read_s,
        replay_s,
        ratio: replay_s / read_s,
        rounds,
    };
    Ok((report, limit))
}

impl BenchReport {
    /// Fills throughput and stage lines from the raw times.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        workload: String,
        config: &Config,
        sample_rate_hz: f64,
        samples_per_channel: u64,
        wall_s: f64,
        counts: [u64; 4],
        stages: &[(&'static str, u64)],
        estimate: Option<Estimate>,
    ) -> BenchReport {
        let data_s = samples_per_channel as f64 / sample_rate_hz;
        let updates = counts[1];
        let stage = |(name, ns): &(&'static str, u64)| StageTime {
            stage: name,
            seconds: *ns as f64 * 1e-9,
            per_update_us: *ns as f64 * 1e-3 / updates.max(1) as f64,
        };
        BenchReport {
            workload,
            channels: config.array.channels,
            sample_rate_hz,
            data_s,
            wall_s,
            realtime_factor: data_s / wall_s,
            mb_per_s: (samples_per_channel * config.array.channels as u64 * 4) as f64
                / wall_s
                / 1e6,
            frames: counts[0],
            updates,
            bearings: counts[2],
            pairs: counts[3],
            method: config.orientation.method,
            stages: stages.iter().map(stage).collect(),
            peak_rss_mib: peak_rss_mib(),
            estimate,
            read_limit: None,
            traffic: None,
        }
    }
}

/// The chain's stages as report lines, between the caller's own first (frame supply,
/// say) and last (the estimator, or whatever else the driver timed) stages.
pub fn stage_lines(
    supply: (&'static str, u64),
    chain: &StageTimes,
    rest: (&'static str, u64),
) -> Vec<(&'static str, u64)> {
    vec![
        supply,
        ("spectrum", chain.spectrum_ns),
        ("covariance", chain.covariance_ns),
        ("music", chain.music_ns),
        rest,
    ]
}

/// Runs the generated workload for `duration_s` of data (`block_s` simulated, repeated).
pub fn run_generated(
    config: &Config,
    scenario: &Scenario,
    duration_s: f64,
    block_s: f64,
) -> Result<BenchReport, BenchError> {
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 1e7) {
        return Err(BenchError::Invalid {
            key: "--duration",
            message: format!("{duration_s} is not a duration in (0, 1e7] s"),
        });
    }
    let update_s = config.bearing.update_s;
    if !(block_s.is_finite() && block_s >= 2.0 * update_s && block_s <= 3600.0) {
        return Err(BenchError::Invalid {
            key: "--block",
            message: format!("{block_s} s is not between two updates and 3600 s"),
        });
    }
    let fs = scenario.sample_rate_hz;
    // The pipeline would refuse every frame at a rate the chain cannot take: say so.
    crate::bearing::BearingProcessor::new(&config.array, &config.bearing, fs)?;
    let mut source = GeneratedSource::new(config, scenario, duration_s, block_s)?;
    // The daemon's path: the fix gate, the chain, a refinement after new pairs.
    let mut pipeline = Pipeline::new(config, PipelineOptions::default())?;
    let started = Instant::now();
    let driven = match drive(&mut source, &mut pipeline, &mut Discard, &mut |_, _| {}) {
        Ok(driven) => driven,
        Err(never) => match never {},
    };
    let wall_s = started.elapsed().as_secs_f64();
    let stages = pipeline.stage_times();
    let chain = stages.spectrum_ns + stages.covariance_ns + stages.music_ns;
    let estimator_ns = driven.pipeline_ns.saturating_sub(chain);
    let stats = pipeline.bearing_stats().cloned().unwrap_or_default();
    let workload = format!(
        "generated: {block_s} s of a ship at {} m at {} ch, {fs} Hz, repeated",
        scenario
            .ship
            .route_m
            .first()
            .map_or(0.0, |p| p[0].hypot(p[1]))
            .round(),
        config.array.channels
    );
    Ok(BenchReport::new(
        workload,
        config,
        fs,
        source.samples_per_channel(),
        wall_s,
        [
            source.frames(),
            stats.updates,
            stats.bearings,
            pipeline.counts().pairs,
        ],
        &stage_lines(
            ("frame supply", source.supply_ns()),
            &stages,
            ("estimator", estimator_ns),
        ),
        None,
    ))
}

/// The report of a replay of a WAV recording, as a benchmark.
pub fn from_replay(config: &Config, report: &crate::replay::ReplayReport) -> BenchReport {
    let t = &report.timing;
    let r = &report.recording;
    BenchReport::new(
        format!("recording {} ({})", r.wav.display(), r.format),
        config,
        r.sample_rate_hz,
        r.samples_per_channel,
        t.wall_ns as f64 * 1e-9,
        [
            report.frames,
            report.bearing_stats.updates,
            report.bearings,
            report.pairing.inputs,
        ],
        &stage_lines(
            ("WAV read (own thread)", t.read_ns),
            &t.stages,
            ("estimator", t.estimator_ns),
        ),
        Some(report.estimate.clone()),
    )
}

/// The report of a replay of a recording made by `sonorient record`, as a benchmark (the
/// pipeline as the daemon runs it, frame by frame as recorded).
pub fn from_recording(
    config: &Config,
    report: &crate::replay::recording::RecordingReplayReport,
) -> BenchReport {
    let t = &report.timing;
    let r = &report.recording;
    let sample_rate_hz = r.sample_rates_hz.first().copied().unwrap_or(0.0);
    BenchReport::new(
        format!("recording {} ({} chunks)", r.dir.display(), r.chunks),
        config,
        sample_rate_hz,
        r.samples_per_channel,
        t.wall_ns as f64 * 1e-9,
        [
            report.frames,
            report.bearing_stats.as_ref().map_or(0, |b| b.updates),
            report.bearings,
            report.pairing.inputs,
        ],
        &stage_lines(
            ("WAV read", t.read_ns),
            &t.stages,
            ("checks+estimator", t.estimator_ns),
        ),
        Some(report.estimate.clone()),
    )
}

/// VmHWM (peak resident set) of this process, MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_generated_run_counts_every_update_and_pairs() {
        let mut config = Config::default();
        config.array.channels = 32;
        let scenario = Scenario {
            sample_rate_hz: 4096.0,
            ..Scenario::default()
        };
        // 60 s of data from a 10 s block: 30 updates of 2 s, 3 bearings each.
        let r = run_generated(&config, &scenario, 60.0, 10.0).unwrap();
        assert_eq!((r.updates, r.bearings), (30, 90));
        assert!((r.data_s - 60.0).abs() < 1e-9);
        assert_eq!(r.frames, 60 * 4);
        // The default (sine) method's inputs: every bearing; the paper's: its pairs.
        assert_eq!(r.pairs, 90);
        let mut paper = config.clone();
        paper.orientation.method = crate::config::Method::Paper;
        let p = run_generated(&paper, &scenario, 60.0, 10.0).unwrap();
        assert!(p.pairs > 100, "{}", p.pairs);
        assert_eq!(r.stages.len(), 5);
        assert!(r.estimate.is_none());
        assert!(r.realtime_factor > 0.0 && r.mb_per_s > 0.0);
        // Its summary is checked in cli::bench.
    }

    #[test]
    fn bad_durations_name_the_flag() {
        let config = Config::default();
        let scenario = Scenario::default();
        let e = run_generated(&config, &scenario, -1.0, 10.0).unwrap_err();
        assert!(e.to_string().contains("--duration"), "{e}");
        let e = run_generated(&config, &scenario, 10.0, 1.0).unwrap_err();
        assert!(e.to_string().contains("--block"), "{e}");
    }
}
