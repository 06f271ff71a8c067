//! `sonorient watch`: the live readout of a running daemon. Subscribes to
//! `{root}/orientation`, `{root}/bearings` and `{root}/status`, wakes on their events or
//! every 50 ms, and either redraws a screen in place (a terminal), prints a line per new
//! estimate (a pipe), or prints one JSON object per new estimate (`--json`). A daemon in
//! traffic mode also publishes `{root}/traffic` (the ships behind each estimate): it is
//! opened once such an estimate arrives, and each estimate is shown with its ships.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{IsTerminal, Write as _};
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use iceoryx2::waitset::WaitSetRunResult;
use serde::Serialize;

use crate::base::time::format_rfc3339_ns;
use crate::config::Config;
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientFrequencyEstimate, SonorientOrientation,
    SonorientStatus, SonorientTraffic,
};

pub use super::watch_traffic::TrafficLine;
use super::watch_traffic::{is_traffic, traffic_screen, traffic_summary};

/// The longest the readout sleeps without looking (INTERFACE.md section 6).
const POLL: Duration = Duration::from_millis(50);
/// A terminal screen is redrawn at least this often, so that ages move.
const REDRAW: Duration = Duration::from_millis(250);
/// A traffic estimate waits this long at most for its ships: published right after it,
/// but a late subscriber gets the history only at the daemon's next status (each second).
const TRAFFIC_WAIT: Duration = Duration::from_millis(1500);

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WatchOptions {
    /// One JSON object per new estimate per line on stdout.
    pub json: bool,
    /// Exit (successfully) after the first estimate with at least this many pairs.
    pub until_pairs: Option<u64>,
    /// Give up after this many seconds: an error when `until_pairs` is not met by then.
    pub timeout_s: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error("--timeout: {0} is not a positive number of seconds")]
    Timeout(f64),
    #[error("iceoryx2 service {service}: cannot {action}: {message}")]
    Ipc {
        service: String,
        action: &'static str,
        message: String,
    },
    #[error("no estimate with {until_pairs} pairs or more within {timeout_s} s; seen: {seen}")]
    NotMet {
        until_pairs: u64,
        timeout_s: f64,
        seen: String,
    },
    #[error(
        "nothing from a daemon on service root `{service_root}` within {timeout_s} s (no \
         status, estimate or bearing): is `sonorient run` running with this config's \
         live.service_root?"
    )]
    NoDaemon {
        service_root: String,
        timeout_s: f64,
    },
    #[error("interrupted before an estimate with {until_pairs} pairs or more; seen: {seen}")]
    Interrupted { until_pairs: u64, seen: String },
    #[error("cannot write to stdout: {0}")]
    Output(#[from] std::io::Error),
}

/// One line of `--json`: replay's JSON fields and the wire message's stamps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateLine {
    /// UTC ns of the newest bearing or fix the estimate has seen, and as RFC 3339.
    pub timestamp_ns: i64,
    pub timestamp_utc: String,
    /// +1 per estimate published by one daemon run.
    pub sequence: u64,
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    pub lag_s: f64,
    pub eta: f64,
    pub delta_deg: f64,
    pub pairs: u64,
    /// 95% interval of orientation_deg (null when the estimate has none).
    pub ci95_deg: Option<[f64; 2]>,
    /// The codes of the wire's `warnings` bits (INTERFACE.md section 6); empty when sound.
    pub warnings: Vec<&'static str>,
    /// The wire's `progress` bits (INTERFACE.md section 6): the lag determined, the
    /// target half-width (`orientation.target_ci_deg`) met; null for the paper method.
    pub lag_determined: Option<bool>,
    pub target_met: Option<bool>,
    /// The course for the next leg with its predicted half-width, from the estimate's
    /// `/estimate_detail` (null when none is planned or the detail did not come).
    pub next_leg: Option<NextLegLine>,
    /// Bearings computed by the daemon (its status) or, before a status arrives, received.
    pub bearings: u64,
    /// Bearings this readout received.
    pub bearings_seen: u64,
    /// Frames and fixes the daemon accepted, from its latest status (null before one).
    pub frames: Option<u64>,
    pub fixes: Option<u64>,
    /// As on the wire: frequency_hz, orientation_deg, lag_s, eta, delta_deg, pairs.
    pub per_frequency: Vec<SonorientFrequencyEstimate>,
    /// Traffic mode: the ships, passes and turn behind the estimate (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub traffic: Option<TrafficLine>,
}

