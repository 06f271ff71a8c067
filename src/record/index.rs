//! The recording's exact logs, CSV with a header line, one row per input in arrival order.
//!
//! - `frames.csv`: `chunk` (the WAV chunk holding the samples; empty for a skipped frame),
//!   `publisher` (iceoryx2's id of the sender, decimal), every header field, `payload_len`
//!   (f32 elements received) and `skipped` (why the frame could not go into a WAV).
//! - `fixes.csv`: `after_frames` (frames received before the fix: where it arrived) and
//!   every field of the wire's `SonorientGpsFix`.
//!
//! Floats are printed with Rust's `{}` (the shortest text that parses back to the same
//! value), so every value parses back bit-identical (a NaN parses back as NaN, perhaps
//! with other payload bits: the pipeline treats every NaN alike).

use std::path::Path;

use super::error::RecordingError;
use crate::wire::{SonorientFrameHeader, SonorientGpsFix};

/// Data bytes a chunk may hold: the RIFF sizes are 32-bit, and the header needs a few
/// dozen bytes of the 4 GiB. (Here, below the writer: a frame larger is skipped.)
pub const MAX_CHUNK_DATA_BYTES: u64 = 0xFFFF_0000;

pub const FRAMES_FILE: &str = "frames.csv";
pub const FIXES_FILE: &str = "fixes.csv";
pub const NMEA_FILE: &str = "fixes.nmea";

pub const FRAMES_HEADER: &str = "chunk,publisher,sequence,timestamp_ns,samples_per_channel,\
channels,sample_rate_hz,layout_version,flags,payload_len,skipped";
pub const FIXES_HEADER: &str = "after_frames,layout_version,quality,timestamp_ns,latitude_deg,\
longitude_deg,hdop,source_id";

/// Why a frame could not go into a WAV chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SkipReason {
    /// A layout_version other than 1: the header's fields may mean something else.
    LayoutVersion,
    /// No channels or no samples.
    Empty,
    /// The payload is not channels x samples_per_channel long.
    Length,
    /// More channels than a WAV holds (65535).
    Channels,
    /// Not a finite rate in [1, 2^32) Hz, which a WAV header cannot hold.
    SampleRate,
    /// More data than a WAV chunk holds (4 GiB).
    Size,
}

impl SkipReason {
    pub fn name(self) -> &'static str {
        match self {
            SkipReason::LayoutVersion => "layout_version",
            SkipReason::Empty => "empty",
            SkipReason::Length => "length",
            SkipReason::Channels => "channels",
            SkipReason::SampleRate => "sample_rate",
            SkipReason::Size => "size",
        }
    }

    fn parse(text: &str) -> Option<SkipReason> {
        [
            SkipReason::LayoutVersion,
            SkipReason::Empty,
            SkipReason::Length,
            SkipReason::Channels,
            SkipReason::SampleRate,
            SkipReason::Size,
        ]
        .into_iter()
        .find(|r| r.name() == text)
    }

    /// Whether the frame can go into a WAV chunk.
    pub fn of(header: &SonorientFrameHeader, payload_len: usize) -> Option<SkipReason> {
        if header.layout_version != crate::wire::LAYOUT_VERSION {
            return Some(SkipReason::LayoutVersion);
        }
        if header.channels == 0 || header.samples_per_channel == 0 || payload_len == 0 {
            return Some(SkipReason::Empty);
        }
        let declared = (header.channels as usize).checked_mul(header.samples_per_channel as usize);
        if declared != Some(payload_len) {
            return Some(SkipReason::Length);
        }
        if header.channels > u32::from(u16::MAX) {
            return Some(SkipReason::Channels);
        }
        let fs = header.sample_rate_hz;
        if !(1.0..4_294_967_295.5).contains(&fs) {
            return Some(SkipReason::SampleRate);
        }
        if payload_len as u64 * 4 > MAX_CHUNK_DATA_BYTES {
            return Some(SkipReason::Size);
        }
        None
    }
}

/// Where a frame's samples went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// Chunk index in the manifest.
    Chunk(usize),
    Skipped(SkipReason),
}

/// One row of `frames.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRow {
    pub placement: Placement,
    pub publisher: u128,
    pub header: SonorientFrameHeader,
    pub payload_len: u64,
}

impl FrameRow {
    pub fn to_line(&self) -> String {
        let (chunk, skipped) = match self.placement {
            Placement::Chunk(i) => (i.to_string(), ""),
            Placement::Skipped(r) => (String::new(), r.name()),
        };
        let h = &self.header;
        format!(
            "{chunk},{},{},{},{},{},{},{},{},{},{skipped}",
            self.publisher,
            h.sequence,
            h.timestamp_ns,
            h.samples_per_channel,
            h.channels,
            h.sample_rate_hz,
            h.layout_version,
            h.flags,
            self.payload_len
        )
    }

