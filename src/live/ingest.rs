//! The daemon's ingest thread: the iceoryx2 source (`sources::iceoryx2`, its receive loop
//! shared with the recorder) feeding the pipeline, frames processed in place from the
//! borrowed sample. The daemon's sink sends bearings and estimates to the publishing task
//! over a channel and new pairs to the journal; the health counters go to a shared status
//! snapshot.

use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use super::journal::{Journal, JournalError};
use crate::base::events;
use crate::bearing::Bearing;
use crate::config::Config;
use crate::orientation::{Estimate, JournalRecord};
use crate::pipeline::{Counts, Pipeline, Sink};
use crate::sources::iceoryx2::{open_ports, receive, Inputs, ReceiveError};
use crate::sources::wire_input::{fix_arrival, frame_arrival};
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientFrameHeader, SonorientGpsFix,
    SonorientOrientation, SonorientStatus,
};

pub use crate::sources::iceoryx2::{CLEANUP_EVERY, POLL_INTERVAL};

/// How often the journal is synced to disk (it is written to the kernel at once).
pub const SYNC_EVERY: Duration = Duration::from_secs(5);

/// What the ingest thread gives the publishing task.
#[derive(Debug, Clone, Copy)]
pub enum Output {
    Bearing(SonorientBearing),
    Orientation(SonorientOrientation),
    /// Sent right after the orientation of the same sequence.
    Detail(SonorientEstimateDetail),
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

/// Runs the daemon's ingest on the calling thread until `shared.stop` is set: `pipeline`
/// (journaling, continuing the run in `journal`) fed from iceoryx2. `ready` is told once
/// the ports exist (or why they could not be made). Outputs go to `send` with the arrival
/// time of the input that produced them.
pub fn run(
    config: &Config,
    mut pipeline: Pipeline,
    journal: Journal,
    shared: &Shared,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
    send: &mut dyn FnMut(Output, Instant),
) -> Result<IngestReport, IngestError> {
    let ports = open_ports(config, &shared.ready, &ready)?;
    let mut sink = DaemonSink {
        send,
        shared,
        estimate_pairs: u64::MAX,
        arrived: Instant::now(),
        journal,
        journal_failed: false,
    };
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
    let status = super::publish::status_of(&inputs.pipeline.counts());
    Ok(IngestReport {
        status,
        dead_nodes_cleaned: received.dead_nodes_cleaned,
    })
}
