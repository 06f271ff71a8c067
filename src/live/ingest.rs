//! The ingest thread: iceoryx2 subscribers on `{root}/frames` and `{root}/gps`, woken by
//! a WaitSet (both event listeners plus a 50 ms interval, never a busy loop), feeding the
//! same engine as replay: frames, processed in place from the borrowed sample, into the
//! `BearingProcessor`; fixes, through the `FixFilter` into the local frame, into the
//! `OrientationEstimator`. New pairs go to the journal, bearings and estimates to the
//! publishing task over a channel; the health counters to a shared status snapshot.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;

use super::fix_filter::{FixFilter, FixRejection};
use super::journal::{Journal, JournalError, JournalLoad, JournalRecord};
use super::publish::{create_or_open, service_name, IpcError};
use crate::bearing::{Bearing, BearingProcessor, FrameError};
use crate::config::Config;
use crate::frame::FrameView;
use crate::geo::EnuFrame;
use crate::orientation::{OrientationError, OrientationEstimator};
use crate::wire::{
    SonorientBearing, SonorientFrameHeader, SonorientGpsFix, SonorientOrientation, SonorientStatus,
    LAYOUT_VERSION,
};

/// The WaitSet's interval: a publisher that never notifies is still read this often.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);
/// A repeated warning is logged at most this often (with the count since the last one).
pub const WARN_EVERY: Duration = Duration::from_secs(10);
/// How often iceoryx2's dead-node cleanup runs (a publisher killed with -9).
pub const CLEANUP_EVERY: Duration = Duration::from_secs(3);
/// How often the journal is synced to disk (it is written to the kernel at once).
pub const SYNC_EVERY: Duration = Duration::from_secs(5);

/// What the engine gives the publishing task.
#[derive(Debug, Clone, Copy)]
pub enum Output {
    Bearing(SonorientBearing),
    Orientation(SonorientOrientation),
}

/// Why a frame was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameRejection {
    Channels,
    SampleRate,
    NonFinite,
    Empty,
    /// Header and payload disagree, or an unknown layout_version.
    Malformed,
}

impl FrameRejection {
    fn index(self) -> usize {
        self as usize
    }
    fn name(self) -> &'static str {
        match self {
            FrameRejection::Channels => "channels",
            FrameRejection::SampleRate => "sample_rate",
            FrameRejection::NonFinite => "non_finite",
            FrameRejection::Empty => "empty",
            FrameRejection::Malformed => "malformed",
        }
    }
}

fn fix_index(r: FixRejection) -> usize {
    match r {
        FixRejection::Quality => 0,
        FixRejection::Range => 1,
        FixRejection::Backwards => 2,
        FixRejection::Speed => 3,
        FixRejection::Malformed => 4,
    }
}

/// Logs the first occurrence, then at most every [`WARN_EVERY`] with the count since.
#[derive(Debug, Default, Clone)]
struct Throttle {
    last: Option<Instant>,
    since: u64,
}

impl Throttle {
    /// Some(occurrences since the last log, this one included) when it is time to log.
    fn hit(&mut self, now: Instant) -> Option<u64> {
        self.since += 1;
        if self
            .last
            .is_some_and(|l| now.duration_since(l) < WARN_EVERY)
        {
            return None;
        }
        self.last = Some(now);
        Some(std::mem::take(&mut self.since))
    }
}

/// What a frame's sequence number says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    InOrder,
    /// Frames lost between this and the publisher's previous frame.
    Gap(u64),
    /// A new publisher, or one whose sequence went back (restarted).
    Restart,
}

/// Per-publisher sequence continuity (publishers keyed by iceoryx2's unique id).
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    /// (publisher id, last sequence), the most recent publisher last; a few are kept.
    publishers: VecDeque<(u128, u64)>,
}

impl SequenceTracker {
    const KEPT: usize = 8;

