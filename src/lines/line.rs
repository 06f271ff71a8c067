//! One line as the tracker follows it: the history of its detections, bounded, and what
//! follows from it (its drift rate, its strength, its frequency at a later time).

use std::collections::VecDeque;

use serde::Serialize;

use super::LineDetection;

/// One detection of a line, as its history keeps it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinePoint {
    /// UTC ns of the centre of the integration period.
    pub time_ns: i64,
    pub frequency_hz: f64,
    /// The detection SNR (`LineDetection::snr_db`), dB.
    pub snr_db: f64,
}

impl From<&LineDetection> for LinePoint {
    fn from(d: &LineDetection) -> Self {
        LinePoint {
            time_ns: d.time_ns,
            frequency_hz: d.frequency_hz,
            snr_db: d.snr_db,
        }
    }
}

/// The latest points the drift rate is fitted to (a straight line, least squares): 4
/// periods, 32 s by default, over which a passing ship's Doppler curve is nearly straight.
pub const RATE_POINTS: usize = 4;
/// The latest points whose mean SNR is a line's strength.
pub const STRENGTH_POINTS: usize = 4;
/// A line's frequency is extrapolated at most this far from its latest point, seconds.
pub const MAX_EXTRAPOLATION_S: f64 = 30.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum State {
    /// A slot of the pool without a line.
    Free,
    /// Detected, not yet confirmed (no id, not reported).
    Candidate,
    Confirmed,
    /// Ended in the last update; freed at the next.
    Ended,
}

/// A line: a candidate, or confirmed with its id.
#[derive(Debug, Clone)]
pub struct Line {
    pub(crate) id: u32,
    pub(crate) state: State,
    /// Periods detected, the latest in bit 0.
    pub(crate) hits: u8,
    /// Periods missed since the latest detection.
    pub(crate) misses: u32,
    /// Refused confirmation for `bearing.max_lines` (counted once).
    pub(crate) refused: bool,
    rate_hz_per_s: f64,
    history: VecDeque<LinePoint>,
}

impl Line {
    /// A free slot whose history holds `history` points.
    pub(crate) fn free(history: usize) -> Self {
        Line {
            id: 0,
            state: State::Free,
            hits: 0,
            misses: 0,
            refused: false,
            rate_hz_per_s: 0.0,
            history: VecDeque::with_capacity(history.max(RATE_POINTS)),
        }
    }

    /// The slot taken by a new candidate at its first detection (nothing allocated).
    pub(crate) fn start(&mut self, point: LinePoint) {
        self.id = 0;
        self.state = State::Candidate;
        self.hits = 1;
        self.misses = 0;
        self.refused = false;
        self.rate_hz_per_s = 0.0;
        self.history.clear();
        self.history.push_back(point);
    }

    /// A detection of this line: into the history (the oldest dropped when full), and
    /// the drift rate fitted again, held within +-`max_rate_hz_per_s`.
    pub(crate) fn push(&mut self, point: LinePoint, max_rate_hz_per_s: f64) {
        if self.history.len() == self.history.capacity() {
            self.history.pop_front();
        }
        self.history.push_back(point);
        self.hits |= 1;
        self.misses = 0;
        self.rate_hz_per_s = self.fit_rate().clamp(-max_rate_hz_per_s, max_rate_hz_per_s);
    }

    /// The least-squares slope of the latest `RATE_POINTS` points, Hz/s (0 for one).
    fn fit_rate(&self) -> f64 {
        let n = self.history.len().min(RATE_POINTS);
        let latest = self.last();
        let points = self.history.iter().rev().take(n);
        let (mut st, mut sf, mut stt, mut stf) = (0.0, 0.0, 0.0, 0.0);
        for p in points {
            let t = (p.time_ns - latest.time_ns) as f64 * 1e-9;
            let f = p.frequency_hz - latest.frequency_hz;
            st += t;
            sf += f;
            stt += t * t;
            stf += t * f;
        }
        let k = n as f64;
        let denominator = k * stt - st * st;
        if n < 2 || !(denominator > 0.0) {
            return 0.0;
        }
        (k * stf - st * sf) / denominator
    }

    /// The id: stable for the line's life, never reused in a run (0 for a candidate).
    pub fn id(&self) -> u32 {
        self.id
    }

    pub fn is_confirmed(&self) -> bool {
        self.state == State::Confirmed
    }

    /// Its detections, oldest first (bounded: the oldest are dropped).
    pub fn history(&self) -> &VecDeque<LinePoint> {
        &self.history
    }

    /// The latest detection.
    pub fn last(&self) -> LinePoint {
        self.history.back().copied().unwrap_or(LinePoint {
            time_ns: 0,
            frequency_hz: 0.0,
            snr_db: f64::NEG_INFINITY,
        })
    }

    /// The latest detection's frequency, Hz.
    pub fn frequency_hz(&self) -> f64 {
        self.last().frequency_hz
    }

    /// The drift rate fitted to the latest detections, Hz/s.
    pub fn rate_hz_per_s(&self) -> f64 {
        self.rate_hz_per_s
    }

    /// The frequency expected at `time_ns`: the latest one moved along the drift rate
    /// (at most `MAX_EXTRAPOLATION_S` away).
    pub fn frequency_at(&self, time_ns: i64) -> f64 {
        let last = self.last();
        let dt = ((time_ns - last.time_ns) as f64 * 1e-9)
            .clamp(-MAX_EXTRAPOLATION_S, MAX_EXTRAPOLATION_S);
        last.frequency_hz + self.rate_hz_per_s * dt
    }

    /// The mean SNR of the latest `STRENGTH_POINTS` detections, dB: what "strongest" means
    /// among lines.
    pub fn strength_db(&self) -> f64 {
        let n = self.history.len().min(STRENGTH_POINTS);
        if n == 0 {
            return f64::NEG_INFINITY;
        }
        self.history
            .iter()
            .rev()
            .take(n)
            .map(|p| p.snr_db)
            .sum::<f64>()
            / n as f64
    }
}
