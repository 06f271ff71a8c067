//! The live service's cross-file tests: the daemon's pipeline and its journal across a
//! restart.

use crate::base::fix::Fix;
use crate::config::{Config, Method};
use crate::live::journal::{Journal, JournalLoad};
use crate::orientation::{Estimate, JournalRecord};
use crate::pipeline::{Pipeline, PipelineOptions, Sink};
use crate::simulate::{Scenario, ScenarioRun};
use crate::sources::wire_input::{fix_arrival, frame_arrival};
use crate::wire::{SonorientFrameHeader, SonorientGpsFix, LAYOUT_VERSION};

const FRAME_SAMPLES: usize = 1024;

/// What the daemon receives, in arrival order.
enum Input {
    Frame(SonorientFrameHeader, Vec<f32>),
    Fix(SonorientGpsFix),
}

/// A small array (6 channels, 5 sensors) and a short pass of the default scene, as frames
/// and fixes in arrival order (a fix before the frame that ends after it), with nothing
/// from `gap_from_s` for `gap_s` (the daemon down: the frames and fixes of that time
/// are lost). Returns the inputs and the index of the first one after the gap.
fn scene(config: &Config, duration_s: f64, gap_from_s: f64, gap_s: f64) -> (Vec<Input>, usize) {
    let scenario = Scenario {
        duration_s,
        ..Scenario::default()
    };
    let mut run = ScenarioRun::new(config, &scenario).unwrap();
    let (fs, channels) = (run.sample_rate_hz, run.channels);
    let start_ns = run.start_ns;
    let at = |sample: u64| start_ns + (sample as f64 * 1e9 / fs).round() as i64;
    let (gap_lo, gap_hi) = (
        run.start_ns + (gap_from_s * 1e9) as i64,
        run.start_ns + ((gap_from_s + gap_s) * 1e9) as i64,
    );
    let lost = |t: i64| (gap_lo..gap_hi).contains(&t);
    let fixes: Vec<Fix> = run.fixes.iter().map(|f| f.fix).collect();
    let mut inputs = Vec::new();
    let mut resume = None;
    let (mut done, mut next_fix, mut sequence) = (0u64, 0usize, 0u64);
    let mut interleaved = vec![0f32; FRAME_SAMPLES * channels];
    while done < run.samples {
        let n = (run.samples - done).min(FRAME_SAMPLES as u64) as usize;
        let (start, end) = (at(done), at(done + n as u64));
        while let Some(f) = fixes.get(next_fix).filter(|f| f.timestamp_ns <= end) {
            if !lost(f.timestamp_ns) {
                inputs.push(Input::Fix(SonorientGpsFix::from(f)));
            }
            next_fix += 1;
        }
        run.fill(done, &mut interleaved[..n * channels]);
        if !lost(start) {
            if start >= gap_hi && resume.is_none() {
                resume = Some(inputs.len());
            }
            let mut payload = vec![0f32; n * channels];
            for (s, sample) in interleaved[..n * channels]
                .chunks_exact(channels)
                .enumerate()
            {
                for (c, &x) in sample.iter().enumerate() {
                    payload[c * n + s] = x;
                }
            }
            let header = SonorientFrameHeader {
                layout_version: LAYOUT_VERSION,
                channels: channels as u32,
                samples_per_channel: n as u32,
                flags: 0,
                sequence,
                timestamp_ns: start,
                sample_rate_hz: fs,
            };
            inputs.push(Input::Frame(header, payload));
        }
        sequence += 1;
        done += n as u64;
    }
    let resume = resume.unwrap_or(inputs.len());
    (inputs, resume)
}

/// The daemon's journaling sink, without the transport: records appended and flushed as
/// they come (what SIGKILL leaves is what was flushed), estimates kept.
struct Journaling {
    journal: Journal,
    published: Vec<Estimate>,
}

impl Sink for Journaling {
    fn estimate(&mut self, e: &Estimate, _timestamp_ns: i64, _sequence: u64) {
        self.published.push(e.clone());
    }
    fn journal(&mut self, records: &[JournalRecord]) {
        for r in records {
            self.journal.append(r);
        }
        self.journal.flush().unwrap();
    }
}

/// The daemon's pipeline continuing the journal in `dir`, and its sink.
fn daemon(config: &Config, dir: &std::path::Path) -> (Pipeline, Journaling, JournalLoad) {
    let (journal, load) = Journal::open(dir, config, false).unwrap();
    let options = PipelineOptions {
        journal: true,
        ..Default::default()
    };
    let pipeline = Pipeline::resume(config, options, &load.records).unwrap();
    let sink = Journaling {
        journal,
        published: Vec::new(),
    };
    (pipeline, sink, load)
}

fn feed(pipeline: &mut Pipeline, sink: &mut Journaling, inputs: &[Input]) {
    for input in inputs {
        match input {
            Input::Frame(header, payload) => {
                pipeline.on_arrival(&frame_arrival(header, payload, 7), sink)
            }
            Input::Fix(fix) => pipeline.on_arrival(&fix_arrival(fix), sink),
        }
    }
}

fn small_array(method: Method, state_dir: &std::path::Path) -> Config {
    let mut config = Config::default();
    config.array.channels = 6;
    config.array.first_channel = 1;
    config.array.sensors = 5;
    config.bearing.smoothing_subarrays = 2;
    config.orientation.method = method;
    config.live.state_dir = state_dir.to_path_buf();
    config.validate("test").unwrap();
    config
}

