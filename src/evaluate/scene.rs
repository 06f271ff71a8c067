//! One randomised evaluation scene: a time-domain scenario (`crate::simulate`) drawn from a
//! seed for a route family, and the config a user would replay it with (the defaults,
//! changed only in [array] as simulated, the tonals' frequencies and, when the lever arm
//! is known, `orientation.source_offset_m`).

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::simulate::families::{draw_route, RouteFamily};
use crate::simulate::{Scenario, Ship, Tonal};

/// Seconds of each run: long enough for a turn and its second leg at 4 to 9 m/s.
pub const DURATION_S: f64 = 300.0;
/// Samples per second: holds tonals up to 720 Hz (Nyquist 1024 Hz).
pub const SAMPLE_RATE_HZ: f64 = 2048.0;
/// Sensors simulated and processed (the default config's subarray).
pub const SENSORS: usize = 23;
/// Horizontal ranges of every route, metres.
pub const RANGE_M: [f64; 2] = [300.0, 5000.0];
/// Acquisition clock minus GPS time, seconds.
pub const CLOCK_OFFSET_S: [f64; 2] = [-20.0, 20.0];
/// Tonal SNR at 1 km, dB, each tonal drawn on its own.
pub const SNR_DB: [f64; 2] = [-10.0, 5.0];
/// GPS error sigma, metres, and fix rate, Hz.
pub const GPS_NOISE_M: [f64; 2] = [0.5, 5.0];
pub const FIX_RATE_HZ: [f64; 2] = [0.2, 5.0];
/// Constant elevation, degrees, or a fixed height above the array's plane, metres.
pub const ELEVATION_DEG: [f64; 2] = [2.0, 20.0];
pub const HEIGHT_M: [f64; 2] = [10.0, 150.0];
/// The lever arm forward of the antenna, metres.
pub const LEVER_ARM_M: [f64; 2] = [0.0, 40.0];
/// Tonal frequencies, Hz: below 740 Hz, where the default 1 m spacing is half a wavelength.
pub const FREQUENCY_HZ: [f64; 2] = [300.0, 720.0];
/// Tonals per ship.
const TONALS: usize = 3;
/// Least spacing of the tonals, Hz (apart by more than a few FFT bins).
const MIN_TONAL_SPACING_HZ: f64 = 25.0;

/// The drawn parameters of a scene, as recorded with its run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneParams {
    pub orientation_deg: f64,
    pub duration_s: f64,
    pub clock_offset_s: f64,
    pub frequencies_hz: Vec<f64>,
    pub snr_db_at_1km: Vec<f64>,
    pub gps_noise_m: f64,
    pub fix_rate_hz: f64,
    /// Constant elevation (degrees) or fixed height (metres): exactly one is Some.
    pub elevation_deg: Option<f64>,
    pub source_height_m: Option<f64>,
    pub lever_arm_m: f64,
    /// Whether the replay's config is told the lever arm.
    pub lever_arm_configured: bool,
    pub speed_mps: f64,
    pub min_range_m: f64,
    pub max_range_m: f64,
}

/// A scene ready to run.
pub struct Scene {
    pub params: SceneParams,
    pub scenario: Scenario,
    pub config: Config,
}

