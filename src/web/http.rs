//! The HTTP side of `sonorient web` (axum on tokio): the page, its event stream and the
//! JSON API. Read-only: every route is a GET; anything else is 404 or 405.
//!
//! A page's stream is pulled by its connection: an update is built only when the browser
//! has taken the last one, so a stalled browser costs a parked task and nothing else. The
//! view's lock is held only to copy what changed (the curves are computed once per
//! change for all pages), never while sending.

use std::convert::Infallible;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::{Query, State};
use axum::http::{header, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use futures_util::stream::Stream;
use serde::{Deserialize, Serialize};
use tokio::sync::{watch, OwnedSemaphorePermit, Semaphore};

use super::view::{Cursor, LiveView};
use crate::base::events;

/// The page: one document, its script and style inline (a ship has no internet).
pub const PAGE_HTML: &str = include_str!("page.html");

/// A page's update when nothing changed: the ages on it move.
const HEARTBEAT: Duration = Duration::from_secs(1);

/// What the handlers share.
pub struct AppState {
    pub view: Arc<Mutex<LiveView>>,
    /// The view's version, set by the iceoryx2 thread after each batch.
    pub changed: watch::Receiver<u64>,
    /// True when the server stops: open streams end.
    pub stopping: watch::Receiver<bool>,
    pub pages: Arc<Semaphore>,
    pub max_pages: usize,
    pub min_interval: Duration,
    refused: Mutex<(u64, Option<Instant>)>,
}

impl AppState {
    pub fn new(
        view: Arc<Mutex<LiveView>>,
        changed: watch::Receiver<u64>,
        stopping: watch::Receiver<bool>,
        max_pages: usize,
        updates_per_s: f64,
    ) -> AppState {
        AppState {
            view,
            changed,
            stopping,
            pages: Arc::new(Semaphore::new(max_pages)),
            max_pages,
            min_interval: Duration::from_secs_f64(1.0 / updates_per_s),
            refused: Mutex::new((0, None)),
        }
    }
}

type Shared = Arc<AppState>;

/// The routes.
pub fn router(state: Shared) -> Router {
    Router::new()
        .route("/", get(page))
        .route("/events", get(events_stream))
        .route("/api/estimate", get(api_estimate))
        .route("/api/status", get(api_status))
        .route("/api/bearings", get(api_bearings))
        .route("/api/track", get(api_track))
        .fallback(not_found)
        .with_state(state)
}

/// A JSON error body with its status.
#[derive(Debug, Serialize)]
struct ApiError {
    error: String,
}

fn error(status: StatusCode, message: impl Into<String>) -> Response {
    (
        status,
        Json(ApiError {
            error: message.into(),
        }),
    )
        .into_response()
}

async fn not_found(uri: axum::http::Uri) -> Response {
    error(
        StatusCode::NOT_FOUND,
        format!(
            "no such page: {} (there are /, /events, /api/estimate, /api/status, \
             /api/bearings?since=T, /api/track)",
            uri.path()
        ),
    )
}

async fn page() -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        PAGE_HTML,
    )
        .into_response()
}

/// The view; one a panic left poisoned is still read (it only feeds a display).
fn lock(state: &AppState) -> Result<std::sync::MutexGuard<'_, LiveView>, Response> {
    Ok(state.view.lock().unwrap_or_else(|p| p.into_inner()))
}

async fn api_estimate(State(state): State<Shared>) -> Response {
    let line = match lock(&state) {
        Ok(v) => v.estimate_line(),
        Err(r) => return r,
    };
    match line {
        Some(l) => Json(l).into_response(),
        None => error(StatusCode::NOT_FOUND, "no estimate yet"),
    }
}

