//! A scenario ready to generate, shared by the offline writer (`simulate`) and the live
//! player (`crate::clients::player`): the signal generator, the GPS fixes in time order and
//! the truth, built once from the same seeds so that both give identical numbers.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use super::route::Route;
use super::signal::{Elevation, Emitter, Geometry, SignalGenerator, ToneSource};
use super::traffic::{plan_reports, PlannedPosition, PlannedStatic};
use super::{Scenario, SimulateError, Tonal, Truth, SIMULATED_HDOP};
use crate::base::fix::Fix;
use crate::base::geo::EnuFrame;
use crate::config::Config;

/// One fix of the ship's track with the motion the RMC sentence carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrackFix {
    pub fix: Fix,
    /// Speed over ground, m/s.
    pub speed_mps: f64,
    /// Course over ground, degrees clockwise from North; none while stopped.
    pub course_deg: Option<f64>,
}

/// The generator, the fixes and what the truth needs.
pub(crate) struct ScenarioRun {
    pub(super) generator: SignalGenerator,
    /// `array_turn`: the sample it starts at and the generator of the turned array.
    turned: Option<(u64, SignalGenerator)>,
    /// In time order (the fix grid is increasing).
    pub fixes: Vec<TrackFix>,
    /// Acquisition-clock UTC ns of sample 0.
    pub start_ns: i64,
    /// Samples per channel.
    pub samples: u64,
    pub channels: usize,
    pub sample_rate_hz: f64,
    tonal_phases_rad: Vec<f64>,
    interferer_phases_rad: Vec<Vec<f64>>,
    ais_ship_phases_rad: Vec<Vec<f64>>,
    /// The AIS ships' reports, in receive order.
    pub ais_positions: Vec<PlannedPosition>,
    pub ais_statics: Vec<PlannedStatic>,
    scenario: Scenario,
}

