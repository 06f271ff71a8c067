//! Lines from detections: each integration period's detections are joined to the lines
//! followed (nearest to each line's expected frequency first, within the gate a drifting
//! Doppler shift allows), the rest start candidates; a candidate detected in 3 of 4
//! periods is confirmed with a new id; a line missed in 3 periods in a row ends. At most
//! `max_lines` lines are confirmed at once: the strongest (a stronger candidate replaces
//! the weakest line, counted). Sized once; an update allocates nothing.
//!
//! The gate: a ship's range rate changes by at most a (m/s^2) per second, so a line at f
//! drifts by at most f a / c Hz/s (`bearing.line_range_accel_mps2`, 0.5 by default: 10 m/s
//! past at 200 m is v^2 / r = 0.5 m/s^2 at the closest point, 0.25 Hz/s at 740 Hz). A
//! detection belongs to a line when within that drift since the line's latest detection,
//! plus the frequency estimate's error, of it.

use serde::Serialize;

use super::line::{Line, LinePoint, State};
use super::LineDetection;
use crate::config::{ArrayConfig, BearingConfig};

/// Periods detected out of the latest `CONFIRM_OF` that confirm a candidate.
pub const CONFIRM_HITS: u32 = 3;
pub const CONFIRM_OF: u32 = 4;
/// Periods missed in a row that end a confirmed line.
pub const DROP_MISSES: u32 = 3;
/// ...and a candidate (it could not reach `CONFIRM_HITS` of `CONFIRM_OF` any sooner than a
/// new one).
pub const CANDIDATE_MISSES: u32 = 2;
/// A candidate replaces the weakest confirmed line when stronger by this much, dB (so
/// that two lines of about the same strength do not take turns).
pub const REPLACE_MARGIN_DB: f64 = 3.0;
/// Points of history kept per line: 4.5 hours of 8 s periods (24 bytes each).
pub const HISTORY_POINTS: usize = 2048;
/// The gate's allowance for the frequency estimate's error, in bins of the LOFAR
/// spectrum: twice the worst error measured 2.5 dB above the detection threshold (0.26
/// bins, 0.13 rms; 0.02 rms at 10 dB more: `lines::tests::lofar`).
pub const GATE_FLOOR_BINS: f64 = 0.5;

/// What the tracker needs of the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerSettings {
    /// The most lines confirmed at once.
    pub max_lines: usize,
    /// The most candidates followed besides.
    pub candidates: usize,
    /// The integration period, seconds.
    pub period_s: f64,
    /// The largest rate of change of a range rate, m/s^2, and the sound speed, m/s.
    pub range_accel_mps2: f64,
    pub sound_speed_mps: f64,
    /// The gate's allowance for the frequency estimate's error, Hz.
    pub gate_floor_hz: f64,
    /// Points of history per line.
    pub history: usize,
}

impl TrackerSettings {
    /// The `[bearing]` keys of lines (candidates: twice `max_lines`, and 8).
    pub fn from_config(array: &ArrayConfig, bearing: &BearingConfig) -> Self {
        TrackerSettings {
            max_lines: bearing.max_lines,
            candidates: 2 * bearing.max_lines + 8,
            period_s: bearing.lofar_integration_s,
            range_accel_mps2: bearing.line_range_accel_mps2,
            sound_speed_mps: array.sound_speed_mps,
            gate_floor_hz: GATE_FLOOR_BINS / bearing.lofar_segment_s,
            history: HISTORY_POINTS,
        }
    }

    /// Lines and candidates together: the most detections a period can use.
    pub fn pool(&self) -> usize {
        self.max_lines + self.candidates
    }
}

/// What an update did to the confirmed lines, in this order: ends, births, updates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum LineEvent {
    /// Confirmed: reported from now on.
    Born { line: u32 },
    /// Detected again.
    Updated { line: u32 },
    /// Missed `DROP_MISSES` periods, or `replaced` by a stronger candidate.
    Ended { line: u32, replaced: bool },
}

/// Counters of the tracker.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrackerStats {
    pub periods: u64,
    pub detections: u64,
    /// Detections neither joined to a line nor starting a candidate (pool full of
    /// stronger ones).
    pub detections_unused: u64,
    pub lines_confirmed: u64,
    pub lines_ended: u64,
    /// Candidates refused confirmation because `max_lines` stronger lines were confirmed
    /// (each counted once).
    pub lines_refused_max: u64,
    /// Lines ended for a stronger candidate (also in `lines_ended`).
    pub lines_replaced: u64,
}