/// The next leg of an estimate's detail (`SonorientEstimateDetail`, issue 17).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NextLegLine {
    /// Degrees clockwise from North, [0, 360).
    pub course_deg: f64,
    pub duration_s: f64,
    /// The orientation's 95% half-width predicted after the leg, degrees.
    pub half_width_deg: f64,
}

impl NextLegLine {
    /// The detail's next leg; None when the wire says none (NaN).
    pub fn from_detail(d: &SonorientEstimateDetail) -> Option<NextLegLine> {
        let leg = NextLegLine {
            course_deg: d.next_leg_course_deg,
            duration_s: d.next_leg_duration_s,
            half_width_deg: d.next_leg_half_width_deg,
        };
        [leg.course_deg, leg.duration_s, leg.half_width_deg]
            .iter()
            .all(|x| x.is_finite())
            .then_some(leg)
    }

    /// "next leg: course 215 deg for 180 s -> +-0.120 deg (now +-0.410)".
    pub fn text(&self, now_deg: f64) -> String {
        format!(
            "next leg: course {:.0} deg for {:.0} s -> +-{:.3} deg (now +-{now_deg:.3})",
            self.course_deg, self.duration_s, self.half_width_deg
        )
    }
}

/// Everything received so far.
#[derive(Debug, Default)]
struct Readout {
    orientation: Option<SonorientOrientation>,
    estimates: u64,
    best_pairs: u64,
    /// The latest bearing per frequency index, with when it arrived.
    bearings: BTreeMap<u32, (SonorientBearing, Instant)>,
    bearings_seen: u64,
    status: Option<(SonorientStatus, Instant)>,
    statuses: u64,
    /// The latest `/traffic` message (traffic mode).
    traffic: Option<SonorientTraffic>,
    /// The latest `/estimate_detail` message.
    detail: Option<SonorientEstimateDetail>,
}

impl EstimateLine {
    /// The line of estimate `o`, with the daemon's latest `status` (if any) and the
    /// bearings the reader received.
    pub fn from_wire(
        o: &SonorientOrientation,
        status: Option<&SonorientStatus>,
        bearings_seen: u64,
    ) -> EstimateLine {
        let progress = crate::orientation::progress::from_bits(o.progress);
        EstimateLine {
            timestamp_ns: o.timestamp_ns,
            timestamp_utc: format_rfc3339_ns(o.timestamp_ns),
            sequence: o.sequence,
            orientation_deg: o.orientation_deg,
            u: o.u,
            v: o.v,
            lag_s: o.lag_s,
            eta: o.eta,
            delta_deg: o.delta_deg,
            pairs: o.pairs,
            ci95_deg: interval(o.ci95_lo_deg, o.ci95_hi_deg),
            warnings: crate::orientation::warnings::codes(o.warnings).collect(),
            lag_determined: progress.map(|p| p.0),
            target_met: progress.map(|p| p.1),
            next_leg: None,
            bearings: status.map_or(bearings_seen, |s| s.bearings),
            bearings_seen,
            frames: status.map(|s| s.frames),
            fixes: status.map(|s| s.fixes),
            per_frequency: o.frequencies().to_vec(),
            traffic: None,
        }
    }
}

impl Readout {
    fn line(&self, o: &SonorientOrientation) -> EstimateLine {
        let mut line =
            EstimateLine::from_wire(o, self.status.as_ref().map(|(s, _)| s), self.bearings_seen);
        line.traffic = self.traffic_of(o).map(TrafficLine::from_wire);
        line.next_leg = self.detail_of(o).and_then(NextLegLine::from_detail);
        line
    }

    /// The detail of estimate `o` (the same sequence), if it came.
    fn detail_of(&self, o: &SonorientOrientation) -> Option<&SonorientEstimateDetail> {
        self.detail.as_ref().filter(|d| d.sequence == o.sequence)
    }

    /// The next leg's words while the target is not met ("" otherwise).
    fn next_leg_text(&self, o: &SonorientOrientation) -> Option<String> {
        let met = crate::orientation::progress::from_bits(o.progress).is_some_and(|p| p.1);
        let leg = self.detail_of(o).and_then(NextLegLine::from_detail)?;
        let now = 0.5 * (o.ci95_hi_deg - o.ci95_lo_deg);
        (!met).then(|| leg.text(now))
    }

