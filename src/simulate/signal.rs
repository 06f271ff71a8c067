//! Hydrophone signals of the simulated run (INTERFACE.md section 2): each tonal travels from
//! the ship to every sensor with that sensor's own travel time and 1/r spreading, plus
//! white noise. Far from the array this is the convention's plane wave: sensor m, at
//! m d n, is reached earlier than sensor 0 by m d xi / c with xi = cos(psi) n.e.
//!
//! Elevation: the array lies in a horizontal plane. Either the source is held at height
//! rho tan(psi) above it, rho being the source's horizontal range to subarray sensor 0, so
//! that the wave reaches sensor 0 at elevation psi wherever the source is (the slant range
//! to sensor 0 is rho / cos(psi), and the source moves at up to v / cos(psi)); or it sits
//! at a fixed height h above the plane, so the elevation falls with range.
//!
//! The ship's noise source sits at its lever arm from the route (the GPS antenna's):
//! forward along the route's heading and to starboard of it. Interferers are further
//! sources with their own routes and tonals; every source's samples add at each sensor.

use std::f64::consts::TAU;

use rand::rngs::Xoshiro256PlusPlus;
use rand::RngExt;
use rand_distr::StandardNormal;

use super::route::Route;

/// One tonal as the generator uses it.
#[derive(Clone)]
pub struct ToneSource {
    pub frequency_hz: f64,
    /// Amplitude at 1 km: sqrt(2) noise_rms 10^(snr/20), so that the tonal power A^2/2 over
    /// the noise power is the scenario's SNR.
    pub amplitude_at_1km: f64,
    /// Phase at emission GPS time 0 (start_utc): the tonal is A cos(2 pi f t_e + phase).
    pub phase_rad: f64,
}

/// How a source's height above the array's plane is set.
#[derive(Debug, Clone, Copy)]
pub enum Elevation {
    /// Held at elevation psi (radians) seen from sensor 0: height rho tan(psi).
    Constant(f64),
    /// A fixed height, metres.
    Height(f64),
}

/// One source as the generator moves it: the route of its reference point (the GPS
/// antenna for the ship), its lever arm and elevation model, and its tonals.
#[derive(Clone)]
pub struct Emitter {
    pub route: Route,
    /// [forward, starboard] metres from the route's point along its heading.
    pub offset_m: [f64; 2],
    pub elevation: Elevation,
    pub tones: Vec<ToneSource>,
}

/// The array geometry and propagation the generator needs.
pub struct Geometry {
    /// Array axis n = [sin alpha, cos alpha].
    pub axis: [f64; 2],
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

/// A source's path in three dimensions and the travel times to points on the array axis.
pub struct Propagation {
    emitter: Emitter,
    /// tan(psi) of a constant elevation (0 for a fixed height).
    tan_elevation: f64,
    axis: [f64; 2],
    sound_speed_mps: f64,
}

/// The ship's horizontal range is at least this, so the 1/r amplitude stays finite when a
/// route passes over sensor 0.
const MIN_RANGE_M: f64 = 1.0;
/// Fixed-point steps allowed for one emission time. The map contracts by the source speed
/// over c, at most 1/10 (checked by `simulate`), so ~15 steps reach 1e-10 s from 100 s.
const MAX_STEPS: usize = 40;

impl Propagation {
    pub fn new(emitter: Emitter, geometry: &Geometry) -> Self {
        let tan_elevation = match emitter.elevation {
            Elevation::Constant(psi) => psi.tan(),
            Elevation::Height(_) => 0.0,
        };
        Propagation {
            emitter,
            tan_elevation,
            axis: geometry.axis,
            sound_speed_mps: geometry.sound_speed_mps,
        }
    }

    /// The source [East, North, Up], metres from sensor 0, at GPS time `t_s`.
    pub fn source(&self, t_s: f64) -> [f64; 3] {
        let e = &self.emitter;
        let mut p = e.route.position(t_s);
        if e.offset_m != [0.0, 0.0] {
            if let Some(h) = e.route.heading(t_s) {
                // Starboard is the heading turned 90 degrees clockwise: [h_n, -h_e].
                p[0] += e.offset_m[0] * h[0] + e.offset_m[1] * h[1];
                p[1] += e.offset_m[0] * h[1] - e.offset_m[1] * h[0];
            }
        }
        let up = match e.elevation {
            // sqrt rather than hypot: 4x faster, and waypoints lie within 1000 km.
            Elevation::Constant(_) => (p[0] * p[0] + p[1] * p[1]).sqrt() * self.tan_elevation,
            Elevation::Height(h) => h,
        };
        [p[0], p[1], up]
    }

