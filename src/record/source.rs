//! A recording made by `sonorient record` as a source: every frame rebuilt as it arrived,
//! its header from `frames.csv` (publisher id, sequence, timestamp, rate), its payload
//! read back from its WAV chunk at the recorded boundaries (float samples exactly as
//! received); a frame the recorder could not put into a WAV comes with its header and a
//! zero payload of the received length, which the pipeline refuses for the same reason
//! the daemon did. The fixes come from `fixes.csv` in arrival order, each before the
//! frame it preceded. Everything is checked (`check`) before the first input. (Here, not
//! in `sources/`: it reads the recording format, and the recorder uses `sources`.)

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::check::{check, Checked};
use super::error::RecordingError;
use super::index::{FixRow, FrameRow, Placement, FRAMES_FILE};
use super::manifest::Manifest;
use crate::config::Config;
use crate::formats::nmea::read::NmeaStats;
use crate::formats::wav::WavFrames;
use crate::pipeline::Arrival;
use crate::sources::wire_input::{fix_arrival, frame_arrival};
use crate::sources::{ns_since, Source};

/// The source; see the module documentation.
pub struct RecordingSource {
    dir: PathBuf,
    manifest: Manifest,
    rows: Vec<FrameRow>,
    fixes: Vec<FixRow>,
    fixes_from: String,
    nmea: Option<NmeaStats>,
    next_row: usize,
    next_fix: usize,
    chunk: Option<(usize, WavFrames)>,
    block: Vec<f32>,
    read_ns: u64,
}

impl RecordingSource {
    /// Reads and checks the recording in `dir` against `config`.
    pub fn open(config: &Config, dir: &Path) -> Result<RecordingSource, RecordingError> {
        let Checked {
            manifest,
            rows,
            fixes,
            fixes_from,
            nmea,
        } = check(config, dir)?;
        Ok(RecordingSource {
            dir: dir.to_path_buf(),
            manifest,
            rows,
            fixes,
            fixes_from,
            nmea,
            next_row: 0,
            next_fix: 0,
            chunk: None,
            block: Vec::new(),
            read_ns: 0,
        })
    }

    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }
    /// Rows of `frames.csv`: every frame received.
    pub fn frames(&self) -> u64 {
        self.rows.len() as u64
    }
    /// Fixes of the recording.
    pub fn fixes(&self) -> u64 {
        self.fixes.len() as u64
    }
    /// Where the fixes came from, for a person.
    pub fn fixes_from(&self) -> &str {
        &self.fixes_from
    }
    /// Only when the fixes came from `fixes.nmea`.
    pub fn nmea_stats(&self) -> Option<&NmeaStats> {
        self.nmea.as_ref()
    }
    /// Time spent reading the chunks, ns.
    pub fn read_ns(&self) -> u64 {
        self.read_ns
    }
}

impl Source for RecordingSource {
    type Error = RecordingError;

    fn next_arrival(&mut self) -> Result<Option<Arrival<'_>>, RecordingError> {
        let i = self.next_row;
        // The fixes received before frame i (all that are left after the last frame).
        if let Some(fix) = self.fixes.get(self.next_fix) {
            if i >= self.rows.len() || fix.after_frames <= i as u64 {
                self.next_fix += 1;
                return Ok(Some(fix_arrival(&fix.fix)));
            }
        }
        let Some(row) = self.rows.get(i) else {
            return Ok(None);
        };
        self.next_row += 1;
        let spc = row.header.samples_per_channel as usize;
        match row.placement {
            Placement::Chunk(k) => {
                let file = &self.manifest.chunks[k].file;
                if self.chunk.as_ref().is_none_or(|(open, _)| *open != k) {
                    self.chunk = Some((k, WavFrames::open(&self.dir.join(file))?));
                }
                if let Some((_, wav)) = self.chunk.as_mut() {
                    let t = Instant::now();
                    let got = wav.read_frame(spc, &mut self.block)?;
                    self.read_ns += ns_since(t);
                    if got != spc {
                        return Err(RecordingError::Inconsistent {
                            path: self.dir.join(file),
                            message: format!(
                                "ends inside the frame of {FRAMES_FILE} line {}: {got} of its \
                                 {spc} samples per channel are there",
                                i + 2
                            ),
                        });
                    }
                }
            }
            Placement::Skipped(_) => {
                self.block.clear();
                self.block.resize(row.payload_len as usize, 0.0f32);
            }
        }
        Ok(Some(frame_arrival(&row.header, &self.block, row.publisher)))
    }

    fn progress(&self) -> (u64, u64) {
        (self.next_row as u64, self.rows.len() as u64)
    }
}
