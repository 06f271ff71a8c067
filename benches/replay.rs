//! The WAV replay beside a plain read of the same file (issue 13): a 64-channel 8192 Hz
//! recording of the default run, 60 s, as 32-bit float, 16- and 24-bit PCM, simulated
//! once into a temporary directory. `read_file/*` reads the whole file into a reused
//! 1 MiB buffer (`dd bs=1M`); `replay/*` is the whole `sonorient replay` of it (open,
//! chain, the estimate at the end); `wav_decode/*` the subarray's 23 channels of one
//! 1024-sample frame decoded from bytes in memory.
//!
//! `cargo bench --bench replay`; `sonorient bench --wav` measures the same ratio on any
//! file. The README's Performance section quotes both.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sonorient::benchmark::{read_file, reference_config};
use sonorient::formats::wav::decode::{deinterleave, float32, pcm16, pcm24};
use sonorient::replay::{replay, ReplayInput};
use sonorient::simulate::{simulate_as, SampleFormat, Scenario};

const FORMATS: [(SampleFormat, &str); 3] = [
    (SampleFormat::Float32, "float32"),
    (SampleFormat::Pcm16, "pcm16"),
    (SampleFormat::Pcm24, "pcm24"),
];

fn replay_and_read(c: &mut Criterion) {
    let config = reference_config();
    let scenario = Scenario {
        duration_s: 60.0,
        sample_rate_hz: 8192.0,
        ..Scenario::default()
    };
    let dir = tempfile::tempdir().unwrap();
    let mut group = c.benchmark_group("wav_replay");
    group.sample_size(10);
    for (format, name) in FORMATS {
        let out = dir.path().join(name);
        let sim = simulate_as(&config, &scenario, &out, format, &mut |_, _| {}).unwrap();
        let input = ReplayInput {
            wav: sim.frames_path.clone(),
            start_ns: sim.truth.start_ns,
            gps: sim.track_path.clone(),
        };
        let bytes = std::fs::metadata(&input.wav).unwrap().len();
        group.throughput(Throughput::Bytes(bytes));
        let id = format!("{name}_64ch_8192Hz_60s");
        group.bench_function(BenchmarkId::new("read_file", &id), |b| {
            b.iter(|| read_file(&input.wav).unwrap())
        });
        group.bench_function(BenchmarkId::new("replay", &id), |b| {
            b.iter(|| replay(&config, &input, &mut |_, _| {}).unwrap())
        });
    }
    group.finish();
}

fn decode(c: &mut Criterion) {
    let (channels, n, held) = (64, 1024, 0..23);
    let mut group = c.benchmark_group("wav_decode");
    group.throughput(Throughput::Elements((n * held.len()) as u64));
    let mut out = vec![0f32; n * held.len()];
    let bytes: Vec<u8> = (0..channels * n * 4)
        .map(|i| (i * 7919 % 251) as u8)
        .collect();
    group.bench_function("float32/23_of_64ch_1024", |b| {
        b.iter(|| deinterleave::<4>(&bytes, n, channels, held.clone(), &mut out, float32))
    });
    group.bench_function("pcm16/23_of_64ch_1024", |b| {
        b.iter(|| deinterleave::<2>(&bytes, n, channels, held.clone(), &mut out, pcm16))
    });
    group.bench_function("pcm24/23_of_64ch_1024", |b| {
        b.iter(|| deinterleave::<3>(&bytes, n, channels, held.clone(), &mut out, pcm24))
    });
    group.finish();
}

criterion_group!(benches, decode, replay_and_read);
criterion_main!(benches);
