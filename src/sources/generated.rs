//! The bench's generated source and the reference workload (issue 4): a scenario
//! simulated once for `block_s`, then played again and again with continuing timestamps
//! (and its fixes with them), so that a long run costs no simulation time and no memory.

use std::time::Instant;

use super::{ns_since, Source};
use crate::base::fix::Fix;
use crate::base::frame::FrameView;
use crate::base::time::sample_time_ns;
use crate::config::Config;
use crate::pipeline::{Arrival, FrameInput};
use crate::simulate::{Scenario, ScenarioRun, SimulateError};

/// Samples per channel in each frame of the generated workload (the player's default).
pub const FRAME_SAMPLES: usize = 1024;

/// The reference workload's config, the one home of it (bench, tests, benches): the
/// shipped defaults on a 64-channel array, the side known (the paper's method; a ship
/// holding station leaves the side undecidable).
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
            source_offset_m: [0.0, 0.0],
        },
        ..Scenario::default()
    }
}

/// `block_s` of the scenario in frames, and its fixes.
struct Block {
    /// Channel-major frames of FRAME_SAMPLES (the last may be shorter).
    frames: Vec<Vec<f32>>,
    samples: u64,
    /// Fixes with times from the block's start, in time order.
    fixes: Vec<Fix>,
    start_ns: i64,
}

fn generate_block(
    config: &Config,
    scenario: &Scenario,
    block_s: f64,
) -> Result<Block, SimulateError> {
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
    let fixes = run
        .fixes
        .iter()
        .map(|f| Fix {
            timestamp_ns: f.fix.timestamp_ns - run.start_ns,
            ..f.fix
        })
        .collect();
    Ok(Block {
        frames,
        samples: done,
        fixes,
        start_ns: run.start_ns,
    })
}

/// The source: `total` samples per channel of the repeated block.
pub struct GeneratedSource {
    block: Block,
    channels: usize,
    sample_rate_hz: f64,
    total: u64,
    done: u64,
    frames: u64,
    /// The next frame of the block, and the block's repetition.
    next_frame: usize,
    repetition: i64,
    next_fix: usize,
    buffer: Vec<f32>,
    supply_ns: u64,
}

impl GeneratedSource {
    /// `duration_s` of data from `block_s` of `scenario` simulated once.
    pub fn new(
        config: &Config,
        scenario: &Scenario,
        duration_s: f64,
        block_s: f64,
    ) -> Result<GeneratedSource, SimulateError> {
        let block = generate_block(config, scenario, block_s)?;
        let fs = scenario.sample_rate_hz;
        Ok(GeneratedSource {
            block,
            channels: config.array.channels,
            sample_rate_hz: fs,
            total: (duration_s * fs).round() as u64,
            done: 0,
            frames: 0,
            next_frame: 0,
            repetition: 0,
            next_fix: 0,
            buffer: Vec::with_capacity(FRAME_SAMPLES * config.array.channels),
            supply_ns: 0,
        })
    }

    /// Frames handed out.
    pub fn frames(&self) -> u64 {
        self.frames
    }
    /// Samples per channel handed out.
    pub fn samples_per_channel(&self) -> u64 {
        self.done
    }
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }
    /// Time spent supplying frames (one copy each, as a decode or a subscriber would), ns.
    pub fn supply_ns(&self) -> u64 {
        self.supply_ns
    }
}

impl Source for GeneratedSource {
    type Error = std::convert::Infallible;

    fn next_arrival(&mut self) -> Result<Option<Arrival<'_>>, Self::Error> {
        if self.done >= self.total {
            return Ok(None);
        }
        if self.next_frame == self.block.frames.len() {
            self.next_frame = 0;
            self.next_fix = 0;
            self.repetition += 1;
        }
        let Some(frame) = self.block.frames.get(self.next_frame) else {
            return Ok(None);
        };
        let fs = self.sample_rate_hz;
        let n = frame.len() / self.channels.max(1);
        let block_ns = sample_time_ns(0, self.block.samples, fs);
        let rep_start = self.block.start_ns + self.repetition * block_ns;
        let frame_end_ns = sample_time_ns(self.block.start_ns, self.done + n as u64, fs);
        if let Some(fix) = self.block.fixes.get(self.next_fix) {
            let t = rep_start + fix.timestamp_ns;
            if t <= frame_end_ns {
                self.next_fix += 1;
                return Ok(Some(Arrival::Fix(Fix {
                    timestamp_ns: t,
                    ..*fix
                })));
            }
        }
        let t0 = Instant::now();
        // A frame arriving: in the daemon it is read in place from shared memory; here
        // it is copied once, as a WAV decode or a subscriber's buffer would be.
        self.buffer.clear();
        self.buffer.extend_from_slice(frame);
        self.supply_ns += ns_since(t0);
        let timestamp_ns = sample_time_ns(self.block.start_ns, self.done, fs);
        let sequence = self.frames;
        self.next_frame += 1;
        self.done += n as u64;
        self.frames += 1;
        Ok(Some(Arrival::Frame(FrameInput {
            view: FrameView {
                timestamp_ns,
                sample_rate_hz: fs,
                channels: self.channels,
                first_channel: 0,
                samples_per_channel: n,
                samples: &self.buffer,
            },
            publisher: super::wav_nmea::FILE_PUBLISHER,
            sequence,
        })))
    }

    fn progress(&self) -> (u64, u64) {
        (self.done, self.total)
    }
}
