//! The web server's iceoryx2 side, on its own thread: subscribers to the daemon's
//! `bearings`, `orientation`, `estimate_detail` and `status` and to the GPS input (`gps`, the track as the
//! receiver sends it), woken by their events or every 50 ms. Each wake-up takes every
//! message waiting, then applies them to the view under one short lock.
//!
//! The daemon is not slowed by this reader: its services overflow safely (a subscriber
//! far behind loses its oldest samples; the publisher never waits). Nor is it resized by
//! it: the services are only opened, never created here, so they keep the buffers the
//! daemon gives them (its fix subscriber's `live.fix_buffer` above all).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use super::view::LiveView;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

use crate::base::events;
use crate::clients::watch::{listener, service_name, subscriber, WatchError};
use crate::config::Config;
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientGpsFix, SonorientOrientation,
    SonorientStatus, SonorientTraffic,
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
    /// Traffic mode: the ships behind an estimate (boxed: 1.2 kB).
    Traffic(Box<SonorientTraffic>),
}

/// How often the services are looked for while the daemon has not made them yet, and
/// retried after a failure.
const REOPEN: Duration = Duration::from_millis(250);

/// Creates the node (its error is the only one reported on `ready`, which is told at
/// once), then until `stop` is set: opens the daemon's services (waiting while it has not
/// created them: a service made here would carry iceoryx2's default buffers instead of
/// the daemon's), feeds `view`, and on an iceoryx2 failure logs it and subscribes again.
/// `changed` gets the view's version after each batch.
pub fn run(
    config: &Config,
    view: &Mutex<LiveView>,
    changed: &tokio::sync::watch::Sender<u64>,
    stop: &AtomicBool,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> Result<(), WatchError> {
    let live = &config.live;
    crate::sources::iceoryx2::quiet_iceoryx2_logs();
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| ipc_error(live.service_root.clone(), "create a node")(&e));
    let node = match node {
        Ok(n) => {
            let _ = ready.send(Ok(()));
            n
        }
        Err(e) => {
            let _ = ready.send(Err(e.to_string()));
            return Err(e);
        }
    };
    let mut waiting = false;
    while !stop.load(Ordering::Relaxed) {
        let ports = match Ports::open(&node, config) {
            Ok(Some(p)) => p,
            Ok(None) => {
                if !waiting {
                    tracing::info!(
                        event = events::WEB_WAITING,
                        service_root = %live.service_root,
                        "waiting for the daemon to create its services"
                    );
                    waiting = true;
                }
                std::thread::sleep(REOPEN);
                continue;
            }
            Err(e) => {
                tracing::warn!(event = events::WEB_IPC_FAILED, error = %e, "retrying");
                std::thread::sleep(REOPEN);
                continue;
            }
        };
        waiting = false;
        tracing::info!(
            event = events::WEB_SUBSCRIBED,
            service_root = %live.service_root,
            "subscribed to the daemon's outputs"
        );
        match follow(&ports, config, view, changed, stop) {
            Ok(()) => break,
            Err(e) => {
                tracing::warn!(
                    event = events::WEB_IPC_FAILED,
                    error = %e,
                    "lost the daemon's services; subscribing again"
                );
                std::thread::sleep(REOPEN);
            }
        }
    }
    Ok(())
}

/// Feeds `view` from `ports` until `stop` (Ok) or an iceoryx2 failure (Err).
fn follow(
    ports: &Ports,
    config: &Config,
    view: &Mutex<LiveView>,
    changed: &tokio::sync::watch::Sender<u64>,
    stop: &AtomicBool,
) -> Result<(), WatchError> {
    let err = |action: &'static str| ipc_error(config.live.service_root.clone(), action);
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| err("create a waitset")(&e))?;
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
            // A panic elsewhere poisoned it: the view only feeds a display, go on.
            let mut v = view.lock().unwrap_or_else(|p| p.into_inner());
            for m in batch.drain(..) {
                match m {
                    Message::Bearing(b) => v.on_bearing(&b),
                    Message::Fix(f) => v.on_fix(&f),
                    Message::Orientation(o) => v.on_orientation(&o),
                    Message::Detail(d) => v.on_detail(&d),
                    Message::Status(s) => v.on_status(&s, now),
                    Message::Traffic(t) => v.on_traffic(&t),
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
    /// Traffic mode (`bearing.frequencies_hz = "auto"`) only.
    traffic: Option<Sub<SonorientTraffic>>,
    listeners: Vec<iceoryx2::port::listener::Listener<ipc::Service>>,
    service_root: String,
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

/// Opens an existing publish-subscribe service; None while it does not exist.
fn open_existing<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    live: &crate::config::LiveConfig,
    leaf: &str,
) -> Result<Option<PortFactory<ipc::Service, T, ()>>, WatchError> {
    match node
        .service_builder(&service_name(live, leaf)?)
        .publish_subscribe::<T>()
        .open()
    {
        Ok(f) => Ok(Some(f)),
        Err(PublishSubscribeOpenError::DoesNotExist) => Ok(None),
        Err(e) => Err(ipc_error(live.service(leaf), "open")(&e)),
    }
}

impl Ports {
    /// The subscribers, or None while one of the services does not exist yet.
    fn open(node: &Node<ipc::Service>, config: &Config) -> Result<Option<Ports>, WatchError> {
        let live = &config.live;
        let (Some(orientation), Some(status), Some(detail), Some(bearings), Some(gps)) = (
            open_existing::<SonorientOrientation>(node, live, "orientation")?,
            open_existing::<SonorientStatus>(node, live, "status")?,
            open_existing::<SonorientEstimateDetail>(node, live, "estimate_detail")?,
            open_existing::<SonorientBearing>(node, live, "bearings")?,
            open_existing::<SonorientGpsFix>(node, live, "gps")?,
        ) else {
            return Ok(None);
        };
        let sub = |leaf: &str| ipc_error(live.service(leaf), "subscribe");
        // A daemon in traffic mode makes `/traffic` with its outputs: wait for it too.
        let traffic = match config.bearing.frequencies_hz.is_auto() {
            true => match open_existing::<SonorientTraffic>(node, live, "traffic")? {
                Some(t) => Some(subscriber(&t, Some(1), &sub("traffic"))?),
                None => return Ok(None),
            },
            false => None,
        };
        let mut listeners = vec![
            listener(node, live, "orientation")?,
            listener(node, live, "bearings")?,
            listener(node, live, "status")?,
            listener(node, live, "gps")?,
            listener(node, live, "estimate_detail")?,
        ];
        if traffic.is_some() {
            listeners.push(listener(node, live, "traffic")?);
        }
        Ok(Some(Ports {
            orientation: subscriber(&orientation, Some(1), &sub("orientation"))?,
            status: subscriber(&status, Some(1), &sub("status"))?,
            detail: subscriber(&detail, Some(1), &sub("estimate_detail"))?,
            bearings: subscriber(&bearings, None, &sub("bearings"))?,
            gps: subscriber(&gps, None, &sub("gps"))?,
            traffic,
            listeners,
            service_root: live.service_root.clone(),
        }))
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
        if let Some(traffic) = &self.traffic {
            while let Some(t) = traffic.receive().map_err(|e| err("receive traffic")(&e))? {
                batch.push(Message::Traffic(Box::new(*t.payload())));
            }
        }
        Ok(())
    }
}