    /// Slant range, metres, from the source at GPS time `t_s` to the point `along_m`
    /// metres along n from sensor 0.
    pub fn range(&self, along_m: f64, t_s: f64) -> f64 {
        let p = self.source(t_s);
        let east = p[0] - along_m * self.axis[0];
        let north = p[1] - along_m * self.axis[1];
        (east * east + north * north + p[2] * p[2]).sqrt()
    }

    /// xi = n.p / |p| of the source at GPS time `t_s` seen from sensor 0 (0 right above
    /// it): the direction cosine of the arrival on the axis.
    pub fn bearing(&self, t_s: f64) -> f64 {
        let p = self.source(t_s);
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        if r > 0.0 {
            (self.axis[0] * p[0] + self.axis[1] * p[1]) / r
        } else {
            0.0
        }
    }

    /// Emission time t_e (GPS seconds from start_utc) of the wave reaching the point
    /// `along_m` along n at GPS time `arrival_s`: arrival = t_e + r(t_e) / c solved from
    /// `guess` by steps of g(t) = t + r(t) / c - arrival over the slope 1 + `range_rate` /
    /// c (`range_rate` an estimate of dr/dt near the solution; 0 gives the plain
    /// fixed-point iteration). Each step leaves at
    /// most |r' - range_rate| / (c - |range_rate|) of the error, below 0.25 for sources
    /// slower than c / 10 and ~1e-4 with the previous sample's rate.
    pub fn emission_time(&self, along_m: f64, arrival_s: f64, guess: f64, range_rate: f64) -> f64 {
        let c = self.sound_speed_mps;
        let slope = 1.0 + range_rate.clamp(-0.1 * c, 0.1 * c) / c;
        // The error left after a step is at most a quarter of the step: < 3e-11 s, i.e.
        // < 2e-7 rad at 1 kHz. The relative floor stops at f64 resolution.
        let tolerance = 1e-10f64.max(arrival_s.abs() * 1e-15);
        let mut t_e = guess;
        for _ in 0..MAX_STEPS {
            let next = t_e - (t_e + self.range(along_m, t_e) / c - arrival_s) / slope;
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
    /// The ship first (its travel times are the statistics), then the interferers.
    sources: Vec<Propagation>,
    noise_rms: f64,
    rng: Xoshiro256PlusPlus,
    /// Per-channel accumulator of one sample, f64 so that the sum of tonals rounds once.
    accumulator: Vec<f64>,
    solver: Solver,
    /// Per source, the solved (emission time, spreading) of every channel at the knots
    /// around the current sample.
    knots: Vec<Knots>,
    /// Samples between solved knots (`set_knot_samples`).
    knot_samples: usize,
}

/// The solved emission times and spreadings of every channel at two knots.
struct Knots {
    /// The sample of `left` (`right` is `knot_samples` later).
    s0: Option<u64>,
    left: Vec<(f64, f64)>,
    right: Vec<(f64, f64)>,
}

/// Solves each channel's emission time at one sample, exactly.
struct Solver {
    /// Per source, the previous solution's emission time and range at sensor 0, and the
    /// range rate, which speed up the next solutions.
    previous: Vec<Option<(f64, f64, f64)>>,
    sample_rate_hz: f64,
    clock_offset_s: f64,
    /// Position of each channel along n, metres from sensor 0 (negative before the
    /// subarray: the channels continue the line at spacing d).
    along_m: Vec<f64>,
    travel: TravelTime,
}

impl Solver {
    /// (emission time, 1000 / slant range) of every channel for `sample`, into `out`.
    fn solve(&mut self, prop: &Propagation, index: usize, sample: u64, out: &mut [(f64, f64)]) {
        let t_acquisition = sample as f64 / self.sample_rate_hz;
        // The acquisition clock runs clock_offset_s ahead of GPS time.
        let arrival = t_acquisition - self.clock_offset_s;
        let c = prop.sound_speed_mps;
        let (guess, rate) = match self.previous[index] {
            // The previous solution's range, and its rate.
            Some((_, r_prev, rate)) => (arrival - r_prev / c, rate),
            None => (arrival - prop.range(0.0, arrival) / c, 0.0),
        };
        let t_e0 = prop.emission_time(0.0, arrival, guess, rate);
        let r0 = prop.range(0.0, t_e0);
        let rate = match self.previous[index] {
            Some((t_prev, r_prev, _)) if t_e0 != t_prev => (r0 - r_prev) / (t_e0 - t_prev),
            _ => rate,
        };
        self.previous[index] = Some((t_e0, r0, rate));
        if index == 0 {
            let travel = arrival - t_e0;
            self.travel.sum_s += travel;
            self.travel.min_s = self.travel.min_s.min(travel);
            self.travel.max_s = self.travel.max_s.max(travel);
            self.travel.count += 1;
        }
        // The plane-wave delay starts each sensor's iteration close to its solution.
        let xi = prop.bearing(t_e0);
        for (o, &along) in out.iter_mut().zip(&self.along_m) {
            let t_e = prop.emission_time(along, arrival, t_e0 + along * xi / c, rate);
            *o = (t_e, 1000.0 / prop.range(along, t_e).max(MIN_RANGE_M));
        }
    }
}

impl SignalGenerator {
    /// `emitters`: the ship first, then the interferers.
    pub fn new(
        emitters: Vec<Emitter>,
        geometry: Geometry,
        sample_rate_hz: f64,
        clock_offset_s: f64,
        noise_rms: f64,
        rng: Xoshiro256PlusPlus,
    ) -> Self {
        let along_m = (0..geometry.channels)
            .map(|ch| (ch as f64 - geometry.first_channel as f64) * geometry.spacing_m)
            .collect();
        let channels = geometry.channels;
        SignalGenerator {
            knots: (0..emitters.len())
                .map(|_| Knots {
                    s0: None,
                    left: vec![(0.0, 0.0); channels],
                    right: vec![(0.0, 0.0); channels],
                })
                .collect(),
            solver: Solver {
                previous: vec![None; emitters.len()],
                sample_rate_hz,
                clock_offset_s,
                along_m,
                travel: TravelTime {
                    sum_s: 0.0,
                    min_s: f64::INFINITY,
                    max_s: f64::NEG_INFINITY,
                    count: 0,
                },
            },
            knot_samples: 1,
            sources: emitters
                .into_iter()
                .map(|e| Propagation::new(e, &geometry))
                .collect(),
            noise_rms,
            rng,
            accumulator: vec![0.0; channels],
        }
    }

    /// The ship's travel times to sensor 0 over the solved samples.
    pub fn travel(&self) -> &TravelTime {
        &self.solver.travel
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
        let every = self.knot_samples.max(1) as u64;
        for k in 0..samples {
            let sample = first_sample + k as u64;
            for a in self.accumulator.iter_mut() {
                let n: f64 = self.rng.sample(StandardNormal);
                *a = self.noise_rms * n;
            }
            for index in 0..self.sources.len() {
                let s0 = sample / every * every;
                let frac = (sample - s0) as f64 / every as f64;
                let knots = &mut self.knots[index];
                if knots.s0 != Some(s0) {
                    if every > 1 && knots.s0 == Some(s0.wrapping_sub(every)) {
                        std::mem::swap(&mut knots.left, &mut knots.right);
                    } else {
                        self.solver
                            .solve(&self.sources[index], index, s0, &mut knots.left);
                    }
                    if every > 1 {
                        self.solver.solve(
                            &self.sources[index],
                            index,
                            s0 + every,
                            &mut knots.right,
                        );
                    }
                    knots.s0 = Some(s0);
                }
                let prop = &self.sources[index];
                for (c, a) in self.accumulator.iter_mut().enumerate() {
                    let (t_e, spreading) = if every > 1 {
                        let (l, r) = (knots.left[c], knots.right[c]);
                        (l.0 + frac * (r.0 - l.0), l.1 + frac * (r.1 - l.1))
                    } else {
                        knots.left[c]
                    };
                    for tone in &prop.emitter.tones {
                        // Reduced to one cycle first, so that cos sees a small argument.
                        let cycles = tone.frequency_hz * t_e;
                        let phase = TAU * (cycles - cycles.floor()) + tone.phase_rad;
                        *a += tone.amplitude_at_1km * spreading * phase.cos();
                    }
                }
            }
            put(k, &self.accumulator);
        }
    }

    /// Solve the emission times exactly every `samples` samples and interpolate them
    /// (and the spreading) linearly between: for the evaluation's many runs. The error
    /// is t_e'' h^2 / 8 for knots h apart: with a ship at 7 m/s 300 m off (r'' = v^2 / r)
    /// and h = 8 ms, 1e-9 s (6e-6 rad at 1 kHz); at a waypoint's corner, where r' jumps,
    /// up to |dr'| h / (4 c) over one interval. 1 (the default) solves every sample.
    pub fn set_knot_samples(&mut self, samples: usize) {
        self.knot_samples = samples.max(1);
        for k in &mut self.knots {
            k.s0 = None;
        }
    }

    /// The largest speed, m/s, of any source (3-D, lever arm included) sampled every
    /// `step_s` over GPS times [`from_s`, `to_s`].
    pub fn max_source_speed(&self, from_s: f64, to_s: f64, step_s: f64) -> f64 {
        let mut fastest = 0.0f64;
        for prop in &self.sources {
            let mut t = from_s;
            let mut p = prop.source(t);
            while t < to_s {
                let q = prop.source(t + step_s);
                let d =
                    ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
                fastest = fastest.max(d / step_s);
                (t, p) = (t + step_s, q);
            }
        }
        fastest
    }
}
