//! The headless-Chromium driver of tests/common/browser.rs, against a page that holds an
//! EventSource open (what makes `chromium --dump-dom` hang).

use crate::common;

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::time::Duration;

use common::browser::Browser;

const PAGE: &str = r#"<!doctype html>
<html><body style="font: 64px sans-serif">
<p id="x">waiting</p>
<script>
  window.ticks = 0;
  new EventSource('/events').onmessage = () => { window.ticks += 1; };
  setTimeout(() => { document.getElementById('x').textContent = String(6*7); }, 200);
</script>
</body></html>"#;

/// Answers `/events` with a stream that never ends, and any other GET with `PAGE`.
fn answer(mut stream: TcpStream) -> std::io::Result<()> {
    let mut reader = BufReader::new(stream.try_clone()?);
    let mut request = String::new();
    reader.read_line(&mut request)?;
    let mut header = String::new();
    while reader.read_line(&mut header)? > 2 {
        header.clear(); // up to the blank line
    }
    if request.split_whitespace().nth(1) == Some("/events") {
        stream.write_all(b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\n\r\n")?;
        loop {
            // Ends when the browser hangs up and the write fails.
            stream.write_all(b"data: tick\n\n")?;
            std::thread::sleep(Duration::from_millis(200));
        }
    }
    write!(
        stream,
        "HTTP/1.1 200 OK\r\nContent-Type: text/html; charset=utf-8\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{PAGE}",
        PAGE.len()
    )
}

#[test]
fn reads_and_screenshots_a_page_with_an_open_event_source() {
    let Some(binary) = Browser::find() else {
        if std::env::var_os("SONORIENT_SKIP_BROWSER").is_some_and(|v| v == "1") {
            eprintln!("no Chromium; skipped as SONORIENT_SKIP_BROWSER=1 asks");
            return;
        }
        panic!(
            "no Chromium (SONORIENT_CHROMIUM, or chromium, chromium-browser or google-chrome \
             on PATH): install the Debian package `chromium` (CI installs it), or set \
             SONORIENT_SKIP_BROWSER=1 to skip the browser tests"
        );
    };
    let listener = TcpListener::bind("127.0.0.1:0").expect("a local port");
    let url = format!("http://{}/", listener.local_addr().expect("its address"));
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            std::thread::spawn(move || answer(stream));
        }
    });

    let mut browser = Browser::launch(&binary, 800, 600).unwrap_or_else(|e| panic!("{e}"));
    browser.open(&url).unwrap_or_else(|e| panic!("{e}"));
    let wait = Duration::from_secs(10);
    browser
        .wait_for("document.getElementById('x').textContent === '42'", wait)
        .unwrap_or_else(|e| panic!("{e}"));
    // Read while the stream is demonstrably open and delivering.
    browser
        .wait_for("window.ticks >= 2", wait)
        .unwrap_or_else(|e| panic!("{e}"));
    let text = browser.eval("document.getElementById('x').textContent");
    assert_eq!(text, Ok(serde_json::json!("42")));
    let thrown = browser.eval("null.x").expect_err("an exception is an Err");
    assert!(thrown.contains("TypeError"), "{thrown}");

    let dir = common::scratch();
    let path = dir.path().join("page.png");
    browser.screenshot(&path).unwrap_or_else(|e| panic!("{e}"));
    let png = std::fs::read(&path).expect("the screenshot is written");
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n"),
        "not a PNG: {:?}",
        &png[..png.len().min(16)]
    );
    assert!(png.len() > 1000, "a PNG of only {} bytes", png.len());
    // IHDR: width and height, big-endian, after the signature and the chunk's header.
    let size = |at: usize| u32::from_be_bytes(png[at..at + 4].try_into().expect("4 bytes"));
    assert_eq!(
        (size(16), size(20)),
        (800, 600),
        "the screenshot has the metrics' size"
    );
}
