//! `sonorient bench`: the chain as fast as it goes on the generated reference workload or
//! a recorded input; throughput, time per stage, peak memory.

use std::fmt::Write;
use std::path::{Path, PathBuf};

use super::input::Recorded;
use super::summary::estimate_brief;
use super::CliError;
use crate::benchmark::BenchReport;
use crate::config::Config;
use crate::simulate::Scenario;

#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// The generated workload's scenario (default: the reference one at 8192 Hz).
    pub scenario: Option<PathBuf>,
    /// Seconds of generated data, and the block simulated once and repeated.
    pub duration_s: f64,
    pub block_s: f64,
    /// `--wav`: rounds of a plain read of the file and its replay, alternating.
    pub rounds: u32,
    pub json: bool,
}

/// Benchmarks `input`, or the generated workload without one. The config defaults to the
/// reference workload's (64 channels), not the daemon's.
pub fn run(
    config: Option<&Path>,
    input: Option<Recorded>,
    options: &BenchOptions,
) -> Result<(), CliError> {
    let config = match config {
        Some(p) => Config::load(p)?,
        None => crate::benchmark::reference_config(),
    };
    let report = match input {
        Some(Recorded::Recording(dir)) => {
            let options = crate::replay::recording::RecordingReplayOptions::default();
            let replay = crate::replay::recording::replay_recording(
                &config,
                &dir,
                &options,
                &mut |_, _| {},
            )?;
            crate::benchmark::from_recording(&config, &replay)
        }
        Some(Recorded::Wav(input)) => {
            let (replay, limit) =
                crate::benchmark::replay_beside_read(&config, &input, options.rounds)?;
            // Stages and throughput are the last round's; the read limit the medians.
            let mut report = crate::benchmark::from_replay(&config, &replay);
            report.read_limit = Some(limit);
            report
        }
        None => {
            let scenario = match &options.scenario {
                Some(p) => Scenario::load(p)?,
                None => crate::benchmark::reference_scenario(),
            };
            crate::benchmark::run_generated(
                &config,
                &scenario,
                options.duration_s,
                options.block_s,
            )?
        }
    };
    if options.json {
        super::print_json(&report)
    } else {
        super::print_stdout(&summary(&report))
    }
}

/// A summary a person reads.
pub fn summary(report: &BenchReport) -> String {
    let r = report;
    let mut s = String::new();
    let _ = writeln!(s, "workload   {}", r.workload);
    let _ = writeln!(
        s,
        "data       {:.1} s of {} ch at {} Hz: {} frames, {} updates, {} bearings, {}",
        r.data_s,
        r.channels,
        r.sample_rate_hz,
        r.frames,
        r.updates,
        r.bearings,
        super::summary::inputs_text(r.method, r.pairs)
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
    if let Some(l) = &r.read_limit {
        let _ = writeln!(
            s,
            "read limit {:.3} s to read the file ({:.0} MB, {:.1} GB/s), {:.3} s to replay it: \
             {:.2}x the read (medians of {} alternating rounds)",
            l.read_s,
            l.file_bytes as f64 / 1e6,
            l.file_bytes as f64 / l.read_s / 1e9,
            l.replay_s,
            l.ratio,
            l.rounds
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
        let _ = writeln!(s, "estimate   {}", estimate_brief(e));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_of_a_generated_run_shows_throughput_and_stages() {
        // Moved with the summary from benchmark.rs: 60 s of a 32-channel array at 4096 Hz.
        let mut config = Config::default();
        config.array.channels = 32;
        let scenario = Scenario {
            sample_rate_hz: 4096.0,
            ..Scenario::default()
        };
        let r = crate::benchmark::run_generated(&config, &scenario, 60.0, 10.0).unwrap();
        let text = summary(&r);
        assert!(
            text.contains("throughput") && text.contains("spectrum"),
            "{text}"
        );
        // 30 updates of 2 s in 60 s.
        assert!(
            text.contains("30 updates") && text.contains("(per update of 2 s)"),
            "{text}"
        );
    }
}
