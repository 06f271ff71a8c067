//! The web server's iceoryx2 side, on its own thread: subscribers to the daemon's
//! `bearings`, `orientation`, `estimate_detail` and `status` and to the GPS input (`gps`, the track as the
//! receiver sends it), woken by their events or every 50 ms. Each wake-up takes every
//! message waiting, then applies them to the view under one short lock.
//!
//! The daemon is not slowed by this reader: its services overflow safely (a subscriber
//! far behind loses its oldest samples; the publisher never waits).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use super::view::LiveView;
use crate::clients::watch::{listener, open_with_history, service_name, subscriber, WatchError};
use crate::config::Config;
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientGpsFix, SonorientOrientation,
    SonorientStatus,
};

/// The longest the reader sleeps without looking (INTERFACE.md section 6).
const POLL: Duration = Duration::from_millis(50);

/// One message of any service.
enum Message {
    Bearing(SonorientBearing),
    Fix(SonorientGpsFix),
    Orientation(SonorientOrientation),
    Detail(SonorientEstimateDetail),
    Status(SonorientStatus),
}

/// Subscribes (errors name the service), reports readiness on `ready`, then feeds `view`
/// until `stop` is set; `changed` gets the view's version after each batch.
pub fn run(
    config: &Config,
    view: &Mutex<LiveView>,
    changed: &tokio::sync::watch::Sender<u64>,
    stop: &AtomicBool,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<(), WatchError> {
    let opened = Ports::open(config).and_then(|ports| {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc_error(config.live.service(""), "create a waitset")(&e))?;
        Ok((ports, waitset))
    });
    let (ports, waitset) = match opened {
        Ok(p) => p,
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return Err(e);
        }
    };
    let err = |action: &'static str| ipc_error(config.live.service_root.clone(), action);
    let mut guards = Vec::with_capacity(ports.listeners.len());
    for l in &ports.listeners {
        guards.push(
            waitset
                .attach_notification(l)
                .map_err(|e| err("attach a listener")(&e))?,
        );
    }
    let tick = waitset
        .attach_interval(POLL)
        .map_err(|e| err("attach an interval")(&e))?;
    let _ = ready.send(Ok(()));
    let mut batch = Vec::with_capacity(256);
    while !stop.load(Ordering::Relaxed) {
        let run = waitset
            .wait_and_process_once(|_| CallbackProgression::Continue)
            .map_err(|e| err("wait")(&e))?;
        if matches!(
            run,
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
        ) {
            break;
        }
        ports.take(&mut batch)?;
        if batch.is_empty() {
            continue;
        }
        let now = Instant::now();
        let version = {
            let Ok(mut v) = view.lock() else {
                break; // a handler panicked holding it: the server is going down
            };
            for m in batch.drain(..) {
                match m {
                    Message::Bearing(b) => v.on_bearing(&b),
                    Message::Fix(f) => v.on_fix(&f),
                    Message::Orientation(o) => v.on_orientation(&o),
                    Message::Detail(d) => v.on_detail(&d),
                    Message::Status(s) => v.on_status(&s, now),
                }
            }
            v.version()
        };
        changed.send_replace(version);
    }
    drop((tick, guards));
    Ok(())
}

type Sub<T> = iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>;

struct Ports {
    bearings: Sub<SonorientBearing>,
    gps: Sub<SonorientGpsFix>,
    orientation: Sub<SonorientOrientation>,
    detail: Sub<SonorientEstimateDetail>,
    status: Sub<SonorientStatus>,
    listeners: Vec<iceoryx2::port::listener::Listener<ipc::Service>>,
    service_root: String,
    // Last: ports are dropped before their node.
    _node: Node<ipc::Service>,
}

fn ipc_error(
    service: String,
    action: &'static str,
) -> impl Fn(&dyn std::fmt::Display) -> WatchError {
    move |e| WatchError::Ipc {
        service: service.clone(),
        action,
        message: e.to_string(),
    }
}

impl Ports {
    fn open(config: &Config) -> Result<Ports, WatchError> {
        let live = &config.live;
        crate::sources::iceoryx2::quiet_iceoryx2_logs();
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc_error(live.service_root.clone(), "create a node")(&e))?;
        let orientation = open_with_history::<SonorientOrientation>(&node, live, "orientation")?;
        let status = open_with_history::<SonorientStatus>(&node, live, "status")?;
        let detail = open_with_history::<SonorientEstimateDetail>(&node, live, "estimate_detail")?;
        let open = |leaf: &str| ipc_error(live.service(leaf), "open or create");
        let bearings = node
            .service_builder(&service_name(live, "bearings")?)
            .publish_subscribe::<SonorientBearing>()
            .open_or_create()
            .map_err(|e| open("bearings")(&e))?;
        let gps = node
            .service_builder(&service_name(live, "gps")?)
            .publish_subscribe::<SonorientGpsFix>()
            .open_or_create()
            .map_err(|e| open("gps")(&e))?;
        let sub = |leaf: &str| ipc_error(live.service(leaf), "subscribe");
        Ok(Ports {
            orientation: subscriber(&orientation, Some(1), &sub("orientation"))?,
            status: subscriber(&status, Some(1), &sub("status"))?,
            detail: subscriber(&detail, Some(1), &sub("estimate_detail"))?,
            bearings: subscriber(&bearings, None, &sub("bearings"))?,
            gps: subscriber(&gps, None, &sub("gps"))?,
            listeners: vec![
                listener(&node, live, "orientation")?,
                listener(&node, live, "bearings")?,
                listener(&node, live, "status")?,
                listener(&node, live, "gps")?,
                listener(&node, live, "estimate_detail")?,
            ],
            service_root: live.service_root.clone(),
            _node: node,
        })
    }

    /// Every message waiting, the wake-ups consumed.
    fn take(&self, batch: &mut Vec<Message>) -> Result<(), WatchError> {
        let err = |action: &'static str| ipc_error(self.service_root.clone(), action);
        for l in &self.listeners {
            // Consume the wake-ups; the samples are read below whatever woke us.
            l.try_wait(|_| {}).map_err(|e| err("read events")(&e))?;
        }
        while let Some(s) = self
            .status
            .receive()
            .map_err(|e| err("receive status")(&e))?
        {
            batch.push(Message::Status(*s.payload()));
        }
        while let Some(f) = self.gps.receive().map_err(|e| err("receive gps")(&e))? {
            batch.push(Message::Fix(*f.payload()));
        }
        while let Some(b) = self
            .bearings
            .receive()
            .map_err(|e| err("receive bearings")(&e))?
        {
            batch.push(Message::Bearing(*b.payload()));
        }
        while let Some(o) = self
            .orientation
            .receive()
            .map_err(|e| err("receive orientation")(&e))?
        {
            batch.push(Message::Orientation(*o.payload()));
        }
        // After its orientation: the page shows the pair together.
        while let Some(d) = self
            .detail
            .receive()
            .map_err(|e| err("receive estimate_detail")(&e))?
        {
            batch.push(Message::Detail(*d.payload()));
        }
        Ok(())
    }
}
