//! The recording without iceoryx2: frames and fixes fed to the writer as the receive loop
//! would, read back by replay.

use std::mem::MaybeUninit;
use std::path::Path;

use super::index::{read_rows, FrameRow, Placement, FRAMES_FILE, FRAMES_HEADER};
use super::manifest::{ChunkStart, Gap, Manifest, MANIFEST_FILE};
use super::writer::RecordingWriter;
use super::RecordingError;
use crate::config::Config;
use crate::formats::wav::WavFrames;
use crate::pipeline::{Counts, Pipeline, PipelineOptions, Sink};
use crate::replay::recording::{replay_recording, RecordingReplayOptions};
use crate::simulate::{Scenario, ScenarioRun};
use crate::sources::wire_input::{fix_arrival, frame_arrival};
use crate::wire::{SonorientBearing, SonorientFrameHeader, SonorientGpsFix};

const T0: i64 = 1_780_000_000_000_000_000;

/// A small array (6 channels, 5 sensors from channel 1), 1 s chunks.
fn config() -> Config {
    let mut c = Config::default();
    c.array.channels = 6;
    c.array.first_channel = 1;
    c.array.sensors = 5;
    c.bearing.smoothing_subarrays = 2;
    c.record.chunk_s = 1.0;
    // Runs of 40 s: over the sine method's default -30 to +30 s window their lag is not
    // determined (issue 12: measured -30.7 deg live and -57.5 deg replayed from NMEA, lags
    // -6.8 and +27.4 s); the scene's clock is 2.1 s, so a window known to hold it.
    c.orientation.lag_window_s = [0.0, 12.0];
    c.validate("test").unwrap();
    c
}

fn header(sequence: u64, timestamp_ns: i64, fs: f64, spc: u32) -> SonorientFrameHeader {
    SonorientFrameHeader {
        layout_version: 1,
        channels: 6,
        samples_per_channel: spc,
        flags: 0,
        sequence,
        timestamp_ns,
        sample_rate_hz: fs,
    }
}

/// Distinct samples, so that a wrong interleaving or boundary shows.
fn payload(sequence: u64, channels: usize, spc: usize) -> Vec<f32> {
    (0..channels * spc)
        .map(|i| (sequence as f32) * 1000.0 + i as f32 * 0.001 - 0.3)
        .collect()
}

