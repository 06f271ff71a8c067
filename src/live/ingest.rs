//! The daemon's ingest thread: the iceoryx2 source (`sources::iceoryx2`, its receive loop
//! shared with the recorder) feeding the engine, frames processed in place from the
//! borrowed sample. The engine is the pipeline of the configured tonals, or in traffic
//! mode (`bearing.frequencies_hz = "auto"`) the traffic driver with the AIS input
//! (`ais_input`) read in every round. The daemon's sink sends bearings and estimates to
//! the publishing task over a channel and journal records to the journal; the health
//! counters go to a shared status snapshot.

use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::ais_input::{AisBindError, AisInput};
use super::convert::{traffic_detail, traffic_message, traffic_orientation};
use super::journal::{Journal, JournalError};
use crate::base::events;
use crate::bearing::Bearing;
use crate::config::Config;
use crate::lines::LineBearing;
use crate::orientation::{Estimate, JournalRecord};
use crate::pipeline::{Arrival, Counts, Pipeline, Sink};
use crate::sources::iceoryx2::{open_ports, receive, Inputs, ReceiveError};
use crate::sources::wire_input::{fix_arrival, frame_arrival};
use crate::traffic::{TrafficDriver, TrafficEstimate, TrafficSink, TrafficSummary};
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientFrameHeader, SonorientGpsFix,
    SonorientOrientation, SonorientStatus, SonorientTraffic,
};

pub use crate::sources::iceoryx2::{CLEANUP_EVERY, POLL_INTERVAL};

/// How often the journal is synced to disk (it is written to the kernel at once).
pub const SYNC_EVERY: Duration = Duration::from_secs(5);

/// What the ingest thread gives the publishing task.
#[derive(Debug, Clone)]
pub enum Output {
    Bearing(SonorientBearing),
    Orientation(SonorientOrientation),
    /// Sent right after the orientation of the same sequence.
    Detail(SonorientEstimateDetail),
    /// Traffic mode: after the detail of the same sequence (boxed: 1.2 kB, every 10 s).
    Traffic(Box<SonorientTraffic>),
}

/// What the ingest thread runs: the tonal pipeline or the traffic driver.
pub enum Engine {
    Tonal(Pipeline),
    Traffic(Box<TrafficDriver>),
}

