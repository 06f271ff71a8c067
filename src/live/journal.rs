//! The estimator's journal: every record the estimator hands out appended to
//! `{state_dir}/pairs.journal`, so that a restarted daemon continues the same calibration
//! run (issue 3 item 7). What a record is belongs to the method
//! (`orientation::journal_record`): the paper journals its pairs, the sine fit its run
//! (the bearings it took, the fixes, where it refitted), which re-applied give the same
//! state and so, after the same inputs, the same estimate.
//!
//! Text, one record a line, each with the CRC-32 of its text so that a torn or damaged line
//! is recognised. The first line holds the config fingerprint (the keys that decide what a
//! record means); a daemon with a different config refuses the journal.
//!
//! ```text
//! sonorient-journal v1 {"array":{...},"frequencies_hz":[...],...} 1a2b3c4d
//! P <freq index> <lag index> <lag updates> <fix ns> <bearing ns> <x m> <y m> <xi> <side> 89abcdef
//! PF <ns> <x m> <y m> 0a1b2c3d                              (paper: a fix of the pairing)
//! PB <freq index> <ns> <xi> 4e5f6a7b                        (paper: a bearing of the pairing)
//! B <freq index> <ns> <xi> <strongest xi> <var> <power> 01234567      (sine)
//! F <ns> <x m> <y m> 76543210                                         (sine)
//! R 0123abcd                                                          (sine: a refit)
//! ```
//! Floats are written in Rust's shortest round-trip form, so a reload is exact.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::config::{ArrayConfig, Config, Method, OrientationConfig, Side};
pub use crate::orientation::JournalRecord;

mod line;
use crate::base::events;
pub use line::crc32;
use line::{checked, parse_record, record_text, with_crc};

/// The journal's file name under `live.state_dir`.
pub const JOURNAL_FILE: &str = "pairs.journal";
const MAGIC: &str = "sonorient-journal v1 ";

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error(
        "{path}: in use by another sonorient daemon ({reason}); one daemon per live.state_dir"
    )]
    Locked { path: PathBuf, reason: String },
    #[error("journal {path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        source: std::io::Error,
    },
    #[error(
        "journal {path} belongs to a calibration run with a different configuration \
         (`{key}` differs: journal {journal}, config {config}); run `sonorient run --reset` \
         to start a fresh run (the old journal is kept, renamed)"
    )]
    ConfigMismatch {
        path: PathBuf,
        key: String,
        journal: String,
        config: String,
    },
    #[error(
        "journal {path}: the header line is unreadable ({reason}); run `sonorient run \
         --reset` to start a fresh run (the old journal is kept, renamed)"
    )]
    BadHeader { path: PathBuf, reason: String },
}

/// The keys of the config that decide what a pair means (the paper's journal, as written
/// since journal v1).
#[derive(Debug, Clone, PartialEq, Serialize)]
struct Fingerprint<'a> {
    array: &'a ArrayConfig,
    frequencies_hz: &'a [f64],
    update_s: f64,
    lags_updates: Vec<i64>,
    eta_max: f64,
    eta_min: f64,
    eta_step: f64,
    side: Side,
    bearings_from_subarray_centre: bool,
    /// The sine fit's keys: its run re-applied gives the same state only under them.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    sine: Option<SineKeys<'a>>,
}

/// What else decides the sine fit's state: the method, the memory, the whole
/// orientation section (its caps, robust loss, GPS model) and the ship's speed limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
struct SineKeys<'a> {
    method: Method,
    remembering_factor: f64,
    smoothing_subarrays: usize,
    orientation: &'a OrientationConfig,
    max_ship_speed_mps: f64,
}

fn fingerprint(config: &Config) -> serde_json::Value {
    let o = &config.orientation;
    let b = &config.bearing;
    serde_json::to_value(Fingerprint {
        array: &config.array,
        frequencies_hz: &b.frequencies_hz,
        update_s: b.update_s,
        lags_updates: o.lags_updates(),
        eta_max: o.eta_max,
        eta_min: o.eta_min,
        eta_step: o.eta_step,
        side: o.side,
        bearings_from_subarray_centre: o.bearings_from_subarray_centre,
        sine: (o.method == Method::Sine).then_some(SineKeys {
            method: o.method,
            remembering_factor: b.remembering_factor,
            smoothing_subarrays: b.smoothing_subarrays,
            orientation: o,
            max_ship_speed_mps: config.live.max_ship_speed_mps,
        }),
    })
    .unwrap_or(serde_json::Value::Null)
}

