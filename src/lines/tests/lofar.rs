//! The LOFAR stage: frequencies and SNRs of tonals against the generator's, two tonals 3
//! Hz apart, noise alone, frame lengths, the peak interpolation and the period power
//! against a naive DFT.

use super::*;
use crate::lines::peaks::{hann_peak_offset, hann_scalloping_gain};
use crate::lines::{LineDetection, LofarSettings, LofarSpectrum};

fn settings(config: &Config) -> LofarSettings {
    LofarSettings::from_config(&config.bearing, 32)
}

/// `seconds` of `scene` through a fresh stage in frames of `frame` samples.
fn detect(scene: &mut Scene, seconds: f64, frame: usize) -> Vec<LineDetection> {
    let config = scene.config.clone();
    let mut lofar = LofarSpectrum::new(&config.array, &settings(&config), FS).unwrap();
    let total = (seconds * FS) as usize;
    let mut out = Vec::new();
    let mut done = 0;
    while done < total {
        let n = frame.min(total - done);
        lofar.process(&scene.frame(n), &mut out).unwrap();
        done += n;
    }
    out
}

/// The periodic Hann window's transform of a unit cosine `delta` bins off bin `k0` of
/// `n`, at bin `k`, by a naive DFT.
fn naive_hann_magnitude(n: usize, k0: usize, delta: f64, k: usize) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for t in 0..n {
        let w = 0.5 - 0.5 * (std::f64::consts::TAU * t as f64 / n as f64).cos();
        let x = (std::f64::consts::TAU * (k0 as f64 + delta) * t as f64 / n as f64).cos();
        let phase = -std::f64::consts::TAU * (k * t) as f64 / n as f64;
        re += w * x * phase.cos();
        im += w * x * phase.sin();
    }
    re.hypot(im)
}

#[test]
fn the_hann_interpolation_is_exact_where_a_quadratic_on_log_power_is_not() {
    // Over offsets -0.5..0.5 of a noise-free tone: the Hann-aware estimator against a
    // quadratic fitted to the log powers of the three bins (the usual alternative).
    let (n, k0) = (1024, 200);
    let (mut worst_hann, mut worst_log) = (0.0f64, 0.0f64);
    for i in 0..=20 {
        let delta = -0.5 + 0.05 * i as f64;
        let [below, at, above] =
            [k0 - 1, k0, k0 + 1].map(|k| naive_hann_magnitude(n, k0, delta, k));
        let hann = hann_peak_offset(below, at, above);
        let [lb, la, lu] = [below, at, above].map(|m| (m * m).ln());
        let log = 0.5 * (lu - lb) / (2.0 * la - lb - lu);
        worst_hann = worst_hann.max((hann - delta).abs());
        worst_log = worst_log.max((log - delta).abs());
        // The scalloping gain restores the on-bin power: |W(0)| = n / 4 for a unit cosine.
        let restored = at * at * hann_scalloping_gain(hann);
        let on_bin = (n as f64 / 4.0).powi(2);
        assert!(
            (restored / on_bin - 1.0).abs() < 1e-3,
            "{delta}: {restored} vs {on_bin}"
        );
    }
    eprintln!("worst offset error: hann {worst_hann:.2e} bins, log-quadratic {worst_log:.4} bins");
    assert!(worst_hann < 1e-5, "{worst_hann}");
    assert!(worst_log > 0.005, "{worst_log}");
}

