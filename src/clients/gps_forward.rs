//! `sonorient gps-forward`: the ship's GPS onto `{root}/gps` (INTERFACE.md section 6) from a
//! real receiver: gpsd's JSON (TPV reports), NMEA 0183 over UDP (datagrams of one or more
//! sentences) or TCP (a stream), or a serial port. NMEA is read by the replay's own parser
//! (`formats::nmea::stream`), so checksums, talkers, RMC and GGA and the counts of what was
//! refused are the same; fix times are the sentences' (or gpsd's `time`), never arrival.
//!
//! One thread, blocking reads with a 200 ms timeout (a connection attempt takes up to 2 s),
//! so a stop is seen promptly. A TCP peer, gpsd or serial port that goes away is reopened
//! with a backoff of 0.5 s doubling to 10 s (every 250 ms until it first opens); an NMEA
//! TCP peer silent for 30 s is taken as gone. A fix at most 60 s behind the last one
//! published is a repeat (gpsd repeats its last report to a reconnecting client) and is
//! counted, not sent; one further behind is a clock that jumped back, and is sent.
//! `{root}/gps` is only opened: the forwarder waits for the daemon to create it.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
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
/// Retries before an input has ever opened.
const FIRST_OPEN_RETRY: Duration = Duration::from_millis(250);
/// A fix this close behind the last one published is a repeat.
const REPEAT_WINDOW_NS: i64 = 60_000_000_000;
/// An NMEA TCP peer silent this long is taken as gone (a half-open connection).
const TCP_IDLE: Duration = Duration::from_secs(30);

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
    /// Fixes not newer than the last one published, by at most 60 s: repeats, not
    /// published again.
    pub not_newer: u64,
    /// Fixes more than 60 s older than the last one published: sent, the clock taken as
    /// jumped back.
    pub time_jumps: u64,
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
    /// Waits (while not `stop`) for the daemon to create `{root}/gps`, then publishes on
    /// it: a service made here would carry iceoryx2's default buffers instead of the
    /// daemon's `live.fix_buffer`. None when stopped first.
    fn open_when_there(config: &Config, stop: &AtomicBool) -> Result<Option<Output>, ForwardError> {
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
        // A forwarder killed before still holds a publisher slot: free it.
        crate::sources::iceoryx2::log_cleanup(node.try_cleanup_dead_nodes(), &mut 0);
        let name =
            ServiceName::new(&service).map_err(|e| ipc("use the name")(&format!("{e:?}")))?;
        let mut waiting = false;
        let factory = loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            match node
                .service_builder(&name)
                .publish_subscribe::<SonorientGpsFix>()
                .open()
            {
                Ok(f) => break f,
                Err(PublishSubscribeOpenError::DoesNotExist) => {
                    if !waiting {
                        tracing::info!(
                            event = events::GPS_FORWARD_WAITING,
                            service = %service,
                            "waiting for the daemon to create the gps service"
                        );
                        waiting = true;
                    }
                    std::thread::sleep(FIRST_OPEN_RETRY);
                }
                Err(e) => return Err(ipc("open")(&e)),
            }
        };
        let publisher = factory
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
        Ok(Some(Output {
            publisher,
            notifier,
            service,
            last_ns: None,
            report: ForwardReport::default(),
            _node: node,
        }))
    }

    /// Publishes the fixes newer than the last one published, in order. One at most
    /// [`REPEAT_WINDOW_NS`] behind it is a repeat (a reconnection) and is counted, not
    /// sent; one further behind is a receiver's clock that jumped back (or a last fix
    /// dated wrongly, into the future): it is sent, and the newest time starts afresh.
    /// The fixes go out as the forwarder's ship, `source_id` (the parsers know none).
    fn publish(&mut self, fixes: &mut Vec<Fix>, source_id: u32) -> Result<(), ForwardError> {
        for mut fix in fixes.drain(..) {
            fix.source_id = source_id;
            if let Some(last) = self.last_ns {
                let behind = i128::from(last) - i128::from(fix.timestamp_ns);
                if behind >= 0 && behind <= i128::from(REPEAT_WINDOW_NS) {
                    self.report.not_newer += 1;
                    continue;
                }
                if behind > 0 {
                    self.report.time_jumps += 1;
                    tracing::warn!(
                        event = events::GPS_TIME_JUMP,
                        last_ns = last,
                        fix_ns = fix.timestamp_ns,
                        "a fix far older than the last one published: the receiver's clock \
                         jumped back, or the last fix was dated wrongly; forwarding from here"
                    );
                }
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

/// A connection that is reopened with a backoff when it fails: every 250 ms until it
/// first opens (a forwarder started beside gpsd races its start), then 0.5 s doubling to
/// 10 s; the backoff starts afresh only after a connection that delivered bytes.
struct Reopen<T> {
    open: Option<T>,
    next_try: Instant,
    backoff: Duration,
    failures: u64,
    ever_opened: bool,
    /// The open connection delivered bytes; when it last did.
    fed: bool,
    last_bytes: Instant,
}

impl<T> Reopen<T> {
    fn new() -> Self {
        Reopen {
            open: None,
            next_try: Instant::now(),
            backoff: BACKOFF_FIRST,
            failures: 0,
            ever_opened: false,
            fed: false,
            last_bytes: Instant::now(),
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
                    self.ever_opened = true;
                    self.fed = false;
                    self.last_bytes = Instant::now();
                    report.connections += 1;
                }
                Err(error) => {
                    // The first failure and then every 8th: not every retry.
                    if self.failures % 8 == 0 {
                        tracing::warn!(
                            event = events::GPS_INPUT_LOST,
                            input = what,
                            %error,
                            failures = self.failures + 1,
                            "cannot open the GPS input; retrying"
                        );
                    }
                    self.failures += 1;
                    self.retry_later();
                }
            }
        }
        self.open.as_mut()
    }

    fn retry_later(&mut self) {
        if !self.ever_opened && self.failures < 240 {
            self.next_try = Instant::now() + FIRST_OPEN_RETRY;
            return;
        }
        self.next_try = Instant::now() + self.backoff;
        self.backoff = (self.backoff * 2).min(BACKOFF_MAX);
    }

    /// Bytes came: the connection is good.
    fn fed(&mut self) {
        if !self.fed {
            self.fed = true;
            self.backoff = BACKOFF_FIRST;
            self.failures = 0;
        }
        self.last_bytes = Instant::now();
    }

    /// The connection broke: close it and try again (soon after one that delivered).
    fn lost(&mut self, what: &str, why: &str) {
        if self.fed || self.failures % 8 == 0 {
            tracing::warn!(
                event = events::GPS_INPUT_LOST,
                input = what,
                reason = why,
                "GPS input lost; reconnecting"
            );
        }
        if !self.fed {
            self.failures += 1;
        }
        self.open = None;
        self.retry_later();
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

/// `address` as host:port (`default_port` added to a bare host). Only the form is checked
/// here; the name is resolved at each connection (a host not yet known at boot).
fn host_port(
    option: &'static str,
    address: &str,
    default_port: Option<u16>,
) -> Result<String, ForwardError> {
    let with_port = match default_port {
        Some(p) if address.parse::<std::net::IpAddr>().is_ok() && address.contains(':') => {
            format!("[{address}]:{p}") // a bare IPv6 address
        }
        Some(p) if !address.contains(':') => format!("{address}:{p}"),
        _ => address.to_string(),
    };
    let port_ok = with_port
        .rsplit_once(':')
        .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok());
    if !port_ok || with_port.contains(char::is_whitespace) {
        return Err(ForwardError::Address {
            option,
            address: address.to_string(),
            message: "expected HOST:PORT".into(),
        });
    }
    Ok(with_port)
}

fn connect(address: &str) -> Result<TcpStream, String> {
    let addresses: Vec<SocketAddr> = address
        .to_socket_addrs()
        .map_err(|e| format!("{address}: {e}"))?
        .collect();
    let mut last = format!("{address}: no address");
    for a in &addresses {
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

/// The input, checked for its form before anything is opened.
enum Prepared {
    /// Bound here: a port in use is an error before anything else is opened.
    Udp(UdpSocket),
    Tcp {
        address: String,
        gpsd: bool,
    },
    Serial {
        path: PathBuf,
        baud: u32,
    },
}

fn prepare(input: &GpsInput) -> Result<Prepared, ForwardError> {
    Ok(match input {
        GpsInput::NmeaUdp(a) => {
            Prepared::Udp(UdpSocket::bind(a).map_err(|source| ForwardError::Listen {
                address: *a,
                source,
            })?)
        }
        GpsInput::NmeaTcp(a) => Prepared::Tcp {
            address: host_port("--nmea-tcp", a, None)?,
            gpsd: false,
        },
        GpsInput::Gpsd(a) => Prepared::Tcp {
            address: host_port("--gpsd", a, Some(GPSD_PORT))?,
            gpsd: true,
        },
        GpsInput::Serial { path, baud } => {
            if !path.exists() {
                return Err(ForwardError::Serial {
                    path: path.clone(),
                    message: "no such device".into(),
                });
            }
            Prepared::Serial {
                path: path.clone(),
                baud: *baud,
            }
        }
    })
}

/// The readers of the input, and what they refused so far.
struct Readers {
    nmea: NmeaStream,
    gpsd: GpsdReader,
    gpsd_lines: LineSplitter,
    reported_rejects: u64,
    last_report: Instant,
}

impl Readers {
    fn bytes(&mut self, gpsd: bool, bytes: &[u8], fixes: &mut Vec<Fix>) {
        if gpsd {
            let reader = &mut self.gpsd;
            self.gpsd_lines.push(bytes, &mut |l| {
                fixes.extend(match l {
                    Line::Text(t) => reader.line(Some(t)),
                    Line::Overlong => reader.line(None),
                })
            });
        } else {
            self.nmea.push(bytes, fixes);
        }
    }

    /// Logs what was refused, as the replay counts it, at most every 10 s.
    fn report(&mut self) {
        let (n, g) = (self.nmea.stats(), self.gpsd.stats());
        let rejected = n.bad_checksum + n.unparsable + n.no_date + g.unparsable;
        if rejected > self.reported_rejects && self.last_report.elapsed() >= REPORT_EVERY {
            tracing::warn!(
                event = events::GPS_INPUT_REJECTED,
                bad_checksum = n.bad_checksum,
                unparsable = n.unparsable,
                no_date = n.no_date,
                gpsd_unparsable = g.unparsable,
                since_last = rejected - self.reported_rejects,
                "GPS input refused ({n})"
            );
            self.reported_rejects = rejected;
            self.last_report = Instant::now();
        }
    }
}

/// Forwards until `stop` is set. The input's form is checked first, then `{root}/gps`
/// is waited for (the daemon creates it), then the input is read.
pub fn forward(
    config: &Config,
    options: &ForwardOptions,
    stop: &AtomicBool,
) -> Result<ForwardReport, ForwardError> {
    let prepared = prepare(&options.input)?;
    let Some(mut out) = Output::open_when_there(config, stop)? else {
        return Ok(ForwardReport::default()); // stopped while waiting
    };
    let mut fixes = Vec::new();
    let mut buf = vec![0u8; 64 * 1024];
    let mut r = Readers {
        nmea: NmeaStream::default(),
        gpsd: GpsdReader::new(options.source_id),
        gpsd_lines: LineSplitter::new(MAX_LINE_BYTES),
        reported_rejects: 0,
        last_report: Instant::now(),
    };
    let what = format!("{:?}", options.input);
    match &prepared {
        Prepared::Udp(socket) => {
            let _ = socket.set_read_timeout(Some(READ_TIMEOUT));
            out.report.connections = 1;
            tracing::info!(event = events::GPS_INPUT_CONNECTED, input = %what, "receiving fixes");
            while !stop.load(Ordering::Relaxed) {
                // A timeout or an error of one datagram: nothing to take, go on.
                if let Ok(n) = socket.recv(&mut buf) {
                    r.nmea.push_datagram(&buf[..n], &mut fixes);
                }
                out.publish(&mut fixes, options.source_id)?;
                r.report();
            }
        }
        Prepared::Tcp { address, gpsd } => {
            let mut peer = Reopen::new();
            while !stop.load(Ordering::Relaxed) {
                let opened = peer.get(
                    &what,
                    || {
                        let mut s = connect(address)?;
                        if *gpsd {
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
                let lost = match read_some(stream, &mut buf) {
                    Read1::Bytes(n) => {
                        r.bytes(*gpsd, &buf[..n], &mut fixes);
                        peer.fed();
                        None
                    }
                    // gpsd is quiet without a device; an NMEA peer never is for long.
                    Read1::Nothing if !*gpsd && peer.last_bytes.elapsed() > TCP_IDLE => {
                        Some(format!("no bytes for {} s", TCP_IDLE.as_secs()))
                    }
                    Read1::Nothing => None,
                    Read1::Lost(why) => Some(why),
                };
                if let Some(why) = lost {
                    peer.lost(&what, &why);
                    r.gpsd_lines.reset();
                    r.nmea.restart(&mut fixes);
                }
                out.publish(&mut fixes, options.source_id)?;
                r.report();
            }
        }
        Prepared::Serial { path, baud } => {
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
                    Read1::Bytes(n) => {
                        r.nmea.push(&buf[..n], &mut fixes);
                        port.fed();
                    }
                    Read1::Nothing => {}
                    Read1::Lost(why) => {
                        port.lost(&what, &why);
                        r.nmea.restart(&mut fixes);
                    }
                }
                out.publish(&mut fixes, options.source_id)?;
                r.report();
            }
        }
    }
    r.nmea.finish(&mut fixes);
    out.publish(&mut fixes, options.source_id)?;
    let mut report = std::mem::take(&mut out.report);
    report.nmea = *r.nmea.stats();
    report.gpsd = *r.gpsd.stats();
    tracing::info!(
        event = events::GPS_FORWARD_STOPPED,
        published = report.published,
        not_newer = report.not_newer,
        time_jumps = report.time_jumps,
        connections = report.connections,
        "GPS forwarder stopped"
    );
    Ok(report)
}
