//! The sine fit against references: a Monte Carlo of the real MUSIC chain for the CRB
//! weights, a brute-force minimisation for the fit, bearing-level scenarios for the
//! accuracy and the coverage of the 95% interval.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::*;
use crate::base::angle::wrap_deg;
use crate::config::{Config, Method, RobustLoss, Side};
use crate::dsp::covariance::CovarianceStage;
use crate::dsp::music::MusicScanner;
use crate::dsp::{steering_vector, C64};
use crate::simulate::bearing_level::{
    estimate_run, simulate_bearings, BearingScenario, Interferer,
};

fn complex_gaussian(rng: &mut rand::rngs::StdRng, variance: f64) -> C64 {
    let s = (variance / 2.0).sqrt();
    let re: f64 = StandardNormal.sample(rng);
    let im: f64 = StandardNormal.sample(rng);
    C64::new(re * s, im * s)
}

/// The variance the fit weights with, against MUSIC on the remembered, forward-backward,
/// smoothed covariance (the chain's own stages; the paper's M = 23, L = 5, lambda = 0.4,
/// N = 16) at steady state: the measured var(xi) over the formula with the measured
/// eigen ratio.
fn crb_ratio(snr: f64, seed: u64) -> (f64, f64) {
    let (m, l, n, updates) = (23usize, 5usize, 16usize, 600usize);
    let (f, d, c, xi0) = (444.0, 1.0, 1480.0, 0.3);
    let mut a = vec![C64::new(0.0, 0.0); m];
    steering_vector(xi0, f, d, c, &mut a);
    let mut stage = CovarianceStage::new(m, 0.4, l, true).unwrap();
    let mut scanner = MusicScanner::new(m - l + 1, 1, f, d, c, 0.002, 1e-7).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut x = vec![C64::new(0.0, 0.0); m];
    let (mut s1, mut s2, mut ratio_db, mut k) = (0.0, 0.0, 0.0, 0.0);
    for u in 0..updates {
        for _ in 0..n {
            let s = complex_gaussian(&mut rng, snr);
            for (xm, am) in x.iter_mut().zip(&a) {
                *xm = am * s + complex_gaussian(&mut rng, 1.0);
            }
            stage.add_snapshot(&x);
        }
        stage.finish_update();
        let est = scanner.estimate(stage.smoothed()).unwrap();
        if u >= 10 {
            s1 += est.xi - xi0;
            s2 += (est.xi - xi0).powi(2);
            ratio_db += est.eigen_ratio_db;
            k += 1.0;
        }
    }
    let var = s2 / k - (s1 / k).powi(2);
    let model = CrbModel {
        smoothed_size: (m - l + 1) as f64,
        kappa_per_hz: 2.0 * std::f64::consts::PI * d / c,
        memory_gain: 1.4 / 0.6,
    };
    let predicted = model.variance(f, ratio_db / k, n as u32);
    (var / predicted, ratio_db / k)
}

#[test]
fn the_crb_variance_matches_music_on_the_remembered_covariance() {
    // Measured (seeded): var / formula = 0.71 at 10 dB, 0.74 at 0 dB, 0.75 at -8 dB per
    // sensor (eigen ratios 22.7, 13.0, 6.0 dB): MUSIC on the forward-backward smoothed
    // covariance does about 1.35 times better than the bound of M_s sensors and N_eff
    // snapshots (smoothing and forward-backward add averaging the bound does not count),
    // by the same factor over 18 dB of SNR, so as relative weights the formula is right;
    // the fit takes the absolute scale from its residuals anyway.
    for (snr_db, seed) in [(10.0, 1), (0.0, 2), (-8.0, 3)] {
        let (ratio, eig) = crb_ratio(10f64.powf(snr_db / 10.0), seed);
        eprintln!("snr {snr_db} dB: eigen ratio {eig:.1} dB, var / formula {ratio:.2}");
        assert!((0.6..1.5).contains(&ratio), "{snr_db} dB: ratio {ratio}");
    }
}

/// The default config with the given method.
fn config(method: Method) -> Config {
    let mut c = Config::default();
    c.orientation.method = method;
    c
}

