//! The one error of writing and reading recordings.

use std::path::PathBuf;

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
    Ingest(#[from] crate::sources::iceoryx2::ReceiveError),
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
        "{dir}: no estimate ({frames} frames, {bearings} bearings, {fixes} fixes accepted, \
         {pairs} inputs in the estimator): {reason}"
    )]
    NoPairs {
        dir: PathBuf,
        frames: u64,
        bearings: u64,
        fixes: u64,
        pairs: u64,
        reason: String,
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