    /// The traffic message of estimate `o` (the same sequence), if it came.
    fn traffic_of(&self, o: &SonorientOrientation) -> Option<&SonorientTraffic> {
        self.traffic.as_ref().filter(|t| t.sequence == o.sequence)
    }

    /// What was seen, for the messages of a watch that did not get what it waited for.
    /// Nothing at all arrived: no daemon on this service root.
    fn heard_nothing(&self) -> bool {
        self.estimates == 0 && self.statuses == 0 && self.bearings_seen == 0
    }

    fn seen(&self) -> String {
        let mut s = format!(
            "{} estimates (most pairs {}), {} bearings, {} status messages",
            self.estimates, self.best_pairs, self.bearings_seen, self.statuses
        );
        if let Some((st, _)) = &self.status {
            let _ = write!(
                s,
                " (daemon: {} frames, {} fixes, {} bearings, {} pairs)",
                st.frames, st.fixes, st.bearings, st.pairs
            );
        }
        s
    }

    /// A one-line summary of an estimate, for a pipe.
    fn summary(&self, o: &SonorientOrientation) -> String {
        if is_traffic(o) {
            return traffic_summary(o, self.traffic_of(o));
        }
        format!(
            "{} orientation {:+.2} deg{}  Delta {:.3} deg  lag {:.1} s  eta {:.3}  {} pairs{}{}{}",
            format_rfc3339_ns(o.timestamp_ns),
            o.orientation_deg,
            interval_text(o.ci95_lo_deg, o.ci95_hi_deg),
            o.delta_deg,
            o.lag_s,
            o.eta,
            o.pairs,
            progress_text(o.progress),
            self.next_leg_text(o)
                .map_or(String::new(), |t| format!("  {t}")),
            warning_text(o.warnings)
        )
    }

    /// The terminal screen, each line ending in "clear to end of line".
    fn screen(&self, root: &str, now: Instant) -> String {
        let mut s = String::new();
        let mut line = |text: String| {
            s.push_str(&text);
            s.push_str("\x1b[K\n");
        };
        line(format!("sonorient watch  {root}  (Ctrl-C to quit)"));
        line(String::new());
        match &self.orientation {
            None => line("orientation  waiting for the first estimate".into()),
            Some(o) => {
                line(format!(
                    "orientation  {:+.2} deg{}  (u {:+.4}, v {:+.4})  estimate #{} at {}",
                    o.orientation_deg,
                    interval_text(o.ci95_lo_deg, o.ci95_hi_deg),
                    o.u,
                    o.v,
                    o.sequence,
                    format_rfc3339_ns(o.timestamp_ns)
                ));
                if is_traffic(o) {
                    for text in traffic_screen(o, self.traffic.as_ref()) {
                        line(text);
                    }
                } else {
                    line(format!(
                        "             Delta {:.3} deg  lag {:.1} s  eta {:.3}  {} pairs",
                        o.delta_deg, o.lag_s, o.eta, o.pairs
                    ));
                }
                if let Some((lag, met)) = crate::orientation::progress::from_bits(o.progress) {
                    line(format!(
                        "run          {}; {}",
                        if lag {
                            "the lag is determined"
                        } else {
                            "the lag is NOT yet determined (turn onto another course)"
                        },
                        if met {
                            "the target half-width is MET: the run can stop"
                        } else {
                            "the target half-width is not yet met"
                        }
                    ));
                }
                if let Some(text) = self.next_leg_text(o) {
                    line(format!("             {text}"));
                }
                if o.warnings != 0 {
                    let codes: Vec<&str> =
                        crate::orientation::warnings::codes(o.warnings).collect();
                    line(format!(
                        "WARNING      {} (the estimate is not to be trusted)",
                        codes.join(", ")
                    ));
                }
                for f in o.frequencies() {
                    line(format!(
                        "  {:>7.1} Hz  alpha {:+8.2} deg{}  Delta {:.3} deg  lag {:>5.1} s  eta {:.3}  {} pairs",
                        f.frequency_hz,
                        f.orientation_deg,
                        interval_text(f.ci95_lo_deg, f.ci95_hi_deg),
                        f.delta_deg,
                        f.lag_s,
                        f.eta,
                        f.pairs
                    ));
                }
            }
        }
        line(String::new());
        if self.bearings.is_empty() {
            line("bearings     none yet".into());
        } else {
            line(format!(
                "bearings     {} received; latest:",
                self.bearings_seen
            ));
            for (b, at) in self.bearings.values() {
                line(format!(
                    "  {:>7.1} Hz  xi {:+.4}  peak {:.1} dB  at {}  ({:.1} s ago)",
                    b.frequency_hz,
                    b.xi,
                    b.peak_over_floor_db,
                    format_rfc3339_ns(b.timestamp_ns),
                    now.duration_since(*at).as_secs_f64()
                ));
            }
        }
        line(String::new());
        match &self.status {
            None => line("ingest       no status from the daemon yet".into()),
            Some((st, at)) => {
                line(format!(
                    "ingest       {:.1} frames/s  {} frames  {} sequence gaps  {} stream restarts  ({:.1} s ago{})",
                    st.frame_rate_hz,
                    st.frames,
                    st.sequence_gaps,
                    st.stream_restarts,
                    now.duration_since(*at).as_secs_f64(),
                    if st.state == 1 { ", stopping" } else { "" }
                ));
                line(if st.latency_bearings == 0 {
                    "  latency      frame arrival to bearing published: no bearing yet".into()
                } else {
                    format!(
                        "  latency      frame arrival to bearing published: median {:.2} ms, p99 {:.2} ms (last {} bearings)",
                        st.latency_median_us / 1e3,
                        st.latency_p99_us / 1e3,
                        st.latency_bearings
                    )
                });
                line(format!(
                    "  frames rejected: channels {}, sample rate {}, non-finite {}, empty {}, malformed {}",
                    st.frames_rejected_channels,
                    st.frames_rejected_sample_rate,
                    st.frames_rejected_non_finite,
                    st.frames_rejected_empty,
                    st.frames_rejected_malformed
                ));
                line(format!(
                    "  fixes {}  rejected: quality {}, range {}, backwards {}, speed {}, malformed {}",
                    st.fixes,
                    st.fixes_rejected_quality,
                    st.fixes_rejected_range,
                    st.fixes_rejected_backwards,
                    st.fixes_rejected_speed,
                    st.fixes_rejected_malformed
                ));
                let last_fix = if st.last_fix_ns == 0 {
                    "none".to_string()
                } else if st.last_frame_ns == 0 {
                    format_rfc3339_ns(st.last_fix_ns)
                } else {
                    format!(
                        "{} ({:.1} s before the last frame)",
                        format_rfc3339_ns(st.last_fix_ns),
                        (i128::from(st.last_frame_ns) - i128::from(st.last_fix_ns)) as f64 / 1e9
                    )
                };
                line(format!(
                    "  last fix {last_fix}; {} bearings, {} pairs",
                    st.bearings, st.pairs
                ));
            }
        }
        s
    }
}

