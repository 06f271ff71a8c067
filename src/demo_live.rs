//! The demo as the live pipeline: the daemon (`sonorient run`) on its own thread, the
//! acquisition and GPS player (`simulate --live`) feeding it over iceoryx2 faster than real
//! time, and the daemon's final estimate beside the truth. Services get a root of their
//! own, so a demo never meets a running daemon.

use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::clients::player::{self, PlayError, PlayOptions, PlayReport};
use crate::config::Config;
use crate::config::Frequencies;
use crate::live::daemon::{self, DaemonError, DaemonOptions, DaemonReport};
use crate::live::ingest::Shared;
use crate::orientation::Estimate;
use crate::simulate::{Scenario, Truth};
use crate::traffic::TrafficEstimate;

/// How long the daemon may take to open its services, and to work through what the
/// player sent, before the demo gives up.
const READY_TIMEOUT: Duration = Duration::from_secs(20);
const DRAIN_TIMEOUT: Duration = Duration::from_secs(60);

#[derive(Debug, thiserror::Error)]
pub enum LiveDemoError {
    #[error("the daemon: {0}")]
    Daemon(#[from] DaemonError),
    #[error("the player: {0}")]
    Play(#[from] PlayError),
    #[error("the daemon {0}")]
    Stalled(String),
    #[error("the live page: {0}")]
    Web(#[from] crate::web::WebError),
}

pub struct LiveDemoReport {
    /// The live page's server, still serving the finished run (None when not asked for).
    pub web: Option<crate::web::WebServer>,
    pub truth: Truth,
    pub play: PlayReport,
    pub daemon: DaemonReport,
    /// The estimate of the configured tonals, or (a scenario of ships of opportunity)
    /// the traffic estimate: one of the two.
    pub estimate: Option<Estimate>,
    pub traffic: Option<TrafficEstimate>,
    pub speed: f64,
}

/// Runs the live pipeline on `scenario` at `speed` times real time; the daemon's journal
/// goes under `dir`. A scenario with `[[ais_ships]]` runs the daemon in traffic mode
/// (lines found, not configured; AIS over UDP on a free loopback port). With `web`, the live page is served on that address (on any free
/// port when it is taken) from before the first frame; `on_web` gets the address.
pub fn run(
    config: &Config,
    scenario: &Scenario,
    dir: &Path,
    speed: f64,
    web: Option<std::net::SocketAddr>,
    on_web: &mut dyn FnMut(std::net::SocketAddr),
    progress: &mut dyn FnMut(u64, u64),
) -> Result<LiveDemoReport, LiveDemoError> {
    let mut config = config.clone();
    config.live.service_root = format!("sonorient-demo-{}", std::process::id());
    config.live.state_dir = dir.join("state");
    let traffic = !scenario.ais_ships.is_empty();
    if traffic {
        config.bearing.frequencies_hz = Frequencies::Auto;
        config.ais.udp_listen = "127.0.0.1:0".into();
    }
    let shared = Arc::new(Shared::default());
    let daemon_config = config.clone();
    let daemon_shared = Arc::clone(&shared);
    let daemon = std::thread::Builder::new()
        .name("sonorient-daemon".into())
        .spawn(move || {
            daemon::run_with(
                &daemon_config,
                &DaemonOptions { reset: true },
                daemon_shared,
            )
        })
        .map_err(|e| LiveDemoError::Stalled(format!("thread did not start: {e}")))?;
    let stop_and_join =
        |shared: &Shared, daemon: std::thread::JoinHandle<Result<DaemonReport, DaemonError>>| {
            shared.stop.store(true, Ordering::Relaxed);
            match daemon.join() {
                Ok(result) => result.map_err(LiveDemoError::from),
                Err(_) => Err(LiveDemoError::Stalled("thread panicked".into())),
            }
        };

    // The daemon creates the services with its burst buffers: it must be first.
    let started = Instant::now();
    while !shared.ready.load(Ordering::Relaxed) {
        if daemon.is_finished() || started.elapsed() > READY_TIMEOUT {
            return Err(stop_and_join(&shared, daemon)
                .err()
                .unwrap_or_else(|| LiveDemoError::Stalled("did not open its services".into())));
        }
        std::thread::sleep(Duration::from_millis(10));
    }

    let web = match web {
        Some(address) => {
            let server = crate::web::start(&config, address).or_else(|e| match e {
                crate::web::WebError::Listen { .. } => {
                    crate::web::start(&config, ([127, 0, 0, 1], 0).into())
                }
                other => Err(other),
            });
            match server {
                Ok(server) => {
                    on_web(server.address);
                    Some(server)
                }
                Err(e) => {
                    let _ = stop_and_join(&shared, daemon);
                    return Err(e.into());
                }
            }
        }
        None => None,
    };

    let ais_to = shared.ais_address.lock().ok().and_then(|a| *a);
    let options = PlayOptions {
        speed,
        ais_to,
        ..PlayOptions::default()
    };
    let play = match player::play_with_progress(&config, scenario, &options, progress) {
        Ok(p) => p,
        Err(e) => {
            let _ = stop_and_join(&shared, daemon);
            return Err(e.into());
        }
    };

    // Wait until every frame and fix sent has been taken (accepted or rejected).
    let started = Instant::now();
    loop {
        let s = shared.status.lock().map(|s| *s).unwrap_or_default();
        let frames_taken = s.frames
            + s.frames_rejected_channels
            + s.frames_rejected_sample_rate
            + s.frames_rejected_non_finite
            + s.frames_rejected_empty
            + s.frames_rejected_malformed;
        let fixes_taken = s.fixes
            + s.fixes_rejected_quality
            + s.fixes_rejected_range
            + s.fixes_rejected_backwards
            + s.fixes_rejected_speed
            + s.fixes_rejected_malformed;
        if frames_taken >= play.frames && fixes_taken >= play.fixes {
            break;
        }
        if daemon.is_finished() || started.elapsed() > DRAIN_TIMEOUT {
            let report = stop_and_join(&shared, daemon);
            return Err(report.err().unwrap_or_else(|| {
                LiveDemoError::Stalled(format!(
                    "took {frames_taken} of {} frames and {fixes_taken} of {} fixes",
                    play.frames, play.fixes
                ))
            }));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // The status is copied after the estimate in each ingest round: one more round.
    std::thread::sleep(Duration::from_millis(120));
    let estimate = shared.estimate.lock().ok().and_then(|e| e.clone());
    let daemon = stop_and_join(&shared, daemon)?;
    // The traffic estimate after the stop: its fits ended into passes, the last one made.
    let traffic = shared.traffic.lock().ok().and_then(|e| e.clone());
    if estimate.is_none() && traffic.is_none() {
        return Err(LiveDemoError::Stalled(format!(
            "made no estimate ({} inputs)",
            daemon.pairs
        )));
    }
    Ok(LiveDemoReport {
        web,
        truth: play.truth.clone(),
        play,
        daemon,
        estimate,
        traffic,
        speed,
    })
}