    pub fn observe(&mut self, publisher: u128, sequence: u64) -> SequenceEvent {
        let known = self.publishers.iter().position(|&(p, _)| p == publisher);
        let current = self.publishers.back().map(|&(p, _)| p);
        let event = match known {
            None if current.is_none() => SequenceEvent::InOrder,
            None => SequenceEvent::Restart,
            Some(i) => {
                let last = self.publishers[i].1;
                if current != Some(publisher) || sequence <= last {
                    SequenceEvent::Restart
                } else if sequence - last > 1 {
                    SequenceEvent::Gap(sequence - last - 1)
                } else {
                    SequenceEvent::InOrder
                }
            }
        };
        if let Some(i) = known {
            self.publishers.remove(i);
        }
        self.publishers.push_back((publisher, sequence));
        if self.publishers.len() > Self::KEPT {
            self.publishers.pop_front();
        }
        event
    }
}

/// The header and payload checks the bearing chain does not make.
pub fn check_frame(
    header: &SonorientFrameHeader,
    payload_len: usize,
    channels: usize,
) -> Result<(), FrameRejection> {
    if header.layout_version != LAYOUT_VERSION {
        return Err(FrameRejection::Malformed);
    }
    if payload_len == 0 || header.channels == 0 || header.samples_per_channel == 0 {
        return Err(FrameRejection::Empty);
    }
    let declared = (header.channels as usize).checked_mul(header.samples_per_channel as usize);
    if declared != Some(payload_len) {
        return Err(FrameRejection::Malformed);
    }
    if header.channels as usize != channels {
        return Err(FrameRejection::Channels);
    }
    if !(header.sample_rate_hz.is_finite() && header.sample_rate_hz > 0.0) {
        return Err(FrameRejection::SampleRate);
    }
    Ok(())
}

/// The daemon's engine: the replay chain, its counters and the journal.
pub struct Engine {
    config: Config,
    processor: Option<BearingProcessor>,
    /// The sample rate `processor` was built for.
    stream_rate_hz: f64,
    estimator: OrientationEstimator,
    /// The estimate of the last [`Engine::orientation`].
    latest: Option<crate::orientation::Estimate>,
    fixes: FixFilter,
    journal: Journal,
    sequences: SequenceTracker,
    status: SonorientStatus,
    newest_ns: i64,
    orientation_sequence: u64,
    frame_warnings: [Throttle; 5],
    fix_warnings: [Throttle; 5],
    bearings: Vec<Bearing>,
    journal_failed: bool,
}

impl Engine {
    /// The engine of `config`, continuing the run in `load` (the journal's pairs re-fed to
    /// the estimator in their order).
    pub fn new(
        config: &Config,
        journal: Journal,
        load: &JournalLoad,
    ) -> Result<Engine, OrientationError> {
        let mut estimator = OrientationEstimator::from_config(config)?;
        let mut refused = 0u64;
        for r in &load.records {
            if estimator.add_pair(r.frequency_index, &r.pair).is_err() {
                refused += 1;
            }
        }
        if refused > 0 {
            tracing::warn!(
                event = "journal_pairs_refused",
                refused,
                "journal pairs outside the config were skipped"
            );
        }
        // Pairs formed from here on go to the journal.
        estimator.collect_new_pairs();
        let origin = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
        let status = SonorientStatus {
            layout_version: LAYOUT_VERSION,
            pairs: estimator.pair_count(),
            ..Default::default()
        };
        Ok(Engine {
            config: config.clone(),
            processor: None,
            stream_rate_hz: 0.0,
            estimator,
            latest: None,
            fixes: FixFilter::new(origin, config.live.max_ship_speed_mps),
            journal,
            sequences: SequenceTracker::default(),
            status,
            newest_ns: 0,
            orientation_sequence: 0,
            frame_warnings: Default::default(),
            fix_warnings: Default::default(),
            bearings: Vec::new(),
            journal_failed: false,
        })
    }

    /// The counters (timestamp, state and frame rate are the publisher's to fill).
    pub fn status(&self) -> SonorientStatus {
        self.status
    }

    /// The estimate last published (computed once per refinement, not again here).
    pub fn estimate(&self) -> Option<&crate::orientation::Estimate> {
        self.latest.as_ref()
    }