#[test]
fn chunks_start_at_every_discontinuity_and_gaps_are_listed() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = RecordingWriter::create(dir.path(), &config()).unwrap();
    let fs = 1000.0;
    let ms = 1_000_000;
    let mut fed = Vec::new();
    let mut feed = |w: &mut RecordingWriter, h: SonorientFrameHeader, p: u128| {
        let data = payload(
            h.sequence,
            h.channels as usize,
            h.samples_per_channel as usize,
        );
        w.frame(&h, &data, p).unwrap();
        fed.push((h, data));
    };
    // Four frames of 250 ms fill the first 1 s chunk; the fifth starts a new one.
    for k in 0..5u64 {
        feed(&mut w, header(k, T0 + k as i64 * 250 * ms, fs, 250), 1);
    }
    // Sequence 5 lost: the samples of 6 do not continue those of 4.
    feed(&mut w, header(6, T0 + 1500 * ms, fs, 250), 1);
    // Stamped 0.5 s late: a time jump.
    feed(&mut w, header(7, T0 + 2250 * ms, fs, 250), 1);
    // Off by 0.9 ms: within the tolerance, the same chunk.
    feed(&mut w, header(8, T0 + 2500 * ms + 900_000, fs, 250), 1);
    // A malformed frame: skipped, listed, the chunk goes on.
    let bad = header(9, T0 + 2750 * ms, fs, 250);
    w.frame(&bad, &[0.5; 10], 1).unwrap();
    feed(&mut w, header(10, T0 + 2750 * ms, fs, 250), 1);
    // Another sample rate.
    feed(&mut w, header(11, T0 + 3000 * ms, 2000.0, 500), 1);
    // A new publisher.
    feed(&mut w, header(0, T0 + 3250 * ms, 2000.0, 500), 2);
    let m = w.finish().unwrap();

    let starts: Vec<ChunkStart> = m.chunks.iter().map(|c| c.started_by).collect();
    assert_eq!(
        starts,
        [
            ChunkStart::Start,
            ChunkStart::Length,
            ChunkStart::SequenceGap,
            ChunkStart::TimeJump,
            ChunkStart::FormatChange,
            ChunkStart::Restart
        ]
    );
    let frames: Vec<u64> = m.chunks.iter().map(|c| c.frames).collect();
    assert_eq!(frames, [4, 1, 1, 3, 1, 1]);
    assert_eq!(m.chunks[3].samples, 750);
    assert_eq!(m.chunks[3].first_sample_ns, T0 + 2250 * ms);
    assert_eq!(m.chunks[4].sample_rate_hz, 2000.0);
    assert_eq!(
        m.gaps,
        [
            Gap::SequenceGap {
                frame: 5,
                publisher: "1".into(),
                sequence: 6,
                lost: 1
            },
            Gap::TimeJump {
                frame: 6,
                expected_ns: T0 + 1750 * ms,
                found_ns: T0 + 2250 * ms
            },
            Gap::FormatChange {
                frame: 10,
                from_sample_rate_hz: 1000.0,
                to_sample_rate_hz: 2000.0,
                from_channels: 6,
                to_channels: 6
            },
            Gap::Restart {
                frame: 11,
                publisher: "2".into(),
                sequence: 0
            },
        ]
    );
    let c = &m.counts;
    assert_eq!((c.frames_received, c.frames_written), (12, 11));
    assert_eq!((c.frames_skipped, c.skipped.length), (1, 1));
    assert_eq!((c.frames_lost, c.sequence_gaps, c.restarts), (1, 1, 1));
    assert_eq!((c.time_jumps, c.format_changes), (1, 1));
    assert!(m.complete);

    // The manifest on disk is the one returned; the index lists every frame.
    assert_eq!(Manifest::load(dir.path()).unwrap(), m);
    let rows = read_rows(
        &dir.path().join(FRAMES_FILE),
        FRAMES_HEADER,
        usize::MAX,
        FrameRow::parse,
    )
    .unwrap();
    assert_eq!(rows.rows.len(), 12);
    assert_eq!(
        rows.rows[8].placement,
        Placement::Skipped(super::index::SkipReason::Length)
    );
    assert_eq!(rows.rows[8].header, bad);
    assert_eq!(rows.rows[8].payload_len, 10);
    let written: Vec<&FrameRow> = rows
        .rows
        .iter()
        .filter(|r| matches!(r.placement, Placement::Chunk(_)))
        .collect();
    assert_eq!(written.len(), fed.len());

    // Every chunk reads back, sample for sample and bit for bit, at the frame boundaries.
    let mut wav: Option<(usize, WavFrames)> = None;
    let mut block = Vec::new();
    for (row, (h, data)) in written.iter().zip(&fed) {
        assert_eq!(row.header, *h);
        let Placement::Chunk(k) = row.placement else {
            unreachable!()
        };
        if wav.as_ref().is_none_or(|(i, _)| *i != k) {
            let path = dir.path().join(&m.chunks[k].file);
            let w = WavFrames::open(&path).unwrap();
            assert_eq!(w.format().to_string(), "32-bit float (extensible)");
            wav = Some((k, w));
        }
        let n = wav
            .as_mut()
            .unwrap()
            .1
            .read_frame(h.samples_per_channel as usize, &mut block)
            .unwrap();
        assert_eq!(n, h.samples_per_channel as usize);
        assert!(block
            .iter()
            .zip(data)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn a_directory_holding_a_recording_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "unrelated").unwrap();
    let w = RecordingWriter::create(dir.path(), &config()).unwrap();
    w.finish().unwrap();
    let Err(err) = RecordingWriter::create(dir.path(), &config()) else {
        panic!("a second recording into the same directory");
    };
    let err = err.to_string();
    assert!(err.contains("already holds a recording"), "{err}");
    assert!(err.contains("exists"), "{err}");
}

/// A short calibration run recorded as the recorder would receive it (frames of 1024
/// samples, each fix delivered when the acquisition clock passes its time plus the
/// clock offset, as `simulate --live` sends them), fed at the same time to an engine as
/// the daemon would run it. A malformed and a NaN frame ride along.
struct Recorded {
    dir: tempfile::TempDir,
    bearings: Vec<SonorientBearing>,
    /// None for runs too short for an estimate (the sine fit wants about 20 s).
    estimate: Option<crate::orientation::Estimate>,
    status: Counts,
}

