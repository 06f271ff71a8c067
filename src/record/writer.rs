//! The recording's files, written as the frames and fixes arrive: the WAV chunks (cut at
//! `record.chunk_s` and at every discontinuity), the two exact logs, the NMEA log and the
//! manifest. No iceoryx2 here: the recorder's writer thread drives it, and so do tests.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::error::RecordingError;
use super::index::{
    FixRow, FrameRow, Placement, SkipReason, FIXES_FILE, FIXES_HEADER, FRAMES_FILE, FRAMES_HEADER,
    NMEA_FILE,
};
use super::manifest::{Chunk, ChunkStart, Counts, Gap, Manifest, FORMAT, MANIFEST_FILE, VERSION};
use crate::base::events;
use crate::base::time::{format_rfc3339_ns, sample_time_ns};
use crate::bearing::DISCONTINUITY_TOLERANCE_NS;
use crate::config::Config;
use crate::pipeline::sequence::{SequenceEvent, SequenceTracker, Throttle};
use crate::wire::{SonorientFrameHeader, SonorientGpsFix};
use crate::{base::fix::Fix, formats::nmea::write as nmea_out};

pub use super::index::MAX_CHUNK_DATA_BYTES;

/// A log file written line by line through a buffer.
struct LogFile {
    path: PathBuf,
    out: BufWriter<File>,
}

impl LogFile {
    fn create(dir: &Path, name: &str, header: Option<&str>) -> Result<LogFile, RecordingError> {
        let path = dir.join(name);
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(RecordingError::io(&path, "create it"))?;
        let mut log = LogFile {
            path,
            out: BufWriter::new(file),
        };
        if let Some(h) = header {
            log.line(h)?;
        }
        Ok(log)
    }

    fn line(&mut self, text: &str) -> Result<(), RecordingError> {
        writeln!(self.out, "{text}").map_err(RecordingError::io(&self.path, "write it"))
    }

    /// NMEA ends its sentences with CRLF.
    fn sentence(&mut self, text: &str) -> Result<(), RecordingError> {
        write!(self.out, "{text}\r\n").map_err(RecordingError::io(&self.path, "write it"))
    }

    fn flush(&mut self) -> Result<(), RecordingError> {
        self.out
            .flush()
            .map_err(RecordingError::io(&self.path, "write it"))
    }

    fn sync(&mut self) -> Result<(), RecordingError> {
        self.flush()?;
        self.out
            .get_ref()
            .sync_all()
            .map_err(RecordingError::io(&self.path, "sync it"))
    }
}

/// The chunk being written (its manifest entry is the last of `manifest.chunks`).
struct OpenChunk {
    path: PathBuf,
    wav: hound::WavWriter<BufWriter<File>>,
    data_bytes: u64,
}

/// Writes one recording; see the module documentation of [`super`] for the layout.
pub struct RecordingWriter {
    dir: PathBuf,
    chunk_s: f64,
    manifest: Manifest,
    open: Option<OpenChunk>,
    /// A sequence gap or restart seen on a skipped frame: the next written frame starts
    /// a chunk (its samples do not continue the previous ones).
    pending_start: Option<ChunkStart>,
    frames: LogFile,
    fixes: LogFile,
    nmea: LogFile,
    sequences: SequenceTracker,
    lost_warning: Throttle,
    skip_warning: Throttle,
}

/// Names a recording uses: a directory holding any of them is refused.
fn is_recording_file(name: &str) -> bool {
    [MANIFEST_FILE, FRAMES_FILE, FIXES_FILE, NMEA_FILE].contains(&name)
        || name.starts_with(MANIFEST_FILE)
        || (name.starts_with("chunk-") && name.ends_with(".wav"))
}

fn now_utc() -> String {
    chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Millis, true)
}

impl RecordingWriter {
    /// Refuses a directory that already holds a recording (a missing one is fine).
    pub fn check_dir(dir: &Path) -> Result<(), RecordingError> {
        let entries = match std::fs::read_dir(dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(RecordingError::io(dir, "list it")(e)),
        };
        for entry in entries {
            let entry = entry.map_err(RecordingError::io(dir, "list it"))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if is_recording_file(&name) {
                return Err(RecordingError::Exists {
                    dir: dir.to_path_buf(),
                    file: name,
                });
            }
        }
        Ok(())
    }

