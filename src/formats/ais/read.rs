//! AIS logs: one sentence a line (LF or CRLF), each with its TAG block receive time. A
//! line without one has no time and is counted `untimed` (CONVENTIONS.md section 5).
//! Memory is the decoded reports, not the file.

use std::path::{Path, PathBuf};

use super::parse::{Out, Parser};
use super::{AisPosition, AisStatic, AisStats, MAX_LINE_BYTES};
use crate::formats::lines::{read_text_log, LineSplitter, TextLogError};

/// The reports of a log, in the file's order, and what was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct AisLog {
    pub positions: Vec<AisPosition>,
    pub statics: Vec<AisStatic>,
    pub stats: AisStats,
}

#[derive(Debug, thiserror::Error)]
pub enum AisError {
    #[error("cannot read AIS log {}: {source}", .path.display())]
    Unreadable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("AIS log {} is not text: {reason}", .path.display())]
    NotText { path: PathBuf, reason: String },
    #[error("AIS log {} is larger than {limit} bytes", .path.display())]
    TooLarge { path: PathBuf, limit: u64 },
    #[error("AIS log {} has no timed position report ({stats})", .path.display())]
    NoPosition { path: PathBuf, stats: AisStats },
}

/// The largest log read: a month of a busy coastal receiver (50 sentences a second of
/// about 90 bytes with their TAG blocks) is 12 GB; this stops a device that never ends.
pub const MAX_LOG_BYTES: u64 = 32 << 30;

/// Reads and parses an AIS log; an error if it cannot be read, is binary, is larger
/// than [`MAX_LOG_BYTES`], or yields no timed position report at all.
pub fn read_ais_file(path: &Path) -> Result<AisLog, AisError> {
    let file = std::fs::File::open(path).map_err(|source| AisError::Unreadable {
        path: path.to_path_buf(),
        source,
    })?;
    read_ais(std::io::BufReader::with_capacity(1 << 16, file), path)
}

/// [`read_ais_file`] on any byte stream; `path` names it in errors.
pub fn read_ais(input: impl std::io::BufRead, path: &Path) -> Result<AisLog, AisError> {
    read_limited(input, path, MAX_LOG_BYTES)
}

fn read_limited(input: impl std::io::BufRead, path: &Path, limit: u64) -> Result<AisLog, AisError> {
    let mut reader = LogReader::default();
    read_text_log(input, limit, &mut |bytes| reader.push(bytes)).map_err(|e| match e {
        TextLogError::Io(source) => AisError::Unreadable {
            path: path.to_path_buf(),
            source,
        },
        TextLogError::NotText { control, total } => AisError::NotText {
            path: path.to_path_buf(),
            reason: format!("{control} of its first {total} bytes are control bytes"),
        },
        TextLogError::TooLarge => AisError::TooLarge {
            path: path.to_path_buf(),
            limit,
        },
    })?;
    let log = reader.finish();
    if log.positions.is_empty() {
        return Err(AisError::NoPosition {
            path: path.to_path_buf(),
            stats: log.stats,
        });
    }
    Ok(log)
}

/// Parses a log held in memory; never fails (what it skipped is in the stats).
pub fn parse_ais_log(text: &str) -> AisLog {
    let mut reader = LogReader::default();
    reader.push(text.as_bytes());
    reader.finish()
}

struct LogReader {
    lines: LineSplitter,
    parser: Parser,
    log: AisLog,
}

impl Default for LogReader {
    fn default() -> Self {
        LogReader {
            lines: LineSplitter::new(MAX_LINE_BYTES),
            parser: Parser::default(),
            log: AisLog {
                positions: Vec::new(),
                statics: Vec::new(),
                stats: AisStats::default(),
            },
        }
    }
}

impl LogReader {
    fn push(&mut self, bytes: &[u8]) {
        let (parser, log) = (&mut self.parser, &mut self.log);
        let mut out = Out {
            positions: &mut log.positions,
            statics: &mut log.statics,
        };
        self.lines
            .push(bytes, &mut |l| parser.line(l, None, &mut out));
    }

    fn finish(mut self) -> AisLog {
        let (parser, log) = (&mut self.parser, &mut self.log);
        let mut out = Out {
            positions: &mut log.positions,
            statics: &mut log.statics,
        };
        self.lines.finish(&mut |l| parser.line(l, None, &mut out));
        self.parser.finish();
        AisLog {
            stats: self.parser.stats,
            ..self.log
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    /// The gpsd documentation's type 1 with a hand-checked TAG block (see tag.rs).
    const LINE: &str = "\\c:1700000000*5F\\!AIVDM,1,1,,B,177KQJ5000G?tO`K>RA1wUbN0TKH,0*5C";

    #[test]
    fn a_file_is_read_and_its_errors_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ais.log");
        let mut f = std::fs::File::create(&path).unwrap();
        writeln!(f, "{LINE}\r\n\r\nnoise").unwrap();
        drop(f);
        let log = read_ais_file(&path).unwrap();
        assert_eq!(log.positions.len(), 1);
        assert_eq!(
            (log.stats.lines, log.stats.garbage),
            (2, 1),
            "{}",
            log.stats
        );
        assert_eq!(log, parse_ais_log(&std::fs::read_to_string(&path).unwrap()));

        let missing = dir.path().join("none");
        assert!(matches!(
            read_ais_file(&missing),
            Err(AisError::Unreadable { .. })
        ));
        std::fs::write(&path, [0u8; 4096]).unwrap();
        assert!(matches!(
            read_ais_file(&path),
            Err(AisError::NotText { .. })
        ));
        // Without TAG blocks nothing is timed: an error naming the count.
        std::fs::write(&path, format!("{}\n", &LINE[17..])).unwrap();
        let e = read_ais_file(&path).unwrap_err();
        assert!(e.to_string().contains("1 untimed"), "{e}");
        let big = format!("{LINE}\n").repeat(3);
        let e = read_limited(big.as_bytes(), &path, 100).unwrap_err();
        assert!(matches!(e, AisError::TooLarge { limit: 100, .. }), "{e}");
    }
}
