//! `sonorient run`: the live daemon. The journal is opened and the run reloaded first (so
//! that a config mismatch stops it before anything starts); then the ingest thread (the
//! iceoryx2 source feeding the pipeline, see `ingest`) and a tokio runtime carrying the
//! signals, the publishing of bearings and estimates, and the status once a second.
//!
//! Threads: iceoryx2 `ipc` ports are not `Send`, so the inputs live on their own thread
//! for good; the outputs are `ipc_threadsafe` ports owned by one tokio task, fed by a
//! bounded channel from the ingest thread (it blocks when publishing falls behind, so
//! nothing is dropped between the two).

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::Serialize;

use super::ingest::{self, Engine, IngestError, Output, Shared};
use super::journal::{Journal, JournalError};
use super::latency::{LatencySummary, LatencyWindow};
use super::publish::{IpcError, Outputs};
use crate::base::events;
use crate::config::Config;
use crate::orientation::OrientationError;
use crate::pipeline::{Pipeline, PipelineOptions};
use crate::sources::iceoryx2::{wait_for_stop, StartWait, StopSignals, STOP_GRACE};
use crate::traffic::TrafficDriver;
use crate::wire::SonorientStatus;

/// Outputs queued between the ingest thread and the publishing task.
const OUTPUT_QUEUE: usize = 4096;
/// Status period.
pub const STATUS_EVERY: Duration = Duration::from_secs(1);

#[derive(Debug, Clone, Default)]
pub struct DaemonOptions {
    /// Start a fresh calibration run (the old journal is renamed, not deleted).
    pub reset: bool,
}

/// How the run ended.
#[derive(Debug, Clone, Serialize)]
pub struct DaemonReport {
    pub journal: PathBuf,
    /// Records reloaded from the journal at start (pairs, or in traffic mode passes and
    /// published estimates).
    pub pairs_reloaded: u64,
    /// Pairs at the end, reloaded ones included.
    pub pairs: u64,
    pub frames: u64,
    pub fixes: u64,
    pub bearings: u64,
    pub stream_restarts: u64,
    pub sequence_gaps: u64,
    pub dead_nodes_cleaned: u64,
    /// Frame arrival to bearing published over the last bearings (as in the status).
    pub latency_median_us: f64,
    pub latency_p99_us: f64,
    pub latency_bearings: u64,
    /// The signal that stopped the daemon.
    pub stopped_by: String,
}

#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error(transparent)]
    Journal(#[from] JournalError),
    #[error(transparent)]
    Orientation(#[from] OrientationError),
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error(transparent)]
    Ingest(#[from] IngestError),
    #[error(transparent)]
    ServiceLock(#[from] super::service_lock::ServiceLockError),
    #[error("ingest thread: {0}")]
    Thread(String),
    #[error("tokio runtime: {0}")]
    Runtime(std::io::Error),
    #[error(
        "stopped by {signal} while the input services were still being opened ({}s after \
         the signal): iceoryx2 waits on a service that a process killed while making it \
         left half made; `iox2 service list` shows it, and removing its files under \
         /tmp/iceoryx2 (with no sonorient running) frees it",
        STOP_GRACE.as_secs()
    )]
    StoppedDuringStart { signal: String },
}

/// Runs the daemon until SIGINT or SIGTERM; then stops cleanly (journal synced, a last
/// status with state 1) and returns.
pub fn run(config: &Config, options: &DaemonOptions) -> Result<DaemonReport, DaemonError> {
    run_with(config, options, Arc::new(Shared::default()))
}