/// Watches until `options` are met, the timeout passes, or SIGINT/SIGTERM.
pub fn watch(config: &Config, options: &WatchOptions) -> Result<(), WatchError> {
    if let Some(t) = options.timeout_s {
        if !(t.is_finite() && t > 0.0) {
            return Err(WatchError::Timeout(t));
        }
    }
    let live = &config.live;
    let err = |leaf: &str, action: &'static str| {
        let service = live.service(leaf);
        move |e: &dyn std::fmt::Display| WatchError::Ipc {
            service: service.clone(),
            action,
            message: e.to_string(),
        }
    };
    crate::live::publish::quiet_iceoryx2_logs();
    let node = NodeBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| err("", "create a node")(&e))?;

    let orientation_service =
        open_with_history::<SonorientOrientation>(&node, live, "orientation")?;
    let status_service = open_with_history::<SonorientStatus>(&node, live, "status")?;
    let bearings_service = node
        .service_builder(&service_name(live, "bearings")?)
        .publish_subscribe::<SonorientBearing>()
        .open_or_create()
        .map_err(|e| err("bearings", "open or create")(&e))?;
    let orientation = subscriber(
        &orientation_service,
        Some(1),
        &err("orientation", "subscribe"),
    )?;
    let status = subscriber(&status_service, Some(1), &err("status", "subscribe"))?;
    let bearings = subscriber(&bearings_service, None, &err("bearings", "subscribe"))?;
    let listeners = [
        listener(&node, live, "orientation")?,
        listener(&node, live, "bearings")?,
        listener(&node, live, "status")?,
    ];

    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| err("", "create a waitset")(&e))?;
    let mut guards = Vec::with_capacity(listeners.len());
    for l in &listeners {
        guards.push(
            waitset
                .attach_notification(l)
                .map_err(|e| err("", "attach a listener")(&e))?,
        );
    }
    let tick = waitset
        .attach_interval(POLL)
        .map_err(|e| err("", "attach an interval")(&e))?;

    // Opened when a traffic estimate shows the daemon in traffic mode (never created here:
    // the daemon sizes it).
    let mut traffic: Option<Subscriber<ipc::Service, SonorientTraffic, ()>> = None;
    // The estimates' detail (the next leg), opened likewise once an estimate came.
    let mut detail: Option<Subscriber<ipc::Service, SonorientEstimateDetail, ()>> = None;
    let mut pending: Option<(SonorientOrientation, Instant)> = None;

    let terminal = !options.json && std::io::stdout().is_terminal();
    let start = Instant::now();
    let mut readout = Readout::default();
    let mut last_draw: Option<Instant> = None;
    let mut stdout = std::io::stdout().lock();
    if terminal {
        write!(stdout, "\x1b[?25l")?; // hide the cursor while redrawing
    }
    let result = (|| -> Result<(), WatchError> {
        loop {
            let run = waitset
                .wait_and_process_once(|_| CallbackProgression::Continue)
                .map_err(|e| err("", "wait")(&e))?;
            for l in &listeners {
                // Consume the wake-ups; the samples are read below whatever woke us.
                l.try_wait(|_| {}).map_err(|e| err("", "read events")(&e))?;
            }
            let now = Instant::now();
            let mut changed = false;
            while let Some(s) = status.receive().map_err(|e| err("status", "receive")(&e))? {
                readout.status = Some((*s.payload(), now));
                readout.statuses += 1;
                changed = true;
            }
            while let Some(b) = bearings
                .receive()
                .map_err(|e| err("bearings", "receive")(&e))?
            {
                let b = *b.payload();
                readout.bearings.insert(b.frequency_index, (b, now));
                readout.bearings_seen += 1;
                changed = true;
            }
            let mut arrived = Vec::new();
            while let Some(o) = orientation
                .receive()
                .map_err(|e| err("orientation", "receive")(&e))?
            {
                arrived.push(*o.payload());
            }
            if traffic.is_none() && arrived.iter().any(is_traffic) {
                traffic = open_existing(&node, live, "traffic");
            }
            if detail.is_none() && (!arrived.is_empty() || pending.is_some()) {
                detail = open_existing(&node, live, "estimate_detail");
            }
            if let Some(d) = &detail {
                while let Some(m) = d
                    .receive()
                    .map_err(|e| err("estimate_detail", "receive")(&e))?
                {
                    readout.detail = Some(*m.payload());
                    changed = true;
                }
            }
            if let Some(t) = &traffic {
                while let Some(m) = t.receive().map_err(|e| err("traffic", "receive")(&e))? {
                    readout.traffic = Some(*m.payload());
                    changed = true;
                }
            }
            // Each estimate once: with its ships (traffic) and its detail, or after
            // TRAFFIC_WAIT.
            let mut due: Vec<SonorientOrientation> = Vec::new();
            for o in arrived {
                due.extend(pending.replace((o, now)).map(|(p, _)| p));
            }
            if let Some((o, at)) = pending {
                let waited = now.duration_since(at) >= TRAFFIC_WAIT;
                let ships =
                    !is_traffic(&o) || traffic.is_none() || readout.traffic_of(&o).is_some();
                let detailed = detail.is_none() || readout.detail_of(&o).is_some();
                let complete = (ships && detailed) || waited;
                if complete {
                    due.push(o);
                    pending = None;
                }
            }
            for o in due {
                readout.orientation = Some(o);
                readout.estimates += 1;
                readout.best_pairs = readout.best_pairs.max(o.pairs);
                changed = true;
                if options.json {
                    let line =
                        serde_json::to_string(&readout.line(&o)).map_err(std::io::Error::from)?;
                    writeln!(stdout, "{line}")?;
                } else if !terminal {
                    writeln!(stdout, "{}", readout.summary(&o))?;
                }
                stdout.flush()?;
                if options.until_pairs.is_some_and(|n| o.pairs >= n) {
                    if terminal {
                        draw(&mut stdout, &readout, &live.service_root, now)?;
                    }
                    return Ok(());
                }
            }
            if terminal && (changed || last_draw.is_none_or(|t| now - t >= REDRAW)) {
                draw(&mut stdout, &readout, &live.service_root, now)?;
                last_draw = Some(now);
            }
            match run {
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt => {
                    return match options.until_pairs {
                        Some(until_pairs) => Err(WatchError::Interrupted {
                            until_pairs,
                            seen: readout.seen(),
                        }),
                        None => Ok(()),
                    };
                }
                _ => {}
            }
            if let Some(timeout_s) = options.timeout_s {
                if now.duration_since(start).as_secs_f64() >= timeout_s {
                    return match options.until_pairs {
                        Some(until_pairs) => Err(WatchError::NotMet {
                            until_pairs,
                            timeout_s,
                            seen: readout.seen(),
                        }),
                        // A silent timeout must not read as "the daemon is fine".
                        None if readout.heard_nothing() => Err(WatchError::NoDaemon {
                            service_root: live.service_root.clone(),
                            timeout_s,
                        }),
                        None => Ok(()),
                    };
                }
            }
        }
    })();
    if terminal {
        write!(stdout, "\x1b[?25h")?;
        stdout.flush()?;
    }
    drop((tick, guards));
    result
}

