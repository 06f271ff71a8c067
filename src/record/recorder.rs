//! `sonorient record`: subscribes to `{root}/frames` and `{root}/gps` with the daemon's
//! own ports and receive loop (the same service sizing when it creates them, the same
//! order: fixes drained before every frame) and writes a recording.
//!
//! Threads: the receive thread owns the iceoryx2 ports (`ipc`, not `Send`) and only
//! copies each input into a bounded queue; the writer thread does every disk write and
//! checkpoints about every second (chunk headers, logs, manifest), so a slow disk never
//! stalls the receive path (when the queue is full the subscriber's own buffer,
//! `live.frame_buffer` frames, takes the rest); the calling thread waits for SIGINT or
//! SIGTERM. On a stop the frames still queued are taken, then the recording is finalised.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::error::RecordingError;
use super::manifest::Manifest;
use super::writer::RecordingWriter;
use crate::base::events;
use crate::config::Config;
use crate::sources::iceoryx2::{
    self as ingest, quiet_iceoryx2_logs, wait_for_stop, Inputs, StartWait, StopSignals,
};
use crate::wire::{SonorientFrameHeader, SonorientGpsFix};

/// How often the files are made readable (chunk header, logs, manifest).
pub const CHECKPOINT_EVERY: Duration = Duration::from_secs(1);
/// Inputs queued between the receive and the writer thread.
const QUEUE: usize = 256;

/// How a recording ended.
#[derive(Debug, Clone)]
pub struct RecordReport {
    pub dir: PathBuf,
    pub manifest: Manifest,
    /// The signal (or event) that stopped the recorder.
    pub stopped_by: String,
    /// Frames taken from the queue after the stop request.
    pub drained_at_stop: u64,
}

/// Set by the calling thread (stop) and the receive thread (ready).
#[derive(Debug, Default)]
struct Flags {
    stop: AtomicBool,
    ready: AtomicBool,
}

enum Input {
    Frame {
        header: SonorientFrameHeader,
        publisher: u128,
        payload: Vec<f32>,
    },
    Fix(SonorientGpsFix),
}

/// The receive thread's side: copies into the queue; a writer gone (a write error) stops
/// the loop.
struct Queue<'a> {
    tx: SyncSender<Input>,
    stop: &'a AtomicBool,
    writer_gone: bool,
}

impl Queue<'_> {
    fn send(&mut self, input: Input) {
        if !self.writer_gone && self.tx.send(input).is_err() {
            self.writer_gone = true;
            self.stop.store(true, Ordering::Relaxed);
        }
    }
}

impl Inputs for Queue<'_> {
    fn fix(&mut self, fix: &SonorientGpsFix) {
        self.send(Input::Fix(*fix));
    }

    fn frame(&mut self, header: &SonorientFrameHeader, payload: &[f32], publisher: u128) {
        self.send(Input::Frame {
            header: *header,
            publisher,
            payload: payload.to_vec(),
        });
    }
}

