//! The daemon's outputs: every bearing on `{root}/bearings`, every refined estimate on
//! `{root}/orientation` (history 1) with its detail on `{root}/estimate_detail` (history
//! 1), and the ingest health on `{root}/status` (history 1),
//! each followed by a notification on the event service of the same name.
//!
//! Threading: these ports are of the `ipc_threadsafe` service type, so that they are `Send`
//! and one tokio task owns them (the ingest ports stay `ipc`, on the ingest thread). Both
//! service types share the same shared-memory layout, so any client (`ipc` in Rust, C,
//! C++, Python) talks to them.

use std::fmt::Debug;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use crate::base::events;
use crate::config::LiveConfig;
use crate::pipeline::Counts;
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientOrientation, SonorientStatus,
    SonorientTraffic,
};

/// Subscriber buffer of `bearings` when the daemon creates it: bursts at 30x real time.
const BEARING_BUFFER: usize = 256;
/// Subscribers of the small services the daemon creates (outputs and GPS): watch,
/// `sonorient web`, a recorder and spares. Their segments stay small (40-byte fixes,
/// bearings, one estimate), unlike the frames'.
pub const CLIENT_SUBSCRIBERS: usize = 8;

pub use crate::sources::iceoryx2::{create_or_open, quiet_iceoryx2_logs, service_name, IpcError};

type Node = iceoryx2::node::Node<ipc_threadsafe::Service>;
type Out<T> = Publisher<ipc_threadsafe::Service, T, ()>;

/// The output ports.
pub struct Outputs {
    bearings: Out<SonorientBearing>,
    bearings_event: Notifier<ipc_threadsafe::Service>,
    orientation: Out<SonorientOrientation>,
    orientation_event: Notifier<ipc_threadsafe::Service>,
    detail: Out<SonorientEstimateDetail>,
    detail_event: Notifier<ipc_threadsafe::Service>,
    status: Out<SonorientStatus>,
    status_event: Notifier<ipc_threadsafe::Service>,
    /// `{root}/traffic`, in traffic mode only.
    traffic: Option<(Out<SonorientTraffic>, Notifier<ipc_threadsafe::Service>)>,
    send_failures: u64,
    // Last: ports are dropped before their node.
    _node: Node,
}

fn notifier(node: &Node, name: &str) -> Result<Notifier<ipc_threadsafe::Service>, IpcError> {
    let sn = service_name(name)?;
    let event = node
        .service_builder(&sn)
        .event()
        .open_or_create()
        .map_err(|e| IpcError::Service {
            name: name.to_string(),
            action: "open its event service",
            detail: format!("{e:?}"),
        })?;
    event
        .notifier_builder()
        .create()
        .map_err(|e| IpcError::Service {
            name: name.to_string(),
            action: "create a notifier",
            detail: format!("{e:?}"),
        })
}

fn publisher<T: Debug + Copy + ZeroCopySend + 'static>(
    node: &Node,
    name: &str,
    history: usize,
    buffer: usize,
) -> Result<Out<T>, IpcError> {
    let sn = service_name(name)?;
    let factory = create_or_open(
        name,
        || {
            node.service_builder(&sn)
                .publish_subscribe::<T>()
                .history_size(history)
                .subscriber_max_buffer_size(buffer.max(history))
                .max_subscribers(CLIENT_SUBSCRIBERS)
                .create()
        },
        || node.service_builder(&sn).publish_subscribe::<T>().open(),
    )?;
    if factory.static_config().history_size() < history {
        tracing::warn!(
            event = events::SERVICE_WITHOUT_HISTORY,
            service = name,
            "service was created elsewhere without history; late subscribers miss the current value"
        );
    }
    factory
        .publisher_builder()
        .create()
        .map_err(|e| IpcError::Service {
            name: name.to_string(),
            action: "create a publisher",
            detail: format!("{e:?}"),
        })
}

impl Outputs {
    /// The outputs; `traffic`: also `{root}/traffic` (the daemon's traffic mode).
    pub fn open(live: &LiveConfig, traffic: bool) -> Result<Outputs, IpcError> {
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc_threadsafe::Service>()
            .map_err(|e| IpcError::Node(format!("{e:?}")))?;
        // A daemon killed before still holds ports in the services: free them first.
        crate::sources::iceoryx2::log_cleanup(node.try_cleanup_dead_nodes(), &mut 0);
        let bearings_name = live.service("bearings");
        let orientation_name = live.service("orientation");
        let status_name = live.service("status");
        let detail_name = live.service("estimate_detail");
        Ok(Outputs {
            bearings: publisher(&node, &bearings_name, 0, BEARING_BUFFER)?,
            bearings_event: notifier(&node, &bearings_name)?,
            orientation: publisher(&node, &orientation_name, 1, 2)?,
            orientation_event: notifier(&node, &orientation_name)?,
            detail: publisher(&node, &detail_name, 1, 2)?,
            detail_event: notifier(&node, &detail_name)?,
            status: publisher(&node, &status_name, 1, 2)?,
            status_event: notifier(&node, &status_name)?,
            traffic: match traffic {
                true => {
                    let name = live.service("traffic");
                    Some((publisher(&node, &name, 1, 2)?, notifier(&node, &name)?))
                }
                false => None,
            },
            send_failures: 0,
            _node: node,
        })
    }