/// A daemon killed mid-run (the pipeline dropped after its last flush, as SIGKILL leaves
/// it) and restarted from its journal ends with the estimate of one that ran through the
/// same inputs, bit for bit, under either method. The frames stop for 30 s at the kill in
/// both runs: the gap restarts the bearing chain in the one that runs through, as a new
/// chain starts in the restarted one (the chain's memory is not journaled).
#[test]
fn a_restarted_pipeline_ends_with_the_estimate_of_an_uninterrupted_one() {
    for method in [Method::Sine, Method::Paper] {
        let whole_dir = tempfile::tempdir().unwrap();
        let split_dir = tempfile::tempdir().unwrap();
        let config = small_array(method, whole_dir.path());
        let (inputs, resume) = scene(&config, 240.0, 120.0, 30.0);

        let (mut whole, mut whole_sink, _) = daemon(&config, whole_dir.path());
        feed(&mut whole, &mut whole_sink, &inputs);
        let end: Estimate = whole.estimate().cloned().expect("an estimate");

        let (mut first, mut first_sink, _) = daemon(&config, split_dir.path());
        feed(&mut first, &mut first_sink, &inputs[..resume]);
        let before = first
            .estimate()
            .cloned()
            .expect("an estimate before the kill");
        drop((first, first_sink));
        let (mut second, mut second_sink, load) = daemon(&config, split_dir.path());
        assert!(!load.records.is_empty());
        assert_eq!((load.truncated, load.skipped), (0, 0));
        // The daemon publishes the continued run's estimate at start: the one before the
        // kill (under the paper the pending cells are decided later, not now).
        second.publish_current_estimate(&mut second_sink);
        let published = second_sink
            .published
            .last()
            .cloned()
            .expect("the continued run's estimate");
        assert_eq!(
            published.orientation_deg, before.orientation_deg,
            "{method:?}"
        );
        feed(&mut second, &mut second_sink, &inputs[resume..]);
        let resumed = second
            .estimate()
            .cloned()
            .expect("an estimate after the restart");

        assert!(
            (resumed.orientation_deg - end.orientation_deg).abs() < 1e-6,
            "{method:?}: {} after a restart, {} without",
            resumed.orientation_deg,
            end.orientation_deg
        );
        assert_eq!(resumed, end, "{method:?}");
        assert_eq!(second.counts().pairs, whole.counts().pairs, "{method:?}");
        // The run after the restart moved the estimate: the test sees the resumed state.
        assert_ne!(before, end, "{method:?}");
    }
}

/// Issue 11 item 12: a restarted daemon fed the same run again (a source replayed from
/// its start) skips every input the journal already held and counts them, under either
/// method: the pairs and the estimate stay those of the first pass. Before, every input
/// was counted twice (1217 reloaded plus 1218 new pairs on the default scenario).
#[test]
fn the_same_run_fed_again_after_a_restart_is_skipped_and_counted() {
    for method in [Method::Sine, Method::Paper] {
        let dir = tempfile::tempdir().unwrap();
        let config = small_array(method, dir.path());
        let (inputs, _) = scene(&config, 120.0, 1e9, 0.0);
        let fixes = inputs.iter().filter(|i| matches!(i, Input::Fix(_))).count() as u64;
        let (mut first, mut first_sink, _) = daemon(&config, dir.path());
        feed(&mut first, &mut first_sink, &inputs);
        let before = first.estimate().cloned().expect("an estimate");
        let (pairs, bearings) = (first.counts().pairs, first.counts().bearings);
        drop((first, first_sink));

        let (mut second, mut second_sink, _) = daemon(&config, dir.path());
        // The reloaded inputs: the first pass's, and under sine those journaled as taken
        // but not yet counted: a bearing enters the fit once the track reaches it less
        // the entry lag (the smallest fitted lag less three coarse steps), so the newest
        // (entry lag / update) of each frequency wait for fixes, one more for rounding.
        let reloaded = second.counts().pairs;
        let smallest_lag = before
            .per_frequency
            .iter()
            .map(|f| f.lag_s)
            .fold(f64::INFINITY, f64::min);
        let entry_s = (3.0 * config.orientation.lag_coarse_step_s - smallest_lag).max(0.0);
        let waiting = (entry_s / config.bearing.update_s).ceil() as u64 + 1;
        let ahead = waiting * config.bearing.frequencies_hz.len() as u64;
        assert!(
            (pairs..=pairs + ahead).contains(&reloaded),
            "{method:?}: {reloaded} {pairs}"
        );
        feed(&mut second, &mut second_sink, &inputs);
        let c = second.counts();
        assert_eq!(c.pairs, reloaded, "{method:?}: the pairs counted twice");
        assert_eq!(c.fixes_duplicate, fixes, "{method:?}");
        assert_eq!(c.fixes, 0, "{method:?}");
        // Every bearing of the second pass is at or before its frequency's newest
        // journaled one (the first bearings of a chain may differ in number by one).
        assert!(
            c.bearings_duplicate + 2 >= bearings && c.bearings_duplicate <= c.bearings,
            "{method:?}: {} of {} bearings skipped, {bearings} in the first pass",
            c.bearings_duplicate,
            c.bearings
        );
        second.publish_current_estimate(&mut second_sink);
        let after = second_sink.published.last().cloned().expect("an estimate");
        assert_eq!(after.orientation_deg, before.orientation_deg, "{method:?}");
    }
}
