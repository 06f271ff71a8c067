//! The live daemon end to end: the real `sonorient run` binary, real iceoryx2 services
//! (a unique service root per test), a test publisher written here with iceoryx2 playing
//! the acquisition process and the GPS forwarder, and in-test subscribers reading the
//! daemon's orientation and status.
//!
//! The scene: a 8-sensor line (d = 1 m) with its axis n at 30 deg from North, a ship
//! passing 800 m to the right of n at 20 m/s from 1200 m behind to 1200 m ahead along n,
//! one 300 Hz tone, fixes at the bearings' times. Under the default (sine) method the tone
//! comes from the ship as a point source (travel time, Doppler), as at sea; the paper
//! method's variant hears it as a plane wave from the ship's direction (no propagation
//! delay, so the true lag is 0 and eta 1), the paper's model, which the sine method
//! rightly does not fit (at 20 m/s the missing Doppler alone is 1.4 deg).

use crate::common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

use sonorient::base::geo::EnuFrame;
use sonorient::config::{Config, Method, Side};

use common::{angle_error_deg, ChildGuard, Noise, ToneField};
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

/// A test's world: config file, state dir, service root.
struct Env {
    dir: tempfile::TempDir,
    config: Config,
    config_path: PathBuf,
}

impl Env {
    /// The scene's config under `method`.
    fn new(method: Method) -> Env {
        let dir = common::scratch();
        let mut c = Config::default();
        c.array.channels = CHANNELS;
        c.array.first_channel = 0;
        c.array.sensors = CHANNELS;
        c.array.spacing_m = 1.0;
        c.bearing.frequencies_hz = vec![F_HZ].into();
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
        c.orientation.method = method;
        if method == Method::Sine {
            // The sine lag is continuous: the true 0 inside the range, not on its edge.
            c.orientation.lag_min_updates = -1;
        } else {
            // The plane wave has no centre to be measured from: the paper's point array.
            c.orientation.bearings_from_subarray_centre = false;
        }
        common::isolate(&mut c, dir.path(), "daemon");
        let config_path = common::write_config(dir.path(), &c);
        Env {
            dir,
            config: c,
            config_path,
        }
    }

    /// The journal holds every input the status counts: exactly the paper's pairs; the
    /// sine fit's bearings and up to two a frequency that the track does not reach yet
    /// (journaled as taken, counted once they enter the fit).
    fn assert_journal_holds(&self, status_pairs: u64) {
        let journaled = self.journal_records() as u64;
        let ahead = match self.config.orientation.method {
            Method::Paper => 0,
            Method::Sine => 2 * self.config.bearing.frequencies_hz.len() as u64,
        };
        assert!(
            (status_pairs..=status_pairs + ahead).contains(&journaled),
            "{journaled} journaled, {status_pairs} in the status"
        );
    }

    fn journal(&self) -> PathBuf {
        self.config.live.state_dir.join("pairs.journal")
    }

    /// The journal's records of the estimate's inputs, which the status counts as
    /// `pairs`: the paper's pairs ("P"), the sine fit's bearings ("B").
    fn journal_records(&self) -> usize {
        let text = std::fs::read_to_string(self.journal()).unwrap_or_default();
        let input = match self.config.orientation.method {
            Method::Paper => "P ",
            Method::Sine => "B ",
        };
        text.lines().filter(|l| l.starts_with(input)).count()
    }

    fn service(&self, leaf: &str) -> ServiceName {
        ServiceName::new(&self.config.live.service(leaf)).unwrap()
    }
}

