//! The simulator against values computed here from the geometry alone: slant ranges to
//! each sensor, emission times by bisection, hand-derived fix times and route positions.

use std::f64::consts::TAU;
use std::path::Path;

use super::*;
use crate::config::Config;

/// 2026-06-01T10:00:00Z (the default start_utc) as Unix ns: 20605 days to 2026-06-01.
const START_NS: i64 = (20_605 * 86_400 + 10 * 3600) * 1_000_000_000;

/// The default array cut to 6 channels with subarray sensor 0 on channel 1, so that
/// channel 0 sits at m = -1 (d = 1 m, c = 1480 m/s from the default config).
pub(super) fn small_config() -> Config {
    let mut config = Config::default();
    config.array.channels = 6;
    config.array.first_channel = 1;
    config.array.sensors = 5;
    config.bearing.smoothing_subarrays = 2;
    config.validate("test").expect("small config is valid");
    config
}

/// Two seconds at 4096 Hz of the default scenario.
pub(super) fn short_scenario() -> Scenario {
    Scenario {
        duration_s: 2.0,
        sample_rate_hz: 4096.0,
        ..Scenario::default()
    }
}

/// Amplitude at 1 km of a tonal, from the scenario's definition of SNR: A^2 / 2 over
/// noise_rms^2 is 10^(snr / 10).
pub(super) fn amplitude_at_1km(s: &Scenario, tonal: usize) -> f64 {
    (2.0 * s.noise_rms.powi(2) * 10f64.powf(s.tonals[tonal].snr_db_at_1km / 10.0)).sqrt()
}

/// Slant range from the ship at horizontal position `p` to the sensor `along_m` along the
/// axis of orientation `alpha_deg`, the ship held at height |p| tan(psi) above the array.
fn slant_range(p: [f64; 2], along_m: f64, alpha_deg: f64, psi_deg: f64) -> f64 {
    let (u, v) = (alpha_deg.to_radians().sin(), alpha_deg.to_radians().cos());
    let height = (p[0] * p[0] + p[1] * p[1]).sqrt() * psi_deg.to_radians().tan();
    let (dx, dy) = (p[0] - along_m * u, p[1] - along_m * v);
    (dx * dx + dy * dy + height * height).sqrt()
}

/// Emission time t with t + r(t) / c = arrival, by bisection (t + r/c increases in t
/// while the source is slower than sound).
pub(super) fn emission_by_bisection(range_at: impl Fn(f64) -> f64, arrival: f64, c: f64) -> f64 {
    let (mut lo, mut hi) = (arrival - 100.0, arrival);
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return mid;
        }
        if mid + range_at(mid) / c < arrival {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

/// Interleaved samples of a 32-bit float WAV and its spec.
fn read_wav(path: &Path) -> (hound::WavSpec, Vec<f32>) {
    let mut reader = hound::WavReader::open(path).expect("frames.wav opens");
    let spec = reader.spec();
    let samples = reader
        .samples::<f32>()
        .collect::<Result<Vec<_>, _>>()
        .expect("frames.wav reads");
    (spec, samples)
}

fn read_truth(path: &Path) -> Truth {
    serde_json::from_str(&std::fs::read_to_string(path).expect("truth.json reads"))
        .expect("truth.json parses as Truth")
}

#[test]
fn truth_json_round_trips_and_describes_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let config = small_config();
    let mut s = short_scenario();
    // Acquisition behind GPS by 1 s: the ship is already moving during the recording.
    s.clock_offset_s = -1.0;
    let summary = simulate(&config, &s, dir.path()).unwrap();
    let truth = read_truth(&summary.truth_path);
    assert_eq!(truth, summary.truth);

    assert_eq!(truth.orientation_deg, -35.2);
    assert_eq!(truth.elevation_deg, 12.6);
    assert!((truth.eta - 0.975_916_762).abs() < 1e-9, "{}", truth.eta);
    assert_eq!(truth.clock_offset_s, -1.0);
    assert_eq!(truth.start_ns, START_NS);
    assert_eq!(truth.samples_per_channel, 8192);
    assert_eq!(truth.channels, 6);
    assert_eq!(truth.sample_rate_hz, 4096.0);
    assert_eq!(truth.scenario, s);
    assert_eq!(truth.tonal_phases_rad.len(), 3);
    assert!(truth
        .tonal_phases_rad
        .iter()
        .all(|p| (0.0..TAU).contains(p)));

    let (spec, samples) = read_wav(&summary.frames_path);
    assert_eq!((spec.channels, spec.sample_rate), (6, 4096));
    assert_eq!(spec.sample_format, hound::SampleFormat::Float);
    assert_eq!(samples.len(), 8192 * 6);

    // Travel time to sensor 0: the range falls monotonically over these 2 s (the ship
    // heads from (-200, 900) towards (500, 750)), so the first sample has the largest
    // and the last the smallest. Route leg: 7 m/s along (700, -150) / |(700, -150)|.
    let leg = [700.0 / 715.891_053_2, -150.0 / 715.891_053_2];
    let ship = |t: f64| {
        let s = 7.0 * t.max(0.0);
        [-200.0 + s * leg[0], 900.0 + s * leg[1]]
    };
    let travel = |arrival: f64| {
        let range = |t| slant_range(ship(t), 0.0, -35.2, 12.6);
        arrival - emission_by_bisection(range, arrival, 1480.0)
    };
    let first = travel(1.0);
    let last = travel(1.0 + 8191.0 / 4096.0);
    assert!((truth.travel_time_max_s - first).abs() < 1e-9, "{first}");
    assert!((truth.travel_time_min_s - last).abs() < 1e-9, "{last}");
    // ~944.7 m / 1480 m/s at the start.
    assert!((first - 0.6383).abs() < 1e-3);
    assert!(last < first - 0.003 && truth.travel_time_mean_s > last);
    assert!(truth.travel_time_mean_s < first);
}

