//! `sonorient web` against the real daemon fed by `sonorient simulate --live`: the page in
//! headless Chromium (read over the DevTools protocol), its reconnection, pages that stall,
//! and requests that are wrong.

use crate::common;

use std::net::SocketAddr;
use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;

use common::browser::Browser;
use common::http::{self, EventStream};
use common::live::{play, start_daemon, stop};
use common::{bin, ChildGuard};

/// Starts `sonorient web` on `listen` and returns it with the address it logged.
fn start_web(dir: &Path, cfg: &str, listen: &str) -> (ChildGuard, SocketAddr) {
    let web = ChildGuard::spawn_logged(dir, "web", &["web", "--config", cfg, "--listen", listen]);
    web.wait_for_event("web_listening");
    let log = web.log();
    let line = log
        .lines()
        .find(|l| l.contains("event=\"web_listening\""))
        .unwrap();
    let address = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix("address="))
        .expect("the listening event names its address");
    (web, address.parse().unwrap())
}

fn json(addr: SocketAddr, path: &str) -> Value {
    let (status, body) = http::get(addr, path);
    assert_eq!(status, 200, "{path}: {body}");
    serde_json::from_str(&body).unwrap_or_else(|e| panic!("{path}: {e}: {body}"))
}

/// The estimate once its sequence stops changing for 2 s (the player has finished).
fn settled_estimate(addr: SocketAddr) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut last = json(addr, "/api/estimate");
    loop {
        std::thread::sleep(Duration::from_secs(2));
        let now = json(addr, "/api/estimate");
        if now["sequence"] == last["sequence"] || Instant::now() > deadline {
            return now;
        }
        last = now;
    }
}

fn browser() -> Option<Browser> {
    let Some(binary) = Browser::find() else {
        assert!(
            std::env::var("SONORIENT_SKIP_BROWSER").is_ok_and(|v| v == "1"),
            "no Chromium: install the Debian package `chromium` (.ci/run does), or set \
             SONORIENT_SKIP_BROWSER=1 to skip the browser tests"
        );
        return None;
    };
    Some(Browser::launch(&binary, 1280, 1180).expect("Chromium starts"))
}

const WAIT: Duration = Duration::from_secs(90);