impl Engine {
    pub fn counts(&self) -> Counts {
        match self {
            Engine::Tonal(p) => p.counts(),
            Engine::Traffic(d) => d.counts(),
        }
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
    pub estimate: Mutex<Option<Estimate>>,
    /// The same in traffic mode.
    pub traffic: Mutex<Option<TrafficEstimate>>,
    /// Where the AIS input listens (traffic mode with `ais.udp_listen`; port 0 resolved).
    pub ais_address: Mutex<Option<std::net::SocketAddr>>,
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
    Receive(#[from] ReceiveError),
    #[error(transparent)]
    Journal(#[from] JournalError),
    #[error(transparent)]
    AisBind(#[from] AisBindError),
}

/// The daemon's sink: the wire forms to the publishing task (stamped with the arrival of
/// the input that produced them, the latency clock), new pairs into the journal.
struct DaemonSink<'a> {
    send: &'a mut dyn FnMut(Output, Instant),
    shared: &'a Shared,
    /// The pairs of the estimate last handed to `shared`.
    estimate_pairs: u64,
    arrived: Instant,
    journal: Journal,
    journal_failed: bool,
    /// `orientation.target_ci_deg` (the traffic estimate's progress).
    target_ci_deg: f64,
    /// Whether the last traffic estimate reported a turn of the array: the turn is logged
    /// when it shows and when it no longer does, not at every estimate.
    turn_reported: bool,
}

impl Sink for DaemonSink<'_> {
    fn bearing(&mut self, frequency_index: u32, bearing: &Bearing) {
        let b = SonorientBearing::new(frequency_index, bearing);
        (self.send)(Output::Bearing(b), self.arrived);
    }

    fn estimate(&mut self, estimate: &Estimate, timestamp_ns: i64, sequence: u64) {
        let o = SonorientOrientation::new(estimate, timestamp_ns, sequence);
        (self.send)(Output::Orientation(o), self.arrived);
        let d = SonorientEstimateDetail::new(estimate, sequence);
        (self.send)(Output::Detail(d), self.arrived);
    }

    /// The status snapshot the publishing task sends every second.
    fn counts(&mut self, counts: &Counts) {
        if let Ok(mut s) = self.shared.status.lock() {
            *s = super::publish::status_of(counts);
        }
    }

    fn journal(&mut self, records: &[JournalRecord]) {
        for record in records {
            self.journal.append(record);
        }
        // Into the kernel at once: a daemon killed with -9 keeps them.
        if let Err(e) = self.journal.flush() {
            if !self.journal_failed {
                tracing::error!(event = events::JOURNAL_WRITE_FAILED, error = %e, "the run is not being journaled");
            }
            self.journal_failed = true;
        }
    }
}

impl TrafficSink for DaemonSink<'_> {
    fn line_bearing(&mut self, b: &LineBearing) {
        // The line's id in `frequency_index` (INTERFACE.md section 6).
        let b = SonorientBearing::new(b.line, &b.bearing);
        (self.send)(Output::Bearing(b), self.arrived);
    }

    fn traffic_estimate(
        &mut self,
        e: &TrafficEstimate,
        summary: &TrafficSummary,
        timestamp_ns: i64,
        sequence: u64,
    ) {
        let o = traffic_orientation(e, self.target_ci_deg, timestamp_ns, sequence);
        (self.send)(Output::Orientation(o), self.arrived);
        (self.send)(Output::Detail(traffic_detail(sequence)), self.arrived);
        let t = traffic_message(e, summary, sequence);
        (self.send)(Output::Traffic(Box::new(t)), self.arrived);
        match (&e.change, self.turn_reported) {
            (Some(c), false) => tracing::warn!(
                event = events::TRAFFIC_CHANGE_DETECTED,
                before_deg = c.orientation_before_deg,
                after_deg = c.orientation_after_deg,
                chi2 = c.chi2,
                "the passes show a turn of the array; the estimate is the array's since"
            ),
            (None, true) => tracing::info!(
                event = events::TRAFFIC_CHANGE_CLEARED,
                orientation_deg = e.orientation_deg,
                "the passes no longer show a turn of the array; the estimate is of them all"
            ),
            _ => {}
        }
        self.turn_reported = e.change.is_some();
        if let Ok(mut t) = self.shared.traffic.lock() {
            *t = Some(e.clone());
        }
    }

    fn traffic_journal(&mut self, records: &[JournalRecord]) {
        Sink::journal(self, records);
    }

    fn traffic_counts(&mut self, counts: &Counts) {
        Sink::counts(self, counts);
    }
}

/// The traffic driver's side of the receive loop, with the AIS input.
struct TrafficInputs<'a> {
    driver: TrafficDriver,
    ais: Option<AisInput>,
    sink: DaemonSink<'a>,
    last_sync: Instant,
}

impl Inputs for TrafficInputs<'_> {
    fn fix(&mut self, fix: &SonorientGpsFix) {
        match fix_arrival(fix) {
            Arrival::Fix(f) => self.driver.on_fix(&f),
            Arrival::MalformedFix(f) => self.driver.on_malformed_fix(&f),
            _ => {}
        }
    }

    fn frame(&mut self, header: &SonorientFrameHeader, payload: &[f32], publisher: u128) {
        self.sink.arrived = Instant::now();
        match frame_arrival(header, payload, publisher) {
            Arrival::Frame(f) => self.driver.on_frame(&f, &mut self.sink),
            Arrival::MalformedFrame {
                publisher,
                sequence,
                timestamp_ns,
            } => self
                .driver
                .on_malformed_frame(publisher, sequence, timestamp_ns),
            _ => {}
        }
    }

    fn round(&mut self) {
        if let Some(ais) = self.ais.as_mut() {
            ais.drain(&mut self.driver);
        }
        let now = Instant::now();
        if now.duration_since(self.last_sync) >= SYNC_EVERY {
            self.last_sync = now;
            if let Err(e) = self.sink.journal.sync() {
                tracing::warn!(event = events::JOURNAL_SYNC_FAILED, error = %e);
            }
        }
        self.driver.report_counts(&mut self.sink);
    }
}

/// The daemon's side of the receive loop.
struct DaemonInputs<'a> {
    pipeline: Pipeline,
    sink: DaemonSink<'a>,
    last_sync: Instant,
}