/// A service of the daemon's (`traffic`, `estimate_detail`), if it made it (opened with
/// the types only, never created here: the daemon sizes it).
fn open_existing<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    live: &crate::config::LiveConfig,
    leaf: &str,
) -> Option<Subscriber<ipc::Service, T, ()>> {
    let name = service_name(live, leaf).ok()?;
    let service = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .open()
        .ok()?;
    service
        .subscriber_builder()
        .history_request(1)
        .create()
        .ok()
}

/// The progress bits for a pipe: the target met, or the lag still open.
fn progress_text(bits: u32) -> &'static str {
    match crate::orientation::progress::from_bits(bits) {
        Some((_, true)) => "  TARGET MET",
        Some((false, false)) => "  lag not yet determined",
        _ => "",
    }
}

/// "  WARNING eta_out_of_range, wide_interval" for the wire's `warnings` bits; empty
/// when there are none.
fn warning_text(bits: u32) -> String {
    let codes: Vec<&str> = crate::orientation::warnings::codes(bits).collect();
    if codes.is_empty() {
        String::new()
    } else {
        format!("  WARNING {}", codes.join(", "))
    }
}

fn draw(
    out: &mut impl std::io::Write,
    readout: &Readout,
    root: &str,
    now: Instant,
) -> std::io::Result<()> {
    // Home, the screen over the old one, then clear what is left below.
    write!(out, "\x1b[H{}\x1b[J", readout.screen(root, now))?;
    out.flush()
}

