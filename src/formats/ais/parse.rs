//! One line at a time through the TAG block, the sentence, reassembly, decoding and
//! placement; each line counted once in [`AisStats`]. Shared by the log reader and the
//! live stream, which differ only in where a line without a TAG time gets its time.

use super::assemble::{Assembled, Assembler, Message};
use super::decode::{decode, Decoded};
use super::placement::place;
use super::sentence::{parse_sentence, SentenceError};
use super::tag::{split_tag, TagError};
use super::{AisPosition, AisStatic, AisStats};
use crate::formats::lines::Line;

/// Where the decoded messages go.
pub(super) struct Out<'a> {
    pub positions: &'a mut Vec<AisPosition>,
    pub statics: &'a mut Vec<AisStatic>,
}

#[derive(Debug)]
pub(super) struct Parser {
    pub(super) stats: AisStats,
    assembler: Assembler,
    /// The unarmoured payload, reused line after line.
    bits: Vec<u8>,
}

impl Default for Parser {
    fn default() -> Self {
        Parser {
            stats: AisStats::default(),
            assembler: Assembler::default(),
            // The longest payload of a supported message is type 5's 424 bits.
            bits: Vec::with_capacity(128),
        }
    }
}

impl Parser {
    /// One line (its newline removed). `arrival_ns` is the time a live line arrived,
    /// used when it has no TAG time; None in a file, where such a line is untimed.
    pub(super) fn line(&mut self, line: Line<'_>, arrival_ns: Option<i64>, out: &mut Out<'_>) {
        let text = match line {
            Line::Overlong => {
                self.stats.lines += 1;
                self.stats.overlong += 1;
                return;
            }
            Line::Text(t) => t.trim_ascii(),
        };
        if text.is_empty() {
            return;
        }
        self.stats.lines += 1;
        let (tag_ns, sentence) = match split_tag(text) {
            Ok(split) => split,
            Err(TagError::BadChecksum) => {
                self.stats.bad_checksum += 1;
                return;
            }
            Err(TagError::Malformed) => {
                self.stats.garbage += 1;
                return;
            }
        };
        let receive_ns = tag_ns.or(arrival_ns);
        if let Some(t) = receive_ns {
            self.stats.incomplete += self.assembler.expire(t);
        }
        let fragment = match parse_sentence(sentence) {
            Ok(f) => f,
            Err(SentenceError::BadChecksum) => {
                self.stats.bad_checksum += 1;
                return;
            }
            Err(SentenceError::Garbage) => {
                self.stats.garbage += 1;
                return;
            }
            Err(SentenceError::Unsupported) => {
                self.stats.unsupported += 1;
                return;
            }
        };
        if fragment.count == 1 {
            self.message(fragment.payload, fragment.fill_bits, receive_ns, out);
            return;
        }
        match self
            .assembler
            .push(&fragment, receive_ns, &mut self.stats.incomplete)
        {
            Assembled::Held => self.stats.fragments += 1,
            Assembled::Complete(Message {
                payload,
                fill_bits,
                receive_ns,
            }) => self.message(&payload, fill_bits, receive_ns, out),
        }
    }

    /// The end of the input: groups still pending are incomplete.
    pub(super) fn finish(&mut self) {
        self.stats.incomplete += self.assembler.clear();
    }

    /// A whole message, counted on the line that completed it.
    fn message(
        &mut self,
        payload: &[u8],
        fill_bits: u8,
        receive_ns: Option<i64>,
        out: &mut Out<'_>,
    ) {
        let Some(receive_ns) = receive_ns else {
            self.stats.untimed += 1;
            return;
        };
        match decode(payload, fill_bits, &mut self.bits) {
            Decoded::Position(r) => {
                let (timestamp_ns, time_from) = place(receive_ns, r.second);
                self.stats.positions += 1;
                if r.second.is_some_and(|s| s >= 60) {
                    self.stats.timestamp_unavailable += 1;
                }
                out.positions.push(AisPosition {
                    mmsi: r.mmsi,
                    receive_ns,
                    timestamp_ns,
                    latitude_deg: r.latitude_deg,
                    longitude_deg: r.longitude_deg,
                    sog_knots: r.sog_knots,
                    cog_deg: r.cog_deg,
                    heading_deg: r.heading_deg,
                    message_type: r.message_type,
                    class: r.class,
                    time_from,
                });
            }
            Decoded::Static(s) => {
                self.stats.statics += 1;
                out.statics.push(AisStatic { receive_ns, ..s });
            }
            Decoded::Unsupported => self.stats.unsupported += 1,
            Decoded::Unavailable => self.stats.unavailable_position += 1,
            Decoded::Garbage => self.stats.garbage += 1,
        }
    }
}
