//! `sonorient gps-forward`: the ship's GPS onto `{root}/gps` (INTERFACE.md section 6) from a
//! real receiver: gpsd's JSON (TPV reports), NMEA 0183 over UDP (datagrams of one or more
//! sentences) or TCP (a stream), or a serial port. NMEA is read by the replay's own parser
//! (`formats::nmea::stream`), so checksums, talkers, RMC and GGA and the counts of what was
//! refused are the same; fix times are the sentences' (or gpsd's `time`), never arrival.
//!
//! One thread, blocking reads with a short timeout, so that a stop is seen within 200 ms.
//! A TCP peer, gpsd or serial port that goes away is reopened with a backoff of 0.5 s
//! doubling to 10 s; a fix not newer than the last one published is not published again
//! (a reconnection to gpsd repeats its last report), only counted.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use serde::Serialize;

use crate::base::events;
use crate::base::fix::Fix;
use crate::config::Config;
use crate::formats::gpsd::{GpsdReader, GpsdStats, MAX_LINE_BYTES, WATCH_JSON};
use crate::formats::lines::{Line, LineSplitter};
use crate::formats::nmea::stream::NmeaStream;
use crate::formats::nmea::NmeaStats;
use crate::wire::SonorientGpsFix;

/// gpsd's port when `--gpsd` names none.
pub const GPSD_PORT: u16 = 2947;
const READ_TIMEOUT: Duration = Duration::from_millis(200);
const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
const BACKOFF_FIRST: Duration = Duration::from_millis(500);
const BACKOFF_MAX: Duration = Duration::from_secs(10);
/// Counts of refused input are logged at most this often.
const REPORT_EVERY: Duration = Duration::from_secs(10);

/// Where the fixes come from.
#[derive(Debug, Clone, PartialEq)]
pub enum GpsInput {
    /// gpsd at host:port.
    Gpsd(String),
    /// NMEA datagrams received on this address.
    NmeaUdp(SocketAddr),
    /// An NMEA stream from host:port.
    NmeaTcp(String),
    Serial {
        path: PathBuf,
        baud: u32,
    },
}

#[derive(Debug, Clone)]
pub struct ForwardOptions {
    pub input: GpsInput,
    /// The fix's ship (`SonorientGpsFix::source_id`).
    pub source_id: u32,
}

/// What the forwarder did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ForwardReport {
    pub published: u64,
    /// Fixes not newer than the last one published: not published again.
    pub not_newer: u64,
    /// Connections (or port openings) made.
    pub connections: u64,
    /// NMEA inputs: every sentence, by what became of it.
    pub nmea: NmeaStats,
    /// gpsd input: every report line, by what became of it.
    pub gpsd: GpsdStats,
}

#[derive(Debug, thiserror::Error)]
pub enum ForwardError {
    #[error("iceoryx2 service {service}: cannot {action}: {message}")]
    Ipc {
        service: String,
        action: &'static str,
        message: String,
    },
    #[error("--nmea-udp {address}: cannot listen: {source}")]
    Listen {
        address: SocketAddr,
        source: std::io::Error,
    },
    #[error("{option} {address:?}: not a host:port ({message})")]
    Address {
        option: &'static str,
        address: String,
        message: String,
    },
    #[error("--serial {}: {message}", path.display())]
    Serial { path: PathBuf, message: String },
}

type GpsPublisher = Publisher<ipc::Service, SonorientGpsFix, ()>;

/// The `{root}/gps` publisher and its notifier; the fixes already published.
struct Output {
    publisher: GpsPublisher,
    notifier: Notifier<ipc::Service>,
    service: String,
    last_ns: Option<i64>,
    report: ForwardReport,
    // Last: ports are dropped before their node.
    _node: Node<ipc::Service>,
}

impl Output {
    fn open(config: &Config) -> Result<Output, ForwardError> {
        let service = config.live.service("gps");
        let ipc = |action: &'static str| {
            let service = service.clone();
            move |e: &dyn std::fmt::Display| ForwardError::Ipc {
                service: service.clone(),
                action,
                message: e.to_string(),
            }
        };
        crate::sources::iceoryx2::quiet_iceoryx2_logs();
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc("create a node")(&e))?;
        let name =
            ServiceName::new(&service).map_err(|e| ipc("use the name")(&format!("{e:?}")))?;
        // Types only: whoever creates a service sizes it (INTERFACE.md section 6).
        let publisher = node
            .service_builder(&name)
            .publish_subscribe::<SonorientGpsFix>()
            .open_or_create()
            .map_err(|e| ipc("open or create")(&e))?
            .publisher_builder()
            .create()
            .map_err(|e| ipc("create a publisher")(&e))?;
        let notifier = node
            .service_builder(&name)
            .event()
            .open_or_create()
            .map_err(|e| ipc("open its event service")(&e))?
            .notifier_builder()
            .create()
            .map_err(|e| ipc("create a notifier")(&e))?;
        Ok(Output {
            publisher,
            notifier,
            service,
            last_ns: None,
            report: ForwardReport::default(),
            _node: node,
        })
    }

    /// Publishes the fixes newer than the last one published, in order.
    fn publish(&mut self, fixes: &mut Vec<Fix>) -> Result<(), ForwardError> {
        for fix in fixes.drain(..) {
            if self.last_ns.is_some_and(|last| fix.timestamp_ns <= last) {
                self.report.not_newer += 1;
                continue;
            }
            let ipc = |action: &'static str, e: &dyn std::fmt::Display| ForwardError::Ipc {
                service: self.service.clone(),
                action,
                message: e.to_string(),
            };
            self.publisher
                .send_copy(SonorientGpsFix::from(&fix))
                .map_err(|e| ipc("send a fix", &e))?;
            self.notifier.notify().map_err(|e| ipc("notify", &e))?;
            self.last_ns = Some(fix.timestamp_ns);
            self.report.published += 1;
        }
        Ok(())
    }
}