impl ScenarioRun {
    /// Validates `config` and `scenario` and sets up the generator and the fixes.
    pub fn new(config: &Config, scenario: &Scenario) -> Result<ScenarioRun, SimulateError> {
        config.validate("(simulate)")?;
        scenario.validate("(simulate)")?;
        let array = &config.array;
        // A source held at elevation psi moves at up to v / cos(psi); at a tenth of c the
        // emission-time iteration still converges fast. (The lever arm is checked below.)
        let tilt = match scenario.source_height_m {
            Some(_) => 1.0,
            None => scenario.elevation_deg.to_radians().cos(),
        };
        let source_speed = scenario.ship.speed_mps / tilt;
        if source_speed > 0.1 * array.sound_speed_mps {
            return Err(SimulateError::Unsupported {
                key: "ship.speed_mps".into(),
                message: format!(
                    "{} m/s at elevation {} deg moves the source at {source_speed:.1} m/s, \
                     more than a tenth of the sound speed {} m/s",
                    scenario.ship.speed_mps, scenario.elevation_deg, array.sound_speed_mps
                ),
            });
        }
        // Validated above: start_ns parses.
        let start_ns = scenario.start_ns().unwrap_or_default();

        // Independent streams per purpose, so that e.g. the fix count does not change the
        // noise.
        let mut phase_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed);
        let noise_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed.wrapping_add(1));
        let gps_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed.wrapping_add(2));

        // The ship's phases are drawn first, so that interferers leave them as they were.
        let mut tones = |tonals: &[Tonal]| -> Vec<ToneSource> {
            tonals
                .iter()
                .map(|t| ToneSource {
                    frequency_hz: t.frequency_hz,
                    amplitude_at_1km: std::f64::consts::SQRT_2
                        * scenario.noise_rms
                        * 10f64.powf(t.snr_db_at_1km / 20.0),
                    phase_rad: phase_rng.random_range(0.0..std::f64::consts::TAU),
                })
                .collect()
        };
        let ship_tones = tones(&scenario.tonals);
        let tonal_phases_rad = ship_tones.iter().map(|t| t.phase_rad).collect();
        let elevation = |psi_deg: f64, height: Option<f64>| match height {
            Some(h) => Elevation::Height(h),
            None => Elevation::Constant(psi_deg.to_radians()),
        };
        let mut emitters = vec![Emitter {
            route: Route::new(&scenario.ship.route_m, scenario.ship.speed_mps),
            offset_m: scenario.ship.source_offset_m,
            elevation: elevation(scenario.elevation_deg, scenario.source_height_m),
            tones: ship_tones,
        }];
        let mut interferer_phases_rad = Vec::with_capacity(scenario.interferers.len());
        for f in &scenario.interferers {
            let tones = tones(&f.tonals);
            interferer_phases_rad.push(tones.iter().map(|t| t.phase_rad).collect());
            emitters.push(Emitter {
                route: Route::new(&f.route_m, f.speed_mps),
                offset_m: [0.0, 0.0],
                elevation: elevation(f.elevation_deg, f.source_height_m),
                tones,
            });
        }
        let mut ais_ship_phases_rad = Vec::with_capacity(scenario.ais_ships.len());
        for f in &scenario.ais_ships {
            let tones = tones(&f.tonals);
            ais_ship_phases_rad.push(tones.iter().map(|t| t.phase_rad).collect());
            emitters.push(Emitter {
                route: Route::new(&f.route_m, f.speed_mps),
                offset_m: f.source_offset_m(),
                elevation: elevation(f.elevation_deg, f.source_height_m),
                tones,
            });
        }
        let alpha = scenario.orientation_deg.to_radians();
        let geometry = Geometry {
            axis: [alpha.sin(), alpha.cos()],
            spacing_m: array.spacing_m,
            sound_speed_mps: array.sound_speed_mps,
            channels: array.channels,
            first_channel: array.first_channel,
        };
        let turned = scenario.array_turn.as_ref().map(|turn| {
            let a = turn.orientation_deg.to_radians();
            let geometry = Geometry {
                axis: [a.sin(), a.cos()],
                ..geometry
            };
            // Its own noise stream: the samples after the turn are new ones anyway.
            let noise = Xoshiro256PlusPlus::seed_from_u64(scenario.seed.wrapping_add(4));
            let generator = SignalGenerator::new(
                emitters.clone(),
                geometry,
                scenario.sample_rate_hz,
                scenario.clock_offset_s,
                scenario.noise_rms,
                noise,
            );
            (
                (turn.at_s * scenario.sample_rate_hz).round() as u64,
                generator,
            )
        });
        let generator = SignalGenerator::new(
            emitters,
            geometry,
            scenario.sample_rate_hz,
            scenario.clock_offset_s,
            scenario.noise_rms,
            noise_rng,
        );
        let samples = scenario.samples();
        // Every source (a constant elevation lifts it with range, a lever arm swings it
        // through turns) must stay below a tenth of c, where the emission-time iteration
        // converges fast; sampled over the recording's emission times.
        let c = array.sound_speed_mps;
        let last_s = samples as f64 / scenario.sample_rate_hz - scenario.clock_offset_s;
        let first_s = -scenario.clock_offset_s - 1.0e6 / c;
        let step = ((last_s - first_s) / 1.0e6).max(0.05);
        let source_speed = generator.max_source_speed(first_s, last_s, step);
        if source_speed > 0.1 * c {
            return Err(SimulateError::Unsupported {
                key: "ship.speed_mps".into(),
                message: format!(
                    "a source moves at {source_speed:.1} m/s (its speed, elevation model and \
                     lever arm), more than a tenth of the sound speed {c} m/s"
                ),
            });
        }
        let route = Route::new(&scenario.ship.route_m, scenario.ship.speed_mps);
        let fixes = track_fixes(config, scenario, &route, start_ns, samples, gps_rng);
        // A stream of its own, so that AIS ships leave the ship's fixes as they were.
        let mut ais_rng = Xoshiro256PlusPlus::seed_from_u64(scenario.seed.wrapping_add(3));
        let frame = EnuFrame::new(array.latitude_deg, array.longitude_deg, 0.0);
        let span_s = (
            -scenario.clock_offset_s,
            samples.saturating_sub(1) as f64 / scenario.sample_rate_hz - scenario.clock_offset_s,
        );
        let (ais_positions, ais_statics) =
            plan_reports(&scenario.ais_ships, &frame, start_ns, span_s, &mut ais_rng);
        Ok(ScenarioRun {
            generator,
            turned,
            fixes,
            start_ns,
            samples,
            channels: array.channels,
            sample_rate_hz: scenario.sample_rate_hz,
            tonal_phases_rad,
            interferer_phases_rad,
            ais_ship_phases_rad,
            ais_positions,
            ais_statics,
            scenario: scenario.clone(),
        })
    }

    /// Writes the channel-major samples from `first_sample` on into `out` (see
    /// `SignalGenerator::fill_channel_major`); returns the samples per channel written.
    /// Blocks must follow each other from sample 0 for the noise to match `simulate`'s.
    /// Not for a scenario with `array_turn` (the player refuses one).
    pub fn fill_channel_major(
        &mut self,
        first_sample: u64,
        out: &mut [std::mem::MaybeUninit<f32>],
    ) -> usize {
        self.generator.fill_channel_major(first_sample, out)
    }

    /// Whether the array turns during the run (`array_turn`).
    pub fn turns(&self) -> bool {
        self.turned.is_some()
    }

    /// Solves the emission times every `samples` samples and interpolates between
    /// (`SignalGenerator::set_knot_samples`; 1, the default, solves every sample).
    pub fn set_knot_samples(&mut self, samples: usize) {
        self.generator.set_knot_samples(samples);
        if let Some((_, g)) = &mut self.turned {
            g.set_knot_samples(samples);
        }
    }

    /// Writes interleaved samples from `first_sample` on into `out` (`out.len() /
    /// channels` of each channel); same blocking rule as `fill_channel_major`. From the
    /// turn on, the turned array's.
    pub fn fill(&mut self, first_sample: u64, out: &mut [f32]) {
        let Some((turn, turned)) = &mut self.turned else {
            self.generator.fill(first_sample, out);
            return;
        };
        let frames = (out.len() / self.channels.max(1)) as u64;
        let before = turn.saturating_sub(first_sample).min(frames) as usize;
        let (head, tail) = out.split_at_mut(before * self.channels);
        if !head.is_empty() {
            self.generator.fill(first_sample, head);
        }
        if !tail.is_empty() {
            turned.fill(first_sample + before as u64, tail);
        }
    }

    /// The truth; its travel-time statistics cover the samples generated so far.
    pub fn truth(&self) -> Truth {
        let scenario = &self.scenario;
        let travel = *self.generator.travel();
        Truth {
            orientation_deg: scenario.orientation_deg,
            elevation_deg: scenario.elevation_deg,
            eta: scenario.elevation_deg.to_radians().cos(),
            clock_offset_s: scenario.clock_offset_s,
            start_utc: scenario.start_utc.clone(),
            start_ns: self.start_ns,
            sample_rate_hz: self.sample_rate_hz,
            duration_s: scenario.duration_s,
            samples_per_channel: self.samples,
            channels: self.channels,
            travel_time_mean_s: travel.sum_s / travel.count.max(1) as f64,
            travel_time_min_s: travel.min_s,
            travel_time_max_s: travel.max_s,
            fixes: self.fixes.len(),
            tonal_phases_rad: self.tonal_phases_rad.clone(),
            interferer_phases_rad: self.interferer_phases_rad.clone(),
            ais_ship_phases_rad: self.ais_ship_phases_rad.clone(),
            ais_reports: self.ais_positions.len(),
            scenario: scenario.clone(),
        }
    }
}

