//! Issue 11, deliverable 8: arbitrary and mutated bytes fed to the readers of files a user
//! hands sonorient (WAV, NMEA, config, and a recording's manifest, frames.csv, fixes.csv
//! and the daemon's journal). Each case must end in a value or an error, never a
//! panic, and allocate a bounded amount whatever sizes the bytes claim.
//!
//! CI runs proptest's default case count; a longer run by hand:
//! `PROPTEST_CASES=100000 cargo test --release --test fuzz_readers`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use proptest::prelude::*;
use sonorient::config::{Config, DEFAULT_CONFIG_TOML};
use sonorient::formats::nmea::read::read_nmea;
use sonorient::formats::wav::WavFrames;

struct Counting;

thread_local! {
    static LIVE_BYTES: Cell<i64> = const { Cell::new(0) };
    static PEAK_BYTES: Cell<i64> = const { Cell::new(0) };
}

fn count(bytes: i64) {
    let _ = LIVE_BYTES.try_with(|live| {
        let now = live.get() + bytes;
        live.set(now);
        let _ = PEAK_BYTES.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count(layout.size() as i64);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count(-(layout.size() as i64));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count(new_size as i64 - layout.size() as i64);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Bytes allocated at the peak of `f`, above what was live before it.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, i64) {
    let before = LIVE_BYTES.with(Cell::get);
    PEAK_BYTES.with(|p| p.set(before));
    let out = f();
    (out, PEAK_BYTES.with(Cell::get) - before)
}

/// A reader may hold a block of frames, the fixes, the parsed config: never what a
/// header claims. 16 MiB is far above any case here and far below a claimed 4 GB.
const BOUND: i64 = 16 << 20;

/// One edit of a byte string.
#[derive(Debug, Clone)]
enum Edit {
    Set(usize, u8),
    Insert(usize, Vec<u8>),
    Remove(usize, usize),
    Truncate(usize),
    /// A little-endian u32 written over four bytes (sizes and counts in headers).
    Word(usize, u32),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let edit = prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..16)
        )
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Edit::Remove(i, n)),
        any::<usize>().prop_map(Edit::Truncate),
        (
            any::<usize>(),
            prop_oneof![Just(0u32), Just(u32::MAX), Just(0x8000_0000), any::<u32>()]
        )
            .prop_map(|(i, w)| Edit::Word(i, w)),
    ];
    proptest::collection::vec(edit, 1..6)
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = bytes.len().max(1);
        match e {
            Edit::Set(i, b) => {
                if !bytes.is_empty() {
                    bytes[i % n] = *b;
                }
            }
            Edit::Insert(i, b) => {
                let at = i % (bytes.len() + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::Remove(i, len) => {
                let at = i % n;
                let end = (at + len).min(bytes.len());
                if at < end {
                    bytes.drain(at..end);
                }
            }
            Edit::Truncate(i) => bytes.truncate(i % n),
            Edit::Word(i, w) => {
                if bytes.len() >= 4 {
                    let at = i % (bytes.len() - 3);
                    bytes[at..at + 4].copy_from_slice(&w.to_le_bytes());
                }
            }
        }
    }
    bytes
}

/// A valid 4-channel WAV of `bits` (16, 24 PCM or 32 float) and 300 samples per channel.
fn valid_wav(bits: u16) -> Vec<u8> {
    let (channels, frames) = (4u16, 300u32);
    let bytes_per = u32::from(bits / 8);
    let data_len = frames * u32::from(channels) * bytes_per;
    let mut w = Vec::new();
    w.extend_from_slice(b"RIFF");
    w.extend_from_slice(&(36 + data_len).to_le_bytes());
    w.extend_from_slice(b"WAVEfmt ");
    w.extend_from_slice(&16u32.to_le_bytes());
    let tag: u16 = if bits == 32 { 3 } else { 1 };
    w.extend_from_slice(&tag.to_le_bytes());
    w.extend_from_slice(&channels.to_le_bytes());
    w.extend_from_slice(&4096u32.to_le_bytes());
    w.extend_from_slice(&(4096 * u32::from(channels) * bytes_per).to_le_bytes());
    w.extend_from_slice(&(channels * bits / 8).to_le_bytes());
    w.extend_from_slice(&bits.to_le_bytes());
    w.extend_from_slice(b"data");
    w.extend_from_slice(&data_len.to_le_bytes());
    for i in 0..frames * u32::from(channels) {
        match bits {
            16 => w.extend_from_slice(&((i as i16).wrapping_mul(37)).to_le_bytes()),
            24 => w.extend_from_slice(&(i.wrapping_mul(7919)).to_le_bytes()[..3]),
            _ => w.extend_from_slice(&((i as f32) * 1e-3).to_le_bytes()),
        }
    }
    w
}