#[test]
fn the_fit_is_the_brute_force_minimum_over_alpha_eta_and_lag() {
    // Bearings at the sensor-0 origin: the fit is the exact least-squares minimum.
    brute_force_case(false, 0.003);
    // Bearings at the subarray centre: the fit solves m with the centre placed along the
    // previous pass's n (the fixed point n = m / |m|) rather than moving the centre with
    // the candidate alpha inside the minimisation; the two minima differ by about
    // (centre / range) x alpha's misfit, here 0.006 deg of a 0.16 deg misfit.
    brute_force_case(true, 0.01);
}

fn brute_force_case(from_centre: bool, tolerance_deg: f64) {
    // A straight pass (exact under linear interpolation), equal weights, no robust loss:
    // the fit's (alpha, eta, lag) against a grid search of the same weighted residual,
    // computed here independently (emission time by fixed point, the subarray centre
    // along the candidate n).
    let mut cfg = config(Method::Sine);
    cfg.orientation.robust_loss = RobustLoss::None;
    cfg.orientation.gps_sigma_m = 0.0;
    cfg.orientation.bearings_from_subarray_centre = from_centre;
    // The brute force is of the constant model.
    cfg.orientation.elevation = crate::config::ElevationModel::Constant;
    // Bearings from single updates here (the memory has its own test).
    cfg.bearing.remembering_factor = 0.0;
    let (alpha0, eta0, lag0) = (25.0f64, 0.97, 1.7);
    let speed = [6.0, -2.0];
    let start = [-600.0, 900.0];
    let ship = |t: f64| [start[0] + speed[0] * t, start[1] + speed[1] * t];
    let c = cfg.array.sound_speed_mps;
    let centre = if from_centre {
        cfg.array.centre_m()
    } else {
        0.0
    };
    // The source at |p| tan(psi) above the array's plane (the elevation psi = acos(eta)
    // at sensor 0): slant ranges for the travel time and the Doppler.
    let predict = |alpha: f64, eta: f64, lag: f64, tb: f64| {
        let (u, v) = alpha.to_radians().sin_cos();
        let (cx, cy) = (centre * u, centre * v);
        let tan2 = 1.0 / (eta * eta) - 1.0;
        let slant = |p: [f64; 2]| {
            ((p[0] - cx).powi(2) + (p[1] - cy).powi(2) + tan2 * (p[0] * p[0] + p[1] * p[1])).sqrt()
        };
        let mut te = tb - lag;
        for _ in 0..8 {
            te = tb - lag - slant(ship(te)) / c;
        }
        let p = ship(te);
        let r = slant(p);
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        let rate = (dx * speed[0] + dy * speed[1] + tan2 * (p[0] * speed[0] + p[1] * speed[1])) / r;
        let doppler = c / (c + rate);
        doppler * (u * dx + v * dy) / r
    };
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let t0 = crate::simulate::bearing_level::T0_NS;
    let mut e = crate::orientation::from_config(&cfg).unwrap();
    for i in 0..=200 {
        e.add_fix(crate::base::fix::LocalFix {
            timestamp_ns: t0 + i * 1_000_000_000,
            x_m: ship(i as f64)[0],
            y_m: ship(i as f64)[1],
        });
    }
    let mut data = Vec::new();
    for j in 0..90 {
        let tb = 10.0 + 2.0 * j as f64;
        let noise: f64 = StandardNormal.sample(&mut rng);
        let xi = predict(alpha0, eta0, lag0, tb) + 0.003 * noise;
        data.push((tb, xi));
        e.add_bearing(&crate::bearing::Bearing {
            timestamp_ns: t0 + (tb * 1e9) as i64,
            frequency_hz: 444.0,
            xi,
            peak_over_floor_db: 20.0,
            eigen_ratio_db: 20.0,
            snapshots: 16,
            signal_power: 1.0,
            other_peaks: Default::default(),
        });
    }
    let est = e.estimate().unwrap();
    let f = &est.per_frequency[0];
    let cost = |a: f64, h: f64, l: f64| -> f64 {
        data.iter()
            .map(|&(tb, xi)| (xi - predict(a, h, l, tb)).powi(2))
            .sum()
    };
    let mut best = (f64::INFINITY, 0.0, 0.0, 0.0);
    let grid = |a0: f64, da: f64, h0: f64, dh: f64, l0: f64, dl: f64, k: i32| {
        let mut b = (f64::INFINITY, a0, h0, l0);
        for ia in -k..=k {
            for ih in -k..=k {
                for il in -k..=k {
                    let (a, h, l) = (
                        a0 + ia as f64 * da,
                        h0 + ih as f64 * dh,
                        l0 + il as f64 * dl,
                    );
                    if !(0.0..=12.0).contains(&l) {
                        continue;
                    }
                    let v = cost(a, h, l);
                    if v < b.0 {
                        b = (v, a, h, l);
                    }
                }
            }
        }
        b
    };
    for (da, dh, dl) in [
        (0.1, 0.005, 0.2),
        (0.01, 0.0005, 0.02),
        (0.001, 0.00005, 0.002),
    ] {
        let (a0, h0, l0) = if best.0.is_finite() {
            (best.1, best.2, best.3)
        } else {
            (alpha0, 1.0, 3.0)
        };
        best = grid(a0, da, h0, dh, l0, dl, 12);
    }
    let (brute, a, h, l) = best;
    // The fit is at least as good as the grid's best (to the fit's own objective's
    // difference with the centre), and next to it.
    let at_fit = cost(f.orientation_deg, f.eta, f.lag_s);
    assert!(
        at_fit <= brute * (1.0 + 1e-3),
        "fit {at_fit} vs grid {brute}: fit (alpha, eta, lag) {} {} {}, grid {a} {h} {l}",
        f.orientation_deg,
        f.eta,
        f.lag_s
    );
    assert!(
        (wrap_deg(f.orientation_deg - a)).abs() < tolerance_deg,
        "{} vs {a}",
        f.orientation_deg
    );
    assert!((f.eta - h).abs() < 2e-4, "{} vs {h}", f.eta);
    assert!((f.lag_s - l).abs() < 0.02, "{} vs {l}", f.lag_s);
    // And the truth is inside the interval.
    let [lo, hi] = f.ci95_deg.unwrap();
    assert!(lo < alpha0 && alpha0 < hi, "{lo} {hi}");
}

