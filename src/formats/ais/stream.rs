//! AIS as it arrives live: UDP datagrams of one or more sentences (AIS-catcher, rtl-ais,
//! gpsd's relay), or a TCP byte stream. A sentence with a TAG block `c:` is timed by it;
//! one without, by when it arrived. The same checks and counts as a log.

use super::parse::{Out, Parser};
use super::{AisPosition, AisStatic, AisStats, MAX_LINE_BYTES};
use crate::formats::lines::LineSplitter;

/// A live AIS feed; see the module documentation.
pub struct AisStream {
    lines: LineSplitter,
    parser: Parser,
}

impl Default for AisStream {
    fn default() -> Self {
        AisStream {
            lines: LineSplitter::new(MAX_LINE_BYTES),
            parser: Parser::default(),
        }
    }
}

impl AisStream {
    /// One datagram that arrived at `arrival_ns` (UTC ns): its sentences, the last one
    /// ended even without a newline. Decoded reports are appended to `positions` and
    /// `statics`.
    pub fn push_datagram(
        &mut self,
        bytes: &[u8],
        arrival_ns: i64,
        positions: &mut Vec<AisPosition>,
        statics: &mut Vec<AisStatic>,
    ) {
        self.push(bytes, arrival_ns, positions, statics);
        let parser = &mut self.parser;
        let mut out = Out { positions, statics };
        self.lines
            .finish(&mut |l| parser.line(l, Some(arrival_ns), &mut out));
    }

    /// Bytes of a stream (TCP) that arrived at `arrival_ns`; a line cut between two calls
    /// is timed by the call that ends it.
    pub fn push(
        &mut self,
        bytes: &[u8],
        arrival_ns: i64,
        positions: &mut Vec<AisPosition>,
        statics: &mut Vec<AisStatic>,
    ) {
        let parser = &mut self.parser;
        let mut out = Out { positions, statics };
        self.lines
            .push(bytes, &mut |l| parser.line(l, Some(arrival_ns), &mut out));
    }

    /// The stream broke (a reconnection): the partial line is dropped.
    pub fn restart(&mut self) {
        self.lines.reset();
    }

    pub fn stats(&self) -> &AisStats {
        &self.parser.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::ais::write::{self, PositionFields};

    fn report(mmsi: u32, second: u8) -> write::Armoured {
        write::class_a_position(
            1,
            &PositionFields {
                mmsi,
                latitude_deg: 54.6,
                longitude_deg: 18.8,
                sog_knots: Some(10.0),
                cog_deg: Some(90.0),
                heading_deg: Some(91.0),
                second,
            },
        )
    }

    /// 2026-06-01T12:00:00Z.
    const NOON_S: i64 = 20_605 * 86_400 + 12 * 3600;
    const S: i64 = 1_000_000_000;

    #[test]
    fn a_datagram_of_several_lines_timed_by_tag_or_arrival() {
        let tagged = write::tagged_lines((NOON_S + 10) as f64, &report(1, 9), 'A', 0);
        let bare = write::sentences(&report(2, 59), 'B', 0);
        let datagram = format!("{}\r\n{}", tagged[0], bare[0]);
        let mut s = AisStream::default();
        let (mut positions, mut statics) = (Vec::new(), Vec::new());
        let arrival = (NOON_S + 61) * S;
        s.push_datagram(datagram.as_bytes(), arrival, &mut positions, &mut statics);
        assert_eq!(positions.len(), 2, "{}", s.stats());
        assert_eq!(
            (positions[0].mmsi, positions[0].receive_ns),
            (1, (NOON_S + 10) * S)
        );
        assert_eq!(positions[0].timestamp_ns, (NOON_S + 9) * S);
        // No TAG: the arrival, 12:01:01; its :59 is 12:00:59.
        assert_eq!((positions[1].mmsi, positions[1].receive_ns), (2, arrival));
        assert_eq!(positions[1].timestamp_ns, (NOON_S + 59) * S);
        assert!(statics.is_empty());
    }

    #[test]
    fn a_line_split_across_pushes_and_garbage_between() {
        let line = write::tagged_lines(NOON_S as f64, &report(3, 0), 'A', 0).remove(0) + "\n";
        let mut s = AisStream::default();
        let (mut positions, mut statics) = (Vec::new(), Vec::new());
        s.push(&[0xffu8; 1 << 16], 0, &mut positions, &mut statics);
        s.push(b"\n", 0, &mut positions, &mut statics);
        let (a, b) = line.split_at(20);
        s.push(a.as_bytes(), 0, &mut positions, &mut statics);
        s.push(b.as_bytes(), 0, &mut positions, &mut statics);
        s.push(b"!AIVDM,1,1,,A,1,0*00\n", 0, &mut positions, &mut statics);
        assert_eq!(positions.len(), 1);
        let st = s.stats();
        assert_eq!(
            (st.lines, st.overlong, st.positions, st.bad_checksum),
            (3, 1, 1, 1)
        );
        // A restart drops a partial line.
        s.push(a.as_bytes(), 0, &mut positions, &mut statics);
        s.restart();
        s.push(b.as_bytes(), 0, &mut positions, &mut statics);
        assert_eq!((s.stats().lines, s.stats().garbage), (4, 1));
    }
}