/// The bearings as the daemon publishes them.
#[derive(Default)]
struct Published(Vec<SonorientBearing>);

impl Sink for Published {
    fn bearing(&mut self, frequency_index: u32, b: &crate::bearing::Bearing) {
        self.0.push(SonorientBearing::new(frequency_index, b));
    }
}

fn record_a_run(duration_s: f64) -> Recorded {
    let config = config();
    let scenario = Scenario {
        duration_s,
        ..Scenario::default()
    };
    let mut run = ScenarioRun::new(&config, &scenario).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut writer = RecordingWriter::create(dir.path(), &config).unwrap();
    let mut engine = Pipeline::new(&config, PipelineOptions::default()).unwrap();
    let mut out = Published::default();
    let fs = run.sample_rate_hz;
    let fixes: Vec<SonorientGpsFix> = run.fixes.iter().map(|f| (&f.fix).into()).collect();
    let start_ns = run.start_ns;
    let due =
        |f: &SonorientGpsFix| (f.timestamp_ns - start_ns) as f64 / 1e9 + scenario.clock_offset_s;
    let mut next_fix = 0;
    let mut done = 0u64;
    let mut sequence = 0;
    let mut buf = Vec::new();
    while done < run.samples {
        let n = (run.samples - done).min(1024) as usize;
        buf.clear();
        buf.resize(run.channels * n, MaybeUninit::new(0.0f32));
        run.fill_channel_major(done, &mut buf);
        // SAFETY: every element was initialised above (and then written).
        let mut data: Vec<f32> = buf.iter().map(|x| unsafe { x.assume_init() }).collect();
        let end_s = (done + n as u64) as f64 / fs;
        while next_fix < fixes.len() && due(&fixes[next_fix]) <= end_s {
            writer.fix(&fixes[next_fix]).unwrap();
            engine.on_arrival(&fix_arrival(&fixes[next_fix]), &mut out);
            next_fix += 1;
        }
        let h = SonorientFrameHeader {
            sequence,
            ..header(
                0,
                crate::base::time::sample_time_ns(run.start_ns, done, fs),
                fs,
                n as u32,
            )
        };
        if sequence == 20 {
            // A frame whose payload disagrees with its header, stamped as the next one.
            writer.frame(&h, &data[..data.len() - 3], 77).unwrap();
            engine.on_arrival(&frame_arrival(&h, &data[..data.len() - 3], 77), &mut out);
            sequence += 1;
        }
        let h = SonorientFrameHeader { sequence, ..h };
        if sequence == 41 {
            data[n + 7] = f32::NAN; // channel 1: subarray sensor 0
        }
        writer.frame(&h, &data, 77).unwrap();
        engine.on_arrival(&frame_arrival(&h, &data, 77), &mut out);
        sequence += 1;
        done += n as u64;
    }
    for f in &fixes[next_fix..] {
        writer.fix(f).unwrap();
        engine.on_arrival(&fix_arrival(f), &mut out);
    }
    writer.finish().unwrap();
    engine.finish(&mut out);
    Recorded {
        dir,
        bearings: out.0,
        estimate: engine.estimate().cloned(),
        status: engine.counts(),
    }
}

fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

#[test]
fn replay_gives_the_live_engine_bearings_and_estimate_bit_for_bit() {
    let rec = record_a_run(40.0);
    let bearings_path = rec.dir.path().join("bearings.jsonl");
    let options = RecordingReplayOptions {
        bearings: Some(bearings_path.clone()),
    };
    let r = replay_recording(&config(), rec.dir.path(), &options, &mut |_, _| {}).unwrap();
    assert!(!rec.bearings.is_empty());
    assert_eq!(r.bearing_track, rec.bearings);
    for (a, b) in r.bearing_track.iter().zip(&rec.bearings) {
        assert!(same_bits(a.xi, b.xi));
    }
    let e = &r.estimate;
    let live = rec.estimate.as_ref().expect("the run gives an estimate");
    assert!(same_bits(e.orientation_deg, live.orientation_deg));
    assert!(same_bits(e.eta, live.eta) && same_bits(e.lag_s, live.lag_s));
    assert_eq!(e.pairs, live.pairs);
    assert_eq!(e, live);
    // The same counters as the engine fed live: one malformed, one non-finite frame.
    let s = &rec.status;
    assert_eq!(r.ingest.frames, s.frames);
    assert_eq!(r.ingest.frames_rejected_malformed, 1);
    assert_eq!(r.ingest.frames_rejected_non_finite, 1);
    assert_eq!(
        (r.ingest.sequence_gaps, r.ingest.stream_restarts),
        (s.sequence_gaps, s.stream_restarts)
    );
    assert_eq!((r.ingest.fixes, r.ingest.pairs), (s.fixes, s.pairs));
    assert_eq!(r.recording.fixes_from, "fixes.csv");
    assert_eq!(r.recording.frames_skipped, 1);
    // The bearings file: one line per bearing, xi parsing back to the same bits.
    let text = std::fs::read_to_string(&bearings_path).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), rec.bearings.len());
    for (l, b) in lines.iter().zip(&rec.bearings) {
        assert_eq!(l["timestamp_ns"].as_i64(), Some(b.timestamp_ns));
        assert!(same_bits(l["xi"].as_f64().unwrap(), b.xi));
    }
}

