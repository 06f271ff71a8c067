//! WAV recordings read as channel-major frames (INTERFACE.md section 5).
//!
//! The RIFF chunks are walked here, because the data chunk's offset is needed to tell a
//! truncated file at `open`, and because hound neither skips the pad byte after an
//! odd-sized chunk nor skips a `fact` chunk longer than 4 bytes. The samples are then read
//! in whole blocks and decoded from little-endian bytes here too: hound's per-sample
//! iterator ran at under 400 MB/s, a third of what replay on a 64-channel recording needs
//! (issue 4: 500x real time). Writing stays with hound (the simulator, the recorder).

pub mod decode;

use std::fmt;
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use decode::{deinterleave, float32, pcm16, pcm24, pcm32};
use memmap2::{Advice, Mmap, UncheckedAdvice};

/// Longer fmt chunks than this are not a format hound reads (its largest is 40 bytes);
/// the bound keeps a corrupt length from allocating.
const MAX_FMT_CHUNK_BYTES: u32 = 1024;

/// The tail (bytes 2..16) of the KSDATAFORMAT_SUBTYPE GUIDs; bytes 0..2 hold the tag.
const SUBFORMAT_GUID_TAIL: [u8; 14] = [
    0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xaa, 0x00, 0x38, 0x9b, 0x71,
];

const TAG_PCM: u16 = 0x0001;
const TAG_IEEE_FLOAT: u16 = 0x0003;
const TAG_EXTENSIBLE: u16 = 0xfffe;

#[derive(Debug, thiserror::Error)]
pub enum WavError {
    #[error("{path}: cannot read: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("{path}: not a RIFF WAVE file ({reason})")]
    NotWave { path: PathBuf, reason: String },
    #[error("{path}: ill-formed WAV file: {reason}")]
    Malformed { path: PathBuf, reason: String },
    #[error(
        "{path}: unsupported sample format {format} \
         (supported: 16-, 24-, 32-bit PCM and 32-bit float)"
    )]
    UnsupportedFormat { path: PathBuf, format: String },
    #[error(
        "{path}: truncated: the data chunk declares {declared} samples per channel, \
         the file holds {available}"
    )]
    Truncated {
        path: PathBuf,
        declared: u64,
        available: u64,
    },
    #[error("{path}: the data chunk holds no samples ({trailing_bytes} bytes follow its header)")]
    NoSamples { path: PathBuf, trailing_bytes: u64 },
    #[error("{path}: channels {first}..{end} asked of a file of {channels} channels")]
    Channels {
        path: PathBuf,
        first: usize,
        end: usize,
        channels: usize,
    },
    #[error("{path}: read failed at sample {sample} (per channel) of channel {channel}: {source}")]
    Read {
        path: PathBuf,
        sample: u64,
        channel: usize,
        source: io::Error,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleEncoding {
    /// Signed integers, scaled to [-1, 1) by 2^(bits-1).
    Pcm,
    /// IEEE 754 single precision, passed through.
    Float,
}

/// One of the accepted sample formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WavFormat {
    pub encoding: SampleEncoding,
    /// 16, 24 or 32; always equal to the container width (no padded containers).
    pub bits_per_sample: u16,
    /// The fmt chunk is WAVE_FORMAT_EXTENSIBLE.
    pub extensible: bool,
}

impl fmt::Display for WavFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self.encoding {
            SampleEncoding::Pcm => "PCM",
            SampleEncoding::Float => "float",
        };
        write!(f, "{}-bit {kind}", self.bits_per_sample)?;
        if self.extensible {
            write!(f, " (extensible)")?;
        }
        Ok(())
    }
}

/// How the data chunk's bytes reach the decoder.
enum Data {
    /// The file mapped: a block is decoded straight from the page cache, without the
    /// copy a read makes (which alone took as long as the whole replay's chain).
    Mapped {
        map: Arc<Mmap>,
        /// Bytes of the map from its start already given back ([`RELEASE_BYTES`]).
        released: usize,
    },
    /// Read into one block's reused buffer, where the file cannot be mapped.
    Read(Vec<u8>),
}

/// Pages of the map behind the reads are given back to the kernel this many bytes at a
/// time: the page cache keeps them, but the process's resident size stays a few MiB
/// whatever the file's length. A multiple of every page size.
const RELEASE_BYTES: usize = 8 << 20;

/// A WAV recording read as channel-major frames.
pub struct WavFrames {
    path: PathBuf,
    /// For reads, positioned at the next undelivered data byte; for a map, its length
    /// is checked before each block (a page past the end of a file cut short after open
    /// would end the process with SIGBUS; a cut within the decoding of one block, tens
    /// of microseconds, still would).
    file: File,
    data: Data,
    /// Byte offset of the data chunk's first sample in the file.
    data_offset: usize,
    block_align: usize,
    format: WavFormat,
    channels: usize,
    sample_rate_hz: f64,
    samples_per_channel: u64,
    /// Samples per channel already returned by the reads.
    position: u64,
}

