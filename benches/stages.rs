//! The bearing chain stage by stage, and whole, on the reference workload: 64
//! channels at 8192 Hz, 2 s updates, a 23-sensor subarray, rank-5 smoothing with
//! forward-backward averaging, three frequencies (444, 666, 702 Hz). Inputs are seeded, so
//! every run measures the same numbers. Sizes are in the benchmark names.
//!
//! `traffic_estimator/*` is the traffic estimator at bearing level (no DSP) on the traffic
//! workload's five ships and twenty lines (`sonorient::benchmark::traffic_scene`).
//!
//! `cargo bench --bench stages`; the README's Performance section quotes the results.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{RngExt, SeedableRng};
use sonorient::base::frame::FrameView;
use sonorient::bearing::BearingProcessor;
use sonorient::benchmark::reference_config;
use sonorient::benchmark::traffic_scene::{traffic_config, traffic_inputs, TrafficInputs};
use sonorient::dsp::covariance::CovarianceStage;
use sonorient::dsp::eigen::HermitianEigen;
use sonorient::dsp::music::MusicScanner;
use sonorient::dsp::spectrum::{SnapshotSpectrum, SpectrumMethod};
use sonorient::dsp::C64;
use sonorient::lines::{LineBearing, LineBearings};
use sonorient::traffic::TrafficEstimator;

const FS: f64 = 8192.0;
const CHANNELS: usize = 64;
const FREQUENCIES: [f64; 3] = [444.0, 666.0, 702.0];

// The reference config (`sonorient::benchmark::reference_config`): the shipped defaults
// (M = 23, L = 5, fb, lambda = 0.4, three frequencies, 2 s updates, 0.125 s snapshots) on
// a 64-channel array.

/// `samples` per channel of `channels`, channel-major: the three tonals as a plane wave
/// from xi = 0.3 plus seeded white noise, as f32 like the wire.
fn frames(channels: usize, samples: usize, seed: u64) -> Vec<f32> {
    tone_frames(channels, samples, seed, &FREQUENCIES)
}

/// As [`frames`], of the tonals `frequencies`.
fn tone_frames(channels: usize, samples: usize, seed: u64, frequencies: &[f64]) -> Vec<f32> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut out = vec![0f32; channels * samples];
    for c in 0..channels {
        let lead = c as f64 * 0.3 / 1480.0;
        for s in 0..samples {
            let t = s as f64 / FS + lead;
            let tones: f64 = frequencies
                .iter()
                .map(|f| (2.0 * std::f64::consts::PI * f * t).cos())
                .sum();
            out[c * samples + s] = (0.1 * tones + rng.random::<f64>() - 0.5) as f32;
        }
    }
    out
}

fn spectrum(c: &mut Criterion) {
    let mut group = c.benchmark_group("spectrum_snapshot");
    let (snap, sensors) = (1024, 23);
    let data = frames(sensors, snap, 1);
    for bins in [3usize, 8, 16] {
        let freqs: Vec<f64> = (0..bins).map(|i| 400.0 + 40.0 * i as f64).collect();
        for method in [SpectrumMethod::Direct, SpectrumMethod::Fft] {
            let mut stage =
                SnapshotSpectrum::with_method(snap, snap, FS, &freqs, sensors, method).unwrap();
            let mut out = vec![C64::new(0.0, 0.0); bins * sensors];
            let name = format!("{method:?}/23ch_1024pt_{bins}bins");
            group.bench_function(BenchmarkId::from_parameter(name), |b| {
                b.iter(|| assert!(stage.process(&data, &mut out)))
            });
        }
    }
    group.finish();
}

/// One update's covariance work for one frequency: 16 snapshots of 23 sensors into the
/// sample covariance, remembering factor, forward-backward and rank-5 smoothing to 19 x 19.
fn covariance(c: &mut Criterion) {
    let mut stage = CovarianceStage::new(23, 0.4, 5, true).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(2);
    let snapshots: Vec<C64> = (0..16 * 23)
        .map(|_| C64::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5))
        .collect();
    c.bench_function("covariance_update/23ch_16snap_fb_L5", |b| {
        b.iter(|| {
            for x in snapshots.chunks_exact(23) {
                stage.add_snapshot(x);
            }
            assert!(stage.finish_update());
        })
    });
}

