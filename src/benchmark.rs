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

use std::time::Instant;

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::base::frame::FrameView;
use crate::base::geo::EnuFrame;
use crate::base::time::sample_time_ns;
use crate::bearing::{BearingProcessor, StageTimes};
use crate::config::Config;
use crate::orientation::Estimate;
use crate::simulate::{Scenario, ScenarioRun, SimulateError};

/// Samples per channel in each frame of the generated workload (the player's default).
pub const FRAME_SAMPLES: usize = 1024;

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
}

/// The reference config: the shipped defaults on a 64-channel array, the side known
/// (the paper's method; a ship holding station leaves the side undecidable).
pub fn reference_config() -> Config {
    let mut config = Config::default();
    config.array.channels = 64;
    config.orientation.side = crate::config::Side::Right;
    config
}

/// The default scenario at 8192 Hz with the ship holding station at the middle waypoint
/// of the default route (500 m east, 750 m north: 901 m off, right of the array).
pub fn reference_scenario() -> Scenario {
    Scenario {
        sample_rate_hz: 8192.0,
        ship: crate::simulate::Ship {
            route_m: vec![[500.0, 750.0]],
            speed_mps: 0.0,
        },
        ..Scenario::default()
    }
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
    pub pairs: u64,
    pub stages: Vec<StageTime>,
    /// VmHWM of the process, MiB (Linux; None elsewhere).
    pub peak_rss_mib: Option<f64>,
    /// The final estimate where the data is a real run (a recording).
    pub estimate: Option<Estimate>,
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
            stages: stages.iter().map(stage).collect(),
            peak_rss_mib: peak_rss_mib(),
            estimate,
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

/// The generated workload: `block_s` of the scenario in frames, and its fixes.
struct Block {
    /// Channel-major frames of FRAME_SAMPLES (the last may be shorter).
    frames: Vec<Vec<f32>>,
    samples: u64,
    /// Fixes in the local frame with times from the block's start, in time order.
    fixes: Vec<LocalFix>,
    start_ns: i64,
}

fn generate_block(config: &Config, scenario: &Scenario, block_s: f64) -> Result<Block, BenchError> {
    let mut scenario = scenario.clone();
    scenario.duration_s = block_s;
    let mut run = ScenarioRun::new(config, &scenario)?;
    let channels = config.array.channels;
    let mut frames = Vec::new();
    let mut interleaved = vec![0f32; FRAME_SAMPLES * channels];
    let mut done = 0u64;
    while done < run.samples {
        let n = (run.samples - done).min(FRAME_SAMPLES as u64) as usize;
        run.fill(done, &mut interleaved[..n * channels]);
        let mut frame = vec![0f32; n * channels];
        for (s, sample) in interleaved[..n * channels]
            .chunks_exact(channels)
            .enumerate()
        {
            for (c, &x) in sample.iter().enumerate() {
                frame[c * n + s] = x;
            }
        }
        frames.push(frame);
        done += n as u64;
    }
    let origin = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    let fixes = run
        .fixes
        .iter()
        .map(|f| {
            let [x_m, y_m, _] = origin.to_enu(f.fix.latitude_deg, f.fix.longitude_deg, 0.0);
            LocalFix {
                timestamp_ns: f.fix.timestamp_ns - run.start_ns,
                x_m,
                y_m,
            }
        })
        .collect();
    Ok(Block {
        frames,
        samples: done,
        fixes,
        start_ns: run.start_ns,
    })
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
    let block = generate_block(config, scenario, block_s)?;
    let total = (duration_s * fs).round() as u64;
    let mut processor = BearingProcessor::new(&config.array, &config.bearing, fs)?;
    let mut estimator = crate::orientation::from_config(config)?;
    let mut latest: Option<Estimate> = None;
    let mut buffer = Vec::with_capacity(FRAME_SAMPLES * config.array.channels);
    let mut bearings = Vec::with_capacity(2 * config.bearing.frequencies_hz.len());
    let (mut supply_ns, mut estimator_ns) = (0u64, 0u64);
    let (mut done, mut frames, mut next_fix, mut repetition) = (0u64, 0u64, 0usize, 0u64);
    let block_ns = sample_time_ns(0, block.samples, fs);
    let started = Instant::now();
    'run: loop {
        let rep_start = block.start_ns + repetition as i64 * block_ns;
        let mut in_block = 0u64;
        for frame in &block.frames {
            let t0 = Instant::now();
            // A frame arriving: in the daemon it is read in place from shared memory; here
            // it is copied once, as a WAV decode or a subscriber's buffer would be.
            buffer.clear();
            buffer.extend_from_slice(frame);
            let n = buffer.len() / config.array.channels;
            let t1 = Instant::now();
            let timestamp_ns = sample_time_ns(block.start_ns, done, fs);
            let frame_end_ns = sample_time_ns(block.start_ns, done + n as u64, fs);
            let mut formed = 0;
            while let Some(fix) = block.fixes.get(next_fix) {
                let t = rep_start + fix.timestamp_ns;
                if t > frame_end_ns {
                    break;
                }
                formed += estimator.add_fix(LocalFix {
                    timestamp_ns: t,
                    ..*fix
                });
                next_fix += 1;
            }
            let t2 = Instant::now();
            bearings.clear();
            let view = FrameView {
                timestamp_ns,
                sample_rate_hz: fs,
                channels: config.array.channels,
                samples_per_channel: n,
                samples: &buffer,
            };
            // Generated frames are well-formed; a refusal would be counted in the stats.
            let _ = processor.process(&view, &mut bearings);
            let t3 = Instant::now();
            for b in &bearings {
                formed += estimator.add_bearing(b);
            }
            if formed > 0 {
                estimator.estimate_into(&mut latest);
            }
            let t4 = Instant::now();
            supply_ns += (t1 - t0).as_nanos() as u64;
            estimator_ns += ((t2 - t1) + (t4 - t3)).as_nanos() as u64;
            done += n as u64;
            in_block += n as u64;
            frames += 1;
            if done >= total {
                break 'run;
            }
        }
        debug_assert_eq!(in_block, block.samples);
        repetition += 1;
        next_fix = 0;
    }
    let wall_s = started.elapsed().as_secs_f64();
    let stats = processor.stats();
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
        done,
        wall_s,
        [
            frames,
            stats.updates,
            stats.bearings,
            estimator.input_count(),
        ],
        &stage_lines(
            ("frame supply", supply_ns),
            processor.stage_times(),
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
/// daemon's engine, frame by frame as recorded).
pub fn from_recording(
    config: &Config,
    report: &crate::record::replay::RecordingReplayReport,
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

/// A summary a person reads.
pub fn summary(report: &BenchReport) -> String {
    use std::fmt::Write;
    let r = report;
    let mut s = String::new();
    let _ = writeln!(s, "workload   {}", r.workload);
    let _ = writeln!(
        s,
        "data       {:.1} s of {} ch at {} Hz: {} frames, {} updates, {} bearings, {} pairs",
        r.data_s, r.channels, r.sample_rate_hz, r.frames, r.updates, r.bearings, r.pairs
    );
    let _ = writeln!(
        s,
        "throughput {:.0}x real time, {:.0} MB/s ({:.3} s wall)",
        r.realtime_factor, r.mb_per_s, r.wall_s
    );
    let _ = writeln!(
        s,
        "stages     (per update of {} s)",
        r.data_s / r.updates.max(1) as f64
    );
    for st in &r.stages {
        let _ = writeln!(
            s,
            "  {:<21} {:>9.1} us  {:>7.3} s",
            st.stage, st.per_update_us, st.seconds
        );
    }
    match r.peak_rss_mib {
        Some(m) => {
            let _ = writeln!(s, "memory     peak resident {m:.1} MiB");
        }
        None => {
            let _ = writeln!(s, "memory     peak resident unknown (no /proc/self/status)");
        }
    }
    if let Some(e) = &r.estimate {
        let _ = writeln!(
            s,
            "estimate   {:+.3} deg, lag {:.1} s, eta {:.3}, {} pairs",
            e.orientation_deg, e.lag_s, e.eta, e.pairs
        );
    }
    s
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
        let text = summary(&r);
        assert!(
            text.contains("throughput") && text.contains("spectrum"),
            "{text}"
        );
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