/// Issue 14 item 5: the page in a real browser, mid-run and at the end, against the API;
/// the server restarted under the page, which reconnects by itself.
#[test]
fn the_page_in_a_browser_shows_the_daemons_estimate_track_and_bearings() {
    let Some(mut page) = browser() else { return };
    let dir = common::scratch();
    let (config, _root) = common::default_config_file(dir.path(), "web-page");
    let cfg = config.to_str().unwrap();
    // The server first: it waits for the daemon's services and leaves their sizing to it.
    let (web, addr) = start_web(dir.path(), cfg, "127.0.0.1:0");
    web.wait_for_event("web_waiting");
    let daemon = start_daemon(dir.path(), cfg);
    assert!(daemon.log().contains("fix_buffer=1024"), "{}", daemon.log());
    web.wait_for_event("web_subscribed");
    let mut player =
        ChildGuard::spawn(bin().args(["simulate", "--live", "--speed", "15", "--config", cfg]));
    page.open(&format!("http://{addr}/")).unwrap();

    // Mid-run: the estimate shown, the figures filling.
    page.wait_for(
        "S.estimates.length >= 15 && +document.getElementById('bearing-plot').dataset.points > 100 \
         && +document.getElementById('track-plot').dataset.points > 50",
        WAIT,
    )
    .unwrap();
    let shot = dir.path().join("web-mid-run.png");
    page.screenshot(&shot).unwrap();
    if let Ok(keep) = std::env::var("SONORIENT_WEB_SCREENSHOT") {
        std::fs::copy(&shot, keep).unwrap();
    }
    assert!(std::fs::metadata(&shot).unwrap().len() > 20_000);
    let shown = page
        .eval("document.getElementById('alpha').textContent")
        .unwrap();
    assert!(shown.as_str().unwrap().ends_with('\u{b0}'), "{shown}");

    // The server goes away and comes back on the same address: the page reconnects.
    stop(web);
    page.wait_for(
        "document.getElementById('link').textContent !== 'live'",
        WAIT,
    )
    .unwrap();
    let (_web, again) = start_web(dir.path(), cfg, &addr.to_string());
    assert_eq!(again, addr);
    page.wait_for(
        "S.connects >= 2 && document.getElementById('link').textContent === 'live' \
         && S.estimates.length >= 2",
        WAIT,
    )
    .unwrap();

    // The end of the run: the page's alpha is /api/estimate's, its figures hold what
    // /api/track and /api/bearings hold.
    assert!(player
        .wait_timeout(Duration::from_secs(180))
        .is_some_and(|s| s.success()));
    let estimate = settled_estimate(addr);
    let sequence = estimate["sequence"].as_u64().unwrap();
    page.wait_for(
        &format!("document.getElementById('seq').dataset.sequence === '{sequence}'"),
        WAIT,
    )
    .unwrap();
    let alpha: f64 = page
        .eval("document.getElementById('alpha').dataset.alpha")
        .unwrap()
        .as_str()
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(alpha, estimate["orientation_deg"].as_f64().unwrap());
    let text = page
        .eval("document.getElementById('alpha').textContent")
        .unwrap();
    assert_eq!(
        text.as_str().unwrap(),
        format!("\u{2212}{:.2}\u{b0}", alpha.abs()),
        "alpha {alpha} (the default scene's is negative)"
    );
    let truth = sonorient::simulate::Scenario::default().orientation_deg;
    assert!(
        common::angle_error_deg(alpha, truth) < 0.2,
        "{alpha} vs {truth}"
    );
    let track = json(addr, "/api/track").as_array().unwrap().len();
    let bearings = json(addr, "/api/bearings").as_array().unwrap().len();
    assert!(
        track > 50 && bearings > 100,
        "{track} fixes, {bearings} bearings"
    );
    page.wait_for(
        &format!(
            "+document.getElementById('track-plot').dataset.points === {track} && \
             +document.getElementById('bearing-plot').dataset.points === {bearings}"
        ),
        WAIT,
    )
    .unwrap();
    // The residuals are drawn from the estimate: as many as bearings the track covers.
    let residuals = page
        .eval("+document.getElementById('residual-plot').dataset.points")
        .unwrap();
    assert!(residuals.as_u64().unwrap() > 100, "{residuals}");
    // A page opened now gets the history so far: the same figures.
    page.open(&format!("http://{addr}/")).unwrap();
    page.wait_for(
        &format!(
            "+document.getElementById('track-plot').dataset.points === {track} && \
             +document.getElementById('bearing-plot').dataset.points === {bearings} && \
             document.getElementById('seq').dataset.sequence === '{sequence}'"
        ),
        WAIT,
    )
    .unwrap();
    // Per frequency, what the daemon's detail says: all three kept on the default run.
    let detail = &estimate["detail"];
    assert_eq!(detail["method"], "sine", "{estimate}");
    let states = page
        .eval("Array.from(document.querySelectorAll('#freq-table tbody tr')).map(r => r.cells[9].textContent).join('|')")
        .unwrap();
    assert_eq!(states, Value::String("kept|kept|kept".into()), "{detail}");
    let error = page
        .eval("document.getElementById('page-error').hidden")
        .unwrap();
    assert_eq!(error, Value::Bool(true), "the page shows a script error");
    stop(daemon);
}