pub struct LineTracker {
    settings: TrackerSettings,
    pool: Vec<Line>,
    next_id: u32,
    last_update_ns: Option<i64>,
    events: Vec<LineEvent>,
    /// (cost, pool index, detection index) of the pairs within the gate.
    pairs: Vec<(f64, usize, usize)>,
    used: Vec<bool>,
    order: Vec<usize>,
    stats: TrackerStats,
}

impl LineTracker {
    pub fn new(settings: TrackerSettings) -> Self {
        let pool = settings.pool();
        LineTracker {
            pool: (0..pool).map(|_| Line::free(settings.history)).collect(),
            next_id: 0,
            last_update_ns: None,
            events: Vec::with_capacity(3 * pool),
            pairs: Vec::with_capacity(pool * pool),
            used: Vec::with_capacity(pool),
            order: Vec::with_capacity(pool),
            stats: TrackerStats::default(),
            settings,
        }
    }

    pub fn settings(&self) -> &TrackerSettings {
        &self.settings
    }

    pub fn stats(&self) -> &TrackerStats {
        &self.stats
    }

    /// The confirmed lines.
    pub fn lines(&self) -> impl Iterator<Item = &Line> {
        self.pool.iter().filter(|l| l.state == State::Confirmed)
    }

    /// The line `id`: confirmed, or ended in the last update.
    pub fn line(&self, id: u32) -> Option<&Line> {
        self.pool
            .iter()
            .find(|l| l.id == id && matches!(l.state, State::Confirmed | State::Ended))
    }

    /// The events of the last update.
    pub fn events(&self) -> &[LineEvent] {
        &self.events
    }

    /// The largest drift of a line at `frequency_hz`, Hz/s.
    pub fn max_rate_hz_per_s(&self, frequency_hz: f64) -> f64 {
        frequency_hz.abs() * self.settings.range_accel_mps2 / self.settings.sound_speed_mps
    }

    /// One integration period, centred at `time_ns`, with its detections (any order; at
    /// most `settings().pool()` are used, the strongest). Returns its events.
    pub fn update(&mut self, time_ns: i64, detections: &[LineDetection]) -> &[LineEvent] {
        self.events.clear();
        for line in &mut self.pool {
            if line.state == State::Ended {
                line.state = State::Free;
            }
        }
        // Periods since the last update (a gap in the stream counts its periods).
        let period_ns = self.settings.period_s * 1e9;
        let elapsed = self.last_update_ns.map_or(1, |t| {
            ((time_ns.saturating_sub(t)) as f64 / period_ns)
                .round()
                .clamp(1.0, 1e6) as u32
        });
        self.last_update_ns = Some(time_ns);
        self.stats.periods += 1;
        self.stats.detections += detections.len() as u64;
        for line in &mut self.pool {
            if line.state != State::Free {
                line.hits = line.hits.checked_shl(elapsed).unwrap_or(0);
            }
        }
        self.associate(time_ns, detections);
        self.start_candidates(detections);
        self.drop_missed(elapsed);
        self.confirm();
        for line in &self.pool {
            if line.state == State::Confirmed && line.hits & 1 == 1 {
                let born = self.events.contains(&LineEvent::Born { line: line.id });
                if !born {
                    self.events.push(LineEvent::Updated { line: line.id });
                }
            }
        }
        &self.events
    }

    /// Joins detections to lines, the closest pairs within the gate first (a confirmed
    /// line before a candidate at equal distance).
    fn associate(&mut self, time_ns: i64, detections: &[LineDetection]) {
        self.pairs.clear();
        self.used.clear();
        self.used
            .resize(detections.len().min(self.settings.pool()), false);
        self.stats.detections_unused += (detections.len() - self.used.len()) as u64;
        let detections = &detections[..self.used.len()];
        for (i, line) in self.pool.iter().enumerate() {
            if !matches!(line.state, State::Candidate | State::Confirmed) {
                continue;
            }
            let last = line.last();
            let dt = ((time_ns - last.time_ns) as f64 * 1e-9).max(0.0);
            let gate = self.max_rate_hz_per_s(last.frequency_hz) * dt + self.settings.gate_floor_hz;
            let expected = line.frequency_at(time_ns);
            for (j, d) in detections.iter().enumerate() {
                if (d.frequency_hz - last.frequency_hz).abs() <= gate {
                    let cost = (d.frequency_hz - expected).abs();
                    let tie = if line.state == State::Confirmed {
                        0.0
                    } else {
                        1e-9
                    };
                    self.pairs.push((cost + tie, i, j));
                }
            }
        }
        self.pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for k in 0..self.pairs.len() {
            let (_, i, j) = self.pairs[k];
            if self.used[j] || self.pool[i].hits & 1 == 1 {
                continue;
            }
            self.used[j] = true;
            let max_rate = self.max_rate_hz_per_s(detections[j].frequency_hz);
            self.pool[i].push(LinePoint::from(&detections[j]), max_rate);
        }
    }

