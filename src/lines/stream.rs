//! Stream continuity of the line stages: where the next frame should start, as the
//! fixed-frequency chain judges it (`bearing::DISCONTINUITY_TOLERANCE_NS`).

use crate::bearing::DISCONTINUITY_TOLERANCE_NS;

/// The time of a sample and the samples taken since.
#[derive(Debug, Clone)]
pub(crate) struct Continuity {
    sample_rate_hz: f64,
    anchor_ns: i64,
    since_anchor: u64,
    started: bool,
}

impl Continuity {
    pub fn new(sample_rate_hz: f64) -> Self {
        Continuity {
            sample_rate_hz,
            anchor_ns: 0,
            since_anchor: 0,
            started: false,
        }
    }

    /// Takes a frame starting at `timestamp_ns`: false when it does not start where the
    /// stream left off (the stream then restarts at it), true otherwise (and for the
    /// first frame).
    pub fn begin(&mut self, timestamp_ns: i64) -> bool {
        let continues = !self.started || {
            let expected = self.time_at(0);
            // i128: timestamps are data and may sit at the ends of i64.
            (i128::from(timestamp_ns) - i128::from(expected)).abs()
                <= i128::from(DISCONTINUITY_TOLERANCE_NS)
        };
        if !continues || !self.started {
            self.started = true;
            self.anchor_ns = timestamp_ns;
            self.since_anchor = 0;
        }
        continues
    }

    /// Where the stream expects its next sample, ns (before the first frame: 0).
    pub fn expected_ns(&self) -> i64 {
        self.time_at(0)
    }

    /// `samples` more taken.
    pub fn advance(&mut self, samples: usize) {
        self.since_anchor += samples as u64;
    }

    /// UTC ns of the sample `ahead` samples after the next one.
    pub fn time_at(&self, ahead: u64) -> i64 {
        let samples = self.since_anchor.saturating_add(ahead);
        self.anchor_ns.saturating_add(self.offset_ns(samples))
    }

    /// Nanoseconds of `samples` samples.
    pub fn offset_ns(&self, samples: u64) -> i64 {
        (samples as f64 * 1e9 / self.sample_rate_hz).round() as i64
    }
}