    /// Starts a recording in `dir` (created if missing); refuses a directory that already
    /// holds one.
    pub fn create(dir: &Path, config: &Config) -> Result<RecordingWriter, RecordingError> {
        RecordingWriter::check_dir(dir)?;
        std::fs::create_dir_all(dir).map_err(RecordingError::io(dir, "create the directory"))?;
        let started = now_utc();
        let manifest = Manifest {
            format: FORMAT.into(),
            version: VERSION,
            complete: false,
            started_utc: started.clone(),
            updated_utc: started,
            service_root: config.live.service_root.clone(),
            chunk_s: config.record.chunk_s,
            chunks: Vec::new(),
            gaps: Vec::new(),
            counts: Counts::default(),
            array: config.array.clone(),
        };
        let writer = RecordingWriter {
            dir: dir.to_path_buf(),
            chunk_s: config.record.chunk_s,
            frames: LogFile::create(dir, FRAMES_FILE, Some(FRAMES_HEADER))?,
            fixes: LogFile::create(dir, FIXES_FILE, Some(FIXES_HEADER))?,
            nmea: LogFile::create(dir, NMEA_FILE, None)?,
            manifest,
            open: None,
            pending_start: None,
            sequences: SequenceTracker::default(),
            lost_warning: Throttle::default(),
            skip_warning: Throttle::default(),
        };
        writer.manifest.save(dir)?;
        Ok(writer)
    }

    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// One frame as received (channel-major payload), from `publisher`.
    pub fn frame(
        &mut self,
        header: &SonorientFrameHeader,
        payload: &[f32],
        publisher: u128,
    ) -> Result<(), RecordingError> {
        let row_index = self.manifest.counts.frames_received;
        self.manifest.counts.frames_received += 1;
        let mut start = self.sequence(header, publisher, row_index);
        let row = |placement| FrameRow {
            placement,
            publisher,
            header: *header,
            payload_len: payload.len() as u64,
        };

        if let Some(reason) = SkipReason::of(header, payload.len()) {
            let counts = &mut self.manifest.counts;
            counts.frames_skipped += 1;
            counts.skipped.add(reason);
            if let Some(count) = self.skip_warning.hit(Instant::now()) {
                tracing::warn!(
                    event = events::FRAME_SKIPPED,
                    reason = reason.name(),
                    count,
                    sequence = header.sequence,
                    timestamp_ns = header.timestamp_ns,
                    payload_len = payload.len(),
                    "frames that cannot go into a WAV chunk: listed in frames.csv, counted in \
                     the manifest ({count} since the last report)"
                );
            }
            self.pending_start = self.pending_start.or(start);
            return self.frames.line(&row(Placement::Skipped(reason)).to_line());
        }
        start = start.or(self.pending_start.take());

        let fs = header.sample_rate_hz;
        let channels = header.channels;
        let frame_bytes = payload.len() as u64 * 4;
        let current = self.open.as_ref().and_then(|open| {
            let c = self.manifest.chunks.last()?;
            Some((
                c.sample_rate_hz,
                c.channels,
                c.first_sample_ns,
                c.samples,
                open.data_bytes,
            ))
        });
        match current {
            Some((rate, chans, _, _, _)) if rate.to_bits() != fs.to_bits() || chans != channels => {
                self.manifest.counts.format_changes += 1;
                self.manifest.gaps.push(Gap::FormatChange {
                    frame: row_index,
                    from_sample_rate_hz: rate,
                    to_sample_rate_hz: fs,
                    from_channels: chans,
                    to_channels: channels,
                });
                start = start.or(Some(ChunkStart::FormatChange));
            }
            Some((_, _, first_ns, samples, data_bytes)) if start.is_none() => {
                let expected = sample_time_ns(first_ns, samples, fs);
                if (i128::from(header.timestamp_ns) - i128::from(expected)).abs()
                    > i128::from(DISCONTINUITY_TOLERANCE_NS)
                {
                    self.manifest.counts.time_jumps += 1;
                    self.manifest.gaps.push(Gap::TimeJump {
                        frame: row_index,
                        expected_ns: expected,
                        found_ns: header.timestamp_ns,
                    });
                    tracing::warn!(
                        event = events::TIME_JUMP,
                        expected_ns = expected,
                        found_ns = header.timestamp_ns,
                        "frame timestamp does not continue the previous frame: new chunk"
                    );
                    start = Some(ChunkStart::TimeJump);
                } else if samples as f64 >= self.chunk_s * fs {
                    start = Some(ChunkStart::Length);
                } else if data_bytes + frame_bytes > MAX_CHUNK_DATA_BYTES {
                    start = Some(ChunkStart::Size);
                }
            }
            Some(_) => {}
            None => start = start.or(Some(ChunkStart::Start)),
        }
        if let Some(reason) = start {
            self.start_chunk(reason, header)?;
        }

        let index = self.manifest.chunks.len() - 1;
        let Some(open) = self.open.as_mut() else {
            return Err(RecordingError::Thread(
                "no open chunk after starting one".into(),
            ));
        };
        let spc = header.samples_per_channel as usize;
        let n = channels as usize;
        // WAVE interleaves: every channel's sample s, then s + 1.
        for s in 0..spc {
            for c in 0..n {
                open.wav
                    .write_sample(payload[c * spc + s])
                    .map_err(|source| RecordingError::WavWrite {
                        path: open.path.clone(),
                        source,
                    })?;
            }
        }
        open.data_bytes += frame_bytes;
        if let Some(c) = self.manifest.chunks.last_mut() {
            c.samples += spc as u64;
            c.frames += 1;
        }
        let counts = &mut self.manifest.counts;
        counts.frames_written += 1;
        counts.samples_written += spc as u64;
        self.frames.line(&row(Placement::Chunk(index)).to_line())
    }

