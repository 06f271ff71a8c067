//! Whether the joint's interval holds: forty bearing-level runs of four close, fast ships
//! (the time-domain turn scene's courses, tests/integration/traffic.rs: 250-350 m from the
//! array at 12-13 m/s, AIS positions 5 m off every 10 s), each ship's propeller off from
//! where its dimensions put it by a draw of the sigmas the estimator assumes for that
//! ([`DIMENSIONS_ARM_SIGMA_M`]: 8 m forward, 3 m to starboard).

use rand::rngs::Xoshiro256PlusPlus;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::tests::{config, feed, inputs_seeded, TestShip, TRUE_ALPHA};
use super::DIMENSIONS_ARM_SIGMA_M;

fn ship(mmsi: u32, route: [[f64; 2]; 2], speed_mps: f64, dims: [f64; 4], line: u32) -> TestShip {
    TestShip {
        mmsi: Some(mmsi),
        from: route[0],
        to: route[1],
        speed_mps,
        dimensions_m: dims,
        lines: vec![(line, [380.0, 450.0, 540.0, 640.0][line as usize - 1])],
    }
}

/// The four ships, their dimensions as reported.
pub(super) fn ships() -> [TestShip; 4] {
    let (cargo, tanker) = ([160.0, 40.0, 12.0, 20.0], [200.0, 50.0, 15.0, 15.0]);
    [
        ship(
            261_000_001,
            [[-1048.0, 69.0], [5097.0, 1153.0]],
            12.0,
            cargo,
            1,
        ),
        ship(
            261_000_002,
            [[698.0, -895.0], [-1436.0, 4969.0]],
            12.0,
            tanker,
            2,
        ),
        ship(
            261_000_003,
            [[4077.0, 782.0], [-1951.0, -833.0]],
            12.0,
            cargo,
            3,
        ),
        ship(
            261_000_004,
            [[-1747.0, 4068.0], [565.0, -2284.0]],
            13.0,
            tanker,
            4,
        ),
    ]
}

/// Each run's error over its sigma (the 95% half-width over 1.96), the propellers moved
/// by `arm_sigma_m` (forward, starboard) draws when not zero.
fn z_scores(runs: u64, arm_sigma_m: [f64; 2]) -> Vec<f64> {
    let config = config();
    let reported = ships();
    let all: Vec<&TestShip> = reported.iter().collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(17);
    let forward = Normal::new(0.0, arm_sigma_m[0]).unwrap();
    let starboard = Normal::new(0.0, arm_sigma_m[1]).unwrap();
    (0..runs)
        .map(|run| {
            // The simulated ships: B (antenna to stern) shorter by the forward error, the
            // starboard one taken from C and given to D.
            let heard: Vec<TestShip> = ships()
                .into_iter()
                .map(|mut s| {
                    let (f, st) = (forward.sample(&mut rng), starboard.sample(&mut rng));
                    let [a, b, c, d] = s.dimensions_m;
                    s.dimensions_m = [a, b - f, c - st, d + st];
                    s
                })
                .collect();
            let passes: Vec<(&TestShip, f64, f64)> =
                heard.iter().map(|s| (s, 0.0, TRUE_ALPHA)).collect();
            let inputs = inputs_seeded(&config, &passes, 480.0, 100 * run);
            let e = feed(&config, &all, &inputs).estimate().unwrap();
            let half = 0.5 * (e.ci95_deg[1] - e.ci95_deg[0]);
            (e.orientation_deg - TRUE_ALPHA) / (half / 1.96)
        })
        .collect()
}

/// The joint's 95% interval holds the truth in at least 36 of 40 runs, with errors the
/// size of its sigmas. Measured: 38 of 40, rms of error over sigma 1.10 (propellers where
/// the dimensions put them: 39 of 40, 1.00). With the Gaussian's slope the valley's
/// itself (the lever arm's share of each ship's lag taken as known along its valley,
/// `joint`): 24 of 40, rms 2.87 (propellers where the dimensions put them: 32, 2.03).
#[test]
fn the_joint_interval_holds_on_four_close_fast_ships() {
    let z = z_scores(40, DIMENSIONS_ARM_SIGMA_M);
    let held = z.iter().filter(|z| z.abs() <= 1.96).count();
    let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
    assert!(held >= 36, "held in {held} of 40, rms z {rms}");
    // Not wide for safety's sake either.
    assert!((0.6..1.6).contains(&rms), "rms z {rms}");
}
