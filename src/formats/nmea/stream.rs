//! NMEA 0183 as it arrives live (a socket, a serial port, datagrams): the log reader's
//! parser, fed line by line, each epoch's fix handed out as soon as its RMC and GGA are
//! both in (or the next epoch starts). The same checks and counts as a replayed log.

use super::read::LogParser;
use super::NmeaStats;
use crate::base::fix::Fix;
use crate::formats::lines::{Line, LineSplitter};

/// The longest line kept (as the log reader: NMEA allows 82 characters).
pub const MAX_LINE_BYTES: usize = 1024;

/// A live NMEA stream; see the module documentation.
pub struct NmeaStream {
    lines: LineSplitter,
    parser: LogParser,
}

impl Default for NmeaStream {
    fn default() -> Self {
        NmeaStream {
            lines: LineSplitter::new(MAX_LINE_BYTES),
            parser: LogParser::default(),
        }
    }
}

impl NmeaStream {
    /// Bytes of a stream; completed fixes are appended to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Fix>) {
        let parser = &mut self.parser;
        self.lines.push(bytes, &mut |l| line(parser, l));
        self.parser.complete_fixes(out);
    }

    /// One datagram: its sentences, the last one ended even without a newline.
    pub fn push_datagram(&mut self, bytes: &[u8], out: &mut Vec<Fix>) {
        let parser = &mut self.parser;
        self.lines.push(bytes, &mut |l| line(parser, l));
        self.lines.finish(&mut |l| line(parser, l));
        self.parser.complete_fixes(out);
    }

    /// The stream broke (a reconnection): the partial line is dropped, the epoch in
    /// progress handed out, and the date forgotten until the next RMC.
    pub fn restart(&mut self, out: &mut Vec<Fix>) {
        self.lines.reset();
        self.parser.flush();
        self.parser.forget_date();
        self.parser.complete_fixes(out);
    }

    /// The end: the epoch in progress handed out.
    pub fn finish(&mut self, out: &mut Vec<Fix>) {
        let parser = &mut self.parser;
        self.lines.finish(&mut |l| line(parser, l));
        self.parser.flush();
        self.parser.complete_fixes(out);
    }

    pub fn stats(&self) -> &NmeaStats {
        &self.parser.stats
    }
}

fn line(parser: &mut LogParser, l: Line<'_>) {
    match l {
        Line::Text(t) => parser.line_bytes(t, false),
        Line::Overlong => parser.line_bytes(&[], true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::nmea::parse_nmea_log;

    /// Two epochs of RMC and GGA, as the simulator writes them.
    fn log() -> String {
        use crate::formats::nmea::write::{gga_sentence, rmc_sentence};
        let mut text = String::new();
        for k in 0..2 {
            let fix = Fix {
                timestamp_ns: 1_780_308_000_000_000_000 + k * 1_000_000_000,
                latitude_deg: 54.6,
                longitude_deg: 18.8 + 1e-4 * k as f64,
                quality: 1,
                hdop: 0.9,
                source_id: 0,
            };
            text += &format!("{}\r\n{}\r\n", rmc_sentence(&fix), gga_sentence(&fix));
        }
        text
    }

    /// Any cut of the bytes gives the fixes of the whole log read at once.
    #[test]
    fn a_stream_cut_anywhere_gives_the_logs_fixes() {
        let log = log();
        let whole = parse_nmea_log(&log);
        assert_eq!(whole.fixes.len(), 2, "{:?}", whole.stats);
        for cut in 0..log.len() {
            let mut s = NmeaStream::default();
            let mut out = Vec::new();
            s.push(&log.as_bytes()[..cut], &mut out);
            s.push(&log.as_bytes()[cut..], &mut out);
            s.finish(&mut out);
            assert_eq!(out, whole.fixes, "cut at {cut}");
            assert_eq!(s.stats(), &whole.stats);
        }
    }

    /// An epoch is out as soon as both its sentences are, not at the next epoch.
    #[test]
    fn a_fix_is_out_once_its_rmc_and_gga_are_in() {
        let mut s = NmeaStream::default();
        let mut out = Vec::new();
        let first_two: String = log().lines().take(2).map(|l| format!("{l}\n")).collect();
        s.push(first_two.as_bytes(), &mut out);
        assert_eq!(out.len(), 1);
    }

    #[test]
    fn garbage_is_counted_and_bounded() {
        let mut s = NmeaStream::default();
        let mut out = Vec::new();
        s.push(&[0xffu8; 1 << 20], &mut out);
        s.push(b"\n$GPXYZ,1,2*00\nnot nmea\n", &mut out);
        s.push_datagram(log().as_bytes(), &mut out);
        let st = s.stats();
        assert_eq!(out.len(), 2);
        assert_eq!((st.unparsable, st.bad_checksum), (2, 1), "{st:?}");
    }
}