/// A smoothed 19 x 19 covariance of a plane wave in noise, as the MUSIC stage sees it.
fn smoothed_covariance() -> nalgebra::DMatrix<C64> {
    let mut stage = CovarianceStage::new(23, 0.4, 5, true).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut a = vec![C64::new(0.0, 0.0); 23];
    sonorient::dsp::steering_vector(0.3, 444.0, 1.0, 1480.0, &mut a);
    let mut x = vec![C64::new(0.0, 0.0); 23];
    for _ in 0..16 {
        let s = C64::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5) * 4.0;
        for (xi, ai) in x.iter_mut().zip(&a) {
            *xi = ai * s + C64::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
        }
        stage.add_snapshot(&x);
    }
    assert!(stage.finish_update());
    stage.smoothed().clone()
}

/// Per frequency: the eigendecomposition alone, then eigendecomposition plus the
/// 1001-point scan and refinement (the whole MUSIC estimate).
fn music(c: &mut Criterion) {
    let r = smoothed_covariance();
    let mut eigen = HermitianEigen::new(19);
    c.bench_function("eigen/19x19_hermitian_1vector", |b| {
        b.iter(|| eigen.decompose(&r, 1).unwrap())
    });
    let mut scanner = MusicScanner::new(19, 1, 444.0, 1.0, 1480.0, 0.002, 1e-6).unwrap();
    c.bench_function("music_estimate/19x19_1001pt_scan", |b| {
        b.iter(|| scanner.estimate(&r).unwrap())
    });
}

/// Frames to bearings: one 2 s update window per iteration, as one frame.
fn whole_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("whole_update");
    for (channels, fs) in [(CHANNELS, FS), (32, 4096.0), (32, 48000.0)] {
        let mut config = reference_config();
        config.array.channels = channels;
        let mut processor = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
        let samples = processor.update_samples();
        let data = frames(channels, samples, 4);
        let mut out = Vec::with_capacity(8);
        let mut t = 0i64;
        group.throughput(Throughput::Bytes((data.len() * 4) as u64));
        let name = format!("{channels}ch_{fs}Hz_2s_M23_L5_3freq");
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                out.clear();
                let frame = FrameView {
                    timestamp_ns: t,
                    sample_rate_hz: fs,
                    channels,
                    first_channel: 0,
                    samples_per_channel: samples,
                    samples: &data,
                };
                processor.process(&frame, &mut out).unwrap();
                t += 2_000_000_000;
                assert_eq!(out.len(), 3);
            })
        });
    }
    group.finish();
}

/// Lines found, not configured: the LOFAR stage, the tracker and a MUSIC chain per line,
/// in the steady state (every line confirmed), per 2 s of 64 channels at 8192 Hz. The
/// tonals' phases continue across the repeated block (their frequencies are whole Hz).
fn line_chain(c: &mut Criterion) {
    let mut group = c.benchmark_group("line_chain");
    for lines in [3usize, 20] {
        let mut config = reference_config();
        config.bearing.frequencies_hz = sonorient::config::Frequencies::Auto;
        config.bearing.max_lines = lines;
        let tones: Vec<f64> = if lines == 3 {
            FREQUENCIES.to_vec()
        } else {
            (0..lines).map(|k| 130.0 + 30.0 * k as f64).collect()
        };
        let mut chain = LineBearings::new(&config.array, &config.bearing, FS).unwrap();
        let samples = 2 * FS as usize;
        let data = tone_frames(CHANNELS, samples, 5, &tones);
        let mut out = Vec::with_capacity(2 * lines);
        let mut t = 0i64;
        let mut feed = |chain: &mut LineBearings, out: &mut Vec<LineBearing>| {
            out.clear();
            let frame = FrameView {
                timestamp_ns: t,
                sample_rate_hz: FS,
                channels: CHANNELS,
                first_channel: 0,
                samples_per_channel: samples,
                samples: &data,
            };
            chain.process(&frame, out).unwrap();
            t += 2_000_000_000;
        };
        // 32 s: every line confirmed (at 24 s) and its slot taking snapshots.
        for _ in 0..16 {
            feed(&mut chain, &mut out);
        }
        assert_eq!(chain.lines().count(), lines);
        group.throughput(Throughput::Bytes((data.len() * 4) as u64));
        let name = format!("{CHANNELS}ch_{FS}Hz_2s_M23_L5_{lines}lines");
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                feed(&mut chain, &mut out);
                assert_eq!(out.len(), lines);
            })
        });
    }
    group.finish();
}