/// The scenarios of the evidence: name, scenario, the side the paper method needs, and
/// whether the 0.2 deg target is physically reachable.
fn scenarios() -> Vec<(&'static str, BearingScenario, Side)> {
    let base = BearingScenario::default();
    // Mirror the route through the array axis (alpha -35.2 deg): the ship on the left.
    let (u, v) = base.orientation_deg.to_radians().sin_cos();
    let mirror = |p: [f64; 2]| {
        let along = p[0] * u + p[1] * v;
        let across = p[0] * v - p[1] * u;
        [along * u - across * v, along * v + across * u]
    };
    vec![
        ("right side", base.clone(), Side::Right),
        (
            "left side",
            BearingScenario {
                route_m: base.route_m.iter().map(|&p| mirror(p)).collect(),
                ..base.clone()
            },
            Side::Left,
        ),
        (
            // Straight across the array axis 900 m out along n: xi through +1 (endfire).
            "crossing endfire",
            BearingScenario {
                route_m: {
                    let (ax, ay) = (900.0 * u, 900.0 * v);
                    let (px, py) = (v, -u);
                    vec![
                        [ax - 1400.0 * px, ay - 1400.0 * py],
                        [ax + 1400.0 * px, ay + 1400.0 * py],
                    ]
                },
                ..base.clone()
            },
            Side::Auto,
        ),
        (
            "low SNR (-8 dB)",
            BearingScenario {
                snr_db_at_1km: -8.0,
                ..base.clone()
            },
            Side::Right,
        ),
        (
            "glitches (5%)",
            BearingScenario {
                glitch_probability: 0.05,
                ..base.clone()
            },
            Side::Right,
        ),
        (
            "GPS outliers (3%, 40 m)",
            BearingScenario {
                gps_outlier_probability: 0.03,
                gps_outlier_m: 40.0,
                ..base.clone()
            },
            Side::Right,
        ),
        (
            "lever arm 40 m",
            BearingScenario {
                source_offset_m: [-40.0, 0.0],
                ..base.clone()
            },
            Side::Right,
        ),
        (
            "elevation (eta 0.90)",
            BearingScenario {
                eta: 0.90,
                ..base.clone()
            },
            Side::Right,
        ),
        (
            "clock offset 7.3 s",
            BearingScenario {
                clock_offset_s: 7.3,
                ..base.clone()
            },
            Side::Right,
        ),
        (
            "interfering ship (5%)",
            BearingScenario {
                interferer: Some(Interferer {
                    route_m: vec![[1500.0, -300.0], [-500.0, -900.0]],
                    speed_mps: 6.0,
                    probability: 0.05,
                }),
                ..base.clone()
            },
            Side::Right,
        ),
    ]
}

