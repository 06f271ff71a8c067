//! The `sonorient` command line: parses arguments, loads config, starts tracing and calls
//! into the library.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

use sonorient::config::Config;
use sonorient::simulate::Scenario;

#[derive(Parser)]
#[command(
    name = "sonorient",
    version,
    about = "Acoustic orientation of a fixed linear hydrophone array"
)]
struct Cli {
    /// Log filter (tracing EnvFilter syntax, e.g. "info" or "sonorient=debug"); RUST_LOG wins.
    #[arg(long, global = true, default_value = "warn")]
    log: String,
    /// Log lines for people (human) or one JSON object per line (json).
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Human)]
    log_format: LogFormat,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum LogFormat {
    Human,
    Json,
}

#[derive(Subcommand)]
enum Command {
    /// The live daemon: ingest frames and GPS fixes over iceoryx2, publish bearings, the
    /// refined orientation and status, journal the pairs; stops cleanly on SIGINT/SIGTERM.
    Run {
        /// Config file (default: the built-in config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Start a fresh calibration run: the old journal is renamed with a timestamp.
        #[arg(long)]
        reset: bool,
    },
    /// Check a config file: parse it, validate every key, print the result.
    Validate {
        #[arg(long)]
        config: PathBuf,
    },
    /// Write a simulated calibration run: frames.wav, track.nmea and truth.json; with
    /// --live, play it as the acquisition process and GPS forwarder over iceoryx2.
    Simulate {
        /// Directory to write into (created if missing); with --live, truth.json only.
        #[arg(long, required_unless_present = "live")]
        out: Option<PathBuf>,
        /// Publish frames on {service_root}/frames and fixes on {service_root}/gps, paced.
        #[arg(long)]
        live: bool,
        /// With --live: 1 = real time, 30 = thirty times faster, 0 = as fast as possible.
        #[arg(long, default_value_t = 1.0, requires = "live")]
        speed: f64,
        /// With --live: samples per channel in each frame.
        #[arg(long, default_value_t = 1024, requires = "live")]
        frame_samples: usize,
        /// Scenario TOML (default: config/scenarios/default.toml, built in).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Config whose [array] and [bearing] the run is made for (default: built in).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Estimate the orientation from a recording: a WAV of frames and an NMEA track
    /// (--wav --start --gps), or a directory written by `sonorient record` (--recording),
    /// replayed through the daemon's own engine.
    #[command(group(clap::ArgGroup::new("input").required(true).args(["wav", "recording"])))]
    Replay {
        /// Config file (default: the built-in config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// WAV recording, one channel per hydrophone.
        #[arg(long, requires_all = ["start", "gps"])]
        wav: Option<PathBuf>,
        /// UTC time of the WAV's first sample, RFC 3339 (e.g. 2026-06-01T10:00:00Z).
        #[arg(long, requires = "wav", conflicts_with = "recording")]
        start: Option<String>,
        /// NMEA 0183 log of the ship (RMC and GGA).
        #[arg(long, requires = "wav", conflicts_with = "recording")]
        gps: Option<PathBuf>,
        /// A recording directory made by `sonorient record`.
        #[arg(long, value_name = "DIR")]
        recording: Option<PathBuf>,
        /// With --recording: write every bearing to FILE, one JSON object a line.
        #[arg(
            long,
            value_name = "FILE",
            requires = "recording",
            conflicts_with = "wav"
        )]
        bearings: Option<PathBuf>,
        /// Print exactly one JSON object on stdout instead of a summary.
        #[arg(long)]
        json: bool,
        /// Write pictures of the run into DIR (created if missing): track.svg,
        /// bearings.svg, surface.svg, residuals.svg and report.json.
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
    },
    /// Run the chain as fast as it goes and print throughput (x real time, MB/s), time per
    /// stage and peak memory: on the generated reference workload (64 ch, 8192 Hz, the
    /// paper's processing), on a recording made by `sonorient record` (--recording), or on
    /// a WAV recording made elsewhere (--wav --start --gps).
    Bench {
        /// Config (default: the built-in one with 64 channels, the reference workload).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Scenario of the generated workload (default: the built-in one at 8192 Hz).
        #[arg(long, conflicts_with = "wav")]
        scenario: Option<PathBuf>,
        /// Seconds of generated data to process.
        #[arg(long, default_value_t = 600.0, conflicts_with = "wav")]
        duration: f64,
        /// Seconds of the scenario simulated once and repeated.
        #[arg(long, default_value_t = 10.0, conflicts_with = "wav")]
        block: f64,
        /// Benchmark a replay of this recording directory (made by `sonorient record`).
        #[arg(long, conflicts_with_all = ["wav", "scenario", "duration", "block"])]
        recording: Option<PathBuf>,
        /// Benchmark a replay of this WAV recording instead (with --start and --gps).
        #[arg(long, requires_all = ["start", "gps"])]
        wav: Option<PathBuf>,
        /// UTC time of the WAV's first sample, RFC 3339.
        #[arg(long, requires = "wav")]
        start: Option<String>,
        /// NMEA 0183 log of the ship.
        #[arg(long, requires = "wav")]
        gps: Option<PathBuf>,
        /// Print exactly one JSON object on stdout instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// Record the live inputs ({service_root}/frames and /gps) into a directory: WAV
    /// chunks, frame index, exact and NMEA fix logs, manifest; stops cleanly on
    /// SIGINT/SIGTERM.
    Record {
        /// Directory to record into (created if missing; refused if it holds a recording).
        #[arg(long)]
        out: PathBuf,
        /// Config file (default: the built-in config/default.toml).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// The live readout of a running daemon: orientation, bearings and ingest health.
    Watch {
        /// Config whose [live] service_root names the services (default: built in).
        #[arg(long)]
        config: Option<PathBuf>,
        /// One JSON object per new estimate per line on stdout.
        #[arg(long)]
        json: bool,
        /// Exit 0 after the first estimate with at least N pairs.
        #[arg(long, value_name = "N")]
        until_pairs: Option<u64>,
        /// Stop after S seconds; an error if --until-pairs was not met by then.
        #[arg(long, value_name = "S")]
        timeout: Option<f64>,
    },
    /// Simulate the default calibration run, replay it and print the estimate beside the truth.
    Demo {
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Keep the simulated recording (or the live run's journal) in this directory
        /// instead of a temporary one.
        #[arg(long)]
        keep: Option<PathBuf>,
        /// Simulate into a WAV and an NMEA log and replay them, instead of the live
        /// pipeline over iceoryx2.
        #[arg(long)]
        offline: bool,
        /// Live pipeline speed, times real time.
        #[arg(long, default_value_t = 20.0)]
        speed: f64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("sonorient: error: {}", describe(&error));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, each said once: many messages already quote
/// their source.
fn describe(error: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in error.chain() {
        let message = cause.to_string();
        if !text.contains(&message) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&message);
        }
    }
    text
}

fn run(cli: Cli) -> Result<()> {
    init_tracing(&cli.log, cli.log_format)?;
    match cli.command {
        Command::Run { config, reset } => {
            let config = load_config(config.as_deref())?;
            let options = sonorient::live::daemon::DaemonOptions { reset };
            let report = sonorient::live::daemon::run(&config, &options)?;
            eprintln!(
                "sonorient run: stopped by {}: {} pairs ({} reloaded) in {}",
                report.stopped_by,
                report.pairs,
                report.pairs_reloaded,
                report.journal.display()
            );
        }
        Command::Validate { config } => {
            let c = Config::load(&config)?;
            println!(
                "{}: valid ({} sensors of {} channels, {} frequencies, {} x {} orientation grid)",
                config.display(),
                c.array.sensors,
                c.array.channels,
                c.bearing.frequencies_hz.len(),
                c.orientation.lags_updates().len(),
                c.orientation.etas().len()
            );
        }
        Command::Simulate {
            out,
            live: true,
            speed,
            frame_samples,
            scenario,
            config,
        } => {
            let config = load_config(config.as_deref())?;
            let scenario = load_scenario(scenario.as_deref())?;
            let options = sonorient::clients::player::PlayOptions {
                speed,
                frame_samples,
            };
            let bar = progress_bar("live");
            let report = sonorient::clients::player::play_with_progress(
                &config,
                &scenario,
                &options,
                &mut |d, t| tick(&bar, d, t),
            )?;
            bar.finish_and_clear();
            let truth_path = match &out {
                Some(dir) => Some(sonorient::clients::player::write_truth(dir, &report.truth)?),
                None => None,
            };
            println!(
                "played {} frames ({} samples per channel) on {} and {} fixes on {}{}",
                report.frames,
                report.samples_per_channel,
                config.live.service("frames"),
                report.fixes,
                config.live.service("gps"),
                truth_path
                    .map(|p| format!("; wrote {}", p.display()))
                    .unwrap_or_default()
            );
        }
        Command::Simulate {
            out,
            scenario,
            config,
            ..
        } => {
            let out = out.context("--out is required without --live")?;
            let config = load_config(config.as_deref())?;
            let scenario = load_scenario(scenario.as_deref())?;
            let bar = progress_bar("simulate");
            let summary = sonorient::simulate::simulate_with_progress(
                &config,
                &scenario,
                &out,
                &mut |d, t| tick(&bar, d, t),
            )?;
            bar.finish_and_clear();
            let t = &summary.truth;
            println!(
                "wrote {}, {} and {}: {:.0} s at {} Hz, {} channels, {} fixes; \
                 truth: orientation {:+.2} deg, eta {:.4}, clock offset {:.2} s; \
                 replay with --start {}",
                summary.frames_path.display(),
                summary.track_path.display(),
                summary.truth_path.display(),
                t.duration_s,
                t.sample_rate_hz,
                t.channels,
                t.fixes,
                t.orientation_deg,
                t.eta,
                t.clock_offset_s,
                t.start_utc
            );
        }
        Command::Replay {
            config,
            recording: Some(dir),
            bearings,
            json,
            report: report_dir,
            ..
        } => {
            let config = load_config(config.as_deref())?;
            let options = sonorient::replay::recording::RecordingReplayOptions { bearings };
            let bar = progress_bar("replay");
            let mut progress = |d, t| tick(&bar, d, t);
            let report = match &report_dir {
                Some(out) => {
                    let (report, data) = sonorient::replay::recording::replay_recording_for_report(
                        &config,
                        &dir,
                        &options,
                        &mut progress,
                    )?;
                    write_report(out, &data)?;
                    report
                }
                None => sonorient::replay::recording::replay_recording(
                    &config,
                    &dir,
                    &options,
                    &mut progress,
                )?,
            };
            bar.finish_and_clear();
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", sonorient::replay::recording::summary(&report));
            }
        }
        Command::Replay {
            config,
            wav,
            start,
            gps,
            json,
            report: report_dir,
            ..
        } => {
            let (Some(wav), Some(start), Some(gps)) = (wav, start, gps) else {
                anyhow::bail!("replay needs --wav, --start and --gps, or --recording");
            };
            let config = load_config(config.as_deref())?;
            let start_ns = sonorient::base::time::parse_rfc3339_ns(&start).context("--start")?;
            let input = sonorient::replay::ReplayInput { wav, start_ns, gps };
            let bar = progress_bar("replay");
            let mut progress = |d, t| tick(&bar, d, t);
            let report = match &report_dir {
                Some(out) => {
                    let (report, data) =
                        sonorient::replay::replay_for_report(&config, &input, &mut progress)?;
                    write_report(out, &data)?;
                    report
                }
                None => sonorient::replay::replay(&config, &input, &mut progress)?,
            };
            bar.finish_and_clear();
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", sonorient::replay::summary(&report));
            }
        }
        Command::Bench {
            config,
            scenario,
            duration,
            block,
            recording,
            wav,
            start,
            gps,
            json,
        } => {
            let config = match config {
                Some(p) => Config::load(&p)?,
                None => sonorient::benchmark::reference_config(),
            };
            let report = match (recording, wav, start, gps) {
                (Some(dir), ..) => {
                    let options = sonorient::replay::recording::RecordingReplayOptions::default();
                    let replay = sonorient::replay::recording::replay_recording(
                        &config,
                        &dir,
                        &options,
                        &mut |_, _| {},
                    )?;
                    sonorient::benchmark::from_recording(&config, &replay)
                }
                (None, Some(wav), Some(start), Some(gps)) => {
                    let start_ns =
                        sonorient::base::time::parse_rfc3339_ns(&start).context("--start")?;
                    let input = sonorient::replay::ReplayInput { wav, start_ns, gps };
                    let replay = sonorient::replay::replay(&config, &input, &mut |_, _| {})?;
                    sonorient::benchmark::from_replay(&config, &replay)
                }
                _ => {
                    let scenario = match scenario {
                        Some(p) => Scenario::load(&p)?,
                        None => sonorient::benchmark::reference_scenario(),
                    };
                    sonorient::benchmark::run_generated(&config, &scenario, duration, block)?
                }
            };
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", sonorient::benchmark::summary(&report));
            }
        }
        Command::Record { out, config } => {
            let config = load_config(config.as_deref())?;
            let report = sonorient::record::record(&config, &out)?;
            let c = &report.manifest.counts;
            eprintln!(
                "sonorient record: stopped by {}: {} frames ({} lost, {} skipped) in {} chunks, \
                 {} fixes in {}",
                report.stopped_by,
                c.frames_received,
                c.frames_lost,
                c.frames_skipped,
                report.manifest.chunks.len(),
                c.fixes_received,
                report.dir.display()
            );
        }
        Command::Watch {
            config,
            json,
            until_pairs,
            timeout,
        } => {
            let config = load_config(config.as_deref())?;
            let options = sonorient::clients::watch::WatchOptions {
                json,
                until_pairs,
                timeout_s: timeout,
            };
            sonorient::clients::watch::watch(&config, &options)?;
        }
        Command::Demo {
            config,
            scenario,
            keep,
            offline,
            speed,
        } => {
            let config = load_config(config.as_deref())?;
            let scenario = load_scenario(scenario.as_deref())?;
            let temp;
            let dir = match keep {
                Some(dir) => dir,
                None => {
                    temp = tempfile::tempdir().context("creating a temporary directory")?;
                    temp.path().to_path_buf()
                }
            };
            if offline {
                eprintln!("simulating the calibration run into {}", dir.display());
            } else {
                eprintln!(
                    "playing the calibration run live at {speed}x into the daemon (journal in {})",
                    dir.display()
                );
            }
            let bar = progress_bar("demo");
            if offline {
                let report = sonorient::demo::run(&config, &scenario, &dir, &mut |stage, d, t| {
                    bar.set_message(stage.to_string());
                    tick(&bar, d, t)
                })?;
                bar.finish_and_clear();
                print!("{}", sonorient::demo::summary(&report));
            } else {
                let report =
                    sonorient::demo_live::run(&config, &scenario, &dir, speed, &mut |d, t| {
                        tick(&bar, d, t)
                    })?;
                bar.finish_and_clear();
                print!("{}", sonorient::demo_live::summary(&report));
            }
        }
    }
    Ok(())
}