/// Issue 14 item 4: a hundred stalled pages (connected, never reading) and one page over
/// `web.max_pages` slow neither the daemon (every frame in, no sequence gap, the estimate
/// it would give alone) nor a page that reads (it gets the final state).
#[test]
fn stalled_pages_slow_neither_the_daemon_nor_a_reading_page() {
    let dir = common::scratch();
    let (config, _root) = common::default_config_file(dir.path(), "web-stall");
    let text = std::fs::read_to_string(&config)
        .unwrap()
        .replace("max_pages = 200", "max_pages = 101");
    std::fs::write(&config, text).unwrap();
    let cfg = config.to_str().unwrap();
    let daemon = start_daemon(dir.path(), cfg);
    let (mut web, addr) = start_web(dir.path(), cfg, "127.0.0.1:0");
    let mut stalled: Vec<_> = (0..100).map(|_| http::stalled_page(addr)).collect();
    let mut reader = EventStream::open(addr);
    assert_eq!(reader.status, 200);
    let refused = EventStream::open(addr);
    assert_eq!(
        refused.status, 503,
        "the page over web.max_pages is refused"
    );
    drop(refused);

    let play = play(cfg, &["--speed", "0"]);
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&play.stdout),
        String::from_utf8_lossy(&play.stderr)
    );
    let played: u64 = said
        .split("played ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the player says how many frames it sent: {said}"));

    // Read until the page holds the daemon's final estimate and counts.
    let mut last = None;
    let mut bearings_on_page = vec![0usize; 3];
    let deadline = Instant::now() + WAIT;
    while Instant::now() < deadline {
        let Some(u) = reader.next_update(Duration::from_secs(10)) else {
            break;
        };
        // Per frequency: each history is sent on its own.
        for (f, d) in u["bearings"].as_array().unwrap().iter().enumerate() {
            if d["reset"] == Value::Bool(true) {
                bearings_on_page[f] = 0;
            }
            bearings_on_page[f] += d["items"].as_array().unwrap().len();
        }
        let done = u["status"]["frames"].as_u64() == Some(played)
            && u["status"]["bearings"].as_u64().is_some_and(|b| b > 0)
            && u["counts"]["bearings"] == u["status"]["bearings"];
        last = Some(u);
        if done {
            break;
        }
    }
    let last = last.expect("the reading page got updates");
    let status = &last["status"];
    assert_eq!(status["sequence_gaps"], 0, "{status}");
    assert_eq!(
        status["frames"].as_u64(),
        Some(played),
        "every frame played: {status}"
    );
    assert_eq!(last["counts"]["bearings"], status["bearings"], "{last}");
    let on_page: usize = bearings_on_page.iter().sum();
    assert_eq!(on_page as u64, status["bearings"].as_u64().unwrap());
    assert!(
        bearings_on_page.iter().all(|&n| n > 100),
        "{bearings_on_page:?}"
    );
    // Idle, the page gets the heartbeat (one a second) and nothing between: 4 s bring 3
    // to 5 updates, where an update at every tick of web.updates_per_s (2) would be 8.
    let start = Instant::now();
    let mut idle = 0;
    while start.elapsed() < Duration::from_secs(4) {
        if reader.next_update(Duration::from_secs(2)).is_some() {
            idle += 1;
        }
    }
    eprintln!("{idle} updates in 4 s idle");
    assert!(
        (2..=6).contains(&idle),
        "{idle} updates in 4 s of an idle run"
    );
    // The stalled pages were behind: what is queued for them is a small part of what the
    // reading page got (the server stopped writing to them when their buffers filled).
    let queued: Vec<usize> = stalled.iter_mut().map(http::queued).collect();
    let most = queued.iter().copied().max().unwrap_or(0);
    eprintln!(
        "stalled pages: at most {most} bytes queued; the reading page read {}",
        reader.bytes
    );
    assert!(
        most < reader.bytes / 4,
        "queued {queued:?} bytes, read {}",
        reader.bytes
    );
    // The stalled pages are still held, and the server still answers.
    assert!(
        web.try_wait().is_none(),
        "the web server died: {}",
        web.log()
    );
    let estimate = json(addr, "/api/estimate");
    assert_eq!(estimate["sequence"], last["estimate"]["sequence"]);
    drop(stalled);
    stop(web);
    stop(daemon);
}

/// Issue 14 item 4: wrong requests get 4xx with a reason, and the server goes on.
#[test]
fn bad_requests_get_4xx_and_the_server_goes_on() {
    let dir = common::scratch();
    let (config, _root) = common::default_config_file(dir.path(), "web-bad");
    let (mut web, addr) = start_web(dir.path(), config.to_str().unwrap(), "127.0.0.1:0");
    let cases: [(&str, &str, u16, &str); 8] = [
        ("GET", "/api/estimate", 404, "no estimate yet"),
        ("GET", "/api/status", 404, "no status"),
        ("GET", "/nope", 404, "no such page"),
        ("POST", "/api/track", 405, ""),
        ("DELETE", "/", 405, ""),
        (
            "GET",
            "/api/bearings?since=yesterday",
            400,
            "since=\\\"yesterday\\\"",
        ),
        (
            "GET",
            "/api/bearings?bogus=1",
            400,
            "the only parameter is since",
        ),
        ("GET", "/api/bearings?since=2026-06-01T10:00:00Z", 200, "[]"),
    ];
    for (method, path, code, says) in cases {
        let (status, body) = http::request(addr, method, path);
        assert_eq!(status, code, "{method} {path}: {body}");
        assert!(body.contains(says), "{method} {path}: {body}");
    }
    let (status, _) = http::raw(addr, b"\x00\x01\x02 not http\r\n\r\n");
    assert!(status == 400 || status == 0, "garbage: {status}");
    let huge = format!(
        "GET / HTTP/1.1\r\nHost: x\r\nX-Big: {}\r\n\r\n",
        "a".repeat(1 << 20)
    );
    let (status, _) = http::raw(addr, huge.as_bytes());
    assert!(
        status == 431 || status == 400 || status == 0,
        "huge header: {status}"
    );
    let (status, page) = http::get(addr, "/");
    assert_eq!(status, 200);
    assert!(page.contains("id=\"alpha\""));
    assert!(
        web.try_wait().is_none(),
        "the web server died: {}",
        web.log()
    );
    stop(web);
}
