//! Snapshot spectra: per sensor and snapshot, the Hann-windowed, zero-padded DFT at the bin
//! nearest each configured frequency (INTERFACE.md section 2:
//! X[k] = sum_t x[t] exp(-j 2 pi k t / N), rustfft's forward sign).
//!
//! Two ways to the same numbers, chosen when the stage is built: a direct DFT of the few
//! bins needed (tables of w[t] exp(-j 2 pi k t / N) per bin, two dot products per bin and
//! sensor: snapshot_len * bins multiply-adds, in double precision) or one single-precision
//! complex FFT per two sensors (about fft_len * log2(fft_len) operations, whatever the
//! number of bins). The paper's three tonals on a 1024-point snapshot go the direct way,
//! a little cheaper than the FFT (17.5 against 19-20 us on 23 sensors).

use std::sync::Arc;

use num_complex::Complex32;
use rustfft::{Fft, FftPlanner};

use super::kernels::dft_rows;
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
    #[error("frequency slot {slot} of {slots}")]
    Slot { slot: usize, slots: usize },
    #[error("bin {bin} of {fft_len} carries no phase (bins 0 and fft_len/2) or is beyond them")]
    Bin { bin: usize, fft_len: usize },
}

/// How the bins are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpectrumMethod {
    Direct,
    Fft,
}

impl SpectrumMethod {
    /// The cheaper method: direct while its snapshot_len * bins multiply-add pairs stay
    /// below the single-precision FFT's ~fft_len * log2(fft_len) / 3 (measured crossover
    /// between 3 and 4 bins at 1024 points and 23 sensors: direct 17.5 us at 3 bins, 50 us
    /// at 8, the FFT 19-20 us whatever the bins, on a quiet core; the double FFT it replaced
    /// took 30-33 us and crossed near 5 bins; see benches/stages.rs).
    pub fn cheaper(snapshot_len: usize, fft_len: usize, bins: usize) -> Self {
        let log2 = (usize::BITS - fft_len.max(2).leading_zeros()) as usize;
        if snapshot_len.saturating_mul(bins).saturating_mul(3) <= fft_len.saturating_mul(log2) {
            SpectrumMethod::Direct
        } else {
            SpectrumMethod::Fft
        }
    }
}

/// The FFT path's plan and buffers: a complex FFT in place, two sensors at once, in
/// single precision, as the samples come (two thirds of the time of a double FFT; its
/// rounding, at most 1.3e-7 of the windowed snapshot's norm in the tests, spread over all
/// bins, lies far below the noise that any bin carries). The bins read are untangled in
/// double precision.
struct FftPath {
    fft: Arc<dyn Fft<f32>>,
    /// The window in single precision.
    window: Vec<f32>,
    buffer: Vec<Complex32>,
    scratch: Vec<Complex32>,
}

/// The snapshot spectrum stage, built once: plans the FFT or tabulates the windowed DFT
/// kernels and sizes every buffer, so that [`SnapshotSpectrum::process`] does not allocate.
pub struct SnapshotSpectrum {
    /// Periodic Hann window of `snapshot_len` samples: w[t] = (1 - cos(2 pi t / n)) / 2.
    window: Vec<f64>,
    fft_len: usize,
    fft: Option<FftPath>,
    /// Direct path: per bin, w[t] cos(2 pi k t / N) then -w[t] sin(2 pi k t / N), t in
    /// 0..snapshot_len, bins in config order.
    kernels: Vec<f64>,
    /// Direct path: sensors x kernel rows of dot products.
    sums: Vec<f64>,
    /// FFT bin read for each configured frequency, in config order.
    bins: Vec<usize>,
    sensors: usize,
}

