//! The live daemon end to end: the real `sonorient run` binary, real iceoryx2 services
//! (a unique service root per test), a test publisher written here with iceoryx2 playing
//! the acquisition process and the GPS forwarder, and in-test subscribers reading the
//! daemon's orientation and status.
//!
//! The scene: a 8-sensor line (d = 1 m) with its axis n at 30 deg from North, a ship
//! passing 800 m to the right of n at 20 m/s from 1200 m behind to 1200 m ahead along n,
//! one 300 Hz tone as a plane wave from the ship's direction (no propagation delay, so the
//! true lag is 0 and eta 1), fixes at the bearings' times.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use sonorient::base::geo::EnuFrame;
use sonorient::config::{Config, Side};
use sonorient::wire::{
    SonorientFrameHeader, SonorientGpsFix, SonorientOrientation, SonorientStatus,
};

const S: i64 = 1_000_000_000;
const T0: i64 = 1_700_000_000 * S;
const FS: f64 = 2048.0;
const CHANNELS: usize = 8;
const FRAME: usize = 256;
const F_HZ: f64 = 300.0;
const ALPHA_DEG: f64 = 30.0;
const SPEED: f64 = 20.0;
const ACROSS_M: f64 = 800.0;
const START_ALONG_M: f64 = -1200.0;
/// The whole pass, seconds.
const PASS_S: usize = 120;

static NEXT: AtomicUsize = AtomicUsize::new(0);

/// A test's world: config file, state dir, service root.
struct Env {
    dir: tempfile::TempDir,
    config: Config,
    config_path: PathBuf,
}