/// Writes a `--report` directory and says where on stderr (stdout may be `--json`).
fn write_report(dir: &Path, data: &sonorient::report::ReportData) -> Result<()> {
    sonorient::report::write_report(dir, data)?;
    eprintln!(
        "sonorient replay: report written to {} (track.svg, bearings.svg, surface.svg, \
         residuals.svg, report.json)",
        dir.display()
    );
    Ok(())
}

fn load_config(path: Option<&Path>) -> Result<Config> {
    Ok(match path {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    })
}

fn load_scenario(path: Option<&Path>) -> Result<Scenario> {
    Ok(match path {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    })
}

fn init_tracing(filter: &str, format: LogFormat) -> Result<()> {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .or_else(|_| tracing_subscriber::EnvFilter::try_new(filter))
        .with_context(|| format!("--log {filter}"))?;
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal());
    match format {
        LogFormat::Human => builder.init(),
        LogFormat::Json => builder.json().init(),
    }
    Ok(())
}

/// A bar on stderr when it is a terminal; hidden otherwise.
fn progress_bar(label: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1);
    bar.set_style(
        ProgressStyle::with_template("{msg:>9} [{bar:40}] {percent:>3}% {elapsed}/{duration}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(label.to_string());
    bar
}

fn tick(bar: &ProgressBar, done: u64, total: u64) {
    bar.set_length(total.max(1));
    bar.set_position(done);
}