    /// Sends that failed (logged the first time and then every 100th).
    pub fn send_failures(&self) -> u64 {
        self.send_failures
    }

    fn report(&mut self, what: &'static str, outcome: Result<usize, String>) {
        if let Err(error) = outcome {
            if self.send_failures % 100 == 0 {
                tracing::warn!(
                    event = events::PUBLISH_FAILED,
                    output = what,
                    %error,
                    failures = self.send_failures + 1
                );
            }
            self.send_failures += 1;
        }
    }

    pub fn bearing(&mut self, b: SonorientBearing) {
        let outcome = send_and_notify(&self.bearings, &self.bearings_event, b);
        self.report("bearings", outcome);
    }

    pub fn orientation(&mut self, o: SonorientOrientation) {
        let outcome = send_and_notify(&self.orientation, &self.orientation_event, o);
        self.report("orientation", outcome);
    }

    pub fn detail(&mut self, d: SonorientEstimateDetail) {
        let outcome = send_and_notify(&self.detail, &self.detail_event, d);
        self.report("estimate_detail", outcome);
    }

    /// The traffic message (dropped outside traffic mode, where no port exists).
    pub fn traffic(&mut self, t: SonorientTraffic) {
        if let Some((port, event)) = &self.traffic {
            let outcome = send_and_notify(port, event, t);
            self.report("traffic", outcome);
        }
    }

    pub fn status(&mut self, s: SonorientStatus) {
        let outcome = send_and_notify(&self.status, &self.status_event, s);
        self.report("status", outcome);
        // History reaches a new subscriber only when the publisher looks at its
        // connections (at a send): the estimate may not change for a long while, so look
        // at each status, and a late subscriber gets it within a second.
        let updated = self
            .orientation
            .update_connections()
            .map(|_| 0)
            .map_err(|e| format!("update connections: {e:?}"));
        self.report("orientation", updated);
        let updated = self
            .detail
            .update_connections()
            .map(|_| 0)
            .map_err(|e| format!("update connections: {e:?}"));
        self.report("estimate_detail", updated);
        if let Some((port, _)) = &self.traffic {
            let updated = port
                .update_connections()
                .map(|_| 0)
                .map_err(|e| format!("update connections: {e:?}"));
            self.report("traffic", updated);
        }
    }
}

fn send_and_notify<T: Debug + Copy + ZeroCopySend + 'static>(
    publisher: &Out<T>,
    notifier: &Notifier<ipc_threadsafe::Service>,
    value: T,
) -> Result<usize, String> {
    publisher
        .send_copy(value)
        .map_err(|e| format!("send: {e:?}"))?;
    notifier.notify().map_err(|e| format!("notify: {e:?}"))
}

/// The status message of the pipeline's counters (time, state, frame rate and latency are
/// the publishing task's to fill).
pub fn status_of(c: &Counts) -> SonorientStatus {
    SonorientStatus {
        layout_version: crate::wire::LAYOUT_VERSION,
        last_frame_ns: c.last_frame_ns,
        last_fix_ns: c.last_fix_ns,
        frames: c.frames,
        sequence_gaps: c.sequence_gaps,
        frames_rejected_channels: c.frames_rejected_channels,
        frames_rejected_sample_rate: c.frames_rejected_sample_rate,
        frames_rejected_non_finite: c.frames_rejected_non_finite,
        frames_rejected_empty: c.frames_rejected_empty,
        frames_rejected_malformed: c.frames_rejected_malformed,
        fixes: c.fixes,
        fixes_rejected_quality: c.fixes_rejected_quality,
        fixes_rejected_range: c.fixes_rejected_range,
        fixes_rejected_backwards: c.fixes_rejected_backwards,
        fixes_rejected_speed: c.fixes_rejected_speed,
        fixes_rejected_malformed: c.fixes_rejected_malformed,
        bearings: c.bearings,
        pairs: c.pairs,
        stream_restarts: c.stream_restarts,
        ..Default::default()
    }
}
