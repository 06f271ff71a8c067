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

/// The sine method's refit after one more update of a 400 s run (the default scene), and
/// the next leg's plan over the same fit (`sine::next_leg`, once every `EVERY_S` of track,
/// each 15 updates of 2 s): the plan's share of the per-update cost is its time over 15.
fn sine_refit_and_next_leg(c: &mut Criterion) {
    use sonorient::orientation::{Estimator, SineEstimator};
    use sonorient::simulate::bearing_level::{simulate_bearings, BearingScenario};
    let s = BearingScenario::default();
    let mut config = Config::default();
    config.orientation.method = sonorient::config::Method::Sine;
    let run = simulate_bearings(&config, &s);
    let mut estimator = SineEstimator::from_config(&config).expect("default config");
    let (last, rest) = run.bearings.split_last().expect("bearings");
    for f in &run.fixes {
        estimator.add_fix(*f);
    }
    for b in rest {
        estimator.add_bearing(b);
    }
    let mut out = None;
    estimator.estimate_into(&mut out);
    let mut group = c.benchmark_group("sine");
    group.sample_size(10);
    group.bench_function("refit_400s_default", |b| {
        b.iter_batched(
            || {
                let mut e = estimator.clone();
                e.add_bearing(last);
                e
            },
            |mut e| {
                let mut out = None;
                Estimator::estimate_into(&mut e, &mut out);
                out.is_some()
            },
            criterion::BatchSize::LargeInput,
        )
    });
    group.bench_function("next_leg_plan_400s_default", |b| {
        b.iter(|| {
            estimator.plan_next_leg();
            estimator.next_leg().is_some()
        })
    });
    group.finish();
}

criterion_group!(benches, pair_update, sine_refit_and_next_leg);
criterion_main!(benches);
