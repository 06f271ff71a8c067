//! Hydrophone signals of the simulated run (CONVENTIONS section 2): each tonal reaches the
//! array as a plane wave from the ship's position at its emission time, plus white noise.

use std::f64::consts::TAU;

use num_complex::Complex64;
use rand::rngs::Xoshiro256PlusPlus;
use rand::RngExt;
use rand_distr::StandardNormal;

use super::route::Route;

/// One tonal as the generator uses it.
pub struct ToneSource {
    pub frequency_hz: f64,
    /// Amplitude at 1 km: sqrt(2) noise_rms 10^(snr/20), so that the tonal power A^2/2 over
    /// the noise power is the scenario's SNR.
    pub amplitude_at_1km: f64,
    pub phase_rad: f64,
}

/// The array geometry and propagation the generator needs.
pub struct Geometry {
    /// Array axis n = [sin alpha, cos alpha].
    pub axis: [f64; 2],
    /// cos(psi): the measured bearing is cos(psi) times the horizontal one.
    pub cos_elevation: f64,
    pub spacing_m: f64,
    pub sound_speed_mps: f64,
    pub channels: usize,
    pub first_channel: usize,
}

/// Travel-time statistics over the generated samples.
#[derive(Debug, Clone, Copy)]
pub struct TravelTime {
    pub sum_s: f64,
    pub min_s: f64,
    pub max_s: f64,
    pub count: u64,
}

/// Generates interleaved blocks of samples; built once, allocation-free per block.
pub struct SignalGenerator {
    route: Route,
    geometry: Geometry,
    tones: Vec<ToneSource>,
    sample_rate_hz: f64,
    clock_offset_s: f64,
    noise_rms: f64,
    rng: Xoshiro256PlusPlus,
    /// Per-channel accumulator of one sample, f64 so that the sum of tonals rounds once.
    accumulator: Vec<f64>,
    pub travel: TravelTime,
}

/// The ship's horizontal range is at least this, so the 1/r amplitude stays finite when a
/// route passes over sensor 0.
const MIN_RANGE_M: f64 = 1.0;

impl SignalGenerator {
    pub fn new(
        route: Route,
        geometry: Geometry,
        tones: Vec<ToneSource>,
        sample_rate_hz: f64,
        clock_offset_s: f64,
        noise_rms: f64,
        rng: Xoshiro256PlusPlus,
    ) -> Self {
        let accumulator = vec![0.0; geometry.channels];
        SignalGenerator {
            route,
            geometry,
            tones,
            sample_rate_hz,
            clock_offset_s,
            noise_rms,
            rng,
            accumulator,
            travel: TravelTime {
                sum_s: 0.0,
                min_s: f64::INFINITY,
                max_s: f64::NEG_INFINITY,
                count: 0,
            },
        }
    }

    /// Emission time t_e (GPS seconds from start_utc) of the wave reaching sensor 0 at GPS
    /// time `true_t`, solving true_t = t_e + rho(t_e)/c by fixed-point iteration. The map's
    /// slope is the radial speed over c (< 100/1000 for any valid scenario, 7/1480 by
    /// default), so each step divides the error by at least 10 (by ~200 by default): from a
    /// start error of ~3 ms, three steps leave < 1 ns at ship speeds, i.e. < 1e-5 rad of
    /// phase at 702 Hz.
    pub fn emission_time(&self, true_t: f64) -> f64 {
        let c = self.geometry.sound_speed_mps;
        let range = |t: f64| {
            let p = self.route.position(t);
            p[0].hypot(p[1])
        };
        let mut t_e = true_t - range(true_t) / c;
        for _ in 0..3 {
            t_e = true_t - range(t_e) / c;
        }
        t_e
    }

    /// Fills `out` (interleaved, `out.len() / channels` samples) with the samples from
    /// sample number `first_sample` on.
    pub fn fill(&mut self, first_sample: u64, out: &mut [f32]) {
        let channels = self.geometry.channels;
        let g = &self.geometry;
        // Sensor position of channel 0 along n, in spacings (negative before the subarray).
        let m_first = -(g.first_channel as f64);
        let delay_per_xi = g.spacing_m / g.sound_speed_mps;
        for (k, frame) in out.chunks_exact_mut(channels).enumerate() {
            let t_acquisition = (first_sample + k as u64) as f64 / self.sample_rate_hz;
            let true_t = t_acquisition - self.clock_offset_s;
            let t_e = self.emission_time(true_t);
            let travel = true_t - t_e;
            self.travel.sum_s += travel;
            self.travel.min_s = self.travel.min_s.min(travel);
            self.travel.max_s = self.travel.max_s.max(travel);
            self.travel.count += 1;

            let p = self.route.position(t_e);
            let rho = p[0].hypot(p[1]).max(MIN_RANGE_M);
            let xi_h = (g.axis[0] * p[0] + g.axis[1] * p[1]) / rho;
            let xi = g.cos_elevation * xi_h;
            let spreading = 1000.0 / rho;

            for a in self.accumulator.iter_mut() {
                let n: f64 = self.rng.sample(StandardNormal);
                *a = self.noise_rms * n;
            }
            for tone in &self.tones {
                // Phase at sensor 0 reduced to one cycle first, so that sin/cos see a
                // small argument; sensor m leads by 2 pi f m d xi / c.
                let cycles = tone.frequency_hz * t_e;
                let base = TAU * (cycles - cycles.floor()) + tone.phase_rad;
                let step = TAU * tone.frequency_hz * delay_per_xi * xi;
                // Phasor recurrence across channels: one complex product per channel.
                let mut z = Complex64::from_polar(tone.amplitude_at_1km * spreading, base + m_first * step);
                let w = Complex64::from_polar(1.0, step);
                for a in self.accumulator.iter_mut() {
                    *a += z.re;
                    z *= w;
                }
            }
            for (o, a) in frame.iter_mut().zip(&self.accumulator) {
                *o = *a as f32;
            }
        }
    }
}
