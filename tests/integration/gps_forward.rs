//! `sonorient gps-forward` against the real thing: gpsd (run by `gpsfake` on a log the
//! simulator wrote) feeding the daemon beside `simulate --live --no-fixes`, compared with
//! `replay` on the same files; NMEA over UDP and over a TCP peer that drops and comes back,
//! read back from `{root}/gps`; garbage at line rate.

use crate::common;

use std::io::Write;
use std::net::{TcpListener, UdpSocket};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use serde_json::Value;
use sonorient::formats::nmea::read_nmea_file;
use sonorient::wire::SonorientGpsFix;

use common::live::{play, settled_estimate, start_daemon, stop};
use common::ChildGuard;

/// The default scenario's run (`common::default_run`): its start and its log's fixes.
fn simulated() -> (&'static common::DefaultRun, Vec<sonorient::base::fix::Fix>) {
    let run = common::default_run();
    (run, read_nmea_file(&run.nmea()).unwrap().fixes)
}

/// Every fix on `{root}/gps` until `n` have come or `timeout` passes.
struct GpsReader {
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, SonorientGpsFix, ()>,
    _node: Node<ipc::Service>,
}

impl GpsReader {
    fn new(root: &str) -> GpsReader {
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let service = node
            .service_builder(&common::service_name(root, "gps"))
            .publish_subscribe::<SonorientGpsFix>()
            .subscriber_max_buffer_size(1024)
            .open_or_create()
            .unwrap();
        GpsReader {
            subscriber: service.subscriber_builder().create().unwrap(),
            _node: node,
        }
    }