/// Records into `dir` until SIGINT or SIGTERM; see the module documentation.
pub fn record(config: &Config, dir: &Path) -> Result<RecordReport, RecordingError> {
    // The signal handlers first (issue 11 item 4): a stop during the start is clean.
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(RecordingError::Runtime)?;
    let mut signals = {
        let _context = runtime.enter();
        StopSignals::install()
    };
    quiet_iceoryx2_logs();
    // A directory holding a recording is refused before anything starts; the files are
    // made once the services are open, so a failure there leaves nothing behind.
    RecordingWriter::check_dir(dir)?;
    let shared = Arc::new(Flags::default());
    let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE);

    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (done_tx, done_rx) = tokio::sync::oneshot::channel();
    let thread_config = config.clone();
    let thread_shared = Arc::clone(&shared);
    let receive_thread = std::thread::Builder::new()
        .name("sonorient-record-ingest".into())
        .spawn(move || {
            let mut queue = Queue {
                tx,
                stop: &thread_shared.stop,
                writer_gone: false,
            };
            let result = receive_inputs(&thread_config, &thread_shared, ready_tx, &mut queue);
            // Dropping the queue's sender lets the writer finish.
            drop(queue);
            let _ = done_tx.send(());
            result
        })
        .map_err(|e| RecordingError::Thread(e.to_string()))?;
    let mut stopped_by = None;
    match signals.wait_ready(&runtime, &ready_rx, &shared.stop, &mut stopped_by) {
        StartWait::Ready(Ok(())) | StartWait::ThreadGone => {}
        StartWait::Ready(Err(e)) => {
            return Err(match receive_thread.join() {
                Ok(Err(error)) => error.into(),
                _ => RecordingError::Thread(e),
            });
        }
        StartWait::Stopped(signal) => {
            runtime.shutdown_background();
            return Err(RecordingError::Thread(format!(
                "stopped by {signal} while the input services were still being opened \
                 (iceoryx2 waits on a service left half made by a killed process)"
            )));
        }
    }
    // Inputs received meanwhile wait in the queue.
    let writer = match RecordingWriter::create(dir, config) {
        Ok(w) => w,
        Err(e) => {
            shared.stop.store(true, Ordering::Relaxed);
            drop(rx);
            let _ = receive_thread.join();
            return Err(e);
        }
    };
    let writer_thread = std::thread::Builder::new()
        .name("sonorient-record-writer".into())
        .spawn(move || write_loop(writer, rx))
        .map_err(|e| RecordingError::Thread(e.to_string()))?;
    tracing::info!(
        event = events::RECORD_START,
        dir = %dir.display(),
        frames = %config.live.service("frames"),
        gps = %config.live.service("gps"),
        chunk_s = config.record.chunk_s,
        "recording"
    );

    let stopped_by = runtime.block_on(wait_for_stop(signals, stopped_by, done_rx, &shared.stop));
    shared.stop.store(true, Ordering::Relaxed);
    let received = receive_thread
        .join()
        .map_err(|_| RecordingError::Thread("the receive thread panicked".into()))?;
    let written = writer_thread
        .join()
        .map_err(|_| RecordingError::Thread("the writer thread panicked".into()))?;
    // A write error is the cause when both failed (the receive loop stopped for it).
    let manifest = written?;
    let received = received?;

    let c = &manifest.counts;
    if c.frames_lost > 0 {
        tracing::error!(
            event = events::FRAMES_LOST,
            lost = c.frames_lost,
            gaps = c.sequence_gaps,
            dir = %dir.display(),
            "the recording lost {} frames in {} sequence gaps (listed in manifest.json)",
            c.frames_lost,
            c.sequence_gaps
        );
    }
    tracing::info!(
        event = events::RECORD_STOP,
        stopped_by = %stopped_by,
        frames = c.frames_received,
        fixes = c.fixes_received,
        chunks = manifest.chunks.len(),
        lost = c.frames_lost,
        skipped = c.frames_skipped,
        drained_at_stop = received.drained_at_stop,
        "recording finalised"
    );
    Ok(RecordReport {
        dir: dir.to_path_buf(),
        manifest,
        stopped_by,
        drained_at_stop: received.drained_at_stop,
    })
}

/// The receive thread: the daemon's ports and loop; the queued frames are taken at a stop.
fn receive_inputs(
    config: &Config,
    shared: &Flags,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
    queue: &mut Queue,
) -> Result<ingest::ReceiveReport, ingest::ReceiveError> {
    let ports = ingest::open_ports(config, &shared.ready, &ready)?;
    ingest::receive(
        config,
        &ports,
        &shared.stop,
        config.live.frame_buffer,
        queue,
    )
}

/// The writer thread: every input into the writer, a checkpoint about every second, the
/// recording finalised once the receive side hangs up.
fn write_loop(
    mut writer: RecordingWriter,
    rx: Receiver<Input>,
) -> Result<Manifest, RecordingError> {
    let mut last = Instant::now();
    let result = (|| loop {
        let wait = CHECKPOINT_EVERY.saturating_sub(last.elapsed());
        match rx.recv_timeout(wait) {
            Ok(Input::Frame {
                header,
                publisher,
                payload,
            }) => writer.frame(&header, &payload, publisher)?,
            Ok(Input::Fix(fix)) => writer.fix(&fix)?,
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Ok(()),
        }
        if last.elapsed() >= CHECKPOINT_EVERY {
            last = Instant::now();
            writer.checkpoint()?;
        }
    })();
    if let Err(e) = result {
        tracing::error!(
            event = events::RECORD_WRITE_FAILED,
            dir = %writer.dir().display(),
            error = %e,
            "recording stopped: the files hold what the last checkpoint described"
        );
        return Err(e);
    }
    writer.finish()
}