impl fmt::Debug for WavFrames {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("WavFrames")
            .field("path", &self.path)
            .field("format", &self.format)
            .field("channels", &self.channels)
            .field("sample_rate_hz", &self.sample_rate_hz)
            .field("samples_per_channel", &self.samples_per_channel)
            .field("position", &self.position)
            .finish()
    }
}

/// Maps the pages of a mapped WAV's samples into the process ahead of the reads.
pub struct PageAhead {
    map: Arc<Mmap>,
    data_offset: usize,
    block_align: usize,
}

impl PageAhead {
    /// Maps samples (per channel) `from..to` of the data chunk; pages past the end of
    /// the file (a file cut short) are left alone: the kernel refuses them, and the
    /// reads name the first sample missing.
    pub fn map_samples(&self, from: u64, to: u64) {
        let byte = |s: u64| {
            usize::try_from(s)
                .ok()
                .and_then(|s| s.checked_mul(self.block_align))
                .and_then(|b| b.checked_add(self.data_offset))
                .map_or(self.map.len(), |b| b.min(self.map.len()))
        };
        let (start, end) = (byte(from) / PAGE_ALIGN * PAGE_ALIGN, byte(to));
        if end > start {
            let _ = self
                .map
                .advise_range(Advice::PopulateRead, start, end - start);
        }
    }
}

/// Ranges given to madvise start on a multiple of every page size.
const PAGE_ALIGN: usize = 64 << 10;

/// What the chunk walk finds.
struct Layout {
    fmt_chunk: Vec<u8>,
    data_offset: u64,
    data_len: u32,
    file_len: u64,
}

/// The fields of the fmt chunk that decide whether the format is accepted.
struct FmtFields {
    /// The format tag, or for WAVE_FORMAT_EXTENSIBLE the subformat's tag.
    tag: u16,
    extensible: bool,
    channels: u16,
    sample_rate: u32,
    block_align: u16,
    /// Valid bits (wValidBitsPerSample when extensible and non-zero, else wBitsPerSample).
    bits: u16,
}