/// What [`Journal::open`] found.
#[derive(Debug, Clone, Default)]
pub struct JournalLoad {
    /// The records, in the order written.
    pub records: Vec<JournalRecord>,
    /// A torn or damaged last record, cut away.
    pub truncated: u64,
    /// Damaged lines before the last one, skipped (left in the file). A damaged span that
    /// took line ends with it (a zeroed block) is one line here, however many records it
    /// held: see `damaged_bytes` and `lost_records_estimate`.
    pub skipped: u64,
    /// The bytes of the skipped and cut lines (newlines included): what is lost, counted
    /// exactly.
    pub damaged_bytes: u64,
    /// About how many records the damaged bytes held, at the good records' mean length
    /// (rounded; at least one a damaged line). An estimate: the records themselves cannot
    /// be counted once their line ends are gone.
    pub lost_records_estimate: u64,
    /// Where an old journal went (`--reset`).
    pub renamed_to: Option<PathBuf>,
}

/// The open journal, appending.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    pending: String,
    written: u64,
}

/// The first key (dotted path) where two JSON values differ, with both values.
fn first_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
) -> Option<(String, String, String)> {
    use serde_json::Value::Object;
    match (a, b) {
        (Object(x), Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let null = serde_json::Value::Null;
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                first_difference(x.get(k).unwrap_or(&null), y.get(k).unwrap_or(&null), &sub)
            })
        }
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

/// The config key a fingerprint field comes from.
fn config_key(field: &str) -> String {
    match field {
        "frequencies_hz" | "update_s" | "remembering_factor" | "smoothing_subarrays" => {
            format!("bearing.{field}")
        }
        "max_ship_speed_mps" => format!("live.{field}"),
        f if f.starts_with("array.") || f.starts_with("orientation.") => f.to_string(),
        "lags_updates" => "orientation.lag_*_updates".to_string(),
        f => format!("orientation.{f}"),
    }
}

