//! Lines in one integrated LOFAR spectrum: each bin's background level from its
//! neighbours (the median of a split window either side of a guard) and its spread (the
//! median absolute deviation, relative to the level, of the bins around it), peaks
//! standing out of it, sidelobes of stronger peaks left out, and each peak's frequency
//! interpolated for the Hann window.

use std::ops::Range;

use crate::base::stats::MAD_TO_SIGMA;

use super::LineDetection;

/// Bins either side of the bin under test left out of its background: the Hann main
/// lobe (2 bins) and one of drift (a line drifting by 2 bins over the period smears
/// +-1 bin).
pub const GUARD_BINS: usize = 3;
/// Bins either side beyond the guard whose median is the background (32 in all: the
/// median's spread is ~1/5 of one bin's, and two other lines among them move it little).
pub const BACKGROUND_BINS: usize = 16;
/// A peak this close to a stronger one, bins, and this far below it, is the stronger
/// one's sidelobe (Hann's highest is -31.5 dB at 2.5 bins, -41 dB at 3.5, -48 dB at 4.5:
/// 5 bins leave none of a line up to ~50 dB above its detection threshold).
pub const SIDELOBE_BINS: usize = 5;
/// ...in power above the background, dB: 6 dB of margin on the highest sidelobe.
pub const SIDELOBE_DB: f64 = 25.0;
/// Band bins either side whose deviations from their backgrounds give a bin's spread.
/// An average of periodograms deviates from its mean by the same fraction at every
/// frequency (1 / sqrt of the independent averages), so the spread is estimated relative
/// to the level, over many bins: from its 32 neighbours alone, the spread's own error
/// (~30%) let noise through at z = 9, and from 129 bins (~13%) at z = 6.
pub const SPREAD_BINS: usize = 200;
/// Buffers of the search, sized once.
pub(crate) struct PeakFinder {
    /// Indices of the power spectrum searched for peaks; both neighbours exist.
    band: Range<usize>,
    /// z-score a peak must reach.
    z_threshold: f64,
    /// Background level of each band bin, its deviation from it relative to it, and the
    /// spread (standard deviation) of those deviations near it.
    level: Vec<f64>,
    deviation: Vec<f64>,
    spread: Vec<f64>,
    scratch: Vec<f64>,
    /// The spread's window of deviations, sorted (one more than the window: a value comes
    /// in before one goes out).
    window: Vec<f64>,
    candidates: Vec<Candidate>,
}

#[derive(Debug, Clone, Copy)]
struct Candidate {
    index: usize,
    excess: f64,
    z: f64,
}

impl PeakFinder {
    /// A search of `band` (indices of a power spectrum, at least one bin in from both
    /// ends) for peaks `snr_db` above the background's spread.
    pub fn new(band: Range<usize>, snr_db: f64) -> Self {
        let n = band.len();
        PeakFinder {
            band,
            z_threshold: 10f64.powf(snr_db / 10.0),
            level: vec![0.0; n],
            deviation: vec![0.0; n],
            spread: vec![0.0; n],
            scratch: vec![0.0; 2 * BACKGROUND_BINS],
            window: Vec::with_capacity(2 * SPREAD_BINS + 2),
            candidates: Vec::with_capacity(n),
        }
    }

    /// Appends to `out` the strongest `max` peaks of `power` (bin `first_bin` at index 0,
    /// bins `bin_hz` apart), in frequency order, stamped `time_ns`.
    pub fn find(
        &mut self,
        power: &[f64],
        first_bin: usize,
        bin_hz: f64,
        time_ns: i64,
        max: usize,
        out: &mut Vec<LineDetection>,
    ) {
        self.backgrounds(power);
        self.candidates.clear();
        let start = self.band.start;
        for (i, p) in self.band.clone().enumerate() {
            let (level, spread) = (self.level[i], self.spread[i] * self.level[i]);
            let excess = power[p] - level;
            if !(spread > 0.0 && excess >= self.z_threshold * spread) {
                continue;
            }
            if power[p] >= power[p - 1] && power[p] > power[p + 1] {
                self.candidates.push(Candidate {
                    index: p,
                    excess,
                    z: excess / spread,
                });
            }
        }
        // Strongest first; a weaker one near a much stronger one is its sidelobe.
        self.candidates
            .sort_unstable_by(|a, b| b.excess.total_cmp(&a.excess));
        let ratio = 10f64.powf(-SIDELOBE_DB / 10.0);
        let mut kept = 0;
        for c in 0..self.candidates.len() {
            let this = self.candidates[c];
            let sidelobe = self.candidates[..kept].iter().any(|s| {
                s.index.abs_diff(this.index) <= SIDELOBE_BINS && this.excess < s.excess * ratio
            });
            if !sidelobe {
                self.candidates[kept] = this;
                kept += 1;
            }
        }
        self.candidates.truncate(kept.min(max));
        self.candidates.sort_unstable_by_key(|c| c.index);
        for c in &self.candidates {
            let (p, level) = (c.index, self.level[c.index - start]);
            let magnitude = |q: usize| (power[q] - level).max(0.0).sqrt();
            let delta = hann_peak_offset(magnitude(p - 1), magnitude(p), magnitude(p + 1));
            let gain = hann_scalloping_gain(delta);
            out.push(LineDetection {
                time_ns,
                frequency_hz: ((first_bin + p) as f64 + delta) * bin_hz,
                snr_db: 10.0 * (c.z * gain).log10(),
                bin_snr_db: 10.0 * (c.excess / level * gain).log10(),
            });
        }
    }