async fn api_status(State(state): State<Shared>) -> Response {
    let status = match lock(&state) {
        Ok(v) => v.status_view(Instant::now()),
        Err(r) => return r,
    };
    match status {
        Some(s) => Json(s).into_response(),
        None => error(StatusCode::NOT_FOUND, "no status from the daemon yet"),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BearingsQuery {
    /// UTC: nanoseconds since 1970 or RFC 3339.
    since: Option<String>,
}

/// A bearing for tools: the wire's nanoseconds.
#[derive(Debug, Serialize)]
struct ApiBearing {
    timestamp_ns: i64,
    frequency_index: u32,
    frequency_hz: f64,
    xi: f64,
    peak_over_floor_db: f32,
}

async fn api_bearings(
    State(state): State<Shared>,
    query: Result<Query<BearingsQuery>, axum::extract::rejection::QueryRejection>,
) -> Response {
    let Ok(Query(q)) = query else {
        return error(
            StatusCode::BAD_REQUEST,
            "the only parameter is since=T (UTC nanoseconds or RFC 3339)",
        );
    };
    let since_ns = match q.since.as_deref() {
        None => i64::MIN,
        Some(t) => match parse_time(t) {
            Some(ns) => ns,
            None => {
                return error(
                    StatusCode::BAD_REQUEST,
                    format!("since={t:?} is neither UTC nanoseconds nor RFC 3339"),
                )
            }
        },
    };
    let (dots, frequencies) = match lock(&state) {
        Ok(v) => (v.bearings_since(since_ns), v.meta().frequencies_hz.clone()),
        Err(r) => return r,
    };
    let out: Vec<ApiBearing> = dots
        .iter()
        .map(|d| ApiBearing {
            timestamp_ns: d.timestamp_ns,
            frequency_index: d.f,
            frequency_hz: frequencies.get(d.f as usize).copied().unwrap_or(f64::NAN),
            xi: d.xi,
            peak_over_floor_db: d.peak_db,
        })
        .collect();
    Json(out).into_response()
}

fn parse_time(t: &str) -> Option<i64> {
    t.parse::<i64>()
        .ok()
        .or_else(|| crate::base::time::parse_rfc3339_ns(t).ok())
}

#[derive(Debug, Serialize)]
struct ApiFix {
    timestamp_ns: i64,
    latitude_deg: f64,
    longitude_deg: f64,
    /// East and North of sensor 0, metres.
    x_m: f64,
    y_m: f64,
}

async fn api_track(State(state): State<Shared>) -> Response {
    let track: Vec<ApiFix> = match lock(&state) {
        Ok(v) => v
            .track()
            .iter()
            .map(|p| ApiFix {
                timestamp_ns: p.timestamp_ns,
                latitude_deg: p.latitude_deg,
                longitude_deg: p.longitude_deg,
                x_m: p.x_m,
                y_m: p.y_m,
            })
            .collect(),
        Err(r) => return r,
    };
    Json(track).into_response()
}

/// One page's stream: its position in the view, and its place among `web.max_pages`.
struct PageStream {
    state: Shared,
    cursor: Cursor,
    changed: watch::Receiver<u64>,
    stopping: watch::Receiver<bool>,
    last_sent: Option<Instant>,
    _permit: OwnedSemaphorePermit,
}

async fn events_stream(State(state): State<Shared>) -> Response {
    let Ok(permit) = Arc::clone(&state.pages).try_acquire_owned() else {
        warn_refused(&state);
        return error(
            StatusCode::SERVICE_UNAVAILABLE,
            format!(
                "{} pages are open already (web.max_pages); close one and reload",
                state.max_pages
            ),
        );
    };
    let stream = PageStream {
        cursor: Cursor::default(),
        changed: state.changed.clone(),
        stopping: state.stopping.clone(),
        last_sent: None,
        state,
        _permit: permit,
    };
    Sse::new(updates(stream))
        .keep_alive(KeepAlive::new().interval(Duration::from_secs(15)))
        .into_response()
}

/// Logs refused pages at most once a minute, with the count since the last log.
fn warn_refused(state: &AppState) {
    let Ok(mut r) = state.refused.lock() else {
        return;
    };
    r.0 += 1;
    let now = Instant::now();
    if r.1
        .is_none_or(|t| now.duration_since(t) >= Duration::from_secs(60))
    {
        tracing::warn!(
            event = events::WEB_PAGE_REFUSED,
            refused = r.0,
            max_pages = state.max_pages,
            "pages refused: web.max_pages are open"
        );
        *r = (0, Some(now));
    }
}

/// The updates of one page: the first at once (everything so far), then one per change,
/// no closer than `1 / web.updates_per_s`, and a heartbeat each second.
fn updates(stream: PageStream) -> impl Stream<Item = Result<Event, Infallible>> {
    futures_util::stream::unfold(stream, |mut s| async move {
        if let Some(last) = s.last_sent {
            tokio::select! {
                _ = tokio::time::sleep_until((last + s.state.min_interval).into()) => {}
                _ = s.stopping.wait_for(|stop| *stop) => return None,
            }
            let fresh = {
                let v = s.state.view.lock().unwrap_or_else(|p| p.into_inner());
                v.changed_for(&s.cursor)
            };
            if !fresh {
                tokio::select! {
                    // This page's own receiver: `changed` returns once per new version.
                    r = s.changed.changed() => r.ok()?,
                    _ = tokio::time::sleep(HEARTBEAT) => {}
                    _ = s.stopping.wait_for(|stop| *stop) => return None,
                }
            }
            if *s.stopping.borrow() {
                return None;
            }
        }
        // Seen: the next wait is for a version after this update's.
        s.changed.borrow_and_update();
        let now = Instant::now();
        let update = {
            let mut v = s.state.view.lock().unwrap_or_else(|p| p.into_inner());
            v.update(&mut s.cursor, now)
        };
        s.last_sent = Some(now);
        // Nothing here fails to serialise (non-finite floats become null).
        let data = serde_json::to_string(&update).unwrap_or_else(|_| "{}".into());
        Some((Ok(Event::default().event("update").data(data)), s))
    })
}