/// Opens the bytes as a WAV file and reads every frame, in blocks as the replay does:
/// the samples per channel read, or the error's message.
fn read_wav(bytes: &[u8]) -> Result<u64, String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fuzz.wav");
    std::fs::write(&path, bytes).unwrap();
    let (outcome, peak) = peak_of(|| {
        let mut wav = WavFrames::open(&path).map_err(|e| e.to_string())?;
        let mut block = Vec::new();
        let mut total = 0u64;
        // A file of 300 samples needs a handful of blocks; a reader that never ends
        // would be a defect.
        for _ in 0..10_000 {
            let n = wav.read_frame(128, &mut block).map_err(|e| e.to_string())?;
            if n == 0 {
                return Ok(total);
            }
            total += n as u64;
        }
        Err("the reader never reached the end".to_string())
    });
    assert!(peak < BOUND, "reading the WAV allocated {peak} bytes");
    outcome
}

proptest! {
    #[test]
    fn mutated_wav_files_give_frames_or_an_error(
        bits in prop_oneof![Just(16u16), Just(24), Just(32)],
        edits in edits(),
    ) {
        let bytes = apply(valid_wav(bits), &edits);
        match read_wav(&bytes) {
            // Never more samples than the file has bytes for.
            Ok(total) => prop_assert!(total * 2 <= bytes.len() as u64, "{total}"),
            Err(e) => {
                prop_assert!(e.contains("fuzz.wav"), "an error that does not name the file: {e}");
            }
        }
    }

    #[test]
    fn arbitrary_bytes_as_a_wav_are_refused(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        let outcome = read_wav(&bytes);
        prop_assert!(outcome.is_err() || bytes.starts_with(b"RIFF"));
    }

    #[test]
    fn mutated_nmea_logs_give_fixes_or_an_error(edits in edits()) {
        let log = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\r\n\
                   $GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n\
                   $GPRMC,123520,A,4807.040,N,01131.002,E,022.4,084.4,230394,003.1,W*60\r\n";
        let bytes = apply(log.as_bytes().to_vec(), &edits);
        let (outcome, peak) = peak_of(|| read_nmea(&bytes[..], Path::new("fuzz.nmea")));
        prop_assert!(peak < BOUND, "{peak} bytes");
        match outcome {
            Ok(log) => {
                prop_assert!(!log.fixes.is_empty());
                prop_assert!(log.fixes.iter().all(|f| f.quality > 0
                    && f.latitude_deg.abs() <= 90.0 && f.longitude_deg.abs() <= 180.0));
                prop_assert!(log.fixes.len() <= 3);
            }
            Err(e) => prop_assert!(e.to_string().contains("fuzz.nmea"), "{e}"),
        }
    }

    #[test]
    fn arbitrary_bytes_as_nmea_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let (outcome, peak) = peak_of(|| read_nmea(&bytes[..], Path::new("fuzz.nmea")));
        prop_assert!(peak < BOUND, "{peak} bytes");
        if let Err(e) = outcome {
            prop_assert!(e.to_string().contains("fuzz.nmea"), "{e}");
        }
    }

    #[test]
    fn mutated_configs_parse_or_name_what_is_wrong(edits in edits()) {
        let bytes = apply(DEFAULT_CONFIG_TOML.as_bytes().to_vec(), &edits);
        let text = String::from_utf8_lossy(&bytes);
        let (outcome, peak) = peak_of(|| Config::from_toml_str(&text, "fuzz.toml"));
        prop_assert!(peak < BOUND, "{peak} bytes");
        match outcome {
            // What parses was validated: a second validation agrees.
            Ok(config) => prop_assert!(config.validate("again").is_ok()),
            Err(e) => prop_assert!(e.to_string().contains("fuzz.toml"), "{e}"),
        }
    }
}

// ---- The recording's files and the journal (issue 11 deliverable 8, part E) ----

use sonorient::live::journal::Journal;
use sonorient::orientation::journal_record::SineRecord;
use sonorient::orientation::JournalRecord;
use sonorient::record::{manifest::MANIFEST_FILE, RecordingWriter};
use sonorient::replay::recording::{replay_recording, RecordingReplayOptions};
use sonorient::wire::{SonorientFrameHeader, SonorientGpsFix, LAYOUT_VERSION};

const RECORDED_FILES: [&str; 3] = [MANIFEST_FILE, "frames.csv", "fixes.csv"];