/// The traffic estimator fed `inputs` up to the end of update `updates` (ends[updates -
/// 1]), estimated once.
fn traffic_estimator_at(
    inputs: &TrafficInputs,
    ends: &[usize],
    updates: usize,
) -> TrafficEstimator {
    let mut estimator = TrafficEstimator::from_config(&traffic_config()).unwrap();
    inputs.feed(&mut estimator, 0..ends[updates - 1]);
    assert!(estimator.estimate().is_some_and(|e| e.ships.len() == 5));
    estimator
}

/// The traffic estimator at bearing level on the workload's 300 s (5 ships with AIS, 20
/// lines, 3000 bearings, the ships' reports and each line's frequency every 8 s):
/// - `feed/...`: every input in turn, as the replay gives them (associations, the ships'
///   fits fed and rebuilt as lines join), no estimate: the per-bearing cost, in elements
///   (bearings) per second;
/// - `replay/...`: the same and one estimate at the end, as `replay --ais`;
/// - `update_and_estimate/...`: from 240 s on, one 2 s update's inputs (20 bearings and
///   the reports between) then an estimate, as a daemon estimating after every update
///   (every ship's fit changed: each refitted twice);
/// - `estimate_unchanged/...`: an estimate again with nothing new (every ship's solve
///   kept).
fn traffic_estimator(c: &mut Criterion) {
    let config = traffic_config();
    let inputs = traffic_inputs(&config, 300.0);
    let ends = inputs.update_ends();
    assert_eq!((inputs.bearings, ends.len()), (3000, 150));
    let mut group = c.benchmark_group("traffic_estimator");
    group.sample_size(10);
    group.throughput(Throughput::Elements(inputs.bearings as u64));
    let all = 0..inputs.events.len();
    group.bench_function("feed/300s_20lines_5ships", |b| {
        b.iter(|| {
            let mut estimator = TrafficEstimator::from_config(&config).unwrap();
            inputs.feed(&mut estimator, all.clone());
            estimator
        })
    });
    group.bench_function("replay/300s_20lines_5ships", |b| {
        b.iter(|| {
            let mut estimator = TrafficEstimator::from_config(&config).unwrap();
            inputs.feed(&mut estimator, all.clone());
            estimator.estimate()
        })
    });
    group.throughput(Throughput::Elements(1));
    let warm = 120;
    group.bench_function("update_and_estimate/20lines_5ships_from_240s", |b| {
        b.iter_custom(|iters| {
            let mut estimator = traffic_estimator_at(&inputs, &ends, warm);
            let (mut k, mut total) = (warm, Duration::ZERO);
            for _ in 0..iters {
                if k == ends.len() {
                    estimator = traffic_estimator_at(&inputs, &ends, warm);
                    k = warm;
                }
                let started = Instant::now();
                inputs.feed(&mut estimator, ends[k - 1]..ends[k]);
                black_box(estimator.estimate());
                total += started.elapsed();
                k += 1;
            }
            total
        })
    });
    let mut estimator = traffic_estimator_at(&inputs, &ends, warm);
    group.bench_function("estimate_unchanged/20lines_5ships_at_240s", |b| {
        b.iter(|| estimator.estimate())
    });
    group.finish();
}

criterion_group!(
    benches,
    spectrum,
    covariance,
    music,
    whole_update,
    line_chain,
    traffic_estimator
);
criterion_main!(benches);