pub(crate) fn service_name(
    live: &crate::config::LiveConfig,
    leaf: &str,
) -> Result<ServiceName, WatchError> {
    let name = live.service(leaf);
    ServiceName::new(&name).map_err(|e| WatchError::Ipc {
        service: name.clone(),
        action: "use the name",
        message: format!("{e:?}"),
    })
}

/// The orientation and status services keep their last message (history 1) for late
/// subscribers: created so if this side creates them. A service some other client made
/// without history is still opened, with the types only.
pub(crate) fn open_with_history<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ipc::Service>,
    live: &crate::config::LiveConfig,
    leaf: &str,
) -> Result<PortFactory<ipc::Service, T, ()>, WatchError> {
    let name = service_name(live, leaf)?;
    let with_history = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .history_size(1)
        .open_or_create();
    match with_history {
        Ok(service) => Ok(service),
        Err(first) => node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .open_or_create()
            .map_err(|e| WatchError::Ipc {
                service: live.service(leaf),
                action: "open or create",
                message: format!("{e} (with history 1: {first})"),
            }),
    }
}

pub(crate) fn subscriber<T: std::fmt::Debug + ZeroCopySend + 'static, E>(
    service: &PortFactory<ipc::Service, T, ()>,
    history: Option<usize>,
    err: &E,
) -> Result<Subscriber<ipc::Service, T, ()>, WatchError>
where
    E: Fn(&dyn std::fmt::Display) -> WatchError,
{
    let builder = service.subscriber_builder();
    let builder = match history {
        Some(n) => builder.history_request(n),
        None => builder,
    };
    builder.create().map_err(|e| err(&e))
}

pub(crate) fn listener(
    node: &Node<ipc::Service>,
    live: &crate::config::LiveConfig,
    leaf: &str,
) -> Result<Listener<ipc::Service>, WatchError> {
    let fail = |action: &'static str, message: String| WatchError::Ipc {
        service: live.service(leaf),
        action,
        message,
    };
    node.service_builder(&service_name(live, leaf)?)
        .event()
        .open_or_create()
        .map_err(|e| fail("open or create the event service", e.to_string()))?
        .listener_builder()
        .create()
        .map_err(|e| fail("create a listener", e.to_string()))
}

