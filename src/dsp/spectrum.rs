//! Snapshot spectra: one Hann-windowed, zero-padded real FFT per sensor and snapshot,
//! read at the bin nearest each configured frequency (CONVENTIONS section 2:
//! X[k] = sum_t x[t] exp(-j 2 pi k t / N), rustfft's forward sign).

use std::sync::Arc;

use realfft::{RealFftPlanner, RealToComplex};

use super::C64;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    #[error("snapshot length {snapshot_len} is shorter than 4 samples")]
    SnapshotTooShort { snapshot_len: usize },
    #[error("FFT length {fft_len} is shorter than the snapshot length {snapshot_len}")]
    FftTooShort { fft_len: usize, snapshot_len: usize },
    #[error("sample rate {0} Hz is not a positive finite rate")]
    SampleRate(f64),
    #[error("no sensors")]
    NoSensors,
    #[error(
        "frequency {frequency_hz} Hz falls on FFT bin {bin} of {fft_len} at {sample_rate_hz} Hz; \
         bins 0 and fft_len/2 carry no phase (the frequency must lie between one bin and \
         half a bin below the Nyquist frequency)"
    )]
    FrequencyOutOfBand {
        frequency_hz: f64,
        bin: usize,
        fft_len: usize,
        sample_rate_hz: f64,
    },
}

/// The snapshot spectrum stage, built once: plans the FFT, computes the window and sizes
/// every buffer, so that [`SnapshotSpectrum::process`] does not allocate.
pub struct SnapshotSpectrum {
    fft: Arc<dyn RealToComplex<f64>>,
    /// Periodic Hann window of `snapshot_len` samples: w[t] = (1 - cos(2 pi t / n)) / 2.
    window: Vec<f64>,
    input: Vec<f64>,
    output: Vec<C64>,
    scratch: Vec<C64>,
    /// FFT bin read for each configured frequency, in config order.
    bins: Vec<usize>,
    sensors: usize,
}

impl SnapshotSpectrum {
    /// A stage for snapshots of `snapshot_len` samples of each of `sensors` sensors,
    /// zero-padded to `fft_len`, reading the bins nearest `frequencies_hz`.
    pub fn new(
        snapshot_len: usize,
        fft_len: usize,
        sample_rate_hz: f64,
        frequencies_hz: &[f64],
        sensors: usize,
    ) -> Result<Self, SpectrumError> {
        if snapshot_len < 4 {
            return Err(SpectrumError::SnapshotTooShort { snapshot_len });
        }
        if fft_len < snapshot_len {
            return Err(SpectrumError::FftTooShort {
                fft_len,
                snapshot_len,
            });
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(SpectrumError::SampleRate(sample_rate_hz));
        }
        if sensors == 0 {
            return Err(SpectrumError::NoSensors);
        }
        let mut bins = Vec::with_capacity(frequencies_hz.len());
        for &frequency_hz in frequencies_hz {
            let exact = frequency_hz * fft_len as f64 / sample_rate_hz;
            let bin = if exact.is_finite() && exact > 0.0 {
                exact.round() as usize
            } else {
                0
            };
            if bin == 0 || 2 * bin >= fft_len {
                return Err(SpectrumError::FrequencyOutOfBand {
                    frequency_hz,
                    bin,
                    fft_len,
                    sample_rate_hz,
                });
            }
            bins.push(bin);
        }
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(fft_len);
        let window = (0..snapshot_len)
            .map(|t| {
                0.5 * (1.0 - (2.0 * std::f64::consts::PI * t as f64 / snapshot_len as f64).cos())
            })
            .collect();
        Ok(SnapshotSpectrum {
            input: fft.make_input_vec(),
            output: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            fft,
            window,
            bins,
            sensors,
        })
    }

    /// Samples per sensor in one snapshot.
    pub fn snapshot_len(&self) -> usize {
        self.window.len()
    }

    /// The FFT length.
    pub fn fft_len(&self) -> usize {
        self.input.len()
    }

    /// The bin read for each configured frequency, in config order.
    pub fn bins(&self) -> &[usize] {
        &self.bins
    }

    /// Sensors per snapshot.
    pub fn sensors(&self) -> usize {
        self.sensors
    }