    /// The current estimate, if any, as published.
    pub fn orientation(&mut self) -> Option<SonorientOrientation> {
        self.estimator.estimate_into(&mut self.latest);
        let e = self.latest.as_ref()?;
        self.orientation_sequence += 1;
        Some(SonorientOrientation::new(
            e,
            self.newest_ns,
            self.orientation_sequence,
        ))
    }

    fn reject_frame(
        &mut self,
        reason: FrameRejection,
        header: &SonorientFrameHeader,
        detail: &str,
    ) {
        let s = &mut self.status;
        match reason {
            FrameRejection::Channels => s.frames_rejected_channels += 1,
            FrameRejection::SampleRate => s.frames_rejected_sample_rate += 1,
            FrameRejection::NonFinite => s.frames_rejected_non_finite += 1,
            FrameRejection::Empty => s.frames_rejected_empty += 1,
            FrameRejection::Malformed => s.frames_rejected_malformed += 1,
        }
        if let Some(count) = self.frame_warnings[reason.index()].hit(Instant::now()) {
            tracing::warn!(
                event = "frame_rejected",
                reason = reason.name(),
                count,
                sequence = header.sequence,
                timestamp_ns = header.timestamp_ns,
                detail,
                "frames rejected ({count} since the last report of this reason)"
            );
        }
    }

    /// One frame, borrowed from its sample; `publisher` identifies the sender.
    pub fn on_frame(
        &mut self,
        header: &SonorientFrameHeader,
        payload: &[f32],
        publisher: u128,
        out: &mut Vec<Output>,
    ) {
        let mut restarted = false;
        match self.sequences.observe(publisher, header.sequence) {
            SequenceEvent::InOrder => {}
            SequenceEvent::Gap(n) => {
                self.status.sequence_gaps += n;
                tracing::debug!(event = "sequence_gap", lost = n, sequence = header.sequence);
            }
            SequenceEvent::Restart => {
                restarted = true;
                self.status.stream_restarts += 1;
                tracing::info!(
                    event = "stream_restart",
                    sequence = header.sequence,
                    "frame stream restarted (new or restarted publisher)"
                );
            }
        }
        if let Err(reason) = check_frame(header, payload.len(), self.config.array.channels) {
            return self.reject_frame(reason, header, "header");
        }
        let fs = header.sample_rate_hz;
        // The first frame sets the sample rate; a new stream may change it.
        let rebuild = match &self.processor {
            None => true,
            Some(_) => restarted && self.stream_rate_hz != fs,
        };
        if rebuild {
            match BearingProcessor::new(&self.config.array, &self.config.bearing, fs) {
                Ok(p) => {
                    tracing::info!(
                        event = "stream_rate",
                        sample_rate_hz = fs,
                        "bearing chain set up"
                    );
                    self.processor = Some(p);
                    self.stream_rate_hz = fs;
                }
                Err(e) => {
                    return self.reject_frame(FrameRejection::SampleRate, header, &e.to_string());
                }
            }
        }
        let Some(processor) = self.processor.as_mut() else {
            return;
        };
        let view = FrameView {
            timestamp_ns: header.timestamp_ns,
            sample_rate_hz: fs,
            channels: header.channels as usize,
            samples_per_channel: header.samples_per_channel as usize,
            samples: payload,
        };
        let discontinuities = processor.stats().discontinuities;
        self.bearings.clear();
        if let Err(e) = processor.process(&view, &mut self.bearings) {
            let reason = match e {
                FrameError::Channels { .. } => FrameRejection::Channels,
                FrameError::SampleRate { .. } => FrameRejection::SampleRate,
                FrameError::NonFinite { .. } => FrameRejection::NonFinite,
                FrameError::Length { .. } => FrameRejection::Malformed,
            };
            return self.reject_frame(reason, header, &e.to_string());
        }
        if processor.stats().discontinuities > discontinuities && !restarted {
            self.status.stream_restarts += 1;
        }
        self.fixes.observe_frame_time(header.timestamp_ns);
        self.status.frames += 1;
        self.status.last_frame_ns = header.timestamp_ns;
        let mut formed = 0;
        let bearings = std::mem::take(&mut self.bearings);
        for b in &bearings {
            let index = self
                .estimator
                .frequencies_hz()
                .iter()
                .position(|&f| f == b.frequency_hz)
                .unwrap_or(0);
            out.push(Output::Bearing(SonorientBearing::new(index as u32, b)));
            self.status.bearings += 1;
            self.newest_ns = self.newest_ns.max(b.timestamp_ns);
            formed += self.estimator.add_bearing(b);
        }
        self.bearings = bearings;
        if formed > 0 {
            self.refined(out);
        }
    }

