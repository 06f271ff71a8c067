//! The iceoryx2 source: subscribers on `{root}/frames` and `{root}/gps`, woken by a
//! WaitSet (both event listeners plus a 50 ms interval, never a busy loop), and the
//! receive loop ([`receive`]) shared by the daemon (`live::ingest`) and the recorder, so
//! both see the inputs in the same order: fixes drained before every frame. Also the
//! iceoryx2 helpers both sides of the daemon use (service names, create-or-open, logs)
//! and the wait for a stop signal.

use std::fmt::Debug;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;

use crate::base::events;
use crate::config::Config;
use crate::pipeline::Throttle;
use crate::wire::{SonorientFrameHeader, SonorientGpsFix};

/// The WaitSet's interval: a publisher that never notifies is still read this often.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);
/// How often iceoryx2's dead-node cleanup runs (a publisher killed with -9).
pub const CLEANUP_EVERY: Duration = Duration::from_secs(3);

#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("iceoryx2 service name `{name}`: {detail}")]
    Name { name: String, detail: String },
    #[error("iceoryx2 service `{name}`: cannot {action}: {detail}")]
    Service {
        name: String,
        action: &'static str,
        detail: String,
    },
    #[error("iceoryx2 node: {0}")]
    Node(String),
}

/// iceoryx2 logs on its own to stderr (which would break `--log-format json`, and its
/// notices such as "no config file loaded" are not the user's business): only its errors,
/// unless IOX2_LOG_LEVEL asks for more. Called by every command that opens a node.
pub fn quiet_iceoryx2_logs() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}

pub fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::Name {
        name: name.to_string(),
        detail: format!("{e:?}"),
    })
}

/// Creates a service with the daemon's sizing, or opens the existing one asking for nothing
/// beyond the types: iceoryx2 treats creation settings as minimum requirements on open, so
/// an `open_or_create` with them would refuse a service someone else created with the
/// defaults. Retries briefly while another process is half-way through creating it.
pub fn create_or_open<T, CreateError: Debug, OpenError: Debug>(
    name: &str,
    create: impl Fn() -> Result<T, CreateError>,
    open: impl Fn() -> Result<T, OpenError>,
) -> Result<T, IpcError> {
    let mut last = String::new();
    for _ in 0..50 {
        let created = match create() {
            Ok(factory) => return Ok(factory),
            Err(e) => e,
        };
        match open() {
            Ok(factory) => return Ok(factory),
            Err(opened) => last = format!("create: {created:?}, open: {opened:?}"),
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(IpcError::Service {
        name: name.to_string(),
        action: "create or open it",
        detail: last,
    })
}

#[derive(Debug, thiserror::Error)]
pub enum ReceiveError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("iceoryx2 {what}: {detail}")]
    Runtime { what: &'static str, detail: String },
}

fn runtime(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> ReceiveError {
    move |e| ReceiveError::Runtime {
        what,
        detail: format!("{e:?}"),
    }
}

/// Where the receive loop hands each input: the daemon's pipeline, or the recorder.
pub trait Inputs {
    fn fix(&mut self, fix: &SonorientGpsFix);
    /// A frame borrowed from its sample; `publisher` is iceoryx2's id of the sender.
    fn frame(&mut self, header: &SonorientFrameHeader, payload: &[f32], publisher: u128);
    /// After every wake-up and the drain that followed.
    fn round(&mut self) {}
}

/// What the receive loop did besides handing over inputs.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReceiveReport {
    pub dead_nodes_cleaned: u64,
    /// Frames taken after the stop request (the queue's last frames, see [`receive`]).
    pub drained_at_stop: u64,
}

/// The receive loop, on the calling thread until `stop` is set: fixes are drained before
/// every frame (a fix ahead of its bearings waits for them, while bearings far ahead of
/// their fixes, a burst of frames drained at once, would leave the pairing's buffer
/// before their fixes arrive). A stop request ends the round at once, even while a
/// publisher floods; then up to `drain_at_stop` frames still queued are taken in the
/// same order (0 for the daemon, which stops at once; the recorder keeps what arrived).
pub fn receive(
    config: &Config,
    ports: &Ports,
    stop: &AtomicBool,
    drain_at_stop: usize,
    inputs: &mut dyn Inputs,
) -> Result<ReceiveReport, ReceiveError> {
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| runtime("waitset")(&e))?;
    let frame_guard = waitset
        .attach_notification(&ports.frame_listener)
        .map_err(|e| runtime("waitset attach")(&e))?;
    let fix_guard = waitset
        .attach_notification(&ports.fix_listener)
        .map_err(|e| runtime("waitset attach")(&e))?;
    let _tick = waitset
        .attach_interval(POLL_INTERVAL)
        .map_err(|e| runtime("waitset attach")(&e))?;

    let deadline = Duration::from_secs_f64(config.live.frame_deadline_s);
    let mut last_frame = Instant::now();
    let mut silent = false;
    let mut last_cleanup = Instant::now();
    let mut report = ReceiveReport::default();
    let mut warning = Throttle::default();
    let mut cleanup_failures = 0;
    while !stop.load(Ordering::Relaxed) {
        waitset
            .wait_and_process_once(|id| {
                // Consume the notifications, or the WaitSet would wake at once again.
                if id.has_event_from(&frame_guard) {
                    let _ = ports.frame_listener.try_wait(|_| {});
                }
                if id.has_event_from(&fix_guard) {
                    let _ = ports.fix_listener.try_wait(|_| {});
                }
                CallbackProgression::Continue
            })
            .map_err(|e| runtime("waitset wait")(&e))?;

        let frames = drain(ports, inputs, &mut warning, usize::MAX, Some(stop));
        let now = Instant::now();
        if frames > 0 {
            last_frame = now;
            if silent {
                silent = false;
                tracing::info!(event = events::ACQUISITION_RESUMED, "frames arrive again");
            }
        } else if !silent && now.duration_since(last_frame) >= deadline {
            silent = true;
            tracing::warn!(
                event = events::ACQUISITION_SILENT,
                deadline_s = config.live.frame_deadline_s,
                "no frame for {:.1} s: acquisition silent",
                now.duration_since(last_frame).as_secs_f64()
            );
        }
        if now.duration_since(last_cleanup) >= CLEANUP_EVERY {
            last_cleanup = now;
            let state = ports.node.try_cleanup_dead_nodes();
            report.dead_nodes_cleaned += state.cleanups;
            log_cleanup(state, &mut cleanup_failures);
        }
        inputs.round();
    }
    if drain_at_stop > 0 {
        report.drained_at_stop = drain(ports, inputs, &mut warning, drain_at_stop, None);
        inputs.round();
    }
    Ok(report)
}

