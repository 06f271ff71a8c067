//! The whole bearing chain on synthetic plane waves in the time domain.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::config::Config;

/// Channel-major samples of a plane wave of bearing `xi` (INTERFACE.md section 2: sensor
/// m is reached earlier by m d xi / c) at `f` Hz on the subarray, plus white noise.
fn plane_wave(
    config: &Config,
    fs: f64,
    samples: usize,
    tones: &[(f64, f64)],
    noise_rms: f64,
    seed: u64,
) -> Vec<f32> {
    let a = &config.array;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, noise_rms).unwrap();
    let mut out = vec![0f32; a.channels * samples];
    for c in 0..a.channels {
        let m = c as f64 - a.first_channel as f64;
        for s in 0..samples {
            let t = s as f64 / fs;
            let mut x = noise.sample(&mut rng);
            for &(f, xi) in tones {
                let lead = m * a.spacing_m * xi / a.sound_speed_mps;
                x += (2.0 * std::f64::consts::PI * f * (t + lead) + 0.3 * f).cos();
            }
            out[c * samples + s] = x as f32;
        }
    }
    out
}

const T0: i64 = 1_780_308_000_000_000_000;

/// Feeds `samples` in frames of `frame_len` samples per channel, contiguous from T0.
fn run(
    p: &mut BearingProcessor,
    config: &Config,
    fs: f64,
    data: &[f32],
    frame_len: usize,
) -> Vec<Bearing> {
    let ch = config.array.channels;
    let total = data.len() / ch;
    let mut out = Vec::new();
    let mut frame = Vec::new();
    let mut start = 0;
    while start < total {
        let n = frame_len.min(total - start);
        frame.clear();
        for c in 0..ch {
            frame.extend_from_slice(&data[c * total + start..c * total + start + n]);
        }
        let view = FrameView {
            timestamp_ns: T0 + crate::base::time::sample_time_ns(0, start as u64, fs),
            sample_rate_hz: fs,
            channels: ch,
            first_channel: 0,
            samples_per_channel: n,
            samples: &frame,
        };
        p.process(&view, &mut out).unwrap();
        start += n;
    }
    out
}

fn small_config() -> Config {
    let mut config = Config::default();
    config.array.channels = 26;
    config.array.first_channel = 2;
    config
}

#[test]
fn plane_waves_give_their_bearings_and_the_sign_convention() {
    let config = small_config();
    let fs = 4096.0;
    // 444 Hz is half a bin off the 8 Hz grid: the steering vector must use 444, not 448.
    let tones = [(444.0, 0.31), (666.0, -0.52), (702.0, 0.8)];
    let data = plane_wave(&config, fs, 3 * 8192, &tones, 0.5, 1);
    let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let bearings = run(&mut p, &config, fs, &data, 1000);
    assert_eq!(bearings.len(), 9);
    for b in &bearings {
        let &(_, xi) = tones.iter().find(|t| t.0 == b.frequency_hz).unwrap();
        assert!(
            (b.xi - xi).abs() < 2e-3,
            "{} Hz: xi {} vs {xi}",
            b.frequency_hz,
            b.xi
        );
        assert!(
            b.eigen_ratio_db > 20.0 && b.peak_over_floor_db > 20.0,
            "{b:?}"
        );
        assert_eq!(b.snapshots, 16);
    }
    // Window centres: 1 s, 3 s, 5 s after the first sample.
    let times: Vec<i64> = bearings
        .iter()
        .step_by(3)
        .map(|b| b.timestamp_ns - T0)
        .collect();
    assert_eq!(times, vec![1_000_000_000, 3_000_000_000, 5_000_000_000]);
    assert_eq!(p.stats().bearings, 9);
    assert_eq!(p.stats().updates, 3);
}

#[test]
fn the_estimate_sits_within_the_cramer_rao_bound_of_the_bin_snapshots() {
    // One tonal at 10 dB per-sensor SNR per snapshot bin: the chain's RMSE over
    // independent single updates (memory reset) stays within 3 sqrt(CRB) for N = 16.
    let mut config = small_config();
    config.bearing.frequencies_hz = vec![448.0].into(); // on a bin: no window scalloping
    let fs = 4096.0;
    let (xi0, trials) = (0.3, 40);
    // Hann-windowed bin of a unit cosine: amplitude sum(w)/2 = 512/4; noise power per bin
    // sigma^2 sum(w^2) = sigma^2 * 3/8 * 512. 10 dB SNR per sensor sets sigma.
    let signal_power = (512.0f64 / 4.0).powi(2);
    let sigma = (signal_power / 10.0 / (0.375 * 512.0)).sqrt();
    let (m, n) = (23.0f64, 16.0f64);
    let kappa = 2.0 * std::f64::consts::PI * 448.0 / 1480.0;
    let (p, s2) = (10.0, 1.0);
    let crb =
        s2 / (2.0 * n) / (p * p * m / (s2 + m * p) * kappa * kappa * m * (m * m - 1.0) / 12.0);
    let mut processor = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let mut sum_sq = 0.0;
    for trial in 0..trials {
        processor.reset();
        let data = plane_wave(&config, fs, 8192, &[(448.0, xi0)], sigma, 100 + trial);
        let start = T0 + trial as i64 * 10_000_000_000;
        let view = FrameView {
            timestamp_ns: start,
            sample_rate_hz: fs,
            channels: config.array.channels,
            first_channel: 0,
            samples_per_channel: 8192,
            samples: &data,
        };
        let mut out = Vec::new();
        processor.process(&view, &mut out).unwrap();
        assert_eq!(out.len(), 1);
        sum_sq += (out[0].xi - xi0).powi(2);
    }
    let rmse = (sum_sq / trials as f64).sqrt();
    assert!(
        rmse < 3.0 * crb.sqrt(),
        "RMSE {rmse}, sqrt CRB {}",
        crb.sqrt()
    );
}