    /// One GPS fix.
    pub fn on_fix(&mut self, fix: &SonorientGpsFix, out: &mut Vec<Output>) {
        let local = match self.fixes.check(fix) {
            Ok(local) => local,
            Err(reason) => {
                let s = &mut self.status;
                match reason {
                    FixRejection::Quality => s.fixes_rejected_quality += 1,
                    FixRejection::Range => s.fixes_rejected_range += 1,
                    FixRejection::Backwards => s.fixes_rejected_backwards += 1,
                    FixRejection::Speed => s.fixes_rejected_speed += 1,
                    FixRejection::Malformed => s.fixes_rejected_malformed += 1,
                }
                if let Some(count) = self.fix_warnings[fix_index(reason)].hit(Instant::now()) {
                    tracing::warn!(
                        event = "fix_rejected",
                        reason = ?reason,
                        count,
                        timestamp_ns = fix.timestamp_ns,
                        latitude_deg = fix.latitude_deg,
                        longitude_deg = fix.longitude_deg,
                        "GPS fixes rejected ({count} since the last report of this reason)"
                    );
                }
                return;
            }
        };
        self.status.fixes += 1;
        self.status.last_fix_ns = fix.timestamp_ns;
        self.newest_ns = self.newest_ns.max(fix.timestamp_ns);
        if self.estimator.add_fix(local) > 0 {
            self.refined(out);
        }
    }

    /// New pairs: journal them, publish the refined estimate.
    fn refined(&mut self, out: &mut Vec<Output>) {
        for new in self.estimator.drain_new_pairs() {
            self.journal.append(&JournalRecord {
                frequency_index: new.frequency_index,
                lag_index: new.lag_index,
                pair: new.pair,
            });
        }
        self.status.pairs = self.estimator.pair_count();
        // Into the kernel at once: a daemon killed with -9 keeps them.
        self.flush_journal();
        if let Some(o) = self.orientation() {
            out.push(Output::Orientation(o));
        }
    }

    fn flush_journal(&mut self) {
        if let Err(e) = self.journal.flush() {
            if !self.journal_failed {
                tracing::error!(event = "journal_write_failed", error = %e, "pairs are not being journaled");
            }
            self.journal_failed = true;
        }
    }

    /// Writes and syncs the journal.
    pub fn sync_journal(&mut self) -> Result<(), JournalError> {
        self.journal.sync()
    }

    pub fn journal(&self) -> &Journal {
        &self.journal
    }
}

/// Shared between the ingest thread and the tokio side.
#[derive(Debug, Default)]
pub struct Shared {
    pub stop: AtomicBool,
    pub status: Mutex<SonorientStatus>,
    /// Set once the input services are open and the daemon listens.
    pub ready: AtomicBool,
    /// The current estimate, for an in-process caller (the demo).
    pub estimate: Mutex<Option<crate::orientation::Estimate>>,
}

