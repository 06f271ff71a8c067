//! Hydrophone signals of the simulated run (INTERFACE.md section 2): each tonal travels from
//! the ship to every sensor with that sensor's own travel time and 1/r spreading, plus
//! white noise. Far from the array this is the convention's plane wave: sensor m, at
//! m d n, is reached earlier than sensor 0 by m d xi / c with xi = cos(psi) n.e.
//!
//! Elevation: the array lies in a horizontal plane and the source is held at height
//! rho tan(psi) above it, rho being the ship's horizontal range to subarray sensor 0, so
//! that the wave reaches sensor 0 at elevation psi wherever the ship is. Hence the slant
//! range to sensor 0 is rho / cos(psi), and the source moves at up to v / cos(psi). Or,
//! with a source height h (`Scenario::source_height_m`), the source is h above the plane
//! wherever the ship is, and every sensor sees it at its own elevation.

use std::f64::consts::TAU;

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
    /// Phase at emission GPS time 0 (start_utc): the tonal is A cos(2 pi f t_e + phase).
    pub phase_rad: f64,
}

/// The array geometry and propagation the generator needs.
pub struct Geometry {
    /// Array axis n = [sin alpha, cos alpha].
    pub axis: [f64; 2],
    /// Elevation psi of the arrival at sensor 0, radians.
    pub elevation_rad: f64,
    /// Or the source's fixed height above the array's plane, metres (psi is then 0).
    pub source_height_m: Option<f64>,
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

/// The ship's path in three dimensions and the travel times to points on the array axis.
pub struct Propagation {
    route: Route,
    axis: [f64; 2],
    tan_elevation: f64,
    cos_elevation: f64,
    source_height_m: Option<f64>,
    sound_speed_mps: f64,
}

/// The ship's horizontal range is at least this, so the 1/r amplitude stays finite when a
/// route passes over sensor 0.
const MIN_RANGE_M: f64 = 1.0;
/// Fixed-point steps allowed for one emission time. The map contracts by the source speed
/// over c, at most 1/10 (checked by `simulate`), so ~15 steps reach 1e-10 s from 100 s.
const MAX_STEPS: usize = 40;

impl Propagation {
    pub fn new(route: Route, geometry: &Geometry) -> Self {
        Propagation {
            route,
            axis: geometry.axis,
            tan_elevation: geometry.elevation_rad.tan(),
            cos_elevation: geometry.elevation_rad.cos(),
            source_height_m: geometry.source_height_m,
            sound_speed_mps: geometry.sound_speed_mps,
        }
    }

    /// Slant range, metres, from the ship at GPS time `t_s` to the point `along_m` metres
    /// along n from sensor 0.
    pub fn range(&self, along_m: f64, t_s: f64) -> f64 {
        let p = self.route.position(t_s);
        // sqrt rather than hypot: 4x faster, and waypoints lie within 1000 km.
        let height = match self.source_height_m {
            Some(h) => h,
            None => (p[0] * p[0] + p[1] * p[1]).sqrt() * self.tan_elevation,
        };
        let east = p[0] - along_m * self.axis[0];
        let north = p[1] - along_m * self.axis[1];
        (east * east + north * north + height * height).sqrt()
    }

    /// The elevation-scaled bearing xi = cos(psi) n.p / |p| of the ship at GPS time `t_s`
    /// seen from sensor 0 (0 right above it).
    pub fn bearing(&self, t_s: f64) -> f64 {
        let p = self.route.position(t_s);
        let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let cos_elevation = match self.source_height_m {
            Some(h) => rho / rho.hypot(h),
            None => self.cos_elevation,
        };
        if rho > 0.0 {
            cos_elevation * (self.axis[0] * p[0] + self.axis[1] * p[1]) / rho
        } else {
            0.0
        }
    }

