//! Replay's results pinned bit for bit: the bearings and the estimate of the shipped
//! scenarios, as a digest recorded before the replay path was rebuilt for speed (issue
//! 13), so that a faster reader, decoder or hand-off that changed a single bit fails here.

use super::*;
use crate::bearing::Bearing;
use crate::simulate::{simulate, Scenario};

/// FNV-1a, 64 bits: a digest with no dependency, stable across builds.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// Every bearing in full (`Debug` prints each f64 so that it parses back to the same bits).
#[derive(Default)]
struct Digest {
    hash: Option<Fnv>,
    bearings: u64,
}

impl Sink for Digest {
    fn bearing(&mut self, frequency_index: u32, bearing: &Bearing) {
        let h = self.hash.get_or_insert_with(Fnv::new);
        h.write(format!("{frequency_index} {bearing:?}\n").as_bytes());
        self.bearings += 1;
    }
}

/// `wav` (32-bit float) rewritten as `bits`-bit PCM: each sample times 2^(bits-1),
/// rounded, clamped to the integer range.
fn to_pcm(wav: &std::path::Path, bits: u16) -> std::path::PathBuf {
    let mut reader = hound::WavReader::open(wav).unwrap();
    let spec = hound::WavSpec {
        bits_per_sample: bits,
        sample_format: hound::SampleFormat::Int,
        ..reader.spec()
    };
    let out = wav.with_extension(format!("pcm{bits}.wav"));
    let mut writer = hound::WavWriter::create(&out, spec).unwrap();
    let full = f64::from(1u32 << (bits - 1));
    for s in reader.samples::<f32>() {
        let v = (f64::from(s.unwrap()) * full).round().clamp(-full, full - 1.0);
        writer.write_sample(v as i32).unwrap();
    }
    writer.finalize().unwrap();
    out
}

/// The replay of `scenario` simulated for `config`, its WAV as `bits`-bit PCM or left
/// float (`None`): (bearings, digest of the bearings, digest of the whole estimate).
fn replayed(config: &Config, scenario: &Scenario, pcm_bits: Option<u16>) -> (u64, u64, u64) {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate(config, scenario, dir.path()).unwrap();
    let wav = match pcm_bits {
        Some(bits) => to_pcm(&sim.frames_path, bits),
        None => sim.frames_path.clone(),
    };
    let input = ReplayInput {
        wav,
        start_ns: sim.truth.start_ns,
        gps: sim.track_path.clone(),
    };
    let mut source = WavNmeaSource::open(config, &input).unwrap();
    let options = PipelineOptions {
        refine: Refine::AtEnd,
        journal: false,
    };
    let mut pipeline = Pipeline::new(config, options).unwrap();
    let mut digest = Digest::default();
    drive(&mut source, &mut pipeline, &mut digest, &mut |_, _| {}).unwrap();
    let e = pipeline.estimate().unwrap();
    let mut h = Fnv::new();
    h.write(format!("{e:?}").as_bytes());
    (digest.bearings, digest.hash.map_or(0, |h| h.0), h.0)
}

/// The digests hold for the build that picks the AVX2 + FMA kernels (`dsp::kernels`): a
/// fused multiply-add rounds once, so other machines compute other last bits.
fn fma_kernels() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[test]
fn the_default_scenario_replays_to_the_same_bits() {
    let got = replayed(&Config::default(), &Scenario::default(), None);
    if fma_kernels() {
        assert_eq!(got, (600, 7_096_622_058_760_863_773, 8_636_525_681_617_797_709));
    } else {
        assert_eq!(got.0, 600);
    }
}

#[test]
fn the_reference_workload_replays_to_the_same_bits() {
    let got = replayed(&reference_config(), &reference_scenario(), None);
    if fma_kernels() {
        assert_eq!(got, (90, 17_754_570_746_102_093_643, 16_614_567_145_550_427_026));
    } else {
        assert_eq!(got.0, 90);
    }
}

/// The bench's 64 channels at 8192 Hz, on the first 60 s of the default run.
fn reference_scenario() -> Scenario {
    Scenario {
        duration_s: 60.0,
        sample_rate_hz: 8192.0,
        ..Scenario::default()
    }
}

fn reference_config() -> Config {
    crate::benchmark::reference_config()
}

#[test]
fn the_reference_workload_in_16_bit_pcm_replays_to_the_same_bits() {
    let got = replayed(&reference_config(), &reference_scenario(), Some(16));
    if fma_kernels() {
        assert_eq!(got, (90, 7_436_970_194_111_807_310, 3_885_802_758_633_627_005));
    } else {
        assert_eq!(got.0, 90);
    }
}

#[test]
fn the_reference_workload_in_24_bit_pcm_replays_to_the_same_bits() {
    let got = replayed(&reference_config(), &reference_scenario(), Some(24));
    if fma_kernels() {
        assert_eq!(got, (90, 242_440_345_987_818_162, 1_737_225_298_708_142_291));
    } else {
        assert_eq!(got.0, 90);
    }
}