/// What the ingest thread leaves behind.
#[derive(Debug, Clone, Copy)]
pub struct IngestReport {
    pub status: SonorientStatus,
    pub dead_nodes_cleaned: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("iceoryx2 {what}: {detail}")]
    Runtime { what: &'static str, detail: String },
    #[error(transparent)]
    Journal(#[from] JournalError),
}

fn runtime(what: &'static str) -> impl Fn(&dyn std::fmt::Debug) -> IngestError {
    move |e| IngestError::Runtime {
        what,
        detail: format!("{e:?}"),
    }
}

/// Runs the ingest loop on the calling thread until `shared.stop` is set. `ready` is told
/// once the ports exist (or why they could not be made). Outputs go to `send`.
pub fn run(
    config: &Config,
    mut engine: Engine,
    shared: &Shared,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
    send: &mut dyn FnMut(Output),
) -> Result<IngestReport, IngestError> {
    let ports = match Ports::open(config) {
        Ok(p) => {
            let _ = ready.send(Ok(()));
            shared.ready.store(true, Ordering::Relaxed);
            tracing::info!(
                event = "listening",
                frames = %config.live.service("frames"),
                gps = %config.live.service("gps"),
                "input services open"
            );
            p
        }
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return Err(e);
        }
    };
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
    let mut last_sync = Instant::now();
    let mut dead_nodes_cleaned = 0;
    let mut receive_warning = Throttle::default();
    let mut out = Vec::new();
    let mut estimate_pairs = u64::MAX;

    // A continued run has an estimate already: publish it for late subscribers.
    if let Some(o) = engine.orientation() {
        send(Output::Orientation(o));
    }
    while !shared.stop.load(Ordering::Relaxed) {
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

        let mut frames = 0;
        // Fixes first, and again before every frame: a fix ahead of its bearings waits
        // for them, while bearings far ahead of their fixes (a burst of frames drained
        // at once) would leave the pairing's buffer before their fixes arrive. A stop
        // request ends the round at once, even while a publisher floods.
        while !shared.stop.load(Ordering::Relaxed) {
            loop {
                match ports.fixes.receive() {
                    Ok(Some(sample)) => engine.on_fix(sample.payload(), &mut out),
                    Ok(None) => break,
                    Err(e) => {
                        if receive_warning.hit(Instant::now()).is_some() {
                            tracing::warn!(event = "receive_failed", service = "gps", error = ?e);
                        }
                        break;
                    }
                }
            }
            match ports.frames.receive() {
                Ok(Some(sample)) => {
                    frames += 1;
                    engine.on_frame(
                        sample.user_header(),
                        sample.payload(),
                        sample.origin().value(),
                        &mut out,
                    );
                }
                Ok(None) => break,
                Err(e) => {
                    if receive_warning.hit(Instant::now()).is_some() {
                        tracing::warn!(event = "receive_failed", service = "frames", error = ?e);
                    }
                    break;
                }
            }
            for o in out.drain(..) {
                send(o);
            }
        }

        let now = Instant::now();
        if frames > 0 {
            last_frame = now;
            if silent {
                silent = false;
                tracing::info!(event = "acquisition_resumed", "frames arrive again");
            }
        } else if !silent && now.duration_since(last_frame) >= deadline {
            silent = true;
            tracing::warn!(
                event = "acquisition_silent",
                deadline_s = config.live.frame_deadline_s,
                "no frame for {:.1} s: acquisition silent",
                now.duration_since(last_frame).as_secs_f64()
            );
        }
        if now.duration_since(last_cleanup) >= CLEANUP_EVERY {
            last_cleanup = now;
            let state = ports.node.try_cleanup_dead_nodes();
            if state.cleanups > 0 || state.failed_cleanups > 0 {
                dead_nodes_cleaned += state.cleanups;
                tracing::info!(
                    event = "dead_nodes_cleaned",
                    cleaned = state.cleanups,
                    failed = state.failed_cleanups,
                    "removed the resources of dead iceoryx2 nodes (a killed publisher)"
                );
            }
        }
        if now.duration_since(last_sync) >= SYNC_EVERY {
            last_sync = now;
            if let Err(e) = engine.sync_journal() {
                tracing::warn!(event = "journal_sync_failed", error = %e);
            }
        }
        if let Ok(mut s) = shared.status.lock() {
            *s = engine.status();
        }
        let pairs = engine.status().pairs;
        if pairs != estimate_pairs {
            estimate_pairs = pairs;
            if let Ok(mut e) = shared.estimate.lock() {
                *e = engine.estimate().cloned();
            }
        }
    }
    engine.sync_journal()?;
    let status = engine.status();
    if let Ok(mut s) = shared.status.lock() {
        *s = status;
    }
    Ok(IngestReport {
        status,
        dead_nodes_cleaned,
    })
}