/// Fixes, then one frame, again and again until no frame is left, `max_frames` were
/// taken or `stop` is set; the fixes after the last frame too. Returns the frames taken.
fn drain(
    ports: &Ports,
    inputs: &mut dyn Inputs,
    warning: &mut Throttle,
    max_frames: usize,
    stop: Option<&AtomicBool>,
) -> u64 {
    let mut frames = 0;
    while stop.is_none_or(|s| !s.load(Ordering::Relaxed)) {
        loop {
            match ports.fixes.receive() {
                Ok(Some(sample)) => inputs.fix(sample.payload()),
                Ok(None) => break,
                Err(e) => {
                    if warning.hit(Instant::now()).is_some() {
                        tracing::warn!(event = events::RECEIVE_FAILED, service = "gps", error = ?e);
                    }
                    break;
                }
            }
        }
        if frames as usize >= max_frames {
            break;
        }
        match ports.frames.receive() {
            Ok(Some(sample)) => {
                frames += 1;
                inputs.frame(
                    sample.user_header(),
                    sample.payload(),
                    sample.origin().value(),
                );
            }
            Ok(None) => break,
            Err(e) => {
                if warning.hit(Instant::now()).is_some() {
                    tracing::warn!(event = events::RECEIVE_FAILED, service = "frames", error = ?e);
                }
                break;
            }
        }
    }
    frames
}

/// Opens the input ports and tells `ready` (and `ready_flag`) that they exist, or why
/// they could not be made: the start of the daemon's and the recorder's receive threads.
pub fn open_ports(
    config: &Config,
    ready_flag: &AtomicBool,
    ready: &std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<Ports, ReceiveError> {
    match Ports::open(config) {
        Ok(p) => {
            let _ = ready.send(Ok(()));
            ready_flag.store(true, Ordering::Relaxed);
            tracing::info!(
                event = events::LISTENING,
                frames = %config.live.service("frames"),
                gps = %config.live.service("gps"),
                "input services open"
            );
            Ok(p)
        }
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            Err(e)
        }
    }
}