impl SnapshotSpectrum {
    /// A stage for snapshots of `snapshot_len` samples of each of `sensors` sensors,
    /// zero-padded to `fft_len`, reading the bins nearest `frequencies_hz`, by the cheaper
    /// method.
    pub fn new(
        snapshot_len: usize,
        fft_len: usize,
        sample_rate_hz: f64,
        frequencies_hz: &[f64],
        sensors: usize,
    ) -> Result<Self, SpectrumError> {
        let method = SpectrumMethod::cheaper(snapshot_len, fft_len, frequencies_hz.len());
        Self::with_method(
            snapshot_len,
            fft_len,
            sample_rate_hz,
            frequencies_hz,
            sensors,
            method,
        )
    }

    /// As [`new`](Self::new), by `method`.
    pub fn with_method(
        snapshot_len: usize,
        fft_len: usize,
        sample_rate_hz: f64,
        frequencies_hz: &[f64],
        sensors: usize,
        method: SpectrumMethod,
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
        let window: Vec<f64> = (0..snapshot_len)
            .map(|t| {
                0.5 * (1.0 - (2.0 * std::f64::consts::PI * t as f64 / snapshot_len as f64).cos())
            })
            .collect();
        let mut kernels = Vec::new();
        let mut fft = None;
        match method {
            SpectrumMethod::Direct => {
                kernels = vec![0.0; 2 * snapshot_len * bins.len()];
                for (rows, &bin) in kernels.chunks_exact_mut(2 * snapshot_len).zip(&bins) {
                    fill_kernel_rows(rows, &window, bin, fft_len);
                }
            }
            SpectrumMethod::Fft => {
                let plan = FftPlanner::<f32>::new().plan_fft_forward(fft_len);
                let zero = Complex32::new(0.0, 0.0);
                fft = Some(FftPath {
                    window: window.iter().map(|&w| w as f32).collect(),
                    buffer: vec![zero; fft_len],
                    scratch: vec![zero; plan.get_inplace_scratch_len()],
                    fft: plan,
                });
            }
        }
        Ok(SnapshotSpectrum {
            window,
            fft_len,
            fft,
            sums: if kernels.is_empty() {
                Vec::new()
            } else {
                vec![0.0; sensors * 2 * bins.len()]
            },
            kernels,
            bins,
            sensors,
        })
    }

    /// The method chosen.
    pub fn method(&self) -> SpectrumMethod {
        if self.fft.is_some() {
            SpectrumMethod::Fft
        } else {
            SpectrumMethod::Direct
        }
    }

    /// Samples per sensor in one snapshot.
    pub fn snapshot_len(&self) -> usize {
        self.window.len()
    }

    /// The FFT length (the DFT length of the direct path).
    pub fn fft_len(&self) -> usize {
        self.fft_len
    }

    /// The bin read for each configured frequency, in config order.
    pub fn bins(&self) -> &[usize] {
        &self.bins
    }

    /// Sensors per snapshot.
    pub fn sensors(&self) -> usize {
        self.sensors
    }

    /// The bin nearest `frequency_hz` at `sample_rate_hz`, if it carries phase (between bin
    /// 1 and fft_len / 2, exclusive): the rule [`Self::new`] applies to its frequencies.
    pub fn nearest_bin(&self, frequency_hz: f64, sample_rate_hz: f64) -> Option<usize> {
        let exact = frequency_hz * self.fft_len as f64 / sample_rate_hz;
        if !(exact.is_finite() && exact > 0.0) {
            return None;
        }
        // `as` saturates; the doubling must too.
        let bin = exact.round() as usize;
        (bin > 0 && bin.saturating_mul(2) < self.fft_len).then_some(bin)
    }

