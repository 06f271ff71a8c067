//! `manifest.json`: what a recording holds (versioned: `format = "sonorient-recording"`,
//! `version = 1`). Written by the recorder about every second and at the end (`complete`),
//! read first by replay.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::RecordingError;
use super::index::SkipReason;
use crate::config::ArrayConfig;

pub const MANIFEST_FILE: &str = "manifest.json";
pub const FORMAT: &str = "sonorient-recording";
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    /// The recorder stopped cleanly; false while it records, or after it was killed (the
    /// files then hold up to the last checkpoint described here, perhaps a little more).
    pub complete: bool,
    /// Wall-clock UTC of the recorder's start and of this manifest.
    pub started_utc: String,
    pub updated_utc: String,
    /// The iceoryx2 services recorded: `{service_root}/frames` and `/gps`.
    pub service_root: String,
    pub chunk_s: f64,
    /// In recording order; the frames of chunk i come before those of chunk i + 1.
    pub chunks: Vec<Chunk>,
    /// Every discontinuity seen, in order.
    pub gaps: Vec<Gap>,
    pub counts: Counts,
    /// The config's `[array]` at recording time, for reference.
    pub array: ArrayConfig,
}

/// One WAV chunk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chunk {
    /// File name inside the recording directory.
    pub file: String,
    pub started_by: ChunkStart,
    /// UTC ns (and RFC 3339) of the chunk's first sample: its first frame's timestamp.
    pub first_sample_ns: i64,
    pub first_sample_utc: String,
    /// Exactly as the frames said (the WAV header holds it rounded to an integer).
    pub sample_rate_hz: f64,
    pub channels: u32,
    /// Samples per channel.
    pub samples: u64,
    pub frames: u64,
}

/// Why a chunk began.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChunkStart {
    /// The first frame.
    Start,
    /// The previous chunk reached `chunk_s`.
    Length,
    /// The previous chunk reached the WAV size limit (4 GiB).
    Size,
    SequenceGap,
    Restart,
    TimeJump,
    FormatChange,
}

/// A discontinuity. `frame` is the frame's 0-based row in `frames.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Gap {
    /// Frames lost before this one: its sequence is `lost + 1` past the publisher's last.
    SequenceGap {
        frame: u64,
        publisher: String,
        sequence: u64,
        lost: u64,
    },
    /// A new publisher, or one whose sequence went back.
    Restart {
        frame: u64,
        publisher: String,
        sequence: u64,
    },
    /// The timestamp does not continue the previous frame (more than 1 ms off).
    TimeJump {
        frame: u64,
        expected_ns: i64,
        found_ns: i64,
    },
    /// The sample rate or channel count changed.
    FormatChange {
        frame: u64,
        from_sample_rate_hz: f64,
        to_sample_rate_hz: f64,
        from_channels: u32,
        to_channels: u32,
    },
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Counts {
    /// Rows of `frames.csv`: every frame received, written or skipped.
    pub frames_received: u64,
    pub frames_written: u64,
    /// Frames that could not go into a WAV (by reason in `skipped`); replay still feeds
    /// their headers to the pipeline, which refuses them as the daemon did.
    pub frames_skipped: u64,
    pub skipped: SkipCounts,
    /// Frames lost: the sum of the sequence gaps.
    pub frames_lost: u64,
    pub sequence_gaps: u64,
    pub restarts: u64,
    pub time_jumps: u64,
    pub format_changes: u64,
    /// Samples per channel written, over all chunks.
    pub samples_written: u64,
    /// Rows of `fixes.csv`.
    pub fixes_received: u64,
    /// Fixes left out of `fixes.nmea` (no valid position to print); all are in fixes.csv.
    pub fixes_not_in_nmea: u64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkipCounts {
    pub layout_version: u64,
    pub empty: u64,
    pub length: u64,
    pub channels: u64,
    pub sample_rate: u64,
    pub size: u64,
}

impl SkipCounts {
    pub fn add(&mut self, reason: SkipReason) {
        match reason {
            SkipReason::LayoutVersion => self.layout_version += 1,
            SkipReason::Empty => self.empty += 1,
            SkipReason::Length => self.length += 1,
            SkipReason::Channels => self.channels += 1,
            SkipReason::SampleRate => self.sample_rate += 1,
            SkipReason::Size => self.size += 1,
        }
    }
}

/// A chunk file name is a plain name inside the directory.
fn plain_file_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(['/', '\\'])
        && Path::new(name).file_name().is_some_and(|f| f == name)
}