/// SIGINT and SIGTERM handlers, installed first thing by the daemon and the recorder
/// (inside their tokio runtime, before the journal, the recording or iceoryx2 are opened)
/// so that a signal at any moment of the start stops them cleanly instead of killing them
/// with the default disposition (issue 11 item 4). A signal that arrives before
/// [`wait_for_stop`] runs is kept and ends the wait at once.
pub struct StopSignals {
    handlers: Option<(tokio::signal::unix::Signal, tokio::signal::unix::Signal)>,
    /// A signal caught by [`catch_stop_signals_early`] before the handlers were installed.
    early: Option<String>,
}

/// The signal number [`catch_stop_signals_early`] caught (0: none yet).
static EARLY_STOP: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

/// Catches SIGTERM and SIGINT from the first line of `main` (the daemon and the recorder
/// only) until [`StopSignals::install`] takes over: the command line, the tracing, the
/// config and the runtime come before the handlers, and on a loaded machine they took
/// more than 5 ms, in which a SIGTERM killed the daemon with the default disposition.
/// The caught signal is kept and stops the run cleanly once it is up.
pub fn catch_stop_signals_early() {
    for signal in [libc_signal::SIGTERM, libc_signal::SIGINT] {
        // SAFETY: the action only stores to an atomic, which is async-signal-safe.
        let registered = unsafe {
            signal_hook_registry::register(signal, move || {
                let _ =
                    EARLY_STOP.compare_exchange(0, signal, Ordering::Relaxed, Ordering::Relaxed);
            })
        };
        if let Err(error) = registered {
            // Tracing is not up yet; the later handlers still cover the run.
            eprintln!("sonorient: cannot catch signal {signal} early: {error}");
        }
    }
}

/// The two signal numbers (POSIX), without a crate for them.
mod libc_signal {
    pub const SIGINT: i32 = 2;
    pub const SIGTERM: i32 = 15;
}

impl StopSignals {
    /// Installs the handlers; call within the runtime's context (`Runtime::enter`).
    pub fn install() -> StopSignals {
        use tokio::signal::unix::{signal, SignalKind};
        let handlers = match (
            signal(SignalKind::terminate()),
            signal(SignalKind::interrupt()),
        ) {
            (Ok(term), Ok(int)) => Some((term, int)),
            (term, int) => {
                tracing::error!(
                    event = events::SIGNALS_UNAVAILABLE,
                    error = ?term.err().or(int.err()),
                    "cannot install signal handlers"
                );
                None
            }
        };
        // After the handlers: a signal from here on is in their streams as well.
        let early = match EARLY_STOP.load(Ordering::Relaxed) {
            libc_signal::SIGTERM => Some("SIGTERM".to_string()),
            libc_signal::SIGINT => Some("SIGINT".to_string()),
            _ => None,
        };
        StopSignals { handlers, early }
    }
}

/// Logs a dead-node cleanup (issue 11 item 16): what was removed at info; what could not
/// be at warn, with why and what to do, once per change of the failed count
/// (`last_failed`, kept by the caller: the cleanup runs every [`CLEANUP_EVERY`]).
pub fn log_cleanup(state: iceoryx2::node::CleanupState, last_failed: &mut u64) {
    if state.cleanups > 0 {
        tracing::info!(
            event = events::DEAD_NODES_CLEANED,
            cleaned = state.cleanups,
            "removed the resources of {} dead iceoryx2 node(s) (a killed process)",
            state.cleanups
        );
    }
    if state.failed_cleanups > 0 && state.failed_cleanups != *last_failed {
        tracing::warn!(
            event = events::DEAD_NODES_CLEANUP_FAILED,
            failed = state.failed_cleanups,
            "could not remove the resources of {} dead iceoryx2 node(s): their files belong \
             to another user (no permission) or another process was removing them; they \
             hold no data of this run and the services work on, but the ports they held stay \
             counted against the service limits: run the daemon as the user that ran the \
             dead process, or, with no iceoryx2 process running, remove the dead nodes' files \
             (under /tmp/iceoryx2 by default)",
            state.failed_cleanups
        );
    }
    *last_failed = state.failed_cleanups;
}

/// How the wait for a receive thread's ports ended.
#[derive(Debug)]
pub enum StartWait {
    /// The thread's report: its ports are open, or why not.
    Ready(Result<(), String>),
    /// The thread ended without a word.
    ThreadGone,
    /// A signal came first, and the ports were still not open [`STOP_GRACE`] after it
    /// (iceoryx2 waits on a service that a process killed while making it left half made).
    Stopped(String),
}

