//! The line chain on the physics simulator's default run (the ship's tonals at 444, 666
//! and 702 Hz on its three legs past the array, then holding station), against the
//! Doppler shift computed here from the scenario's route: f0 / (1 + rdot / c) at the
//! subarray's centre, rdot the range rate at the emission time.

use std::collections::BTreeMap;

use super::*;
use crate::lines::{LineBearings, LinePoint};
use crate::simulate::{Scenario, ScenarioRun};

/// The scenario's source at GPS time `t` (seconds from its start): along the route's
/// polyline at its speed, held at both ends, lifted to the elevation seen from sensor 0.
fn source(s: &Scenario, t: f64) -> [f64; 3] {
    let mut along = (s.ship.speed_mps * t).max(0.0);
    let mut p = s.ship.route_m[0];
    for w in s.ship.route_m.windows(2) {
        let leg = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        let k = (along / leg).min(1.0);
        p = [
            w[0][0] + k * (w[1][0] - w[0][0]),
            w[0][1] + k * (w[1][1] - w[0][1]),
        ];
        along -= leg;
        if along <= 0.0 {
            break;
        }
    }
    let up = p[0].hypot(p[1]) * s.elevation_deg.to_radians().tan();
    [p[0], p[1], up]
}

/// GPS times at which the ship turns or stops: its speed changes.
fn turns(s: &Scenario) -> Vec<f64> {
    let mut along = 0.0;
    let mut out = Vec::new();
    for w in s.ship.route_m.windows(2) {
        along += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        out.push(along / s.ship.speed_mps);
    }
    out
}

/// The emission time of the wave reaching `centre` at GPS time `arrival`.
fn emission(s: &Scenario, centre: [f64; 2], c: f64, arrival: f64) -> f64 {
    let range = |t: f64| {
        let p = source(s, t);
        (p[0] - centre[0]).hypot(p[1] - centre[1]).hypot(p[2])
    };
    let mut t = arrival - range(arrival) / c;
    for _ in 0..50 {
        t = arrival - range(t) / c;
    }
    t
}

#[test]
fn the_default_run_s_three_lines_follow_their_doppler_shifts() {
    let mut config = Config::default();
    config.array.channels = config.array.sensors;
    config.bearing.frequencies_hz = crate::config::Frequencies::Auto;
    let s = Scenario::default();
    let mut run = ScenarioRun::new(&config, &s).unwrap();
    run.set_knot_samples(crate::simulate::EVALUATION_KNOT_SAMPLES);
    let (fs, ch) = (run.sample_rate_hz, run.channels);
    let mut chain = LineBearings::new(&config.array, &config.bearing, fs).unwrap();

    // The lines' points as each period finds them, by id.
    let mut lines: BTreeMap<u32, Vec<LinePoint>> = BTreeMap::new();
    let (mut interleaved, mut frame) = (vec![0f32; 4096 * ch], vec![0f32; 4096 * ch]);
    let (mut done, mut periods, mut bearings) = (0u64, 0u64, Vec::new());
    while done < run.samples {
        let n = (run.samples - done).min(4096) as usize;
        run.fill(done, &mut interleaved[..n * ch]);
        for (k, sample) in interleaved[..n * ch].chunks_exact(ch).enumerate() {
            for (c, &x) in sample.iter().enumerate() {
                frame[c * n + k] = x;
            }
        }
        let view = FrameView {
            timestamp_ns: run.start_ns + crate::base::time::sample_time_ns(0, done, fs),
            sample_rate_hz: fs,
            channels: ch,
            first_channel: 0,
            samples_per_channel: n,
            samples: &frame[..n * ch],
        };
        chain.process(&view, &mut bearings).unwrap();
        if chain.lofar().stats().periods > periods {
            periods = chain.lofar().stats().periods;
            for line in chain.lines() {
                let last = line.last();
                let points = lines.entry(line.id()).or_default();
                if points.last() != Some(&last) {
                    points.push(last);
                }
            }
        }
        done += n as u64;
    }

    // The truth: the mean over each period of the Doppler-shifted tonal at the centre.
    let a = &config.array;
    let (c, alpha) = (a.sound_speed_mps, s.orientation_deg.to_radians());
    let centre = [a.centre_m() * alpha.sin(), a.centre_m() * alpha.cos()];
    let turns = turns(&s);
    let truth = |f0: f64, t_acquisition: f64| -> Option<f64> {
        let half = 0.5 * config.bearing.lofar_integration_s;
        let arrival = |t: f64| t - s.clock_offset_s;
        let (first, last) = (
            emission(&s, centre, c, arrival(t_acquisition - half)),
            emission(&s, centre, c, arrival(t_acquisition + half)),
        );
        // Periods over a turn or the stop mix two Doppler shifts: left out.
        if turns.iter().any(|&w| w > first - 1.0 && w < last + 1.0) {
            return None;
        }
        let steps = 32;
        let mut sum = 0.0;
        for k in 0..steps {
            let t = t_acquisition - half + (k as f64 + 0.5) * 2.0 * half / steps as f64;
            let (t_e, dt) = (emission(&s, centre, c, arrival(t)), 1e-3);
            let r = |t: f64| {
                let p = source(&s, t);
                (p[0] - centre[0]).hypot(p[1] - centre[1]).hypot(p[2])
            };
            let rdot = (r(t_e + dt) - r(t_e - dt)) / (2.0 * dt);
            sum += f0 / (1.0 + rdot / c);
        }
        Some(sum / steps as f64)
    };
    let tonals: Vec<f64> = s.tonals.iter().map(|t| t.frequency_hz).collect();
    let mut worst = 0.0f64;
    let mut found = [0usize; 3];
    let mut compared = 0;
    for (id, points) in &lines {
        // Every line is one of the tonals: the nearest at its first point.
        let t0 = (points[0].time_ns - run.start_ns) as f64 * 1e-9;
        let (k, off) = tonals
            .iter()
            .enumerate()
            .map(|(k, &f0)| {
                (
                    k,
                    (truth(f0, t0).unwrap_or(f0) - points[0].frequency_hz).abs(),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("three tonals");
        // 7 m/s shifts 702 Hz by at most 3.3 Hz.
        assert!(
            off < 4.0,
            "line {id} at {} Hz is none of the tonals",
            points[0].frequency_hz
        );
        found[k] += 1;
        for p in points {
            let t = (p.time_ns - run.start_ns) as f64 * 1e-9;
            if let Some(f) = truth(tonals[k], t) {
                let error = (p.frequency_hz - f).abs();
                assert!(
                    error < 0.1,
                    "line {id} at {t} s: {} Hz vs {f}",
                    p.frequency_hz
                );
                worst = worst.max(error);
                compared += 1;
            }
        }
    }
    let stats = chain.tracker().stats();
    eprintln!(
        "scenario: lines {found:?} ({:?}), {compared} points, worst {worst:.4} Hz, {} bearings",
        stats,
        bearings.len()
    );
    // Measured: each tonal one line for the whole run (through both turns and the stop),
    // 129 points compared, the worst 0.0065 Hz off; 3 detections in each of 50 periods.
    assert_eq!(found, [1, 1, 1]);
    assert!(compared >= 3 * 40, "{compared}");
    assert!(worst < 0.02, "{worst} Hz");
    assert_eq!(stats.lines_confirmed, 3, "no line but the tonals'");
    assert_eq!(
        stats.detections,
        3 * stats.periods,
        "no detection but the tonals'"
    );
    // Bearings from the fourth period's first window (24 s) to the end: 188 windows each.
    assert_eq!(bearings.len(), 3 * 188);
}