    fn take(&self, n: usize, timeout: Duration) -> Vec<SonorientGpsFix> {
        let end = Instant::now() + timeout;
        let mut out = Vec::new();
        while out.len() < n && Instant::now() < end {
            while let Some(s) = self.subscriber.receive().unwrap() {
                out.push(*s.payload());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        out
    }
}

fn forwarder(dir: &Path, cfg: &str, input: &[&str]) -> ChildGuard {
    let mut args = vec!["gps-forward", "--config", cfg, "--source-id", "3"];
    args.extend_from_slice(input);
    ChildGuard::spawn_logged(dir, "forward", &args)
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Issue 16 item 4: UDP datagrams of two sentences each give every fix of the log, in
/// order, bit for bit (the same parser), with the forwarder's source id.
#[test]
fn nmea_over_udp_forwards_every_fix_of_the_log() {
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "gps-udp");
    let (run, fixes) = simulated();
    let reader = GpsReader::new(&root);
    let port = free_port();
    let listen = format!("127.0.0.1:{port}");
    let fw = forwarder(
        dir.path(),
        config.to_str().unwrap(),
        &["--nmea-udp", &listen],
    );
    fw.wait_for_event("gps_input_connected");
    let log = std::fs::read_to_string(run.nmea()).unwrap();
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    // First a fix wrongly dated 20 years on (one bad date): the log's, far behind it, must
    // still go out (the clock taken as jumped back), not be dropped as repeats.
    let wrong = sonorient::base::fix::Fix {
        timestamp_ns: fixes[0].timestamp_ns + 631_152_000_000_000_000,
        ..fixes[0]
    };
    let wrong_pair = format!(
        "{}\r\n{}",
        sonorient::formats::nmea::write::rmc_sentence(&wrong),
        sonorient::formats::nmea::write::gga_sentence(&wrong)
    );
    socket.send_to(wrong_pair.as_bytes(), &listen).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    for pair in lines.chunks(2) {
        socket
            .send_to(pair.join("\r\n").as_bytes(), &listen)
            .unwrap();
        std::thread::sleep(Duration::from_micros(300));
    }
    let got = reader.take(fixes.len() + 1, Duration::from_secs(20));
    assert_eq!(got.len(), fixes.len() + 1);
    assert_eq!(got[0].timestamp_ns, wrong.timestamp_ns);
    for (g, f) in got[1..].iter().zip(&fixes) {
        assert_eq!(
            (g.timestamp_ns, g.latitude_deg, g.longitude_deg),
            (f.timestamp_ns, f.latitude_deg, f.longitude_deg)
        );
        assert_eq!((g.quality, g.source_id), (f.quality, 3));
    }
    let log = stop(fw);
    let published = format!("published={} ", fixes.len() + 1);
    assert!(
        log.contains(&published) && log.contains("time_jumps=1 "),
        "{log}"
    );
}

/// A TCP peer that drops mid-log and comes back resending from a little before the cut:
/// the forwarder reconnects, and every fix is published once (the repeats are counted).
/// Garbage without a newline at line rate costs a bounded buffer.
#[test]
fn a_tcp_peer_that_drops_and_returns_gets_every_fix_once() {
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "gps-tcp");
    let (run, fixes) = simulated();
    let reader = GpsReader::new(&root);
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let peer = listener.local_addr().unwrap().to_string();
    let fw = forwarder(dir.path(), config.to_str().unwrap(), &["--nmea-tcp", &peer]);
    let log = std::fs::read_to_string(run.nmea()).unwrap();
    let lines: Vec<&str> = log.lines().collect();
    let cut = 301; // mid-epoch: an RMC without its GGA
    {
        let (mut s, _) = listener.accept().unwrap();
        // 64 MiB of noise without a newline first: one overlong line, nothing held.
        let noise = vec![b'x'; 1 << 20];
        for _ in 0..64 {
            s.write_all(&noise).unwrap();
        }
        s.write_all(b"\r\n").unwrap();
        for l in &lines[..cut] {
            write!(s, "{l}\r\n").unwrap();
        }
    } // dropped
      // 150 whole epochs, and the RMC of the 151st, handed out when the stream broke.
    let first = reader.take(151, Duration::from_secs(20));
    assert_eq!(first.len(), 151, "before the drop");
    let (mut s, _) = listener.accept().unwrap();
    for l in &lines[cut - 20..] {
        write!(s, "{l}\r\n").unwrap();
    }
    drop(s);
    let rest = reader.take(fixes.len() - first.len(), Duration::from_secs(20));
    let all: Vec<i64> = first.iter().chain(&rest).map(|f| f.timestamp_ns).collect();
    let expected: Vec<i64> = fixes.iter().map(|f| f.timestamp_ns).collect();
    assert_eq!(all, expected, "every fix once, in order");
    // Its peak memory stayed small under the noise (no 64 MiB line held).
    let status = std::fs::read_to_string(format!("/proc/{}/status", fw.id())).unwrap();
    let peak_kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    // Measured: 9.4 MiB (the binary and iceoryx2's mappings); 64 MiB held would show.
    eprintln!("forwarder peak resident {peak_kb} kB");
    assert!(peak_kb < 28 * 1024, "peak resident {peak_kb} kB");
    let log = stop(fw);
    assert!(
        log.contains(&format!("published={} ", fixes.len())),
        "{log}"
    );
    // Resent: the GGA of epoch 140 (undated now: the break made the reader forget the
    // date until an RMC), then epochs 141 to 150 whole: 10 fixes not newer.
    assert!(log.contains("not_newer=10 "), "{log}");
    assert!(
        log.matches("event=\"gps_input_connected\"").count() >= 2,
        "{log}"
    );
}

/// Issue 16 item 4: gpsd itself (run by gpsfake on the simulator's log, at 115200 baud,
/// reading at once: `-n`), the forwarder on it and the daemon beside them, fed the frames
/// by `simulate --live --no-fixes`: the daemon's estimate against `replay` on the files.
#[test]
fn gpsd_through_the_forwarder_gives_the_daemon_the_replays_estimate() {
    if Command::new("gpsfake").arg("-h").output().is_err() {
        assert!(
            std::env::var("SONORIENT_SKIP_GPSD").is_ok_and(|v| v == "1"),
            "no gpsfake: install the Debian packages `gpsd` and `gpsd-clients` (.ci/run \
             does), or set SONORIENT_SKIP_GPSD=1"
        );
        return;
    }
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "gps-gpsd");
    let cfg = config.to_str().unwrap();
    let (run, fixes) = simulated();
    let replayed = common::replay_run(&run.path, &run.start_utc, &["--json"]);
    assert!(replayed.status.success(), "{}", common::stderr(&replayed));
    let replayed: Value = serde_json::from_slice(&replayed.stdout).unwrap();
    let expected = replayed["orientation_deg"].as_f64().unwrap();