type Sub<P, H> = iceoryx2::port::subscriber::Subscriber<ipc::Service, P, H>;

/// The ingest ports (all `ipc`: they live and die on the ingest thread).
struct Ports {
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
    fn open(config: &Config) -> Result<Ports, IngestError> {
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| IpcError::Node(format!("{e:?}")))?;
        // A daemon killed before still holds ports in the services: free them first.
        let cleaned = node.try_cleanup_dead_nodes();
        if cleaned.cleanups > 0 {
            tracing::info!(event = "dead_nodes_cleaned", cleaned = cleaned.cleanups);
        }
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
            event = "ingest_ready",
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
mod tests {
    use super::*;

    #[test]
    fn sequences_count_gaps_and_restarts_per_publisher() {
        let mut t = SequenceTracker::default();
        assert_eq!(t.observe(7, 100), SequenceEvent::InOrder);
        assert_eq!(t.observe(7, 101), SequenceEvent::InOrder);
        assert_eq!(t.observe(7, 105), SequenceEvent::Gap(3));
        // Backwards or repeated: the publisher restarted.
        assert_eq!(t.observe(7, 105), SequenceEvent::Restart);
        assert_eq!(t.observe(7, 0), SequenceEvent::Restart);
        assert_eq!(t.observe(7, 1), SequenceEvent::InOrder);
        // A new publisher id, whatever its sequence.
        assert_eq!(t.observe(9, 2), SequenceEvent::Restart);
        assert_eq!(t.observe(9, 4), SequenceEvent::Gap(1));
        // Back to the first publisher: a switch of stream.
        assert_eq!(t.observe(7, 2), SequenceEvent::Restart);
    }

    #[test]
    fn frame_headers_are_checked_by_reason() {
        let good = SonorientFrameHeader {
            channels: 8,
            samples_per_channel: 256,
            sample_rate_hz: 2048.0,
            ..Default::default()
        };
        assert_eq!(check_frame(&good, 2048, 8), Ok(()));
        let bad_layout = SonorientFrameHeader {
            layout_version: 2,
            ..good
        };
        assert_eq!(
            check_frame(&bad_layout, 2048, 8),
            Err(FrameRejection::Malformed)
        );
        assert_eq!(check_frame(&good, 2047, 8), Err(FrameRejection::Malformed));
        assert_eq!(check_frame(&good, 0, 8), Err(FrameRejection::Empty));
        let no_samples = SonorientFrameHeader {
            samples_per_channel: 0,
            ..good
        };
        assert_eq!(
            check_frame(&no_samples, 2048, 8),
            Err(FrameRejection::Empty)
        );
        assert_eq!(check_frame(&good, 2048, 16), Err(FrameRejection::Channels));
        let nan_rate = SonorientFrameHeader {
            sample_rate_hz: f64::NAN,
            ..good
        };
        assert_eq!(
            check_frame(&nan_rate, 2048, 8),
            Err(FrameRejection::SampleRate)
        );
        // Overflowing channels x samples is a mismatch, not a panic.
        let huge = SonorientFrameHeader {
            channels: u32::MAX,
            samples_per_channel: u32::MAX,
            ..good
        };
        assert!(check_frame(&huge, 2048, 8).is_err());
    }

    #[test]
    fn throttle_logs_first_then_every_ten_seconds_with_counts() {
        let mut t = Throttle::default();
        let t0 = Instant::now();
        assert_eq!(t.hit(t0), Some(1));
        assert_eq!(t.hit(t0 + Duration::from_secs(1)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(9)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(10)), Some(3));
        assert_eq!(t.hit(t0 + Duration::from_secs(11)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(25)), Some(2));
    }
}
