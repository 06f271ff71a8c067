//! Cost of one bearing update: a 2 s window of the default 32-channel array at 4096 Hz
//! through snapshot spectra, covariance, smoothing and MUSIC for the three default
//! frequencies (paper's configuration: M = 23, L = 5, forward-backward, lambda = 0.4).
//! The live daemon must finish this well within `update_s`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sonorient::bearing::BearingProcessor;
use sonorient::config::Config;
use sonorient::frame::FrameView;

fn window(channels: usize, samples: usize, fs: f64) -> Vec<f32> {
    let mut out = vec![0f32; channels * samples];
    for c in 0..channels {
        for s in 0..samples {
            let t = s as f64 / fs;
            let lead = c as f64 * 0.3 / 1480.0;
            let mut x = 0.0;
            for f in [444.0, 666.0, 702.0] {
                x += (2.0 * std::f64::consts::PI * f * (t + lead)).cos();
            }
            // Deterministic pseudo-noise so the covariance is full rank.
            let h = ((c * 7919 + s * 104_729) % 1000) as f64 / 1000.0 - 0.5;
            out[c * samples + s] = (x + h) as f32;
        }
    }
    out
}

fn bearing_update(c: &mut Criterion) {
    let config = Config::default();
    let mut group = c.benchmark_group("bearing_update");
    for fs in [4096.0, 48000.0] {
        let mut processor =
            BearingProcessor::new(&config.array, &config.bearing, fs).expect("default config");
        let samples = processor.update_samples();
        let data = window(config.array.channels, samples, fs);
        let mut out = Vec::with_capacity(8);
        let mut t = 0i64;
        group.throughput(Throughput::Elements(samples as u64));
        group.bench_with_input(BenchmarkId::from_parameter(fs), &fs, |b, &fs| {
            b.iter(|| {
                out.clear();
                let frame = FrameView {
                    timestamp_ns: t,
                    sample_rate_hz: fs,
                    channels: config.array.channels,
                    samples_per_channel: samples,
                    samples: &data,
                };
                processor.process(&frame, &mut out).expect("valid frame");
                t += (samples as f64 * 1e9 / fs).round() as i64;
                assert_eq!(out.len(), 3);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bearing_update);
criterion_main!(benches);
