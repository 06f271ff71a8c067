//! The checks `replay --recording` makes before the first input: the manifest, the frame
//! index and the fixes read and checked against each other and against every chunk's
//! header, so that a disagreement is an error naming the file (a missing or truncated
//! chunk, a manifest key, an index row), never a surprise half-way through.

use std::path::Path;

use super::error::RecordingError;
use super::index::{
    read_rows, FixRow, FrameRow, Placement, FIXES_FILE, FIXES_HEADER, FRAMES_FILE, FRAMES_HEADER,
    NMEA_FILE,
};
use super::manifest::{Chunk, Manifest};
use crate::base::events;
use crate::base::time::sample_time_ns;
use crate::config::Config;
use crate::formats::nmea::read::{read_nmea_file, NmeaStats};
use crate::formats::wav::{SampleEncoding, WavFrames};
use crate::wire::SonorientGpsFix;

/// The largest payload rebuilt for a skipped frame (f32 elements): more is no frame any
/// transport delivered, but a corrupt index.
const MAX_SKIPPED_PAYLOAD: u64 = 1 << 28;

/// What the checks leave for the feed.
pub(crate) struct Checked {
    pub manifest: Manifest,
    pub rows: Vec<FrameRow>,
    pub fixes: Vec<FixRow>,
    pub fixes_from: String,
    pub nmea: Option<NmeaStats>,
}

/// Reads the manifest, the index and the fixes and checks them against each other and
/// against every chunk's header, before anything is fed.
pub(crate) fn check(config: &Config, dir: &Path) -> Result<Checked, RecordingError> {
    let manifest = Manifest::load(dir)?;
    let manifest_path = Manifest::path(dir);
    if !manifest.complete {
        tracing::warn!(
            event = events::RECORDING_INCOMPLETE,
            dir = %dir.display(),
            updated_utc = %manifest.updated_utc,
            "the recording was not finalised (recorder killed?): replaying up to its last \
             checkpoint"
        );
    }
    if !manifest.chunks.is_empty()
        && !manifest
            .chunks
            .iter()
            .any(|c| c.channels as usize == config.array.channels)
    {
        let mut found: Vec<String> = manifest
            .chunks
            .iter()
            .map(|c| c.channels.to_string())
            .collect();
        found.dedup();
        return Err(RecordingError::ChannelCount {
            dir: dir.to_path_buf(),
            expected: config.array.channels,
            found: found.join(", "),
        });
    }

    let frames_path = dir.join(FRAMES_FILE);
    let received = manifest.counts.frames_received;
    let read = read_rows(
        &frames_path,
        FRAMES_HEADER,
        received as usize,
        FrameRow::parse,
    )?;
    if (read.rows.len() as u64) < received {
        return Err(RecordingError::Inconsistent {
            path: frames_path,
            message: format!(
                "{} rows, but {} counts {received} frames received: the index is truncated",
                read.rows.len(),
                manifest_path.display()
            ),
        });
    }
    if manifest.complete && read.beyond > 0 {
        return Err(RecordingError::Inconsistent {
            path: frames_path,
            message: format!(
                "{} rows more than the {received} frames {} counts",
                read.beyond,
                manifest_path.display()
            ),
        });
    }
    check_index(&manifest, &read.rows, &frames_path)?;
    check_times(&manifest, &read.rows, &manifest_path, &frames_path)?;
    check_array(&manifest, config, &manifest_path)?;
    for c in &manifest.chunks {
        check_chunk(dir, c, manifest.complete)?;
    }

    let fixes_path = dir.join(FIXES_FILE);
    let (fixes, fixes_from, nmea) = if fixes_path.exists() {
        let n = manifest.counts.fixes_received;
        let read = read_rows(&fixes_path, FIXES_HEADER, n as usize, FixRow::parse)?;
        if (read.rows.len() as u64) < n || (manifest.complete && read.beyond > 0) {
            return Err(RecordingError::Inconsistent {
                path: fixes_path,
                message: format!(
                    "{} rows (and {} more), but {} counts {n} fixes received",
                    read.rows.len(),
                    read.beyond,
                    manifest_path.display()
                ),
            });
        }
        let mut last = 0;
        for (i, f) in read.rows.iter().enumerate() {
            if f.after_frames < last || f.after_frames > received {
                return Err(RecordingError::Index {
                    path: fixes_path,
                    line: i + 2,
                    column: "after_frames".into(),
                    message: format!(
                        "{} is not between the previous row's {last} and the {received} \
                         frames received",
                        f.after_frames
                    ),
                });
            }
            last = f.after_frames;
        }
        (read.rows, FIXES_FILE.to_string(), None)
    } else {
        let nmea_path = dir.join(NMEA_FILE);
        if !nmea_path.exists() {
            return Err(RecordingError::Io {
                path: fixes_path,
                action: "read it (and there is no fixes.nmea either)",
                source: std::io::ErrorKind::NotFound.into(),
            });
        }
        tracing::warn!(
            event = events::FIXES_FROM_NMEA,
            path = %nmea_path.display(),
            "fixes.csv is missing: using fixes.nmea (positions and times rounded, arrival \
             order rebuilt from the times), so the result may differ from the daemon's"
        );
        let log = read_nmea_file(&nmea_path)?;
        let fixes = arrivals_from_times(&read.rows, &log.fixes);
        (
            fixes,
            format!("{NMEA_FILE} (rounded; arrival order from times)"),
            Some(log.stats),
        )
    };
    Ok(Checked {
        manifest,
        rows: read.rows,
        fixes,
        fixes_from,
        nmea,
    })
}