    /// Reads `bin` for frequency slot `slot` from now on (a line whose frequency has
    /// drifted, or a slot given to another line): on the direct path that slot's kernel
    /// rows are tabulated again, as [`Self::new`] tabulates them (the same numbers).
    /// Allocates nothing.
    pub fn set_bin(&mut self, slot: usize, bin: usize) -> Result<(), SpectrumError> {
        let slots = self.bins.len();
        if slot >= slots {
            return Err(SpectrumError::Slot { slot, slots });
        }
        if bin == 0 || bin.saturating_mul(2) >= self.fft_len {
            return Err(SpectrumError::Bin {
                bin,
                fft_len: self.fft_len,
            });
        }
        if self.fft.is_none() {
            let n = self.window.len();
            let rows = &mut self.kernels[slot * 2 * n..(slot + 1) * 2 * n];
            fill_kernel_rows(rows, &self.window, bin, self.fft_len);
        }
        self.bins[slot] = bin;
        Ok(())
    }

    /// Transforms one snapshot. `snapshot` is sensor-major: the `snapshot_len` samples of
    /// sensor m are `snapshot[m * snapshot_len..(m + 1) * snapshot_len]`. Writes, for
    /// each frequency f (config order) and sensor m, the complex amplitude at f's bin to
    /// `out[f * sensors + m]`.
    ///
    /// Returns false, writing nothing, when the slice lengths are not
    /// `sensors * snapshot_len` and `frequencies * sensors`.
    pub fn process(&mut self, snapshot: &[f32], out: &mut [C64]) -> bool {
        let n = self.window.len();
        let sensors = self.sensors;
        if snapshot.len() != sensors * n || out.len() != self.bins.len() * sensors {
            return false;
        }
        if let Some(path) = self.fft.as_mut() {
            // Sensors a and b as one signal a + i b: its transform Z gives, at a bin k
            // within (0, N / 2), A_k = (Z_k + conj Z_{N-k}) / 2 and
            // B_k = (Z_k - conj Z_{N-k}) / 2i. A real FFT per sensor does about the same
            // butterflies and then untangles every bin, not only the few read here.
            let (fft_len, bins) = (self.fft_len, &self.bins);
            for m in (0..sensors).step_by(2) {
                let a = &snapshot[m * n..(m + 1) * n];
                let pair = m + 1 < sensors;
                let (head, tail) = path.buffer.split_at_mut(n);
                if pair {
                    let b = &snapshot[(m + 1) * n..(m + 2) * n];
                    for (((z, &x), &y), &w) in head.iter_mut().zip(a).zip(b).zip(&path.window) {
                        *z = Complex32::new(x * w, y * w);
                    }
                } else {
                    for ((z, &x), &w) in head.iter_mut().zip(a).zip(&path.window) {
                        *z = Complex32::new(x * w, 0.0);
                    }
                }
                // In place: the zero padding is rewritten each time.
                tail.fill(Complex32::new(0.0, 0.0));
                path.fft
                    .process_with_scratch(&mut path.buffer, &mut path.scratch);
                let at = |k: usize| {
                    let z = path.buffer[k];
                    C64::new(f64::from(z.re), f64::from(z.im))
                };
                for (f, &bin) in bins.iter().enumerate() {
                    let zk = at(bin);
                    if !pair {
                        out[f * sensors + m] = zk;
                        continue;
                    }
                    // `new` and `set_bin` hold 0 < bin < N / 2.
                    let zn = at(fft_len - bin).conj();
                    let (sum, diff) = (zk + zn, zk - zn);
                    out[f * sensors + m] = sum * 0.5;
                    out[f * sensors + m + 1] = C64::new(0.5 * diff.im, -0.5 * diff.re);
                }
            }
        } else {
            dft_rows(snapshot, &self.kernels, n, &mut self.sums);
            let rows = 2 * self.bins.len();
            for (m, sums) in self.sums.chunks_exact(rows).enumerate() {
                for (f, part) in sums.chunks_exact(2).enumerate() {
                    out[f * sensors + m] = C64::new(part[0], part[1]);
                }
            }
        }
        true
    }
}

