//! Replay's results pinned bit for bit: the bearings and the estimate of the shipped
//! scenarios, as a digest recorded before the replay path was rebuilt for speed (issue
//! 13), so that a faster reader, decoder or hand-off that changed a single bit fails here.
//! Recorded again when the computation itself changes, never for the replay path: last
//! for the coarse MUSIC scan as a trigonometric polynomial (the coarse values' last bits;
//! the refined peaks are the exact pseudospectrum's, as before), the estimate's next
//! leg (issue 17), and the default scenario's estimate for the robust scale's constant
//! written out in full (1 / Phi^-1(3/4) = 1.482602 in place of 1.4826), then every
//! estimate for Student's t on the fit's variance factor (its interval; issue 17), and
//! again for the lag of several frequencies weighted by their lag intervals (issue 15).
//! The bearings' digests unchanged by all three.

use super::*;
use crate::bearing::Bearing;
use crate::simulate::{simulate_as, SampleFormat, Scenario};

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

/// The replay of `scenario` simulated for `config`, its WAV in `format`: (bearings,
/// digest of the bearings, digest of the whole estimate). The digests of the PCM files
/// were taken from float WAVs rewritten with samples x 2^(bits-1), rounded, clamped: the
/// simulator's PCM, which thus quantises the same way.
fn replayed(config: &Config, scenario: &Scenario, format: SampleFormat) -> (u64, u64, u64) {
    let dir = tempfile::tempdir().unwrap();
    let sim = simulate_as(config, scenario, dir.path(), format, &mut |_, _| {}).unwrap();
    assert_eq!(sim.clipped_samples, 0);
    let input = ReplayInput {
        wav: sim.frames_path.clone(),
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

/// `got` against the digests taken before issue 13's rebuild: all three on an AVX2 + FMA
/// machine, the bearing count elsewhere.
fn assert_same_bits(got: (u64, u64, u64), want: (u64, u64, u64)) {
    if fma_kernels() {
        assert_eq!(got, want);
    } else {
        assert_eq!(got.0, want.0);
    }
}

#[test]
fn the_default_scenario_replays_to_the_same_bits() {
    let got = replayed(
        &Config::default(),
        &Scenario::default(),
        SampleFormat::Float32,
    );
    assert_same_bits(
        got,
        (600, 4_526_966_673_786_253_259, 2_775_431_804_153_344_395),
    );
}

/// The bench's 64 channels at 8192 Hz, on the first 60 s of the default run, as
/// `format`.
fn reference_run(format: SampleFormat) -> (u64, u64, u64) {
    let scenario = Scenario {
        duration_s: 60.0,
        sample_rate_hz: 8192.0,
        ..Scenario::default()
    };
    replayed(&crate::benchmark::reference_config(), &scenario, format)
}

#[test]
fn the_reference_workload_replays_to_the_same_bits() {
    let want = (90, 6_185_706_752_793_309_558, 7_721_887_843_144_009_056);
    assert_same_bits(reference_run(SampleFormat::Float32), want);
}

#[test]
fn the_reference_workload_in_16_bit_pcm_replays_to_the_same_bits() {
    let want = (90, 15_922_281_989_128_571_058, 13_218_898_227_366_839_825);
    assert_same_bits(reference_run(SampleFormat::Pcm16), want);
}

#[test]
fn the_reference_workload_in_24_bit_pcm_replays_to_the_same_bits() {
    let want = (90, 12_339_497_698_653_731_774, 10_852_339_928_559_454_596);
    assert_same_bits(reference_run(SampleFormat::Pcm24), want);
}
