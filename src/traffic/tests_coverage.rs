//! Whether the joint's interval holds: forty bearing-level runs of four close, fast ships
//! (the time-domain turn scene's courses, tests/integration/traffic.rs: 250-350 m from the
//! array at 12-13 m/s, AIS positions 5 m off every 10 s, lever arms from the dimensions).

use super::tests::{config, feed, inputs_seeded, TestShip, TRUE_ALPHA};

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

/// The joint's 95% interval holds the truth in at least 36 of 40 runs. Measured: 39 of
/// 40, the rms of error over sigma 1.00. With the slope of the valley taken as the
/// Gaussian's (the lever arm's share of each ship's lag taken as known along its valley,
/// `joint`), 32 of 40 and an rms of 2.03: the conditional variances at their floor.
#[test]
fn the_joint_interval_holds_on_four_close_fast_ships() {
    let config = config();
    let (cargo, tanker) = ([160.0, 40.0, 12.0, 20.0], [200.0, 50.0, 15.0, 15.0]);
    let ships = [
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
    ];
    let passes: Vec<(&TestShip, f64, f64)> = ships.iter().map(|s| (s, 0.0, TRUE_ALPHA)).collect();
    let all: Vec<&TestShip> = ships.iter().collect();
    let z: Vec<f64> = (0..40u64)
        .map(|run| {
            let inputs = inputs_seeded(&config, &passes, 480.0, 100 * run);
            let e = feed(&config, &all, &inputs).estimate().unwrap();
            let half = 0.5 * (e.ci95_deg[1] - e.ci95_deg[0]);
            (e.orientation_deg - TRUE_ALPHA) / (half / 1.96)
        })
        .collect();
    let held = z.iter().filter(|z| z.abs() <= 1.96).count();
    let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
    assert!(held >= 36, "held in {held} of 40, rms z {rms}");
    // Not wide for safety's sake either (measured 1.00; 0.44 with exact AIS positions).
    assert!((0.6..1.5).contains(&rms), "rms z {rms}");
}