/// The sine config for a scenario: the lever arm is configured as the truth (a ship's
/// geometry is known), the rest the default.
fn sine_config(s: &BearingScenario) -> Config {
    let mut c = config(Method::Sine);
    c.orientation.source_offset_m = s.source_offset_m;
    // The simulated lever arm, known exactly.
    c.orientation.source_offset_sigma_m = [0.0, 0.0];
    c
}

fn paper_config(side: Side) -> Config {
    let mut c = config(Method::Paper);
    c.orientation.side = side;
    // The paper's grid with the default scenario's eta of 0.90 inside it.
    c
}

fn error_deg(e: &crate::orientation::Estimate, truth: f64) -> f64 {
    wrap_deg(e.orientation_deg - truth)
}

#[test]
fn the_default_method_is_within_0_2_deg_in_every_scenario() {
    for (name, s, _) in scenarios() {
        let run = simulate_bearings(&Config::default(), &s);
        let e = estimate_run(&sine_config(&s), &run).unwrap().unwrap();
        let err = error_deg(&e, s.orientation_deg);
        let [lo, hi] = e.ci95_deg.unwrap();
        eprintln!(
            "{name}: error {err:+.3} deg, ci [{lo:.3}, {hi:.3}], lag {:.2} (true {:.2}), eta {:.4}",
            e.lag_s, run.true_lag_s, e.eta
        );
        if name.starts_with("low SNR") {
            // -8 dB per sensor over a 400 s pass: the bearings' own CRB puts the 95%
            // interval at about +-0.18 deg, so 0.2 deg is not reachable on one run (this
            // seed: +0.24 deg, interval half-width 0.18); the coverage tests check the
            // interval over many runs.
            assert!(hi - lo > 0.3, "{name}: interval [{lo}, {hi}]");
            assert!(err.abs() < 0.4, "{name}: error {err} deg");
        } else {
            assert!(err.abs() < 0.2, "{name}: error {err} deg");
        }
        assert!((e.eta - s.eta).abs() < 0.01, "{name}: eta {}", e.eta);
    }
}

#[test]
fn glitches_and_gps_jumps_are_counted() {
    let all = scenarios();
    let (_, s, _) = &all[5];
    let run = simulate_bearings(&Config::default(), s);
    let mut e = crate::orientation::from_config(&sine_config(s)).unwrap();
    for f in &run.fixes {
        e.add_fix(*f);
    }
    for b in &run.bearings {
        e.add_bearing(b);
    }
    let est = e.estimate().unwrap();
    let jumps = e.stats().sine().unwrap().track.rejected_jump;
    assert!((5..=20).contains(&jumps), "{jumps} jumps rejected");
    let (_, s, _) = &all[4];
    let run = simulate_bearings(&Config::default(), s);
    let mut e2 = crate::orientation::from_config(&sine_config(s)).unwrap();
    crate::simulate::bearing_level::feed_run(e2.as_mut(), &run, false);
    let est2 = e2.estimate().unwrap();
    let down: u64 = est2.per_frequency.iter().map(|f| f.excluded()).sum();
    // A glitch agrees with no other frequency of its update: the peak choice leaves it
    // out (`bearings_no_peak`) before the robust loss would downweight it.
    let left_out = e2.stats().sine().unwrap().bearings_no_peak;
    assert!(
        down + left_out >= 15,
        "{down} bearings downweighted, {left_out} left out"
    );
    assert!(est
        .per_frequency
        .iter()
        .all(|f| f.in_combination && f.eta_in_range));
}

