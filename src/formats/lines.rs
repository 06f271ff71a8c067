//! Lines out of a byte stream (a socket, a serial port, datagrams), each at most a fixed
//! length: a peer that sends garbage at line rate, or never a newline, costs one bounded
//! buffer. Shared by the live NMEA, gpsd and AIS readers.

/// Splits bytes into lines (LF, a CR before it dropped); longer lines are cut off and
/// reported as overlong, never held.
#[derive(Debug, Clone)]
pub struct LineSplitter {
    line: Vec<u8>,
    max: usize,
    overlong: bool,
}

/// One line out of the splitter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line<'a> {
    Text(&'a [u8]),
    /// Longer than the limit: its bytes were dropped.
    Overlong,
}

impl LineSplitter {
    /// Lines of at most `max` bytes.
    pub fn new(max: usize) -> LineSplitter {
        LineSplitter {
            line: Vec::with_capacity(max),
            max,
            overlong: false,
        }
    }

    /// Feeds `bytes`; `each` gets every line they complete.
    pub fn push(&mut self, bytes: &[u8], each: &mut dyn FnMut(Line<'_>)) {
        for &b in bytes {
            if b == b'\n' {
                self.end_line(each);
            } else if self.line.len() < self.max {
                self.line.push(b);
            } else {
                self.overlong = true;
            }
        }
    }

    /// Ends the line in progress, if any (the end of a datagram or of a connection).
    pub fn finish(&mut self, each: &mut dyn FnMut(Line<'_>)) {
        if !self.line.is_empty() || self.overlong {
            self.end_line(each);
        }
    }

    /// Forgets the line in progress (a new connection: its start is not this line's).
    pub fn reset(&mut self) {
        self.line.clear();
        self.overlong = false;
    }

    fn end_line(&mut self, each: &mut dyn FnMut(Line<'_>)) {
        if self.overlong {
            each(Line::Overlong);
        } else {
            let text = self.line.strip_suffix(b"\r").unwrap_or(&self.line);
            each(Line::Text(text));
        }
        self.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(splitter: &mut LineSplitter, chunks: &[&[u8]]) -> Vec<Option<String>> {
        let mut out = Vec::new();
        for c in chunks {
            splitter.push(c, &mut |l| {
                out.push(match l {
                    Line::Text(t) => Some(String::from_utf8_lossy(t).into_owned()),
                    Line::Overlong => None,
                })
            });
        }
        out
    }

    #[test]
    fn lines_split_across_chunks_and_crlf() {
        let mut s = LineSplitter::new(16);
        let got = lines(&mut s, &[b"ab", b"c\r\nde\n\n", b"f"]);
        assert_eq!(
            got,
            vec![Some("abc".into()), Some("de".into()), Some(String::new())]
        );
        let mut rest = Vec::new();
        s.finish(&mut |l| rest.push(l == Line::Text(b"f")));
        assert_eq!(rest, vec![true]);
    }

    #[test]
    fn an_endless_line_is_bounded_and_reported_once() {
        let mut s = LineSplitter::new(8);
        let noise = vec![b'x'; 1 << 20];
        let got = lines(&mut s, &[&noise, &noise, b"\nok\n"]);
        assert_eq!(got, vec![None, Some("ok".into())]);
        assert!(s.line.capacity() <= 8);
    }
}

/// Why a text log could not be read through [`read_text_log`].
#[derive(Debug)]
pub enum TextLogError {
    Io(std::io::Error),
    /// More than 1% control bytes (in the first [`SNIFF_BYTES`], or over the whole input):
    /// binary input given by mistake (a WAV, UBX).
    NotText {
        control: u64,
        total: u64,
    },
    /// More than the limit's bytes: a device that never ends.
    TooLarge,
}

/// Bytes read before deciding whether the input is text at all.
pub const SNIFF_BYTES: u64 = 64 * 1024;

/// Streams a text log to `chunk`, buffer by buffer, with the checks every log reader
/// makes: a few stray control bytes (serial noise) are the reader's garbage lines; many
/// are binary input; more than `limit` bytes is refused.
pub fn read_text_log(
    mut input: impl std::io::BufRead,
    limit: u64,
    chunk: &mut dyn FnMut(&[u8]),
) -> Result<(), TextLogError> {
    let (mut total, mut control) = (0u64, 0u64);
    loop {
        let buf = match input.fill_buf() {
            Ok([]) => break,
            Ok(buf) => buf,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(TextLogError::Io(e)),
        };
        let n = buf.len();
        let sniffing = total < SNIFF_BYTES;
        control += buf
            .iter()
            .filter(|&&b| (b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r')) || b == 0x7f)
            .count() as u64;
        chunk(buf);
        input.consume(n);
        total += n as u64;
        if sniffing && control * 100 > total {
            return Err(TextLogError::NotText { control, total });
        }
        if total > limit {
            return Err(TextLogError::TooLarge);
        }
    }
    if control * 100 > total {
        return Err(TextLogError::NotText { control, total });
    }
    Ok(())
}
