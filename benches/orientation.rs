//! Cost of one estimator update on the paper's grid (7 lags x 201 etas): per update
//! period one bearing and one fix arrive (the paper's r_t <-> xi_(t+k) with a fix per
//! update), completing one pair per lag, each updating its lag row of the Delta(k, eta)
//! surface (three surfaces with side = auto). The paper's incremental promise: O(grid
//! cells) per update, whatever the number of pairs already taken.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use sonorient::base::fix::LocalFix;
use sonorient::bearing::Bearing;
use sonorient::config::{Config, Side};
use sonorient::orientation::PaperEstimator;

const U_NS: i64 = 2_000_000_000;

fn pair_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("estimator_update");
    for side in [Side::Right, Side::Auto] {
        let mut config = Config::default();
        config.bearing.frequencies_hz = vec![444.0].into();
        config.orientation.side = side;
        let mut estimator = PaperEstimator::from_config(&config).expect("default config");
        let alpha = (-35.2f64).to_radians();
        let mut i: i64 = 0;
        group.bench_with_input(
            BenchmarkId::from_parameter(format!("paper_grid_7x201/{side:?}")),
            &side,
            |b, _| {
                b.iter(|| {
                    // A ship crossing 600 m off; one fix and one bearing per update.
                    let t = i * U_NS;
                    let x = -500.0 + 0.5 * (i % 2000) as f64;
                    let y = 600.0;
                    let xi = (alpha.sin() * x + alpha.cos() * y) / x.hypot(y);
                    let formed = estimator.add_bearing(&Bearing::clean(t, 444.0, xi))
                        + estimator.add_fix(LocalFix {
                            timestamp_ns: t,
                            x_m: x,
                            y_m: y,
                        });
                    i += 1;
                    formed
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, pair_update);
criterion_main!(benches);