    /// Parses a row; `line` (1-based, the header is line 1) names it in errors.
    pub fn parse(text: &str, path: &Path, line: usize) -> Result<FrameRow, RecordingError> {
        let f = Fields::split(text, FRAMES_HEADER, path, line)?;
        let skipped = f.text(10);
        let placement = match (f.text(0), skipped) {
            (c, "") => Placement::Chunk(f.parse(0, c)?),
            ("", r) => Placement::Skipped(
                SkipReason::parse(r)
                    .ok_or_else(|| f.error(10, format!("`{r}` is not a skip reason")))?,
            ),
            _ => return Err(f.error(0, "a chunk and a skip reason at once".into())),
        };
        Ok(FrameRow {
            placement,
            publisher: f.parse(1, f.text(1))?,
            header: SonorientFrameHeader {
                sequence: f.parse(2, f.text(2))?,
                timestamp_ns: f.parse(3, f.text(3))?,
                samples_per_channel: f.parse(4, f.text(4))?,
                channels: f.parse(5, f.text(5))?,
                sample_rate_hz: f.parse(6, f.text(6))?,
                layout_version: f.parse(7, f.text(7))?,
                flags: f.parse(8, f.text(8))?,
            },
            payload_len: f.parse(9, f.text(9))?,
        })
    }
}

/// One row of `fixes.csv`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixRow {
    /// Frames received before this fix.
    pub after_frames: u64,
    pub fix: SonorientGpsFix,
}

impl FixRow {
    pub fn to_line(&self) -> String {
        let x = &self.fix;
        format!(
            "{},{},{},{},{},{},{},{}",
            self.after_frames,
            x.layout_version,
            x.quality,
            x.timestamp_ns,
            x.latitude_deg,
            x.longitude_deg,
            x.hdop,
            x.source_id
        )
    }

    pub fn parse(text: &str, path: &Path, line: usize) -> Result<FixRow, RecordingError> {
        let f = Fields::split(text, FIXES_HEADER, path, line)?;
        Ok(FixRow {
            after_frames: f.parse(0, f.text(0))?,
            fix: SonorientGpsFix {
                layout_version: f.parse(1, f.text(1))?,
                quality: f.parse(2, f.text(2))?,
                timestamp_ns: f.parse(3, f.text(3))?,
                latitude_deg: f.parse(4, f.text(4))?,
                longitude_deg: f.parse(5, f.text(5))?,
                hdop: f.parse(6, f.text(6))?,
                source_id: f.parse(7, f.text(7))?,
            },
        })
    }
}

/// A row split into its fields, for parsing with errors naming the column.
struct Fields<'a> {
    fields: Vec<&'a str>,
    columns: Vec<&'static str>,
    path: &'a Path,
    line: usize,
}

impl<'a> Fields<'a> {
    fn split(
        text: &'a str,
        header: &'static str,
        path: &'a Path,
        line: usize,
    ) -> Result<Fields<'a>, RecordingError> {
        let columns: Vec<&'static str> = header.split(',').collect();
        let fields: Vec<&str> = text.split(',').collect();
        if fields.len() != columns.len() {
            return Err(RecordingError::Index {
                path: path.to_path_buf(),
                line,
                column: "*".into(),
                message: format!(
                    "{} fields, expected {} ({header}); a torn last line?",
                    fields.len(),
                    columns.len()
                ),
            });
        }
        Ok(Fields {
            fields,
            columns,
            path,
            line,
        })
    }

    fn text(&self, i: usize) -> &'a str {
        self.fields[i]
    }

    fn error(&self, i: usize, message: String) -> RecordingError {
        RecordingError::Index {
            path: self.path.to_path_buf(),
            line: self.line,
            column: self.columns[i].to_string(),
            message,
        }
    }

    fn parse<T: std::str::FromStr>(&self, i: usize, text: &str) -> Result<T, RecordingError>
    where
        T::Err: std::fmt::Display,
    {
        text.parse()
            .map_err(|e| self.error(i, format!("`{text}`: {e}")))
    }
}

/// The rows of a CSV log, and how many lines follow those asked for.
#[derive(Debug)]
pub struct Rows<T> {
    pub rows: Vec<T>,
    /// Lines after the first `limit` rows, not parsed: what a killed recorder wrote after
    /// its last checkpoint (perhaps a torn line).
    pub beyond: usize,
}