impl Inputs for DaemonInputs<'_> {
    fn fix(&mut self, fix: &SonorientGpsFix) {
        self.sink.arrived = Instant::now();
        self.pipeline.on_arrival(&fix_arrival(fix), &mut self.sink);
    }

    fn frame(&mut self, header: &SonorientFrameHeader, payload: &[f32], publisher: u128) {
        // The sample is in hand: from here to its bearings' publication is the latency.
        // The bearings go out before the estimate they refine (a sine refit takes ms).
        self.sink.arrived = Instant::now();
        let arrival = frame_arrival(header, payload, publisher);
        self.pipeline.on_arrival(&arrival, &mut self.sink);
    }

    fn round(&mut self) {
        let now = Instant::now();
        if now.duration_since(self.last_sync) >= SYNC_EVERY {
            self.last_sync = now;
            if let Err(e) = self.sink.journal.sync() {
                tracing::warn!(event = events::JOURNAL_SYNC_FAILED, error = %e);
            }
        }
        self.pipeline.report_counts(&mut self.sink);
        // The estimate for an in-process caller, when new pairs changed it.
        let pairs = self.pipeline.counts().pairs;
        if pairs != self.sink.estimate_pairs {
            self.sink.estimate_pairs = pairs;
            if let Ok(mut e) = self.sink.shared.estimate.lock() {
                *e = self.pipeline.estimate().cloned();
            }
        }
    }
}

/// Runs the daemon's ingest on the calling thread until `shared.stop` is set: `engine`
/// (journaling, continuing the run in `journal`) fed from iceoryx2 (and in traffic mode
/// from `[ais] udp_listen`). `ready` is told once the ports exist (or why they could not
/// be made). Outputs go to `send` with the arrival time of the input that produced them.
pub fn run(
    config: &Config,
    engine: Engine,
    journal: Journal,
    shared: &Shared,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
    send: &mut dyn FnMut(Output, Instant),
) -> Result<IngestReport, IngestError> {
    // The AIS socket before the ports: a taken port is said before the daemon is ready.
    let ais = match (&engine, config.ais.udp_address()) {
        (Engine::Traffic(_), Some(address)) => match AisInput::bind(address) {
            Ok(a) => {
                if let Ok(mut address) = shared.ais_address.lock() {
                    *address = Some(a.address());
                }
                Some(a)
            }
            Err(e) => {
                let _ = ready.send(Err(e.to_string()));
                return Err(e.into());
            }
        },
        _ => None,
    };
    let ports = open_ports(config, &shared.ready, &ready)?;
    let mut sink = DaemonSink {
        send,
        shared,
        estimate_pairs: u64::MAX,
        arrived: Instant::now(),
        journal,
        journal_failed: false,
        target_ci_deg: config.orientation.target_ci_deg,
        turn_reported: false,
    };
    let (received, counts) = match engine {
        Engine::Tonal(mut pipeline) => {
            // A continued run has an estimate already: publish it for late subscribers.
            pipeline.publish_current_estimate(&mut sink);
            let mut inputs = DaemonInputs {
                pipeline,
                sink,
                last_sync: Instant::now(),
            };
            let received = receive(config, &ports, &shared.stop, 0, &mut inputs)?;
            inputs.sink.journal.sync()?;
            inputs.pipeline.report_counts(&mut inputs.sink);
            (received, inputs.pipeline.counts())
        }
        Engine::Traffic(driver) => {
            let mut driver = *driver;
            driver.publish_current_estimate(&mut sink);
            let mut inputs = TrafficInputs {
                driver,
                ais,
                sink,
                last_sync: Instant::now(),
            };
            let received = receive(config, &ports, &shared.stop, 0, &mut inputs)?;
            // A clean stop: the fits going on end into passes, journaled.
            inputs.round();
            inputs.driver.stop(&mut inputs.sink);
            inputs.sink.journal.sync()?;
            inputs.driver.report_counts(&mut inputs.sink);
            if let Some(a) = &inputs.ais {
                tracing::info!(
                    event = events::RUN_STOP,
                    datagrams = a.counts().datagrams,
                    receive_errors = a.counts().receive_errors,
                    ais = %a.stats(),
                    "AIS input at the stop"
                );
            }
            (received, inputs.driver.counts())
        }
    };
    let status = super::publish::status_of(&counts);
    Ok(IngestReport {
        status,
        dead_nodes_cleaned: received.dead_nodes_cleaned,
    })
}
