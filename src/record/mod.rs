//! Recordings of the live inputs (`sonorient record`) and their bit-exact replay through
//! the daemon's own engine (`sonorient replay --recording`).
//!
//! A recording is a directory:
//!
//! - `chunk-NNNNNN.wav`: the frames' samples as received, 32-bit float, interleaved as
//!   WAVE requires; a new chunk every `record.chunk_s` and at every discontinuity (a
//!   sequence gap or restart, a timestamp more than 1 ms off the previous frame's end, a
//!   change of sample rate or channel count). Frames are never split.
//! - `frames.csv`: every frame received, in arrival order: its chunk (empty for a frame
//!   that could not go into a WAV, with the reason), publisher id and every header field,
//!   so that replay rebuilds the very same frames.
//! - `fixes.csv`: every fix received, every wire field exactly (f64 printed shortest
//!   round-trip), with its arrival position: the frames received before it.
//! - `fixes.nmea`: the same fixes as NMEA 0183 RMC and GGA, for other tools. NMEA rounds
//!   positions (about 2 mm) and times (1 ms) and loses the arrival order, so replay reads
//!   `fixes.csv` and falls back to the NMEA log only when the exact file is missing.
//! - `manifest.json`: format and version, the chunks, every gap, the counts, the config's
//!   `[array]`; rewritten about every second, so a killed recorder leaves a usable
//!   recording (`complete: false`, replayed up to its last checkpoint).
//!
//! Modules: [`manifest`] (the manifest), [`index`] (the two CSV logs), [`writer`] (the
//! chunking and the files), [`recorder`] (the iceoryx2 side), [`replay`] (the replay, after
//! the checks of `check`).

mod check;
pub mod index;
pub mod manifest;
pub mod recorder;
pub mod replay;
pub mod writer;

#[cfg(test)]
mod tests;

use std::path::PathBuf;

pub use manifest::Manifest;
pub use recorder::{record, RecordReport};
pub use replay::{replay_recording, RecordingReplayReport};
pub use writer::RecordingWriter;

/// Everything that goes wrong writing or reading a recording; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("{path}: cannot {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    #[error(
        "{dir} already holds a recording ({file} exists); record into a new or empty directory"
    )]
    Exists { dir: PathBuf, file: String },
    #[error("{path}: cannot write the WAV chunk: {source}")]
    WavWrite { path: PathBuf, source: hound::Error },
    #[error(transparent)]
    Wav(#[from] crate::formats::wav::WavError),
    #[error("{path}: {message}")]
    Manifest { path: PathBuf, message: String },
    #[error("{path}, line {line}, column `{column}`: {message}")]
    Index {
        path: PathBuf,
        line: usize,
        column: String,
        message: String,
    },
    /// The files disagree with each other (the index with a chunk, the manifest with the
    /// index).
    #[error("{path}: {message}")]
    Inconsistent { path: PathBuf, message: String },
    #[error(transparent)]
    Track(#[from] crate::formats::nmea::TrackError),
    #[error(transparent)]
    Orientation(#[from] crate::orientation::OrientationError),
    #[error(transparent)]
    Ingest(#[from] crate::live::ingest::IngestError),
    #[error(
        "{dir}: no chunk has the config's array.channels = {expected} channels (the \
         recording has {found}); replay with the config it was recorded for"
    )]
    ChannelCount {
        dir: PathBuf,
        expected: usize,
        found: String,
    },
    #[error(
        "{dir}: no frequency has the two pairs an estimate needs ({frames} frames, {bearings} \
         bearings, {fixes} fixes accepted, {pairs} pairs)"
    )]
    NoPairs {
        dir: PathBuf,
        frames: u64,
        bearings: u64,
        fixes: u64,
        pairs: u64,
    },
    #[error("recorder thread: {0}")]
    Thread(String),
    #[error("tokio runtime: {0}")]
    Runtime(std::io::Error),
}

impl RecordingError {
    pub(crate) fn io(
        path: &std::path::Path,
        action: &'static str,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| RecordingError::Io {
            path,
            action,
            source,
        }
    }
}
