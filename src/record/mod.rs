//! Recordings of the live inputs (`sonorient record`); their bit-exact replay through the
//! pipeline is `replay::recording` (the recording as a source: `sources::recording`).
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
//! Modules, bottom up: [`error`], [`index`] (the two CSV logs), [`manifest`] (the
//! manifest), [`writer`] (the chunking and the files), [`recorder`] (the iceoryx2 side),
//! [`check`] (what a replay checks before the first input), [`source`] (a recording as the
//! pipeline's source).

pub mod check;
pub mod error;
pub mod index;
pub mod manifest;
pub mod recorder;
pub mod source;
pub mod writer;

#[cfg(test)]
mod tests;

pub use error::RecordingError;
pub use manifest::Manifest;
pub use recorder::{record, RecordReport};
pub use writer::RecordingWriter;
