//! `sonorient bench`: the chain as fast as it goes on the generated reference workload, a
//! recorded input, or (`--traffic`) the traffic chain on a simulated scene of ships with
//! AIS; throughput, time per stage, peak memory, and for traffic what was found.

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
    /// Seconds of generated data (default 600), and the block simulated once and
    /// repeated; with `traffic`, the seconds simulated (default: 300, or the scenario's).
    pub duration_s: Option<f64>,
    pub block_s: f64,
    /// `--wav`: rounds of a plain read of the file and its replay, alternating.
    pub rounds: u32,
    /// The traffic chain on a simulated scene (`--traffic`).
    pub traffic: bool,
    pub json: bool,
}

/// Seconds of the generated workload without `--duration`.
pub const GENERATED_DURATION_S: f64 = 600.0;

/// Benchmarks `input`, or the generated workload without one. The config defaults to the
/// reference workload's (64 channels), not the daemon's.
pub fn run(
    config: Option<&Path>,
    input: Option<Recorded>,
    options: &BenchOptions,
) -> Result<(), CliError> {
    if options.traffic {
        let report = traffic_report(config, options)?;
        return if options.json {
            super::print_json(&report)
        } else {
            super::print_stdout(&summary(&report))
        };
    }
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
                options.duration_s.unwrap_or(GENERATED_DURATION_S),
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

/// `--traffic`: the scene (the built-in workload, or `--scenario` with its duration unless
/// `--duration`) simulated for the config (the workload's unless `--config`) and replayed.
fn traffic_report(config: Option<&Path>, options: &BenchOptions) -> Result<BenchReport, CliError> {
    use crate::benchmark::traffic_scene::{traffic_config, traffic_scenario, TRAFFIC_DURATION_S};
    let config = match config {
        Some(p) => Config::load(p)?,
        None => traffic_config(),
    };
    let mut scenario = match &options.scenario {
        Some(p) => Scenario::load(p)?,
        None => traffic_scenario(options.duration_s.unwrap_or(TRAFFIC_DURATION_S)),
    };
    if let Some(d) = options.duration_s {
        if !(d.is_finite() && d > 0.0 && d <= 86_400.0) {
            return Err(crate::benchmark::BenchError::Invalid {
                key: "--duration",
                message: format!("{d} is not a duration in (0, 86400] s"),
            }
            .into());
        }
        scenario.duration_s = d;
    }
    Ok(crate::benchmark::run_traffic(&config, &scenario)?)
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
    if let Some(t) = &r.traffic {
        traffic_lines(&mut s, t);
    }
    s
}

/// `--traffic`: the split, the lines and the ships.
fn traffic_lines(s: &mut String, t: &crate::benchmark::TrafficBench) {
    let _ = writeln!(
        s,
        "split      line chain {:.3} s ({:.0}x real time), traffic estimator {:.3} s and \
         its estimate {:.3} s ({:.0}x together), WAV read {:.3} s; simulated in {:.1} s",
        t.chain_s,
        t.chain_realtime_factor,
        t.estimator_s,
        t.estimate_s,
        t.estimator_realtime_factor,
        t.read_s,
        t.simulate_s
    );
    let _ = writeln!(
        s,
        "lines      {} delivered bearings: {} tied to a ship, {} to none, {} ambiguous, \
         {} pending ({} ties, {} undone); {} of {} ships heard, {} tonals simulated",
        t.stats.lines,
        t.lines_tied,
        t.lines_without_ship,
        t.lines_ambiguous,
        t.lines_pending,
        t.stats.lines_associated,
        t.stats.lines_detached,
        t.ships_heard,
        t.ships_simulated,
        t.tonals_simulated
    );
    for ship in &t.ships {
        let lines: Vec<String> = ship.lines_hz.iter().map(|f| format!("{f:.1}")).collect();
        let _ = writeln!(
            s,
            "ship       {}: {} of {} tonals found, {} lines not its [{}] Hz{}",
            ship.mmsi,
            ship.tonals_found,
            ship.tonals_hz.len(),
            ship.lines_not_its,
            lines.join(", "),
            match (ship.fitted, ship.in_combination) {
                (true, true) => "; fitted, in the estimate",
                (true, false) => "; fitted, left out",
                _ => "; no fit",
            }
        );
    }
    match &t.estimate {
        Some(e) => {
            let _ = writeln!(
                s,
                "estimate   {:.3} deg, 95% [{:.3}, {:.3}] (truth {}), lag {:.2} +- {:.2} s, \
                 {} ships used",
                e.orientation_deg,
                e.ci95_deg[0],
                e.ci95_deg[1],
                t.true_orientation_deg,
                e.lag_s,
                e.lag_ci95_s,
                e.ships_used
            );
        }
        None => {
            let _ = writeln!(s, "estimate   none (no ship's fit has an estimate)");
        }
    }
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