    /// Detections joined to no line start candidates, the strongest first; with the pool
    /// full, one replaces the weakest candidate it is stronger than.
    fn start_candidates(&mut self, detections: &[LineDetection]) {
        self.order.clear();
        self.order
            .extend((0..self.used.len()).filter(|&j| !self.used[j]));
        self.order
            .sort_unstable_by(|&a, &b| detections[b].snr_db.total_cmp(&detections[a].snr_db));
        for k in 0..self.order.len() {
            let d = &detections[self.order[k]];
            let slot = self
                .pool
                .iter()
                .position(|l| l.state == State::Free)
                .or_else(|| {
                    // The weakest candidate not detected in this period.
                    self.pool
                        .iter()
                        .enumerate()
                        .filter(|(_, l)| l.state == State::Candidate && l.hits & 1 == 0)
                        .min_by(|a, b| a.1.strength_db().total_cmp(&b.1.strength_db()))
                        .filter(|(_, l)| l.strength_db() < d.snr_db)
                        .map(|(i, _)| i)
                });
            match slot {
                Some(i) => self.pool[i].start(LinePoint::from(d)),
                None => self.stats.detections_unused += 1,
            }
        }
    }

    /// Lines and candidates not detected in this update count `elapsed` more misses; those
    /// missed too often end (lines) or are forgotten (candidates).
    fn drop_missed(&mut self, elapsed: u32) {
        for line in &mut self.pool {
            if line.hits & 1 == 1 || !matches!(line.state, State::Candidate | State::Confirmed) {
                continue;
            }
            line.misses = line.misses.saturating_add(elapsed);
            match line.state {
                State::Candidate if line.misses >= CANDIDATE_MISSES => line.state = State::Free,
                State::Confirmed if line.misses >= DROP_MISSES => {
                    line.state = State::Ended;
                    self.stats.lines_ended += 1;
                    self.events.push(LineEvent::Ended {
                        line: line.id,
                        replaced: false,
                    });
                }
                _ => {}
            }
        }
    }

    /// Candidates detected in `CONFIRM_HITS` of the latest `CONFIRM_OF` periods are
    /// confirmed, the strongest first, while fewer than `max_lines` are; beyond, one
    /// stronger than the weakest line by `REPLACE_MARGIN_DB` replaces it, and the others
    /// are refused (counted once each).
    fn confirm(&mut self) {
        let window = (1u8 << CONFIRM_OF) - 1;
        self.order.clear();
        self.order.extend((0..self.pool.len()).filter(|&i| {
            let l = &self.pool[i];
            l.state == State::Candidate && (l.hits & window).count_ones() >= CONFIRM_HITS
        }));
        let pool = &self.pool;
        self.order
            .sort_unstable_by(|&a, &b| pool[b].strength_db().total_cmp(&pool[a].strength_db()));
        for k in 0..self.order.len() {
            let i = self.order[k];
            let confirmed = self.lines().count();
            if confirmed >= self.settings.max_lines {
                let weakest = (0..self.pool.len())
                    .filter(|&w| self.pool[w].state == State::Confirmed)
                    .min_by(|&a, &b| {
                        self.pool[a]
                            .strength_db()
                            .total_cmp(&self.pool[b].strength_db())
                    });
                let Some(w) = weakest.filter(|&w| {
                    self.pool[i].strength_db() > self.pool[w].strength_db() + REPLACE_MARGIN_DB
                }) else {
                    if !self.pool[i].refused {
                        self.pool[i].refused = true;
                        self.stats.lines_refused_max += 1;
                    }
                    continue;
                };
                self.pool[w].state = State::Ended;
                self.stats.lines_ended += 1;
                self.stats.lines_replaced += 1;
                self.events.push(LineEvent::Ended {
                    line: self.pool[w].id,
                    replaced: true,
                });
            }
            let line = &mut self.pool[i];
            line.state = State::Confirmed;
            line.id = self.next_id;
            self.next_id = self.next_id.saturating_add(1);
            self.stats.lines_confirmed += 1;
            self.events.push(LineEvent::Born { line: line.id });
        }
    }
}