/// The share of 100 seeded runs of the default pass (orientations spread over +-20 deg)
/// whose 95% interval holds the truth, with `gps_noise_m` of GPS noise (configured too),
/// under the constant elevation model.
fn coverage(gps_noise_m: f64) -> f64 {
    let runs = 100;
    let mut inside = 0;
    for seed in 0..runs {
        let s = BearingScenario {
            seed: 1000 + seed,
            orientation_deg: -35.2 + ((seed * 37) % 41) as f64 - 20.0,
            gps_noise_m,
            ..BearingScenario::default()
        };
        let run = simulate_bearings(&Config::default(), &s);
        let mut c = sine_config(&s);
        c.orientation.gps_sigma_m = gps_noise_m;
        // The covariance of one model against the simulator's own error model; `auto`'s
        // interval also covers the height model's (99% and 100% here: these scenes are
        // all constant elevation), measured on time-domain runs instead (`evaluate`).
        c.orientation.elevation = crate::config::ElevationModel::Constant;
        let e = estimate_run(&c, &run).unwrap().unwrap();
        let [lo, hi] = e.ci95_deg.unwrap();
        let t = e.orientation_deg + wrap_deg(s.orientation_deg - e.orientation_deg);
        if lo <= t && t <= hi {
            inside += 1;
        }
    }
    100.0 * inside as f64 / runs as f64
}

#[test]
fn the_95_percent_interval_covers_the_truth_88_to_99_percent_of_the_time_without_gps_noise() {
    // 100 runs, seeded; measured 94% (92% before the lag's derivative was taken over
    // +-5 s).
    let pct = coverage(0.0);
    eprintln!("coverage without GPS noise {pct:.0}%");
    assert!((88.0..=99.0).contains(&pct), "coverage {pct}%");
}

#[test]
fn with_1_m_of_gps_noise_the_interval_covers_88_to_99_percent_of_the_time() {
    // 100 runs, seeded; measured 98% (94% before the lag's derivative was taken over
    // +-5 s). It was 85% while the track was the straight lines
    // between fixes: their kinks made the residual a wiggly function of the lag with
    // minima where emission times fall on fix times, which no covariance sees; the
    // smoothed track (`track::SMOOTH_S`) is smooth in the lag.
    let pct = coverage(1.0);
    eprintln!("coverage with 1 m GPS noise {pct:.0}%");
    assert!((88.0..=99.0).contains(&pct), "coverage {pct}%");
}

#[test]
#[ignore = "prints the README's comparison table: cargo test --lib comparison_table -- --ignored --nocapture"]
fn comparison_table() {
    println!("| scenario | sine error | sine 95% interval | paper error (side given) |");
    println!("|---|---|---|---|");
    for (name, s, side) in scenarios() {
        let run = simulate_bearings(&Config::default(), &s);
        let e = estimate_run(&sine_config(&s), &run).unwrap().unwrap();
        let [lo, hi] = e.ci95_deg.unwrap();
        let p = estimate_run(&paper_config(side), &run).unwrap();
        let perr = p.map_or("none".to_string(), |p| {
            format!("{:+.3} deg", error_deg(&p, s.orientation_deg))
        });
        println!(
            "| {name} | {:+.3} deg | [{:+.3}, {:+.3}] | {perr} |",
            error_deg(&e, s.orientation_deg),
            lo - s.orientation_deg,
            hi - s.orientation_deg
        );
    }
}

#[test]
fn one_refit_of_a_few_thousand_bearings_is_timed() {
    // 3 x 1200 bearings (40 min of 2 s updates) and 2400 fixes; the refit after one more
    // update is what the daemon pays per update.
    let s = BearingScenario {
        duration_s: 2400.0,
        speed_mps: 3.0,
        ..BearingScenario::default()
    };
    let run = simulate_bearings(&Config::default(), &s);
    let mut e = crate::orientation::from_config(&sine_config(&s)).unwrap();
    let (last, rest) = run.bearings.split_last().unwrap();
    for f in &run.fixes {
        e.add_fix(*f);
    }
    for b in rest {
        e.add_bearing(b);
    }
    assert!(e.estimate().is_some());
    e.add_bearing(last);
    let t = std::time::Instant::now();
    let est = e.estimate().unwrap();
    let dt = t.elapsed();
    eprintln!("one refit of {} bearings: {dt:?}", est.pairs);
    assert!(est.pairs > 3000);
}

