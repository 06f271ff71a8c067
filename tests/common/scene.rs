//! Synthetic acoustic frames of a line of sensors: tones as a plane wave of a given
//! bearing, or from a moving point source with its travel time, plus uniform noise.
//!
//! Sensor m sits at m * spacing_m along the array axis n from sensor 0 (INTERFACE.md
//! section 1), frame channel m is sensor m, and a plane wave of bearing xi reaches
//! sensor m earlier by m d xi / c (section 2).

use std::f64::consts::TAU;

/// Deterministic uniform noise (xorshift64*: any decent generator will do).
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Noise {
        Noise(seed.max(1))
    }

    /// Uniform in [-1, 1).
    pub fn uniform(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let r = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((r >> 40) as f64 / (1u64 << 23) as f64 - 1.0) as f32
    }
}

/// Tones heard on a uniform line of `channels` sensors.
pub struct ToneField {
    pub sample_rate_hz: f64,
    pub channels: usize,
    pub spacing_m: f64,
    pub sound_speed_mps: f64,
    pub tones_hz: Vec<f64>,
    /// Amplitude of each tone.
    pub amplitude: f64,
    /// Noise uniform in [-noise, noise) on every sample.
    pub noise: f32,
}

impl ToneField {
    /// `samples` samples from sample `first` on (channel-major, as on the wire), the
    /// tones arriving as a plane wave of bearing `xi(t)`, t seconds from sample 0: no
    /// travel time and no Doppler (the paper's point-array model).
    pub fn plane_wave(
        &self,
        first: usize,
        samples: usize,
        xi: impl Fn(f64) -> f64,
        noise: &mut Noise,
    ) -> Vec<f32> {
        let mut data = vec![0f32; self.channels * samples];
        for s in 0..samples {
            let t = (first + s) as f64 / self.sample_rate_hz;
            let xi = xi(t);
            for m in 0..self.channels {
                let delay = m as f64 * self.spacing_m * xi / self.sound_speed_mps;
                let tones: f64 = self
                    .tones_hz
                    .iter()
                    .map(|f| (TAU * f * (t + delay)).cos())
                    .sum();
                data[m * samples + s] =
                    (self.amplitude * tones) as f32 + self.noise * noise.uniform();
            }
        }
        data
    }

    /// As `plane_wave`, but the tones come from a point source at `source(t)` (local
    /// East, North metres, in the array's plane) that emits them; each sensor, at
    /// m d n from sensor 0 at the origin, hears what left the source one travel time
    /// before, so the field carries the travel time, the Doppler shift and the
    /// curvature of the wavefront.
    pub fn point_source(
        &self,
        first: usize,
        samples: usize,
        n: (f64, f64),
        source: impl Fn(f64) -> (f64, f64),
        noise: &mut Noise,
    ) -> Vec<f32> {
        let c = self.sound_speed_mps;
        let mut data = vec![0f32; self.channels * samples];
        for s in 0..samples {
            let t = (first + s) as f64 / self.sample_rate_hz;
            for m in 0..self.channels {
                let (px, py) = (
                    m as f64 * self.spacing_m * n.0,
                    m as f64 * self.spacing_m * n.1,
                );
                let travel = |emitted: f64| {
                    let (x, y) = source(emitted);
                    (x - px).hypot(y - py) / c
                };
                // The travel time solves tau = |source(t - tau) - p| / c; each step
                // shrinks the error by speed / c (about 1e-2), three are plenty.
                let mut tau = travel(t);
                for _ in 0..3 {
                    tau = travel(t - tau);
                }
                let tones: f64 = self
                    .tones_hz
                    .iter()
                    .map(|f| (TAU * f * (t - tau)).cos())
                    .sum();
                data[m * samples + s] =
                    (self.amplitude * tones) as f32 + self.noise * noise.uniform();
            }
        }
        data
    }
}