    /// Each band bin's background: the median of the bins `GUARD_BINS + 1` to
    /// `GUARD_BINS + BACKGROUND_BINS` away on either side (those that exist); and its
    /// spread relative to it: `MAD_TO_SIGMA` times the median of |power / level - 1| over
    /// the band bins within `SPREAD_BINS`.
    fn backgrounds(&mut self, power: &[f64]) {
        for (i, p) in self.band.clone().enumerate() {
            let mut n = 0;
            let below =
                p.saturating_sub(GUARD_BINS + BACKGROUND_BINS)..p.saturating_sub(GUARD_BINS);
            let above = (p + GUARD_BINS + 1).min(power.len())
                ..(p + GUARD_BINS + BACKGROUND_BINS + 1).min(power.len());
            for q in below.chain(above) {
                self.scratch[n] = power[q];
                n += 1;
            }
            let level = if n == 0 {
                0.0
            } else {
                median(&mut self.scratch[..n])
            };
            self.level[i] = level;
            self.deviation[i] = if level > 0.0 {
                (power[p] / level - 1.0).abs()
            } else {
                0.0
            };
        }
        sliding_medians(
            &self.deviation,
            SPREAD_BINS,
            &mut self.window,
            &mut self.spread,
        );
        for s in &mut self.spread {
            *s *= MAD_TO_SIGMA;
        }
    }
}

/// For every i: `out[i]` = the median (as [`median`]) of `values` within `half` of i (those
/// that exist). The window slides: kept sorted in `window`, one value in and one out per
/// step by binary search, against a selection over 2 half + 1 values per bin (that
/// selection was 2.4% of a traffic replay).
fn sliding_medians(values: &[f64], half: usize, window: &mut Vec<f64>, out: &mut [f64]) {
    let rank = |w: &[f64], x: f64| w.partition_point(|v| v.total_cmp(&x).is_lt());
    window.clear();
    let (mut lo, mut hi) = (0, 0);
    for (i, o) in out.iter_mut().enumerate().take(values.len()) {
        let end = (i + half + 1).min(values.len());
        while hi < end {
            let x = values[hi];
            let at = rank(window, x);
            window.insert(at, x);
            hi += 1;
        }
        while lo + half < i {
            // total_cmp's equal is the same bits: the value found is the one going out.
            let at = rank(window, values[lo]);
            window.remove(at);
            lo += 1;
        }
        *o = window[window.len() / 2];
    }
}

/// The median of `values` (the upper one of an even count), reordering them.
fn median(values: &mut [f64]) -> f64 {
    let mid = values.len() / 2;
    *values.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// The offset, in bins, of a tone from the bin whose Hann-windowed magnitude is `at`, from
/// the magnitudes of the bins below and above: delta = 2 (above - below) / (below + 2 at +
/// above), in [-0.5, 0.5]. Exact for a lone tone: the magnitudes of a Hann window's
/// transform at delta, 1 - delta and 1 + delta bins are g / ((1 - delta)(1 + delta)), g /
/// ((1 - delta)(2 - delta)) and g / ((1 + delta)(2 + delta)) with g = sinc(delta), whose
/// difference over that sum is delta / 2. (Measured against a quadratic on the log power:
/// `lines::tests::lofar`.)
pub fn hann_peak_offset(below: f64, at: f64, above: f64) -> f64 {
    let sum = below + 2.0 * at + above;
    if !(sum > 0.0) {
        return 0.0;
    }
    (2.0 * (above - below) / sum).clamp(-0.5, 0.5)
}

/// The Hann window's loss in power of a tone `delta` bins off its bin, as a gain to undo
/// it: (W(0) / W(delta))^2 with |W(delta)| = sinc(delta) / (1 - delta^2); 1.42 dB at half a
/// bin.
pub fn hann_scalloping_gain(delta: f64) -> f64 {
    let d = delta.abs().min(0.5);
    if d < 1e-9 {
        return 1.0;
    }
    let x = std::f64::consts::PI * d;
    let w = (x.sin() / x) / (1.0 - d * d);
    1.0 / (w * w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The sliding window's medians are the selections' over each window, bit for bit:
    /// random values with repeats, windows wider than the values and of one value.
    #[test]
    fn sliding_medians_are_each_windows_median() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for (len, half) in [(630, 200), (50, 200), (400, 3), (1, 0), (17, 0), (0, 4)] {
            let values: Vec<f64> = (0..len)
                .map(|_| (rng.random::<f64>() * 20.0).floor() / 7.0)
                .collect();
            let mut window = Vec::with_capacity(2 * half + 2);
            let mut got = vec![f64::NAN; len];
            sliding_medians(&values, half, &mut window, &mut got);
            for i in 0..len {
                let near = i.saturating_sub(half)..(i + half + 1).min(len);
                let mut scratch = values[near].to_vec();
                let want = median(&mut scratch);
                assert_eq!(
                    got[i].to_bits(),
                    want.to_bits(),
                    "len {len} half {half} i {i}"
                );
            }
            assert!(window.capacity() <= 2 * half + 2 || len == 0);
        }
    }
}
