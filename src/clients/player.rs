//! `sonorient simulate --live`: plays a scenario as the acquisition process and the GPS
//! forwarder would deliver it, over `{root}/frames` and `{root}/gps` (INTERFACE.md section
//! 6), paced by the wall clock.
//!
//! The samples and fixes are those of the offline `simulate` (same generator, same seeds):
//! frame payloads equal frames.wav's samples, fixes equal track.nmea's. Frames are stamped
//! in acquisition time (`start_ns + i / fs`), fixes in GPS time; a fix goes out when the
//! acquisition clock passes its GPS time plus the clock offset, as a forwarder beside the
//! acquisition would deliver it. Sample index i is due at wall_start + (i / fs) / speed; a
//! frame is sent when its last sample is due (it exists only then).
//!
//! A scenario with ships of opportunity also sends their AIS messages, as a receiver
//! relays them: one UDP datagram per message (its sentences with their TAG blocks) to
//! `PlayOptions::ais_to`, when the acquisition clock passes its receive time.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;

use crate::base::time::sample_time_ns;
use crate::config::Config;
use crate::simulate::{Scenario, ScenarioRun, SimulateError, Truth};
use crate::wire::{SonorientFrameHeader, SonorientGpsFix, LAYOUT_VERSION};

/// The longest single sleep, so that SIGINT/SIGTERM are seen promptly.
const MAX_SLEEP: Duration = Duration::from_millis(100);

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayOptions {
    /// 1 = real time, 30 = thirty times faster; 0 = as fast as possible.
    pub speed: f64,
    /// Samples per channel in each frame (the last frame may be shorter).
    pub frame_samples: usize,
    /// Publish the fixes too (false: frames only, the fixes coming from a GPS forwarder).
    pub fixes: bool,
    /// Where the AIS datagrams of the scenario's `[[ais_ships]]` go (the daemon's
    /// `ais.udp_listen`); None: not sent.
    pub ais_to: Option<std::net::SocketAddr>,
    /// Samples between the generator's exactly solved emission times, linear between
    /// (`ScenarioRun::set_knot_samples`; 1 solves every sample).
    pub knot_samples: usize,
}

impl Default for PlayOptions {
    fn default() -> Self {
        PlayOptions {
            speed: 1.0,
            frame_samples: 1024,
            fixes: true,
            ais_to: None,
            knot_samples: 1,
        }
    }
}

/// What was played.
#[derive(Debug, Clone)]
pub struct PlayReport {
    pub frames: u64,
    pub fixes: u64,
    /// AIS datagrams sent (one per message).
    pub ais_messages: u64,
    pub samples_per_channel: u64,
    pub truth: Truth,
}