/// Without the exact log, a fix is placed before the first frame whose end is at or
/// after its time (as the file replay feeds them); the fixes in time order.
fn arrivals_from_times(rows: &[FrameRow], fixes: &[crate::base::fix::Fix]) -> Vec<FixRow> {
    let mut sorted: Vec<&crate::base::fix::Fix> = fixes.iter().collect();
    sorted.sort_by_key(|f| f.timestamp_ns);
    let mut out = Vec::with_capacity(sorted.len());
    let mut next = 0;
    for (i, row) in rows.iter().enumerate() {
        let h = &row.header;
        let end = sample_time_ns(
            h.timestamp_ns,
            u64::from(h.samples_per_channel),
            h.sample_rate_hz,
        );
        while next < sorted.len() && sorted[next].timestamp_ns <= end {
            out.push(FixRow {
                after_frames: i as u64,
                fix: SonorientGpsFix::from(sorted[next]),
            });
            next += 1;
        }
    }
    out.extend(sorted[next..].iter().map(|f| FixRow {
        after_frames: rows.len() as u64,
        fix: SonorientGpsFix::from(*f),
    }));
    out
}

/// Every written row names a chunk of the manifest, in order, with the chunk's format;
/// each chunk's rows add up to its frames and samples.
fn check_index(m: &Manifest, rows: &[FrameRow], path: &Path) -> Result<(), RecordingError> {
    let mut held = vec![(0u64, 0u64); m.chunks.len()];
    let mut last = 0;
    for (i, row) in rows.iter().enumerate() {
        let Placement::Chunk(k) = row.placement else {
            continue;
        };
        let line = i + 2;
        let bad = |column: &str, message: String| RecordingError::Index {
            path: path.to_path_buf(),
            line,
            column: column.into(),
            message,
        };
        let Some(c) = m.chunks.get(k) else {
            return Err(bad(
                "chunk",
                format!(
                    "chunk {k}, but the manifest lists {} chunks",
                    m.chunks.len()
                ),
            ));
        };
        if k < last {
            return Err(bad("chunk", format!("chunk {k} after chunk {last}")));
        }
        last = k;
        let h = &row.header;
        if h.channels != c.channels || h.sample_rate_hz.to_bits() != c.sample_rate_hz.to_bits() {
            return Err(bad(
                "channels",
                format!(
                    "{} channels at {} Hz, but chunk {k} ({}) is {} channels at {} Hz",
                    h.channels, h.sample_rate_hz, c.file, c.channels, c.sample_rate_hz
                ),
            ));
        }
        if row.payload_len != u64::from(h.channels) * u64::from(h.samples_per_channel) {
            return Err(bad(
                "payload_len",
                format!(
                    "{} is not channels x samples_per_channel of a written frame",
                    row.payload_len
                ),
            ));
        }
        held[k].0 += 1;
        held[k].1 += u64::from(h.samples_per_channel);
    }
    for (i, row) in rows.iter().enumerate() {
        if matches!(row.placement, Placement::Skipped(_)) && row.payload_len > MAX_SKIPPED_PAYLOAD {
            return Err(RecordingError::Index {
                path: path.to_path_buf(),
                line: i + 2,
                column: "payload_len".into(),
                message: format!("{} exceeds {MAX_SKIPPED_PAYLOAD}", row.payload_len),
            });
        }
    }
    for (c, &(frames, samples)) in m.chunks.iter().zip(&held) {
        if (frames, samples) != (c.frames, c.samples) {
            return Err(RecordingError::Inconsistent {
                path: path.to_path_buf(),
                message: format!(
                    "lists {frames} frames of {samples} samples per channel in {}, the \
                     manifest {} frames of {}",
                    c.file, c.frames, c.samples
                ),
            });
        }
    }
    Ok(())
}