/// A small valid recording of the default config: 12 frames of 256 samples, 3 fixes; the
/// bytes of its manifest, frames.csv and fixes.csv, and the chunk files as they are.
fn valid_recording() -> (tempfile::TempDir, Config) {
    let config = Config::default();
    let dir = tempfile::tempdir().unwrap();
    let mut w = RecordingWriter::create(dir.path(), &config).unwrap();
    let channels = config.array.channels;
    let t0 = 1_700_000_000_000_000_000i64;
    for k in 0..12u64 {
        if k % 4 == 0 {
            w.fix(&SonorientGpsFix {
                layout_version: LAYOUT_VERSION,
                quality: 1,
                timestamp_ns: t0 + k as i64 * 125_000_000,
                latitude_deg: config.array.latitude_deg + 0.01,
                longitude_deg: config.array.longitude_deg,
                hdop: f32::NAN,
                source_id: 0,
            })
            .unwrap();
        }
        let header = SonorientFrameHeader {
            layout_version: LAYOUT_VERSION,
            channels: channels as u32,
            samples_per_channel: 256,
            flags: 0,
            sequence: k,
            timestamp_ns: t0 + k as i64 * 125_000_000,
            sample_rate_hz: 2048.0,
        };
        let payload: Vec<f32> = (0..channels * 256)
            .map(|i| (i as f32 * 0.1).sin())
            .collect();
        w.frame(&header, &payload, 7).unwrap();
    }
    w.finish().unwrap();
    (dir, config)
}

/// A valid journal of the default config holding a few sine records.
fn valid_journal() -> (tempfile::TempDir, Config) {
    let config = Config::default();
    let dir = tempfile::tempdir().unwrap();
    let (mut journal, _) = Journal::open(dir.path(), &config, false).unwrap();
    for k in 0..20 {
        journal.append(&JournalRecord::Sine(SineRecord::Fix(
            sonorient::base::fix::LocalFix {
                timestamp_ns: 1_700_000_000_000_000_000 + k * 1_000_000_000,
                x_m: 10.0 * k as f64,
                y_m: -3.5,
            },
        )));
    }
    journal.flush().unwrap();
    (dir, config)
}

proptest! {

    /// A recording with one of its files mutated replays or is refused with an error
    /// naming the recording (its directory or the file), within the allocation bound.
    #[test]
    fn mutated_recording_files_replay_or_name_the_file(
        which in 0..RECORDED_FILES.len(),
        edits in edits(),
    ) {
        let (dir, config) = valid_recording();
        let path = dir.path().join(RECORDED_FILES[which]);
        let bytes = apply(std::fs::read(&path).unwrap(), &edits);
        std::fs::write(&path, &bytes).unwrap();
        let (outcome, peak) = peak_of(|| {
            replay_recording(&config, dir.path(), &RecordingReplayOptions::default(), &mut |_, _| {})
        });
        prop_assert!(peak < BOUND, "{peak} bytes");
        if let Err(e) = outcome {
            let text = e.to_string();
            prop_assert!(text.contains(&dir.path().display().to_string()), "{text}");
        }
    }

    /// Arbitrary bytes as one of the recording's files: the same.
    #[test]
    fn arbitrary_recording_files_are_refused_naming_the_file(
        which in 0..RECORDED_FILES.len(),
        bytes in proptest::collection::vec(any::<u8>(), 0..1024),
    ) {
        let (dir, config) = valid_recording();
        std::fs::write(dir.path().join(RECORDED_FILES[which]), &bytes).unwrap();
        let (outcome, peak) = peak_of(|| {
            replay_recording(&config, dir.path(), &RecordingReplayOptions::default(), &mut |_, _| {})
        });
        prop_assert!(peak < BOUND, "{peak} bytes");
        if let Err(e) = outcome {
            let text = e.to_string();
            prop_assert!(text.contains(&dir.path().display().to_string()), "{text}");
        }
    }

    /// A mutated journal reloads (damage cut or skipped, and counted) or is refused with
    /// an error naming it; never more records than were written.
    #[test]
    fn mutated_journals_reload_or_name_the_file(edits in edits()) {
        let (dir, config) = valid_journal();
        let path = dir.path().join("pairs.journal");
        let bytes = apply(std::fs::read(&path).unwrap(), &edits);
        std::fs::write(&path, &bytes).unwrap();
        let (outcome, peak) = peak_of(|| Journal::open(dir.path(), &config, false));
        prop_assert!(peak < BOUND, "{peak} bytes");
        match outcome {
            Ok((_, load)) => prop_assert!(load.records.len() <= 20, "{}", load.records.len()),
            Err(e) => prop_assert!(e.to_string().contains("pairs.journal"), "{e}"),
        }
    }
}

/// The unmutated inputs of the cases above pass every check (the recording gets as far as
/// "no pairs", 1.5 s being too short for an estimate; the journal reloads whole), so the
/// mutations are what the readers judge.
#[test]
fn the_valid_recording_and_journal_pass_their_checks() {
    let (dir, config) = valid_recording();
    match replay_recording(
        &config,
        dir.path(),
        &RecordingReplayOptions::default(),
        &mut |_, _| {},
    ) {
        Ok(_) | Err(sonorient::record::RecordingError::NoPairs { .. }) => {}
        Err(e) => panic!("the valid recording is refused: {e}"),
    }
    let (dir, config) = valid_journal();
    let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
    assert_eq!(
        (load.records.len(), load.skipped, load.truncated),
        (20, 0, 0)
    );
}