/// `sonorient run` on the test's config (killed on drop).
fn start_daemon(env: &Env, extra: &[&str]) -> ChildGuard {
    let config = env.config_path.to_str().expect("a UTF-8 path");
    let mut args = vec!["run", "--config", config];
    args.extend_from_slice(extra);
    let daemon = ChildGuard::spawn_logged(env.dir.path(), "daemon", &args);
    // The daemon creates the input services with its buffers for bursts; a source that
    // came first would create them with iceoryx2's defaults (2 frames), and a loaded
    // machine then loses frames (seen: 53 sequence gaps in 20 s).
    daemon.wait_for_event("ingest_ready");
    daemon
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
    fn open(env: &Env, daemon: &ChildGuard) -> Readout {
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
        daemon: &ChildGuard,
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
    field: ToneField,
    /// The paper's plane wave, or the point source with its travel time.
    plane_wave: bool,
    noise: Noise,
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
            field: ToneField {
                sample_rate_hz: FS,
                channels: CHANNELS,
                spacing_m: env.config.array.spacing_m,
                sound_speed_mps: env.config.array.sound_speed_mps,
                tones_hz: vec![F_HZ],
                amplitude: 1.0,
                noise: 0.3,
            },
            plane_wave: env.config.orientation.method == Method::Paper,
            noise: Noise::new(0x9E37_79B9_7F4A_7C15),
            _node: node,
        }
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
        if self.plane_wave {
            self.field
                .plane_wave(first, FRAME, |t| xi_at(t, u, v), &mut self.noise)
        } else {
            self.field
                .point_source(first, FRAME, (u, v), |t| ship(t, u, v), &mut self.noise)
        }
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

/// Waits for an orientation that has seen the pass's last fix.
fn final_orientation(
    readout: &mut Readout,
    daemon: &ChildGuard,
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

/// A whole pass under `method`: the status at half time and at the end, and the last
/// estimate, after the checks that hold under any method.
fn a_pass(env: &Env) -> (SonorientStatus, SonorientStatus, SonorientOrientation) {
    let daemon = start_daemon(env, &[]);
    let mut readout = Readout::open(env, &daemon);
    let mut source = Source::open(env, 0);
    source.play(0, PASS_S / 2);
    let half = readout.status_until(&daemon, "pairs in the first half", |s| s.pairs > 50);
    source.play(PASS_S / 2, PASS_S);
    let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
    // Every frame in, and every bearing published (the latency is taken at publication).
    let end = readout.status_until(&daemon, "all frames", |s| {
        s.frames == (PASS_S * FS as usize / FRAME) as u64 && s.latency_bearings == s.bearings
    });
    assert!(end.pairs > half.pairs, "{} then {}", half.pairs, end.pairs);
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
    assert_eq!(o.frequencies, 1);
    env.assert_journal_holds(end.pairs);
    (half, end, o)
}

#[test]
fn a_pass_gives_the_true_orientation_and_pairs_grow() {
    // The default method on the point source: travel time (0.54 s at the closest point
    // of approach) and Doppler are in the frames, and the sine fit models both, so the
    // lag it finds is the clock offset, 0 here.
    let env = Env::new(Method::Sine);
    let (_, end, o) = a_pass(&env);
    // The sine fit's inputs are its bearings: one a second, all in the fit by the end
    // (the track reaches the last once the last fix is in).
    assert!(
        end.pairs <= PASS_S as u64 && end.pairs + 2 >= PASS_S as u64,
        "{end:?}"
    );
    let err = angle_error_deg(o.orientation_deg, ALPHA_DEG);
    let lag = o.per_frequency[0].lag_s;
    eprintln!(
        "sine pass: {} deg (error {err:.4}), lag {lag:.3} s, eta {:.5}, 95% {}..{}",
        o.orientation_deg, o.eta, o.ci95_lo_deg, o.ci95_hi_deg
    );
    // Measured (two runs): error 0.0073 and 0.0049 deg, lag 0.002 and 0.004 s, eta
    // 1.00015 and 1.00017, the 95% interval 0.093 deg wide about the truth; the bounds
    // below are about 3x those.
    assert!(
        err < 0.02,
        "orientation {} deg, truth {ALPHA_DEG}",
        o.orientation_deg
    );
    assert!(
        o.ci95_lo_deg < ALPHA_DEG && ALPHA_DEG < o.ci95_hi_deg,
        "95% interval {}..{} deg",
        o.ci95_lo_deg,
        o.ci95_hi_deg
    );
    assert!(o.ci95_hi_deg - o.ci95_lo_deg < 0.3, "{o:?}");
    // A sound estimate carries no warning bits on the wire (INTERFACE.md section 6), and
    // a pass past the broadside has determined the lag (the progress bit 1).
    assert_eq!(o.warnings, 0, "{o:?}");
    assert_eq!(
        o.progress & sonorient::orientation::progress::LAG_DETERMINED_BIT,
        sonorient::orientation::progress::LAG_DETERMINED_BIT,
        "{o:?}"
    );
    assert!(lag.abs() < 0.015, "lag {lag}");
    assert!((o.eta - 1.0).abs() <= 0.0005, "eta {}", o.eta);
}

#[test]
fn a_plane_wave_pass_gives_the_paper_method_the_truth_at_lag_0() {
    // Paper-specific: the plane wave without travel time is the paper's model, on which
    // its whole-update lag is exactly 0.
    let env = Env::new(Method::Paper);
    let (_, end, o) = a_pass(&env);
    // 120 fixes, lags 0..2: at most 3 pairs each, fewer at the end of the pass.
    assert!(
        end.pairs <= 3 * PASS_S as u64 && end.pairs >= 3 * PASS_S as u64 - 10,
        "{end:?}"
    );
    let err = angle_error_deg(o.orientation_deg, ALPHA_DEG);
    assert!(
        err < 0.5,
        "orientation {} deg, truth {ALPHA_DEG}",
        o.orientation_deg
    );
    assert!(
        o.per_frequency[0].lag_s.abs() < 1e-9,
        "lag {}",
        o.per_frequency[0].lag_s
    );
    assert!((o.eta - 1.0).abs() <= 0.03, "eta {}", o.eta);
}

#[test]
fn malformed_frames_and_fixes_are_counted_by_reason_while_good_ones_flow() {
    let env = Env::new(Method::Sine);
    let daemon = start_daemon(&env, &[]);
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
    // Under sine the status counts the bearings in the fit: all but the last, which the
    // track does not reach yet (measured 39 of 40).
    assert!(s.pairs + 2 >= s.bearings && s.pairs <= s.bearings, "{s:?}");
    // Logged without flooding: one warning per reason (the run is shorter than 10 s).
    let log = daemon.log();
    assert_eq!(log.matches("reason=\"channels\"").count(), 1, "{log}");
}

#[test]
fn sigterm_stops_cleanly_with_exit_0_and_the_journal_kept() {
    let env = Env::new(Method::Sine);
    let mut daemon = start_daemon(&env, &[]);
    let mut readout = Readout::open(&env, &daemon);
    let mut source = Source::open(&env, 0);
    source.play(0, 20);
    let s = readout.status_until(&daemon, "pairs", |s| s.fixes == 20 && s.pairs > 0);
    daemon.signal("-TERM");
    let exit = daemon
        .wait_timeout(Duration::from_secs(10))
        .expect("the daemon stops");
    assert!(exit.success(), "{exit:?}: {}", daemon.log());
    // The last status says stopping and carries the final counts.
    readout.poll();
    let last = readout.latest_status.unwrap();
    assert_eq!(last.state, 1, "{last:?}");
    env.assert_journal_holds(last.pairs);
    assert!(last.pairs >= s.pairs && last.pairs > 0);
    assert!(daemon.log().contains("SIGTERM"), "{}", daemon.log());
}

#[test]
fn a_killed_daemon_continues_the_run_from_its_journal() {
    let env = Env::new(Method::Sine);
    let mut source;
    let before;
    {
        let mut daemon = start_daemon(&env, &[]);
        let mut readout = Readout::open(&env, &daemon);
        source = Source::open(&env, 0);
        source.play(0, 40);
        before = readout
            .status_until(&daemon, "the first part", |s| s.fixes == 40)
            .pairs;
        // The bearings in the fit after 40 s (one a second, the last few not yet reached).
        assert!(before >= 35, "{before}");
        daemon.kill();
    }
    let journaled = env.journal_records() as u64;
    // Pairs of the last fixes may have formed after the last status.
    assert!(journaled >= before, "{journaled} < {before}");
    let started_ns = now_ns();
    let mut daemon = start_daemon(&env, &[]);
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
    // The rest of the pass's bearings joined the fit (80 more, less the last few).
    assert!(
        end.pairs >= journaled + 75,
        "{} -> {}",
        journaled,
        end.pairs
    );
    let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
    // Measured under the default method: 0.004 and 0.006 deg off.
    assert!(
        angle_error_deg(o.orientation_deg, ALPHA_DEG) < 0.02,
        "{}",
        o.orientation_deg
    );
    // --reset starts afresh and keeps the old journal.
    daemon.signal("-TERM");
    assert!(daemon
        .wait_timeout(Duration::from_secs(10))
        .unwrap()
        .success());
    drop(readout);
    let started_ns = now_ns();
    let daemon = start_daemon(&env, &["--reset"]);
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
    let env = Env::new(Method::Sine);
    let daemon = start_daemon(&env, &[]);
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
    // The rest of the pass's bearings joined the fit (70 more, less the last few).
    assert!(end.pairs >= mid.pairs + 65, "{mid:?} -> {end:?}");
    let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
    // Measured under the default method: 0.03 and 0.024 deg off.
    assert!(
        angle_error_deg(o.orientation_deg, ALPHA_DEG) < 0.1,
        "{}",
        o.orientation_deg
    );
}

/// A daemon killed with SIGKILL mid-run resumes the exact state its journal holds, under
/// either method: its first estimate is the last one before the kill, bit for bit, its
/// status counts the journal's inputs, and the run goes on. (That it then ends where an
/// uninterrupted run of the same inputs ends, to the bit, is `live::tests` on the
/// pipeline: between two processes the interleaving of frames and fixes on arrival varies,
/// and with it where the sine fit refits, by about 1e-4 deg even without a restart.)
#[test]
fn a_killed_daemon_resumes_its_exact_state_under_either_method() {
    const KILL_S: usize = 60;
    for method in [Method::Sine, Method::Paper] {
        let env = Env::new(method);
        let mut source;
        let last;
        {
            let mut daemon = start_daemon(&env, &[]);
            let mut readout = Readout::open(&env, &daemon);
            source = Source::open(&env, 0);
            source.play(0, KILL_S);
            // The estimate that has seen the last fix, and nothing after it.
            final_orientation(&mut readout, &daemon, KILL_S as f64 - 0.5);
            std::thread::sleep(Duration::from_millis(300));
            readout.poll();
            last = readout
                .latest_orientation
                .expect("an estimate before the kill");
            daemon.kill();
        }
        let journaled = env.journal_records() as u64;
        // 60 s of 1 s updates at one frequency: a bearing each (the paper: a pair per lag
        // of each).
        assert!(journaled >= 50, "{method:?}: {journaled}");
        if method == Method::Sine {
            let text = std::fs::read_to_string(env.journal()).unwrap();
            let refits = text.lines().filter(|l| l.starts_with("R ")).count();
            assert!(refits > 10, "{method:?}: {refits} refits journaled");
        }
        let started_ns = now_ns();
        let mut daemon = start_daemon(&env, &[]);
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
            (
                resumed.orientation_deg.to_bits(),
                resumed.lag_s.to_bits(),
                resumed.eta.to_bits(),
                resumed.pairs
            ),
            (
                last.orientation_deg.to_bits(),
                last.lag_s.to_bits(),
                last.eta.to_bits(),
                last.pairs
            ),
            "{method:?}: {} after the restart, {} before",
            resumed.orientation_deg,
            last.orientation_deg
        );
        // And the run goes on from there.
        source.play(KILL_S, PASS_S);
        let o = final_orientation(&mut readout, &daemon, PASS_S as f64 - 0.5);
        assert!(o.pairs > last.pairs, "{method:?}");
        // The same bound as the uninterrupted passes above (sine 0.02 deg on the point
        // source, the paper's 0.5 deg on its plane wave).
        let tolerance = match method {
            Method::Paper => 0.5,
            Method::Sine => 0.02,
        };
        assert!(
            angle_error_deg(o.orientation_deg, ALPHA_DEG) < tolerance,
            "{method:?}: {}",
            o.orientation_deg
        );
        daemon.signal("-TERM");
        let exit = daemon.wait_timeout(Duration::from_secs(10));
        assert!(exit.is_some_and(|e| e.success()), "{method:?}: {exit:?}");
    }
}