/// One tonal at 400 Hz from a ship stationary 20 km away, at n.e = 0.6 on the right of
/// the axis, alpha 30 deg, psi 20 deg; noise 1e-7 against an amplitude of ~0.7.
fn far_stationary_scenario() -> Scenario {
    let mut s = short_scenario();
    s.duration_s = 1.0;
    s.orientation_deg = 30.0;
    s.elevation_deg = 20.0;
    s.clock_offset_s = 0.4;
    s.noise_rms = 1e-7;
    let (u, v) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    // e = 0.6 n + 0.8 n_right, n_right = (v, -u).
    let e = [0.6 * u + 0.8 * v, 0.6 * v - 0.8 * u];
    s.ship.speed_mps = 0.0;
    s.ship.route_m = vec![[20_000.0 * e[0], 20_000.0 * e[1]]];
    s.tonals = vec![Tonal {
        frequency_hz: 400.0,
        snr_db_at_1km: 160.0,
    }];
    s
}

#[test]
fn stationary_far_tonal_matches_the_closed_form_per_sensor() {
    let dir = tempfile::tempdir().unwrap();
    let config = small_config();
    let s = far_stationary_scenario();
    let summary = simulate(&config, &s, dir.path()).unwrap();
    let (_, x) = read_wav(&summary.frames_path);
    let phase = summary.truth.tonal_phases_rad[0];
    let p = s.ship.route_m[0];
    let (f, c, fs) = (400.0, 1480.0, 4096.0);
    let a1 = amplitude_at_1km(&s, 0);
    assert!((a1 - 14.142_135_6).abs() < 1e-6);

    for ch in 0..6 {
        let along = ch as f64 - 1.0; // d = 1 m, sensor 0 on channel 1
        let r = slant_range(p, along, 30.0, 20.0);
        let amplitude = a1 * 1000.0 / r;
        for k in [0usize, 1, 1000, 2047, 4095] {
            // GPS time of sample k: acquisition time minus the clock offset.
            let t = k as f64 / fs - 0.4;
            let expected = amplitude * (TAU * f * (t - r / c) + phase).cos();
            let got = f64::from(x[k * 6 + ch]);
            assert!(
                (got - expected).abs() < 1e-4 * amplitude,
                "channel {ch} sample {k}: {got} vs {expected}"
            );
        }
    }
    // Slant range to sensor 0 over c: 20 km / cos(20 deg) / 1480 m/s.
    let travel = 20_000.0 / 20f64.to_radians().cos() / c;
    assert!((summary.truth.travel_time_mean_s - travel).abs() < 1e-9);

    // The phase of each channel at 400 Hz over exactly 400 cycles (4096 samples); the
    // channels must lead sensor 0 by 2 pi f m d xi cos(psi) / c (xi = 0.6 > 0: higher
    // sensors lead). The far-field curvature error is < 5e-4 rad here.
    let bin = |ch: usize| {
        let (mut re, mut im) = (0.0, 0.0);
        for k in 0..4096 {
            let w = TAU * f * k as f64 / fs;
            re += f64::from(x[k * 6 + ch]) * w.cos();
            im -= f64::from(x[k * 6 + ch]) * w.sin();
        }
        im.atan2(re)
    };
    let reference = bin(1);
    let step = TAU * f * 1.0 * 0.6 * 20f64.to_radians().cos() / c;
    assert!((step - 0.957_5).abs() < 1e-3, "{step}");
    for ch in 0..6 {
        let m = ch as f64 - 1.0;
        // Compared modulo 2 pi: m = 4 leads by 3.83 rad. m = -1..3 stay within +-pi, so
        // the sign of the lead is checked too.
        let lead = bin(ch) - reference;
        let off = (lead - m * step + TAU / 2.0).rem_euclid(TAU) - TAU / 2.0;
        assert!(off.abs() < 2e-3, "channel {ch}: {lead} vs {}", m * step);
        if (1.0..=3.0).contains(&m) {
            assert!(
                lead > 0.0 && (lead - m * step).abs() < 2e-3,
                "channel {ch}: {lead}"
            );
        }
    }
}