impl Journal {
    /// Opens (or starts) the journal of `config` under `state_dir`, creating the directory.
    /// `reset`: an existing journal is renamed with a timestamp and a fresh one started.
    pub fn open(
        state_dir: &Path,
        config: &Config,
        reset: bool,
    ) -> Result<(Journal, JournalLoad), JournalError> {
        let path = state_dir.join(JOURNAL_FILE);
        let io = |action: &'static str| {
            let path = path.clone();
            move |source| JournalError::Io {
                path,
                action,
                source,
            }
        };
        std::fs::create_dir_all(state_dir).map_err(io("creating its directory"))?;
        let mut load = JournalLoad::default();
        if reset && path.exists() {
            let stamp = chrono::Utc::now().format("%Y%m%dT%H%M%S%.3fZ");
            let renamed = state_dir.join(format!("{JOURNAL_FILE}.{stamp}"));
            std::fs::rename(&path, &renamed).map_err(io("renaming it for --reset"))?;
            tracing::info!(
                event = events::JOURNAL_RESET,
                old = %renamed.display(),
                "previous calibration run kept"
            );
            load.renamed_to = Some(renamed);
        }
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&path)
            .map_err(io("opening"))?;
        // One daemon per journal: a second one would append the same pairs twice.
        if let Err(e) = file.try_lock() {
            return Err(JournalError::Locked {
                path,
                reason: e.to_string(),
            });
        }
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io("reading"))?;
        let expected = fingerprint(config);

        // Complete lines only; a tail without its newline is a torn write.
        let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let mut keep = complete;
        // The raw byte count of each damaged line, newline included.
        let mut damaged: Vec<u64> = Vec::new();
        if complete < bytes.len() {
            load.truncated += 1;
            damaged.push((bytes.len() - complete) as u64);
        }
        // The raw length of each complete line (the lossy text below may differ: an
        // invalid byte there is 3), one for one with `lines`.
        let raw_len: Vec<u64> = match complete {
            0 => Vec::new(),
            _ => bytes[..complete - 1]
                .split(|&b| b == b'\n')
                .map(|l| l.len() as u64 + 1)
                .collect(),
        };
        let text = String::from_utf8_lossy(&bytes[..complete]);
        let mut lines: Vec<&str> = text.split_terminator('\n').collect();
        // A damaged last complete record is torn too (written partly, then a newline of a
        // later write): cut it, so that the file ends on a good record.
        // Offsets in the raw bytes, not the lossy text (an invalid byte there is 3 bytes).
        if lines.len() > 1 && lines.last().and_then(|l| checked(l)).is_none() {
            lines.pop();
            damaged.push(raw_len.get(lines.len()).copied().unwrap_or(0));
            keep = bytes[..complete - 1]
                .iter()
                .rposition(|&b| b == b'\n')
                .map_or(0, |i| i + 1);
            load.truncated += 1;
        }
        if lines.is_empty() && !bytes.is_empty() {
            // Never wipe what cannot be read: the operator decides (--reset keeps it).
            return Err(JournalError::BadHeader {
                path,
                reason: format!("{} bytes without a complete header line", bytes.len()),
            });
        }
        let header_ok = match lines.first() {
            None => false,
            Some(first) => {
                let text = checked(first).ok_or_else(|| JournalError::BadHeader {
                    path: path.clone(),
                    reason: "checksum mismatch".into(),
                })?;
                let json = text
                    .strip_prefix(MAGIC)
                    .ok_or_else(|| JournalError::BadHeader {
                        path: path.clone(),
                        reason: "not a sonorient journal v1".into(),
                    })?;
                let found: serde_json::Value =
                    serde_json::from_str(json).map_err(|e| JournalError::BadHeader {
                        path: path.clone(),
                        reason: e.to_string(),
                    })?;
                // The method first: under another one every record means something else.
                let method = |v: &serde_json::Value| v.get("method").cloned();
                let difference = match (method(&found), method(&expected)) {
                    (a, b) if a != b => Some((
                        "method".to_string(),
                        a.map_or("paper".into(), |m| m.to_string()),
                        b.map_or("paper".into(), |m| m.to_string()),
                    )),
                    _ => first_difference(&found, &expected, ""),
                };
                if let Some((field, journal, config)) = difference {
                    return Err(JournalError::ConfigMismatch {
                        path,
                        key: config_key(&field),
                        journal,
                        config,
                    });
                }
                true
            }
        };
        let mut good_bytes = 0u64;
        for (i, line) in lines.iter().enumerate().skip(1) {
            let len = raw_len.get(i).copied().unwrap_or(0);
            match checked(line).and_then(parse_record) {
                Some(r) => {
                    load.records.push(r);
                    good_bytes += len;
                }
                None => {
                    load.skipped += 1;
                    damaged.push(len);
                }
            }
        }
        load.damaged_bytes = damaged.iter().sum();
        let mean = match load.records.len() as u64 {
            0 => None,
            n => Some(good_bytes as f64 / n as f64),
        };
        load.lost_records_estimate = damaged
            .iter()
            .map(|&b| mean.map_or(1, |m| ((b as f64 / m).round() as u64).max(1)))
            .sum();
        if keep < bytes.len() || !header_ok {
            let keep = if header_ok { keep } else { 0 };
            file.set_len(keep as u64)
                .map_err(io("truncating a torn record"))?;
            file.seek(SeekFrom::End(0)).map_err(io("seeking"))?;
        }
        if load.truncated > 0 || load.skipped > 0 {
            tracing::warn!(
                event = events::JOURNAL_DAMAGED,
                journal = %path.display(),
                truncated = load.truncated,
                skipped_lines = load.skipped,
                damaged_bytes = load.damaged_bytes,
                lost_records_estimate = load.lost_records_estimate,
                kept = load.records.len(),
                "journal had torn or damaged lines ({} bytes, about {} records at the mean \
                 record length; a damaged span that took its line ends cannot be counted \
                 exactly); they were dropped",
                load.damaged_bytes,
                load.lost_records_estimate
            );
        }
        let mut journal = Journal {
            path,
            file,
            pending: String::new(),
            written: load.records.len() as u64,
        };
        if !header_ok {
            journal.pending = with_crc(&format!("{MAGIC}{expected}"));
            journal.flush()?;
        }
        Ok((journal, load))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Records in the journal, including those appended but not yet flushed.
    pub fn records(&self) -> u64 {
        self.written
    }

    /// Queues a record; [`Self::flush`] writes it.
    pub fn append(&mut self, record: &JournalRecord) {
        self.pending.push_str(&with_crc(&record_text(record)));
        self.written += 1;
    }

    /// Writes the queued records in one write (into the kernel: they survive the process).
    pub fn flush(&mut self) -> Result<(), JournalError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let result = self.file.write_all(self.pending.as_bytes());
        self.pending.clear();
        result.map_err(|source| JournalError::Io {
            path: self.path.clone(),
            action: "appending",
            source,
        })
    }

    /// Flushes and asks the disk to keep it (power loss).
    pub fn sync(&mut self) -> Result<(), JournalError> {
        self.flush()?;
        self.file.sync_data().map_err(|source| JournalError::Io {
            path: self.path.clone(),
            action: "syncing",
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::base::fix::LocalFix;
    use crate::orientation::{JournaledPair, Pair, PaperRecord, SineBearing, SineRecord};

    fn record(i: u32) -> JournalRecord {
        JournalRecord::Paper(PaperRecord::Pair(JournaledPair {
            frequency_index: (i % 3) as usize,
            lag_index: (i % 7) as usize,
            pair: Pair {
                fix_time_ns: 1_700_000_000_000_000_000 + i64::from(i) * 1_000_000_000,
                bearing_time_ns: 1_700_000_000_000_000_000 + i64::from(i) * 2_000_000_000,
                lag_updates: i64::from(i % 7),
                x_m: 0.1 + f64::from(i) / 3.0,
                y_m: -1234.567_890_123 * f64::from(i),
                xi: (f64::from(i) * 0.37).sin(),
                side: if i % 2 == 0 { 1 } else { -1 },
            },
        }))
    }

    fn write(dir: &Path, config: &Config, n: u32) {
        let (mut j, load) = Journal::open(dir, config, false).unwrap();
        assert!(load.records.is_empty());
        for i in 0..n {
            j.append(&record(i));
        }
        j.sync().unwrap();
    }

    #[test]
    fn records_reload_exactly_and_appends_continue() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        write(dir.path(), &config, 10);
        let (mut j, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records, (0..10).map(record).collect::<Vec<_>>());
        assert_eq!((load.truncated, load.skipped), (0, 0));
        assert_eq!(j.records(), 10);
        j.append(&record(10));
        j.flush().unwrap();
        drop(j);
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records.len(), 11);
        assert_eq!(load.records[10], record(10));
    }

    #[test]
    fn a_torn_last_record_is_cut_and_counted() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        write(dir.path(), &config, 5);
        let path = dir.path().join(JOURNAL_FILE);
        let full = std::fs::read(&path).unwrap();
        // Half of the last line: no newline.
        let last_start = full[..full.len() - 1]
            .iter()
            .rposition(|&b| b == b'\n')
            .unwrap()
            + 1;
        let cut = last_start + (full.len() - last_start) / 2;
        std::fs::write(&path, &full[..cut]).unwrap();
        let (j, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records, (0..4).map(record).collect::<Vec<_>>());
        assert_eq!(load.truncated, 1);
        drop(j);
        assert_eq!(std::fs::read(&path).unwrap(), &full[..last_start]);

        // A damaged (bit-flipped) last complete line is cut as well.
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 5] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records.len(), 3);
        assert_eq!(load.truncated, 1);

        // A damaged line in the middle is skipped, the rest kept.
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let damaged = text.replacen("P 1 1 1", "P 1 1 2", 1);
        assert_ne!(damaged, text);
        std::fs::write(&path, damaged).unwrap();
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records, vec![record(0), record(2)]);
        assert_eq!((load.truncated, load.skipped), (0, 1));
    }

    /// Issue 11 item 15: 40 kB zeroed in the middle took their line ends with them, so one
    /// damaged line hides many records; the load says the bytes and about how many.
    #[test]
    fn a_zeroed_block_counts_its_bytes_and_about_its_records() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        write(dir.path(), &config, 1218);
        let path = dir.path().join(JOURNAL_FILE);
        let mut bytes = std::fs::read(&path).unwrap();
        let from = bytes.len() / 3;
        bytes[from..from + 40_000].fill(0);
        std::fs::write(&path, &bytes).unwrap();
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        let lost = 1218 - load.records.len() as u64;
        eprintln!(
            "zeroed 40000 bytes: {lost} records lost, {} bytes damaged, estimate {}",
            load.damaged_bytes, load.lost_records_estimate
        );
        assert_eq!((load.truncated, load.skipped), (0, 1));
        assert!(lost > 100, "lost {lost}");
        // The damaged line: the 40 kB and the two records they cut into.
        assert!(
            (40_000..40_000 + 200).contains(&load.damaged_bytes),
            "{}",
            load.damaged_bytes
        );
        // Within a record or two of the truth (the records are of similar length).
        assert!(
            load.lost_records_estimate.abs_diff(lost) <= 2,
            "estimate {} of {lost} lost",
            load.lost_records_estimate
        );
    }

    #[test]
    fn a_non_utf8_tail_cuts_only_itself_and_a_second_daemon_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        write(dir.path(), &config, 20);
        let path = dir.path().join(JOURNAL_FILE);
        let good = std::fs::read(&path).unwrap();
        // 2000 invalid bytes and a newline: 6000 bytes in the lossy text, 2001 in the file.
        let mut bytes = good.clone();
        bytes.extend(std::iter::repeat_n(0xff, 2000));
        bytes.push(b'\n');
        std::fs::write(&path, &bytes).unwrap();
        let (j, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records.len(), 20);
        assert_eq!(load.truncated, 1);
        assert_eq!(std::fs::read(&path).unwrap(), good);
        // The journal is locked while open.
        let err = Journal::open(dir.path(), &config, false).err().unwrap();
        assert!(
            err.to_string().contains("another sonorient daemon"),
            "{err}"
        );
        drop(j);
        // A file of garbage without a single complete line is refused, not wiped.
        std::fs::write(&path, vec![0xffu8; 5000]).unwrap();
        let err = Journal::open(dir.path(), &config, false).err().unwrap();
        assert!(
            err.to_string().contains("without a complete header line"),
            "{err}"
        );
        assert_eq!(std::fs::read(&path).unwrap().len(), 5000);
    }

    #[test]
    fn a_different_config_is_refused_naming_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        write(dir.path(), &config, 3);
        let mut other = config.clone();
        other.bearing.frequencies_hz = vec![444.0, 666.0].into();
        let err = Journal::open(dir.path(), &other, false).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("bearing.frequencies_hz"), "{text}");
        assert!(
            text.contains(JOURNAL_FILE) && text.contains("--reset"),
            "{text}"
        );
        let mut other = config.clone();
        other.array.spacing_m = 0.9;
        let text = Journal::open(dir.path(), &other, false)
            .unwrap_err()
            .to_string();
        assert!(text.contains("array.spacing_m"), "{text}");
        // Keys that do not change what a pair means are not in the fingerprint.
        let mut other = config.clone();
        other.live.frame_buffer = 7;
        other.bearing.scan_step = 0.001;
        assert_eq!(
            Journal::open(dir.path(), &other, false)
                .unwrap()
                .1
                .records
                .len(),
            3
        );
    }

    #[test]
    fn reset_keeps_the_old_journal_renamed() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        write(dir.path(), &config, 4);
        let old = std::fs::read(dir.path().join(JOURNAL_FILE)).unwrap();
        let mut other = config.clone();
        other.orientation.side = Side::Right;
        let (j, load) = Journal::open(dir.path(), &other, true).unwrap();
        assert!(load.records.is_empty());
        assert_eq!(j.records(), 0);
        let renamed = load.renamed_to.unwrap();
        assert_eq!(std::fs::read(&renamed).unwrap(), old);
        assert!(renamed
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("pairs.journal.20"));
        drop(j);
        let (_, load) = Journal::open(dir.path(), &other, false).unwrap();
        assert!(load.records.is_empty());
    }

    /// The sine fit's records: every kind, floats of every kind (NaN power: unknown).
    fn sine_records() -> Vec<JournalRecord> {
        let mut out = Vec::new();
        for i in 0..12u32 {
            let t = 1_700_000_000_000_000_000 + i64::from(i) * 1_000_000_000;
            out.push(JournalRecord::Sine(SineRecord::Fix(LocalFix {
                timestamp_ns: t,
                x_m: 0.1 + f64::from(i) / 3.0,
                y_m: -1234.567_890_123 * f64::from(i),
            })));
            out.push(JournalRecord::Sine(SineRecord::Bearing(SineBearing {
                frequency_index: (i % 3) as usize,
                t_ns: t,
                xi: (f64::from(i) * 0.37).sin(),
                strongest_xi: (f64::from(i) * 0.41).cos(),
                var: 1e-7 / (1.0 + f64::from(i)),
                power: if i == 5 { f64::NAN } else { 1.0 / 3.0 },
            })));
            if i % 4 == 3 {
                out.push(JournalRecord::Sine(SineRecord::Refit));
            }
        }
        out
    }

    fn same(a: &JournalRecord, b: &JournalRecord) -> bool {
        // NaN != NaN: compare the texts, which hold every bit that matters.
        record_text(a) == record_text(b)
    }

    #[test]
    fn sine_records_reload_exactly_and_their_keys_are_in_the_fingerprint() {
        let dir = tempfile::tempdir().unwrap();
        let config = Config::default();
        assert_eq!(config.orientation.method, Method::Sine);
        let (mut j, _) = Journal::open(dir.path(), &config, false).unwrap();
        let records = sine_records();
        for r in &records {
            j.append(r);
        }
        j.flush().unwrap();
        drop(j);
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records.len(), records.len());
        assert!(load.records.iter().zip(&records).all(|(a, b)| same(a, b)));
        assert!(records
            .iter()
            .all(|r| parse_record(&record_text(r)).is_some()));
        // A key the sine fit depends on, which the paper's pairs do not.
        let mut other = config.clone();
        other.orientation.robust_loss = crate::config::RobustLoss::Tukey;
        let text = Journal::open(dir.path(), &other, false)
            .unwrap_err()
            .to_string();
        assert!(text.contains("`orientation.robust_loss`"), "{text}");
        // The other method: its records mean something else.
        let mut paper = config.clone();
        paper.orientation.method = Method::Paper;
        let text = Journal::open(dir.path(), &paper, false)
            .unwrap_err()
            .to_string();
        assert!(text.contains("`orientation.method`"), "{text}");
        // A torn sine record is cut like a pair.
        let path = dir.path().join(JOURNAL_FILE);
        let full = std::fs::read(&path).unwrap();
        std::fs::write(&path, &full[..full.len() - 4]).unwrap();
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records.len(), records.len() - 1);
        assert_eq!(load.truncated, 1);
    }

    #[test]
    fn the_paper_pairing_inputs_reload_exactly_and_are_not_counted_as_pairs() {
        let dir = tempfile::tempdir().unwrap();
        let mut config = Config::default();
        config.orientation.method = Method::Paper;
        let (mut j, _) = Journal::open(dir.path(), &config, false).unwrap();
        let mut records = Vec::new();
        for i in 0..6u32 {
            records.push(JournalRecord::Paper(PaperRecord::Fix(LocalFix {
                timestamp_ns: 1_700_000_000_000_000_000 + i64::from(i) * 1_000_000_000,
                x_m: 0.1 + f64::from(i) / 3.0,
                y_m: -1234.567_890_123 * f64::from(i),
            })));
            records.push(JournalRecord::Paper(PaperRecord::Bearing {
                frequency_index: (i % 3) as usize,
                t_ns: 1_700_000_000_000_000_000 + i64::from(i) * 2_000_000_000,
                xi: (f64::from(i) * 0.37).sin(),
            }));
            records.push(record(i));
        }
        for r in &records {
            j.append(r);
        }
        j.flush().unwrap();
        drop(j);
        let (_, load) = Journal::open(dir.path(), &config, false).unwrap();
        assert_eq!(load.records, records);
        // Readers that count pairs count the "P " lines: 6 of the 18.
        let text = std::fs::read_to_string(dir.path().join(JOURNAL_FILE)).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("P ")).count(), 6);
    }

    #[test]
    fn a_damaged_header_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(JOURNAL_FILE), "garbage\nP 1\n").unwrap();
        let text = Journal::open(dir.path(), &Config::default(), false)
            .unwrap_err()
            .to_string();
        assert!(
            text.contains(JOURNAL_FILE) && text.contains("--reset"),
            "{text}"
        );
    }
}