#[derive(Debug, thiserror::Error)]
pub enum PlayError {
    #[error(transparent)]
    Simulate(#[from] SimulateError),
    #[error("--{option}: {message}")]
    Option {
        option: &'static str,
        message: String,
    },
    #[error("iceoryx2 service {service}: cannot {action}: {message}")]
    Ipc {
        service: String,
        action: &'static str,
        message: String,
    },
    #[error("AIS to {address}: {source}")]
    Ais {
        address: std::net::SocketAddr,
        source: std::io::Error,
    },
    #[error("interrupted after {frames} frames and {fixes} fixes")]
    Interrupted { frames: u64, fixes: u64 },
    #[error("cannot write {path}: {source}")]
    WriteTruth {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Plays `scenario` for the array of `config`; see the module documentation.
pub fn play(
    config: &Config,
    scenario: &Scenario,
    options: &PlayOptions,
) -> Result<PlayReport, PlayError> {
    play_with_progress(config, scenario, options, &mut |_, _| {})
}

/// As [`play`], calling `progress(samples_done, samples_total)` (per channel) after every
/// frame sent.
pub fn play_with_progress(
    config: &Config,
    scenario: &Scenario,
    options: &PlayOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<PlayReport, PlayError> {
    if !(options.speed.is_finite() && options.speed >= 0.0) {
        return Err(PlayError::Option {
            option: "speed",
            message: format!("{} is not a speed factor >= 0", options.speed),
        });
    }
    if !(1..=1 << 24).contains(&options.frame_samples) {
        return Err(PlayError::Option {
            option: "frame-samples",
            message: format!("{} is not in 1..=16777216", options.frame_samples),
        });
    }
    let mut run = ScenarioRun::new(config, scenario)?;
    run.set_knot_samples(options.knot_samples);
    if run.turns() {
        return Err(PlayError::Option {
            option: "scenario",
            message: "array_turn is written to files only (simulate --out), not played live".into(),
        });
    }
    let header_channels = u32::try_from(run.channels).map_err(|_| PlayError::Option {
        option: "config",
        message: format!(
            "array.channels {} does not fit a frame header",
            run.channels
        ),
    })?;
    let live = &config.live;
    let ipc = |leaf: &str, action: &'static str| {
        let service = live.service(leaf);
        move |e: &dyn std::fmt::Display| PlayError::Ipc {
            service: service.clone(),
            action,
            message: e.to_string(),
        }
    };

    crate::live::publish::quiet_iceoryx2_logs();
    let node = NodeBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| ipc("", "create a node")(&e))?;
    let frames_name = service_name(live.service("frames"))?;
    let gps_name = service_name(live.service("gps"))?;
    // Types only: whoever creates a service sizes it (INTERFACE.md section 6).
    let frames_service = node
        .service_builder(&frames_name)
        .publish_subscribe::<[f32]>()
        .user_header::<SonorientFrameHeader>()
        .open_or_create()
        .map_err(|e| ipc("frames", "open or create")(&e))?;
    let frame_publisher = frames_service
        .publisher_builder()
        .initial_max_slice_len(run.channels * options.frame_samples)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| ipc("frames", "create a publisher")(&e))?;
    let frame_notifier = notifier(&node, &frames_name, &ipc("frames", "create a notifier"))?;
    let gps_service = node
        .service_builder(&gps_name)
        .publish_subscribe::<SonorientGpsFix>()
        .open_or_create()
        .map_err(|e| ipc("gps", "open or create")(&e))?;
    let gps_publisher = gps_service
        .publisher_builder()
        .create()
        .map_err(|e| ipc("gps", "create a publisher")(&e))?;
    let gps_notifier = notifier(&node, &gps_name, &ipc("gps", "create a notifier"))?;

    let fs = run.sample_rate_hz;
    let total = run.samples;
    let clock_offset_s = scenario.clock_offset_s;
    let start_ns = run.start_ns;
    let fixes: Vec<SonorientGpsFix> = run
        .fixes
        .iter()
        .map(|f| SonorientGpsFix::from(&f.fix))
        .collect();
    // Acquisition seconds (from sample 0) at which each fix is delivered.
    let fix_due_s = |f: &SonorientGpsFix| (f.timestamp_ns - start_ns) as f64 / 1e9 + clock_offset_s;

    // The AIS messages as a receiver relays them, each due at its receive time.
    let ais_messages = match options.ais_to {
        Some(_) => crate::simulate::traffic::ais_messages(&run.ais_positions, &run.ais_statics),
        None => Vec::new(),
    };
    let ais_socket = match options.ais_to {
        Some(address) if !ais_messages.is_empty() => {
            let bind: std::net::SocketAddr = match address {
                std::net::SocketAddr::V4(_) => ([0, 0, 0, 0], 0).into(),
                std::net::SocketAddr::V6(_) => (std::net::Ipv6Addr::UNSPECIFIED, 0).into(),
            };
            let socket = std::net::UdpSocket::bind(bind)
                .map_err(|source| PlayError::Ais { address, source })?;
            Some((socket, address))
        }
        _ => None,
    };
    let ais_due_s = |receive_ns: i64| (receive_ns - start_ns) as f64 / 1e9 + clock_offset_s;
    let mut next_ais = 0;
    let mut ais_sent = 0u64;
    let mut send_ais = |k: usize| -> Result<(), PlayError> {
        if let Some((socket, address)) = &ais_socket {
            let datagram = ais_messages[k].1.join("\r\n") + "\r\n";
            socket
                .send_to(datagram.as_bytes(), address)
                .map_err(|source| PlayError::Ais {
                    address: *address,
                    source,
                })?;
            ais_sent += 1;
        }
        Ok(())
    };

    let pacer = Pacer {
        node: &node,
        wall_start: Instant::now(),
        speed: options.speed,
    };
    let mut sent = Sent {
        frames: 0,
        fixes: 0,
    };
    let mut next_fix = 0;
    let mut done: u64 = 0;
    while done < total {
        let n = (total - done).min(options.frame_samples as u64) as usize;
        let mut sample = frame_publisher
            .loan_slice_uninit(run.channels * n)
            .map_err(|e| ipc("frames", "loan a frame")(&e))?;
        *sample.user_header_mut() = SonorientFrameHeader {
            layout_version: LAYOUT_VERSION,
            channels: header_channels,
            samples_per_channel: n as u32,
            flags: 0,
            sequence: sent.frames,
            timestamp_ns: sample_time_ns(start_ns, done, fs),
            sample_rate_hz: fs,
        };
        let written = run.fill_channel_major(done, sample.payload_mut());
        debug_assert_eq!(written, n);
        // SAFETY: the loan holds channels * n elements and fill_channel_major wrote every
        // index c * n + s for c < channels, s < n, i.e. all of them.
        let sample = unsafe { sample.assume_init() };

        let frame_end_s = (done + n as u64) as f64 / fs;
        while next_fix < fixes.len() && fix_due_s(&fixes[next_fix]) <= frame_end_s {
            if options.fixes {
                pacer.wait_until(fix_due_s(&fixes[next_fix]), &sent)?;
                send_fix(&gps_publisher, &gps_notifier, &fixes[next_fix], &ipc)?;
                sent.fixes += 1;
            }
            next_fix += 1;
        }
        while next_ais < ais_messages.len() && ais_due_s(ais_messages[next_ais].0) <= frame_end_s {
            pacer.wait_until(ais_due_s(ais_messages[next_ais].0), &sent)?;
            send_ais(next_ais)?;
            next_ais += 1;
        }
        pacer.wait_until(frame_end_s, &sent)?;
        sample
            .send()
            .map_err(|e| ipc("frames", "send a frame")(&e))?;
        frame_notifier
            .notify()
            .map_err(|e| ipc("frames", "notify")(&e))?;
        sent.frames += 1;
        done += n as u64;
        progress(done, total);
    }
    // The fix grid ends at the last sample, so none is left; this keeps any that would be.
    for fix in fixes[next_fix..].iter().filter(|_| options.fixes) {
        pacer.wait_until(fix_due_s(fix), &sent)?;
        send_fix(&gps_publisher, &gps_notifier, fix, &ipc)?;
        sent.fixes += 1;
    }
    // Messages received after the last sample: not heard with any frame, not sent.
    drop(send_ais);
    Ok(PlayReport {
        frames: sent.frames,
        fixes: sent.fixes,
        ais_messages: ais_sent,
        samples_per_channel: done,
        truth: run.truth(),
    })
}

/// Writes `truth.json` (as `simulate` does) into `dir`, created if missing.
pub fn write_truth(dir: &Path, truth: &Truth) -> Result<PathBuf, PlayError> {
    let path = dir.join("truth.json");
    let err = |source| PlayError::WriteTruth {
        path: path.clone(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(err)?;
    let json = serde_json::to_string_pretty(truth).map_err(|e| err(e.into()))?;
    std::fs::write(&path, json + "\n").map_err(err)?;
    Ok(path)
}

struct Sent {
    frames: u64,
    fixes: u64,
}

/// Sleeps until acquisition time `t_s` is due on the wall clock, watching for signals.
struct Pacer<'a> {
    node: &'a Node<ipc::Service>,
    wall_start: Instant,
    speed: f64,
}

impl Pacer<'_> {
    fn wait_until(&self, t_s: f64, sent: &Sent) -> Result<(), PlayError> {
        let interrupted = |_| PlayError::Interrupted {
            frames: sent.frames,
            fixes: sent.fixes,
        };
        if self.speed == 0.0 {
            // No pacing; still honour SIGINT/SIGTERM (iceoryx2 holds the handlers).
            return self.node.wait(Duration::ZERO).map_err(interrupted);
        }
        let due = self.wall_start + Duration::from_secs_f64((t_s / self.speed).max(0.0));
        loop {
            let now = Instant::now();
            if now >= due {
                return Ok(());
            }
            self.node
                .wait((due - now).min(MAX_SLEEP))
                .map_err(interrupted)?;
        }
    }
}

fn service_name(name: String) -> Result<ServiceName, PlayError> {
    ServiceName::new(&name).map_err(|e| PlayError::Ipc {
        service: name.clone(),
        action: "use the name",
        message: format!("{e:?}"),
    })
}

fn notifier<E: Fn(&dyn std::fmt::Display) -> PlayError>(
    node: &Node<ipc::Service>,
    name: &ServiceName,
    err: &E,
) -> Result<Notifier<ipc::Service>, PlayError> {
    node.service_builder(name)
        .event()
        .open_or_create()
        .map_err(|e| err(&e))?
        .notifier_builder()
        .create()
        .map_err(|e| err(&e))
}

fn send_fix<F, E>(
    publisher: &Publisher<ipc::Service, SonorientGpsFix, ()>,
    notifier: &Notifier<ipc::Service>,
    fix: &SonorientGpsFix,
    ipc: &F,
) -> Result<(), PlayError>
where
    F: Fn(&str, &'static str) -> E,
    E: Fn(&dyn std::fmt::Display) -> PlayError,
{
    publisher
        .send_copy(*fix)
        .map_err(|e| ipc("gps", "send a fix")(&e))?;
    notifier.notify().map_err(|e| ipc("gps", "notify")(&e))?;
    Ok(())
}