#[test]
fn with_two_sources_the_peak_nearest_the_prediction_is_taken() {
    // Another ship louder than the one calibrated on in 30% of the updates. With
    // `bearing.sources = 2` MUSIC reports the calibrated ship as the weaker peak, and once
    // there is a fit the estimator takes the peak nearest its prediction; with one source
    // only the robust loss stands against the wrong bearings.
    let s = BearingScenario {
        interferer: Some(Interferer {
            route_m: vec![[1500.0, -300.0], [-500.0, -900.0]],
            speed_mps: 6.0,
            probability: 0.3,
        }),
        ..BearingScenario::default()
    };
    let mut two = sine_config(&s);
    two.bearing.sources = crate::config::Sources::Fixed(2);
    let run = simulate_bearings(&two, &s);
    let with_peaks = run
        .bearings
        .iter()
        .filter(|b| !b.other_peaks.as_slice().is_empty())
        .count();
    assert!(with_peaks > 120, "{with_peaks} bearings with a weaker peak");
    let mut e = crate::orientation::from_config(&two).unwrap();
    crate::simulate::bearing_level::feed_run(e.as_mut(), &run, true);
    let est = e.estimate().unwrap();
    let taken = e.stats().sine().unwrap().bearings_other_peak;
    let err = error_deg(&est, s.orientation_deg);
    let down: u64 = est.per_frequency.iter().map(|f| f.excluded()).sum();
    eprintln!("two sources: error {err:+.3} deg, {taken} weaker peaks taken of {with_peaks}, {down} downweighted");
    // All but the bearings before the first fit, and those while the first fits' lag is
    // still free over the whole -30 to +30 s window (with [0, 12] s it was held near; at
    // 30 s of track the lag is undetermined): measured 142 of 165.
    assert!(
        taken as f64 > 0.8 * with_peaks as f64,
        "{taken} of {with_peaks}"
    );
    assert!(err.abs() < 0.1, "error {err} deg");
    // Measured 21: the wrong-ship bearings of the early fits above, left to the robust
    // loss.
    assert!(down < 30, "{down} downweighted");

    // One source: no weaker peaks, the wrong bearings are left to the robust loss.
    let mut one = sine_config(&s);
    one.bearing.sources = crate::config::Sources::Fixed(1);
    let run1 = simulate_bearings(&one, &s);
    let mut e1 = crate::orientation::from_config(&one).unwrap();
    crate::simulate::bearing_level::feed_run(e1.as_mut(), &run1, false);
    let est1 = e1.estimate().unwrap();
    let down1: u64 = est1.per_frequency.iter().map(|f| f.excluded()).sum();
    // The other ship's bearings agree with no other frequency of their update (it is
    // louder on each frequency independently here): left out by the peak choice, or
    // downweighted by the robust loss.
    let left_out1 = e1.stats().sine().unwrap().bearings_no_peak;
    eprintln!(
        "one source: error {:+.3} deg, {down1} downweighted, {left_out1} left out",
        error_deg(&est1, s.orientation_deg)
    );
    assert!(
        down1 + left_out1 > 100,
        "{down1} downweighted, {left_out1} left out"
    );
}