/// The wire's interval (NaN for none) as an option.
pub(crate) fn interval(lo: f64, hi: f64) -> Option<[f64; 2]> {
    (lo.is_finite() && hi.is_finite()).then_some([lo, hi])
}

/// "  95% [lo, hi]" for the screen, empty without an interval.
fn interval_text(lo: f64, hi: f64) -> String {
    interval(lo, hi).map_or(String::new(), |[lo, hi]| {
        format!("  95% [{lo:+.3}, {hi:+.3}]")
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::SonorientFrequencyEstimate;

    fn orientation() -> SonorientOrientation {
        let mut per_frequency =
            [SonorientFrequencyEstimate::default(); crate::wire::MAX_FREQUENCIES];
        per_frequency[0] = SonorientFrequencyEstimate {
            frequency_hz: 444.0,
            orientation_deg: -35.25,
            lag_s: 2.0,
            eta: 0.976,
            delta_deg: 0.125,
            pairs: 7,
            ci95_lo_deg: -35.375,
            ci95_hi_deg: -35.125,
        };
        per_frequency[1] = SonorientFrequencyEstimate {
            frequency_hz: 666.0,
            orientation_deg: -35.5,
            lag_s: 4.0,
            eta: 0.98,
            delta_deg: 0.25,
            pairs: 5,
            ci95_lo_deg: f64::NAN,
            ci95_hi_deg: f64::NAN,
        };
        SonorientOrientation {
            layout_version: 1,
            frequencies: 2,
            timestamp_ns: 1_780_308_000_000_000_000,
            orientation_deg: -35.375,
            u: -0.5787,
            v: 0.8155,
            lag_s: 3.0,
            eta: 0.978,
            delta_deg: 0.1875,
            pairs: 12,
            sequence: 9,
            ci95_lo_deg: -35.5,
            ci95_hi_deg: -35.25,
            warnings: 0,
            progress: 0,
            per_frequency,
        }
    }

    #[test]
    fn json_line_carries_the_message_and_the_status_counts() {
        let mut r = Readout {
            bearings_seen: 4,
            ..Readout::default()
        };
        let o = orientation();
        let before = serde_json::to_value(r.line(&o)).unwrap();
        // No status yet: bearings are those seen, frames unknown.
        assert_eq!(before["bearings"], 4);
        assert!(before["frames"].is_null());
        r.status = Some((
            SonorientStatus {
                frames: 321,
                fixes: 17,
                bearings: 30,
                ..SonorientStatus::default()
            },
            Instant::now(),
        ));
        let v = serde_json::to_value(r.line(&o)).unwrap();
        assert_eq!(v["orientation_deg"], -35.375);
        assert_eq!(v["u"], -0.5787);
        assert_eq!(v["v"], 0.8155);
        assert_eq!(v["lag_s"], 3.0);
        assert_eq!(v["eta"], 0.978);
        assert_eq!(v["delta_deg"], 0.1875);
        assert_eq!(v["pairs"], 12);
        assert_eq!(v["sequence"], 9);
        assert_eq!(v["timestamp_ns"], 1_780_308_000_000_000_000i64);
        // 1_780_308_000 s = 20605 days + 36000 s: 2026-06-01T10:00:00Z.
        assert_eq!(v["timestamp_utc"], "2026-06-01T10:00:00Z");
        assert_eq!(v["bearings"], 30);
        assert_eq!(v["bearings_seen"], 4);
        assert_eq!(v["frames"], 321);
        assert_eq!(v["fixes"], 17);
        let per = v["per_frequency"].as_array().unwrap();
        assert_eq!(per.len(), 2, "only the valid entries");
        assert_eq!(per[1]["frequency_hz"], 666.0);
        assert_eq!(per[1]["orientation_deg"], -35.5);
        assert_eq!(per[1]["lag_s"], 4.0);
        assert_eq!(per[1]["pairs"], 5);
        assert_eq!(per[0]["delta_deg"], 0.125);
    }

    /// Issue 17: the next leg of the estimate's own detail, on the JSON line, the pipe's
    /// line and the screen; none from another estimate's detail, a NaN, or once met.
    #[test]
    fn the_next_leg_of_the_detail_is_said_until_the_target_is_met() {
        let mut o = orientation();
        o.progress = crate::orientation::progress::ASSESSED_BIT;
        let mut d = crate::live::convert::traffic_detail(o.sequence);
        d.next_leg_course_deg = 215.0;
        d.next_leg_duration_s = 180.0;
        d.next_leg_half_width_deg = 0.0625;
        let mut r = Readout {
            detail: Some(d),
            ..Readout::default()
        };
        let v = serde_json::to_value(r.line(&o)).unwrap();
        assert_eq!(v["next_leg"]["course_deg"], 215.0);
        assert_eq!(v["next_leg"]["half_width_deg"], 0.0625);
        let said = "next leg: course 215 deg for 180 s -> +-0.062 deg (now +-0.125)";
        assert!(r.summary(&o).contains(said), "{}", r.summary(&o));
        r.orientation = Some(o);
        assert!(r.screen("sonorient", Instant::now()).contains(said));
        o.progress |= crate::orientation::progress::TARGET_MET_BIT
            | crate::orientation::progress::LAG_DETERMINED_BIT;
        assert!(!r.summary(&o).contains("next leg"));
        o.sequence += 1;
        assert!(serde_json::to_value(r.line(&o)).unwrap()["next_leg"].is_null());
        d.next_leg_course_deg = f64::NAN;
        r.detail = Some(d);
        o.sequence -= 1;
        assert!(serde_json::to_value(r.line(&o)).unwrap()["next_leg"].is_null());
    }

    /// Issue 11 deliverable 4: the wire's `warnings` bits are said on the screen, in the
    /// pipe's line and in `--json`, not only carried; a sound estimate says none.
    #[test]
    fn warnings_on_the_wire_are_said_on_screen_line_and_json() {
        let r = Readout::default();
        let sound = orientation();
        assert_eq!(
            serde_json::to_value(r.line(&sound)).unwrap()["warnings"],
            serde_json::json!([])
        );
        assert!(!r.summary(&sound).contains("WARNING"));
        let mut o = orientation();
        o.warnings = 3;
        let v = serde_json::to_value(r.line(&o)).unwrap();
        assert_eq!(
            v["warnings"],
            serde_json::json!(["eta_out_of_range", "wide_interval"])
        );
        assert!(r
            .summary(&o)
            .ends_with("  WARNING eta_out_of_range, wide_interval"));
        let r = Readout {
            orientation: Some(o),
            ..Readout::default()
        };
        let s = r.screen("root", Instant::now());
        assert!(
            s.contains("WARNING      eta_out_of_range, wide_interval"),
            "{s}"
        );
    }

    #[test]
    fn screen_shows_estimate_bearings_and_health() {
        let now = Instant::now();
        let mut r = Readout {
            orientation: Some(orientation()),
            ..Readout::default()
        };
        let b = SonorientBearing {
            layout_version: 1,
            frequency_index: 1,
            timestamp_ns: 1_780_308_000_000_000_000,
            frequency_hz: 666.0,
            xi: 0.25,
            peak_over_floor_db: 20.0,
            eigen_ratio_db: 15.0,
            snapshots: 16,
            flags: 0,
        };
        r.bearings.insert(1, (b, now));
        r.bearings_seen = 1;
        r.status = Some((
            SonorientStatus {
                frames: 50,
                frame_rate_hz: 4.0,
                sequence_gaps: 2,
                frames_rejected_non_finite: 3,
                last_frame_ns: 10_000_000_000,
                last_fix_ns: 7_500_000_000,
                latency_median_us: 640.0,
                latency_p99_us: 2150.0,
                latency_bearings: 300,
                ..SonorientStatus::default()
            },
            now,
        ));
        let s = r.screen("root", now);
        assert!(
            s.contains("median 0.64 ms, p99 2.15 ms (last 300 bearings)"),
            "{s}"
        );
        assert!(s.contains("-35.38 deg"), "{s}");
        assert!(
            s.contains("Delta 0.188 deg  lag 3.0 s  eta 0.978  12 pairs"),
            "{s}"
        );
        assert!(s.contains("666.0 Hz  xi +0.2500"), "{s}");
        assert!(
            s.contains("4.0 frames/s  50 frames  2 sequence gaps"),
            "{s}"
        );
        assert!(s.contains("non-finite 3"), "{s}");
        assert!(s.contains("(2.5 s before the last frame)"), "{s}");
        assert!(s.lines().all(|l| l.ends_with("\x1b[K")));
    }
}