    /// Transforms one snapshot. `snapshot` is sensor-major: the `snapshot_len` samples of
    /// sensor m are `snapshot[m * snapshot_len..(m + 1) * snapshot_len]`. Writes, for
    /// each frequency f (config order) and sensor m, the complex amplitude at f's bin to
    /// `out[f * sensors + m]`.
    ///
    /// Returns false, writing nothing, when the slice lengths are not
    /// `sensors * snapshot_len` and `frequencies * sensors`.
    pub fn process(&mut self, snapshot: &[f64], out: &mut [C64]) -> bool {
        let n = self.window.len();
        let sensors = self.sensors;
        if snapshot.len() != sensors * n || out.len() != self.bins.len() * sensors {
            return false;
        }
        for (m, samples) in snapshot.chunks_exact(n).enumerate() {
            let (head, tail) = self.input.split_at_mut(n);
            for ((x, &s), &w) in head.iter_mut().zip(samples).zip(&self.window) {
                *x = s * w;
            }
            // The FFT uses its input as scratch: the zero padding is rewritten each time.
            tail.fill(0.0);
            if self
                .fft
                .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
                .is_err()
            {
                // Unreachable: every buffer was made by the plan itself.
                return false;
            }
            for (f, &bin) in self.bins.iter().enumerate() {
                out[f * sensors + m] = self.output[bin];
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The windowed DFT at bin k written out: sum_t w[t] x[t] exp(-j 2 pi k t / N).
    fn naive_dft_bin(x: &[f64], fft_len: usize, bin: usize) -> C64 {
        let n = x.len();
        let mut sum = C64::new(0.0, 0.0);
        for (t, &v) in x.iter().enumerate() {
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * t as f64 / n as f64).cos();
            let phase = -2.0 * std::f64::consts::PI * (bin * t) as f64 / fft_len as f64;
            sum += C64::from_polar(w * v, phase);
        }
        sum
    }

    #[test]
    fn matches_a_naive_windowed_dft_at_the_nearest_bin() {
        let (snap, fft_len, fs, sensors) = (300, 512, 4096.0, 3);
        // 444 Hz -> bin 55.5 -> 56; 1000 Hz -> 125; 7.9 Hz -> 0.99 -> 1.
        let freqs = [444.0, 1000.0, 7.9];
        let mut stage = SnapshotSpectrum::new(snap, fft_len, fs, &freqs, sensors).unwrap();
        assert_eq!(stage.bins(), &[56, 125, 1]);
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let snapshot: Vec<f64> = (0..snap * sensors)
            .map(|_| rng.random::<f64>() - 0.5)
            .collect();
        let mut out = vec![C64::new(0.0, 0.0); freqs.len() * sensors];
        assert!(stage.process(&snapshot, &mut out));
        for (f, &bin) in [56usize, 125, 1].iter().enumerate() {
            for m in 0..sensors {
                let reference = naive_dft_bin(&snapshot[m * snap..(m + 1) * snap], fft_len, bin);
                let got = out[f * sensors + m];
                assert!(
                    (got - reference).norm() < 1e-10 * (1.0 + reference.norm()),
                    "f {f} m {m}: {got} vs {reference}"
                );
            }
        }
        // A second snapshot through the same buffers gives the same answer again.
        let mut again = vec![C64::new(0.0, 0.0); out.len()];
        assert!(stage.process(&snapshot, &mut again));
        assert_eq!(out, again);
    }

    #[test]
    fn tone_phase_follows_the_forward_sign() {
        // x[t] = cos(2 pi k0 t / N + phi) on an exact bin: X[k0] = (sum w / 2) exp(+j phi).
        let (n, k0, phi) = (256usize, 20usize, 0.7);
        let mut stage = SnapshotSpectrum::new(n, n, n as f64, &[k0 as f64], 1).unwrap();
        let x: Vec<f64> = (0..n)
            .map(|t| (2.0 * std::f64::consts::PI * (k0 * t) as f64 / n as f64 + phi).cos())
            .collect();
        let mut out = [C64::new(0.0, 0.0)];
        assert!(stage.process(&x, &mut out));
        // Periodic Hann sums to n / 2.
        let expected = C64::from_polar(n as f64 / 4.0, phi);
        assert!(
            (out[0] - expected).norm() < 1e-9,
            "{} vs {expected}",
            out[0]
        );
    }

    #[test]
    fn rejects_bad_sizes_and_out_of_band_frequencies() {
        assert!(matches!(
            SnapshotSpectrum::new(512, 256, 4096.0, &[444.0], 2),
            Err(SpectrumError::FftTooShort { .. })
        ));
        assert!(matches!(
            SnapshotSpectrum::new(512, 512, 4096.0, &[2047.0], 2),
            Err(SpectrumError::FrequencyOutOfBand { bin: 256, .. })
        ));
        assert!(matches!(
            SnapshotSpectrum::new(512, 512, 4096.0, &[1.0], 2),
            Err(SpectrumError::FrequencyOutOfBand { bin: 0, .. })
        ));
        let mut stage = SnapshotSpectrum::new(8, 8, 8.0, &[2.0], 2).unwrap();
        let mut out = [C64::new(0.0, 0.0); 2];
        assert!(!stage.process(&[0.0; 15], &mut out));
    }
}
