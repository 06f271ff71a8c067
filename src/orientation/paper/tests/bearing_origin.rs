//! Bearings measured at the subarray centre, referred to sensor 0 (the local origin).

use super::super::closed_form::refer_to_origin;
use super::super::PaperEstimator;
use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{Config, Side};

const T0: i64 = 1_780_308_000_000_000_000;

/// The cosine from n of the direction from C = s n to T = (x, y), written out.
fn xi_from(s: f64, n: [f64; 2], x: f64, y: f64) -> f64 {
    let (dx, dy) = (x - s * n[0], y - s * n[1]);
    (n[0] * dx + n[1] * dy) / dx.hypot(dy)
}

#[test]
fn referring_to_the_origin_matches_the_geometry_written_out() {
    let mut worst: f64 = 0.0;
    for alpha_deg in [-35.2f64, 10.0, 170.0] {
        let a = alpha_deg.to_radians();
        let n = [a.sin(), a.cos()];
        for range in [30.0, 200.0, 1000.0, 5000.0] {
            for k in 0..72 {
                let phi = (k as f64 * 5.0 + 0.3).to_radians();
                let (x, y) = (range * phi.sin(), range * phi.cos());
                let xi_c = xi_from(11.0, n, x, y);
                let xi_o = xi_from(0.0, n, x, y);
                let got = refer_to_origin(xi_c, range, 11.0).expect("outside the offset");
                worst = worst.max((got - xi_o).abs());
            }
        }
    }
    assert!(worst < 1e-12, "worst {worst}");
    // No offset: unchanged; a target nearer than the offset with no consistent triangle.
    assert_eq!(refer_to_origin(0.37, 500.0, 0.0), Some(0.37));
    assert_eq!(refer_to_origin(0.0, 5.0, 11.0), None);
}

/// A straight pass 500-1100 m off, bearings exactly as seen from the subarray centre
/// (11 m along n on the default 23-sensor, 1 m subarray), lag 0, eta 1.
fn centre_run(alpha_deg: f64) -> (Vec<LocalFix>, Vec<Bearing>) {
    let a = alpha_deg.to_radians();
    let n = [a.sin(), a.cos()];
    let mut fixes = Vec::new();
    let mut bearings = Vec::new();
    for i in 0..60 {
        let t = T0 + i * 2_000_000_000;
        let (x, y) = (-300.0 + 15.0 * i as f64, 700.0 + 4.0 * i as f64);
        fixes.push(LocalFix {
            timestamp_ns: t,
            x_m: x,
            y_m: y,
        });
        bearings.push(Bearing::clean(t, 444.0, xi_from(11.0, n, x, y)));
    }
    (fixes, bearings)
}

#[test]
fn bearings_from_the_centre_give_back_alpha_only_when_referred() {
    let mut config = Config::default();
    config.orientation.method = crate::config::Method::Paper;
    config.bearing.frequencies_hz = vec![444.0].into();
    config.orientation.side = Side::Right;
    let (fixes, bearings) = centre_run(-35.2);
    let run = |est: &mut PaperEstimator| {
        for (f, b) in fixes.iter().zip(&bearings) {
            est.add_fix(*f);
            est.add_bearing(b);
        }
        est.estimate().expect("pairs")
    };
    assert!(config.orientation.bearings_from_subarray_centre);
    let referred = run(&mut PaperEstimator::from_config(&config).unwrap());
    assert!(
        (referred.orientation_deg + 35.2).abs() < 1e-9,
        "{}",
        referred.orientation_deg
    );
    // sqrt(1 - C / R) amplifies rounding: 1e-16 there is 1e-6 deg here.
    assert!(referred.delta_deg < 1e-5, "{}", referred.delta_deg);
    assert_eq!(referred.lag_s, 0.0);
    assert!((referred.eta - 1.0).abs() < 1e-12);

    // The paper's point array, bearings as measured: biased by tenths of a degree.
    config.orientation.bearings_from_subarray_centre = false;
    let point = run(&mut PaperEstimator::from_config(&config).unwrap());
    let bias = point.orientation_deg + 35.2;
    assert!(bias.abs() > 0.1 && bias.abs() < 2.0, "bias {bias}");
    assert!(point.delta_deg > 1e-3, "{}", point.delta_deg);
}