/// Copies a recording directory.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

fn replay_error(dir: &Path) -> String {
    match replay_recording(
        &config(),
        dir,
        &RecordingReplayOptions::default(),
        &mut |_, _| {},
    ) {
        Ok(_) => panic!("{} replayed", dir.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn corrupt_or_missing_files_are_named() {
    let rec = record_a_run(8.0);
    let good = rec.dir.path();
    let m = Manifest::load(good).unwrap();
    assert!(m.chunks.len() >= 3, "{:?}", m.chunks);
    let work = tempfile::tempdir().unwrap();
    let case = |name: &str, damage: &dyn Fn(&Path)| -> String {
        let d = work.path().join(name);
        copy_dir(good, &d);
        damage(&d);
        replay_error(&d)
    };
    let chunk1 = m.chunks[1].file.clone();

    let err = case("missing-chunk", &|d| {
        std::fs::remove_file(d.join(&chunk1)).unwrap()
    });
    assert!(
        err.contains(&chunk1) && err.contains("No such file"),
        "{err}"
    );

    let err = case("truncated-chunk", &|d| {
        let p = d.join(&chunk1);
        let len = std::fs::metadata(&p).unwrap().len();
        let f = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
        f.set_len(len - 4000).unwrap();
    });
    assert!(err.contains(&chunk1) && err.contains("truncated"), "{err}");

    let err = case("manifest-key", &|d| {
        let p = d.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, text.replacen("\"chunks\"", "\"chunkz\"", 1)).unwrap();
    });
    assert!(
        err.contains(MANIFEST_FILE) && err.contains("chunkz"),
        "{err}"
    );

    let err = case("manifest-version", &|d| {
        let p = d.join(MANIFEST_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, text.replacen("\"version\": 1", "\"version\": 2", 1)).unwrap();
    });
    assert!(err.contains("key `version`: 2"), "{err}");

    let err = case("manifest-json", &|d| {
        std::fs::write(d.join(MANIFEST_FILE), "{").unwrap()
    });
    assert!(
        err.contains(MANIFEST_FILE) && err.contains("not JSON"),
        "{err}"
    );

    let err = case("no-manifest", &|d| {
        std::fs::remove_file(d.join(MANIFEST_FILE)).unwrap()
    });
    assert!(
        err.contains(MANIFEST_FILE) && err.contains("not a recording"),
        "{err}"
    );

    // A frame's length changed in the index: it disagrees with its chunk.
    let err = case("index-length", &|d| {
        let p = d.join(FRAMES_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let row = FrameRow::parse(&lines[3], &p, 4).unwrap();
        let changed = FrameRow {
            header: SonorientFrameHeader {
                samples_per_channel: row.header.samples_per_channel - 1,
                ..row.header
            },
            payload_len: row.payload_len - 6,
            ..row
        };
        lines[3] = changed.to_line();
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    });
    assert!(
        err.contains(FRAMES_FILE) && err.contains(&m.chunks[0].file),
        "{err}"
    );

    let err = case("index-number", &|d| {
        let p = d.join(FRAMES_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut fields: Vec<String> = lines[5].split(',').map(String::from).collect();
        fields[3] = "12x".into();
        lines[5] = fields.join(",");
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    });
    assert!(
        err.contains("frames.csv, line 6, column `timestamp_ns`"),
        "{err}"
    );

    let err = case("index-short", &|d| {
        let p = d.join(FRAMES_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        let keep: Vec<&str> = text.lines().take(10).collect();
        std::fs::write(&p, keep.join("\n") + "\n").unwrap();
    });
    assert!(
        err.contains(FRAMES_FILE) && err.contains("truncated"),
        "{err}"
    );

    let err = case("no-index", &|d| {
        std::fs::remove_file(d.join(FRAMES_FILE)).unwrap()
    });
    assert!(err.contains(FRAMES_FILE), "{err}");

    let err = case("fix-order", &|d| {
        let p = d.join(super::index::FIXES_FILE);
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut fields: Vec<String> = lines[4].split(',').map(String::from).collect();
        fields[0] = "0".into();
        lines[4] = fields.join(",");
        std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    });
    assert!(
        err.contains("fixes.csv, line 5, column `after_frames`"),
        "{err}"
    );

    // The wrong config: named, not a run of rejected frames.
    let mut other = config();
    other.array.channels = 8;
    other.array.first_channel = 0;
    let err = replay_recording(
        &other,
        good,
        &RecordingReplayOptions::default(),
        &mut |_, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("array.channels = 8"), "{err}");
}

#[test]
fn without_the_exact_fixes_replay_falls_back_to_the_nmea_log() {
    let rec = record_a_run(40.0);
    std::fs::remove_file(rec.dir.path().join(super::index::FIXES_FILE)).unwrap();
    let r = replay_recording(
        &config(),
        rec.dir.path(),
        &RecordingReplayOptions::default(),
        &mut |_, _| {},
    )
    .unwrap();
    assert!(r.recording.fixes_from.starts_with("fixes.nmea"));
    assert!(r.nmea.is_some());
    let m = Manifest::load(rec.dir.path()).unwrap();
    assert_eq!(r.fixes, m.counts.fixes_received);
    // Bearings come from the frames alone: the same; the estimate is close, not exact.
    assert_eq!(r.bearing_track, rec.bearings);
    let live = rec.estimate.as_ref().expect("the run gives an estimate");
    assert!(
        (r.estimate.orientation_deg - live.orientation_deg).abs() < 0.01,
        "replayed {} (lag {}), live {} (lag {})",
        r.estimate.orientation_deg,
        r.estimate.lag_s,
        live.orientation_deg,
        live.lag_s
    );
}

#[test]
fn a_recorder_killed_after_a_checkpoint_leaves_a_replayable_recording() {
    let rec = record_a_run(40.0);
    let complete = Manifest::load(rec.dir.path()).unwrap();
    // Rebuild the state of a recorder killed 30 frames before the end, just after a
    // checkpoint: the manifest of that moment, the files holding more.
    let mut config = config();
    config.record.chunk_s = 1000.0;
    let dir = tempfile::tempdir().unwrap();
    let mut w = RecordingWriter::create(dir.path(), &config).unwrap();
    let rows = read_rows(
        &rec.dir.path().join(FRAMES_FILE),
        FRAMES_HEADER,
        usize::MAX,
        FrameRow::parse,
    )
    .unwrap()
    .rows;
    let fixes = read_rows(
        &rec.dir.path().join(super::index::FIXES_FILE),
        super::index::FIXES_HEADER,
        usize::MAX,
        super::index::FixRow::parse,
    )
    .unwrap()
    .rows;
    let cut = rows.len() - 30;
    let mut wavs: Vec<WavFrames> = complete
        .chunks
        .iter()
        .map(|c| WavFrames::open(&rec.dir.path().join(&c.file)).unwrap())
        .collect();
    let mut block = Vec::new();
    let mut next_fix = 0;
    for (i, row) in rows.iter().enumerate() {
        while next_fix < fixes.len() && fixes[next_fix].after_frames <= i as u64 {
            w.fix(&fixes[next_fix].fix).unwrap();
            next_fix += 1;
        }
        match row.placement {
            Placement::Chunk(k) => {
                wavs[k]
                    .read_frame(row.header.samples_per_channel as usize, &mut block)
                    .unwrap();
            }
            Placement::Skipped(_) => block = vec![0.0; row.payload_len as usize],
        }
        w.frame(&row.header, &block, row.publisher).unwrap();
        if i + 1 == cut {
            w.checkpoint().unwrap();
        }
    }
    // Killed: no finish; what the buffers hold reaches the files (as the kernel keeps
    // what was written), but neither the WAV header nor the manifest is updated.
    std::mem::forget(w);
    let m = Manifest::load(dir.path()).unwrap();
    assert!(!m.complete);
    assert_eq!(m.counts.frames_received, cut as u64);
    let r = replay_recording(
        &config,
        dir.path(),
        &RecordingReplayOptions::default(),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(r.frames, cut as u64);
    assert!(!r.recording.complete);
    // The bearings of the windows that ended before the cut, exactly.
    let n = r.bearing_track.len();
    assert!(n < rec.bearings.len());
    assert_eq!(r.bearing_track[..], rec.bearings[..n]);
    let cut_ns = rows[cut].header.timestamp_ns;
    let half_update_ns = (config.bearing.update_s * 0.5e9) as i64;
    let ended = |slack: i64| {
        rec.bearings
            .iter()
            .filter(|b| b.timestamp_ns + half_update_ns <= cut_ns + slack)
            .count()
    };
    assert!((ended(-1000)..=ended(1000)).contains(&n), "{n}");
}

#[test]
fn errors_name_the_file_for_every_kind() {
    // RecordingError's messages carry their path; a spot check of the formats.
    let e = RecordingError::Index {
        path: "r/frames.csv".into(),
        line: 3,
        column: "chunk".into(),
        message: "x".into(),
    };
    assert_eq!(e.to_string(), "r/frames.csv, line 3, column `chunk`: x");
}

/// Issue 11 item 11: the manifest is checked against frames.csv in time. Before, reversed
/// `chunks[]` replayed (+48.94 deg on the default scenario) and shifted, extreme or
/// wrongly dated chunk times were accepted; each is now an error naming the manifest key.
#[test]
fn the_manifest_is_checked_against_the_index_in_time() {
    let rec = record_a_run(8.0);
    let good = rec.dir.path();
    let m = Manifest::load(good).unwrap();
    assert!(m.chunks.len() >= 3, "{:?}", m.chunks);
    let work = tempfile::tempdir().unwrap();
    let case = |name: &str, edit: &dyn Fn(&mut Manifest)| -> String {
        let d = work.path().join(name);
        copy_dir(good, &d);
        let mut m = Manifest::load(&d).unwrap();
        edit(&mut m);
        m.save(&d).unwrap();
        replay_error(&d)
    };
    let err = case("reversed", &|m| m.chunks.reverse());
    assert!(
        err.contains(MANIFEST_FILE) && err.contains("chunks[0].first_sample_ns"),
        "{err}"
    );
    const HOUR: i64 = 3_600_000_000_000;
    for (name, ns) in [
        ("hour", m.chunks[1].first_sample_ns + HOUR),
        ("max", i64::MAX),
        ("min", i64::MIN),
    ] {
        let err = case(name, &|m| {
            m.chunks[1].first_sample_ns = ns;
            m.chunks[1].first_sample_utc = crate::base::time::format_rfc3339_ns(ns);
        });
        assert!(
            err.contains("key `chunks[1].first_sample_ns`"),
            "{name}: {err}"
        );
        // The time alone (the text left as it was) is named too.
        let err = case(&format!("{name}-ns"), &|m| m.chunks[1].first_sample_ns = ns);
        assert!(
            err.contains("key `chunks[1].first_sample_utc`"),
            "{name}: {err}"
        );
    }
    let err = case("1999", &|m| {
        m.chunks[0].first_sample_utc = "1999-01-01T00:00:00Z".into()
    });
    assert!(err.contains("key `chunks[0].first_sample_utc`"), "{err}");
    let err = case("array-channels", &|m| m.array.channels += 1);
    assert!(err.contains("key `array.channels`"), "{err}");
    // A geometry difference is a warning: the replay runs, on the config's array.
    let d = work.path().join("array-spacing");
    copy_dir(good, &d);
    let mut edited = Manifest::load(&d).unwrap();
    edited.array.latitude_deg += 1e-7;
    edited.save(&d).unwrap();
    // (8 s hold too few pairs for an estimate: the feed got past every check.)
    match replay_recording(
        &config(),
        &d,
        &RecordingReplayOptions::default(),
        &mut |_, _| {},
    ) {
        Ok(_) | Err(RecordingError::NoPairs { .. }) => {}
        Err(e) => panic!("a geometry difference is refused: {e}"),
    }
}