/// As [`run`], also stopping when `shared.stop` is set, and keeping `shared` current
/// (readiness, status, estimate) for an in-process caller such as the demo.
pub fn run_with(
    config: &Config,
    options: &DaemonOptions,
    shared: Arc<Shared>,
) -> Result<DaemonReport, DaemonError> {
    // The signal handlers first (issue 11 item 4): a SIGTERM while the journal is read or
    // iceoryx2 opened is kept and stops the daemon cleanly once it is up.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(DaemonError::Runtime)?;
    let mut signals = {
        let _context = runtime.enter();
        StopSignals::install()
    };
    crate::live::publish::quiet_iceoryx2_logs();
    // One daemon per service root, before anything of the run is touched (issue 11 item 12).
    let _service_lock = super::service_lock::acquire(&config.live.service_root)?;
    let (journal, load) = Journal::open(&config.live.state_dir, config, options.reset)?;
    let journal_path = journal.path().to_path_buf();
    let pairs_reloaded = load.records.len() as u64;
    // Lines found, not configured: calibration from ships of opportunity (issue 15).
    let traffic = config.bearing.frequencies_hz.is_auto();
    let engine = if traffic {
        let driver = TrafficDriver::resume(config, &load.records)?;
        Engine::Traffic(Box::new(driver))
    } else {
        let options = PipelineOptions {
            journal: true,
            ..Default::default()
        };
        Engine::Tonal(Pipeline::resume(config, options, &load.records)?)
    };
    tracing::info!(
        event = events::RUN_START,
        journal = %journal_path.display(),
        pairs_reloaded,
        service_root = %config.live.service_root,
        mode = if traffic { "traffic" } else { "tonals" },
        ais_udp_listen = %config.ais.udp_listen,
        "calibration run {}",
        if pairs_reloaded > 0 { "continues" } else { "starts" }
    );

    let outputs = Outputs::open(&config.live, traffic)?;

    // The first status already carries the reloaded run.
    if let Ok(mut s) = shared.status.lock() {
        *s = super::publish::status_of(&engine.counts());
    }
    let (tx, rx) = tokio::sync::mpsc::channel::<(Output, Instant)>(OUTPUT_QUEUE);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (done_tx, done_rx) = tokio::sync::oneshot::channel();
    let thread_config = config.clone();
    let thread_shared = Arc::clone(&shared);
    let ingest_thread = std::thread::Builder::new()
        .name("sonorient-ingest".into())
        .spawn(move || {
            let mut send = |o: Output, arrived: Instant| {
                // The publishing task is gone only when stopping: nothing to do.
                let _ = tx.blocking_send((o, arrived));
            };
            let result = ingest::run(
                &thread_config,
                engine,
                journal,
                &thread_shared,
                ready_tx,
                &mut send,
            );
            let _ = done_tx.send(());
            result
        })
        .map_err(|e| DaemonError::Thread(e.to_string()))?;
    let mut stopped_by = None;
    match signals.wait_ready(&runtime, &ready_rx, &shared.stop, &mut stopped_by) {
        StartWait::Ready(Ok(())) | StartWait::ThreadGone => {}
        StartWait::Ready(Err(e)) => {
            return Err(match ingest_thread.join() {
                Ok(Err(error)) => error.into(),
                _ => DaemonError::Thread(e),
            });
        }
        StartWait::Stopped(signal) => {
            // The ingest thread is stuck in iceoryx2: leave it to the process's end.
            runtime.shutdown_background();
            return Err(DaemonError::StoppedDuringStart { signal });
        }
    }

    let (stopped_by, latency) = runtime.block_on(async {
        let publishing = tokio::spawn(publish(outputs, rx, Arc::clone(&shared)));
        let stopped_by = wait_for_stop(signals, stopped_by, done_rx, &shared.stop).await;
        shared.stop.store(true, Ordering::Relaxed);
        // The ingest thread ends within one WaitSet interval and drops its sender; the
        // publishing task then drains the queue and sends the final status.
        let latency = publishing.await.unwrap_or_default();
        (stopped_by, latency)
    });
    let report = ingest_thread
        .join()
        .map_err(|_| DaemonError::Thread("panicked".into()))??;
    let s = report.status;
    tracing::info!(
        event = events::RUN_STOP,
        pairs = s.pairs,
        frames = s.frames,
        fixes = s.fixes,
        stopped_by = %stopped_by,
        "stopped; journal synced"
    );
    Ok(DaemonReport {
        journal: journal_path,
        pairs_reloaded,
        pairs: s.pairs,
        frames: s.frames,
        fixes: s.fixes,
        bearings: s.bearings,
        stream_restarts: s.stream_restarts,
        sequence_gaps: s.sequence_gaps,
        dead_nodes_cleaned: report.dead_nodes_cleaned,
        latency_median_us: latency.median_us,
        latency_p99_us: latency.p99_us,
        latency_bearings: latency.bearings,
        stopped_by,
    })
}

/// The publishing task: outputs as they come, the status every [`STATUS_EVERY`]; returns
/// the latency of the last bearings.
async fn publish(
    mut outputs: Outputs,
    mut rx: tokio::sync::mpsc::Receiver<(Output, Instant)>,
    shared: Arc<Shared>,
) -> LatencySummary {
    let mut tick = tokio::time::interval(STATUS_EVERY);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut rate = FrameRate::default();
    let mut latency = LatencyWindow::default();
    loop {
        tokio::select! {
            output = rx.recv() => match output {
                Some((Output::Bearing(b), arrived)) => {
                    outputs.bearing(b);
                    latency.record(arrived.elapsed());
                }
                Some((Output::Orientation(o), _)) => outputs.orientation(o),
                Some((Output::Detail(d), _)) => outputs.detail(d),
                Some((Output::Traffic(t), _)) => outputs.traffic(*t),
                None => break,
            },
            _ = tick.tick() => {
                let s = status(&shared, &mut rate, &mut latency, 0);
                outputs.status(s);
            }
        }
    }
    outputs.status(status(&shared, &mut rate, &mut latency, 1));
    latency.summary()
}

#[derive(Debug, Default)]
struct FrameRate {
    last: Option<(Instant, u64)>,
}

fn status(
    shared: &Shared,
    rate: &mut FrameRate,
    latency: &mut LatencyWindow,
    state: u32,
) -> SonorientStatus {
    let mut s = shared.status.lock().map(|s| *s).unwrap_or_default();
    let l = latency.summary();
    s.latency_median_us = l.median_us;
    s.latency_p99_us = l.p99_us;
    s.latency_bearings = l.bearings;
    let now = Instant::now();
    s.frame_rate_hz = match rate.last {
        Some((t, frames)) if now > t => {
            s.frames.saturating_sub(frames) as f64 / now.duration_since(t).as_secs_f64()
        }
        _ => 0.0,
    };
    rate.last = Some((now, s.frames));
    s.state = state;
    s.timestamp_ns = chrono::Utc::now().timestamp_nanos_opt().unwrap_or(0);
    s
}
