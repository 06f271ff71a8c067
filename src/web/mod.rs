//! `sonorient web`: the live page of a calibration run. A process beside the daemon that
//! subscribes to its outputs over iceoryx2 (`bearings`, `orientation`, `status`) and to
//! the GPS input (`gps`), and serves one page that draws them as they come: the estimate,
//! the track and the array (paper fig. 3), bearings measured and predicted (fig. 4) with
//! their residuals, the estimate's history, and the ingest health. The daemon's hot path
//! is not touched: it publishes as it always did, and its services drop the oldest
//! samples of a reader that falls behind rather than wait for it.
//!
//! - [`view`]: what the page shows, pure (histories bounded by `web.history_points`).
//! - [`ingest`]: the iceoryx2 thread feeding the view.
//! - [`http`]: axum routes: `/` (the page), `/events` (server-sent updates), `/api/*`.

pub mod http;
pub mod ingest;
pub mod view;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::base::events;
use crate::clients::watch::WatchError;
use crate::config::Config;

/// How long open pages get to close when the server stops.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

#[derive(Debug, thiserror::Error)]
pub enum WebError {
    #[error("--listen / web.listen {address}: cannot listen: {source}")]
    Listen {
        address: SocketAddr,
        source: std::io::Error,
    },
    #[error(transparent)]
    Ipc(#[from] WatchError),
    #[error("the iceoryx2 thread: {0}")]
    Thread(String),
    #[error("tokio runtime: {0}")]
    Runtime(std::io::Error),
    #[error("serving HTTP: {0}")]
    Serve(std::io::Error),
}

/// A running server: its address, and how to stop it.
pub struct WebServer {
    pub address: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<(), WebError>>>,
}

impl WebServer {
    /// Stops the server (open pages are closed) and waits for it.
    pub fn stop(mut self) -> Result<(), WebError> {
        self.stop.store(true, Ordering::Relaxed);
        self.join()
    }

    /// Waits until the server stops by itself (the stop flag, or a signal when started
    /// by [`serve_until_signal`]).
    pub fn join(&mut self) -> Result<(), WebError> {
        match self.thread.take() {
            Some(t) => t.join().map_err(|_| WebError::Thread("panicked".into()))?,
            None => Ok(()),
        }
    }
}

impl Drop for WebServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.join();
    }
}

/// Starts the server on `listen` (port 0: any free port) on threads of its own; returns
/// once it listens and its subscribers are open.
pub fn start(config: &Config, listen: SocketAddr) -> Result<WebServer, WebError> {
    start_with(config, listen, Arc::new(AtomicBool::new(false)), false)
}

/// `sonorient web`: serves until SIGINT or SIGTERM; `on_listening` gets the address.
pub fn serve_until_signal(
    config: &Config,
    listen: SocketAddr,
    on_listening: impl FnOnce(SocketAddr),
) -> Result<(), WebError> {
    let mut server = start_with(config, listen, Arc::new(AtomicBool::new(false)), true)?;
    on_listening(server.address);
    server.join()
}

fn start_with(
    config: &Config,
    listen: SocketAddr,
    stop: Arc<AtomicBool>,
    signals: bool,
) -> Result<WebServer, WebError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("sonorient-web")
        .enable_all()
        .build()
        .map_err(WebError::Runtime)?;
    let listener = runtime
        .block_on(tokio::net::TcpListener::bind(listen))
        .map_err(|source| WebError::Listen {
            address: listen,
            source,
        })?;
    let address = listener.local_addr().map_err(|source| WebError::Listen {
        address: listen,
        source,
    })?;

    let view = Arc::new(Mutex::new(view::LiveView::new(config)));
    let (changed_tx, changed_rx) = tokio::sync::watch::channel(0u64);
    let (stopping_tx, stopping_rx) = tokio::sync::watch::channel(false);
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let ingest = {
        let (config, view, stop) = (config.clone(), Arc::clone(&view), Arc::clone(&stop));
        std::thread::Builder::new()
            .name("sonorient-web-ipc".into())
            .spawn(move || ingest::run(&config, &view, &changed_tx, &stop, ready_tx))
            .map_err(|e| WebError::Thread(e.to_string()))?
    };
    match ready_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(_)) | Err(_) => {
            return Err(match ingest.join() {
                Ok(Err(e)) => e.into(),
                _ => WebError::Thread("ended before subscribing".into()),
            })
        }
    }
    let state = Arc::new(http::AppState::new(
        view,
        changed_rx,
        stopping_rx,
        config.web.max_pages,
        config.web.updates_per_s,
    ));
    let app = http::router(state);
    tracing::info!(
        event = events::WEB_LISTENING,
        address = %address,
        service_root = %config.live.service_root,
        "serving the live page on http://{address}/"
    );
    let thread_stop = Arc::clone(&stop);
    let thread = std::thread::Builder::new()
        .name("sonorient-web".into())
        .spawn(move || {
            let served = runtime.block_on(async move {
                let flag = Arc::clone(&thread_stop);
                let shutdown = async move {
                    stopped(&flag, signals).await;
                    flag.store(true, Ordering::Relaxed);
                    // Open event streams end, so that the graceful shutdown can finish.
                    let _ = stopping_tx.send(true);
                };
                let server = axum::serve(listener, app).with_graceful_shutdown(shutdown);
                let server = tokio::spawn(async move { server.await });
                // Wait for the stop, then give open pages a moment to close.
                while !thread_stop.load(Ordering::Relaxed) {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
                match tokio::time::timeout(SHUTDOWN_GRACE, server).await {
                    Ok(Ok(result)) => result.map_err(WebError::Serve),
                    Ok(Err(e)) => Err(WebError::Thread(e.to_string())),
                    Err(_) => Ok(()), // pages still open after the grace: dropped
                }
            });
            runtime.shutdown_timeout(Duration::from_millis(100));
            let ingested = ingest
                .join()
                .map_err(|_| WebError::Thread("the iceoryx2 thread panicked".into()))?;
            served.and(ingested.map_err(WebError::from))
        })
        .map_err(|e| WebError::Thread(e.to_string()))?;
    Ok(WebServer {
        address,
        stop,
        thread: Some(thread),
    })
}

/// Resolves when `stop` is set or (with `signals`) on SIGINT or SIGTERM. The handlers are
/// installed once, so a signal between two looks is not lost.
async fn stopped(stop: &AtomicBool, signals: bool) {
    #[cfg(unix)]
    let (mut term, mut interrupt) = {
        use tokio::signal::unix::{signal, SignalKind};
        if signals {
            (
                signal(SignalKind::terminate()).ok(),
                signal(SignalKind::interrupt()).ok(),
            )
        } else {
            (None, None)
        }
    };
    #[cfg(not(unix))]
    let _ = signals;
    loop {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        let tick = tokio::time::sleep(Duration::from_millis(50));
        #[cfg(unix)]
        tokio::select! {
            _ = tick => {}
            Some(()) = next(&mut term) => return,
            Some(()) = next(&mut interrupt) => return,
        }
        #[cfg(not(unix))]
        tick.await;
    }
}

/// The next delivery of a signal, or never when there is no handler.
#[cfg(unix)]
async fn next(signal: &mut Option<tokio::signal::unix::Signal>) -> Option<()> {
    match signal {
        Some(s) => s.recv().await,
        None => std::future::pending().await,
    }
}