/// How long a stop during the start waits for the ports before giving up on them.
pub const STOP_GRACE: Duration = Duration::from_secs(3);

impl StopSignals {
    /// The next SIGTERM or SIGINT (never, without handlers).
    pub async fn recv(&mut self) -> String {
        if let Some(signal) = self.early.take() {
            return signal;
        }
        match &mut self.handlers {
            Some((term, int)) => tokio::select! {
                biased;
                _ = term.recv() => "SIGTERM".into(),
                _ = int.recv() => "SIGINT".into(),
            },
            None => std::future::pending().await,
        }
    }

    /// Waits for the receive thread's `ready` while watching the signals. A signal sets
    /// `stop` and is kept in `stopped_by`; the ports then get [`STOP_GRACE`] to open (the
    /// run then stops at once, cleanly) before the wait gives up.
    pub fn wait_ready(
        &mut self,
        runtime: &tokio::runtime::Runtime,
        ready: &std::sync::mpsc::Receiver<Result<(), String>>,
        stop: &AtomicBool,
        stopped_by: &mut Option<String>,
    ) -> StartWait {
        use std::sync::mpsc::TryRecvError;
        runtime.block_on(async {
            let mut deadline: Option<Instant> = None;
            loop {
                match ready.try_recv() {
                    Ok(r) => return StartWait::Ready(r),
                    Err(TryRecvError::Disconnected) => return StartWait::ThreadGone,
                    Err(TryRecvError::Empty) => {}
                }
                if let (Some(d), Some(signal)) = (deadline, stopped_by.as_ref()) {
                    if Instant::now() >= d {
                        return StartWait::Stopped(signal.clone());
                    }
                }
                let tick = tokio::time::sleep(Duration::from_millis(5));
                if stopped_by.is_some() {
                    tick.await;
                    continue;
                }
                tokio::select! {
                    signal = self.recv() => {
                        stop.store(true, Ordering::Relaxed);
                        *stopped_by = Some(signal);
                        deadline = Some(Instant::now() + STOP_GRACE);
                    }
                    _ = tick => {}
                }
            }
        })
    }
}

/// SIGINT, SIGTERM, or the ingest thread ending by itself (an error it returns); a signal
/// already taken during the start (`stopped_by`) ends it at once.
pub async fn wait_for_stop(
    mut signals: StopSignals,
    stopped_by: Option<String>,
    done: tokio::sync::oneshot::Receiver<()>,
    stop: &AtomicBool,
) -> String {
    if let Some(signal) = stopped_by {
        return signal;
    }
    let requested = async {
        while !stop.load(Ordering::Relaxed) {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    };
    tokio::select! {
        biased;
        signal = signals.recv() => signal,
        _ = done => "ingest end".into(),
        _ = requested => "stop request".into(),
    }
}

type Sub<P, H> = iceoryx2::port::subscriber::Subscriber<ipc::Service, P, H>;

/// The input ports (all `ipc`: they live and die on the thread that opened them).
pub struct Ports {
    frames: Sub<[f32], SonorientFrameHeader>,
    fixes: Sub<SonorientGpsFix, ()>,
    frame_listener: iceoryx2::port::listener::Listener<ipc::Service>,
    fix_listener: iceoryx2::port::listener::Listener<ipc::Service>,
    // Last: ports are dropped before their node.
    node: iceoryx2::node::Node<ipc::Service>,
}

fn listener(
    node: &iceoryx2::node::Node<ipc::Service>,
    name: &str,
) -> Result<iceoryx2::port::listener::Listener<ipc::Service>, IpcError> {
    let sn = service_name(name)?;
    let fail = |action: &'static str| {
        move |e: &dyn std::fmt::Debug| IpcError::Service {
            name: name.to_string(),
            action,
            detail: format!("{e:?}"),
        }
    };
    let event = node
        .service_builder(&sn)
        .event()
        .open_or_create()
        .map_err(|e| fail("open its event service")(&e))?;
    event
        .listener_builder()
        .create()
        .map_err(|e| fail("create a listener")(&e))
}