/// The scene of `seed` for `family`, or None when the family draws no route in the band.
pub fn draw(family: RouteFamily, seed: u64) -> Option<Scene> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let r = |rng: &mut Xoshiro256PlusPlus, band: [f64; 2]| rng.random_range(band[0]..band[1]);
    let orientation_deg = rng.random_range(-180.0..180.0);
    let route = draw_route(
        family,
        &mut rng,
        orientation_deg,
        DURATION_S,
        RANGE_M[0],
        RANGE_M[1],
    )?;
    let clock_offset_s = r(&mut rng, CLOCK_OFFSET_S);
    let mut frequencies_hz: Vec<f64> = Vec::with_capacity(TONALS);
    while frequencies_hz.len() < TONALS {
        let f = r(&mut rng, FREQUENCY_HZ).round();
        if frequencies_hz
            .iter()
            .all(|g| (f - g).abs() >= MIN_TONAL_SPACING_HZ)
        {
            frequencies_hz.push(f);
        }
    }
    frequencies_hz.sort_by(f64::total_cmp);
    let snr_db_at_1km: Vec<f64> = (0..TONALS).map(|_| r(&mut rng, SNR_DB)).collect();
    let gps_noise_m = r(&mut rng, GPS_NOISE_M);
    let fix_rate_hz = r(&mut rng, FIX_RATE_HZ);
    let (elevation_deg, source_height_m) = if rng.random_bool(0.5) {
        (Some(r(&mut rng, ELEVATION_DEG)), None)
    } else {
        (None, Some(r(&mut rng, HEIGHT_M)))
    };
    let lever_arm_m = r(&mut rng, LEVER_ARM_M);
    let lever_arm_configured = rng.random_bool(0.5);

    let scenario = Scenario {
        seed,
        duration_s: DURATION_S,
        sample_rate_hz: SAMPLE_RATE_HZ,
        orientation_deg,
        elevation_deg: elevation_deg.unwrap_or(0.0),
        source_height_m,
        clock_offset_s,
        fix_interval_s: 1.0 / fix_rate_hz,
        gps_noise_m,
        ship: Ship {
            speed_mps: route.speed_mps,
            route_m: route.route_m,
            source_offset_m: [lever_arm_m, 0.0],
        },
        tonals: frequencies_hz
            .iter()
            .zip(&snr_db_at_1km)
            .map(|(&frequency_hz, &snr_db_at_1km)| Tonal {
                frequency_hz,
                snr_db_at_1km,
            })
            .collect(),
        interferers: Vec::new(),
        ..Scenario::default()
    };
    let config = user_config(&frequencies_hz, lever_arm_configured.then_some(lever_arm_m));
    Some(Scene {
        params: SceneParams {
            orientation_deg,
            duration_s: DURATION_S,
            clock_offset_s,
            frequencies_hz,
            snr_db_at_1km,
            gps_noise_m,
            fix_rate_hz,
            elevation_deg,
            source_height_m,
            lever_arm_m,
            lever_arm_configured,
            speed_mps: route.speed_mps,
            min_range_m: route.min_range_m,
            max_range_m: route.max_range_m,
        },
        scenario,
        config,
    })
}

/// `Config::default()` changed only where a user would: the array as simulated (its 23
/// sensors are the channels recorded), the ship's frequencies, a known lever arm (and
/// then its uncertainty: none, the simulator's is exact).
pub fn user_config(frequencies_hz: &[f64], lever_arm_m: Option<f64>) -> Config {
    let mut config = Config::default();
    config.array.channels = SENSORS;
    config.array.first_channel = 0;
    config.array.sensors = SENSORS;
    config.bearing.frequencies_hz = frequencies_hz.to_vec().into();
    if let Some(forward) = lever_arm_m {
        config.orientation.source_offset_m = [forward, 0.0];
        config.orientation.source_offset_sigma_m = [0.0, 0.0];
    }
    config
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_seeded_within_their_bands_and_both_elevation_models_occur() {
        let mut heights = 0;
        for seed in 0..60u64 {
            let family = RouteFamily::ALL[(seed % 5) as usize];
            let scene = draw(family, seed).expect("a route in the band");
            let again = draw(family, seed).expect("the same");
            assert_eq!(scene.scenario, again.scenario, "seeded");
            let p = &scene.params;
            let inside = |x: f64, band: [f64; 2]| (band[0]..=band[1]).contains(&x);
            assert!(inside(p.clock_offset_s, CLOCK_OFFSET_S));
            assert!(inside(p.fix_rate_hz, FIX_RATE_HZ));
            assert!(inside(p.gps_noise_m, GPS_NOISE_M));
            assert!(inside(p.lever_arm_m, LEVER_ARM_M));
            assert!(p.min_range_m >= RANGE_M[0] && p.max_range_m <= RANGE_M[1]);
            assert!(p.frequencies_hz.iter().all(|&f| inside(f, FREQUENCY_HZ)));
            assert_eq!(p.elevation_deg.is_some(), p.source_height_m.is_none());
            heights += usize::from(p.source_height_m.is_some());
            // The config is the default but for what a user sets.
            let c = &scene.config;
            assert_eq!(c.bearing.frequencies_hz, p.frequencies_hz);
            assert_eq!((c.array.channels, c.array.sensors), (SENSORS, SENSORS));
            let offset = if p.lever_arm_configured {
                p.lever_arm_m
            } else {
                0.0
            };
            assert_eq!(c.orientation.source_offset_m, [offset, 0.0]);
            let mut d = Config::default();
            d.array = c.array.clone();
            d.bearing.frequencies_hz = c.bearing.frequencies_hz.clone();
            d.orientation.source_offset_m = c.orientation.source_offset_m;
            d.orientation.source_offset_sigma_m = c.orientation.source_offset_sigma_m;
            if p.lever_arm_configured {
                assert_eq!(c.orientation.source_offset_sigma_m, [0.0, 0.0]);
            }
            assert_eq!(&d, c);
            assert_eq!(scene.scenario.ship.source_offset_m, [p.lever_arm_m, 0.0]);
            scene.scenario.validate("test").expect("a valid scenario");
        }
        assert!((15..=45).contains(&heights), "about half: {heights} of 60");
    }
}