impl Env {
    fn new() -> Env {
        let dir = tempfile::tempdir().unwrap();
        let mut c = Config::default();
        c.array.channels = CHANNELS;
        c.array.first_channel = 0;
        c.array.sensors = CHANNELS;
        c.array.spacing_m = 1.0;
        c.bearing.frequencies_hz = vec![F_HZ];
        c.bearing.update_s = 1.0;
        c.bearing.snapshot_s = 0.125;
        c.bearing.smoothing_subarrays = 2;
        // No covariance memory: a bearing is of its own window only, so the true lag is 0
        // (with lambda = 0.4 the bearings trail by 0.4 / 0.6 of an update).
        c.bearing.remembering_factor = 0.0;
        c.orientation.lag_min_updates = 0;
        c.orientation.lag_max_updates = 2;
        c.orientation.eta_max = 1.05;
        c.orientation.eta_min = 0.95;
        c.orientation.eta_step = 0.01;
        c.orientation.side = Side::Right;
        c.orientation.bearings_from_subarray_centre = false;
        // These frames are plane waves of the ship's instantaneous direction from sensor 0
        // (no travel time, no Doppler: the paper's point-array model, fitted by the paper
        // method); the default sine method models both, which these frames lack (at
        // 20 m/s the missing Doppler alone is 1.4 deg).
        c.orientation.method = sonorient::config::Method::Paper;
        c.live.service_root = format!(
            "sonorient-test-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        c.live.state_dir = dir.path().join("state");
        c.validate("test").unwrap();
        let config_path = dir.path().join("config.toml");
        std::fs::write(&config_path, toml::to_string(&c).unwrap()).unwrap();
        Env {
            dir,
            config: c,
            config_path,
        }
    }

    fn journal(&self) -> PathBuf {
        self.config.live.state_dir.join("pairs.journal")
    }

    /// Pair records in the journal (lines after the header).
    fn journal_records(&self) -> usize {
        let text = std::fs::read_to_string(self.journal()).unwrap_or_default();
        text.lines().filter(|l| l.starts_with("P ")).count()
    }

    fn service(&self, leaf: &str) -> ServiceName {
        ServiceName::new(&self.config.live.service(leaf)).unwrap()
    }
}

/// The daemon process; killed on drop (a failing test leaves nothing behind).
struct Daemon {
    child: Option<Child>,
    log: PathBuf,
}

impl Daemon {
    fn start(env: &Env, extra: &[&str]) -> Daemon {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let log = env.dir.path().join(format!("daemon-{n}.log"));
        let child = Command::new(env!("CARGO_BIN_EXE_sonorient"))
            .args(["--log", "info", "run", "--config"])
            .arg(&env.config_path)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .expect("the sonorient binary runs");
        Daemon {
            child: Some(child),
            log,
        }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    fn signal(&self, name: &str) {
        let pid = self.child.as_ref().unwrap().id().to_string();
        let ok = Command::new("kill").args([name, &pid]).status().unwrap();
        assert!(ok.success());
    }

    /// Waits for the exit; None on timeout.
    fn wait(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let start = Instant::now();
        let child = self.child.as_mut().unwrap();
        while start.elapsed() < timeout {
            if let Some(status) = child.try_wait().unwrap() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }

    fn kill9(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// Subscribers on the daemon's outputs (opened only once the daemon made them, so that
/// they keep its history setting).
struct Readout {
    orientation: Subscriber<ipc::Service, SonorientOrientation, ()>,
    status: Subscriber<ipc::Service, SonorientStatus, ()>,
    latest_orientation: Option<SonorientOrientation>,
    latest_status: Option<SonorientStatus>,
    _node: Node<ipc::Service>,
}

impl Readout {
    fn open(env: &Env, daemon: &Daemon) -> Readout {
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let start = Instant::now();
        let open = |leaf: &str| -> Option<_> {
            node.service_builder(&env.service(leaf))
                .publish_subscribe::<SonorientStatus>()
                .open()
                .ok()
        };
        let status_factory = loop {
            if let Some(f) = open("status") {
                break f;
            }
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "the daemon never made its status service: {}",
                daemon.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        let orientation_factory = node
            .service_builder(&env.service("orientation"))
            .publish_subscribe::<SonorientOrientation>()
            .open()
            .unwrap();
        Readout {
            orientation: orientation_factory.subscriber_builder().create().unwrap(),
            status: status_factory.subscriber_builder().create().unwrap(),
            latest_orientation: None,
            latest_status: None,
            _node: node,
        }
    }

    fn poll(&mut self) {
        while let Some(s) = self.orientation.receive().unwrap() {
            self.latest_orientation = Some(*s);
        }
        while let Some(s) = self.status.receive().unwrap() {
            self.latest_status = Some(*s);
        }
    }

    /// Polls until `done` holds for the latest status; panics with the log on timeout.
    fn status_until(
        &mut self,
        daemon: &Daemon,
        what: &str,
        done: impl Fn(&SonorientStatus) -> bool,
    ) -> SonorientStatus {
        let start = Instant::now();
        loop {
            self.poll();
            if let Some(s) = self.latest_status.filter(|s| done(s)) {
                return s;
            }
            assert!(
                start.elapsed() < Duration::from_secs(25),
                "timed out waiting for {what}; last status {:?}; log:\n{}",
                self.latest_status,
                daemon.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// The acquisition process and the GPS forwarder.
struct Source {
    frames: Publisher<ipc::Service, [f32], SonorientFrameHeader>,
    frames_event: Notifier<ipc::Service>,
    gps: Publisher<ipc::Service, SonorientGpsFix, ()>,
    gps_event: Notifier<ipc::Service>,
    sequence: u64,
    origin: EnuFrame,
    noise: u64,
    _node: Node<ipc::Service>,
}

impl Source {
    /// Opens the inputs as any client would: the types and nothing more.
    fn open(env: &Env, first_sequence: u64) -> Source {
        let node = NodeBuilder::new().create::<ipc::Service>().unwrap();
        let frames = node
            .service_builder(&env.service("frames"))
            .publish_subscribe::<[f32]>()
            .user_header::<SonorientFrameHeader>()
            .open_or_create()
            .unwrap()
            .publisher_builder()
            .initial_max_slice_len(CHANNELS * FRAME)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .unwrap();
        let gps = node
            .service_builder(&env.service("gps"))
            .publish_subscribe::<SonorientGpsFix>()
            .open_or_create()
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap();
        let event = |leaf: &str| {
            node.service_builder(&env.service(leaf))
                .event()
                .open_or_create()
                .unwrap()
                .notifier_builder()
                .create()
                .unwrap()
        };
        Source {
            frames_event: event("frames"),
            gps_event: event("gps"),
            frames,
            gps,
            sequence: first_sequence,
            origin: EnuFrame::new(
                env.config.array.latitude_deg,
                env.config.array.longitude_deg,
                0.0,
            ),
            noise: 0x9E37_79B9_7F4A_7C15,
            _node: node,
        }
    }

    /// Uniform in [-1, 1) (xorshift64*: any decent generator will do).
    fn noise(&mut self) -> f32 {
        self.noise ^= self.noise >> 12;
        self.noise ^= self.noise << 25;
        self.noise ^= self.noise >> 27;
        let r = self.noise.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((r >> 40) as f64 / (1u64 << 23) as f64 - 1.0) as f32
    }

    /// Sends a frame as given (header fields and payload), then notifies.
    fn send_raw(&mut self, header: SonorientFrameHeader, payload: &[f32]) {
        let mut sample = self.frames.loan_slice_uninit(payload.len()).unwrap();
        *sample.user_header_mut() = header;
        let sample = sample.write_from_slice(payload);
        sample.send().unwrap();
        self.frames_event.notify().unwrap();
        self.sequence += 1;
    }

    fn header(&self, first_sample: usize, channels: usize, samples: usize) -> SonorientFrameHeader {
        SonorientFrameHeader {
            layout_version: 1,
            channels: channels as u32,
            samples_per_channel: samples as u32,
            flags: 0,
            sequence: self.sequence,
            timestamp_ns: T0 + (first_sample as f64 * 1e9 / FS).round() as i64,
            sample_rate_hz: FS,
        }
    }

    /// The good frame starting at sample `first`.
    fn frame(&mut self, first: usize) -> Vec<f32> {
        let (u, v) = ALPHA_DEG.to_radians().sin_cos();
        let mut data = vec![0f32; CHANNELS * FRAME];
        for s in 0..FRAME {
            let t = (first + s) as f64 / FS;
            let xi = xi_at(t, u, v);
            for m in 0..CHANNELS {
                let phase = 2.0 * std::f64::consts::PI * F_HZ * (t + m as f64 * xi / 1480.0);
                data[m * FRAME + s] = phase.cos() as f32 + 0.3 * self.noise();
            }
        }
        data
    }

    fn send_frame(&mut self, first: usize) {
        let data = self.frame(first);
        let header = self.header(first, CHANNELS, FRAME);
        self.send_raw(header, &data);
    }

    fn fix_at(&self, t_s: f64) -> SonorientGpsFix {
        let (u, v) = ALPHA_DEG.to_radians().sin_cos();
        let (x, y) = ship(t_s, u, v);
        let (lat, lon, _) = self.origin.to_geodetic(x, y, 0.0);
        SonorientGpsFix {
            layout_version: 1,
            quality: 1,
            timestamp_ns: T0 + (t_s * 1e9).round() as i64,
            latitude_deg: lat,
            longitude_deg: lon,
            hdop: 1.0,
            source_id: 0,
        }
    }

    fn send_fix(&mut self, fix: SonorientGpsFix) {
        self.gps.send_copy(fix).unwrap();
        self.gps_event.notify().unwrap();
    }

    /// Seconds `from..to` of the pass: frames, and a fix at each update's centre.
    fn play(&mut self, from_s: usize, to_s: usize) {
        let per_s = FS as usize / FRAME;
        for second in from_s..to_s {
            for k in 0..per_s {
                self.send_frame((second * per_s + k) * FRAME);
            }
            let fix = self.fix_at(second as f64 + 0.5);
            self.send_fix(fix);
            // About 25x real time: a gentle burst for the daemon's buffers.
            std::thread::sleep(Duration::from_millis(40));
        }
    }
}

/// The ship in the local frame at `t_s` into the pass, for n = (u, v).
fn ship(t_s: f64, u: f64, v: f64) -> (f64, f64) {
    let along = START_ALONG_M + SPEED * t_s;
    (along * u + ACROSS_M * v, along * v - ACROSS_M * u)
}

fn xi_at(t_s: f64, u: f64, v: f64) -> f64 {
    let (x, y) = ship(t_s, u, v);
    (x * u + y * v) / x.hypot(y)
}

fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64
}

fn angle_error_deg(a: f64, b: f64) -> f64 {
    ((a - b + 180.0).rem_euclid(360.0) - 180.0).abs()
}

/// Waits for an orientation that has seen the pass's last fix.
fn final_orientation(
    readout: &mut Readout,
    daemon: &Daemon,
    last_fix_s: f64,
) -> SonorientOrientation {
    let until = T0 + (last_fix_s * 1e9) as i64;
    let start = Instant::now();
    loop {
        readout.poll();
        if let Some(o) = readout
            .latest_orientation
            .filter(|o| o.timestamp_ns >= until)
        {
            return o;
        }
        assert!(
            start.elapsed() < Duration::from_secs(25),
            "no orientation up to the end of the pass; last {:?}; log:\n{}",
            readout.latest_orientation,
            daemon.log()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_pass_gives_the_true_orientation_and_pairs_grow() {
    let env = Env::new();
    let daemon = Daemon::start(&env, &[]);
    let mut readout = Readout::open(&env, &daemon);
    let mut source = Source::open(&env, 0);
    source.play(0, PASS_S / 2);
    let half = readout.status_until(&daemon, "pairs in the first half", |s| s.pairs > 50);
    source.play(PASS_S / 2, PASS_S);
    let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
    // Every frame in, and every bearing published (the latency is taken at publication).
    let end = readout.status_until(&daemon, "all frames", |s| {
        s.frames == (PASS_S * FS as usize / FRAME) as u64 && s.latency_bearings == s.bearings
    });
    assert!(end.pairs > half.pairs, "{} then {}", half.pairs, end.pairs);
    // 120 fixes, lags 0..2: at most 3 pairs each, fewer at the end of the pass.
    assert!(
        end.pairs <= 3 * PASS_S as u64 && end.pairs >= 3 * PASS_S as u64 - 10,
        "{end:?}"
    );
    assert_eq!(end.fixes, PASS_S as u64);
    assert_eq!(end.bearings, PASS_S as u64);
    assert_eq!(end.sequence_gaps, 0);
    assert_eq!(end.stream_restarts, 0);
    // Frame arrival to bearing published, measured by the daemon over every bearing so
    // far (fewer than the 1024 it keeps): positive, ordered, and well inside an update.
    assert!(
        end.latency_median_us > 0.0
            && end.latency_p99_us >= end.latency_median_us
            && end.latency_p99_us < 1e6,
        "{end:?}"
    );
    let err = angle_error_deg(o.orientation_deg, ALPHA_DEG);
    assert!(
        err < 0.5,
        "orientation {} deg, truth {ALPHA_DEG}",
        o.orientation_deg
    );
    assert_eq!(o.frequencies, 1);
    assert!(
        o.per_frequency[0].lag_s.abs() < 1e-9,
        "lag {}",
        o.per_frequency[0].lag_s
    );
    assert!((o.eta - 1.0).abs() <= 0.03, "eta {}", o.eta);
    assert_eq!(env.journal_records() as u64, end.pairs);
}

#[test]
fn malformed_frames_and_fixes_are_counted_by_reason_while_good_ones_flow() {
    let env = Env::new();
    let daemon = Daemon::start(&env, &[]);
    let mut readout = Readout::open(&env, &daemon);
    let mut source = Source::open(&env, 0);
    let per_s = FS as usize / FRAME;
    // Bad ones in seconds 5, 15, 25 and 35.
    let rounds = 4;
    for second in 0..40usize {
        for k in 0..per_s {
            let first = (second * per_s + k) * FRAME;
            if k == 3 && second % 10 == 5 {
                // One of each bad frame, stamped as the next good one.
                let good = source.frame(first);
                let wide = vec![0.1f32; 2 * CHANNELS * FRAME];
                source.send_raw(source.header(first, 2 * CHANNELS, FRAME), &wide);
                let h = source.header(first, CHANNELS, FRAME);
                let mut nan = good.clone();
                nan[FRAME + 17] = f32::NAN;
                source.send_raw(h, &nan);
                let empty = source.header(first, CHANNELS, 0);
                source.send_raw(empty, &[]);
                let layout = SonorientFrameHeader {
                    layout_version: 2,
                    ..source.header(first, CHANNELS, FRAME)
                };
                source.send_raw(layout, &good);
                let short = source.header(first, CHANNELS, FRAME);
                source.send_raw(short, &good[..good.len() - 1]);
                let rate = SonorientFrameHeader {
                    sample_rate_hz: 1000.0,
                    ..source.header(first, CHANNELS, FRAME)
                };
                source.send_raw(rate, &good);
            }
            source.send_frame(first);
        }
        let t = second as f64 + 0.5;
        let good_fix = source.fix_at(t);
        if second % 10 == 5 {
            let previous = source.fix_at(t - 1.0);
            source.send_fix(SonorientGpsFix {
                quality: 0,
                ..good_fix
            });
            source.send_fix(SonorientGpsFix {
                latitude_deg: 95.0,
                ..good_fix
            });
            // Older than the last accepted fix.
            source.send_fix(SonorientGpsFix {
                timestamp_ns: previous.timestamp_ns - S / 2,
                ..previous
            });
            // 0.25 s after the last accepted fix, 100 m north of it: 400 m/s.
            source.send_fix(SonorientGpsFix {
                timestamp_ns: previous.timestamp_ns + S / 4,
                latitude_deg: previous.latitude_deg + 100.0 / 111_400.0,
                ..previous
            });
        }
        source.send_fix(good_fix);
        std::thread::sleep(Duration::from_millis(40));
    }
    let s = readout.status_until(&daemon, "all good frames", |s| {
        s.frames == 40 * per_s as u64
    });
    assert_eq!(s.frames_rejected_channels, rounds, "{s:?}");
    assert_eq!(s.frames_rejected_non_finite, rounds, "{s:?}");
    assert_eq!(s.frames_rejected_empty, rounds, "{s:?}");
    assert_eq!(s.frames_rejected_malformed, 2 * rounds, "{s:?}");
    assert_eq!(s.frames_rejected_sample_rate, rounds, "{s:?}");
    assert_eq!(s.fixes_rejected_quality, rounds, "{s:?}");
    assert_eq!(s.fixes_rejected_range, rounds, "{s:?}");
    assert_eq!(s.fixes_rejected_backwards, rounds, "{s:?}");
    assert_eq!(s.fixes_rejected_speed, rounds, "{s:?}");
    assert_eq!(s.fixes_rejected_malformed, 0, "{s:?}");
    assert_eq!(s.fixes, 40);
    // The bad frames broke nothing: every good second gave its bearing.
    assert_eq!(s.bearings, 40, "{s:?}");
    assert_eq!((s.sequence_gaps, s.stream_restarts), (0, 0), "{s:?}");
    assert!(s.pairs >= 100, "{s:?}");
    // Logged without flooding: one warning per reason (the run is shorter than 10 s).
    let log = daemon.log();
    assert_eq!(log.matches("reason=\"channels\"").count(), 1, "{log}");
}

#[test]
fn sigterm_stops_cleanly_with_exit_0_and_the_journal_kept() {
    let env = Env::new();
    let mut daemon = Daemon::start(&env, &[]);
    let mut readout = Readout::open(&env, &daemon);
    let mut source = Source::open(&env, 0);
    source.play(0, 20);
    let s = readout.status_until(&daemon, "pairs", |s| s.fixes == 20 && s.pairs > 0);
    daemon.signal("-TERM");
    let exit = daemon
        .wait(Duration::from_secs(10))
        .expect("the daemon stops");
    assert!(exit.success(), "{exit:?}: {}", daemon.log());
    // The last status says stopping and carries the final counts.
    readout.poll();
    let last = readout.latest_status.unwrap();
    assert_eq!(last.state, 1, "{last:?}");
    assert_eq!(env.journal_records() as u64, last.pairs);
    assert!(last.pairs >= s.pairs && last.pairs > 0);
    assert!(daemon.log().contains("SIGTERM"), "{}", daemon.log());
}

#[test]
fn a_killed_daemon_continues_the_run_from_its_journal() {
    let env = Env::new();
    let mut source;
    let before;
    {
        let mut daemon = Daemon::start(&env, &[]);
        let mut readout = Readout::open(&env, &daemon);
        source = Source::open(&env, 0);
        source.play(0, 40);
        before = readout
            .status_until(&daemon, "the first part", |s| s.fixes == 40)
            .pairs;
        assert!(before > 50);
        daemon.kill9();
    }
    let journaled = env.journal_records() as u64;
    // Pairs of the last fixes may have formed after the last status.
    assert!(journaled >= before, "{journaled} < {before}");
    let started_ns = now_ns();
    let mut daemon = Daemon::start(&env, &[]);
    let mut readout = Readout::open(&env, &daemon);
    // (The dead daemon's last status may still be in the history: skip it.)
    let first = readout.status_until(&daemon, "a status", |s| s.timestamp_ns >= started_ns);
    assert_eq!(first.pairs, journaled, "{first:?}");
    // The estimate is published at once from the reloaded pairs: the new daemon's first.
    let start = Instant::now();
    while readout.latest_orientation.is_none_or(|o| o.sequence != 1) {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "no reloaded estimate"
        );
        readout.poll();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(readout.latest_orientation.unwrap().pairs > 0);
    source.play(40, PASS_S);
    let end = readout.status_until(&daemon, "the rest", |s| s.fixes == (PASS_S - 40) as u64);
    assert!(
        end.pairs > journaled + 100,
        "{} -> {}",
        journaled,
        end.pairs
    );
    let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
    assert!(
        angle_error_deg(o.orientation_deg, ALPHA_DEG) < 0.5,
        "{}",
        o.orientation_deg
    );
    // --reset starts afresh and keeps the old journal.
    daemon.signal("-TERM");
    assert!(daemon.wait(Duration::from_secs(10)).unwrap().success());
    drop(readout);
    let started_ns = now_ns();
    let daemon = Daemon::start(&env, &["--reset"]);
    let mut readout = Readout::open(&env, &daemon);
    let fresh = readout.status_until(&daemon, "a fresh status", |s| s.timestamp_ns >= started_ns);
    assert_eq!(fresh.pairs, 0);
    let kept = std::fs::read_dir(&env.config.live.state_dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("pairs.journal.")
        })
        .count();
    assert_eq!(kept, 1);
}

#[test]
fn a_publisher_replaced_mid_run_is_a_stream_restart_and_the_run_goes_on() {
    let env = Env::new();
    let daemon = Daemon::start(&env, &[]);
    let mut readout = Readout::open(&env, &daemon);
    let mut source = Source::open(&env, 1000);
    source.play(0, 50);
    let mid = readout.status_until(&daemon, "the first part", |s| s.fixes == 50);
    assert_eq!(mid.stream_restarts, 0);
    drop(source);
    // A new node and publisher: its sequence starts anew, the stamps go on.
    let mut source = Source::open(&env, 0);
    source.play(50, PASS_S);
    let end = readout.status_until(&daemon, "the rest", |s| s.fixes == PASS_S as u64);
    assert_eq!(end.stream_restarts, 1, "{end:?}");
    assert_eq!(end.sequence_gaps, 0, "{end:?}");
    assert!(end.pairs > mid.pairs + 100);
    let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
    assert!(
        angle_error_deg(o.orientation_deg, ALPHA_DEG) < 0.5,
        "{}",
        o.orientation_deg
    );
}
