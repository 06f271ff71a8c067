//! The `sonorient` command line: the clap definitions, and one call into
//! `sonorient::cli` per command (which runs it and prints).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};

use sonorient::cli::{self, load_config, load_scenario};

#[derive(Parser)]
#[command(
    name = "sonorient",
    version,
    about = "Acoustic orientation of a fixed linear hydrophone array",
    long_about = "Acoustic orientation of a fixed linear hydrophone array: MUSIC bearings of a \
                  GPS-tracked ship, fitted along its track (orientation.method = \"sine\", the \
                  default, or \"paper\", Henclik's closed form).",
    after_help = "Examples:\n  \
        sonorient demo                         the whole pipeline on the default scenario\n  \
        sonorient simulate --out run           write run/frames.wav, track.nmea, truth.json\n  \
        sonorient replay --wav run/frames.wav --start 2026-06-01T10:00:00Z --gps run/track.nmea\n  \
        sonorient run --config site.toml       the live daemon\n\n\
        `sonorient help COMMAND` for each command's flags."
)]
struct Cli {
    /// Log filter (tracing EnvFilter syntax, e.g. "info" or "sonorient=debug"); RUST_LOG wins.
    #[arg(long, global = true, value_name = "FILTER", default_value = "warn")]
    log: String,
    /// Log lines for people (human) or one JSON object per line (json).
    #[arg(long, global = true, value_enum, value_name = "FORMAT", default_value_t = LogFormat::Human)]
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
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Start a fresh calibration run: the old journal is renamed with a timestamp.
        #[arg(long)]
        reset: bool,
    },
    /// Check a config file: parse it, validate every key, print the result.
    Validate {
        /// The config file to check.
        #[arg(long, value_name = "FILE")]
        config: PathBuf,
    },
    /// Write a simulated calibration run: frames.wav, track.nmea and truth.json; with
    /// --live, play it as the acquisition process and GPS forwarder over iceoryx2.
    Simulate {
        /// Directory to write into (created if missing); with --live, truth.json only.
        #[arg(long, value_name = "DIR", required_unless_present = "live")]
        out: Option<PathBuf>,
        /// Publish frames on {service_root}/frames and fixes on {service_root}/gps, paced.
        #[arg(long)]
        live: bool,
        /// With --live: 1 = real time, 30 = thirty times faster, 0 = as fast as possible.
        #[arg(long, value_name = "X", default_value_t = 1.0, requires = "live")]
        speed: f64,
        /// With --live: samples per channel in each frame.
        #[arg(long, value_name = "N", default_value_t = 1024, requires = "live")]
        frame_samples: usize,
        /// With --live: frames only; the fixes come from elsewhere (`gps-forward`).
        #[arg(long, requires = "live")]
        no_fixes: bool,
        /// Sample format of frames.wav (PCM: rounded, clipped samples counted).
        #[arg(
            long,
            value_name = "FORMAT",
            default_value = "float32",
            conflicts_with = "live"
        )]
        sample_format: sonorient::simulate::SampleFormat,
        /// Solve each source's emission times exactly every N samples and interpolate
        /// linearly between (1: every sample). 16 is the evaluation's: about 1e-9 s off
        /// away from a route's corners, for a fraction of the cost.
        #[arg(long, value_name = "N", default_value_t = 1,
              value_parser = clap::value_parser!(u16).range(1..=4096))]
        knot_samples: u16,
        /// Scenario TOML (default: config/scenarios/default.toml, built in; `traffic` the
        /// built-in ships of opportunity).
        #[arg(long, value_name = "FILE")]
        scenario: Option<PathBuf>,
        /// Config whose [array] and [bearing] the run is made for (default: built in).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Estimate the orientation from a recording: a WAV of frames and an NMEA track
    /// (--wav --start --gps), or a directory written by `sonorient record` (--recording),
    /// through the daemon's chain and estimator.
    ///
    /// Prints a summary in the words of the configured method (orientation.method): for
    /// "sine", alpha with its 95% interval, eta, the lag, the residual rms and the bearings
    /// used and downweighted, and per frequency whether it was kept or left out; for
    /// "paper", the lag k, Delta, the pairs and the cells tied. --json prints the estimate
    /// and every count instead.
    #[command(group(clap::ArgGroup::new("input").required(true).args(["wav", "recording"])))]
    Replay {
        /// Config file (default: the built-in config/default.toml).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// WAV recording, one channel per hydrophone (with --start, and --gps or --ais).
        #[arg(long, value_name = "FILE", requires = "start")]
        wav: Option<PathBuf>,
        /// UTC time of the WAV's first sample, RFC 3339 (e.g. 2026-06-01T10:00:00Z).
        #[arg(
            long,
            value_name = "TIME",
            requires = "wav",
            conflicts_with = "recording"
        )]
        start: Option<String>,
        /// NMEA 0183 log of the ship (RMC and GGA).
        #[arg(
            long,
            value_name = "FILE",
            requires = "wav",
            conflicts_with = "recording"
        )]
        gps: Option<PathBuf>,
        /// AIS log (!AIVDM with NMEA 4.10 TAG block times): the orientation from ships of
        /// opportunity, lines found in the spectrum, no tonals configured; --gps adds a
        /// ship with its own GPS. Not with --report or --bearings.
        #[arg(
            long,
            value_name = "FILE",
            requires = "wav",
            conflicts_with_all = ["recording", "report", "bearings"]
        )]
        ais: Option<PathBuf>,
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
        /// Print exactly one JSON object on stdout instead of the summary.
        #[arg(long)]
        json: bool,
        /// Write pictures of the run into DIR (created if missing): track.svg,
        /// bearings.svg, surface.svg, residuals.svg and report.json.
        #[arg(long, value_name = "DIR")]
        report: Option<PathBuf>,
    },
    /// Run the chain as fast as it goes and print throughput (x real time, MB/s), time per
    /// stage and peak memory: on the generated reference workload (64 ch, 8192 Hz, the
    /// paper's processing), on a recording made by `sonorient record` (--recording), on
    /// a WAV recording made elsewhere (--wav --start --gps), or the traffic chain of
    /// `replay --ais` on a simulated scene of ships with AIS (--traffic).
    Bench {
        /// Config (default: the built-in one with 64 channels, the reference workload).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Scenario of the generated workload (default: the built-in one at 8192 Hz); with
        /// --traffic, a scenario with [[ais_ships]] (default: the built-in five ships).
        #[arg(long, value_name = "FILE", conflicts_with = "wav")]
        scenario: Option<PathBuf>,
        /// Seconds of generated data to process (default 600; with --traffic, the seconds
        /// simulated, default 300 or the --scenario's own).
        #[arg(long, value_name = "S", conflicts_with = "wav")]
        duration: Option<f64>,
        /// Seconds of the scenario simulated once and repeated.
        #[arg(long, value_name = "S", default_value_t = 10.0, conflicts_with = "wav")]
        block: f64,
        /// The traffic chain as `replay --ais` runs it (the line chain, ships tied to lines
        /// by their Doppler, their fits, the estimate at the end) on a scene simulated once
        /// into a temporary directory: by default five ships with AIS, twenty tonals, 64
        /// channels at 8192 Hz, all twenty lines followed.
        #[arg(long, conflicts_with_all = ["wav", "recording", "block"])]
        traffic: bool,
        /// Benchmark a replay of this recording directory (made by `sonorient record`).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["wav", "scenario", "duration", "block"])]
        recording: Option<PathBuf>,
        /// Benchmark a replay of this WAV recording instead (with --start and --gps).
        #[arg(long, value_name = "FILE", requires_all = ["start", "gps"])]
        wav: Option<PathBuf>,
        /// UTC time of the WAV's first sample, RFC 3339.
        #[arg(long, value_name = "TIME", requires = "wav")]
        start: Option<String>,
        /// NMEA 0183 log of the ship.
        #[arg(long, value_name = "FILE", requires = "wav")]
        gps: Option<PathBuf>,
        /// With --wav: rounds of a plain read of the file then its replay, alternating;
        /// the summary gives the medians and their ratio.
        #[arg(long, value_name = "N", default_value_t = 5, requires = "wav")]
        rounds: u32,
        /// Print exactly one JSON object on stdout instead of a summary.
        #[arg(long)]
        json: bool,
    },
    /// The accuracy benchmark: N time-domain runs per route family of randomised scenes
    /// (orientation, range 300 m to 5 km, clock offset -20 to +20 s, SNR, GPS noise and
    /// rate, constant elevation or fixed height, lever arm), each replayed with the
    /// default config; a table per family, or --json.
    Evaluate {
        /// Seed of the whole evaluation: same seed, same scenes.
        #[arg(long, value_name = "N", default_value_t = 1)]
        seed: u64,
        /// Runs per route family.
        #[arg(long, value_name = "N", default_value_t = 20)]
        runs: usize,
        /// Only these families (straight, l-turn, u-turn, loiter, endfire); repeat or
        /// separate with commas. Default: all.
        #[arg(long, value_name = "NAME")]
        family: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long, value_name = "N", default_value_t = 0)]
        threads: usize,
        /// Print exactly one JSON object (the per-run records and the summaries).
        #[arg(long)]
        json: bool,
    },
    /// Record the live inputs ({service_root}/frames and /gps) into a directory: WAV
    /// chunks, frame index, exact and NMEA fix logs, manifest; stops cleanly on
    /// SIGINT/SIGTERM.
    Record {
        /// Directory to record into (created if missing; refused if it holds a recording).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Config file (default: the built-in config/default.toml).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// The live readout of a running daemon: orientation, bearings and ingest health.
    Watch {
        /// Config whose [live] service_root names the services (default: built in).
        #[arg(long, value_name = "FILE")]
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
    /// Forward a real GPS receiver's fixes onto {service_root}/gps: from gpsd, NMEA 0183
    /// over UDP or TCP, or a serial port, until SIGINT/SIGTERM.
    #[command(group(clap::ArgGroup::new("input").required(true).args(["gpsd", "nmea_udp", "nmea_tcp", "serial"])))]
    GpsForward {
        /// Config whose [live] service_root names the service (default: built in).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// gpsd's JSON reports (TPV), from HOST or HOST:PORT (port 2947 by default).
        #[arg(long, value_name = "HOST[:PORT]")]
        gpsd: Option<String>,
        /// NMEA 0183 datagrams received on this address (one or more sentences each).
        #[arg(long, value_name = "ADDR:PORT")]
        nmea_udp: Option<String>,
        /// An NMEA 0183 stream from HOST:PORT (reconnected with a backoff).
        #[arg(long, value_name = "HOST:PORT")]
        nmea_tcp: Option<String>,
        /// NMEA 0183 from a serial device.
        #[arg(long, value_name = "PATH", requires = "baud")]
        serial: Option<PathBuf>,
        /// The serial port's speed.
        #[arg(long, value_name = "N", requires = "serial")]
        baud: Option<u32>,
        /// The ship these fixes belong to (SonorientGpsFix.source_id).
        #[arg(long, value_name = "N", default_value_t = 0)]
        source_id: u32,
        /// Print the counts as one JSON object at the end.
        #[arg(long)]
        json: bool,
    },
    /// Serve the live page of a running daemon (estimate, track, bearings, history,
    /// ingest health; JSON under /api) until SIGINT/SIGTERM; prints its address.
    Web {
        /// Config whose [live] service_root names the services and [web] the server
        /// (default: built in).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Address and port to listen on (default: web.listen, loopback); port 0 picks a
        /// free one.
        #[arg(long, value_name = "ADDR")]
        listen: Option<String>,
    },
    /// Simulate a calibration run, estimate its orientation (live through the daemon over
    /// iceoryx2, or --offline from files) and print the estimate beside the truth.
    Demo {
        /// Config file (default: the built-in config/default.toml).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Scenario TOML (default: config/scenarios/default.toml, built in); `traffic` is
        /// the built-in ships of opportunity (config/scenarios/traffic.toml: AIS over UDP,
        /// lines found, not configured).
        #[arg(long, value_name = "FILE")]
        scenario: Option<PathBuf>,
        /// Keep the simulated recording (or the live run's journal) in this directory
        /// instead of a temporary one.
        #[arg(long, value_name = "DIR")]
        keep: Option<PathBuf>,
        /// Simulate into a WAV and an NMEA log and replay them, instead of the live
        /// pipeline over iceoryx2.
        #[arg(long)]
        offline: bool,
        /// Live pipeline speed, times real time.
        #[arg(long, value_name = "X", default_value_t = 20.0)]
        speed: f64,
        /// Do not serve the live page during the live demo (served by default on
        /// web.listen, or on a free port when that one is taken).
        #[arg(long)]
        no_web: bool,
        /// After the live demo, keep its live page up until Ctrl-C.
        #[arg(long, conflicts_with_all = ["offline", "no_web"])]
        hold: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if matches!(cli.command, Command::Run { .. } | Command::Record { .. }) {
        // Before the tracing, the config and the runtime: a stop during the start is clean.
        sonorient::sources::iceoryx2::catch_stop_signals_early();
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            cli::print_stderr(&format!("sonorient: error: {}", describe(&error)));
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
    cli::init_tracing(&cli.log, matches!(cli.log_format, LogFormat::Json))?;
    match cli.command {
        Command::Run { config, reset } => cli::run::run(&load_config(config.as_deref())?, reset)?,
        Command::Validate { config } => cli::validate::run(&config)?,
        Command::Simulate {
            out,
            live,
            speed,
            frame_samples,
            no_fixes,
            sample_format,
            knot_samples,
            scenario,
            config,
        } => {
            let config = load_config(config.as_deref())?;
            let scenario = load_scenario(scenario.as_deref())?;
            if live {
                let options = sonorient::clients::player::PlayOptions {
                    speed,
                    frame_samples,
                    fixes: !no_fixes,
                    // The AIS of [[ais_ships]] to the daemon's listening address.
                    ais_to: config.ais.udp_address(),
                    knot_samples: usize::from(knot_samples),
                };
                cli::simulate::live(&config, &scenario, &options, out.as_deref())?;
            } else {
                let out = out.ok_or_else(|| anyhow::anyhow!("--out is required without --live"))?;
                cli::simulate::to_files(
                    &config,
                    &scenario,
                    sample_format,
                    usize::from(knot_samples),
                    &out,
                )?;
            }
        }
        Command::Replay {
            config,
            wav,
            start,
            gps,
            ais,
            recording,
            bearings,
            json,
            report,
        } => {
            let config = load_config(config.as_deref())?;
            if let (Some(ais), Some(wav), Some(start)) = (ais, wav.clone(), start.as_deref()) {
                let start_ns = sonorient::base::time::parse_rfc3339_ns(start)
                    .map_err(sonorient::cli::CliError::Start)?;
                let input = sonorient::replay::traffic::TrafficInput {
                    wav,
                    start_ns,
                    ais,
                    gps,
                };
                return Ok(cli::traffic::run(&config, &input, json)?);
            }
            let Some(input) = cli::input::recorded(recording, wav, start.as_deref(), gps)? else {
                anyhow::bail!("replay needs --wav, --start and --gps, or --recording");
            };
            let outputs = cli::replay::ReplayOutputs {
                json,
                report,
                bearings,
            };
            cli::replay::run(&config, input, &outputs)?;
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
            rounds,
            traffic,
            json,
        } => {
            let input = cli::input::recorded(recording, wav, start.as_deref(), gps)?;
            let options = cli::bench::BenchOptions {
                scenario,
                duration_s: duration,
                block_s: block,
                rounds,
                traffic,
                json,
            };
            cli::bench::run(config.as_deref(), input, &options)?;
        }
        Command::Evaluate {
            seed,
            runs,
            family,
            threads,
            json,
        } => {
            let options = sonorient::evaluate::EvaluateOptions {
                seed,
                runs_per_family: runs,
                families: cli::evaluate::families(&family)?,
                threads,
            };
            cli::evaluate::run(&options, json)?;
        }
        Command::Record { out, config } => {
            cli::record::run(&load_config(config.as_deref())?, &out)?
        }
        Command::Watch {
            config,
            json,
            until_pairs,
            timeout,
        } => {
            let options = sonorient::clients::watch::WatchOptions {
                json,
                until_pairs,
                timeout_s: timeout,
            };
            cli::watch::run(&load_config(config.as_deref())?, &options)?;
        }
        Command::GpsForward {
            config,
            gpsd,
            nmea_udp,
            nmea_tcp,
            serial,
            baud,
            source_id,
            json,
        } => {
            let input = cli::gps_forward::input(gpsd, nmea_udp, nmea_tcp, serial, baud)?;
            let options = sonorient::clients::gps_forward::ForwardOptions { input, source_id };
            cli::gps_forward::run(&load_config(config.as_deref())?, &options, json)?;
        }
        Command::Web { config, listen } => {
            cli::web::run(&load_config(config.as_deref())?, listen.as_deref())?;
        }
        Command::Demo {
            config,
            scenario,
            keep,
            offline,
            speed,
            no_web,
            hold,
        } => {
            let config = load_config(config.as_deref())?;
            let scenario = load_scenario(scenario.as_deref())?;
            let options = cli::demo::DemoOptions {
                keep,
                offline,
                speed,
                web: !no_web,
                hold,
            };
            cli::demo::run(&config, &scenario, &options)?;
        }
    }
    Ok(())
}
