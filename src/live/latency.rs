//! Live latency: frame arrival at the daemon (the ingest thread has the sample) to the
//! bearing it completed being published, over the last [`WINDOW`] bearings; the median
//! and the 99th percentile go out with every status. Pure; sized once.

use std::time::Duration;

/// Bearings the percentiles are taken over.
pub const WINDOW: usize = 1024;

/// The last [`WINDOW`] latencies, microseconds, in a ring.
#[derive(Debug, Clone)]
pub struct LatencyWindow {
    ring: Vec<f64>,
    next: usize,
    filled: usize,
    /// Copy for the order statistics (select_nth reorders).
    scratch: Vec<f64>,
}

impl Default for LatencyWindow {
    fn default() -> Self {
        LatencyWindow {
            ring: vec![0.0; WINDOW],
            next: 0,
            filled: 0,
            scratch: Vec::with_capacity(WINDOW),
        }
    }
}

/// Median, 99th percentile (microseconds) and the bearings they cover.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LatencySummary {
    pub median_us: f64,
    pub p99_us: f64,
    pub bearings: u64,
}

impl LatencyWindow {
    pub fn record(&mut self, latency: Duration) {
        self.ring[self.next] = latency.as_secs_f64() * 1e6;
        self.next = (self.next + 1) % WINDOW;
        self.filled = (self.filled + 1).min(WINDOW);
    }

    /// Nearest-rank percentiles of the window (zeros when empty).
    pub fn summary(&mut self) -> LatencySummary {
        let n = self.filled;
        if n == 0 {
            return LatencySummary::default();
        }
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.ring[..n]);
        // Nearest rank: the smallest value with at least p of the window at or below it.
        let rank = |p: f64| ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
        let mut at = |p: f64| {
            let (_, v, _) = self.scratch.select_nth_unstable_by(rank(p), f64::total_cmp);
            *v
        };
        LatencySummary {
            median_us: at(0.5),
            p99_us: at(0.99),
            bearings: n as u64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_p99_by_nearest_rank_over_the_last_window() {
        let mut w = LatencyWindow::default();
        assert_eq!(w.summary(), LatencySummary::default());
        // 1..=100 us in shuffled order: median 50, p99 99.
        for k in (0..100).map(|i| (i * 37) % 100 + 1) {
            w.record(Duration::from_micros(k));
        }
        let s = w.summary();
        assert_eq!((s.median_us, s.p99_us, s.bearings), (50.0, 99.0, 100));
        // A full window of 5 us pushes every earlier value out.
        for _ in 0..WINDOW {
            w.record(Duration::from_micros(5));
        }
        let s = w.summary();
        assert_eq!(
            (s.median_us, s.p99_us, s.bearings),
            (5.0, 5.0, WINDOW as u64)
        );
        // One slow bearing in 1024 is not the p99; eleven are.
        w.record(Duration::from_millis(9));
        assert_eq!(w.summary().p99_us, 5.0);
        for _ in 0..10 {
            w.record(Duration::from_millis(9));
        }
        assert_eq!(w.summary().p99_us, 9000.0);
    }
}