#[test]
fn a_tonal_is_found_at_its_frequency_with_its_snr() {
    // 24 tonals at 10 dB per sensor in 1 Hz, one period each, offsets across the bin.
    let config = auto_config();
    let (mut errors, mut snr, mut bin_snr) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..24u64 {
        let f = 150.0 + 23.0 * i as f64 + (i as f64 * 0.618).fract() - 0.5;
        let mut scene = Scene::new(&config, &[Tonal::steady(f, 10.0, 0.2, 1.0)], 1.0, i);
        let found = detect(&mut scene, 8.0, 1000);
        assert_eq!(found.len(), 1, "{f} Hz: {found:?}");
        errors.push(found[0].frequency_hz - f);
        snr.push(found[0].snr_db);
        bin_snr.push(found[0].bin_snr_db);
        assert_eq!(found[0].time_ns - T0, 4_000_000_000, "the period's centre");
    }
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    // Per sensor in its bin: the Hann window's noise bandwidth of 1.5 bins takes
    // 10 log10(1.5) = 1.76 dB off the 1 Hz SNR.
    let expected_bin = 10.0 - 10.0 * 1.5f64.log10();
    // The z-score gains sqrt of the independent averages: 23 sensors times 15 half-
    // overlapping segments, whose Hann overlap correlation (1/8 N over 3/8 N, squared:
    // 1/9) leaves 15 / (1 + 2 (14/15) / 9) = 12.4 (Welch).
    let averages: f64 = 23.0 * 15.0 / (1.0 + 2.0 * (14.0 / 15.0) / 9.0);
    let expected_snr = expected_bin + 5.0 * averages.log10();
    eprintln!(
        "rms error {rms:.4} Hz; snr {:.2} dB (expected {expected_snr:.2}); bin snr {:.2} dB \
         (expected {expected_bin:.2})",
        mean(&snr),
        mean(&bin_snr)
    );
    // Measured: 0.0194 Hz rms; 20.60 dB against 20.52; 8.20 dB against 8.24.
    assert!(rms < 0.06, "{rms} Hz rms");
    assert!((mean(&snr) - expected_snr).abs() < 0.6, "{snr:?}");
    assert!((mean(&bin_snr) - expected_bin).abs() < 0.15, "{bin_snr:?}");
}

#[test]
fn near_the_threshold_the_frequency_error_stays_within_the_gate_floor() {
    // 0 dB per sensor in 1 Hz: 10.5 dB of detection SNR, 2.5 dB above the threshold.
    let config = auto_config();
    let (mut errors, mut snr) = (Vec::new(), Vec::new());
    for i in 0..24u64 {
        let f = 160.0 + 23.0 * i as f64 + (i as f64 * 0.618).fract() - 0.5;
        let mut scene = Scene::new(&config, &[Tonal::steady(f, 0.0, -0.4, 1.0)], 1.0, 100 + i);
        for d in detect(&mut scene, 8.0, 4096) {
            if (d.frequency_hz - f).abs() < 3.0 {
                errors.push(d.frequency_hz - f);
                snr.push(d.snr_db);
            }
        }
    }
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let worst = errors.iter().fold(0.0f64, |w, e| w.max(e.abs()));
    eprintln!(
        "0 dB: {} of 24 found, rms {rms:.3} Hz, worst {worst:.3} Hz, snr {:.1} dB",
        errors.len(),
        snr.iter().sum::<f64>() / snr.len().max(1) as f64
    );
    // Measured: 24 of 24, 0.132 Hz rms, the worst 0.258 Hz.
    assert!(errors.len() >= 22, "{} of 24", errors.len());
    // The tracker's gate allows GATE_FLOOR_BINS (0.5 Hz) for the estimate's error.
    assert!(worst < crate::lines::tracker::GATE_FLOOR_BINS, "{worst} Hz");
}

#[test]
fn two_tonals_3_hz_apart_are_two_lines() {
    let config = auto_config();
    let mut worst = 0.0f64;
    for (i, f) in [400.3, 517.75, 611.1].into_iter().enumerate() {
        let tonals = [
            Tonal::steady(f, 10.0, 0.3, 1.0),
            Tonal::steady(f + 3.0, 10.0, -0.5, 1.0),
        ];
        let mut scene = Scene::new(&config, &tonals, 1.0, 7 + i as u64);
        let found = detect(&mut scene, 8.0, 1000);
        assert_eq!(found.len(), 2, "{f} Hz: {found:?}");
        worst = worst
            .max((found[0].frequency_hz - f).abs())
            .max((found[1].frequency_hz - f - 3.0).abs());
    }
    eprintln!("3 Hz apart: worst error {worst:.4} Hz");
    // Measured: 0.031 Hz (each line's skirt in the other's bins).
    assert!(worst < 0.1, "{worst} Hz");
}

