//! A headless Chromium driven over the DevTools protocol, for tests of pages in a real
//! browser. `--dump-dom --virtual-time-budget` never returns while a page holds an
//! EventSource open, so pages are read with `Runtime.evaluate` instead.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::{Message, WebSocket};

/// The longest wait for Chromium's DevTools URL and for the reply to any one command.
const TIMEOUT: Duration = Duration::from_secs(30);

/// Chromium's flags but for the profile and the window size.
const FLAGS: &str = "--headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage \
                     --no-first-run --no-default-browser-check --remote-debugging-port=0";

/// Chromium's process, killed and reaped when dropped (also on the error paths of
/// `launch`, so that a failed launch leaves nothing running).
struct Process(Child);

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A headless Chromium with one DevTools connection and, after `open`, one page.
pub struct Browser {
    // Fields drop in this order: the process goes before its profile directory.
    process: Process,
    ws: WebSocket<TcpStream>,
    next_id: u64,
    session: Option<String>,
    width: u32,
    height: u32,
    _profile: tempfile::TempDir,
}

impl Browser {
    /// None when no chromium binary is found (the caller decides whether that is a failure).
    pub fn find() -> Option<PathBuf> {
        if let Some(path) = std::env::var_os("SONORIENT_CHROMIUM").filter(|p| !p.is_empty()) {
            // Named explicitly: returned as it is, so that a wrong path fails in `launch`.
            return Some(PathBuf::from(path));
        }
        let dirs = std::env::var_os("PATH")?;
        ["chromium", "chromium-browser", "google-chrome"]
            .iter()
            .find_map(|name| {
                std::env::split_paths(&dirs)
                    .map(|dir| dir.join(name))
                    .find(|path| path.is_file())
            })
    }

    /// Starts `binary` headless in a window of `width`×`height` and connects to its DevTools.
    pub fn launch(binary: &Path, width: u32, height: u32) -> Result<Browser, String> {
        let profile = tempfile::tempdir().map_err(|e| format!("a profile directory: {e}"))?;
        let mut child = Command::new(binary)
            .args(FLAGS.split(' '))
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg(format!("--window-size={width},{height}"))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("{} does not start: {e}", binary.display()))?;
        let stderr = child.stderr.take().ok_or("no stderr pipe")?;
        let process = Process(child);