    let daemon = start_daemon(dir.path(), cfg);
    let reader = GpsReader::new(&root);
    let port = free_port().to_string();
    let fw = forwarder(dir.path(), cfg, &["--gpsd", &format!("127.0.0.1:{port}")]);
    let log = run.nmea();
    let mut gpsfake = ChildGuard::spawn(
        Command::new("gpsfake")
            .args(["-1", "-n", "-q", "-P", &port, "-s", "115200", "-c", "0.005"])
            .arg(&log)
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    // gpsd rounds positions to 1e-9 deg (0.1 mm) and times to 1 ms: the log's own.
    let got = reader.take(fixes.len(), Duration::from_secs(60));
    assert_eq!(got.len(), fixes.len(), "every fix of the log through gpsd");
    for (g, f) in got.iter().zip(&fixes) {
        assert_eq!(g.timestamp_ns, f.timestamp_ns);
        assert!(
            (g.latitude_deg - f.latitude_deg).abs() < 6e-10,
            "{g:?} {f:?}"
        );
        assert!(
            (g.longitude_deg - f.longitude_deg).abs() < 6e-10,
            "{g:?} {f:?}"
        );
    }
    gpsfake.kill();
    play(cfg, &["--no-fixes", "--speed", "0"]);
    let live = settled_estimate(cfg);
    let alpha = live["orientation_deg"].as_f64().unwrap();
    eprintln!("gpsd: daemon {alpha} deg, replay {expected} deg");
    assert!(
        common::angle_error_deg(alpha, expected) < TOLERANCE_DEG,
        "daemon {alpha} vs replay {expected}"
    );
    let log = stop(fw);
    assert!(
        log.contains(&format!("published={} ", fixes.len())),
        "{log}"
    );
    drop(daemon);
}

/// The daemon's estimate against the replay's. Measured: daemon -35.205330 deg, replay
/// -35.206233 (0.0009 apart). The same daemon run with the log's fixes bit for bit (over
/// UDP) gives -35.2053297, so gpsd's rounding moves it by 1e-7 deg; the rest is the live
/// run's order (all fixes before the frames here; between them, `simulate --live` gives
/// -35.204329).
const TOLERANCE_DEG: f64 = 0.003;

/// A serial port: a pseudo-terminal in raw mode that python3 writes the log into, at the
/// path the forwarder opens (`--serial PATH --baud N`).
#[test]
fn a_serial_port_forwards_every_fix_of_the_log() {
    let dir = common::scratch();
    let (config, root) = common::default_config_file(dir.path(), "gps-serial");
    let (run, fixes) = simulated();
    let reader = GpsReader::new(&root);
    let feeder = dir.path().join("feed.py");
    std::fs::write(
        &feeder,
        "import os, sys, time, tty\n\
         master, slave = os.openpty()\n\
         tty.setraw(slave)\n\
         print(os.ttyname(slave), flush=True)\n\
         sys.stdin.readline()  # the forwarder has the port open\n\
         for line in open(sys.argv[1]):\n\
         \x20   os.write(master, line.rstrip('\\n').encode() + b'\\r\\n')\n\
         \x20   time.sleep(0.0005)\n\
         sys.stdin.readline()\n",
    )
    .unwrap();
    let mut feed = Command::new("python3")
        .arg(&feeder)
        .arg(run.nmea())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let mut path = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(feed.stdout.take().unwrap()),
        &mut path,
    )
    .unwrap();
    let path = path.trim().to_string();
    let fw = forwarder(
        dir.path(),
        config.to_str().unwrap(),
        &["--serial", &path, "--baud", "115200"],
    );
    fw.wait_for_event("gps_input_connected");
    let mut stdin = feed.stdin.take().unwrap();
    writeln!(stdin).unwrap();
    let got = reader.take(fixes.len(), Duration::from_secs(30));
    writeln!(stdin).unwrap();
    let _ = feed.wait();
    let times: Vec<i64> = got.iter().map(|f| f.timestamp_ns).collect();
    let expected: Vec<i64> = fixes.iter().map(|f| f.timestamp_ns).collect();
    assert_eq!(times, expected);
    let log = stop(fw);
    assert!(
        log.contains(&format!("published={} ", fixes.len())),
        "{log}"
    );
}

/// Wrong flags get a message naming them, before anything is opened.
#[test]
fn wrong_inputs_are_named() {
    let dir = common::scratch();
    let (config, _) = common::default_config_file(dir.path(), "gps-flags");
    let cfg = config.to_str().unwrap();
    for (args, says) in [
        (vec!["gps-forward", "--config", cfg], "--gpsd"),
        (
            vec!["gps-forward", "--config", cfg, "--nmea-udp", "nowhere"],
            "--nmea-udp \"nowhere\"",
        ),
        (
            vec!["gps-forward", "--config", cfg, "--nmea-tcp", "no port"],
            "--nmea-tcp \"no port\"",
        ),
        (
            vec![
                "gps-forward",
                "--config",
                cfg,
                "--serial",
                "/dev/no-such-gps",
                "--baud",
                "4800",
            ],
            "/dev/no-such-gps: no such device",
        ),
        (
            vec!["gps-forward", "--config", cfg, "--serial", "/dev/null"],
            "--baud",
        ),
    ] {
        let o = common::sonorient(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = common::stderr(&o);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