/// The short scenario, nearly noiseless, the ship at 10 m/s, the acquisition 0.9 s behind
/// GPS (its route and tonals the caller's).
fn quiet_fast_scenario() -> Scenario {
    let mut s = short_scenario();
    s.orientation_deg = -35.2;
    s.elevation_deg = 12.0;
    s.clock_offset_s = -0.9;
    s.noise_rms = 1e-7;
    s.ship.speed_mps = 10.0;
    s
}

#[test]
fn moving_ship_matches_emission_times_solved_here() {
    let dir = tempfile::tempdir().unwrap();
    let config = small_config();
    // Acquisition 0.9 s behind GPS: the emission times fall on the moving leg, and a
    // wrong sign of the offset would put them 1.8 s off (18 m of ship motion).
    let mut s = quiet_fast_scenario();
    s.ship.route_m = vec![[-200.0, 500.0], [600.0, 500.0]];
    s.tonals = vec![
        Tonal {
            frequency_hz: 300.0,
            snr_db_at_1km: 160.0,
        },
        Tonal {
            frequency_hz: 520.0,
            snr_db_at_1km: 154.0,
        },
    ];
    let summary = simulate(&config, &s, dir.path()).unwrap();
    let (_, x) = read_wav(&summary.frames_path);
    let phases = &summary.truth.tonal_phases_rad;
    let a = [amplitude_at_1km(&s, 0), amplitude_at_1km(&s, 1)];
    let ship = |t: f64| [-200.0 + 10.0 * t.clamp(0.0, 80.0), 500.0];

    for ch in 0..6 {
        let along = ch as f64 - 1.0;
        let range = |t: f64| slant_range(ship(t), along, -35.2, 12.0);
        for k in [0usize, 3, 2500, 5000, 8191] {
            let arrival = k as f64 / 4096.0 + 0.9;
            let t_e = emission_by_bisection(range, arrival, 1480.0);
            assert!(t_e > 0.3, "on the moving leg: {t_e}");
            let spreading = 1000.0 / range(t_e);
            let expected: f64 = [300.0, 520.0]
                .iter()
                .enumerate()
                .map(|(i, f)| a[i] * spreading * (TAU * f * t_e + phases[i]).cos())
                .sum();
            let scale = (a[0] + a[1]) * spreading;
            let got = f64::from(x[k * 6 + ch]);
            assert!(
                (got - expected).abs() < 1e-4 * scale,
                "channel {ch} sample {k}: {got} vs {expected}"
            );
        }
    }
}