/// The direct path's two kernel rows of `bin`: w[t] cos(2 pi k t / N), then
/// -w[t] sin(2 pi k t / N), t in 0..window.len(), into `rows` (2 window lengths).
fn fill_kernel_rows(rows: &mut [f64], window: &[f64], bin: usize, fft_len: usize) {
    let n = window.len();
    // The phase from k t mod N in integers: no rounding grows with t.
    let phase =
        |t: usize| -2.0 * std::f64::consts::PI * ((bin * t) % fft_len) as f64 / fft_len as f64;
    let (re, im) = rows.split_at_mut(n);
    for (t, (r, i)) in re.iter_mut().zip(im.iter_mut()).enumerate() {
        *r = window[t] * phase(t).cos();
        *i = window[t] * phase(t).sin();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The windowed DFT at bin k written out: sum_t w[t] x[t] exp(-j 2 pi k t / N).
    fn naive_dft_bin(x: &[f32], fft_len: usize, bin: usize) -> C64 {
        let n = x.len();
        let mut sum = C64::new(0.0, 0.0);
        for (t, &v) in x.iter().enumerate() {
            let v = f64::from(v);
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * t as f64 / n as f64).cos();
            let phase = -2.0 * std::f64::consts::PI * (bin * t) as f64 / fft_len as f64;
            sum += C64::from_polar(w * v, phase);
        }
        sum
    }

    /// How far `method` may stand from the naive DFT at a bin of the snapshot `x`: double
    /// rounding relative to the bin for the direct path; for the single-precision FFT,
    /// relative to the windowed snapshot's norm (an FFT's rounding spreads over its bins,
    /// so a weak bin carries the strong bins' share). Measured: at most 1.3e-7 of the norm
    /// (300 samples, 512 points, 13 bins of random snapshots).
    fn tolerance(method: SpectrumMethod, x: &[f32], reference: C64) -> f64 {
        match method {
            SpectrumMethod::Direct => 1e-10 * (1.0 + reference.norm()),
            SpectrumMethod::Fft => {
                let n = x.len();
                let norm = x
                    .iter()
                    .enumerate()
                    .map(|(t, &v)| {
                        let w =
                            0.5 - 0.5 * (2.0 * std::f64::consts::PI * t as f64 / n as f64).cos();
                        (w * f64::from(v)).powi(2)
                    })
                    .sum::<f64>()
                    .sqrt();
                3e-7 * norm
            }
        }
    }

    #[test]
    fn matches_a_naive_windowed_dft_at_the_nearest_bin() {
        let (snap, fft_len, fs, sensors) = (300, 512, 4096.0, 3);
        // 444 Hz -> bin 55.5 -> 56; 1000 Hz -> 125; 7.9 Hz -> 0.99 -> 1.
        let freqs = [444.0, 1000.0, 7.9];
        for method in [SpectrumMethod::Direct, SpectrumMethod::Fft] {
            let mut stage =
                SnapshotSpectrum::with_method(snap, fft_len, fs, &freqs, sensors, method).unwrap();
            assert_eq!(stage.method(), method);
            assert_eq!(stage.bins(), &[56, 125, 1]);
            let mut rng = rand::rngs::StdRng::seed_from_u64(7);
            let snapshot: Vec<f32> = (0..snap * sensors)
                .map(|_| rng.random::<f32>() - 0.5)
                .collect();
            let mut out = vec![C64::new(0.0, 0.0); freqs.len() * sensors];
            assert!(stage.process(&snapshot, &mut out));
            for (f, &bin) in [56usize, 125, 1].iter().enumerate() {
                for m in 0..sensors {
                    let x = &snapshot[m * snap..(m + 1) * snap];
                    let reference = naive_dft_bin(x, fft_len, bin);
                    let got = out[f * sensors + m];
                    assert!(
                        (got - reference).norm() < tolerance(method, x, reference),
                        "f {f} m {m}: {got} vs {reference}"
                    );
                }
            }
            // A second snapshot through the same buffers gives the same answer again.
            let mut again = vec![C64::new(0.0, 0.0); out.len()];
            assert!(stage.process(&snapshot, &mut again));
            assert_eq!(out, again);
        }
    }

    #[test]
    fn a_slot_moved_to_another_bin_reads_it_as_a_naive_dft_does() {
        let (snap, fft_len, fs, sensors) = (300, 512, 4096.0, 2);
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let snapshot: Vec<f32> = (0..snap * sensors)
            .map(|_| rng.random::<f32>() - 0.5)
            .collect();
        for method in [SpectrumMethod::Direct, SpectrumMethod::Fft] {
            // Slots at 444 Hz (bin 56) and 1000 Hz (bin 125); slot 1 moves to bin 57.
            let mut stage =
                SnapshotSpectrum::with_method(snap, fft_len, fs, &[444.0, 1000.0], sensors, method)
                    .unwrap();
            assert_eq!(stage.nearest_bin(452.0, fs), Some(57));
            assert_eq!(stage.nearest_bin(2047.0, fs), None, "bin 256 = fft_len / 2");
            stage.set_bin(1, 57).unwrap();
            assert_eq!(stage.bins(), &[56, 57]);
            let mut out = vec![C64::new(0.0, 0.0); 2 * sensors];
            assert!(stage.process(&snapshot, &mut out));
            for (slot, bin) in [(0, 56), (1, 57)] {
                for m in 0..sensors {
                    let x = &snapshot[m * snap..(m + 1) * snap];
                    let reference = naive_dft_bin(x, fft_len, bin);
                    let got = out[slot * sensors + m];
                    assert!((got - reference).norm() < tolerance(method, x, reference));
                }
            }
            assert_eq!(
                stage.set_bin(2, 57),
                Err(SpectrumError::Slot { slot: 2, slots: 2 })
            );
            assert!(matches!(
                stage.set_bin(0, 256),
                Err(SpectrumError::Bin { .. })
            ));
            assert!(matches!(
                stage.set_bin(0, 0),
                Err(SpectrumError::Bin { .. })
            ));
            assert_eq!(stage.bins(), &[56, 57], "a refused move changes nothing");
        }
    }

    #[test]
    fn few_bins_go_direct_many_bins_go_through_the_fft() {
        assert_eq!(
            SpectrumMethod::cheaper(1024, 1024, 3),
            SpectrumMethod::Direct
        );
        assert_eq!(SpectrumMethod::cheaper(1024, 1024, 4), SpectrumMethod::Fft);
        assert_eq!(SpectrumMethod::cheaper(1024, 1024, 16), SpectrumMethod::Fft);
        let stage = SnapshotSpectrum::new(1024, 1024, 8192.0, &[444.0, 666.0, 702.0], 23);
        assert_eq!(stage.unwrap().method(), SpectrumMethod::Direct);
    }

    #[test]
    fn tone_phase_follows_the_forward_sign() {
        // x[t] = cos(2 pi k0 t / N + phi) on an exact bin: X[k0] = (sum w / 2) exp(+j phi).
        let (n, k0, phi) = (256usize, 20usize, 0.7);
        for method in [SpectrumMethod::Direct, SpectrumMethod::Fft] {
            let mut stage =
                SnapshotSpectrum::with_method(n, n, n as f64, &[k0 as f64], 1, method).unwrap();
            let x: Vec<f32> = (0..n)
                .map(|t| {
                    (2.0 * std::f64::consts::PI * (k0 * t) as f64 / n as f64 + phi).cos() as f32
                })
                .collect();
            let mut out = [C64::new(0.0, 0.0)];
            assert!(stage.process(&x, &mut out));
            // Periodic Hann sums to n / 2.
            let expected = C64::from_polar(n as f64 / 4.0, phi);
            // The f32 samples carry up to 6e-8 rounding each: ~1e-6 on |X| = 64.
            assert!(
                (out[0] - expected).norm() < 1e-5,
                "{} vs {expected}",
                out[0]
            );
        }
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