#[test]
fn noise_alone_gives_no_detection() {
    let config = auto_config();
    let mut scene = Scene::new(&config, &[], 1.0, 99);
    let mut lofar = LofarSpectrum::new(&config.array, &settings(&config), FS).unwrap();
    let mut low = settings(&config);
    low.snr_db = 5.0;
    let mut lofar_low = LofarSpectrum::new(&config.array, &low, FS).unwrap();
    let (mut found, mut found_low) = (Vec::new(), Vec::new());
    // 40 periods of 641 band bins.
    for _ in 0..40 * 32 {
        let frame = scene.frame(1024);
        lofar.process(&frame, &mut found).unwrap();
        lofar_low.process(&frame, &mut found_low).unwrap();
    }
    assert_eq!(lofar.stats().periods, 40);
    let highest = found_low
        .iter()
        .map(|d| d.snr_db)
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!(
        "noise: {} detections at 8 dB, {} at 5 dB, the highest {highest:.2} dB",
        found.len(),
        found_low.len()
    );
    // Measured over 400 periods (256400 band bins): none at 8 dB; 353 at 5 dB, 86 of
    // them reported at 6 dB or more (the scalloping gain lifts them), 9 at 7, the highest
    // 7.7 dB. Over these 40: none, and 40 at 5 dB.
    assert!(found.is_empty(), "{found:?}");
    assert!((10..=120).contains(&found_low.len()), "{}", found_low.len());
}

#[test]
fn periods_are_stamped_at_their_centres_whatever_the_frame_length() {
    let config = auto_config();
    let tonals = [Tonal::steady(333.3, 10.0, 0.1, 1.0)];
    let short = detect(&mut Scene::new(&config, &tonals, 1.0, 5), 24.0, 1000);
    let long = detect(
        &mut Scene::new(&config, &tonals, 1.0, 5),
        24.0,
        3 * 4096 + 7,
    );
    assert_eq!(short, long);
    let times: Vec<f64> = short.iter().map(|d| seconds(d.time_ns)).collect();
    assert_eq!(times, vec![4.0, 12.0, 20.0]);
}

#[test]
fn a_timestamp_jump_drops_the_partial_period() {
    let config = auto_config();
    let mut scene = Scene::new(&config, &[Tonal::steady(250.0, 10.0, 0.0, 1.0)], 1.0, 3);
    let mut lofar = LofarSpectrum::new(&config.array, &settings(&config), FS).unwrap();
    let mut out = Vec::new();
    // 5 s, then a frame 100 s later: its period starts at it.
    for _ in 0..5 {
        lofar.process(&scene.frame(4096), &mut out).unwrap();
    }
    let mut times = Vec::new();
    for _ in 0..8 {
        let frame = scene.frame(4096);
        let late = FrameView {
            timestamp_ns: frame.timestamp_ns + 100_000_000_000,
            ..frame
        };
        lofar
            .process_with(&late, &mut |t, _| times.push(seconds(t)))
            .unwrap();
    }
    assert_eq!(lofar.stats().discontinuities, 1);
    assert_eq!(times, vec![105.0 + 4.0]);
}

#[test]
fn bad_frames_and_bands_are_refused_by_name() {
    let config = auto_config();
    let mut lofar = LofarSpectrum::new(&config.array, &settings(&config), FS).unwrap();
    let samples = vec![f32::NAN; 23 * 16];
    let frame = FrameView {
        timestamp_ns: T0,
        sample_rate_hz: FS,
        channels: 26,
        first_channel: 2,
        samples_per_channel: 16,
        samples: &samples,
    };
    assert!(lofar.process(&frame, &mut Vec::new()).is_err());
    assert_eq!(lofar.stats().frames_dropped, 1);
    // 740 Hz at 1000 Hz: the band reaches beyond the Nyquist frequency.
    let Err(err) = LofarSpectrum::new(&config.array, &settings(&config), 1000.0) else {
        panic!("a band beyond the Nyquist frequency was taken");
    };
    assert!(err.to_string().contains("bearing.band_hz"), "{err}");
}