/// Fields of `$...*HH` sentences of one type, checksum checked here.
fn sentences<'a>(text: &'a str, kind: &str) -> Vec<&'a str> {
    text.lines()
        .filter(|l| l.get(3..6) == Some(kind))
        .inspect(|l| {
            let star = l.rfind('*').unwrap();
            let sum = l[1..star].bytes().fold(0u8, |a, b| a ^ b);
            assert_eq!(u8::from_str_radix(&l[star + 1..], 16), Ok(sum), "{l}");
        })
        .collect()
}

#[test]
fn track_follows_the_route_in_gps_time() {
    let dir = tempfile::tempdir().unwrap();
    let config = small_config();
    let mut s = short_scenario();
    s.duration_s = 3.0;
    s.clock_offset_s = 1.3;
    s.fix_interval_s = 0.5;
    s.gps_noise_m = 0.2;
    s.ship.speed_mps = 10.0;
    s.ship.route_m = vec![[-200.0, 500.0], [-190.0, 500.0], [-190.0, 530.0]];
    let summary = simulate(&config, &s, dir.path()).unwrap();
    let text = std::fs::read_to_string(&summary.track_path).unwrap();
    assert!(text.ends_with("\r\n"));

    // The WAV spans GPS seconds [-1.3, 8191/4096 + 1.7 - 3] = [-1.3, 1.6998] from
    // start_utc; fixes fall on the 0.5 s grid inside it.
    let fix_times = [-1.0, -0.5, 0.0, 0.5, 1.0, 1.5];
    // East along the first leg for 1 s, then North; held at (-200, 500) before GPS 0.
    let route_at = |t: f64| match t {
        t if t <= 0.0 => [-200.0, 500.0],
        t if t <= 1.0 => [-200.0 + 10.0 * t, 500.0],
        t => [-190.0, 500.0 + 10.0 * (t - 1.0).min(3.0)],
    };
    let frame = crate::base::geo::EnuFrame::new(54.6, 18.8, 0.0);
    let rmc = sentences(&text, "RMC");
    let gga = sentences(&text, "GGA");
    assert_eq!(rmc.len(), fix_times.len());
    assert_eq!(gga.len(), fix_times.len());
    assert_eq!(summary.truth.fixes, fix_times.len());
    assert_eq!(text.lines().count(), 2 * fix_times.len());

    let mut previous_ns = None;
    for (i, line) in rmc.iter().enumerate() {
        let Ok(nmea::ParseResult::RMC(r)) = nmea::parse_str(line) else {
            panic!("not an RMC: {line}");
        };
        let stamp = r.fix_date.unwrap().and_time(r.fix_time.unwrap()).and_utc();
        let ns = stamp.timestamp_nanos_opt().unwrap();
        assert_eq!(ns, START_NS + (fix_times[i] * 1e9) as i64, "{line}");
        if let Some(p) = previous_ns {
            assert_eq!(ns - p, 500_000_000);
        }
        previous_ns = Some(ns);
        let enu = frame.to_enu(r.lat.unwrap(), r.lon.unwrap(), 0.0);
        let want = route_at(fix_times[i]);
        let error = (enu[0] - want[0]).hypot(enu[1] - want[1]);
        assert!(error < 5.0 * 0.2, "fix {i}: {enu:?} vs {want:?}");

        let Ok(nmea::ParseResult::GGA(g)) = nmea::parse_str(gga[i]) else {
            panic!("not a GGA: {}", gga[i]);
        };
        assert_eq!(g.fix_time, r.fix_time);
        assert_eq!((g.latitude, g.longitude), (r.lat, r.lon));
    }
    // Held before GPS 0: speed 0 and no course; then 10 m/s = 19.44 kn East, then North.
    let fields = |i: usize| rmc[i].split(',').collect::<Vec<_>>();
    assert_eq!((fields(0)[7], fields(0)[8]), ("0.00", ""));
    assert_eq!((fields(3)[7], fields(3)[8]), ("19.44", "90.00"));
    assert_eq!((fields(5)[7], fields(5)[8]), ("19.44", "0.00"));
}

/// Pearson correlation of two channels' samples.
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