/// The manifest's times agree with the index (issue 11 item 11): every chunk's
/// `first_sample_ns` is the timestamp of its first row in `frames.csv`, its
/// `first_sample_utc` the same instant, and the chunks follow each other in time. A
/// reordered `chunks[]`, a shifted or extreme time, or a wrong date is an error naming
/// the key.
fn check_times(
    m: &Manifest,
    rows: &[FrameRow],
    manifest_path: &Path,
    frames_path: &Path,
) -> Result<(), RecordingError> {
    let bad = |key: String, message: String| RecordingError::Manifest {
        path: manifest_path.to_path_buf(),
        message: format!("key `{key}`: {message}"),
    };
    let mut first_row: Vec<Option<usize>> = vec![None; m.chunks.len()];
    for (i, row) in rows.iter().enumerate() {
        if let Placement::Chunk(k) = row.placement {
            if let Some(slot) = first_row.get_mut(k) {
                slot.get_or_insert(i);
            }
        }
    }
    let mut previous: Option<i64> = None;
    for (k, c) in m.chunks.iter().enumerate() {
        match crate::base::time::parse_rfc3339_ns(&c.first_sample_utc) {
            Ok(ns) if ns == c.first_sample_ns => {}
            Ok(ns) => {
                return Err(bad(
                    format!("chunks[{k}].first_sample_utc"),
                    format!(
                        "\"{}\" is {ns} ns, but first_sample_ns is {}",
                        c.first_sample_utc, c.first_sample_ns
                    ),
                ))
            }
            Err(e) => {
                return Err(bad(
                    format!("chunks[{k}].first_sample_utc"),
                    format!("\"{}\": {e}", c.first_sample_utc),
                ))
            }
        }
        if let Some(i) = first_row[k] {
            let stamped = rows[i].header.timestamp_ns;
            if stamped != c.first_sample_ns {
                return Err(bad(
                    format!("chunks[{k}].first_sample_ns"),
                    format!(
                        "{} ({}), but the chunk's first frame in {} (line {}) is stamped {stamped} \
                         ({}): the manifest does not describe these frames (chunks reordered or \
                         times edited?)",
                        c.first_sample_ns,
                        c.first_sample_utc,
                        frames_path.display(),
                        i + 2,
                        crate::base::time::format_rfc3339_ns(stamped)
                    ),
                ));
            }
        }
        if let Some(p) = previous {
            if c.first_sample_ns <= p {
                return Err(bad(
                    format!("chunks[{k}].first_sample_ns"),
                    format!(
                        "{} is not after the previous chunk's {p}: chunks are in recording order",
                        c.first_sample_ns
                    ),
                ));
            }
        }
        previous = Some(c.first_sample_ns);
    }
    Ok(())
}