impl Ports {
    /// Subscribes to `{root}/frames` and `{root}/gps`, creating them sized for bursts
    /// (`live.frame_buffer`, `live.fix_buffer`) or opening them with the types only.
    pub fn open(config: &Config) -> Result<Ports, ReceiveError> {
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Node(format!("{e:?}")))?;
        // A daemon killed before still holds ports in the services: free them first.
        log_cleanup(node.try_cleanup_dead_nodes(), &mut 0);
        let live = &config.live;
        let frames_name = live.service("frames");
        let gps_name = live.service("gps");
        let sn = service_name(&frames_name)?;
        let frames_factory = create_or_open(
            &frames_name,
            || {
                node.service_builder(&sn)
                    .publish_subscribe::<[f32]>()
                    .user_header::<SonorientFrameHeader>()
                    .subscriber_max_buffer_size(live.frame_buffer)
                    // Each admitted subscriber reserves frame_buffer frames in every
                    // publisher's segment (deploy/README.md): the daemon and one more.
                    .max_subscribers(2)
                    .create()
            },
            || {
                node.service_builder(&sn)
                    .publish_subscribe::<[f32]>()
                    .user_header::<SonorientFrameHeader>()
                    .open()
            },
        )?;
        let sn = service_name(&gps_name)?;
        let gps_factory = create_or_open(
            &gps_name,
            || {
                node.service_builder(&sn)
                    .publish_subscribe::<SonorientGpsFix>()
                    .subscriber_max_buffer_size(live.fix_buffer)
                    // Fixes are small: room for the daemon, a recorder, `sonorient web`.
                    .max_subscribers(crate::live::publish::CLIENT_SUBSCRIBERS)
                    // Forwarders of two ships, the player, one restarted after a kill.
                    .max_publishers(4)
                    .create()
            },
            || {
                node.service_builder(&sn)
                    .publish_subscribe::<SonorientGpsFix>()
                    .open()
            },
        )?;
        let sub_fail = |name: &str, e: &dyn std::fmt::Debug| IpcError::Service {
            name: name.to_string(),
            action: "create a subscriber",
            detail: format!("{e:?}"),
        };
        let frames = frames_factory
            .subscriber_builder()
            .create()
            .map_err(|e| sub_fail(&frames_name, &e))?;
        let fixes = gps_factory
            .subscriber_builder()
            .create()
            .map_err(|e| sub_fail(&gps_name, &e))?;
        tracing::info!(
            event = events::INGEST_READY,
            frames = %frames_name,
            frame_buffer = frames_factory.static_config().subscriber_max_buffer_size(),
            gps = %gps_name,
            fix_buffer = gps_factory.static_config().subscriber_max_buffer_size(),
            "subscribed"
        );
        Ok(Ports {
            frame_listener: listener(&node, &frames_name)?,
            fix_listener: listener(&node, &gps_name)?,
            frames,
            fixes,
            node,
        })
    }
}

#[cfg(test)]
mod cleanup_log_tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Captured(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Captured {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// Issue 11 item 16: "cleaned=0 failed=2" at info said nothing of what failed or what
    /// to do. A failed cleanup is now a warning with its cause and remedy, once per change
    /// of the count (the cleanup runs every 3 s); successes stay at info.
    #[test]
    fn a_failed_cleanup_is_a_warning_that_says_what_to_do_once() {
        let captured = Captured::default();
        let writer = captured.clone();
        let subscriber = tracing_subscriber::fmt()
            .with_writer(move || writer.clone())
            .with_ansi(false)
            .finish();
        tracing::subscriber::with_default(subscriber, || {
            let mut last = 0;
            let failed = iceoryx2::node::CleanupState {
                cleanups: 0,
                failed_cleanups: 2,
            };
            log_cleanup(failed, &mut last);
            log_cleanup(failed, &mut last);
            log_cleanup(
                iceoryx2::node::CleanupState {
                    cleanups: 1,
                    failed_cleanups: 0,
                },
                &mut last,
            );
        });
        let text = String::from_utf8(captured.0.lock().unwrap().clone()).unwrap();
        let warnings: Vec<&str> = text.lines().filter(|l| l.contains("WARN")).collect();
        assert_eq!(warnings.len(), 1, "{text}");
        assert!(
            warnings[0].contains(events::DEAD_NODES_CLEANUP_FAILED)
                && warnings[0].contains("could not remove the resources of 2 dead iceoryx2")
                && warnings[0].contains("another user")
                && warnings[0].contains("run the daemon as the user"),
            "{text}"
        );
        assert!(
            text.lines()
                .any(|l| l.contains("INFO") && l.contains("removed the resources of 1 dead")),
            "{text}"
        );
    }
}