fn channel(x: &[f32], channels: usize, ch: usize) -> Vec<f64> {
    x.iter()
        .skip(ch)
        .step_by(channels)
        .map(|&v| f64::from(v))
        .collect()
}

#[test]
fn same_seed_same_files_other_seed_other_noise() {
    let config = small_config();
    let mut s = short_scenario();
    // Tonals 100 dB under the noise at 1 km: the samples are the noise.
    for t in &mut s.tonals {
        t.snr_db_at_1km = -100.0;
    }
    let run = |s: &Scenario| {
        let dir = tempfile::tempdir().unwrap();
        let summary = simulate(&config, s, dir.path()).unwrap();
        let bytes = [
            &summary.frames_path,
            &summary.track_path,
            &summary.truth_path,
        ]
        .map(|p| std::fs::read(p).unwrap());
        (bytes, summary.truth)
    };
    let (a, truth_a) = run(&s);
    let (b, _) = run(&s);
    assert_eq!(a, b);

    // The GPS noise draws from its own stream: the frames do not change with it.
    let mut g = s.clone();
    g.gps_noise_m = 3.0;
    let (gb, _) = run(&g);
    assert_eq!(gb[0], a[0]);
    assert_ne!(gb[1], a[1]);

    let mut other = s.clone();
    other.seed = s.seed + 1000;
    let (c, truth_c) = run(&other);
    assert_ne!(c[0], a[0]);
    assert_ne!(c[1], a[1]);
    assert_ne!(truth_a.tonal_phases_rad, truth_c.tonal_phases_rad);

    let samples = |bytes: &[u8]| {
        hound::WavReader::new(std::io::Cursor::new(bytes))
            .unwrap()
            .samples::<f32>()
            .collect::<Result<Vec<_>, _>>()
            .unwrap()
    };
    let (xa, xc) = (samples(&a[0]), samples(&c[0]));
    // 8192 samples: the RMS is within 3 % of noise_rms (~4 standard errors) and
    // independent series correlate below 0.05 (~4.5 standard errors).
    for x in [&xa, &xc] {
        for ch in 0..6 {
            let v = channel(x, 6, ch);
            let rms = (v.iter().map(|y| y * y).sum::<f64>() / v.len() as f64).sqrt();
            assert!((rms / 0.01 - 1.0).abs() < 0.03, "channel {ch}: rms {rms}");
        }
        assert!(correlation(&channel(x, 6, 0), &channel(x, 6, 1)).abs() < 0.05);
    }
    assert!(correlation(&channel(&xa, 6, 2), &channel(&xc, 6, 2)).abs() < 0.05);
}

pub(super) fn invalid_key(e: &ScenarioError) -> &str {
    match e {
        ScenarioError::Invalid { key, .. } => key,
        other => panic!("expected an invalid value, got {other}"),
    }
}