    /// Emission time t_e (GPS seconds from start_utc) of the wave reaching the point
    /// `along_m` along n at GPS time `arrival_s`, solving arrival = t_e + r(t_e) / c by
    /// fixed-point iteration from `guess`.
    pub fn emission_time(&self, along_m: f64, arrival_s: f64, guess: f64) -> f64 {
        let c = self.sound_speed_mps;
        // The error left after a step is at most a tenth of the step: 1e-11 s, i.e.
        // < 1e-7 rad at 1 kHz. The relative floor stops at f64 resolution.
        let tolerance = 1e-10f64.max(arrival_s.abs() * 1e-15);
        let mut t_e = guess;
        for _ in 0..MAX_STEPS {
            let next = arrival_s - self.range(along_m, t_e) / c;
            let step = (next - t_e).abs();
            t_e = next;
            if step <= tolerance {
                break;
            }
        }
        t_e
    }
}

/// Generates interleaved blocks of samples; built once, allocation-free per block.
pub struct SignalGenerator {
    propagation: Propagation,
    tones: Vec<ToneSource>,
    sample_rate_hz: f64,
    clock_offset_s: f64,
    noise_rms: f64,
    rng: Xoshiro256PlusPlus,
    /// Position of each channel along n, metres from sensor 0 (negative before the
    /// subarray: the channels continue the line at spacing d).
    along_m: Vec<f64>,
    /// Per-channel accumulator of one sample, f64 so that the sum of tonals rounds once.
    accumulator: Vec<f64>,
    pub travel: TravelTime,
}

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
        let along_m = (0..geometry.channels)
            .map(|ch| (ch as f64 - geometry.first_channel as f64) * geometry.spacing_m)
            .collect();
        SignalGenerator {
            propagation: Propagation::new(route, &geometry),
            tones,
            sample_rate_hz,
            clock_offset_s,
            noise_rms,
            rng,
            along_m,
            accumulator: vec![0.0; geometry.channels],
            travel: TravelTime {
                sum_s: 0.0,
                min_s: f64::INFINITY,
                max_s: f64::NEG_INFINITY,
                count: 0,
            },
        }
    }

    /// Fills `out` (interleaved, `out.len() / channels` samples) with the samples from
    /// sample number `first_sample` on.
    pub fn fill(&mut self, first_sample: u64, out: &mut [f32]) {
        let channels = self.accumulator.len();
        let mut frames = out.chunks_exact_mut(channels);
        let n = frames.len();
        self.generate(first_sample, n, |_, sample| {
            if let Some(frame) = frames.next() {
                for (o, a) in frame.iter_mut().zip(sample) {
                    *o = *a as f32;
                }
            }
        });
    }

    /// Fills `out` channel-major (sample s of channel c at c * n + s, n = `out.len() /
    /// channels`) with the same samples `fill` gives from `first_sample` on, writing each
    /// element once; returns n. Every element is written when `out.len()` is a multiple of
    /// the channel count (the caller's loan is sized so).
    pub fn fill_channel_major(
        &mut self,
        first_sample: u64,
        out: &mut [std::mem::MaybeUninit<f32>],
    ) -> usize {
        let channels = self.accumulator.len();
        let n = out.len() / channels;
        self.generate(first_sample, n, |k, sample| {
            for (c, a) in sample.iter().enumerate() {
                out[c * n + k].write(*a as f32);
            }
        });
        n
    }

    /// Computes `samples` samples from `first_sample` on, handing each sample's channels
    /// (f64, before the one rounding to f32) to `put` in order.
    fn generate(&mut self, first_sample: u64, samples: usize, mut put: impl FnMut(usize, &[f64])) {
        let prop = &self.propagation;
        let c = prop.sound_speed_mps;
        for k in 0..samples {
            let t_acquisition = (first_sample + k as u64) as f64 / self.sample_rate_hz;
            // The acquisition clock runs clock_offset_s ahead of GPS time.
            let arrival = t_acquisition - self.clock_offset_s;
            let t_e0 = prop.emission_time(0.0, arrival, arrival - prop.range(0.0, arrival) / c);
            let travel = arrival - t_e0;
            self.travel.sum_s += travel;
            self.travel.min_s = self.travel.min_s.min(travel);
            self.travel.max_s = self.travel.max_s.max(travel);
            self.travel.count += 1;
            // The plane-wave delay starts each sensor's iteration close to its solution.
            let xi = prop.bearing(t_e0);

            for (a, &along) in self.accumulator.iter_mut().zip(&self.along_m) {
                let t_e = prop.emission_time(along, arrival, t_e0 + along * xi / c);
                let spreading = 1000.0 / prop.range(along, t_e).max(MIN_RANGE_M);
                let n: f64 = self.rng.sample(StandardNormal);
                *a = self.noise_rms * n;
                for tone in &self.tones {
                    // Reduced to one cycle first, so that cos sees a small argument.
                    let cycles = tone.frequency_hz * t_e;
                    let phase = TAU * (cycles - cycles.floor()) + tone.phase_rad;
                    *a += tone.amplitude_at_1km * spreading * phase.cos();
                }
            }
            put(k, &self.accumulator);
        }
    }
}