/// A connection that is reopened with a backoff when it fails.
struct Reopen<T> {
    open: Option<T>,
    next_try: Instant,
    backoff: Duration,
    failures: u64,
}

impl<T> Reopen<T> {
    fn new() -> Self {
        Reopen {
            open: None,
            next_try: Instant::now(),
            backoff: BACKOFF_FIRST,
            failures: 0,
        }
    }

    /// The connection, opening it with `open` when it is time to try.
    fn get(
        &mut self,
        what: &str,
        open: impl FnOnce() -> Result<T, String>,
        report: &mut ForwardReport,
    ) -> Option<&mut T> {
        if self.open.is_none() && Instant::now() >= self.next_try {
            match open() {
                Ok(c) => {
                    tracing::info!(
                        event = events::GPS_INPUT_CONNECTED,
                        input = what,
                        "receiving fixes"
                    );
                    self.open = Some(c);
                    self.backoff = BACKOFF_FIRST;
                    self.failures = 0;
                    report.connections += 1;
                }
                Err(error) => {
                    // The first failure and then about every minute: not every retry.
                    if self.failures % 8 == 0 {
                        tracing::warn!(
                            event = events::GPS_INPUT_LOST,
                            input = what,
                            %error,
                            retry_s = self.backoff.as_secs_f64(),
                            "cannot open the GPS input; retrying"
                        );
                    }
                    self.failures += 1;
                    self.next_try = Instant::now() + self.backoff;
                    self.backoff = (self.backoff * 2).min(BACKOFF_MAX);
                }
            }
        }
        self.open.as_mut()
    }

    /// The connection broke: close it and try again shortly.
    fn lost(&mut self, what: &str, why: &str) {
        tracing::warn!(
            event = events::GPS_INPUT_LOST,
            input = what,
            reason = why,
            "GPS input lost; reconnecting"
        );
        self.open = None;
        self.next_try = Instant::now() + BACKOFF_FIRST;
    }
}

/// What one read gave.
enum Read1 {
    Bytes(usize),
    Nothing,
    Lost(String),
}

fn read_some(r: &mut impl Read, buf: &mut [u8]) -> Read1 {
    match r.read(buf) {
        Ok(0) => Read1::Lost("closed by the peer".into()),
        Ok(n) => Read1::Bytes(n),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock
                    | std::io::ErrorKind::TimedOut
                    | std::io::ErrorKind::Interrupted
            ) =>
        {
            Read1::Nothing
        }
        Err(e) => Read1::Lost(e.to_string()),
    }
}

fn resolve(
    option: &'static str,
    address: &str,
    default_port: Option<u16>,
) -> Result<Vec<SocketAddr>, ForwardError> {
    let with_port = match default_port {
        Some(p) if !address.contains(':') => format!("{address}:{p}"),
        _ => address.to_string(),
    };
    with_port
        .to_socket_addrs()
        .map(|a| a.collect())
        .map_err(|e| ForwardError::Address {
            option,
            address: address.to_string(),
            message: e.to_string(),
        })
}

fn connect(addresses: &[SocketAddr]) -> Result<TcpStream, String> {
    let mut last = "no address".to_string();
    for a in addresses {
        match TcpStream::connect_timeout(a, CONNECT_TIMEOUT) {
            Ok(s) => {
                s.set_read_timeout(Some(READ_TIMEOUT))
                    .map_err(|e| e.to_string())?;
                return Ok(s);
            }
            Err(e) => last = format!("{a}: {e}"),
        }
    }
    Err(last)
}