        // The thread outlives `launch` and drains stderr so that Chromium never blocks on a
        // full pipe; once `rx` is gone its sends fail and the lines are dropped.
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let deadline = Instant::now() + TIMEOUT;
        let mut seen = Vec::new();
        let url = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(line) => match line.split_once("DevTools listening on ") {
                    Some((_, url)) => break url.trim().to_string(),
                    None => seen.push(line),
                },
                Err(e) => {
                    let why = match e {
                        mpsc::RecvTimeoutError::Timeout => format!("in {TIMEOUT:?}"),
                        mpsc::RecvTimeoutError::Disconnected => "before its stderr closed".into(),
                    };
                    let (binary, seen) = (binary.display(), seen.join("\n"));
                    return Err(format!(
                        "no DevTools URL from {binary} {why}; stderr:\n{seen}"
                    ));
                }
            }
        };

        // ws://127.0.0.1:PORT/devtools/browser/ID
        let host = url
            .strip_prefix("ws://")
            .and_then(|rest| rest.split('/').next())
            .ok_or_else(|| format!("not a ws:// URL: {url}"))?;
        let stream = TcpStream::connect(host).map_err(|e| format!("connecting to {host}: {e}"))?;
        // Every read is bounded (`call` narrows it to the command's deadline).
        stream
            .set_read_timeout(Some(TIMEOUT))
            .and_then(|()| stream.set_write_timeout(Some(TIMEOUT)))
            .map_err(|e| format!("socket timeouts: {e}"))?;
        let (ws, _) = tungstenite::client(url.as_str(), stream)
            .map_err(|e| format!("the WebSocket handshake with {url}: {e}"))?;
        Ok(Browser {
            process,
            ws,
            next_id: 0,
            session: None,
            width,
            height,
            _profile: profile,
        })
    }

    /// Opens url in a new target and attaches (flatten sessions), enables Page and Runtime.
    pub fn open(&mut self, url: &str) -> Result<(), String> {
        // The target starts blank so that the metrics apply before the page loads.
        let target = self.call(None, "Target.createTarget", json!({ "url": "about:blank" }))?;
        let target_id = field(&target, "targetId")?;
        let params = json!({ "targetId": target_id, "flatten": true });
        let attached = self.call(None, "Target.attachToTarget", params)?;
        self.session = Some(field(&attached, "sessionId")?.to_string());
        self.page("Page.enable", json!({}))?;
        self.page("Runtime.enable", json!({}))?;
        let metrics = json!({
            "width": self.width, "height": self.height, "deviceScaleFactor": 1, "mobile": false
        });
        self.page("Emulation.setDeviceMetricsOverride", metrics)?;
        let navigated = self.page("Page.navigate", json!({ "url": url }))?;
        match navigated.get("errorText") {
            Some(error) => Err(format!("{url} does not load: {error}")),
            None => Ok(()),
        }
    }

    /// Runtime.evaluate with returnByValue and awaitPromise; Err on an exception (with its text).
    pub fn eval(&mut self, expression: &str) -> Result<Value, String> {
        let params =
            json!({ "expression": expression, "returnByValue": true, "awaitPromise": true });
        let reply = self.page("Runtime.evaluate", params)?;
        if let Some(details) = reply.get("exceptionDetails") {
            let text = details["exception"]["description"]
                .as_str()
                .or(details["text"].as_str())
                .unwrap_or("an exception");
            return Err(format!("{expression} throws: {text}"));
        }
        // `undefined` (and NaN, Infinity) come without a value.
        Ok(reply["result"].get("value").cloned().unwrap_or(Value::Null))
    }

    /// Polls eval(expression) every 100 ms until it returns a JSON value that is truthy (not null/false/0/""), or the timeout passes; returns the last value or Err naming the expression and the last value.
    pub fn wait_for(&mut self, expression: &str, timeout: Duration) -> Result<Value, String> {
        let deadline = Instant::now() + timeout;
        loop {
            // An exception only counts as not-yet: the page may still be loading.
            let last = self.eval(expression);
            if let Ok(value) = &last {
                if truthy(value) {
                    return last;
                }
            }
            if Instant::now() >= deadline {
                let last = last.unwrap_or_else(|e| Value::String(format!("error: {e}")));
                return Err(format!("{expression} not true in {timeout:?}: {last}"));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Page.captureScreenshot (png) written to path.
    pub fn screenshot(&mut self, path: &Path) -> Result<(), String> {
        let reply = self.page("Page.captureScreenshot", json!({ "format": "png" }))?;
        let png = base64_decode(field(&reply, "data")?)?;
        std::fs::write(path, png).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// A command to the page opened last.
    fn page(&mut self, method: &str, params: Value) -> Result<Value, String> {
        let session = self.session.clone().ok_or("no page: call open first")?;
        self.call(Some(&session), method, params)
    }

    /// Sends a command (to the browser, or to a page's session) and waits for the reply
    /// with its id, skipping events; the result, or Err with the protocol's error.
    fn call(&mut self, to: Option<&str>, method: &str, params: Value) -> Result<Value, String> {
        self.next_id += 1;
        let id = self.next_id;
        let mut command = json!({ "id": id, "method": method, "params": params });
        if let Some(session) = to {
            command["sessionId"] = json!(session);
        }
        self.ws
            .send(Message::text(command.to_string()))
            .map_err(|e| format!("{method}: sending: {e}"))?;
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(format!("{method}: no reply in {TIMEOUT:?}"));
            }
            self.ws
                .get_mut()
                .set_read_timeout(Some(left))
                .map_err(|e| format!("{method}: socket timeout: {e}"))?;
            let text = match self.ws.read() {
                Ok(Message::Text(text)) => text,
                Ok(_) => continue, // tungstenite answers pings itself
                Err(e) => return Err(format!("{method}: reading: {e}")),
            };
            let mut reply: Value =
                serde_json::from_str(&text).map_err(|e| format!("{method}: a reply: {e}"))?;
            if reply["id"] != id {
                continue;
            }
            if let Some(error) = reply.get("error") {
                return Err(format!("{method}: {error}"));
            }
            return Ok(reply["result"].take());
        }
    }
}

impl Drop for Browser {
    /// Browser.close first, so that Chromium takes its renderer and utility processes down
    /// with it; then `Process` kills it (if it is still there) and waits for it.
    fn drop(&mut self) {
        let close = json!({ "id": 0, "method": "Browser.close" });
        if self.ws.send(Message::text(close.to_string())).is_ok() {
            let deadline = Instant::now() + Duration::from_secs(5);
            while Instant::now() < deadline && matches!(self.process.0.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

/// The string `key` of a reply's result.
fn field<'a>(result: &'a Value, key: &str) -> Result<&'a str, String> {
    result[key]
        .as_str()
        .ok_or_else(|| format!("no {key} in {result}"))
}

/// JavaScript's truthiness, for the values `returnByValue` gives.
fn truthy(value: &Value) -> bool {
    !matches!(value, Value::Null | Value::Bool(false))
        && value.as_f64() != Some(0.0)
        && value.as_str() != Some("")
}

/// Standard base64 (the screenshot's encoding) to bytes; padding is ignored.
fn base64_decode(text: &str) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(text.len() / 4 * 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes().filter(|&c| c != b'=') {
        let sextet = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return Err(format!("not base64: byte {c:#04x}")),
        };
        // Only the low `bits` bits are pending; the higher ones may shift out.
        acc = (acc << 6) | u32::from(sextet);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    Ok(out)
}