/// Reads a CSV log: checks the header line, parses the first `limit` rows with `parse`
/// (fewer if the file has fewer; the caller compares).
pub fn read_rows<T>(
    path: &Path,
    header: &'static str,
    limit: usize,
    parse: impl Fn(&str, &Path, usize) -> Result<T, RecordingError>,
) -> Result<Rows<T>, RecordingError> {
    let text = std::fs::read_to_string(path).map_err(RecordingError::io(path, "read it"))?;
    let mut lines = text.lines();
    if lines.next() != Some(header) {
        return Err(RecordingError::Index {
            path: path.to_path_buf(),
            line: 1,
            column: "*".into(),
            message: format!("the header line is not `{header}`"),
        });
    }
    let rows = lines
        .by_ref()
        .take(limit)
        .enumerate()
        .map(|(i, l)| parse(l, path, i + 2))
        .collect::<Result<Vec<T>, _>>()?;
    Ok(Rows {
        rows,
        beyond: lines.count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> SonorientFrameHeader {
        SonorientFrameHeader {
            layout_version: 1,
            channels: 6,
            samples_per_channel: 1024,
            flags: 0,
            sequence: 41,
            timestamp_ns: -1_234_567_890_123,
            sample_rate_hz: 48_000.000_000_000_7,
        }
    }

    #[test]
    fn frame_rows_round_trip_every_field() {
        let rows = [
            FrameRow {
                placement: Placement::Chunk(3),
                publisher: u128::MAX - 5,
                header: header(),
                payload_len: 6 * 1024,
            },
            FrameRow {
                placement: Placement::Skipped(SkipReason::Length),
                publisher: 7,
                header: SonorientFrameHeader {
                    flags: 9,
                    sample_rate_hz: f64::MIN_POSITIVE,
                    ..header()
                },
                payload_len: 17,
            },
        ];
        let p = Path::new("frames.csv");
        for r in rows {
            let back = FrameRow::parse(&r.to_line(), p, 2).unwrap();
            assert_eq!(back, r);
            assert_eq!(
                back.header.sample_rate_hz.to_bits(),
                r.header.sample_rate_hz.to_bits()
            );
        }
    }

    #[test]
    fn fix_rows_round_trip_f64_bits() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let p = Path::new("fixes.csv");
        for i in 0..2000u64 {
            // Random bit patterns: every exponent and mantissa, sub-normals included.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let lat = f64::from_bits(state);
            let lon = f64::from_bits(state.rotate_left(29));
            let fix = SonorientGpsFix {
                layout_version: 1,
                quality: (i % 3) as u32,
                timestamp_ns: state as i64,
                latitude_deg: lat,
                longitude_deg: lon,
                hdop: f32::from_bits((state >> 32) as u32),
                source_id: i as u32,
            };
            let row = FixRow {
                after_frames: i * 7,
                fix,
            };
            let back = FixRow::parse(&row.to_line(), p, 2).unwrap();
            assert_eq!(back.after_frames, row.after_frames);
            for (a, b) in [(lat, back.fix.latitude_deg), (lon, back.fix.longitude_deg)] {
                if a.is_nan() {
                    assert!(b.is_nan());
                } else {
                    assert_eq!(a.to_bits(), b.to_bits(), "{a:e}");
                }
            }
            if !fix.hdop.is_nan() {
                assert_eq!(fix.hdop.to_bits(), back.fix.hdop.to_bits());
            }
            assert_eq!(
                (back.fix.timestamp_ns, back.fix.quality, back.fix.source_id),
                (fix.timestamp_ns, fix.quality, fix.source_id)
            );
        }
        // The ordinary values of a real track, and the signed zero.
        for lat in [54.612_345_678_901_23, -0.0, 0.1 + 0.2] {
            let row = FixRow {
                after_frames: 0,
                fix: SonorientGpsFix {
                    layout_version: 1,
                    quality: 1,
                    timestamp_ns: 0,
                    latitude_deg: lat,
                    longitude_deg: 18.8,
                    hdop: f32::NAN,
                    source_id: 0,
                },
            };
            let back = FixRow::parse(&row.to_line(), p, 2).unwrap();
            assert_eq!(back.fix.latitude_deg.to_bits(), lat.to_bits());
        }
    }

    #[test]
    fn bad_rows_name_the_line_and_column() {
        let p = Path::new("rec/frames.csv");
        let mut line = FrameRow {
            placement: Placement::Chunk(0),
            publisher: 1,
            header: header(),
            payload_len: 6 * 1024,
        }
        .to_line();
        line = line.replacen(",41,", ",4x1,", 1);
        let err = FrameRow::parse(&line, p, 9).unwrap_err().to_string();
        assert!(
            err.contains("rec/frames.csv, line 9, column `sequence`"),
            "{err}"
        );
        let err = FrameRow::parse("0,1,2", p, 3).unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("3 fields"), "{err}");
        let err = FixRow::parse("1,1,1,5,54.0,18.0,nope,0", Path::new("fixes.csv"), 4)
            .unwrap_err()
            .to_string();
        assert!(err.contains("column `hdop`"), "{err}");
    }

    #[test]
    fn frames_that_cannot_go_into_a_wav_are_named() {
        let h = header();
        assert_eq!(SkipReason::of(&h, 6 * 1024), None);
        assert_eq!(SkipReason::of(&h, 6 * 1024 - 1), Some(SkipReason::Length));
        assert_eq!(SkipReason::of(&h, 0), Some(SkipReason::Empty));
        let v2 = SonorientFrameHeader {
            layout_version: 2,
            ..h
        };
        assert_eq!(
            SkipReason::of(&v2, 6 * 1024),
            Some(SkipReason::LayoutVersion)
        );
        for fs in [f64::NAN, 0.0, 0.4, 1e10] {
            let bad = SonorientFrameHeader {
                sample_rate_hz: fs,
                ..h
            };
            assert_eq!(SkipReason::of(&bad, 6 * 1024), Some(SkipReason::SampleRate));
        }
        let wide = SonorientFrameHeader {
            channels: 70_000,
            samples_per_channel: 1,
            ..h
        };
        assert_eq!(SkipReason::of(&wide, 70_000), Some(SkipReason::Channels));
    }
}