/// The power of each period, against a naive DFT of every sensor's Hann-windowed
/// segments: five sensors (two pairs share an FFT, the fifth goes alone); frames that end
/// mid-segment; a second period (the first's power cleared); a timestamp jump in a partial
/// period, then a period from the jump (the partial one's power dropped).
#[test]
fn the_period_power_is_the_mean_of_each_sensors_naive_dft_power() {
    let (fs, n, channels) = (64.0, 64usize, 7usize);
    let mut array = auto_config().array;
    (array.channels, array.first_channel, array.sensors) = (channels, 1, 5);
    let settings = LofarSettings {
        segment_s: 1.0,
        integration_s: 2.0,
        band_hz: [4.0, 20.0],
        snr_db: 8.0,
        max_detections: 4,
    };
    let mut lofar = LofarSpectrum::new(&array, &settings, fs).unwrap();
    assert_eq!(lofar.segments_per_period(), 3);
    // Each channel's samples, channel-major, from a fixed linear congruential sequence.
    let total = 424;
    let mut state = 12345u64;
    let data: Vec<f32> = (0..channels * total)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f64 / (1u64 << 24) as f64 - 0.5) as f32
        })
        .collect();
    let channel = |c: usize| &data[c * total..(c + 1) * total];
    // The naive mean power at bin k of the period of 2 s from sample `from`.
    let tau = std::f64::consts::TAU;
    let naive = |from: usize, k: usize| {
        let mut sum = 0.0;
        for c in 1..6 {
            for start in [from, from + n / 2, from + n] {
                let (mut re, mut im) = (0.0, 0.0);
                for t in 0..n {
                    let w = 0.5 - 0.5 * (tau * t as f64 / n as f64).cos();
                    let x = w * f64::from(channel(c)[start + t]);
                    let phase = -tau * (k * t) as f64 / n as f64;
                    re += x * phase.cos();
                    im += x * phase.sin();
                }
                sum += re * re + im * im;
            }
        }
        sum / 15.0
    };
    let mut at = 0;
    let mut feed = |lofar: &mut LofarSpectrum, len: usize, jump_ns: i64| {
        let block: Vec<f32> = (0..channels)
            .flat_map(|c| channel(c)[at..at + len].to_vec())
            .collect();
        let frame = FrameView {
            timestamp_ns: T0 + (at as f64 / fs * 1e9) as i64 + jump_ns,
            sample_rate_hz: fs,
            channels,
            first_channel: 0,
            samples_per_channel: len,
            samples: &block,
        };
        lofar.process(&frame, &mut Vec::new()).unwrap();
        at += len;
    };
    let mut worst = 0.0f64;
    let mut check = |lofar: &LofarSpectrum, from: usize| {
        let (first_bin, power) = lofar.period_power();
        assert_eq!((first_bin, power.len()), (1, 31));
        for (j, &got) in power.iter().enumerate() {
            let want = naive(from, first_bin + j);
            worst = worst.max((got - want).abs() / want);
        }
    };
    // Samples 0..128: one period.
    feed(&mut lofar, 50, 0);
    assert!(lofar.period_power().1.is_empty());
    feed(&mut lofar, 78, 0);
    check(&lofar, 0);
    // 128..256: the next.
    feed(&mut lofar, 100, 0);
    feed(&mut lofar, 28, 0);
    check(&lofar, 128);
    // 256..296 a partial period (its first segment taken), then 296..424 stamped 100 s
    // later: the period starts at the jump.
    feed(&mut lofar, 40, 0);
    feed(&mut lofar, 128, 100_000_000_000);
    assert_eq!(
        (lofar.stats().periods, lofar.stats().discontinuities),
        (3, 1)
    );
    check(&lofar, 296);
    eprintln!("period power against the naive DFT: worst relative error {worst:.2e}");
    // Measured: 1.24e-7 (single precision FFT, double sums).
    assert!(worst < 3e-7, "{worst}");
}