    /// The sequence event of a frame: gaps and restarts are listed, lost frames said.
    fn sequence(
        &mut self,
        header: &SonorientFrameHeader,
        publisher: u128,
        row_index: u64,
    ) -> Option<ChunkStart> {
        let counts = &mut self.manifest.counts;
        match self.sequences.observe(publisher, header.sequence) {
            SequenceEvent::InOrder => None,
            SequenceEvent::Gap(lost) => {
                counts.frames_lost += lost;
                counts.sequence_gaps += 1;
                self.manifest.gaps.push(Gap::SequenceGap {
                    frame: row_index,
                    publisher: publisher.to_string(),
                    sequence: header.sequence,
                    lost,
                });
                if let Some(gaps) = self.lost_warning.hit(Instant::now()) {
                    tracing::error!(
                        event = events::FRAMES_LOST,
                        lost,
                        sequence = header.sequence,
                        gaps,
                        total_lost = counts.frames_lost,
                        "frames lost before this one (sequence gap): the recording misses \
                         them ({gaps} gaps since the last report, {} frames lost in all)",
                        counts.frames_lost
                    );
                }
                Some(ChunkStart::SequenceGap)
            }
            SequenceEvent::Restart => {
                counts.restarts += 1;
                self.manifest.gaps.push(Gap::Restart {
                    frame: row_index,
                    publisher: publisher.to_string(),
                    sequence: header.sequence,
                });
                tracing::info!(
                    event = events::STREAM_RESTART,
                    sequence = header.sequence,
                    "frame stream restarted (new or restarted publisher): new chunk"
                );
                Some(ChunkStart::Restart)
            }
        }
    }

    fn start_chunk(
        &mut self,
        reason: ChunkStart,
        header: &SonorientFrameHeader,
    ) -> Result<(), RecordingError> {
        self.close_chunk()?;
        let index = self.manifest.chunks.len();
        let file = format!("chunk-{index:06}.wav");
        let path = self.dir.join(&file);
        let spec = hound::WavSpec {
            channels: header.channels as u16,
            // Rounded (WAV holds an integer rate); the manifest has the exact one.
            sample_rate: header.sample_rate_hz.round() as u32,
            bits_per_sample: 32,
            sample_format: hound::SampleFormat::Float,
        };
        let wav =
            hound::WavWriter::create(&path, spec).map_err(|source| RecordingError::WavWrite {
                path: path.clone(),
                source,
            })?;
        tracing::info!(
            event = events::CHUNK_STARTED,
            file = %file,
            started_by = ?reason,
            first_sample_ns = header.timestamp_ns,
            sample_rate_hz = header.sample_rate_hz,
            channels = header.channels,
        );
        self.manifest.chunks.push(Chunk {
            file,
            started_by: reason,
            first_sample_ns: header.timestamp_ns,
            first_sample_utc: format_rfc3339_ns(header.timestamp_ns),
            sample_rate_hz: header.sample_rate_hz,
            channels: header.channels,
            samples: 0,
            frames: 0,
        });
        self.open = Some(OpenChunk {
            path,
            wav,
            data_bytes: 0,
        });
        Ok(())
    }

    fn close_chunk(&mut self) -> Result<(), RecordingError> {
        if let Some(open) = self.open.take() {
            open.wav
                .finalize()
                .map_err(|source| RecordingError::WavWrite {
                    path: open.path,
                    source,
                })?;
        }
        Ok(())
    }

    /// One fix as received: after the frames received so far.
    pub fn fix(&mut self, fix: &SonorientGpsFix) -> Result<(), RecordingError> {
        let row = FixRow {
            after_frames: self.manifest.counts.frames_received,
            fix: *fix,
        };
        self.fixes.line(&row.to_line())?;
        self.manifest.counts.fixes_received += 1;
        let (lat, lon) = (fix.latitude_deg, fix.longitude_deg);
        if lat.is_finite() && lon.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0 {
            let f = Fix::from(fix);
            self.nmea.sentence(&nmea_out::rmc_sentence(&f))?;
            self.nmea.sentence(&nmea_out::gga_sentence(&f))?;
        } else {
            // NMEA cannot carry it; fixes.csv has it.
            self.manifest.counts.fixes_not_in_nmea += 1;
        }
        Ok(())
    }

    /// Makes everything written so far readable: the open chunk's header updated, the
    /// logs flushed, the manifest rewritten.
    pub fn checkpoint(&mut self) -> Result<(), RecordingError> {
        if let Some(open) = self.open.as_mut() {
            open.wav
                .flush()
                .map_err(|source| RecordingError::WavWrite {
                    path: open.path.clone(),
                    source,
                })?;
        }
        self.frames.flush()?;
        self.fixes.flush()?;
        self.nmea.flush()?;
        self.manifest.updated_utc = now_utc();
        self.manifest.save(&self.dir)
    }

    /// Ends the recording: the last chunk finalised, every file synced, the manifest
    /// marked complete.
    pub fn finish(mut self) -> Result<Manifest, RecordingError> {
        self.close_chunk()?;
        self.frames.sync()?;
        self.fixes.sync()?;
        self.nmea.sync()?;
        self.manifest.complete = true;
        self.manifest.updated_utc = now_utc();
        self.manifest.save(&self.dir)?;
        Ok(self.manifest)
    }
}
