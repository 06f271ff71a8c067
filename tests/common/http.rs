//! A plain HTTP/1.1 client over std's TcpStream for the web tests: a GET answered whole,
//! and an event stream read line by line (no client crate: the server's framing is what
//! is tested).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

/// Status code and body of one request (`Connection: close`, so the body ends at EOF).
pub fn request(addr: SocketAddr, method: &str, path: &str) -> (u16, String) {
    raw(
        addr,
        format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
}

pub fn get(addr: SocketAddr, path: &str) -> (u16, String) {
    request(addr, "GET", path)
}

/// `bytes` sent as they are; the status code (0 when the reply is not HTTP) and body.
pub fn raw(addr: SocketAddr, bytes: &[u8]) -> (u16, String) {
    let mut s = TcpStream::connect(addr).expect("the web server accepts");
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(bytes).unwrap();
    let mut reply = Vec::new();
    let _ = s.read_to_end(&mut reply);
    let text = String::from_utf8_lossy(&reply).to_string();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, dechunk(&body))
}

/// A chunked body's chunks joined (axum sends JSON with a length, but be safe).
fn dechunk(body: &str) -> String {
    let mut out = String::new();
    let mut rest = body;
    loop {
        let Some((size, after)) = rest.split_once("\r\n") else {
            return body.to_string();
        };
        let Ok(n) = usize::from_str_radix(size.trim(), 16) else {
            return body.to_string(); // not chunked
        };
        if n == 0 || after.len() < n {
            return out;
        }
        out.push_str(&after[..n]);
        rest = after[n..].trim_start_matches("\r\n");
    }
}

/// An open `/events` stream.
pub struct EventStream {
    reader: BufReader<TcpStream>,
    pub status: u16,
    /// Bytes of the stream read so far (after the headers).
    pub bytes: usize,
}

impl EventStream {
    pub fn open(addr: SocketAddr) -> EventStream {
        let mut s = TcpStream::connect(addr).expect("the web server accepts");
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        // HTTP/1.0: the stream comes unchunked, ended by the close.
        write!(
            s,
            "GET /events HTTP/1.0\r\nHost: {addr}\r\nAccept: text/event-stream\r\n\r\n"
        )
        .unwrap();
        let mut reader = BufReader::new(s);
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        let status = line
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or(0);
        // The headers.
        loop {
            line.clear();
            if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                break;
            }
        }
        EventStream {
            reader,
            status,
            bytes: 0,
        }
    }

    /// The next update's JSON (chunk-size lines and keep-alive comments skipped), or None
    /// when none arrives within `timeout`.
    pub fn next_update(&mut self, timeout: Duration) -> Option<serde_json::Value> {
        let end = Instant::now() + timeout;
        let mut line = String::new();
        while Instant::now() < end {
            line.clear();
            match self.reader.read_line(&mut line) {
                Ok(0) => return None,
                Ok(n) => {
                    self.bytes += n;
                    if let Some(data) = line.trim_end().strip_prefix("data: ") {
                        return serde_json::from_str(data).ok();
                    }
                }
                Err(_) => return None,
            }
        }
        None
    }
}

/// Connects and sends the request for `/events`, then never reads: a stalled page. Its
/// receive buffer is made small (the kernel's smallest, about 2 KiB) so that it fills
/// within a few updates: loopback buffers otherwise hold a whole test run.
pub fn stalled_page(addr: SocketAddr) -> TcpStream {
    let socket = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
    socket.set_recv_buffer_size(1).unwrap();
    socket
        .connect(&addr.into())
        .expect("the web server accepts");
    let mut s: TcpStream = socket.into();
    write!(s, "GET /events HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
    // The first byte of the reply: the server has taken the page (its place among
    // web.max_pages), not merely the kernel the connection.
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let mut first = [0u8; 1];
    s.read_exact(&mut first)
        .expect("the server answers the page");
    s
}

/// Bytes a stalled page can read at once, without waiting: what the kernel queued for it
/// (one read: reading on would let the server send more).
pub fn queued(stream: &mut TcpStream) -> usize {
    stream.set_nonblocking(true).unwrap();
    let mut buf = vec![0u8; 1 << 22];
    stream.read(&mut buf).unwrap_or(0)
}