impl Manifest {
    pub fn path(dir: &Path) -> PathBuf {
        dir.join(MANIFEST_FILE)
    }

    /// Reads and checks `dir/manifest.json`: format and version first (another version's
    /// layout is not parsed as this one), then every key, then its own consistency.
    pub fn load(dir: &Path) -> Result<Manifest, RecordingError> {
        let path = Manifest::path(dir);
        let text = std::fs::read_to_string(&path).map_err(|source| RecordingError::Io {
            path: path.clone(),
            action: if source.kind() == std::io::ErrorKind::NotFound {
                "read it (not a recording made by `sonorient record`?)"
            } else {
                "read it"
            },
            source,
        })?;
        Manifest::parse(&text, &path)
    }

    /// Parses manifest text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Manifest, RecordingError> {
        let bad = |message: String| RecordingError::Manifest {
            path: path.to_path_buf(),
            message,
        };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
        match value.get("format").and_then(|f| f.as_str()) {
            Some(FORMAT) => {}
            Some(other) => {
                return Err(bad(format!(
                    "key `format`: \"{other}\", expected \"{FORMAT}\""
                )))
            }
            None => return Err(bad(format!("key `format`: missing, expected \"{FORMAT}\""))),
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(VERSION) => {}
            Some(v) => {
                return Err(bad(format!(
                    "key `version`: {v}; this sonorient reads version {VERSION}"
                )))
            }
            None => return Err(bad("key `version`: missing or not an integer".into())),
        }
        let manifest: Manifest = serde_json::from_value(value).map_err(|e| bad(format!("{e}")))?;
        manifest.check(path)?;
        Ok(manifest)
    }

    fn check(&self, path: &Path) -> Result<(), RecordingError> {
        let bad = |key: String, message: String| RecordingError::Manifest {
            path: path.to_path_buf(),
            message: format!("key `{key}`: {message}"),
        };
        let mut names = std::collections::HashSet::new();
        for (i, c) in self.chunks.iter().enumerate() {
            if !plain_file_name(&c.file) {
                return Err(bad(
                    format!("chunks[{i}].file"),
                    format!("\"{}\" is not a file name inside the recording", c.file),
                ));
            }
            if !names.insert(c.file.as_str()) {
                return Err(bad(
                    format!("chunks[{i}].file"),
                    format!("\"{}\" is listed twice", c.file),
                ));
            }
            if !(c.sample_rate_hz.is_finite() && c.sample_rate_hz > 0.0) {
                return Err(bad(
                    format!("chunks[{i}].sample_rate_hz"),
                    format!("{} is not a sample rate", c.sample_rate_hz),
                ));
            }
            if c.channels == 0 {
                return Err(bad(format!("chunks[{i}].channels"), "is 0".into()));
            }
        }
        let frames: u64 = self.chunks.iter().map(|c| c.frames).sum();
        if frames != self.counts.frames_written {
            return Err(bad(
                "counts.frames_written".into(),
                format!(
                    "{} but the chunks hold {frames} frames",
                    self.counts.frames_written
                ),
            ));
        }
        if self.counts.frames_written + self.counts.frames_skipped != self.counts.frames_received {
            return Err(bad(
                "counts.frames_received".into(),
                format!(
                    "{} is not frames_written {} + frames_skipped {}",
                    self.counts.frames_received,
                    self.counts.frames_written,
                    self.counts.frames_skipped
                ),
            ));
        }
        Ok(())
    }

    /// Writes `dir/manifest.json` atomically (a temporary file renamed over it), so that
    /// a recorder killed while writing leaves the previous manifest whole.
    pub fn save(&self, dir: &Path) -> Result<(), RecordingError> {
        let path = Manifest::path(dir);
        let tmp = dir.join(format!("{MANIFEST_FILE}.tmp"));
        let text = serde_json::to_string_pretty(self).map_err(|e| RecordingError::Manifest {
            path: path.clone(),
            message: format!("cannot serialise: {e}"),
        })?;
        std::fs::write(&tmp, text + "\n").map_err(RecordingError::io(&tmp, "write it"))?;
        std::fs::rename(&tmp, &path).map_err(RecordingError::io(&path, "replace it"))
    }

    /// Samples per channel over all chunks.
    pub fn samples(&self) -> u64 {
        self.chunks.iter().map(|c| c.samples).sum()
    }
}