impl WavFrames {
    pub fn open(path: &Path) -> Result<WavFrames, WavError> {
        let io_err = |source| WavError::Io {
            path: path.to_path_buf(),
            source,
        };
        let malformed = |reason: String| WavError::Malformed {
            path: path.to_path_buf(),
            reason,
        };
        let mut file = File::open(path).map_err(io_err)?;
        let layout = walk_chunks(path, &mut file)?;
        let fields = parse_fmt(&layout.fmt_chunk).map_err(|r| malformed(r.to_string()))?;
        let format = accepted_format(&fields).ok_or_else(|| WavError::UnsupportedFormat {
            path: path.to_path_buf(),
            format: describe_format(&fields),
        })?;
        if fields.sample_rate == 0 {
            return Err(malformed("sample rate is 0".into()));
        }

        let block_align = u64::from(fields.block_align);
        let available_bytes = layout.file_len - layout.data_offset;
        if u64::from(layout.data_len) > available_bytes {
            return Err(WavError::Truncated {
                path: path.to_path_buf(),
                declared: u64::from(layout.data_len) / block_align,
                available: available_bytes / block_align,
            });
        }
        if layout.data_len == 0 {
            return Err(WavError::NoSamples {
                path: path.to_path_buf(),
                trailing_bytes: available_bytes,
            });
        }

        file.seek(SeekFrom::Start(layout.data_offset))
            .map_err(io_err)?;
        let data_offset = usize::try_from(layout.data_offset)
            .map_err(|_| malformed(format!("data chunk at byte {}", layout.data_offset)))?;
        // SAFETY: the map is only read, as bytes; a file changed under it changes the
        // samples read (as a read would), a file cut short is checked for before each
        // block (above). A file that cannot be mapped is read instead.
        let data = match unsafe { Mmap::map(&file) } {
            Ok(map) => {
                // Readahead for a file not yet in the page cache.
                let _ = map.advise(Advice::Sequential);
                Data::Mapped {
                    map: Arc::new(map),
                    released: 0,
                }
            }
            Err(_) => Data::Read(Vec::new()),
        };

        Ok(WavFrames {
            path: path.to_path_buf(),
            file,
            data,
            data_offset,
            block_align: usize::from(fields.block_align),
            format,
            channels: usize::from(fields.channels),
            sample_rate_hz: f64::from(fields.sample_rate),
            samples_per_channel: u64::from(layout.data_len) / block_align,
            position: 0,
        })
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// From the data chunk size.
    pub fn samples_per_channel(&self) -> u64 {
        self.samples_per_channel
    }

    pub fn format(&self) -> WavFormat {
        self.format
    }

    /// For a mapped file, a handle that maps pages ahead of the reads from another
    /// thread (a page fault per 64 KiB costs a third of decoding a mapped file).
    pub fn page_ahead(&self) -> Option<PageAhead> {
        match &self.data {
            Data::Mapped { map, .. } => Some(PageAhead {
                map: Arc::clone(map),
                data_offset: self.data_offset,
                block_align: self.block_align,
            }),
            Data::Read(_) => None,
        }
    }

    /// Reads up to `max_samples_per_channel` samples of every channel into `out`
    /// (filled channel-major: sample s of channel c at c*n + s), returns n (0 at the end
    /// of data, or when 0 samples are asked for).
    ///
    /// Integers are scaled by 2^-(bits-1) in f32; 32-bit values within 64 of
    /// i32::MAX therefore round to 1.0. After an error `out` is empty and the position
    /// is undefined.
    pub fn read_frame(
        &mut self,
        max_samples_per_channel: usize,
        out: &mut Vec<f32>,
    ) -> Result<usize, WavError> {
        self.read_channels(max_samples_per_channel, 0..self.channels, out)
    }

    /// As [`read_frame`](Self::read_frame), decoding channels `held` alone: `out` holds
    /// n * held.len() samples. A buffer reused for frames of one length is written once,
    /// not zeroed first.
    pub fn read_channels(
        &mut self,
        max_samples_per_channel: usize,
        held: Range<usize>,
        out: &mut Vec<f32>,
    ) -> Result<usize, WavError> {
        let len = self.block_len(max_samples_per_channel) * held.len();
        if out.len() != len {
            out.resize(len, 0.0);
        }
        match self.read_channels_into(max_samples_per_channel, held, out) {
            Ok(n) => Ok(n),
            Err(e) => {
                out.clear();
                Err(e)
            }
        }
    }

    /// Samples per channel the next read of at most `max` returns.
    fn block_len(&self, max: usize) -> usize {
        let remaining = self.samples_per_channel - self.position;
        usize::try_from(remaining).map_or(max, |r| r.min(max))
    }

    /// Reads up to `max_samples_per_channel` samples of channels `held`, as many as
    /// `out` holds, into the start of `out` (channel-major, n per channel); returns n.
    pub fn read_channels_into(
        &mut self,
        max_samples_per_channel: usize,
        held: Range<usize>,
        out: &mut [f32],
    ) -> Result<usize, WavError> {
        let count = held.len();
        if count == 0 || held.end > self.channels {
            return Err(WavError::Channels {
                path: self.path.clone(),
                first: held.start,
                end: held.end,
                channels: self.channels,
            });
        }
        let n = self
            .block_len(max_samples_per_channel)
            .min(out.len() / count);
        if n == 0 {
            return Ok(0);
        }
        let need = n * self.block_align;
        let from = self.data_offset + self.position as usize * self.block_align;
        // The error for a read that stopped `got` bytes into the block.
        let (path, position, align, channels) =
            (&self.path, self.position, self.block_align, self.channels);
        let read_error = |got: usize, source: io::Error| WavError::Read {
            path: path.clone(),
            sample: position + (got / align) as u64,
            channel: (got % align) / (align / channels.max(1)).max(1),
            source,
        };
        let bytes = match &mut self.data {
            Data::Mapped { map, .. } => {
                let held = self
                    .file
                    .metadata()
                    .map(|m| m.len())
                    .map_err(|source| read_error(0, source))?;
                let got = usize::try_from(held)
                    .unwrap_or(usize::MAX)
                    .saturating_sub(from);
                if got < need {
                    let source = io::Error::new(io::ErrorKind::UnexpectedEof, "data ended early");
                    return Err(read_error(got, source));
                }
                &map[from..from + need]
            }
            Data::Read(bytes) => {
                if bytes.len() < need {
                    bytes.resize(need, 0);
                }
                let mut got = 0;
                while got < need {
                    match self.file.read(&mut bytes[got..need]) {
                        Ok(0) => break,
                        Ok(k) => got += k,
                        Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                        Err(source) => return Err(read_error(got, source)),
                    }
                }
                if got < need {
                    // The file shrank after open: name the first sample missing.
                    let source = io::Error::new(io::ErrorKind::UnexpectedEof, "data ended early");
                    return Err(read_error(got, source));
                }
                &bytes[..need]
            }
        };
        let (channels, out) = (self.channels, &mut out[..n * count]);
        match (self.format.encoding, self.format.bits_per_sample) {
            (SampleEncoding::Float, _) => deinterleave::<4>(bytes, n, channels, held, out, float32),
            (SampleEncoding::Pcm, 16) => deinterleave::<2>(bytes, n, channels, held, out, pcm16),
            (SampleEncoding::Pcm, 24) => deinterleave::<3>(bytes, n, channels, held, out, pcm24),
            (SampleEncoding::Pcm, _) => deinterleave::<4>(bytes, n, channels, held, out, pcm32),
        }
        if let Data::Mapped { map, released } = &mut self.data {
            let done = (from + need) / RELEASE_BYTES * RELEASE_BYTES;
            if done > *released {
                // SAFETY: a shared read-only file map: the pages are dropped from this
                // process, and read again from the page cache if touched.
                let _ = unsafe {
                    map.unchecked_advise_range(
                        UncheckedAdvice::DontNeed,
                        *released,
                        done - *released,
                    )
                };
                *released = done;
            }
        }
        self.position += n as u64;
        Ok(n)
    }
}

/// Walks the RIFF chunks up to the data chunk, skipping unknown ones (with pad bytes).
fn walk_chunks(path: &Path, file: &mut File) -> Result<Layout, WavError> {
    let io_err = |source| WavError::Io {
        path: path.to_path_buf(),
        source,
    };
    let not_wave = |reason: String| WavError::NotWave {
        path: path.to_path_buf(),
        reason,
    };
    let malformed = |reason: String| WavError::Malformed {
        path: path.to_path_buf(),
        reason,
    };

    let metadata = file.metadata().map_err(io_err)?;
    if !metadata.is_file() {
        // A device or a pipe has no length to bound the chunk walk with and cannot be
        // sought; /dev/zero once read as "empty file".
        return Err(not_wave(
            "not a regular file (a device or a pipe); give the recording as a file".into(),
        ));
    }
    let file_len = metadata.len();
    if file_len == 0 {
        return Err(not_wave("empty file".into()));
    }
    if file_len < 12 {
        return Err(not_wave(format!(
            "{file_len} bytes, shorter than a RIFF header"
        )));
    }
    let mut riff = [0u8; 12];
    file.read_exact(&mut riff).map_err(io_err)?;
    if &riff[0..4] != b"RIFF" || &riff[8..12] != b"WAVE" {
        return Err(not_wave("no RIFF/WAVE header".into()));
    }

    let mut fmt_chunk: Option<Vec<u8>> = None;
    let mut pos: u64 = 12;
    // The RIFF size field is often wrong in the wild; the file's length bounds the walk.
    while pos + 8 <= file_len {
        let mut header = [0u8; 8];
        file.seek(SeekFrom::Start(pos)).map_err(io_err)?;
        file.read_exact(&mut header).map_err(io_err)?;
        let id = [header[0], header[1], header[2], header[3]];
        let len = u32::from_le_bytes([header[4], header[5], header[6], header[7]]);
        match &id {
            b"fmt " => {
                if len > MAX_FMT_CHUNK_BYTES {
                    return Err(malformed(format!("fmt chunk of {len} bytes")));
                }
                if len < 16 {
                    return Err(malformed(format!(
                        "fmt chunk of {len} bytes, shorter than the 16 of a PCM format"
                    )));
                }
                if pos + 8 + u64::from(len) > file_len {
                    return Err(malformed(
                        "fmt chunk extends past the end of the file".into(),
                    ));
                }
                let mut bytes = vec![0u8; len as usize];
                file.read_exact(&mut bytes).map_err(io_err)?;
                fmt_chunk = Some(bytes);
            }
            b"data" => {
                let fmt_chunk = fmt_chunk
                    .ok_or_else(|| malformed("no fmt chunk before the data chunk".into()))?;
                return Ok(Layout {
                    fmt_chunk,
                    data_offset: pos + 8,
                    data_len: len,
                    file_len,
                });
            }
            _ => {}
        }
        pos += 8 + u64::from(len) + u64::from(len & 1);
    }
    Err(malformed(if fmt_chunk.is_some() {
        "no data chunk (header only)".into()
    } else {
        "no fmt chunk and no data chunk".into()
    }))
}

fn parse_fmt(b: &[u8]) -> Result<FmtFields, &'static str> {
    if b.len() < 16 {
        return Err("fmt chunk shorter than 16 bytes");
    }
    let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
    let format_tag = u16_at(0);
    let channels = u16_at(2);
    let sample_rate = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
    let block_align = u16_at(12);
    let bits_per_sample = u16_at(14);
    if channels == 0 {
        return Err("zero channels");
    }
    if block_align == 0 || block_align % channels != 0 {
        return Err("block align is not a non-zero multiple of the channel count");
    }
    let (tag, extensible, bits) = if format_tag == TAG_EXTENSIBLE {
        if b.len() < 40 {
            return Err("WAVE_FORMAT_EXTENSIBLE fmt chunk shorter than 40 bytes");
        }
        let valid_bits = u16_at(18);
        let guid = &b[24..40];
        // A subformat outside the KSDATAFORMAT family gets a tag no format has.
        let tag = if guid[2..] == SUBFORMAT_GUID_TAIL {
            u16_at(24)
        } else {
            TAG_EXTENSIBLE
        };
        let bits = if valid_bits > 0 {
            valid_bits
        } else {
            bits_per_sample
        };
        (tag, true, bits)
    } else {
        (format_tag, false, bits_per_sample)
    };
    Ok(FmtFields {
        tag,
        extensible,
        channels,
        sample_rate,
        block_align,
        bits,
    })
}

