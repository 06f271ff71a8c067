//! The snapshot gate: a snapshot whose power is far from the recent level (a spike, a
//! dropout, a transient) is left out of the covariance, and counted.
//!
//! The rule: the power of a snapshot is the mean square of its samples over the
//! subarray. Its reference is the median power of the last [`HISTORY`] snapshots (left out
//! or not, so that a change of level that lasts becomes the new level within half the
//! history). A snapshot more than [`RATIO`] times above or below the reference is left out.
//! The first [`WARM_UP`] snapshots of a stream have no reference and are all taken. At
//! the default 0.125 s snapshots the history is 4 s, so bursts up to 2 s are left out
//! whole; a ship's level changes by far less than 10 dB in 4 s.

/// Snapshots whose powers make the reference.
pub const HISTORY: usize = 32;
/// Snapshots of a stream taken before the gate has a reference.
pub const WARM_UP: usize = 4;
/// How far (in power) from the reference a snapshot may lie: 10 dB.
pub const RATIO: f64 = 10.0;

/// The gate's state: a ring of recent snapshot powers and scratch for the median.
#[derive(Debug, Clone)]
pub struct SnapshotGate {
    powers: [f64; HISTORY],
    len: usize,
    next: usize,
    scratch: [f64; HISTORY],
}

impl Default for SnapshotGate {
    fn default() -> Self {
        SnapshotGate {
            powers: [0.0; HISTORY],
            len: 0,
            next: 0,
            scratch: [0.0; HISTORY],
        }
    }
}

impl SnapshotGate {
    /// Whether a snapshot of mean-square `power` enters the covariance; remembers it.
    pub fn admit(&mut self, power: f64) -> bool {
        let admit = if self.len < WARM_UP {
            true
        } else {
            let reference = self.median();
            // A silent stream (reference 0) takes silent snapshots and nothing else
            // matters: MUSIC refuses a silent covariance on its own.
            power <= reference * RATIO && power * RATIO >= reference
        };
        self.powers[self.next] = power;
        self.next = (self.next + 1) % HISTORY;
        self.len = (self.len + 1).min(HISTORY);
        admit
    }

    /// Forgets the history (a new stream).
    pub fn reset(&mut self) {
        self.len = 0;
        self.next = 0;
    }

    fn median(&mut self) -> f64 {
        let s = &mut self.scratch[..self.len];
        s.copy_from_slice(&self.powers[..self.len]);
        let mid = self.len / 2;
        let (_, m, _) = s.select_nth_unstable_by(mid, f64::total_cmp);
        *m
    }
}

/// Mean square of `samples` (f64 accumulation: a sample of 1e30 squares to 1e60).
///
/// Eight independent partial sums, folded in a fixed order: one running sum waits on
/// each addition (four cycles a sample, 30 us per default 64-channel snapshot, more than
/// its DFT), eight vectorise. Only the gate's 10 dB comparisons read the value, so the
/// last bits this changes decide nothing.
pub fn mean_square(samples: &[f32]) -> f64 {
    const LANES: usize = 8;
    let mut acc = [0.0f64; LANES];
    let chunks = samples.chunks_exact(LANES);
    let tail: f64 = chunks
        .remainder()
        .iter()
        .map(|&s| f64::from(s) * f64::from(s))
        .sum();
    for c in chunks {
        for (a, &s) in acc.iter_mut().zip(c) {
            *a += f64::from(s) * f64::from(s);
        }
    }
    let [a0, a1, a2, a3, a4, a5, a6, a7] = acc;
    let sum = ((a0 + a4) + (a2 + a6)) + ((a1 + a5) + (a3 + a7)) + tail;
    sum / samples.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spike_and_a_dropout_are_left_out_and_steady_levels_pass() {
        let mut g = SnapshotGate::default();
        // Warm-up: everything passes, even a spike.
        for p in [1.0, 1.1, 0.9, 50.0] {
            assert!(g.admit(p));
        }
        for p in [1.0, 1.2, 0.95, 1.05] {
            assert!(g.admit(p), "{p}");
        }
        assert!(!g.admit(1e60), "spike");
        // The median is now 1.05: 10 dB above it is 10.5.
        assert!(!g.admit(10.6), "just above 10 dB");
        assert!(g.admit(10.4), "just below 10 dB");
        assert!(!g.admit(0.0), "dropout");
        assert!(!g.admit(0.1), "just below -10 dB");
    }

    #[test]
    fn a_burst_shorter_than_half_the_history_is_left_out_whole_and_a_lasting_level_is_taken() {
        let mut g = SnapshotGate::default();
        for _ in 0..HISTORY {
            assert!(g.admit(1.0));
        }
        let burst = HISTORY / 2 - 1;
        assert!((0..burst).all(|_| !g.admit(1e6)), "burst");
        assert!(g.admit(1.0));
        // A level that lasts (the ship comes close, a gain change): left out until it
        // holds the median, then taken.
        let taken_after = (0..HISTORY).position(|_| g.admit(1e3)).unwrap();
        assert!(taken_after <= HISTORY / 2, "{taken_after}");
        g.reset();
        assert!(g.admit(1e9), "a new stream warms up again");
    }

    #[test]
    fn mean_square_is_exact_for_small_cases() {
        assert_eq!(mean_square(&[3.0, 4.0]), 12.5);
        assert_eq!(mean_square(&[1e30]), f64::from(1e30f32).powi(2));
        assert_eq!(mean_square(&[]), 0.0);
        // Every lane and the tail: 1..=19 squared sum to 2470.
        let v: Vec<f32> = (1..=19).map(|k| k as f32).collect();
        assert_eq!(mean_square(&v), 2470.0 / 19.0);
    }
}