/// Fixes at GPS times start_utc + i * fix_interval_s within the GPS span of the recording,
/// with GPS noise.
fn track_fixes(
    config: &Config,
    scenario: &Scenario,
    route: &Route,
    start_ns: i64,
    samples: u64,
    mut rng: Xoshiro256PlusPlus,
) -> Vec<TrackFix> {
    let frame = EnuFrame::new(config.array.latitude_deg, config.array.longitude_deg, 0.0);
    // GPS seconds (from start_utc) of the first and the last sample.
    let first_s = -scenario.clock_offset_s;
    let last_s =
        samples.saturating_sub(1) as f64 / scenario.sample_rate_hz - scenario.clock_offset_s;
    let interval = scenario.fix_interval_s;
    // The small margins keep fixes that fall exactly on the span's ends.
    let i_first = (first_s / interval - 1e-9).ceil() as i64;
    let i_last = (last_s / interval + 1e-9).floor() as i64;

    let mut fixes = Vec::with_capacity((i_last - i_first + 1).max(0) as usize);
    for i in i_first..=i_last {
        let t = i as f64 * interval;
        let p = route.position(t);
        let east_err: f64 = rng.sample(StandardNormal);
        let north_err: f64 = rng.sample(StandardNormal);
        let (lat, lon, _) = frame.to_geodetic(
            p[0] + scenario.gps_noise_m * east_err,
            p[1] + scenario.gps_noise_m * north_err,
            0.0,
        );
        let v = route.velocity(t);
        let speed_mps = v[0].hypot(v[1]);
        fixes.push(TrackFix {
            fix: Fix {
                timestamp_ns: start_ns + (t * 1e9).round() as i64,
                latitude_deg: lat,
                longitude_deg: lon,
                quality: 1,
                hdop: SIMULATED_HDOP,
                source_id: 0,
            },
            speed_mps,
            course_deg: (speed_mps > 0.0).then(|| v[0].atan2(v[1]).to_degrees()),
        });
    }
    fixes
}
