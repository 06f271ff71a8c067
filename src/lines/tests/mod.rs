//! Tests of the line stages against a plane-wave generator written here (sums of
//! sinusoids with each sensor's own delay, plus seeded Gaussian noise), hand-computed
//! window and averaging factors, and the fixed-frequency chain.

mod chain;
mod lofar;
mod scenario;
mod tracker;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use crate::base::frame::FrameView;
use crate::config::Config;

pub(super) const T0: i64 = 1_780_308_000_000_000_000;
pub(super) const FS: f64 = 4096.0;

/// A tonal heard as a plane wave: frequency `f0_hz + rate_hz_per_s * t` (t seconds from
/// the stream's start), from `start_s` to `stop_s`, amplitude `amplitude`, bearing `xi`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tonal {
    pub f0_hz: f64,
    pub rate_hz_per_s: f64,
    pub amplitude: f64,
    pub xi: f64,
    pub phase_rad: f64,
    pub start_s: f64,
    pub stop_s: f64,
}

impl Tonal {
    /// A steady tonal at `snr_db` per sensor in 1 Hz over white noise of `noise_rms` at
    /// `FS`: A^2 / 2 over the noise's 2 sigma^2 / fs per Hz.
    pub fn steady(f0_hz: f64, snr_db: f64, xi: f64, noise_rms: f64) -> Self {
        let snr = 10f64.powf(snr_db / 10.0);
        Tonal {
            f0_hz,
            rate_hz_per_s: 0.0,
            amplitude: 2.0 * noise_rms * (snr / FS).sqrt(),
            xi,
            phase_rad: 0.3 * f0_hz,
            start_s: f64::NEG_INFINITY,
            stop_s: f64::INFINITY,
        }
    }

    /// The frequency at `t` seconds.
    pub fn frequency_at(&self, t: f64) -> f64 {
        self.f0_hz + self.rate_hz_per_s * t
    }
}

/// The frames of a scene of `tonals` on the subarray of `config`, generated as they are
/// asked for: sensor m hears s(t + m d xi / c) (INTERFACE.md section 2: it is reached
/// earlier), s(t) = A cos(2 pi (f0 t + rate t^2 / 2) + phase), plus independent Gaussian
/// noise. The frames hold the subarray's channels only (`first_channel` as configured).
pub(super) struct Scene {
    pub config: Config,
    pub tonals: Vec<Tonal>,
    noise: Normal<f64>,
    /// One stream per sensor, so that the samples do not depend on the frames' lengths.
    rngs: Vec<rand::rngs::StdRng>,
    /// Samples per channel generated so far.
    pub next: u64,
    buffer: Vec<f32>,
}

impl Scene {
    pub fn new(config: &Config, tonals: &[Tonal], noise_rms: f64, seed: u64) -> Self {
        Scene {
            config: config.clone(),
            tonals: tonals.to_vec(),
            noise: Normal::new(0.0, noise_rms).expect("a noise level"),
            rngs: (0..config.array.sensors as u64)
                .map(|m| rand::rngs::StdRng::seed_from_u64(seed.wrapping_mul(1000).wrapping_add(m)))
                .collect(),
            next: 0,
            buffer: Vec::new(),
        }
    }

    /// The next `n` samples per channel as a frame, stamped continuously from `T0`.
    pub fn frame(&mut self, n: usize) -> FrameView<'_> {
        let a = &self.config.array;
        self.buffer.clear();
        for m in 0..a.sensors {
            let lead = m as f64 * a.spacing_m / a.sound_speed_mps;
            for k in 0..n {
                let t = (self.next + k as u64) as f64 / FS;
                let mut x = self.noise.sample(&mut self.rngs[m]);
                for tonal in &self.tonals {
                    let heard = t + lead * tonal.xi;
                    if heard < tonal.start_s || heard >= tonal.stop_s {
                        continue;
                    }
                    let cycles = tonal.f0_hz * heard + 0.5 * tonal.rate_hz_per_s * heard * heard;
                    x += tonal.amplitude * (std::f64::consts::TAU * cycles + tonal.phase_rad).cos();
                }
                self.buffer.push(x as f32);
            }
        }
        let start = self.next;
        self.next += n as u64;
        FrameView {
            timestamp_ns: T0 + crate::base::time::sample_time_ns(0, start, FS),
            sample_rate_hz: FS,
            channels: a.channels,
            first_channel: a.first_channel,
            samples_per_channel: n,
            samples: &self.buffer,
        }
    }
}

/// The default config on 26 channels with the subarray from channel 2, and "auto".
pub(super) fn auto_config() -> Config {
    let mut config = Config::default();
    config.array.channels = 26;
    config.array.first_channel = 2;
    config.bearing.frequencies_hz = crate::config::Frequencies::Auto;
    config
}

/// Seconds from `T0` of a UTC ns time.
pub(super) fn seconds(time_ns: i64) -> f64 {
    (time_ns - T0) as f64 * 1e-9
}
