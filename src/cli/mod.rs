//! The commands: each module turns one command's arguments into a run of the library and
//! prints what a person (or `--json`) reads. `main.rs` holds the clap definitions and calls
//! one function here per command; errors stay typed (thiserror) up to `main`.

pub mod bench;
pub mod demo;
pub mod evaluate;
pub mod gps_forward;
pub mod input;
pub mod progress;
pub mod record;
pub mod replay;
pub mod run;
pub mod simulate;
pub mod summary;
pub mod traffic;
pub mod validate;
pub mod watch;
pub mod web;

use std::io::{IsTerminal, Write};
use std::path::Path;

use crate::config::{Config, ConfigError};
use crate::simulate::{Scenario, ScenarioError};

/// What went wrong in a command; the library's own errors pass through unchanged (they
/// already name the file, key or flag).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A combination of flags the command cannot use (clap refuses most of them first).
    #[error("{0}")]
    Flags(String),
    #[error("--start: {0}")]
    Start(#[source] crate::base::time::TimeError),
    #[error("--log {filter}: {message}")]
    Log { filter: String, message: String },
    #[error(transparent)]
    Replay(Box<crate::replay::ReplayError>),
    #[error(transparent)]
    Recording(#[from] crate::record::RecordingError),
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
    #[error(transparent)]
    Bench(#[from] crate::benchmark::BenchError),
    #[error(transparent)]
    Simulate(#[from] crate::simulate::SimulateError),
    #[error(transparent)]
    Play(#[from] crate::clients::player::PlayError),
    #[error(transparent)]
    Watch(#[from] crate::clients::watch::WatchError),
    #[error(transparent)]
    Daemon(#[from] crate::live::daemon::DaemonError),
    #[error(transparent)]
    Web(#[from] crate::web::WebError),
    #[error(transparent)]
    GpsForward(#[from] crate::clients::gps_forward::ForwardError),
    #[error(transparent)]
    Demo(Box<crate::demo::DemoError>),
    #[error(transparent)]
    LiveDemo(#[from] crate::demo_live::LiveDemoError),
    #[error("creating a temporary directory: {0}")]
    TempDir(#[source] std::io::Error),
    #[error("writing the JSON output: {0}")]
    Json(#[from] serde_json::Error),
    #[error("writing to stdout: {0}")]
    Stdout(#[source] std::io::Error),
    #[error("tokio runtime: {0}")]
    Runtime(#[source] std::io::Error),
}

// The replay's errors carry the files' paths and times: boxed, so that every command's
// Result stays small.
impl From<crate::replay::ReplayError> for CliError {
    fn from(e: crate::replay::ReplayError) -> Self {
        CliError::Replay(Box::new(e))
    }
}

impl From<crate::demo::DemoError> for CliError {
    fn from(e: crate::demo::DemoError) -> Self {
        CliError::Demo(Box::new(e))
    }
}

/// The config at `path`, or the built-in default (config/default.toml).
pub fn load_config(path: Option<&Path>) -> Result<Config, CliError> {
    Ok(match path {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    })
}

/// The scenario at `path`, or the built-in default (config/scenarios/default.toml); the
/// names `default` and `traffic` (ships of opportunity, config/scenarios/traffic.toml)
/// are the built-in ones where no such file exists.
pub fn load_scenario(path: Option<&Path>) -> Result<Scenario, CliError> {
    Ok(match path {
        Some(p) if !p.exists() && p == Path::new("traffic") => {
            Scenario::from_toml_str(crate::simulate::TRAFFIC_SCENARIO_TOML, "built-in traffic")?
        }
        Some(p) if !p.exists() && p == Path::new("default") => Scenario::default(),
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    })
}

/// Log lines on stderr, filtered by `filter` unless RUST_LOG is set; one JSON object a
/// line with `json`. Colours only on a terminal.
pub fn init_tracing(filter: &str, json: bool) -> Result<(), CliError> {
    let log_error = |message: String| CliError::Log {
        filter: filter.to_string(),
        message,
    };
    let env_filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .or_else(|_| tracing_subscriber::EnvFilter::try_new(filter))
        .map_err(|e| log_error(e.to_string()))?;
    let builder = tracing_subscriber::fmt()
        .with_env_filter(env_filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal());
    let started = if json {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
    started.map_err(|e| log_error(e.to_string()))
}

/// Writes `text` to stdout; a reader that went away (`| head`) is not an error.
pub(crate) fn print_stdout(text: &str) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(CliError::Stdout(e)),
        _ => Ok(()),
    }
}

/// Writes one line to stderr. A stderr that cannot take it (closed, a full disk) leaves
/// nowhere to say so: the line is dropped, never a panic (`eprintln!` panics there).
pub fn print_stderr(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{text}").and_then(|()| err.flush());
}

/// `print_stderr` with `format!` arguments: the commands' notes on stderr.
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {
        $crate::cli::print_stderr(&format!($($arg)*))
    };
}

/// Blocks until SIGINT or SIGTERM (`demo --hold`).
pub(crate) fn wait_for_interrupt() -> Result<(), CliError> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(CliError::Runtime)?;
    runtime.block_on(async {
        #[cfg(unix)]
        if let Ok(mut term) =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        {
            tokio::select! {
                _ = term.recv() => {}
                _ = tokio::signal::ctrl_c() => {}
            }
            return;
        }
        let _ = tokio::signal::ctrl_c().await;
    });
    Ok(())
}

/// Prints `value` as exactly one JSON object on one line of stdout (`--json`).
pub(crate) fn print_json<T: serde::Serialize>(value: &T) -> Result<(), CliError> {
    let mut text = serde_json::to_string(value)?;
    text.push('\n');
    print_stdout(&text)
}