#[test]
fn frame_lengths_do_not_change_the_bearings() {
    let config = small_config();
    let fs = 4096.0;
    let data = plane_wave(&config, fs, 2 * 8192 + 777, &[(666.0, -0.2)], 1.0, 2);
    let reference = {
        let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
        run(&mut p, &config, fs, &data, usize::MAX)
    };
    assert_eq!(reference.len(), 6);
    for frame_len in [1, 7, 333, 8192, 8193] {
        let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
        assert_eq!(
            run(&mut p, &config, fs, &data, frame_len),
            reference,
            "frames of {frame_len}"
        );
        assert_eq!(p.stats().samples, 2 * 8192 + 777);
    }
}

#[test]
fn defaults_work_from_2_to_48_khz() {
    let mut config = small_config();
    config.bearing.frequencies_hz = vec![444.0, 702.0].into();
    for fs in [2000.0, 8000.0, 44100.0, 48000.0] {
        let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
        let samples = p.update_samples();
        let data = plane_wave(
            &config,
            fs,
            samples,
            &[(444.0, 0.45), (702.0, -0.1)],
            0.5,
            3,
        );
        let b = run(&mut p, &config, fs, &data, 4096);
        assert_eq!(b.len(), 2, "{fs} Hz");
        assert!((b[0].xi - 0.45).abs() < 3e-3, "{fs} Hz: {}", b[0].xi);
        assert!((b[1].xi + 0.1).abs() < 3e-3, "{fs} Hz: {}", b[1].xi);
    }
}

#[test]
fn bad_frames_are_refused_and_counted() {
    let config = small_config();
    let fs = 4096.0;
    let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let mut out = Vec::new();
    let good = vec![0.1f32; 26 * 10];
    let mut check = |channels, spc, samples: &[f32], rate, expected: FrameError| {
        let v = FrameView {
            timestamp_ns: T0,
            sample_rate_hz: rate,
            channels,
            first_channel: 0,
            samples_per_channel: spc,
            samples,
        };
        assert_eq!(p.process(&v, &mut out), Err(expected));
    };
    check(
        25,
        10,
        &good[..250],
        fs,
        FrameError::Channels {
            expected: 26,
            found: 25,
        },
    );
    check(
        26,
        11,
        &good,
        fs,
        FrameError::Length {
            channels: 26,
            samples_per_channel: 11,
            found: 260,
        },
    );
    check(
        26,
        10,
        &good,
        8000.0,
        FrameError::SampleRate {
            expected: fs,
            found: 8000.0,
        },
    );
    let mut nan = good.clone();
    nan[5 * 10 + 3] = f32::NAN; // channel 5 is subarray sensor 3
    check(
        26,
        10,
        &nan,
        fs,
        FrameError::NonFinite {
            channel: 5,
            sample: 3,
        },
    );
    // Channels 0 and 1 are outside the subarray: their content does not matter.
    let mut outside = good.clone();
    outside[4] = f32::INFINITY;
    let v = FrameView {
        timestamp_ns: T0,
        sample_rate_hz: fs,
        channels: 26,
        first_channel: 0,
        samples_per_channel: 10,
        samples: &outside,
    };
    assert_eq!(p.process(&v, &mut out), Ok(()));
    assert_eq!(p.stats().frames_dropped, 4);
    assert_eq!(p.stats().frames, 1);
    assert!(out.is_empty());
}

