//! A daemon killed with SIGKILL mid-run and restarted: the real `sonorient run` binary,
//! real iceoryx2 services (a unique service root per test), a test publisher playing the
//! acquisition process and the GPS forwarder, under the default (sine) method and the
//! paper's. The restarted daemon resumes the exact state its journal holds: its first
//! estimate is the last one before the kill, bit for bit, its status counts the journal's
//! inputs, and the run goes on. (That it then ends where an uninterrupted run of the same
//! inputs ends, to the bit, is `live::tests` at the engine: between two processes the
//! interleaving of frames and fixes on arrival varies, and with it where the sine fit
//! refits, by about 1e-4 deg even without a restart.)
//!
//! The scene (helpers as in `live_daemon.rs`): a 8-sensor line (d = 1 m) with its axis n
//! at 30 deg from North, a ship passing 800 m to the right of n at 20 m/s, one 300 Hz
//! tone as a plane wave from the ship's direction, fixes at the bearings' times.

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use sonorient::base::geo::EnuFrame;
use sonorient::config::{Config, Method, Side};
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
    fn new(method: Method) -> Env {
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
        c.orientation.method = method;
        c.live.service_root = format!(
            "sonorient-test-restart-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        c.live.state_dir = dir.path().join("state");
        // Room for the whole pass: a daemon slowed by a busy machine catches up instead
        // of losing frames (lost frames restart the bearing chain and thin the run).
        c.live.frame_buffer = 2048;
        c.live.fix_buffer = 256;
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
            // About 10x real time (gentler than live_daemon.rs: the machine may be busy,
            // and the waits below are on the last fix, not on a count of them).
            std::thread::sleep(Duration::from_millis(100));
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

/// Journal lines with this tag.
fn journal_lines(env: &Env, tag: &str) -> u64 {
    let text = std::fs::read_to_string(env.journal()).unwrap_or_default();
    text.lines().filter(|l| l.starts_with(tag)).count() as u64
}

/// Seconds of the pass before the kill.
const KILL_S: usize = 60;

#[test]
fn a_killed_daemon_resumes_its_exact_state_under_either_method() {
    for method in [Method::Sine, Method::Paper] {
        let env = Env::new(method);
        let mut source;
        let last;
        {
            let mut daemon = Daemon::start(&env, &[]);
            let mut readout = Readout::open(&env, &daemon);
            source = Source::open(&env, 0);
            source.play(0, KILL_S);
            let last_fix_ns = T0 + (KILL_S as i64 - 1) * S + S / 2;
            readout.status_until(&daemon, "the first part", |s| s.last_fix_ns >= last_fix_ns);
            // The estimate that has seen the last fix, and nothing after it.
            final_orientation(&mut readout, &daemon, KILL_S as f64 - 0.5);
            std::thread::sleep(Duration::from_millis(300));
            readout.poll();
            last = readout
                .latest_orientation
                .expect("an estimate before the kill");
            daemon.kill9();
        }
        // What the status counts as the run's inputs: the paper's pairs, the sine fit's
        // bearings.
        let tag = match method {
            Method::Paper => "P ",
            Method::Sine => "B ",
        };
        let journaled = journal_lines(&env, tag);
        // 60 s of 1 s updates at one frequency: a bearing each (the paper: a pair per
        // lag of each).
        assert!(journaled >= 50, "{method:?}: {journaled}");
        if method == Method::Sine {
            assert!(
                journal_lines(&env, "R ") > 10,
                "{method:?}: refits journaled"
            );
        }
        let started_ns = now_ns();
        let mut daemon = Daemon::start(&env, &[]);
        let mut readout = Readout::open(&env, &daemon);
        let first = readout.status_until(&daemon, "a status", |s| s.timestamp_ns >= started_ns);
        assert_eq!(first.pairs, journaled, "{method:?}: {first:?}");
        // The continued run's first estimate: the last one before the kill, to the bit.
        let start = Instant::now();
        while readout.latest_orientation.is_none_or(|o| o.sequence != 1) {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "{method:?}: no continued estimate; log:\n{}",
                daemon.log()
            );
            readout.poll();
            std::thread::sleep(Duration::from_millis(20));
        }
        let resumed = readout.latest_orientation.unwrap();
        assert_eq!(
            resumed.orientation_deg.to_bits(),
            last.orientation_deg.to_bits(),
            "{method:?}: {} after the restart, {} before",
            resumed.orientation_deg,
            last.orientation_deg
        );
        assert_eq!(
            (
                resumed.lag_s.to_bits(),
                resumed.eta.to_bits(),
                resumed.pairs
            ),
            (last.lag_s.to_bits(), last.eta.to_bits(), last.pairs),
            "{method:?}"
        );
        // And the run goes on from there.
        source.play(KILL_S, PASS_S);
        let last_fix_ns = T0 + (PASS_S as i64 - 1) * S + S / 2;
        let end = readout.status_until(&daemon, "the rest", |s| s.last_fix_ns >= last_fix_ns);
        assert!(
            end.pairs > journaled + 30,
            "{method:?}: {journaled} -> {}",
            end.pairs
        );
        let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
        assert!(o.pairs > last.pairs, "{method:?}");
        // The plane-wave frames fit the paper's model; the sine fit models a travel time
        // and Doppler they lack (at 20 m/s the missing Doppler alone is 1.4 deg).
        let tolerance = match method {
            Method::Paper => 0.5,
            Method::Sine => 3.0,
        };
        assert!(
            angle_error_deg(o.orientation_deg, ALPHA_DEG) < tolerance,
            "{method:?}: {}",
            o.orientation_deg
        );
        daemon.signal("-TERM");
        assert!(daemon.wait(Duration::from_secs(10)).unwrap().success());
    }
}