/// Only formats whose valid bits fill the container: hound reads a 24-bit sample in a
/// 4-byte container from the low bytes, where WAVE puts it in the high ones.
fn accepted_format(f: &FmtFields) -> Option<WavFormat> {
    let container_bits = (f.block_align / f.channels).checked_mul(8)?;
    let encoding = match (f.tag, f.bits, container_bits) {
        (TAG_PCM, 16 | 24 | 32, c) if c == f.bits => SampleEncoding::Pcm,
        (TAG_IEEE_FLOAT, 32, 32) => SampleEncoding::Float,
        _ => return None,
    };
    Some(WavFormat {
        encoding,
        bits_per_sample: f.bits,
        extensible: f.extensible,
    })
}

fn describe_format(f: &FmtFields) -> String {
    let kind = match f.tag {
        TAG_PCM => "PCM".to_string(),
        TAG_IEEE_FLOAT => "float".to_string(),
        0x0002 => "ADPCM".to_string(),
        0x0006 => "A-law".to_string(),
        0x0007 => "mu-law".to_string(),
        TAG_EXTENSIBLE => "unknown subformat GUID".to_string(),
        t => format!("format tag 0x{t:04x}"),
    };
    let mut s = format!("{}-bit {kind}", f.bits);
    let container_bits = u32::from(f.block_align / f.channels) * 8;
    if container_bits != u32::from(f.bits) {
        s += &format!(" in a {container_bits}-bit container");
    }
    if f.extensible {
        s += " (extensible)";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs::OpenOptions;

    const CHANNELS: usize = 3;
    const FRAMES: usize = 20;
    const RATE: u32 = 48_000;

    #[derive(Clone, Copy)]
    enum Kind {
        Int,
        Float,
    }

    /// A fmt chunk body: 16 bytes plain, 40 bytes extensible.
    fn fmt_body(tag: u16, bits: u16, container_bytes: u16, extensible: bool) -> Vec<u8> {
        let block_align = container_bytes * CHANNELS as u16;
        let mut b = Vec::new();
        b.extend_from_slice(&(if extensible { 0xfffe } else { tag }).to_le_bytes());
        b.extend_from_slice(&(CHANNELS as u16).to_le_bytes());
        b.extend_from_slice(&RATE.to_le_bytes());
        b.extend_from_slice(&(RATE * u32::from(block_align)).to_le_bytes());
        b.extend_from_slice(&block_align.to_le_bytes());
        b.extend_from_slice(&(container_bytes * 8).to_le_bytes());
        if extensible {
            b.extend_from_slice(&22u16.to_le_bytes()); // cbSize
            b.extend_from_slice(&bits.to_le_bytes()); // wValidBitsPerSample
            b.extend_from_slice(&0x7u32.to_le_bytes()); // dwChannelMask
            b.extend_from_slice(&tag.to_le_bytes()); // SubFormat GUID
            b.extend_from_slice(&SUBFORMAT_GUID_TAIL);
        }
        b
    }

    fn chunk(out: &mut Vec<u8>, id: &[u8; 4], body: &[u8], declared_len: Option<u32>) {
        out.extend_from_slice(id);
        out.extend_from_slice(&declared_len.unwrap_or(body.len() as u32).to_le_bytes());
        out.extend_from_slice(body);
        if body.len() % 2 == 1 {
            out.push(0);
        }
    }

    fn riff(chunks: &[u8]) -> Vec<u8> {
        let mut out = b"RIFF".to_vec();
        out.extend_from_slice(&(4 + chunks.len() as u32).to_le_bytes());
        out.extend_from_slice(b"WAVE");
        out.extend_from_slice(chunks);
        out
    }

    /// Integer test value of channel c, sample s: the extremes first, then a spread.
    fn int_value(bits: u32, c: usize, s: usize) -> i64 {
        let min = -(1i64 << (bits - 1));
        let max = (1i64 << (bits - 1)) - 1;
        let fixed = [min, max, 0, 1, -1, min + 1, max - 1];
        let i = s * CHANNELS + c;
        match fixed.get(i) {
            Some(&v) => v,
            None => (i as i64 * 7919 * 104_729) % (max + 1) * if i % 2 == 0 { 1 } else { -1 },
        }
    }

    fn float_value(c: usize, s: usize) -> f32 {
        let fixed = [
            -1.0,
            1.0,
            0.0,
            0.5,
            -0.25,
            1e-30,
            3.0,
            -7.5e-8,
            f32::MIN_POSITIVE,
        ];
        let i = s * CHANNELS + c;
        fixed
            .get(i)
            .copied()
            // Integer arithmetic, not sin(): an optimised build folds a constant sin() at
            // compile time to a value one ulp off the run-time one.
            .unwrap_or(((i * 7919) % 2001) as f32 / 1111.0 - 0.9)
    }

    /// The value read_frame must yield, computed in f64 and rounded once.
    fn expected(kind: Kind, bits: u32, c: usize, s: usize) -> f32 {
        match kind {
            Kind::Int => (int_value(bits, c, s) as f64 / 2f64.powi(bits as i32 - 1)) as f32,
            Kind::Float => float_value(c, s),
        }
    }

    /// Interleaved data bytes of `frames` frames.
    fn data_bytes(kind: Kind, bits: u32, frames: usize) -> Vec<u8> {
        let mut d = Vec::new();
        for s in 0..frames {
            for c in 0..CHANNELS {
                match kind {
                    Kind::Int => {
                        let le = int_value(bits, c, s).to_le_bytes();
                        d.extend_from_slice(&le[..bits as usize / 8]);
                    }
                    Kind::Float => d.extend_from_slice(&float_value(c, s).to_le_bytes()),
                }
            }
        }
        d
    }

    fn wav(kind: Kind, bits: u32, extensible: bool, list_chunk: bool) -> Vec<u8> {
        let tag = match kind {
            Kind::Int => TAG_PCM,
            Kind::Float => TAG_IEEE_FLOAT,
        };
        let mut chunks = Vec::new();
        let fmt = fmt_body(tag, bits as u16, bits as u16 / 8, extensible);
        chunk(&mut chunks, b"fmt ", &fmt, None);
        if list_chunk {
            // Odd length: the pad byte must be skipped too.
            chunk(
                &mut chunks,
                b"LIST",
                b"INFOISFT\x05\x00\x00\x00sono\x00",
                None,
            );
        }
        chunk(&mut chunks, b"data", &data_bytes(kind, bits, FRAMES), None);
        riff(&chunks)
    }

    fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> PathBuf {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    fn read_all(w: &mut WavFrames, block: usize) -> Vec<Vec<f32>> {
        let mut channels = vec![Vec::new(); w.channels()];
        let mut out = Vec::new();
        loop {
            let n = w.read_frame(block, &mut out).unwrap();
            if n == 0 {
                return channels;
            }
            assert!(n <= block);
            assert_eq!(out.len(), n * w.channels());
            for (c, ch) in channels.iter_mut().enumerate() {
                ch.extend_from_slice(&out[c * n..(c + 1) * n]);
            }
        }
    }

    fn check_format(kind: Kind, bits: u32, extensible: bool, list_chunk: bool, shown: &str) {
        let dir = tempfile::tempdir().unwrap();
        let path = write(&dir, "rec.wav", &wav(kind, bits, extensible, list_chunk));
        let mut w = WavFrames::open(&path).unwrap();
        assert_eq!(w.channels(), CHANNELS);
        assert_eq!(w.sample_rate_hz(), 48_000.0);
        assert_eq!(w.samples_per_channel(), FRAMES as u64);
        assert_eq!(w.format().to_string(), shown);

        // One read: channel-major, every value exact.
        let mut out = Vec::new();
        assert_eq!(w.read_frame(1000, &mut out).unwrap(), FRAMES);
        assert_eq!(out.len(), CHANNELS * FRAMES);
        for c in 0..CHANNELS {
            for s in 0..FRAMES {
                let want = expected(kind, bits, c, s);
                assert_eq!(
                    out[c * FRAMES + s].to_bits(),
                    want.to_bits(),
                    "{shown} c{c} s{s}"
                );
            }
        }
        let whole = out.clone();
        assert_eq!(w.read_frame(1000, &mut out).unwrap(), 0);
        assert!(out.is_empty());

        // Blocks of 7 (7 + 7 + 6) give the same samples.
        let mut w = WavFrames::open(&path).unwrap();
        let blocks = read_all(&mut w, 7);
        for (c, ch) in blocks.iter().enumerate() {
            assert_eq!(
                ch.as_slice(),
                &whole[c * FRAMES..(c + 1) * FRAMES],
                "{shown} c{c}"
            );
        }
    }

    fn out_of(path: &Path) -> Vec<f32> {
        let mut w = WavFrames::open(path).unwrap();
        let mut out = Vec::new();
        w.read_frame(usize::MAX, &mut out).unwrap();
        out
    }

    #[test]
    fn pcm16_plain_and_extensible() {
        check_format(Kind::Int, 16, false, false, "16-bit PCM");
        check_format(Kind::Int, 16, true, false, "16-bit PCM (extensible)");
    }

    #[test]
    fn pcm24_plain_and_extensible() {
        check_format(Kind::Int, 24, false, false, "24-bit PCM");
        check_format(Kind::Int, 24, true, false, "24-bit PCM (extensible)");
    }

    #[test]
    fn pcm32_plain_and_extensible() {
        check_format(Kind::Int, 32, false, false, "32-bit PCM");
        check_format(Kind::Int, 32, true, false, "32-bit PCM (extensible)");
    }

    #[test]
    fn float32_plain_and_extensible() {
        check_format(Kind::Float, 32, false, false, "32-bit float");
        check_format(Kind::Float, 32, true, false, "32-bit float (extensible)");
    }

    #[test]
    fn unknown_chunk_before_data_is_skipped() {
        check_format(Kind::Int, 16, false, true, "16-bit PCM");
        check_format(Kind::Float, 32, true, true, "32-bit float (extensible)");
    }

    #[test]
    fn extremes_scale_exactly() {
        // int_value puts min, max at channel 0 / channel 1 of sample 0.
        let dir = tempfile::tempdir().unwrap();
        let cases: [(u32, f32, f32); 3] = [
            (16, -1.0, 32767.0 / 32768.0),
            (24, -1.0, 8_388_607.0 / 8_388_608.0),
            // i32::MAX / 2^31 is not an f32; it rounds to 1.0 (documented).
            (32, -1.0, 1.0),
        ];
        for (bits, min, max) in cases {
            let path = write(&dir, "x.wav", &wav(Kind::Int, bits, false, false));
            let out = out_of(&path);
            assert_eq!(out[0], min, "{bits}-bit min");
            assert_eq!(out[FRAMES], max, "{bits}-bit max");
            // sample 1 of channel 0 is int_value index 3 = 1 LSB.
            assert_eq!(out[1], 2f32.powi(1 - bits as i32), "{bits}-bit 1 LSB");
        }
        assert_eq!(32767.0f32 / 32768.0, 0.999_969_5);
        assert_eq!(8_388_607.0f32 / 8_388_608.0, 0.999_999_9);
    }

    #[test]
    fn truncated_file_is_refused_with_counts() {
        let dir = tempfile::tempdir().unwrap();
        let mut chunks = Vec::new();
        chunk(&mut chunks, b"fmt ", &fmt_body(TAG_PCM, 16, 2, false), None);
        let data = data_bytes(Kind::Int, 16, 13);
        chunk(
            &mut chunks,
            b"data",
            &data,
            Some((FRAMES * CHANNELS * 2) as u32),
        );
        let path = write(&dir, "cut_short.wav", &riff(&chunks));
        let msg = WavFrames::open(&path).unwrap_err().to_string();
        assert!(msg.contains("truncated"), "{msg}");
        assert!(msg.contains(path.to_str().unwrap()), "{msg}");
        assert!(msg.contains("declares 20 samples"), "{msg}");
        assert!(msg.contains("holds 13"), "{msg}");
    }

    #[test]
    fn file_shrunk_after_open_gives_read_error() {
        let dir = tempfile::tempdir().unwrap();
        let bytes = wav(Kind::Int, 16, false, false);
        let path = write(&dir, "shrinking.wav", &bytes);
        let mut w = WavFrames::open(&path).unwrap();
        // Keep the header (44 bytes) and 5 whole frames plus one sample of the 6th.
        let keep = 44 + 5 * CHANNELS * 2 + 2;
        OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(keep as u64)
            .unwrap();
        let mut out = Vec::new();
        let err = w.read_frame(FRAMES, &mut out).unwrap_err();
        assert!(
            matches!(
                err,
                WavError::Read {
                    sample: 5,
                    channel: 1,
                    ..
                }
            ),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains(path.to_str().unwrap()), "{msg}");
        assert!(msg.contains("sample 5"), "{msg}");
        assert!(out.is_empty());
    }

    #[test]
    fn text_empty_and_header_only_files_are_refused_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let mut fmt_only = Vec::new();
        chunk(
            &mut fmt_only,
            b"fmt ",
            &fmt_body(TAG_PCM, 16, 2, false),
            None,
        );
        let mut empty_data = fmt_only.clone();
        chunk(&mut empty_data, b"data", &[], None);
        let mut empty_fmt = Vec::new();
        chunk(&mut empty_fmt, b"fmt ", &[], None);
        chunk(&mut empty_fmt, b"data", &[0u8; 48], None);
        let cases: [(&str, Vec<u8>, &str); 6] = [
            (
                "notes.wav",
                b"these are notes, not samples\n".to_vec(),
                "not a RIFF WAVE file",
            ),
            ("tiny.wav", b"RIFF".to_vec(), "not a RIFF WAVE file"),
            ("empty.wav", Vec::new(), "empty file"),
            ("header_only.wav", riff(&fmt_only), "no data chunk"),
            ("no_samples.wav", riff(&empty_data), "no samples"),
            ("empty_fmt.wav", riff(&empty_fmt), "fmt chunk of 0 bytes"),
        ];
        for (name, bytes, reason) in cases {
            let path = write(&dir, name, &bytes);
            let msg = WavFrames::open(&path).unwrap_err().to_string();
            assert!(msg.contains(path.to_str().unwrap()), "{msg}");
            assert!(msg.contains(reason), "{msg}");
        }
        let missing = dir.path().join("missing.wav");
        let msg = WavFrames::open(&missing).unwrap_err().to_string();
        assert!(msg.contains(missing.to_str().unwrap()), "{msg}");
        // Devices (issue 11, item 14: these read as "empty file").
        for device in ["/dev/zero", "/dev/urandom", "/dev/null"] {
            let msg = WavFrames::open(Path::new(device)).unwrap_err().to_string();
            assert!(
                msg.contains(device) && msg.contains("not a regular file"),
                "{msg}"
            );
        }
    }

    #[test]
    fn unsupported_formats_are_refused_naming_the_format() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            (fmt_body(TAG_PCM, 8, 1, false), "8-bit PCM"),
            (fmt_body(TAG_PCM, 8, 1, true), "8-bit PCM (extensible)"),
            (fmt_body(TAG_IEEE_FLOAT, 64, 8, false), "64-bit float"),
            (fmt_body(0x0006, 8, 1, false), "8-bit A-law"),
            (
                fmt_body(TAG_PCM, 24, 4, true),
                "24-bit PCM in a 32-bit container (extensible)",
            ),
        ];
        for (fmt, shown) in cases {
            let mut chunks = Vec::new();
            chunk(&mut chunks, b"fmt ", &fmt, None);
            chunk(&mut chunks, b"data", &[0u8; 48], None);
            let path = write(&dir, "odd_format.wav", &riff(&chunks));
            let msg = WavFrames::open(&path).unwrap_err().to_string();
            assert!(msg.contains(path.to_str().unwrap()), "{msg}");
            assert!(msg.contains(&format!("format {shown} (")), "{msg}");
        }
    }

    #[test]
    fn read_frame_reuses_out() {
        let dir = tempfile::tempdir().unwrap();
        let path = write(&dir, "r.wav", &wav(Kind::Int, 24, false, false));
        let mut w = WavFrames::open(&path).unwrap();
        let mut out = Vec::new();
        assert_eq!(w.read_frame(7, &mut out).unwrap(), 7);
        let (ptr, cap) = (out.as_ptr(), out.capacity());
        assert_eq!(w.read_frame(7, &mut out).unwrap(), 7);
        assert_eq!(w.read_frame(7, &mut out).unwrap(), 6);
        assert_eq!((out.as_ptr(), out.capacity()), (ptr, cap));
        // The last block holds samples 14..20: channel 0 sample 19, channel 1 sample 14.
        assert_eq!(out[5], expected(Kind::Int, 24, 0, 19));
        assert_eq!(out[6], expected(Kind::Int, 24, 1, 14));
        assert_eq!(w.read_frame(0, &mut out).unwrap(), 0);
    }

    /// Channels 1..3 of 3 alone, in every format: the rows of those channels in the whole
    /// read, bit for bit; a run outside the file's channels is refused by name.
    #[test]
    fn a_run_of_channels_reads_as_those_rows_of_the_whole_frame() {
        let dir = tempfile::tempdir().unwrap();
        for (kind, bits) in [
            (Kind::Int, 16),
            (Kind::Int, 24),
            (Kind::Int, 32),
            (Kind::Float, 32),
        ] {
            let path = write(&dir, "run.wav", &wav(kind, bits, false, false));
            let whole = out_of(&path);
            let mut w = WavFrames::open(&path).unwrap();
            let mut out = Vec::new();
            let mut got = vec![Vec::new(); 2];
            loop {
                let n = w.read_channels(7, 1..3, &mut out).unwrap();
                if n == 0 {
                    break;
                }
                assert_eq!(out.len(), 2 * n);
                for (j, row) in got.iter_mut().enumerate() {
                    row.extend_from_slice(&out[j * n..(j + 1) * n]);
                }
            }
            for (j, row) in got.iter().enumerate() {
                let want = &whole[(j + 1) * FRAMES..(j + 2) * FRAMES];
                let bits_of = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits_of(row), bits_of(want), "{bits}-bit channel {}", j + 1);
            }
            let mut w = WavFrames::open(&path).unwrap();
            let err = w.read_channels(7, 2..4, &mut out).unwrap_err();
            assert!(matches!(
                err,
                WavError::Channels {
                    first: 2,
                    end: 4,
                    channels: 3,
                    ..
                }
            ));
            assert!(
                err.to_string()
                    .contains("channels 2..4 asked of a file of 3"),
                "{err}"
            );
        }
    }
}