#[test]
fn a_timestamp_jump_restarts_the_window() {
    let config = small_config();
    let fs = 4096.0;
    let data = plane_wave(&config, fs, 8192, &[(444.0, 0.1)], 0.5, 4);
    let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let half = |first: bool| -> Vec<f32> {
        let mut v = Vec::new();
        for c in 0..26 {
            let s = c * 8192 + if first { 0 } else { 4096 };
            v.extend_from_slice(&data[s..s + 4096]);
        }
        v
    };
    let (a, b) = (half(true), half(false));
    let mut out = Vec::new();
    let send = |ts: i64, samples: &[f32], p: &mut BearingProcessor, out: &mut Vec<Bearing>| {
        let v = FrameView {
            timestamp_ns: ts,
            sample_rate_hz: fs,
            channels: 26,
            first_channel: 0,
            samples_per_channel: 4096,
            samples,
        };
        p.process(&v, out).unwrap();
    };
    // Within the 1 ms tolerance: one window.
    send(T0, &a, &mut p, &mut out);
    send(T0 + 1_000_000_000 + 900_000, &b, &mut p, &mut out);
    assert_eq!(out.len(), 3);
    assert_eq!(p.stats().discontinuities, 0);
    // A jump after a whole window is a new stream (counted, nothing lost); then a 5 ms
    // gap mid-window drops the half window.
    out.clear();
    send(T0 + 10_000_000_000, &a, &mut p, &mut out);
    send(T0 + 11_005_000_000, &b, &mut p, &mut out);
    assert!(out.is_empty());
    assert_eq!(p.stats().discontinuities, 2);
    assert_eq!(p.stats().samples_discarded, 4096);
    send(T0 + 12_005_000_000, &a, &mut p, &mut out);
    assert_eq!(out.len(), 3);
    // The window started at the jump: its centre is 1 s later.
    assert_eq!(out[0].timestamp_ns, T0 + 12_005_000_000);
}

#[test]
fn a_subarray_beyond_the_channels_is_a_config_error() {
    let mut config = small_config();
    config.array.first_channel = 4;
    let err = BearingProcessor::new(&config.array, &config.bearing, 4096.0)
        .err()
        .unwrap();
    assert!(err.to_string().contains("array.channels"), "{err}");
}

#[test]
fn timestamps_at_the_ends_of_i64_do_not_overflow() {
    let config = small_config();
    let fs = 4096.0;
    let data = plane_wave(&config, fs, 8192, &[(444.0, 0.1)], 0.5, 5);
    let mut p = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let mut out = Vec::new();
    for ts in [i64::MIN, i64::MAX, i64::MAX - 100] {
        let v = FrameView {
            timestamp_ns: ts,
            sample_rate_hz: fs,
            channels: 26,
            first_channel: 0,
            samples_per_channel: 8192,
            samples: &data,
        };
        p.process(&v, &mut out).unwrap();
    }
    // The jump from MIN to MAX restarts the stream; past MAX the expected time saturates,
    // so MAX - 100 counts as contiguous, and stamps saturate instead of wrapping.
    assert_eq!(p.stats().discontinuities, 1);
    assert_eq!(out.len(), 9);
    assert_eq!(out[0].timestamp_ns, i64::MIN + 1_000_000_000);
    assert_eq!(out.last().unwrap().timestamp_ns, i64::MAX);
}

/// A frame may hold the subarray's channels alone (a replay decodes no others): the
/// bearings are those of the whole frame, bit for bit; a frame without one of them is
/// refused by name.
#[test]
fn a_frame_of_the_subarray_alone_gives_the_whole_frames_bearings() {
    let config = small_config(); // 26 channels, the subarray 2..25
    let fs = 4096.0;
    let data = plane_wave(&config, fs, 2 * 8192, &[(444.0, 0.31)], 0.5, 9);
    let mut whole = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let want = run(&mut whole, &config, fs, &data, 1000);
    assert_eq!(want.len(), 6);

    let (ch, total, first, m) = (26, 2 * 8192, 2, 23);
    let mut part = BearingProcessor::new(&config.array, &config.bearing, fs).unwrap();
    let mut got = Vec::new();
    let mut frame = Vec::new();
    for start in (0..total).step_by(1000) {
        let n = 1000.min(total - start);
        frame.clear();
        for c in first..first + m {
            frame.extend_from_slice(&data[c * total + start..][..n]);
        }
        let view = FrameView {
            timestamp_ns: T0 + crate::base::time::sample_time_ns(0, start as u64, fs),
            sample_rate_hz: fs,
            channels: ch,
            first_channel: first,
            samples_per_channel: n,
            samples: &frame,
        };
        part.process(&view, &mut got).unwrap();
    }
    assert_eq!(got, want);

    // Channels 3..26 miss subarray channel 2.
    let frame = vec![0.0f32; m * 1000];
    let short = FrameView {
        timestamp_ns: T0,
        sample_rate_hz: fs,
        channels: ch,
        first_channel: 3,
        samples_per_channel: 1000,
        samples: &frame[..m * 1000],
    };
    let err = part.process(&short, &mut got).unwrap_err();
    assert_eq!(
        err,
        FrameError::SubarrayNotHeld {
            first: 2,
            end: 25,
            held_first: 3,
            held_end: 26
        }
    );
    assert!(
        err.to_string().contains("not the subarray's 2..25"),
        "{err}"
    );
}

#[test]
fn frequencies_found_as_lines_are_refused_here_by_name() {
    let mut config = small_config();
    config.bearing.frequencies_hz = crate::config::Frequencies::Auto;
    let Err(err) = BearingProcessor::new(&config.array, &config.bearing, 4096.0) else {
        panic!("the fixed-frequency chain took \"auto\"");
    };
    assert_eq!(err, BearingError::FrequenciesAuto);
    assert!(err.to_string().contains("bearing.frequencies_hz"), "{err}");
}