#[test]
fn bad_scenario_keys_are_named() {
    let unknown = format!("bogus_knob = 1\n{DEFAULT_SCENARIO_TOML}");
    let e = Scenario::from_toml_str(&unknown, "t.toml").unwrap_err();
    assert!(matches!(e, ScenarioError::Parse { .. }), "{e}");
    assert!(e.to_string().contains("bogus_knob"), "{e}");
    assert!(e.to_string().contains("t.toml"), "{e}");

    let in_ship = DEFAULT_SCENARIO_TOML.replace("[ship]\n", "[ship]\nhull_colour = 2\n");
    let e = Scenario::from_toml_str(&in_ship, "t.toml").unwrap_err();
    assert!(e.to_string().contains("hull_colour"), "{e}");

    let negative = DEFAULT_SCENARIO_TOML.replace("duration_s = 400.0", "duration_s = -5.0");
    assert_ne!(negative, DEFAULT_SCENARIO_TOML);
    let e = Scenario::from_toml_str(&negative, "t.toml").unwrap_err();
    assert_eq!(invalid_key(&e), "duration_s");
    assert!(e.to_string().contains("`duration_s`"), "{e}");

    // The same through a file.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, &negative).unwrap();
    let e = Scenario::load(&path).unwrap_err();
    assert_eq!(invalid_key(&e), "duration_s");
    assert!(e.to_string().contains("bad.toml"), "{e}");
    assert!(matches!(
        Scenario::load(&dir.path().join("missing.toml")),
        Err(ScenarioError::Read { .. })
    ));

    // Zero noise would silence the tonals (their SNR is relative to it).
    let silent = DEFAULT_SCENARIO_TOML.replace("noise_rms = 0.01", "noise_rms = 0.0");
    let e = Scenario::from_toml_str(&silent, "t.toml").unwrap_err();
    assert_eq!(invalid_key(&e), "noise_rms");

    let high = DEFAULT_SCENARIO_TOML.replace("frequency_hz = 702.0", "frequency_hz = 2048.0");
    let e = Scenario::from_toml_str(&high, "t.toml").unwrap_err();
    assert_eq!(invalid_key(&e), "tonals[2].frequency_hz");

    // Values only simulate can check, against the config.
    let dir = tempfile::tempdir().unwrap();
    let mut s = short_scenario();
    s.sample_rate_hz = 4096.5;
    let e = simulate(&small_config(), &s, dir.path()).unwrap_err();
    assert!(e.to_string().contains("`sample_rate_hz`"), "{e}");
    let mut s = short_scenario();
    s.ship.speed_mps = 90.0;
    s.elevation_deg = 60.0; // the source moves at 180 m/s > 148 m/s
    let e = simulate(&small_config(), &s, dir.path()).unwrap_err();
    assert!(
        matches!(&e, SimulateError::Unsupported { key, .. } if key == "ship.speed_mps"),
        "{e}"
    );
}

#[test]
fn interpolated_emission_times_match_the_exact_ones_through_a_corner() {
    // The evaluation's knots (`set_knot_samples(16)`): emission times solved every 16
    // samples and interpolated between, against emission times solved here by
    // bisection, on a route that turns 90 degrees in the middle of the run (where the
    // range rate jumps and the interpolation is worst).
    let config = small_config();
    let mut s = quiet_fast_scenario();
    s.ship.route_m = vec![[-200.0, 500.0], [-186.0, 500.0], [-186.0, 530.0]];
    s.tonals = vec![Tonal {
        frequency_hz: 700.0,
        snr_db_at_1km: 160.0,
    }];
    let mut run = ScenarioRun::new(&config, &s).unwrap();
    run.set_knot_samples(16);
    let samples = run.samples as usize;
    let mut x = vec![0f32; samples * 6];
    run.fill(0, &mut x);
    let phase = run.truth().tonal_phases_rad[0];
    let a = amplitude_at_1km(&s, 0);
    let ship = |t: f64| {
        let d = 10.0 * t.clamp(0.0, 4.4);
        if d <= 14.0 {
            [-200.0 + d, 500.0]
        } else {
            [-186.0, 500.0 + d - 14.0]
        }
    };
    // (away from the corner, within 10 ms of its emission time)
    let (mut worst, mut worst_corner) = (0.0f64, 0.0f64);
    for ch in 0..6 {
        let along = ch as f64 - 1.0;
        let range = |t: f64| slant_range(ship(t), along, -35.2, 12.0);
        for k in (0..samples).step_by(7) {
            let arrival = k as f64 / 4096.0 + 0.9;
            let t_e = emission_by_bisection(range, arrival, 1480.0);
            let spreading = 1000.0 / range(t_e);
            let expected = a * spreading * (TAU * 700.0 * t_e + phase).cos();
            let got = f64::from(x[k * 6 + ch]);
            let e = (got - expected).abs() / (a * spreading);
            if (t_e - 1.4).abs() < 0.01 {
                worst_corner = worst_corner.max(e);
            } else {
                worst = worst.max(e);
            }
        }
    }
    // Relative to the tonal's amplitude, i.e. radians of phase at 700 Hz. Measured: 9.7e-7
    // elsewhere (the interpolation's t_e'' h^2 / 8 and the f32 rounding), 0.023 within 4 ms of the corner, where the range
    // rate jumps by 10 m/s: |dr'| h / (4 c) = 6.6e-6 s of emission time for knots
    // h = 3.9 ms apart.
    assert!(worst < 3e-6, "worst relative error {worst}");
    assert!(worst_corner < 0.07, "at the corner {worst_corner}");
}