/// Forwards until `stop` is set.
pub fn forward(
    config: &Config,
    options: &ForwardOptions,
    stop: &AtomicBool,
) -> Result<ForwardReport, ForwardError> {
    let mut out = Output::open(config)?;
    let mut fixes = Vec::new();
    let mut buf = vec![0u8; 64 * 1024];
    let mut nmea = NmeaStream::default();
    let mut gpsd = GpsdReader::new(options.source_id);
    let mut gpsd_lines = LineSplitter::new(MAX_LINE_BYTES);
    let mut last_report = Instant::now();
    let mut reported_rejects = 0;
    let what = format!("{:?}", options.input);
    match &options.input {
        GpsInput::NmeaUdp(address) => {
            let socket = UdpSocket::bind(address).map_err(|source| ForwardError::Listen {
                address: *address,
                source,
            })?;
            let _ = socket.set_read_timeout(Some(READ_TIMEOUT));
            out.report.connections = 1;
            tracing::info!(event = events::GPS_INPUT_CONNECTED, input = %what, "receiving fixes");
            while !stop.load(Ordering::Relaxed) {
                // A timeout or an error of one datagram: nothing to take, go on.
                if let Ok(n) = socket.recv(&mut buf) {
                    nmea.push_datagram(&buf[..n], &mut fixes);
                }
                tag(&mut fixes, options.source_id);
                out.publish(&mut fixes)?;
                report_rejects(nmea.stats(), &mut reported_rejects, &mut last_report);
            }
        }
        GpsInput::NmeaTcp(address) | GpsInput::Gpsd(address) => {
            let is_gpsd = matches!(options.input, GpsInput::Gpsd(_));
            let (option, port) = if is_gpsd {
                ("--gpsd", Some(GPSD_PORT))
            } else {
                ("--nmea-tcp", None)
            };
            let addresses = resolve(option, address, port)?;
            let mut peer = Reopen::new();
            while !stop.load(Ordering::Relaxed) {
                let opened = peer.get(
                    &what,
                    || {
                        let mut s = connect(&addresses)?;
                        if is_gpsd {
                            s.write_all(WATCH_JSON).map_err(|e| e.to_string())?;
                        }
                        Ok(s)
                    },
                    &mut out.report,
                );
                let Some(stream) = opened else {
                    std::thread::sleep(READ_TIMEOUT);
                    continue;
                };
                match read_some(stream, &mut buf) {
                    Read1::Bytes(n) if is_gpsd => {
                        gpsd_lines.push(&buf[..n], &mut |l| {
                            let fix = match l {
                                Line::Text(t) => gpsd.line(Some(t)),
                                Line::Overlong => gpsd.line(None),
                            };
                            fixes.extend(fix);
                        });
                    }
                    Read1::Bytes(n) => nmea.push(&buf[..n], &mut fixes),
                    Read1::Nothing => {}
                    Read1::Lost(why) => {
                        peer.lost(&what, &why);
                        gpsd_lines.reset();
                        nmea.restart(&mut fixes);
                    }
                }
                tag(&mut fixes, options.source_id);
                out.publish(&mut fixes)?;
                report_rejects(nmea.stats(), &mut reported_rejects, &mut last_report);
            }
        }
        GpsInput::Serial { path, baud } => {
            if !path.exists() {
                return Err(ForwardError::Serial {
                    path: path.clone(),
                    message: "no such device".into(),
                });
            }
            let mut port = Reopen::new();
            while !stop.load(Ordering::Relaxed) {
                let opened = port.get(
                    &what,
                    || {
                        serialport::new(path.to_string_lossy(), *baud)
                            .timeout(READ_TIMEOUT)
                            .open()
                            .map_err(|e| e.to_string())
                    },
                    &mut out.report,
                );
                let Some(device) = opened else {
                    std::thread::sleep(READ_TIMEOUT);
                    continue;
                };
                match read_some(device, &mut buf) {
                    Read1::Bytes(n) => nmea.push(&buf[..n], &mut fixes),
                    Read1::Nothing => {}
                    Read1::Lost(why) => {
                        port.lost(&what, &why);
                        nmea.restart(&mut fixes);
                    }
                }
                tag(&mut fixes, options.source_id);
                out.publish(&mut fixes)?;
                report_rejects(nmea.stats(), &mut reported_rejects, &mut last_report);
            }
        }
    }
    nmea.finish(&mut fixes);
    tag(&mut fixes, options.source_id);
    out.publish(&mut fixes)?;
    let mut report = std::mem::take(&mut out.report);
    report.nmea = *nmea.stats();
    report.gpsd = *gpsd.stats();
    tracing::info!(
        event = events::GPS_FORWARD_STOPPED,
        published = report.published,
        not_newer = report.not_newer,
        connections = report.connections,
        "GPS forwarder stopped"
    );
    Ok(report)
}

/// The NMEA parser's fixes carry source 0: the forwarder's ship.
fn tag(fixes: &mut [Fix], source_id: u32) {
    for f in fixes {
        f.source_id = source_id;
    }
}

/// Logs the refused sentences, as the replay counts them, at most every 10 s.
fn report_rejects(stats: &NmeaStats, reported: &mut u64, last: &mut Instant) {
    let rejected = stats.bad_checksum + stats.unparsable + stats.no_date;
    if rejected > *reported && last.elapsed() >= REPORT_EVERY {
        tracing::warn!(
            event = events::GPS_INPUT_REJECTED,
            bad_checksum = stats.bad_checksum,
            unparsable = stats.unparsable,
            no_date = stats.no_date,
            since_last = rejected - *reported,
            "NMEA sentences refused ({stats})"
        );
        *reported = rejected;
        *last = Instant::now();
    }
}