/// Issue 17 item 3: on the first straight leg of the default pass (80 s) the lag is not
/// yet determined and the readout says to turn; after the turns it is determined, and with
/// the lever arm known the 0.1 deg target is met; with the default uncertainty of an
/// unmeasured arm it is not, and the readout says to measure the arm.
#[test]
fn the_readout_says_turn_on_the_first_leg_then_met_or_measure_the_lever_arm() {
    let s = BearingScenario::default();
    let run = simulate_bearings(&Config::default(), &s);
    let known = sine_config(&s);
    let t0 = run.bearings[0].timestamp_ns;
    let before = |t_ns: i64| t_ns - t0 < 80_000_000_000;
    let first_leg = crate::simulate::bearing_level::BearingRun {
        bearings: run
            .bearings
            .iter()
            .filter(|b| before(b.timestamp_ns))
            .cloned()
            .collect(),
        fixes: run
            .fixes
            .iter()
            .filter(|f| before(f.timestamp_ns))
            .copied()
            .collect(),
        true_lag_s: run.true_lag_s,
    };
    let progress = |c: &Config, r| {
        estimate_run(c, r)
            .unwrap()
            .unwrap()
            .progress
            .expect("a sine estimate has a progress")
    };
    let early = progress(&known, &first_leg);
    let end = progress(&known, &run);
    let mut unmeasured = known.clone();
    unmeasured.orientation.source_offset_sigma_m =
        Config::default().orientation.source_offset_sigma_m;
    let end_unmeasured = progress(&unmeasured, &run);
    eprintln!("first leg {early:?}\nend {end:?}\nend, arm unmeasured {end_unmeasured:?}");
    assert!(!early.lag_determined && !early.target_met, "{early:?}");
    assert!(early.advice().contains("turn"), "{}", early.advice());
    assert!(end.lag_determined && end.target_met, "{end:?}");
    assert!(
        end_unmeasured.lag_determined && !end_unmeasured.target_met,
        "{end_unmeasured:?}"
    );
    assert!(
        end_unmeasured.advice().contains("lever arm"),
        "{}",
        end_unmeasured.advice()
    );
}

/// One frequency of a pass carries another ship's bearings (a line tied to the wrong
/// ship, or two ships' tonals in one bin): its fit fails, its lag far off and its
/// interval tens of degrees wide. The estimate's lag and the lag's interval stay those
/// of the sound frequencies: the traffic estimator joins ships at their lags.
#[test]
fn a_failed_frequency_does_not_carry_the_lag() {
    let s = BearingScenario::default();
    // Two frequencies, as a ship's two lines: the peak choice cannot side with a third.
    let mut config = sine_config(&s);
    let two: Vec<f64> = config
        .bearing
        .frequencies_hz
        .iter()
        .take(2)
        .copied()
        .collect();
    config.bearing.frequencies_hz = two.into();
    let mut run = simulate_bearings(&config, &s);
    let other = simulate_bearings(
        &config,
        &BearingScenario {
            seed: 2,
            speed_mps: 5.0,
            route_m: vec![[1500.0, -300.0], [-500.0, -900.0]],
            ..s.clone()
        },
    );
    // Every other update of that frequency the other ship's bearing, as MUSIC gives the
    // louder of two tonals in one bin.
    let bad = run.bearings[1].frequency_hz;
    let mut k = 0;
    run.bearings.retain(|b| {
        k += usize::from(b.frequency_hz == bad);
        b.frequency_hz != bad || k % 2 == 0
    });
    let mut k = 0;
    run.bearings.extend(other.bearings.iter().filter(|b| {
        k += usize::from(b.frequency_hz == bad);
        b.frequency_hz == bad && k % 2 == 1
    }));
    // In the chain's order: by update, then as configured.
    run.bearings
        .sort_by_key(|b| (b.timestamp_ns, u8::from(b.frequency_hz == bad)));
    let e = estimate_run(&config, &run).unwrap().unwrap();
    let failed = e
        .per_frequency
        .iter()
        .find(|f| f.frequency_hz == bad)
        .unwrap();
    let [lo, hi] = failed.ci95_deg.unwrap();
    // Measured: -76.8 deg, [-136.8, -16.8], lag 24.0 s (true 2.1).
    assert!(hi - lo > 20.0, "{failed:?}");
    assert!((failed.lag_s - run.true_lag_s).abs() > 10.0, "{failed:?}");
    // Measured: lag 2.254 +- 0.207 s (the sound pair's 2.149 +- 0.128), orientation error
    // -0.063 deg. A plain mean of the two lags was 13.1 s, their median half-width
    // tens of seconds.
    let p = e.progress.unwrap();
    assert!((e.lag_s - run.true_lag_s).abs() < 0.45, "{}", e.lag_s);
    assert!(p.lag_ci95_s < 0.6, "{p:?}");
    let err = error_deg(&e, s.orientation_deg);
    let [lo, hi] = e.ci95_deg.unwrap();
    assert!(err.abs() < 0.18, "{err}");
    assert!(
        lo <= s.orientation_deg && s.orientation_deg <= hi,
        "{lo} {hi}"
    );
}