/// The manifest's `[array]` against the config's (issue 11 item 11): `channels` is the
/// layout of the recorded frames, so a difference is an error; the geometry (position,
/// first_channel, sensors, spacing, sound speed) is a description a replay may rightly
/// correct (a surveyed position or spacing), so a difference is a warning naming each
/// field and both values, and the config's is used.
fn check_array(m: &Manifest, config: &Config, manifest_path: &Path) -> Result<(), RecordingError> {
    let (rec, cfg) = (&m.array, &config.array);
    if rec.channels != cfg.channels {
        return Err(RecordingError::Manifest {
            path: manifest_path.to_path_buf(),
            message: format!(
                "key `array.channels`: the recording was made with {} channels, the config \
                 says {}",
                rec.channels, cfg.channels
            ),
        });
    }
    let fields = [
        (
            "latitude_deg",
            rec.latitude_deg.to_string(),
            cfg.latitude_deg.to_string(),
        ),
        (
            "longitude_deg",
            rec.longitude_deg.to_string(),
            cfg.longitude_deg.to_string(),
        ),
        (
            "first_channel",
            rec.first_channel.to_string(),
            cfg.first_channel.to_string(),
        ),
        ("sensors", rec.sensors.to_string(), cfg.sensors.to_string()),
        (
            "spacing_m",
            rec.spacing_m.to_string(),
            cfg.spacing_m.to_string(),
        ),
        (
            "sound_speed_mps",
            rec.sound_speed_mps.to_string(),
            cfg.sound_speed_mps.to_string(),
        ),
    ];
    let differs: Vec<String> = fields
        .iter()
        .filter(|(_, a, b)| a != b)
        .map(|(name, a, b)| format!("{name}: recorded {a}, config {b}"))
        .collect();
    if !differs.is_empty() {
        tracing::warn!(
            event = events::RECORDING_ARRAY_DIFFERS,
            manifest = %manifest_path.display(),
            "the recording's [array] differs from the config's, which the replay uses: {}",
            differs.join("; ")
        );
    }
    Ok(())
}

/// The chunk file exists, is the chunk's format and holds its samples (exactly, once the
/// recording is complete; at least, after a kill, when it may hold more than the last
/// checkpoint described).
fn check_chunk(dir: &Path, c: &Chunk, complete: bool) -> Result<(), RecordingError> {
    let path = dir.join(&c.file);
    let wav = WavFrames::open(&path)?;
    let bad = |message: String| RecordingError::Inconsistent {
        path: path.clone(),
        message,
    };
    let format = wav.format();
    if format.encoding != SampleEncoding::Float || format.bits_per_sample != 32 {
        return Err(bad(format!("{format}, a recording holds 32-bit float")));
    }
    if wav.channels() != c.channels as usize || wav.sample_rate_hz() != c.sample_rate_hz.round() {
        return Err(bad(format!(
            "{} channels at {} Hz, the manifest says {} channels at {} Hz",
            wav.channels(),
            wav.sample_rate_hz(),
            c.channels,
            c.sample_rate_hz
        )));
    }
    let held = wav.samples_per_channel();
    if held < c.samples || (complete && held != c.samples) {
        return Err(bad(format!(
            "holds {held} samples per channel, the manifest and {FRAMES_FILE} {}{}",
            c.samples,
            if held < c.samples { " (truncated)" } else { "" }
        )));
    }
    Ok(())
}
